//! Smoke (ch. 12) benchmarks: Tables 12.1–12.3 re-created as time per stage, and the large
//! propagation comparisons.
//!
//! `cargo bench --bench smoke` runs the criterion groups (table12_1, table12_2, table12_3).
//! The two large measurements run outside criterion (one run each is tens of seconds) and are
//! selected by an environment variable, each in its own process so that its peak RSS is its
//! own:
//! - `BRUME_SMOKE_BIG=ratio128 cargo bench --bench smoke`: 128³, 8 lights at cell centres:
//!   sweep vs flag-aware ping-pong vs exact DDA over all cells (medians of repeated runs for the
//!   fast ones), with the errors;
//! - `BRUME_SMOKE_BIG=skip128 cargo bench --bench smoke`: 128³, empty-region skipping of the
//!   sweep against the unskipped sweep, same run, bit-identical outputs checked;
//! - `BRUME_SMOKE_BIG=skipview cargo bench --bench smoke`: view-ray empty-space skipping
//!   (none / bbox + per-cell / bbox + per-cell + bricks), same run, bit-identical images checked;
//! - `BRUME_SMOKE_BIG=exact10k cargo bench --bench smoke`: the exact reference at 10 000 RBFs,
//!   time per pixel of the naive RBF sums, the absorbed-term sums (same bits, checked) and the
//!   indexed sums of `ExactRenderer::new` (within the tolerance of the naive, checked);
//! - `BRUME_SMOKE_BIG=cullindex cargo bench --bench smoke`: the exact reference's cull through
//!   the scene's BVH (`ExactRenderer::new`) against the cull over all Gaussians
//!   (`without_cull_index`), same run, bit-identical pixels checked, CPU time per pixel on a
//!   10 000-RBF scene whose view mostly misses the puffs;
//! - `BRUME_SMOKE_BIG=mem256 cargo bench --bench smoke`: 256³, 8 lights through the sweep with
//!   f32 storage, four lights at a time, peak RSS from /proc/self/status (VmHWM).

use brume::grid::Grid3;
use brume::smoke::inject::inject;
use brume::smoke::model::Rbf;
use brume::smoke::optical_depth::dda;
use brume::smoke::propagate::{
    propagate_pingpong, OccupiedCells, Propagation, Propagator, SharedExtinction,
};
use brume::smoke::render::{render, ExactRenderer, RenderMethod, Renderer, Setup};
use brume::smoke::{InjectMode, Layout, Scene};
use criterion::{criterion_group, BenchmarkId, Criterion};
use glam::DVec3;
use std::path::Path;
use std::time::{Duration, Instant};

#[path = "support/cpu_time.rs"]
mod cpu_time;
use cpu_time::thread_cpu_s;

fn scene_text(n: usize, lights: usize, rbfs: usize, img: [u32; 2]) -> String {
    let mut t = format!(
        "[volume]\nmin = [-1, -1, -1]\nmax = [1, 1, 1]\nextinction_resolution = [{n}, {n}, {n}]\n\
         occlusion_resolution = [{n}, {n}, {n}]\n[camera]\nposition = [0, 0, 3]\ntarget = [0, 0, 0]\n\
         up = [0, 1, 0]\nfov = 40\nresolution = [{}, {}]\n[render]\nstep = {}\n",
        img[0],
        img[1],
        1.0 / n as f64
    );
    let mut g = brume::num::rng::Lcg(1);
    let mut r = || g.range(-1.0, 1.0);
    for i in 0..rbfs {
        let (c, w) = if rbfs == 1 {
            ([0.0; 3], 2.0)
        } else {
            ([0.7 * r(), 0.7 * r(), 0.7 * r()], 8.0 + 4.0 * r())
        };
        let _ = i;
        t += &format!(
            "[[rbf]]\ncenter = [{}, {}, {}]\ndensity = 2.0\ninverse_width = {w}\n",
            c[0], c[1], c[2]
        );
    }
    for l in 0..lights {
        let a = l as f64 * 1.3;
        t += &format!(
            "[[light]]\nposition = [{}, 0.6, {}]\nintensity = 1\n",
            0.6 * a.cos(),
            0.6 * a.sin()
        );
    }
    t
}

