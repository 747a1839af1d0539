//! smoke::texture_sampler's 8-bit fixed-point trilinear sampler and smoke::render::emulate, the GPU
//! emulation of the stated render behind its budget (`brume budget SCENE --quantity render`).

mod support;
use brume::grid::Grid3;
use brume::io::{read_npy, Dtype};
use brume::num::rng::Lcg;
use brume::smoke::render::{render_emulated, render_scene, sample, GpuEmulation, RenderMethod};
use brume::smoke::{InjectMode, Layout, Sampler, Scene};
use glam::DVec3;
use std::path::Path;

fn int_volume(seed: u64) -> Grid3<f64> {
    let mut r = Lcg(seed);
    let mut g = Grid3::filled(
        [5, 4, 6],
        DVec3::splat(-1.0),
        DVec3::new(1.0, 0.6, 2.0),
        0.0,
    );
    for v in g.data.iter_mut() {
        *v = (r.f() * 100.0).floor();
    }
    g
}

/// Reference: the 8-bit filter in integer arithmetic — weights α = round(256·f) as integers,
/// Σ over the 8 texels of v·∏(α or 256 − α), divided by 2²⁴. With integer texel values every
/// f64 lerp of the sampler is exact, so the two must agree exactly. Also checks the bound
/// |8-bit − trilinear| ≤ 3·(max v − min v)/512 (each weight off by ≤ 1/512).
#[test]
fn trilinear_8bit_matches_integer_fixed_point_filter_and_error_bound() {
    let g = int_volume(1);
    let h = g.cell_size();
    let (vmin, vmax) = g
        .data
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let mut r = Lcg(2);
    let mut worst: f64 = 0.0;
    for _ in 0..2000 {
        let p = g.min + DVec3::new(r.f(), r.f(), r.f()) * (g.max - g.min);
        let mut lo = [0usize; 3];
        let mut hi = [0usize; 3];
        let mut w = [0i64; 3];
        for a in 0..3 {
            let u = (p[a] - g.min[a]) / h[a] - 0.5;
            let fl = u.floor();
            let n = g.dims[a] as i64;
            lo[a] = (fl as i64).clamp(0, n - 1) as usize;
            hi[a] = (fl as i64 + 1).clamp(0, n - 1) as usize;
            w[a] = ((u - fl) * 256.0).round() as i64;
        }
        let mut acc: i64 = 0;
        for corner in 0..8 {
            let pick = |a: usize| corner >> a & 1 == 1;
            let idx = [0, 1, 2].map(|a| if pick(a) { hi[a] } else { lo[a] });
            let wt: i64 = (0..3)
                .map(|a| if pick(a) { w[a] } else { 256 - w[a] })
                .product();
            acc += wt * g.data[g.index(idx[0], idx[1], idx[2])] as i64;
        }
        let want = acc as f64 / (1u64 << 24) as f64;
        let got = sample(&g, p, Sampler::Trilinear8);
        assert_eq!(got, want, "at {p}");
        let ideal = sample(&g, p, Sampler::Trilinear);
        let e = (got - ideal).abs();
        assert!(e <= 3.0 * (vmax - vmin) / 512.0, "at {p}: {e}");
        worst = worst.max(e / (vmax - vmin));
    }
    eprintln!("8-bit weights: worst |Δ| / range = {worst:.3e} (bound 3/512 = 5.9e-3)");
    // outside the box both read 0; a texel centre reads its texel
    assert_eq!(sample(&g, g.max + DVec3::ONE, Sampler::Trilinear8), 0.0);
    let c = g.cell_center(2, 1, 3);
    assert_eq!(sample(&g, c, Sampler::Trilinear8), g.data[g.index(2, 1, 3)]);
    assert!(Sampler::parse("trilinear-8bit").is_ok());
}

fn fig12_4() -> Scene {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/smoke");
    let mut sc = Scene::load(&root.join("fig12_4_particles.toml")).unwrap();
    // a small image keeps the test fast
    sc.camera = sc.camera.clone().map(|mut c| {
        c.width = 16;
        c.height = 12;
        c
    });
    sc
}

/// Reference: the plain renderer (`render_scene`, Stated, pixel centres) of the point-injected
/// scene; the oracle emulation must be it bit for bit, and each emulated run must differ.
#[test]
fn render_emulated_oracle_is_the_stated_render_and_runs_differ() {
    let mut sc = fig12_4();
    sc.inject_mode = InjectMode::Point;
    let a = render_scene(&sc, Layout::Xyz, RenderMethod::Stated, 1).unwrap();
    let b = render_emulated(&sc, GpuEmulation::ORACLE).unwrap();
    assert_eq!(a, b);
    assert_eq!(sc.sampler, Sampler::Trilinear);
    for em in support::single_knob_emulations() {
        let c = render_emulated(&sc, em).unwrap();
        let d = c
            .radiance
            .iter()
            .zip(&a.radiance)
            .map(|(x, y)| (x[0] - y[0]).abs())
            .fold(0.0, f64::max);
        let peak = a.radiance.iter().map(|x| x[0]).fold(0.0, f64::max);
        assert!(
            d > 0.0 && d < 0.05 * peak,
            "{em:?}: max |Δ| {d} (peak {peak})"
        );
    }
}

