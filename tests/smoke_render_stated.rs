//! The stated renderer's march generic over `brume::real::Real` (render::stated, for error
//! budgets): the f64
//! instantiation against the pre-change march, the emulated f32 march against an independent
//! plain-f32 re-implementation, and the render budget's coverage.

mod support;

use brume::io::{read_npy, write_npy, Dtype};
use brume::smoke::render::{render_emulated, render_scene, GpuEmulation, RenderMethod, Renderer};
use brume::smoke::{InjectMode, Layout, Sampler, Scene};
use std::path::{Path, PathBuf};

fn fixture(name: &str, w: u32, h: u32) -> Scene {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/smoke");
    let mut sc = Scene::load(&root.join(name)).unwrap();
    sc.camera = sc.camera.clone().map(|mut c| {
        c.width = w;
        c.height = h;
        c
    });
    sc
}

fn flat(i: &brume::smoke::render::Image) -> Vec<f64> {
    i.radiance.iter().flat_map(|p| p.to_array()).collect()
}

/// The renders recorded in fixtures/recorded/smoke_march_prechange.npy: the particles (trilinear and
/// nearest) and the teapot box, 16×12 pixels, Stated and Corrected, and the stated render
/// under three f64-march emulations (f16 storage, f32 + FMA sweep, 8-bit weights).
fn prechange_renders() -> Vec<f64> {
    let mut out = Vec::new();
    let mut near = fixture("fig12_4_particles.toml", 16, 12);
    near.sampler = Sampler::Nearest;
    let scenes = [
        fixture("fig12_4_particles.toml", 16, 12),
        near,
        fixture("teapot_box.toml", 16, 12),
    ];
    for sc in &scenes {
        for m in [RenderMethod::Stated, RenderMethod::Corrected] {
            out.extend(flat(&render_scene(sc, Layout::Xyz, m, 1).unwrap()));
        }
        let mut pt = sc.clone();
        pt.inject_mode = InjectMode::Point;
        for em in support::single_knob_emulations() {
            out.extend(flat(&render_emulated(&pt, em).unwrap()));
        }
    }
    out
}

fn prechange_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/recorded/smoke_march_prechange.npy")
}

/// Writes fixtures/recorded/smoke_march_prechange.npy. Run once, on the code *before* the march
/// became generic: `cargo test --release --test smoke_render_stated -- --ignored record`.
#[test]
#[ignore]
fn record_prechange_renders() {
    let v = prechange_renders();
    write_npy(&prechange_path(), &[v.len()], &v, Dtype::F64).unwrap();
}

/// Reference: the renders of the march as it was before it became generic over `Real` (a
/// plain-f64 sample loop), recorded by that code. The f64 instantiation
/// must reproduce every value bit for bit, for both marchers and every f64-march emulation.
#[test]
fn march_f64_instantiation_equals_prechange_f64_march() {
    let before = read_npy(&prechange_path()).unwrap();
    let now = prechange_renders();
    assert_eq!(before.shape, vec![now.len()]);
    assert!(before.data.iter().filter(|v| **v != 0.0).count() > 2000);
    for (k, (a, b)) in now.iter().zip(&before.data).enumerate() {
        assert_eq!(a.to_bits(), b.to_bits(), "value {k}: {a} vs {b}");
    }
}

const SIMPLE: &str = r#"
# one Gaussian puff lit by one point light, nearest sampler, no meshes
[volume]
min = [-1.0, -1.0, -1.0]
max = [1.0, 1.0, 1.0]
extinction_resolution = [24, 24, 24]
occlusion_resolution = [24, 24, 24]

[[rbf]]
center = [0.1, 0.0, -0.05]
density = 4.0
inverse_width = 5.0

[[light]]
position = [0.6, 0.5, 0.7]
intensity = [1.0, 0.8, 0.6]

[camera]
position = [0.0, 0.0, 3.0]
target = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
fov = 40.0
resolution = [16, 12]

[render]
step = 0.05
sampler = "nearest"
"#;

/// Nearest fetch, written directly in f32: the cell containing `p` (half-open), 0 outside.
fn fetch_f32(g: &brume::grid::Grid3<f64>, p: [f32; 3]) -> f32 {
    let mut c = [0usize; 3];
    for a in 0..3 {
        let h = ((g.max[a] - g.min[a]) / g.dims[a] as f64) as f32;
        let u = (p[a] - g.min[a] as f32) / h;
        if !(u >= 0.0) || !(p[a] < g.max[a] as f32) {
            return 0.0;
        }
        c[a] = (u.floor() as usize).min(g.dims[a] - 1);
    }
    g.data[g.index(c[0], c[1], c[2])] as f32
}