/// Table 12.1: volume size × lights, static geometry (none), dynamic lights and medium: time
/// per stage (inject, propagate all lights, render 128×96 stated).
fn table12_1(c: &mut Criterion) {
    let mut g = c.benchmark_group("table12_1");
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(2));
    for n in [24, 32, 40, 64, 80] {
        for lights in [1, 2, 4] {
            let sc =
                Scene::parse(&scene_text(n, lights, 1, [128, 96]), Path::new("b.toml")).unwrap();
            let id = format!("{n}^3/{lights}L");
            if lights == 1 {
                g.bench_function(BenchmarkId::new("inject", &id), |b| {
                    b.iter(|| brume::smoke::extinction_volume(&sc, Layout::Xyz).unwrap())
                });
            }
            let ev = brume::smoke::extinction_volume(&sc, Layout::Xyz).unwrap();
            g.bench_function(BenchmarkId::new("propagate", &id), |b| {
                b.iter(|| {
                    Propagator::new(Propagation::Stated)
                        .volumes(&brume::smoke::SceneLights::new(&sc, &ev).unwrap(), None)
                        .unwrap()
                })
            });
            let prep = RenderMethod::Stated.build(&sc, Layout::Xyz).unwrap();
            g.bench_function(BenchmarkId::new("render128x96", &id), |b| {
                b.iter(|| render(prep.as_ref(), 1, None))
            });
        }
    }
    g.finish();
}

/// Table 12.2: number of RBFs injected into a 32³ EV (the footprint sweep), 1 light.
fn table12_2(c: &mut Criterion) {
    let mut g = c.benchmark_group("table12_2");
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(2));
    for n in [1, 10, 50, 100, 500, 1000, 5000, 10000] {
        let sc = Scene::parse(&scene_text(32, 1, n, [16, 16]), Path::new("b.toml")).unwrap();
        g.bench_function(BenchmarkId::new("inject32", n), |b| {
            b.iter(|| {
                inject(
                    &sc.rbfs,
                    [32; 3],
                    sc.volume.min,
                    sc.volume.max,
                    InjectMode::Point,
                    1e-6,
                )
            })
        });
    }
    g.finish();
}

/// Table 12.3: the teapot in the Cornell box, one light, one large RBF: all dynamic
/// (voxelise + inject + propagate), dynamic light & medium (inject + propagate), rendering only
/// (128×96 stated).
fn table12_3(c: &mut Criterion) {
    let mut g = c.benchmark_group("table12_3");
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(2));
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/smoke");
    let base = std::fs::read_to_string(root.join("teapot_box.toml")).unwrap();
    let meshes = {
        let sc = Scene::load(&root.join("teapot_box.toml")).unwrap();
        brume::smoke::mesh::load_scene_meshes(&sc).unwrap()
    };
    for n in [24, 32, 40, 64, 80] {
        let text = base
            .replace("[40, 40, 40]", &format!("[{n}, {n}, {n}]"))
            .replace("[48, 48]", "[128, 96]");
        let sc = Scene::parse(&text, &root.join("teapot_box.toml")).unwrap();
        g.bench_function(BenchmarkId::new("all_dynamic", n), |b| {
            b.iter(|| {
                let ev = brume::smoke::extinction_volume(&sc, Layout::Xyz).unwrap();
                Propagator::new(Propagation::Stated)
                    .volumes(&brume::smoke::SceneLights::new(&sc, &ev).unwrap(), None)
                    .unwrap()
            })
        });
        let vox = brume::smoke::voxelise::voxelise_scene(
            &sc,
            &meshes,
            [n; 3],
            brume::smoke::voxelise::Mode::Conservative,
        );
        g.bench_function(BenchmarkId::new("dynamic_light_medium", n), |b| {
            b.iter(|| {
                let (mut ev, _) = brume::smoke::medium_volume(&sc, Layout::Xyz).unwrap();
                for (d, v) in ev.data.iter_mut().zip(&vox.density.data) {
                    *d += v;
                }
                Propagator::new(Propagation::Stated)
                    .run(&ev, sc.lights[0].position)
                    .unwrap()
            })
        });
        let prep = RenderMethod::Stated.build(&sc, Layout::Xyz).unwrap();
        g.bench_function(BenchmarkId::new("render_only128x96", n), |b| {
            b.iter(|| render(prep.as_ref(), 1, None))
        });
    }
    g.finish();
}

