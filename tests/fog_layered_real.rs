//! The as-stated fog traversal (`thesis`, `exact-patch`: Algorithm 9) generic over
//! `brume::real::Real`.

mod support;

use brume::fog::{
    optical_depth, Culling, Integrator, LayeredOptions, PatchSource, Ray, Scene, VerticalForm,
};
use glam::DVec3;
use std::path::{Path, PathBuf};

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/fog")
}

/// scene16 with another basis / pyramid depth / boundary, written next to a copy of its fogmap.
fn scene(dir: &Path, basis: &str, levels: usize, boundary: &str) -> Scene {
    let text = std::fs::read_to_string(fixtures().join("scene16.toml"))
        .unwrap()
        .replace("basis = \"linear\"", &format!("basis = \"{basis}\""))
        .replace("levels = 0", &format!("levels = {levels}"))
        .replace("boundary = \"zero\"", &format!("boundary = \"{boundary}\""));
    std::fs::copy(fixtures().join("fogmap16.npy"), dir.join("fogmap16.npy")).unwrap();
    let p = dir.join(format!("s_{basis}_{levels}_{boundary}.toml"));
    std::fs::write(&p, text).unwrap();
    Scene::load(&p).unwrap()
}

/// 320 deterministic rays (LCG): random origins around the fog, random directions, plus
/// axis-parallel, grazing (horizontal) and vertical ones.
fn rays() -> Vec<Ray> {
    let mut lcg = brume::num::rng::Lcg(0x2545_f491_4f6c_dd1d);
    let mut u = || lcg.f();
    let mut v = Vec::new();
    for i in 0..320 {
        let o = DVec3::new(-4.0 + 24.0 * u(), 0.1 + 3.0 * u(), -4.0 + 24.0 * u());
        let d = match i % 8 {
            0 => DVec3::new(1.0, 0.0, 0.0),
            1 => DVec3::new(0.0, -0.0, -1.0),
            2 => DVec3::new(u() - 0.5, 0.0, u() - 0.5),
            3 => DVec3::new(0.0, -1.0, 0.0),
            _ => DVec3::new(u() - 0.5, -0.6 * u(), u() - 0.5),
        };
        let t_max = if i % 5 == 0 {
            f64::INFINITY
        } else {
            2.0 + 30.0 * u()
        };
        v.push(Ray::new(o, d, t_max, i).unwrap());
    }
    v
}

/// The configurations checked: (scene basis, levels, boundary, integrator, vertical, d_ref).
const CONFIGS: [(&str, usize, &str, &str, &str, Option<f64>); 6] = [
    ("linear", 0, "zero", "thesis", "fixed", None),
    ("linear", 0, "zero", "thesis", "stated", None),
    ("linear", 2, "zero", "thesis", "fixed", Some(12.0)),
    ("quadratic", 2, "periodic", "thesis", "fixed", None),
    ("quadratic", 1, "zero", "exact-patch", "fixed", None),
    ("haar", 2, "zero", "exact-patch", "exact", Some(8.0)),
];

fn run_configs(dir: &Path) -> Vec<f64> {
    let rays = rays();
    let mut out = Vec::new();
    for (basis, levels, boundary, name, vertical, d_ref) in CONFIGS {
        let sc = scene(dir, basis, levels, boundary);
        let culling = Culling::optional(d_ref, d_ref.map(|_| 0.5)).unwrap();
        let vertical = VerticalForm::parse(vertical).unwrap();
        let o = LayeredOptions::new(vertical, culling, None, None);
        let integ = Integrator::with_options(name.parse().unwrap(), o, PatchSource::default(), 0.0)
            .unwrap();
        out.extend(optical_depth(&sc, &rays, &integ).unwrap());
    }
    out
}

/// `Layered::walk_in::<f64>` (the traversal generic over `Real`) against the output of the
/// traversal as it was before it became generic (the plain-f64 `Layered::trace` of commit
/// 7055e47), recorded in fixtures/recorded/fog_layered_prechange.npy by that code on these 320
/// rays × 6 configurations (table and exact patches, stated/fixed/exact vertical forms, 1–3 levels,
/// culling, zero and periodic boundaries). Bit-for-bit: the f64 instantiation must not change
/// a single result.
#[test]
fn layered_f64_instantiation_equals_prechange_f64_traversal() {
    let dir = tempfile::tempdir().unwrap();
    let now = run_configs(dir.path());
    let p =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/recorded/fog_layered_prechange.npy");
    let before = brume::io::read_npy(&p).unwrap();
    assert_eq!(before.shape, vec![CONFIGS.len(), 320]);
    assert!(before.data.iter().filter(|v| **v != 0.0).count() > 1000);
    for (k, (a, b)) in now.iter().zip(&before.data).enumerate() {
        assert_eq!(
            a.to_bits(),
            b.to_bits(),
            "config {:?} ray {}: {a} vs {b}",
            CONFIGS[k / 320],
            k % 320
        );
    }
}