/// An independent plain-f32 stated march (Algorithm 13 as pinned down in src/smoke/render.rs:
/// samples t_k = (k + `offset`)·Δ, k = 0 … ⌊D/Δ⌋, D the box exit; ρ accumulated before the
/// exponential; radiance += ρ·J·|X − S|⁻²·e^{−Σρ − τ}), in native f32 with `libm::expf`, one
/// light, nearest sampler, no meshes, no empty-space skipping (every sample is evaluated,
/// those outside the box read 0). The EV and OPV are the oracle's (f64, rounded to f32 at
/// each fetch, as the emulation does).
fn plain_f32_render(sc: &Scene, offset: f32) -> Vec<f64> {
    let setup = brume::smoke::render::Setup::new(sc, Layout::Xyz).unwrap();
    let prep = brume::smoke::render::StatedRenderer::new(setup).unwrap();
    let cam = sc.camera().unwrap();
    let (ev, opv) = (&prep.setup.ev.density, &prep.opv[0]);
    let l = sc.lights[0];
    let lp = l.position.to_array().map(|v| v as f32);
    let j = l.intensity.map(|v| v as f32);
    let dt = sc.step as f32;
    let (bmin, bmax) = (sc.volume.min, sc.volume.max);
    let mut out = Vec::new();
    for y in 0..cam.height {
        for x in 0..cam.width {
            let (o, d) = cam.pixel_ray(x, y);
            // the box exit, by slabs (f64)
            let mut t1 = f64::INFINITY;
            for a in 0..3 {
                if d[a] != 0.0 {
                    let ta = (bmin[a] - o[a]) / d[a];
                    let tb = (bmax[a] - o[a]) / d[a];
                    t1 = t1.min(ta.max(tb));
                }
            }
            let (of, df) = (
                o.to_array().map(|v| v as f32),
                d.to_array().map(|v| v as f32),
            );
            let nb = ((t1 as f32) / dt).floor() as u64;
            let mut dens = 0.0f32;
            let mut rad = [0.0f32; 3];
            for k in 0..=nb {
                let t = (k as f32 + offset) * dt;
                let p = [of[0] + t * df[0], of[1] + t * df[1], of[2] + t * df[2]];
                let rho = fetch_f32(ev, p);
                dens += rho;
                let occ = fetch_f32(opv, p);
                let (dx, dy, dz) = (p[0] - lp[0], p[1] - lp[1], p[2] - lp[2]);
                let att = 1.0 / (dx * dx + dy * dy + dz * dz);
                let e = libm::expf(-dens - occ);
                for c in 0..3 {
                    rad[c] += rho * j[c] * att * e;
                }
            }
            out.extend(rad.map(|v| v as f64));
        }
    }
    out
}

fn simple_scene(dir: &Path) -> (PathBuf, Scene) {
    let path = dir.join("simple.toml");
    std::fs::write(&path, SIMPLE).unwrap();
    let mut sc = Scene::load(&path).unwrap();
    sc.inject_mode = InjectMode::Point;
    (path, sc)
}

/// Reference: [`plain_f32_render`], a second implementation of the stated march written
/// directly in f32 (own fetch, own box exit, no skipping, `libm::expf`), against the library's
/// `render_emulated` with the march in `Gpu32<false, false>` (`Arith::F32`). Both round
/// the same f64 volumes to f32; they may differ by the rounding of exp (`libm::expf` vs the
/// correctly rounded emulation: ≤ 1 ulp per sample, propagated through the sum) and by box
/// boundary samples (the puff is ~1e-9 of its peak at the box faces). Bound: |Δ| ≤ 1e-6·|v|
/// (≈ 8 f32 ulps) + 2⁻²⁰·1e-6·peak per element; seen: 1.5e-7 relative (the f32 march differs
/// from the f64 one by up to 5e-7·peak on this scene).
#[test]
fn gpu32_march_matches_plain_f32_stated_march_on_one_puff() {
    let dir = tempfile::tempdir().unwrap();
    let (_, sc) = simple_scene(dir.path());
    let plain = plain_f32_render(&sc, 0.0);
    let em = GpuEmulation {
        march: brume::real::Arith::F32,
        ..GpuEmulation::ORACLE
    };
    let lib = flat(&render_emulated(&sc, em).unwrap());
    let f64m = flat(&render_emulated(&sc, GpuEmulation::ORACLE).unwrap());
    let peak = f64m.iter().cloned().fold(0.0, f64::max);
    assert!(peak > 0.0);
    let (mut worst, mut f32_vs_f64) = (0.0f64, 0.0f64);
    for i in 0..lib.len() {
        let d = (plain[i] - lib[i]).abs();
        worst = worst.max(d / lib[i].abs().max(1e-300));
        assert!(
            d <= 1e-6 * lib[i].abs() + 1e-6 * peak / 1048576.0,
            "element {i}: plain f32 {} vs Gpu32 {} (f64 {})",
            plain[i],
            lib[i],
            f64m[i]
        );
        f32_vs_f64 = f32_vs_f64.max((lib[i] - f64m[i]).abs());
    }
    eprintln!(
        "plain f32 vs Gpu32 march: worst relative {worst:.3e}; f32 vs f64 march max |Δ| {f32_vs_f64:.3e} (peak {peak:.3e})"
    );
    assert!(f32_vs_f64 > 0.0, "the f32 march differs from the f64 one");
}