criterion_group!(benches, table12_1, table12_2, table12_3);

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn big_medium_rbfs() -> Vec<Rbf> {
    (0..20)
        .map(|i| {
            let a = i as f64 * 0.7;
            Rbf {
                center: DVec3::new(0.5 * a.cos(), 0.3 * (a * 1.7).sin(), 0.5 * a.sin()),
                density: 3.0,
                inverse_width: 4.0,
            }
        })
        .collect()
}

/// The RBFs injected into an n³ extinction volume over [−1, 1]³ (point samples, cut-off 1e-6).
fn unit_box_ev(rbfs: &[Rbf], n: usize) -> Grid3<f64> {
    inject(
        rbfs,
        [n; 3],
        DVec3::splat(-1.0),
        DVec3::splat(1.0),
        InjectMode::Point,
        1e-6,
    )
    .ev
}

fn big_medium(n: usize) -> Grid3<f64> {
    let rbfs = big_medium_rbfs();
    let mut ev = unit_box_ev(&rbfs, n);
    for v in ev.data.iter_mut() {
        *v += 0.2; // a thin fog everywhere, so no cell is empty
    }
    ev
}

fn lights_at_centres(k: &Grid3<f64>, n: usize) -> Vec<DVec3> {
    let cells = [
        [n / 4, n / 4, n / 4],
        [3 * n / 4, n / 4, n / 4],
        [n / 4, 3 * n / 4, n / 4],
        [n / 4, n / 4, 3 * n / 4],
        [3 * n / 4, 3 * n / 4, n / 4],
        [3 * n / 4, n / 4, 3 * n / 4],
        [n / 4, 3 * n / 4, 3 * n / 4],
        [n / 2, n / 2, n / 2],
    ];
    cells
        .iter()
        .map(|c| k.cell_center(c[0], c[1], c[2]))
        .collect()
}

