//! Fog benchmarks (thesis 8.4, Tables 8.1–8.2) and the Exact-vs-FixedStep-at-equal-error
//! figure. Run: `cargo bench --bench fog`. Timed loops are single-threaded over a fixed
//! subsample of a 1024×768 camera's rays (every 64th pixel, 12 288 rays), so `ns/ray` is a
//! per-core figure; `ms/frame` = ns/ray × 786 432 on one core. Errors are printed (lines
//! starting `REPORT`) before the timings: RMS(τ − τ*)/RMS(τ*) over the rays that meet the fog,
//! τ* from Exact, unless stated otherwise.

use brume::camera::{CameraDesc, FovAxis};
use brume::fog::scene::{BasisDesc, FogDesc, GroundDesc, SceneDesc};
use brume::fog::{
    self, Culling, Integrator, LayerExtension, LayeredOptions, PatchSource, Ray, RayIntegrator,
    Scene,
};
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use std::path::Path;
use std::time::Duration;

#[path = "support/cpu_time.rs"]
mod cpu_time;
use cpu_time::thread_cpu_s;

const W: u32 = 1024;
const H: u32 = 768;
const STRIDE: usize = 64;

fn scene(n: usize, basis: &str, levels: i64) -> Scene {
    scene_at(n, basis, levels, [16.0, 4.0, 44.0], [16.0, 0.5, 12.0])
}

/// Table 8.2's view: the camera stands inside the fog (d_ref = 12 then culls details).
fn scene_inside(levels: i64) -> Scene {
    scene_at(64, "haar", levels, [16.0, 1.5, 30.0], [16.0, 0.5, 0.0])
}

fn scene_at(n: usize, basis: &str, levels: i64, position: [f64; 3], target: [f64; 3]) -> Scene {
    let desc = SceneDesc {
        fog: FogDesc {
            fogmap: format!("fogmap{n}.npy").into(),
            basis: BasisDesc::Name(basis.into()),
            levels,
            boundary: LayerExtension::Zero,
            origin: [0.0, 0.0],
            cell_size: 32.0 / n as f64,
            gamma: 0.5,
            fog_y: 1.0,
            beta: 1.0,
            color: [1.0; 3],
            slab: None,
            margin: None,
        },
        camera: Some(CameraDesc {
            position,
            target,
            up: [0.0, 1.0, 0.0],
            fov: 60.0,
            fov_axis: FovAxis::Y,
            resolution: [W, H],
        }),
        background: Some([0.3, 0.4, 0.7]),
        ground: Some(GroundDesc {
            y: 0.0,
            color: [0.3, 0.5, 0.25],
        }),
        boxes: vec![],
        gbuffer: None,
        sun: None,
    };
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/fog/bench.toml");
    Scene::from_desc(desc, &p).expect("bench scene")
}

fn rays(s: &Scene) -> Vec<Ray> {
    fog::camera_rays(s)
        .unwrap()
        .into_iter()
        .step_by(STRIDE)
        .collect()
}

fn taus(i: &dyn RayIntegrator, rays: &[Ray]) -> Vec<f64> {
    rays.iter().map(|r| i.optical_depth(r)).collect()
}

/// RMS(τ − τ*)/RMS(τ*) over rays with τ* ≠ 0.
fn rel_rms(t: &[f64], reference: &[f64]) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for (a, b) in t.iter().zip(reference) {
        if *b != 0.0 {
            num += (a - b) * (a - b);
            den += b * b;
        }
    }
    (num / den).sqrt()
}

/// The integrator `name` with the layered options `o` (the default patch table, d_ε = 0).
fn with(name: &str, o: LayeredOptions) -> Integrator {
    Integrator::with_options(name.parse().unwrap(), o, PatchSource::default(), 0.0).unwrap()
}

fn build<'a>(s: &'a Scene, i: &Integrator) -> Box<dyn RayIntegrator + 'a> {
    i.build(s).unwrap()
}

fn time_of(c: &mut Criterion, id: &str, i: &dyn RayIntegrator, rays: &[Ray]) {
    c.bench_function(id, |b| {
        b.iter(|| black_box(rays.iter().map(|r| i.optical_depth(r)).sum::<f64>()))
    });
}