/// `brume budget SCENE --quantity render` on the one-puff scene: the independent plain-f32
/// march ([`plain_f32_render`], what a faithful f32 shader computes) lands inside the map at
/// every element, while the same march with its samples shifted by half a step (a bug a GPU
/// port could have) lands outside it.
#[test]
fn plain_f32_march_is_within_the_render_budget_half_step_offset_is_not() {
    let dir = tempfile::tempdir().unwrap();
    let (path, sc) = simple_scene(dir.path());
    let out = dir.path().join("b");
    support::run_ok(&[
        &"--quiet",
        &"budget",
        &path,
        &"--quantity",
        &"render",
        &"--out",
        &out,
    ]);
    let map = read_npy(&out.join("budget.npy")).unwrap();
    let json: serde_json::Value = brume::io::read_json(&out.join("budget.json")).unwrap();
    let text = json.to_string();
    for name in [
        "f32 march",
        "f32 + FMA + fast exp/rcp march",
        "f16 + f32 FMA sweep and march",
    ] {
        assert!(text.contains(name), "{name} missing from {text}");
    }
    let oracle = flat(&render_emulated(&sc, GpuEmulation::ORACLE).unwrap());
    assert_eq!(map.data.len(), oracle.len());
    let good = plain_f32_render(&sc, 0.0);
    let bad = plain_f32_render(&sc, 0.5);
    let mut over = 0;
    for i in 0..oracle.len() {
        let d = (good[i] - oracle[i]).abs();
        assert!(
            d <= map.data[i],
            "element {i}: |Δ| {d} > budget {}",
            map.data[i]
        );
        over += ((bad[i] - oracle[i]).abs() > map.data[i]) as usize;
    }
    eprintln!(
        "half-step offset: {over} of {} elements over the budget",
        oracle.len()
    );
    assert!(
        over > oracle.len() / 4,
        "only {over} elements over the budget"
    );
}

/// The emulated march (`Gpu32<true, true>`, whose fast exp/rcp jitter is keyed by the
/// argument's bits, not by the thread) is bit-identical with 1 and 3 rayon threads; and
/// `StatedRenderer::stated_radiance_in` at f64 is the stated renderer's radiance. (That only
/// the stated renderer offers it — formerly a run-time refusal — is now a type error, checked
/// by the `compile_fail` example on `stated_radiance_in`; here: a corrected build is not it.)
#[test]
fn emulated_march_is_bit_identical_across_thread_counts_and_checks_its_method() {
    let dir = tempfile::tempdir().unwrap();
    let (_, sc) = simple_scene(dir.path());
    let em = GpuEmulation {
        march: brume::real::Arith::F32FmaApprox,
        storage: Dtype::F16,
        ..GpuEmulation::ORACLE
    };
    let run = |n: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap();
        pool.install(|| flat(&render_emulated(&sc, em).unwrap()))
    };
    let (a, b) = (run(1), run(3));
    assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()));
    let corrected = RenderMethod::Corrected.build(&sc, Layout::Xyz).unwrap();
    assert_eq!(corrected.method(), RenderMethod::Corrected);
    let (o, d) = sc.camera().unwrap().pixel_ray(8, 6);
    let setup = brume::smoke::render::Setup::new(&sc, Layout::Xyz).unwrap();
    let prep = brume::smoke::render::StatedRenderer::new(setup).unwrap();
    assert_eq!(prep.method(), RenderMethod::Stated);
    assert_eq!(prep.stated_radiance_in::<f64>(o, d), prep.radiance(o, d));
}