fn ratio128() {
    let n = 128;
    let k = big_medium(n);
    let lights = lights_at_centres(&k, n);
    let t = Instant::now();
    let mut sweep_runs = Vec::new();
    let mut sweep = Vec::new();
    for _ in 0..3 {
        let t0 = Instant::now();
        sweep = lights
            .iter()
            .map(|&l| Propagator::new(Propagation::Stated).run(&k, l).unwrap())
            .collect::<Vec<_>>();
        sweep_runs.push(t0.elapsed().as_secs_f64());
    }
    let t0 = Instant::now();
    for (i, &l) in lights.iter().enumerate() {
        let v = brume::smoke::propagate::propagate_manhattan(&k, l, Propagation::Stated).unwrap();
        assert_eq!(v.data, sweep[i].data);
    }
    let manh = t0.elapsed().as_secs_f64();
    let mut par_runs = Vec::new();
    for _ in 0..3 {
        let t0 = Instant::now();
        let v = Propagator::new(Propagation::Stated)
            .volumes(&SharedExtinction::new(&k, &lights).unwrap(), None)
            .unwrap();
        par_runs.push(t0.elapsed().as_secs_f64());
        assert_eq!(v[7].data, sweep[7].data);
    }
    let corrected: Vec<Grid3<f64>> = lights
        .iter()
        .map(|&l| Propagator::new(Propagation::Corrected).run(&k, l).unwrap())
        .collect();
    let t0 = Instant::now();
    let mut passes = 0;
    for (i, &l) in lights.iter().enumerate() {
        let (p, np) = propagate_pingpong(&k, l, Propagation::Stated).unwrap();
        passes += np;
        assert_eq!(p.data, sweep[i].data, "ping-pong differs from the sweep");
    }
    let pingpong = t0.elapsed().as_secs_f64();
    // exact DDA from every cell centre to every light
    let t0 = Instant::now();
    let [_, ny, nz] = k.dims;
    let mut exact: Vec<Vec<f64>> = Vec::new();
    for &l in &lights {
        use rayon::prelude::*;
        exact.push(
            (0..k.data.len())
                .into_par_iter()
                .map(|f| dda(&k, k.cell_center(f / (ny * nz), (f / nz) % ny, f % nz), l))
                .collect(),
        );
    }
    let dda_t = t0.elapsed().as_secs_f64();
    let err = |v: &[Grid3<f64>]| {
        let (mut mx, mut sum, mut cnt) = (0.0f64, 0.0, 0usize);
        for (g, e) in v.iter().zip(&exact) {
            for (a, b) in g.data.iter().zip(e) {
                if *b > 1e-12 {
                    let r = (a - b).abs() / b;
                    mx = mx.max(r);
                    sum += r;
                    cnt += 1;
                }
            }
        }
        (mx, sum / cnt as f64)
    };
    let s = median(sweep_runs.clone());
    let (es_max, es_mean) = err(&sweep);
    let (ec_max, ec_mean) = err(&corrected);
    println!(
        "ratio128: 128^3, 8 lights at cell centres, {} threads",
        rayon::current_num_threads()
    );
    let sp = median(par_runs.clone());
    println!("  sweep shell by shell in Manhattan order (1 thread), 8 lights: {manh:.3} s");
    println!("  sweep (flag-aware), 8 lights one after the other (1 thread): median {s:.3} s of {sweep_runs:?}");
    println!("  sweep (flag-aware), 8 lights in parallel (Propagator::volumes): median {sp:.3} s of {par_runs:?}");
    println!("  ping-pong (flag-aware, {passes} passes in all), 8 lights: {pingpong:.3} s  -> ratio {:.1}x (vs parallel sweep {:.1}x)", pingpong / s, pingpong / sp);
    println!(
        "  exact DDA over all cells, 8 lights: {dda_t:.3} s  -> ratio {:.1}x",
        dda_t / s
    );
    println!("  as-stated vs exact DDA: max rel {es_max:.4}, mean rel {es_mean:.4}");
    println!("  corrected vs exact DDA: max rel {ec_max:.4}, mean rel {ec_mean:.4}");
    println!("  total {:.1} s", t.elapsed().as_secs_f64());
}

/// Empty-region skipping of the sweep: 128³, the 20 RBFs of [`big_medium`] without its fog
/// (so the medium, cut off at 1e-6, fills only part of the box), 8 lights: four in the empty
/// corners of the box, two on the medium's edge region, two inside it. Per light, the median of
/// three runs of the sweep with the occupancy table (built once, timed apart) and without.
fn skip128() {
    let n = 128;
    // the 20 RBFs of big_medium, narrower and gathered around (0.2, 0.1, 0.2)
    let rbfs: Vec<Rbf> = big_medium_rbfs()
        .into_iter()
        .map(|r| Rbf {
            center: 0.6 * r.center + DVec3::new(0.2, 0.1, 0.2),
            inverse_width: 8.0,
            ..r
        })
        .collect();
    let k = unit_box_ev(&rbfs, n);
    let occupied = k.data.iter().filter(|v| **v != 0.0).count();
    println!(
        "skip128: 128^3, 20 RBFs (no fog, narrower, off-centre), {:.1} % of cells occupied, {} threads, flag-aware",
        100.0 * occupied as f64 / k.data.len() as f64,
        rayon::current_num_threads()
    );
    let c = |i: usize, j: usize, kk: usize| k.cell_center(i, j, kk);
    let lights = [
        ("corner -x-y-z", c(2, 2, 2)),
        ("corner +x+y+z", c(125, 125, 125)),
        ("corner +x-y+z", c(125, 2, 125)),
        ("face -y", c(64, 3, 64)),
        ("top +y", c(64, 118, 64)),
        ("side +x", c(110, 64, 64)),
        ("inside", c(64, 64, 64)),
        ("inside off-centre", c(80, 60, 70)),
    ];
    // one table for all the lights (as Propagator::volumes shares it), timed separately
    let t0 = Instant::now();
    let occ = OccupiedCells::of(&k);
    let t_occ = t0.elapsed().as_secs_f64();
    let (mut tot_s, mut tot_u) = (0.0, 0.0);
    println!("| light | skipped cells | unskipped (s) | skipped (s) | ratio |");
    for (name, l) in lights {
        let (mut ts, mut tu) = (Vec::new(), Vec::new());
        let mut res = None;
        for _ in 0..3 {
            let t0 = Instant::now();
            let full = Propagator::new(Propagation::Stated)
                .skip_empty(false)
                .run_counted(&k, l)
                .unwrap();
            tu.push(t0.elapsed().as_secs_f64());
            let t0 = Instant::now();
            let mut tau = Vec::new();
            let skipped = Propagator::new(Propagation::Stated)
                .run_into(&k, l, occ.as_ref(), &mut tau)
                .unwrap();
            ts.push(t0.elapsed().as_secs_f64());
            assert!(
                tau.iter()
                    .map(|v| v.to_bits())
                    .eq(full.tau.data.iter().map(|v| v.to_bits())),
                "skipping changed bits ({name})"
            );
            res = Some(skipped);
        }
        let (ms, mu) = (median(ts), median(tu));
        tot_s += ms;
        tot_u += mu;
        println!(
            "| {name} | {:.1} % | {mu:.4} | {ms:.4} | {:.2}x |",
            100.0 * res.unwrap() as f64 / k.data.len() as f64,
            mu / ms
        );
    }
    println!(
        "  all 8 lights: unskipped {tot_u:.3} s, skipped {tot_s:.3} s -> {:.2}x; occupancy table (built once) {t_occ:.4} s -> {:.2}x with it",
        tot_u / tot_s,
        tot_u / (tot_s + t_occ)
    );
}