/// `exp_affine::exp_affine_integral_in::<f64>` (the generic ∫ρ^Y) against `expint::piece_integral`
/// with the constant polynomial 1 (the f64 kernel the traversal used before): bit-identical over
/// all three regimes (|c| ≤ 1, ≤ 64, > 64), both orientations, zero and tiny lengths. The
/// reference is the exact kernel of the fog integrators, tested against closed forms and
/// quadrature elsewhere.
#[test]
fn exp_affine_integral_f64_equals_piece_integral_bitwise() {
    use brume::num::exp_affine::exp_affine_integral_in;
    use brume::num::expint::piece_integral;
    let mut n = 0;
    for &len in &[0.0, 1e-300, 1e-9, 0.37, 1.0, 17.5, 1e6] {
        for &e0 in &[
            0.0, -0.0, -1e-12, -0.3, -0.999, -1.0, -2.5, -40.0, -63.9, -64.5, -700.0,
        ] {
            for &de in &[
                0.0, 1e-15, 0.2, 0.999, 1.0, 1.5, 7.3, 63.0, 64.0, 65.0, 300.0,
            ] {
                for (a, b) in [(e0, e0 - de), (e0 - de, e0)] {
                    let want = piece_integral(&[1.0], len, a, b);
                    let got = exp_affine_integral_in::<f64>(len, a, b);
                    assert_eq!(got.to_bits(), want.to_bits(), "len {len} e {a} {b}");
                    n += 1;
                }
            }
        }
    }
    assert_eq!(n, 7 * 11 * 11 * 2);
}

/// `Layered::walk_in::<Gpu32<false, false>>` (the emulated f32 traversal) against the
/// independent plain-f32 re-implementation of one as-stated step (tests/support/f32_fog.rs), cell by cell, on the
/// camera rays of scene16 (linear, one φφ layer, eq. 8.11 fixed form):
/// - with γ = 1 (ρ^Y ≡ 1, the vertical factor is the segment length over itself) every cell's
///   value is bit-identical: the coordinates, the texel choice, the sum and the scale are
///   computed with exactly the f32 operations a shader performs;
/// - with scene16's γ = 0.5, the reference's vertical factor is the closed form
///   `(γ^{|y_a − fog_y|} − γ^{|y_b − fog_y|})/(λ·Δy)` (one side of fog_y) in f64 from the f32
///   inputs: every cell agrees to 2⁻¹⁸ relative, while the emulated f32 run differs from
///   the f64 run (the budget is not measuring nothing).
#[test]
fn gpu32_thesis_cells_equal_independent_plain_f32_step() {
    use brume::fog::{camera_rays, Layered, PatchEval, VerticalForm};
    use brume::real::Gpu32;
    let sc0 = Scene::load(&fixtures().join("scene16.toml")).unwrap();
    let bs = brume::bspline::BSpline::new(sc0.fog.order).unwrap();
    let table = brume::patch::PatchTable::build(&bs, 8).unwrap();
    let rays = camera_rays(&sc0).unwrap();
    assert_eq!(sc0.fog.layers.len(), 1);
    for gamma in [1.0, 0.5] {
        let mut sc = sc0.clone();
        sc.fog.vertical = brume::fog::Vertical::new(gamma, sc.fog.vertical.fog_y).unwrap();
        let lay = Layered::new(
            &sc.fog,
            PatchEval::Table(std::sync::Arc::new(table.clone())),
            VerticalForm::Corrected,
            None,
            f64::INFINITY,
            None,
        )
        .unwrap();
        let (mut cells, mut nonzero, mut differ_f64) = (0, 0, 0);
        for ray in rays.iter().step_by(7) {
            let mut got = Vec::new();
            let tau32 =
                lay.walk_in::<Gpu32<false, false>>(ray, |_, c, ta, tb, v| got.push((c, ta, tb, v)));
            let tau64 = lay.walk(ray, |_, _, _, _, _| {});
            differ_f64 += (tau32 != tau64) as usize;
            for &(c, ta, tb, v) in &got {
                let (ta, tb) = (ta as f32, tb as f32);
                let x = support::f32_fog::cell_x_integral(&sc, &table, ray, c, ta, tb, 0.0);
                let v0 = sc.fog.vertical;
                let y = |t: f32| (ray.origin.y as f32 + ray.dir.y as f32 * t) as f64;
                let (ya, yb) = (y(ta), y(tb));
                if (ya - v0.fog_y) * (yb - v0.fog_y) <= 1e-8 {
                    continue; // crosses (or touches) fog_y: two pieces; not re-implemented
                }
                if gamma == 1.0 {
                    let want = if x == 0.0 {
                        0.0
                    } else {
                        x * (tb - ta) / (tb - ta)
                    };
                    assert_eq!(v, want as f64, "cell {c:?}");
                } else {
                    let lam = v0.lambda;
                    let g = |y: f64| libm::exp(-lam * (y - v0.fog_y).abs());
                    let mean = if (ya - yb).abs() < 1e-9 {
                        g(ya)
                    } else {
                        let s = if ya > v0.fog_y { -1.0 } else { 1.0 };
                        (g(yb) - g(ya)) / (s * lam * (yb - ya))
                    };
                    let want = x as f64 * mean;
                    assert!(
                        (v - want).abs() <= (want.abs() + 1e-30) * 2f64.powi(-18),
                        "cell {c:?}: {v} vs {want}"
                    );
                }
                cells += 1;
                nonzero += (v != 0.0) as usize;
            }
        }
        eprintln!("γ = {gamma}: {cells} cells compared, {nonzero} non-zero, f32 ≠ f64 on {differ_f64} rays");
        assert!(
            cells > 500 && nonzero > 300,
            "{cells} cells compared, {nonzero} non-zero"
        );
        assert!(differ_f64 > 20, "f32 differs from f64 on {differ_f64} rays");
    }
}