/// `brume budget SCENE --quantity render`: the map has the image's shape and bounds
/// safety × |run − oracle| for every run, recomputed here through the library.
#[test]
fn budget_render_map_bounds_every_emulated_run() {
    let dir = tempfile::tempdir().unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/smoke");
    let text = std::fs::read_to_string(root.join("fig12_4_particles.toml"))
        .unwrap()
        .replace("resolution = [64, 48]", "resolution = [16, 12]");
    let scene_path = dir.path().join("s.toml");
    std::fs::write(&scene_path, &text).unwrap();
    let out = dir.path().join("b");
    support::run_ok(&[
        &"--quiet",
        &"budget",
        &scene_path,
        &"--quantity",
        &"render",
        &"--out",
        &out,
    ]);
    let map = read_npy(&out.join("budget.npy")).unwrap();
    let sc = Scene::load(&scene_path).unwrap();
    let cam = sc.camera().unwrap();
    assert_eq!(map.shape, vec![cam.height as usize, cam.width as usize, 3]);
    let json: serde_json::Value = brume::io::read_json(&out.join("budget.json")).unwrap();
    let text = json.to_string();
    for name in ["f16 EV and OPV", "f32 + FMA sweep", "8-bit filter weights"] {
        assert!(text.contains(name), "{name} missing from {text}");
    }
    let oracle = render_emulated(&sc, GpuEmulation::ORACLE).unwrap();
    let f16 = render_emulated(
        &sc,
        GpuEmulation {
            storage: Dtype::F16,
            ..GpuEmulation::ORACLE
        },
    )
    .unwrap();
    let flat = |i: &brume::smoke::render::Image| -> Vec<f64> {
        i.radiance.iter().flat_map(|p| p.to_array()).collect()
    };
    let (r, e) = (flat(&oracle), flat(&f16));
    let mut hit = false;
    for i in 0..r.len() {
        let d = (e[i] - r[i]).abs();
        assert!(
            map.data[i] >= 2.0 * d,
            "element {i}: map {} < 2 × {d}",
            map.data[i]
        );
        hit |= d > 0.0;
    }
    assert!(hit);
}

/// `RayPerturbation::apply` against its closed form: the angle to the unperturbed direction is
/// atan(|across|), the tilt lies along the stated axes (e₁ ⊥ d in the plane of d and the
/// camera's right axis, e₂ = d × e₁), the length is 1 + stretch, and `NONE` is the identity
/// bit for bit.
#[test]
fn ray_perturbation_matches_its_closed_form() {
    use brume::smoke::render::RayPerturbation;
    use glam::DVec3;
    let right = DVec3::new(1.0, 0.0, 0.0);
    for d in [
        DVec3::new(0.0, 0.0, -1.0),
        DVec3::new(0.3, -0.2, -0.9).normalize(),
        DVec3::new(-0.6, 0.5, -0.62).normalize(),
    ] {
        assert_eq!(RayPerturbation::NONE.apply(d, right), d);
        let e1 = (right - right.dot(d) * d).normalize();
        let e2 = d.cross(e1);
        for (across, stretch) in [
            ([1e-6, 0.0], 0.0),
            ([0.0, -2e-6], 0.0),
            ([3e-7, 4e-7], 0.0),
            ([0.0, 0.0], 2.4e-7),
            ([0.0, 0.0], -2.4e-7),
        ] {
            let p = RayPerturbation { across, stretch }.apply(d, right);
            let len = p.length();
            assert!((len - (1.0 + stretch)).abs() < 1e-15, "length {len}");
            let u = p / len;
            let t = (across[0] * across[0] + across[1] * across[1]).sqrt();
            let angle = u.cross(d).length().atan2(u.dot(d));
            assert!(
                (angle - t.atan()).abs() < 1e-15,
                "angle {angle} vs {}",
                t.atan()
            );
            // the tilt's components along e₁ and e₂, relative to the tilt
            if t > 0.0 {
                let off = u - u.dot(d) * d;
                assert!((off.dot(e1) / off.length() - across[0] / t).abs() < 1e-9);
                assert!((off.dot(e2) / off.length() - across[1] / t).abs() < 1e-9);
            }
        }
    }
}