/// View-ray empty-space skipping: renders with no skipping (baseline), with the bounding box +
/// per-cell test, and with bricks added; medians of 3 runs each, in one run, images asserted
/// bit-identical.
fn skipview() {
    let two = "[volume]\nmin = [-2, -2, -2]\nmax = [2, 2, 2]\nextinction_resolution = [64, 64, 64]\n\
        occlusion_resolution = [64, 64, 64]\n[[rbf]]\ncenter = [1.5, 1.5, 1.5]\ndensity = 5\n\
        inverse_width = 8\n[[rbf]]\ncenter = [-1.5, -1.5, -1.5]\ndensity = 5\ninverse_width = 8\n\
        [[light]]\nposition = [1.5, 1.0, 1.5]\nintensity = 1\n[[light]]\nposition = [-1.5, -1.0, -1.5]\n\
        intensity = 1\n[camera]\nposition = [0, 0, 5]\ntarget = [0, 0, 0]\nup = [0, 1, 0]\nfov = 50\n\
        resolution = [128, 96]\n[render]\nstep = 0.03125\n";
    let fig = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/smoke/fig12_4_particles.toml"),
    )
    .unwrap();
    println!(
        "skipview: {} threads; medians of 3 renders (volumes prepared once)",
        rayon::current_num_threads()
    );
    println!("| scene | method | none (s) | bbox + per-cell (s) | + bricks (s) | per-cell / none | bricks / none | bricks / per-cell |");
    for (name, text) in [
        ("two puffs 64³, 128×96", two.to_string()),
        ("fig12_4 32³, 64×48", fig),
    ] {
        let sc = Scene::parse(&text, Path::new("fixtures/smoke/x.toml")).unwrap();
        for m in [RenderMethod::Stated, RenderMethod::Corrected] {
            let mut times = [0.0f64; 3];
            let mut imgs = Vec::new();
            for (v, slot) in times.iter_mut().enumerate() {
                let mut setup = Setup::new(&sc, Layout::Xyz).unwrap();
                setup.skip_empty = v > 0;
                setup.skip_bricks = v > 1;
                let p = m.build_from(setup).unwrap();
                let mut ts = Vec::new();
                let mut img = None;
                for _ in 0..3 {
                    let t0 = Instant::now();
                    img = Some(render(p.as_ref(), 1, None));
                    ts.push(t0.elapsed().as_secs_f64());
                }
                *slot = median(ts);
                imgs.push(img.unwrap());
            }
            let b = |i: usize| -> Vec<u64> {
                imgs[i]
                    .radiance
                    .iter()
                    .flat_map(|p| p.to_array().map(f64::to_bits))
                    .collect()
            };
            assert!(b(0) == b(1) && b(0) == b(2), "skipping changed bits");
            println!(
                "| {name} | {m:?} | {:.3} | {:.3} | {:.3} | {:.2}x | {:.2}x | {:.2}x |",
                times[0],
                times[1],
                times[2],
                times[0] / times[1],
                times[0] / times[2],
                times[1] / times[2]
            );
        }
    }
}