/// Interleaved timing, robust to the shared machine's load drifting during a run: `rounds`
/// rounds, each timing (thread CPU time, [`thread_cpu_s`]) one pass of every integrator over
/// `rays` back to back (order rotated each round); prints each integrator's median ns/ray and, for each integrator after the
/// first, the median over rounds of its time over the first one's in the same round.
fn interleaved(label: &str, its: &[(&str, &dyn RayIntegrator)], rays: &[Ray], rounds: usize) {
    let n = its.len();
    let mut t = vec![Vec::with_capacity(rounds); n];
    for r in 0..rounds {
        for k in 0..n {
            let i = (k + r) % n;
            let start = thread_cpu_s();
            black_box(rays.iter().map(|x| its[i].1.optical_depth(x)).sum::<f64>());
            t[i].push((thread_cpu_s() - start) * 1e9 / rays.len() as f64);
        }
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let mut line = format!("REPORT interleaved {label} ({rounds} rounds, CPU ns/ray medians):");
    for (k, (name, _)) in its.iter().enumerate() {
        let mut ratios: Vec<f64> = (0..rounds).map(|r| t[k][r] / t[0][r]).collect();
        let mut own = t[k].clone();
        line += &format!(" {name} {:.0}", median(&mut own));
        if k > 0 {
            let (lo, hi) = (
                ratios.iter().cloned().fold(f64::INFINITY, f64::min),
                ratios.iter().cloned().fold(0.0, f64::max),
            );
            line += &format!(
                " ({:.2}× {}, range {lo:.2}–{hi:.2})",
                median(&mut ratios),
                its[0].0
            );
        }
        line += ";";
    }
    println!("{line}");
}

fn table_8_1(c: &mut Criterion) {
    for n in [16, 32, 64] {
        for basis in ["haar", "linear", "quadratic"] {
            let s = scene(n, basis, 0);
            let rs = rays(&s);
            let exact = build(&s, &with("exact", LayeredOptions::default()));
            let thesis = build(&s, &with("thesis", LayeredOptions::default()));
            let e = taus(exact.as_ref(), &rs);
            let t = taus(thesis.as_ref(), &rs);
            println!("REPORT table8.1 {n}x{n} {basis}: thesis (n=8 table, fixed 8.11) error vs exact {:.3e}", rel_rms(&t, &e));
            time_of(
                c,
                &format!("table8.1/{n}/{basis}/exact"),
                exact.as_ref(),
                &rs,
            );
            time_of(
                c,
                &format!("table8.1/{n}/{basis}/thesis"),
                thesis.as_ref(),
                &rs,
            );
        }
    }
}

fn table_8_2(c: &mut Criterion) {
    let s0 = scene_inside(0);
    let rs = rays(&s0);
    let exact = build(&s0, &with("exact", LayeredOptions::default()));
    let e = taus(exact.as_ref(), &rs);
    for levels in 0..=3 {
        let s = scene_inside(levels);
        let ep = build(&s, &with("exact-patch", LayeredOptions::default()));
        println!(
            "REPORT table8.2 steps={levels}: exact-patch (8.11 fixed, no culling) vs exact: tau {:.3}%",
            100.0 * rel_rms(&taus(ep.as_ref(), &rs), &e)
        );
        let mut full: Option<Vec<f64>> = None;
        for mu in [1.0, 0.8, 0.6, 0.4, 0.2, 0.0] {
            let culling = Some(Culling::new(12.0, mu).unwrap());
            let o = LayeredOptions {
                culling,
                ..LayeredOptions::default()
            };
            let i = build(&s, &with("thesis", o));
            let t = taus(i.as_ref(), &rs);
            // image-space RMS as the thesis: radiance with L(P) = 0, L_fog = 1: 1 − e^{−τ}
            let img = |v: &[f64]| v.iter().map(|x| -(-x).exp_m1()).collect::<Vec<f64>>();
            if mu == 1.0 {
                full = Some(t.clone());
            }
            let f = full.as_ref().unwrap();
            println!(
                "REPORT table8.2 steps={levels} mu={mu}: image RMS vs mu=1 {:.3}% (tau {:.3}%), vs exact: image {:.3}% tau {:.3}%",
                100.0 * rel_rms(&img(&t), &img(f)),
                100.0 * rel_rms(&t, f),
                100.0 * rel_rms(&img(&t), &img(&e)),
                100.0 * rel_rms(&t, &e)
            );
            time_of(
                c,
                &format!("table8.2/steps{levels}/mu{mu}"),
                i.as_ref(),
                &rs,
            );
        }
    }
}

fn equal_error(c: &mut Criterion) {
    let s = scene(64, "linear", 0);
    let rs = rays(&s);
    let exact = build(&s, &with("exact", LayeredOptions::default()));
    let e = taus(exact.as_ref(), &rs);
    let fixed = |step: f64| {
        // the fixed-step integrator takes the scene's slab
        build(&s, &Integrator::fixed_step(step).unwrap())
    };
    let err_at = |step: f64| rel_rms(&taus(fixed(step).as_ref(), &rs), &e);
    // The largest step whose error is ≤ target. The error is not monotone in the step (each ray
    // takes ⌈range/step⌉ sub-steps, and the midpoints move with the step), so bisection alone
    // can stop below a larger passing step: halve from 1.0 until the error is met (step `lo`),
    // then scan [lo, 2·lo] on a geometric grid of 0.5 % and keep the largest passing step.
    let step_for = |target: f64| -> (f64, f64) {
        let mut lo = 1.0;
        let mut err = err_at(lo);
        if err <= target {
            return (lo, err);
        }
        while err > target && lo > 1e-4 {
            lo *= 0.5;
            err = err_at(lo);
        }
        let (mut best, mut best_err) = (lo, err);
        let mut fails_above = 0;
        let mut st = lo;
        while st < 2.0 * lo {
            st *= 1.005;
            let e = err_at(st);
            if e <= target {
                (best, best_err) = (st, e);
            } else {
                fails_above += 1;
            }
        }
        println!(
            "REPORT equal-error: scan for {target:.3e}: largest passing step {best:.5} (error {best_err:.3e}); next grid step {:.5} has {:.3e}; {fails_above} of the grid's steps in [{lo}, {:.4}] fail",
            best * 1.005,
            err_at(best * 1.005),
            2.0 * lo
        );
        (best, best_err)
    };
    // BRUME_FOG_STEP skips the scan for the 1e-4 target and the other two integrators (for
    // profiling; the error is still measured and printed)
    let (st, err) = match std::env::var("BRUME_FOG_STEP") {
        Ok(v) => {
            let st: f64 = v.parse().expect("BRUME_FOG_STEP: a step length");
            (st, err_at(st))
        }
        Err(_) => step_for(1e-4),
    };
    println!("REPORT equal-error: fixed-step reaches {err:.3e} (≤ 1e-4) at step {st:.5}");
    let fsi = fixed(st);
    time_of(c, "equal-error/exact", exact.as_ref(), &rs);
    time_of(
        c,
        &format!("equal-error/fixed-step-{st:.5}"),
        fsi.as_ref(),
        &rs,
    );
    // the work each does on these rays: exact pieces (DDA steps on non-empty cells, split at
    // fog_y) and FixedStep samples
    {
        let m = &s.fog;
        let (mut pieces, mut empty) = (0usize, 0usize);
        for r in &rs {
            fog::kernel::LayerKernel::of(m, &m.spline).range(r, 0.0, r.t_max, |_, _, _, v| {
                if v != 0.0 {
                    pieces += 1
                } else {
                    empty += 1
                }
            });
        }
        let samples: usize = rs
            .iter()
            .filter_map(|r| fog::clip::fog_interval(m, r, f64::INFINITY))
            .map(|(a, b)| (((b - a) / st).ceil() as usize).max(1))
            .sum();
        println!(
            "REPORT equal-error work: {} rays, exact {pieces} non-zero pieces (+{empty} on empty cells), fixed-step {samples} samples at step {st:.5} ({:.2} per exact piece)",
            rs.len(),
            samples as f64 / pieces as f64
        );
    }
    interleaved(
        "equal-error 1e-4",
        &[("exact", exact.as_ref()), ("fixed-step", fsi.as_ref())],
        &rs,
        15,
    );
    if std::env::var("BRUME_FOG_STEP").is_ok() {
        return;
    }
    for name in ["exact-patch", "thesis"] {
        let i = build(&s, &with(name, LayeredOptions::default()));
        let own = rel_rms(&taus(i.as_ref(), &rs), &e);
        let (st2, err2) = step_for(own);
        println!("REPORT equal-error: {name} error {own:.3e}; fixed-step reaches {err2:.3e} at step {st2}");
        let f2 = fixed(st2);
        interleaved(
            &format!("equal-error {name}"),
            &[(name, i.as_ref()), ("fixed-step", f2.as_ref())],
            &rs,
            9,
        );
        time_of(c, &format!("equal-error/{name}"), i.as_ref(), &rs);
        time_of(
            c,
            &format!("equal-error/fixed-step-{st2:.5}-for-{name}"),
            f2.as_ref(),
            &rs,
        );
    }
}

fn config() -> Criterion {
    Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
}

/// Chapter 11: the as-stated and fixed sun forms against the exact reference (128×96 view).
fn sun(c: &mut Criterion) {
    use brume::fog::scene::SunDesc;
    use brume::fog::sun::{SunForm, SunRenderer};
    let mut s = scene(32, "linear", 0);
    s.sun = Some((
        glam::DVec3::new(0.3, 1.0, 0.2).normalize(),
        glam::DVec3::ONE,
    ));
    let _ = SunDesc {
        direction: [0.0; 3],
        color: [1.0; 3],
    };
    let rs: Vec<Ray> = fog::camera_rays(&s)
        .unwrap()
        .into_iter()
        .step_by(64 * 8)
        .collect();
    let shade = |f: SunForm, nodes: usize| -> Vec<f64> {
        let r = SunRenderer::new(&s, f, nodes).unwrap();
        rs.iter()
            .map(|ray| {
                let (ray, surf) = s.surface_ray(ray.origin, ray.dir, ray.t_max);
                r.shade(&ray, surf).0.x
            })
            .collect()
    };
    let exact = shade(SunForm::Exact, 16);
    let exact8 = shade(SunForm::Exact, 8);
    println!(
        "REPORT sun: exact 8 vs 16 nodes per piece: {:.3e}",
        rel_rms(&exact8, &exact)
    );
    for f in [SunForm::Corrected, SunForm::Stated] {
        println!(
            "REPORT sun: {f:?} vs exact (radiance R, {} rays): {:.3e}",
            rs.len(),
            rel_rms(&shade(f, 8), &exact)
        );
    }
    for (name, f) in [
        ("exact", SunForm::Exact),
        ("fixed", SunForm::Corrected),
        ("stated", SunForm::Stated),
    ] {
        let r = SunRenderer::new(&s, f, 8).unwrap();
        c.bench_function(&format!("sun/{name}"), |b| {
            b.iter(|| {
                black_box(
                    rs.iter()
                        .map(|ray| r.shade(ray, glam::DVec3::ZERO).0.x)
                        .sum::<f64>(),
                )
            })
        });
    }
}

/// `BRUME_FOG_BENCH=equal|8.1|8.2|sun` runs one group only (setup included).
fn selected(c: &mut Criterion) {
    let only = std::env::var("BRUME_FOG_BENCH").unwrap_or_default();
    if only.is_empty() || only == "equal" {
        equal_error(c);
    }
    if only.is_empty() || only == "8.1" {
        table_8_1(c);
    }
    if only.is_empty() || only == "8.2" {
        table_8_2(c);
    }
    if only.is_empty() || only == "sun" {
        sun(c);
    }
    if only.is_empty() || only == "nonregular" {
        nonregular(c);
    }
    if only.is_empty() || only == "sparse" {
        sparse(c);
    }
    if only.is_empty() || only == "skip" {
        skip(c);
    }
}

criterion_group! { name = benches; config = config(); targets = selected }
criterion_main!(benches);

/// 9.1.3: the non-regular grid's larger-cell traversal against the reference finest-cell walk
/// (same intervals, bit-identical τ; the walk steps through every finest cell) and against the
/// regular pyramid (ExactLayers: every layer of every level traversed), on the 64² maps with 3
/// levels, at thresholds that coarsen part of the grid. `BRUME_FOG_BENCH=nonregular`.
fn nonregular(c: &mut Criterion) {
    use brume::fog::{NonRegular, VerticalForm};
    for (basis, eps) in [
        ("haar", 0.0),
        ("haar", 0.02),
        ("linear", 0.02),
        ("linear", 0.1),
    ] {
        let s = scene(64, basis, 3);
        let rs = rays(&s);
        let nr = NonRegular::new(&s.fog, 3, eps, VerticalForm::Exact, f64::INFINITY).unwrap();
        let exact = build(&s, &with("exact", LayeredOptions::default()));
        let e = taus(exact.as_ref(), &rs);
        let t = taus(&nr, &rs);
        let walk: Vec<f64> = rs.iter().map(|r| nr.optical_depth_finest_walk(r)).collect();
        assert!(t.iter().zip(&walk).all(|(a, b)| a.to_bits() == b.to_bits()));
        let steps: usize = rs.iter().map(|r| nr.trace(r).len()).sum();
        println!(
            "REPORT nonregular 64x64 {basis} 3 levels d_eps={eps}: finest cells per level {:?}, \
             {:.2} larger cells per ray, error vs exact {:.3e}",
            nr.cells_per_level(),
            steps as f64 / rs.len() as f64,
            rel_rms(&t, &e)
        );
        let layers = build(&s, &with("exact-layers", LayeredOptions::default()));
        time_of(
            c,
            &format!("nonregular/{basis}/{eps}/exact-layers"),
            layers.as_ref(),
            &rs,
        );
        time_of(
            c,
            &format!("nonregular/{basis}/{eps}/larger-cells"),
            &nr,
            &rs,
        );
        c.bench_function(&format!("nonregular/{basis}/{eps}/finest-walk"), |b| {
            b.iter(|| {
                black_box(
                    rs.iter()
                        .map(|r| nr.optical_depth_finest_walk(r))
                        .sum::<f64>(),
                )
            })
        });
    }
}

/// 9.2: the sparse integrator with its spatial index against testing every coefficient's box
/// (bit-identical τ, asserted here) and against the regular pyramid (ExactLayers), 64² maps,
/// 3 levels, exact vertical factor. `BRUME_FOG_BENCH=sparse`.
fn sparse(c: &mut Criterion) {
    use brume::fog::{Sparse, VerticalForm};
    for (basis, eps) in [("haar", 0.0), ("linear", 0.0), ("linear", 0.05)] {
        let s = scene(64, basis, 3);
        let rs = rays(&s);
        let sp = Sparse::new(&s.fog, eps, VerticalForm::Exact, f64::INFINITY).unwrap();
        let exact = build(&s, &with("exact", LayeredOptions::default()));
        let e = taus(exact.as_ref(), &rs);
        let t = taus(&sp, &rs);
        let brute: Vec<f64> = rs.iter().map(|r| sp.optical_depth_brute(r)).collect();
        assert!(t
            .iter()
            .zip(&brute)
            .all(|(a, b)| a.to_bits() == b.to_bits()));
        let crossed: usize = rs.iter().map(|r| sp.trace(r).len()).sum();
        println!(
            "REPORT sparse 64x64 {basis} 3 levels d_eps={eps}: {} items, {:.1} crossed per ray, \
             error vs exact {:.3e}",
            sp.len(),
            crossed as f64 / rs.len() as f64,
            rel_rms(&t, &e)
        );
        let layers = build(&s, &with("exact-layers", LayeredOptions::default()));
        time_of(
            c,
            &format!("sparse/{basis}/{eps}/exact-layers"),
            layers.as_ref(),
            &rs,
        );
        time_of(c, &format!("sparse/{basis}/{eps}/indexed"), &sp, &rs);
        c.bench_function(&format!("sparse/{basis}/{eps}/brute"), |b| {
            b.iter(|| black_box(rs.iter().map(|r| sp.optical_depth_brute(r)).sum::<f64>()))
        });
    }
}

/// The exact integrator's skipping of provably-zero work (`Exact::new`) against the walk that
/// integrates every crossed cell (`Exact::new(..).without_skipping()`), and the same for the
/// as-stated traversal (`Layered::new`, the thesis' sampled table with the corrected eq. 8.11,
/// no slab, against `without_skipping()`), outputs asserted bit-identical, on n² quadratic
/// fogmaps (cell 1, γ = 0.9, fog_y = 0): dense random, 16 non-zero coefficients, all zero; rays
/// at y = 10 000 (γ^|Δy| below the smallest double) and rays through the fog (y = 0.5), all
/// crossing the whole map along x. The in-fog rays are also timed split into those that meet
/// no non-zero density (the full exact walk's τ is +0; coefficients are ≥ 0, so τ > 0 exactly
/// where a ray crosses a support) and those that do. `BRUME_FOG_BENCH=skip`
/// (`BRUME_FOG_SKIP_ROUNDS`, default 3).
fn skip(_c: &mut Criterion) {
    use brume::fog::{Exact, FogModel, Layered, PatchEval, Vertical, VerticalForm};
    use brume::num::rng::Lcg;
    let rounds: usize = std::env::var("BRUME_FOG_SKIP_ROUNDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3);
    let bs = brume::bspline::BSpline::new(3).unwrap();
    let table = std::sync::Arc::new(
        brume::patch::PatchTable::build(&bs, brume::fog::DEFAULT_PATCH_N).unwrap(),
    );
    for (n, kind, count) in [
        (512, "dense", 20_000),
        (512, "sparse16", 20_000),
        (512, "zero", 20_000),
        (4096, "sparse16", 2_000),
        (4096, "zero", 2_000),
    ] {
        let mut rng = Lcg(7);
        let mut map = vec![0.0; n * n];
        match kind {
            "dense" => map.iter_mut().for_each(|v| *v = rng.range(0.0, 1.0)),
            "sparse16" => {
                for _ in 0..16 {
                    let k = (rng.f() * (n * n) as f64) as usize % (n * n);
                    map[k] = rng.range(0.5, 1.0);
                }
            }
            _ => {}
        }
        let fm = FogModel::from_fogmap(
            &map,
            n,
            n,
            3,
            LayerExtension::Zero,
            [0.0, 0.0],
            1.0,
            Vertical::new(0.9, 0.0).unwrap(),
        )
        .unwrap();
        let t = std::time::Instant::now();
        let skipping = Exact::new(&fm);
        let built = t.elapsed().as_secs_f64();
        let full = Exact::new(&fm).without_skipping();
        let stated = |skip: bool| {
            let l = Layered::new(
                &fm,
                PatchEval::Table(table.clone()),
                VerticalForm::Corrected,
                None,
                f64::INFINITY,
                None,
            )
            .unwrap();
            if skip {
                l
            } else {
                l.without_skipping()
            }
        };
        let t = std::time::Instant::now();
        let stated_skip = stated(true);
        let built_stated = t.elapsed().as_secs_f64();
        let stated_full = stated(false);
        println!(
            "REPORT skip {n}² {kind}: Exact::new (cache + skip data) built in {built:.3} s, \
             Layered::new (occupancy) in {built_stated:.3} s"
        );
        for (where_, y) in [("y=10000", 10_000.0), ("in-fog", 0.5)] {
            let rays: Vec<Ray> = (0..count)
                .map(|_| {
                    let z = rng.range(0.0, n as f64);
                    Ray::new(
                        glam::DVec3::new(-1.0, y, z),
                        glam::DVec3::new(1.0, rng.range(-1e-3, 1e-3), rng.range(-0.2, 0.2)),
                        n as f64 + 2.0,
                        0,
                    )
                    .unwrap()
                })
                .collect();
            for r in &rays {
                let (a, b) = (skipping.optical_depth(r), full.optical_depth(r));
                assert_eq!(a.to_bits(), b.to_bits(), "{r:?}");
                let (a, b) = (stated_skip.optical_depth(r), stated_full.optical_depth(r));
                assert_eq!(a.to_bits(), b.to_bits(), "{r:?}");
            }
            let (miss, hit): (Vec<Ray>, Vec<Ray>) = rays
                .iter()
                .cloned()
                .partition(|r| full.optical_depth(r) == 0.0);
            let mut groups = vec![("all", &rays)];
            if where_ == "in-fog" && kind == "sparse16" {
                groups.push(("no density met", &miss));
                groups.push(("density met", &hit));
            }
            for (group, rs) in groups {
                if rs.is_empty() {
                    continue;
                }
                let label = format!("skip {n}² {kind} {where_} {group} ({} rays)", rs.len());
                interleaved(
                    &format!("{label} exact"),
                    &[("full", &full), ("skip", &skipping)],
                    rs,
                    rounds,
                );
                interleaved(
                    &format!("{label} as-stated"),
                    &[("full", &stated_full), ("skip", &stated_skip)],
                    rs,
                    rounds,
                );
            }
        }
    }
}