fn peak_rss_kib() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

fn mem256() {
    let n = 256;
    let k = big_medium(n);
    let lights = lights_at_centres(&k, n);
    let t0 = Instant::now();
    // four lights at a time, each volume narrowed to f32 as soon as it is done
    let vols = std::sync::Mutex::new(vec![Vec::new(); lights.len()]);
    rayon::ThreadPoolBuilder::new()
        .num_threads(4)
        .build()
        .unwrap()
        .install(|| {
            Propagator::new(Propagation::Stated).volumes_each(
                &SharedExtinction::new(&k, &lights).unwrap(),
                None,
                |i, v| {
                    let narrow: Vec<f32> = v.data.iter().map(|&x| x as f32).collect();
                    vols.lock().unwrap()[i] = narrow;
                    Ok::<(), brume::Error>(())
                },
            )
        })
        .unwrap();
    let vols = vols.into_inner().unwrap();
    let t = t0.elapsed().as_secs_f64();
    let rss = peak_rss_kib().unwrap_or(0);
    println!(
        "mem256: 256^3, 8 lights, sweep, f32 storage, 4 lights at a time: {t:.2} s, peak RSS {:.0} MiB ({} volumes)",
        rss as f64 / 1024.0,
        vols.len()
    );
}

/// The as-stated and corrected propagation against the exact DDA through the same EV, by
/// direction from the light (cells exactly on an axis, a face diagonal or the body diagonal
/// through the light's cell) and grid size; the light at the centre of the grid's central cell.
fn errtable() {
    println!("errtable: max (mean) relative error vs exact DDA, medium = 20 RBFs + 0.2 fog");
    println!("| n | method | on-axis | face diagonal | body diagonal |");
    for n in [16, 32, 64, 128] {
        let k = big_medium(n);
        let c = n / 2;
        let l = k.cell_center(c, c, c);
        for (name, m) in [
            ("as stated", Propagation::Stated),
            ("corrected", Propagation::Corrected),
        ] {
            let t = Propagator::new(m).run(&k, l).unwrap();
            let mut row = format!("| {n}³ | {name} |");
            for dir in 0..3 {
                let (mut mx, mut sum, mut cnt) = (0.0f64, 0.0, 0);
                for s in 1..(n - c) {
                    let cells: Vec<[usize; 3]> = match dir {
                        0 => vec![[c + s, c, c], [c - s, c, c], [c, c + s, c], [c, c, c - s]],
                        1 => vec![[c + s, c + s, c], [c - s, c, c - s], [c, c + s, c + s]],
                        _ => vec![
                            [c + s, c + s, c + s],
                            [c - s, c - s, c - s],
                            [c + s, c - s, c + s],
                        ],
                    };
                    for x in cells {
                        let e = dda(&k, k.cell_center(x[0], x[1], x[2]), l);
                        let v = t.data[t.index(x[0], x[1], x[2])];
                        let r = (v - e).abs() / e;
                        mx = mx.max(r);
                        sum += r;
                        cnt += 1;
                    }
                }
                row += &format!(" {mx:.4} ({:.4}) |", sum / cnt as f64);
            }
            println!("{row}");
        }
    }
}

/// The exact single-scattering reference at 10 000 RBFs (a = 20, c = 0.5, centres uniform in
/// [−0.8, 0.8]³ inside the box [−1, 1]³, one light, tolerance 1e-4, 8×8 image): time per pixel
/// (pixel centres, four fixed pixels per iteration) of the naive sums over every culled Gaussian
/// against the absorbed-term sums, A/B in one criterion run, the radiances checked equal bit for
/// bit first.
fn exact10k() {
    let mut t = String::from(
        "[volume]\nmin = [-1, -1, -1]\nmax = [1, 1, 1]\nextinction_resolution = [8, 8, 8]\n\
         occlusion_resolution = [8, 8, 8]\n[camera]\nposition = [0, 0, 3]\ntarget = [0, 0, 0]\n\
         up = [0, 1, 0]\nfov = 40\nresolution = [8, 8]\n[render]\ntolerance = 1e-4\n\
         [[light]]\nposition = [0.3, 0.5, 0.2]\nintensity = 1\n",
    );
    let mut g = brume::num::rng::Lcg(10_000);
    for _ in 0..10_000 {
        let (x, y, z) = (g.range(-0.8, 0.8), g.range(-0.8, 0.8), g.range(-0.8, 0.8));
        t += &format!("[[rbf]]\ncenter = [{x}, {y}, {z}]\ndensity = 0.5\ninverse_width = 20\n");
    }
    let sc = Scene::parse(&t, Path::new("r10k.toml")).unwrap();
    let naive = ExactRenderer::naive(Setup::new(&sc, Layout::Xyz).unwrap());
    let absorbed = ExactRenderer::absorbed(Setup::new(&sc, Layout::Xyz).unwrap());
    let fast = ExactRenderer::new(Setup::new(&sc, Layout::Xyz).unwrap());
    let cam = &fast.setup.camera;
    let rays: Vec<_> = [(1, 1), (3, 4), (4, 4), (6, 2)]
        .iter()
        .map(|&(x, y)| (cam.position, cam.direction(x, y, 0.5, 0.5)))
        .collect();
    let run = |r: &ExactRenderer| -> Vec<[f64; 3]> {
        rays.iter().map(|&(o, d)| r.radiance(o, d)).collect()
    };
    let (a, b, f) = (run(&naive), run(&absorbed), run(&fast));
    let mut worst: f64 = 0.0;
    for ((p, q), r) in a.iter().zip(&b).zip(&f) {
        for c in 0..3 {
            assert_eq!(p[c].to_bits(), q[c].to_bits(), "{p:?} vs {q:?}");
            let rel = (r[c] - p[c]).abs() / p[c];
            assert!(rel <= 1e-4, "indexed {r:?} vs naive {p:?}");
            worst = worst.max(rel);
        }
    }
    println!(
        "exact10k: naive and absorbed radiances of the 4 pixels equal bit for bit: {b:?}; \
         indexed within {worst:e} relative of them"
    );
    let mut c = Criterion::default().configure_from_args();
    let mut grp = c.benchmark_group("exact10k");
    grp.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(10));
    grp.bench_function("naive_4px", |bch| bch.iter(|| run(&naive)));
    grp.bench_function("absorbed_4px", |bch| bch.iter(|| run(&absorbed)));
    grp.bench_function("indexed_4px", |bch| bch.iter(|| run(&fast)));
    grp.finish();
    c.final_summary();
}

fn main() {
    match std::env::var("BRUME_SMOKE_BIG").as_deref() {
        Ok("exact10k") => exact10k(),
        Ok("errtable") => errtable(),
        Ok("ratio128") => ratio128(),
        Ok("mem256") => mem256(),
        Ok("skip128") => skip128(),
        Ok("skipview") => skipview(),
        Ok("cullindex") => cullindex(),
        _ => {
            benches();
            Criterion::default().configure_from_args().final_summary();
        }
    }
}

/// The exact reference's cull through its index against the cull over all Gaussians, one
/// thread, interleaved rounds (`BRUME_SMOKE_ROUNDS`, default 3): 10 000 Gaussians (c = 2,
/// a = 40 or 200) in four puffs of radius 0.12 inside [−1, 1]³, 24×18 pixels of which most
/// miss the puffs, one light: beside the camera (each pixel's light triangle hugs its view
/// ray, so it misses the puffs where the view ray does) or above the box (the triangles sweep
/// through the puffs). The index can only leave out Gaussians whose bound is exactly 0, i.e.
/// farther than ≈ 28.8/a from the triangle (0.72 at a = 40, 0.14 at a = 200). Pixels timed
/// split by whether their radiance is 0 (the view ray meets no density).
fn cullindex() {
    for (a, where_, light) in [
        (40.0, "beside the camera", "[0.3, 0.2, 2.6]"),
        (40.0, "above", "[0.2, 1.6, 0.3]"),
        (200.0, "beside the camera", "[0.3, 0.2, 2.6]"),
    ] {
        println!("REPORT cullindex: a = {a}, light {where_} at {light}");
        cullindex_with(a, light);
    }
}

fn cullindex_with(inverse_width: f64, light: &str) {
    let mut t = format!(
        "[volume]\nmin = [-1, -1, -1]\nmax = [1, 1, 1]\nextinction_resolution = [8, 8, 8]\n\
         occlusion_resolution = [8, 8, 8]\n[camera]\nposition = [0, 0, 3]\ntarget = [0, 0, 0]\n\
         up = [0, 1, 0]\nfov = 50\nresolution = [24, 18]\n[render]\ntolerance = 1e-4\n\
         [[light]]\nposition = {light}\nintensity = 1\n",
    );
    let mut g = brume::num::rng::Lcg(4);
    let puffs = [
        [-0.5, -0.4, 0.1],
        [0.45, 0.3, -0.3],
        [0.0, -0.6, -0.5],
        [0.6, -0.5, 0.4],
    ];
    for i in 0..10_000 {
        let p = puffs[i % 4];
        let (x, y, z) = (
            p[0] + g.range(-0.12, 0.12),
            p[1] + g.range(-0.12, 0.12),
            p[2] + g.range(-0.12, 0.12),
        );
        t += &format!(
            "[[rbf]]\ncenter = [{x}, {y}, {z}]\ndensity = 2\ninverse_width = {inverse_width}\n"
        );
    }
    let sc = Scene::parse(&t, Path::new("puffs10k.toml")).unwrap();
    let built = Instant::now();
    let indexed = ExactRenderer::new(Setup::new(&sc, Layout::Xyz).unwrap());
    let built = built.elapsed().as_secs_f64();
    let plain = ExactRenderer::new(Setup::new(&sc, Layout::Xyz).unwrap()).without_cull_index();
    let cam = &indexed.setup.camera;
    let rays: Vec<(DVec3, DVec3)> = (0..cam.height)
        .flat_map(|y| (0..cam.width).map(move |x| (x, y)))
        .map(|(x, y)| (cam.position, cam.direction(x, y, 0.5, 0.5)))
        .collect();
    let want: Vec<[f64; 3]> = rays.iter().map(|&(o, d)| plain.radiance(o, d)).collect();
    for (k, &(o, d)) in rays.iter().enumerate() {
        let got = indexed.radiance(o, d);
        for c in 0..3 {
            assert_eq!(got[c].to_bits(), want[k][c].to_bits(), "pixel {k}");
        }
    }
    let (dark, lit): (Vec<usize>, Vec<usize>) = (0..rays.len()).partition(|&k| want[k][0] == 0.0);
    let rounds: usize = std::env::var("BRUME_SMOKE_ROUNDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3);
    println!(
        "REPORT cullindex: {} pixels, {} meet no density, index built in {built:.3} s",
        rays.len(),
        dark.len()
    );
    for (group, ks) in [("no density", &dark), ("density", &lit)] {
        if ks.is_empty() {
            continue;
        }
        let mut times = [Vec::new(), Vec::new()];
        for r in 0..rounds {
            for j in 0..2 {
                let which = (j + r) % 2;
                let rr = if which == 0 { &plain } else { &indexed };
                let start = thread_cpu_s();
                for &k in ks.iter() {
                    std::hint::black_box(rr.radiance(rays[k].0, rays[k].1));
                }
                times[which].push((thread_cpu_s() - start) / ks.len() as f64);
            }
        }
        let med = |v: &mut Vec<f64>| {
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        let (p, i) = (med(&mut times[0]), med(&mut times[1]));
        println!(
            "REPORT cullindex {group} ({} pixels, {rounds} rounds, CPU medians): without index \
             {:.1} µs/pixel, with index {:.1} µs/pixel ({:.3}×)",
            ks.len(),
            p * 1e6,
            i * 1e6,
            i / p
        );
    }
}
