//! `brume stress` and the fixes behind its table, each against a reference independent of the
//! code under test: exact dyadic syntheses (periodic wavelets), the input itself (round trips),
//! exact rational unit vectors (directions), mpmath values computed offline
//! (`fixtures/stress/*.txt`, RBF densities), closed forms (fog optical depths).

mod support;

use brume::bspline::BSpline;
use brume::fog::{Exact, FogModel, LayerExtension, Ray, RayIntegrator, Vertical};
use brume::glam::DVec3;
use brume::stress::{self, Extent, Outcome};
use brume::wavelet::{decompose_1d, decompose_2d, Extension, Transform};

#[test]
fn quick_mode_passes_and_exits_zero() {
    let r = stress::run(Extent::Quick, &mut |_| {});
    let fails: Vec<_> = r
        .cases
        .iter()
        .filter(|c| c.outcome == Outcome::Fail)
        .map(|c| {
            format!(
                "{} / {}: {:?} > {:?} ({})",
                c.family, c.name, c.error, c.bound, c.note
            )
        })
        .collect();
    assert!(fails.is_empty(), "{fails:#?}");
    let (p, refused, _) = r.counts();
    assert!(p > 500 && refused > 40, "{p} {refused}");
    // every family is present
    for f in [
        "bspline",
        "wavelet periodic",
        "wavelet zero",
        "fog ray",
        "fog exact",
        "smoke rbf",
        "smoke volume",
        "scene arrays",
        "scene extremes",
    ] {
        assert!(r.cases.iter().any(|c| c.family == f), "{f}");
    }
    let out = support::run_ok(&[&"stress", &"--quick"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains(" 0 FAIL"), "{text}");
    let md = support::run_ok(&[&"--quiet", &"stress", &"--quick", &"--markdown"]);
    let md = String::from_utf8_lossy(&md.stdout);
    assert!(md.contains("| case | error | bound | verdict |"), "{md}");
}

/// A case that must fail is reported as FAIL and the exit code is 1: the table can fail.
#[test]
fn a_failing_case_is_reported_as_fail() {
    let c = stress::Case::measured("x", "nan", f64::NAN, 1.0, "r");
    assert_eq!(c.outcome, Outcome::Fail);
    let c = stress::Case::measured("x", "big", 2.0, 1.0, "r");
    assert_eq!(c.outcome, Outcome::Fail);
    let c = stress::Case::refusal("x", "accepted", Ok::<(), brume::Error>(()), &["k"]);
    assert_eq!(c.outcome, Outcome::Fail);
    let r = stress::Report { cases: vec![c] };
    assert!(!r.ok());
    assert!(r.table().contains("FAIL"));
}

/// Reference: `x = P^L c₀` synthesised here with the dyadic p_k = C(m, k)/2^{m−1} (every
/// operation exact); the decomposition must return c₀ and zero details. Before the root finder
/// was replaced, m = 9, 10 were off by 1e57+ and m ≥ 11 were NaN.
#[test]
fn periodic_orders_9_to_16_decompose_an_exact_projection() {
    for m in 9..=16usize {
        let p: Vec<f64> = (0..=m)
            .map(|k| {
                let c = (0..k).fold(1.0f64, |a, i| a * (m - i) as f64 / (i + 1) as f64);
                c / 2f64.powi(m as i32 - 1)
            })
            .collect();
        let c0 = [3.0, -7.0, 1.0, 5.0];
        let mut x = vec![0.0; 8];
        for (k, &ck) in c0.iter().enumerate() {
            for (t, &pt) in p.iter().enumerate() {
                x[(2 * k + t) % 8] += pt * ck;
            }
        }
        let t = Transform::new(BSpline::new(m).unwrap(), 1, Extension::Periodic);
        let pyr = decompose_1d(&t, &x).unwrap();
        let bound = stress::wavelet::periodic_bound(m, 1, f64::EPSILON) * 7.0;
        for (a, b) in pyr.approx.data.iter().zip(&c0) {
            assert!((a - b).abs() <= bound, "m={m} {a} vs {b} (bound {bound:e})");
        }
        for v in &pyr.details[0].data {
            assert!(v.abs() <= bound, "m={m} detail {v}");
        }
        let rec = pyr.try_reconstruct().unwrap();
        for (a, b) in rec.iter().zip(&x) {
            assert!((a - b).abs() <= bound, "m={m} round trip {a} vs {b}");
        }
    }
}

/// Finite maps near the overflow threshold: 1D from m = 6 and 2D from m = 5 used to give ±inf
/// layers with exit 0. Reference: the input (round trip), and the coefficients of the same map
/// scaled down by 2^−200 (exact), scaled back.
#[test]
fn near_overflow_maps_decompose_finitely_and_exactly_scaled() {
    let mut rng = brume::num::rng::Lcg(17);
    let x: Vec<f64> = (0..64).map(|_| rng.range(-1.0, 1.0) * 1e307).collect();
    for m in [6usize, 8, 12, 16] {
        let t = Transform::new(BSpline::new(m).unwrap(), 3, Extension::Periodic);
        // every true coefficient is below max|x| times the analysis norm per level (α_m^L):
        // where that fits in a double the decomposition must succeed; beyond, it may be refused
        let big = match decompose_1d(&t, &x) {
            Ok(p) => p,
            Err(e) => {
                assert!(
                    stress::wavelet::alpha(m).powi(3) * 1e307 > f64::MAX,
                    "m={m}: {e}"
                );
                assert!(e.to_string().contains("map magnitude"), "{e}");
                continue;
            }
        };
        let small: Vec<f64> = x.iter().map(|v| v * 2f64.powi(-200)).collect();
        let ref_p = decompose_1d(&t, &small).unwrap();
        for (lb, ls) in big.layers().zip(ref_p.layers()) {
            for (a, b) in lb.data.iter().zip(&ls.data) {
                assert!(a.is_finite(), "m={m} {}", lb.file_stem());
                assert_eq!(*a, b * 2f64.powi(200), "m={m} {}", lb.file_stem());
            }
        }
        let rec = big.try_reconstruct().unwrap();
        let bound = stress::wavelet::periodic_bound(m, 3, f64::EPSILON) * 1e307;
        for (a, b) in rec.iter().zip(&x) {
            assert!((a - b).abs() <= bound, "m={m}");
        }
    }
    // 2D from m = 5 (±inf before at 1e307): α_5^4·1e300 is below the overflow threshold
    let x2: Vec<f64> = (0..16 * 16)
        .map(|i| if i % 3 == 0 { 1e300 } else { -7e299 })
        .collect();
    assert!(stress::wavelet::alpha(5).powi(4) * 1e300 < f64::MAX);
    let t = Transform::new(BSpline::new(5).unwrap(), 2, Extension::Periodic);
    let p = decompose_2d(&t, &x2, [16, 16]).unwrap();
    let rec = p.try_reconstruct().unwrap();
    let bound =
        2.0 * stress::wavelet::alpha(5) * stress::wavelet::periodic_bound(5, 2, f64::EPSILON);
    for (a, b) in rec.iter().zip(&x2) {
        assert!(((a - b) / 1e300).abs() <= bound);
    }
    // where the true coefficients exceed the double range: refused, naming the magnitude
    let x3: Vec<f64> = (0..16 * 16)
        .map(|i| if i % 3 == 0 { 1.7e308 } else { -1.1e308 })
        .collect();
    let e = decompose_2d(&t, &x3, [16, 16]).unwrap_err().to_string();
    assert!(
        e.contains("map magnitude") && e.contains("overflows"),
        "{e}"
    );
    assert!(p.layers().all(|l| l.data.iter().all(|v| v.is_finite())));
    let t = Transform::new(BSpline::new(3).unwrap(), 2, Extension::Zero);
    let p = decompose_2d(&t, &x2, [16, 16]).unwrap();
    let r = p.residual.unwrap();
    // the residual is scale-invariant: the same as the map's at magnitude 1 (scaled exactly)
    let x1: Vec<f64> = x2.iter().map(|v| v * 2f64.powi(-1000)).collect();
    let r1 = decompose_2d(&t, &x1, [16, 16]).unwrap().residual.unwrap();
    assert!(r.is_finite() && r == r1, "zero-mode residual {r} vs {r1}");
}

/// Subnormal maps: scaled up by an exact power of two, so the coefficients keep full precision.
/// Reference: the same map at magnitude 1 (scaling is exact), scaled down.
#[test]
fn subnormal_maps_keep_full_precision() {
    let x: Vec<f64> = (0..32)
        .map(|i| libm::ldexp((i * 7 % 13) as f64 - 6.0, -1060))
        .collect();
    let one: Vec<f64> = x.iter().map(|v| libm::ldexp(*v, 1060)).collect();
    let t = Transform::new(BSpline::new(3).unwrap(), 2, Extension::Periodic);
    let a = decompose_1d(&t, &x).unwrap();
    let b = decompose_1d(&t, &one).unwrap();
    let max = b
        .layers()
        .flat_map(|l| l.data.iter())
        .fold(0.0f64, |m, v| m.max(v.abs()));
    for (la, lb) in a.layers().zip(b.layers()) {
        for (u, v) in la.data.iter().zip(&lb.data) {
            // the result itself is subnormal: within a subnormal ulp of the scaled value
            let want = libm::ldexp(*v, -1060);
            assert!(
                (u - want).abs() <= 5e-324 + 1e-14 * libm::ldexp(max, -1060),
                "{u:e} {want:e}"
            );
        }
    }
}

/// Directions of any magnitude normalise to the exact unit vector (3, −4, 12)/13: |d| = 1e−160
/// had a relative error of 5.5e−5, |d| ≤ 1e−165 and ≥ 1e160 were refused.
#[test]
fn ray_directions_normalise_at_any_magnitude() {
    for s in [5e-324 * 1.0, 1e-320, 1e-300, 1e-165, 1e-160, 1e160, 1e300] {
        // components exact multiples: pick s a power of two near the requested magnitude
        let k = libm::ilogb(s).max(-1074);
        let d = DVec3::new(3.0, -4.0, 12.0) * libm::ldexp(1.0, k);
        let r = Ray::new(DVec3::ZERO, d, 1.0, 0).unwrap();
        for (got, want) in r
            .dir
            .to_array()
            .iter()
            .zip([3.0 / 13.0, -4.0 / 13.0, 12.0 / 13.0])
        {
            assert!(
                (got - want).abs() <= 2.0 * f64::EPSILON * want.abs(),
                "s={s:e} {got} {want}"
            );
        }
    }
}

/// γ ≤ 1e−200 on a ray crossing fog_y next to a cell boundary: the exact integrator erred by
/// 2.6e−12 against its 1e−12 bound. Reference: the closed form of ∫(x − 1)·γ^|y − fog_y| for the
/// ramp fogmap C[i][k] = k (S = x − 1 inside), both sides of the crossing.
#[test]
fn tiny_gamma_crossing_next_to_a_cell_boundary_meets_the_bound() {
    let map: Vec<f64> = (0..8 * 256).map(|i| (i % 256) as f64).collect();
    for g in [1e-200, 1e-300, 5e-324] {
        let m = FogModel::from_fogmap(
            &map,
            8,
            256,
            2,
            LayerExtension::Zero,
            [0.0, 0.0],
            1.0,
            Vertical::new(g, 0.25).unwrap(),
        )
        .unwrap();
        let (y0r, run) = (100.0, 199.9995);
        let ray = Ray::new(
            DVec3::new(2.0, 0.25 + y0r, 4.5),
            DVec3::new(run, -y0r, 0.0),
            (run * run + y0r * y0r).sqrt() * 1.2,
            0,
        )
        .unwrap();
        let lambda = -libm::log(g);
        let k = lambda * ray.dir.y.abs();
        let ts = y0r / ray.dir.y.abs();
        let alpha = ray.origin.x + ray.dir.x * ts - 1.0;
        let side = |beta: f64, len: f64| {
            let u = k * len;
            let e1 = -libm::expm1(-u);
            alpha * e1 / k + beta * (e1 - u * libm::exp(-u)) / (k * k)
        };
        let want = side(-ray.dir.x, ts) + side(ray.dir.x, ray.t_max - ts);
        let got = Exact::new(&m).optical_depth(&ray);
        assert!(
            ((got - want) / want).abs() <= 1e-12,
            "γ={g:e}: {got} vs {want}"
        );
    }
}

/// c·exp(−a²q) underflowed before the multiplication by c. Reference: mpmath at 60 digits
/// (fixtures/stress/rbf.txt): c = 1e300, a = 30, |x − b|² = 1.18… gives 1.0190e−163.
#[test]
fn rbf_density_does_not_underflow_before_the_peak_density() {
    let g = brume::smoke::model::Rbf {
        center: DVec3::ZERO,
        density: 1e300,
        inverse_width: 30.0,
    };
    let x = DVec3::new(
        9.49999999999999956e-01,
        -4.74999999999999978e-01,
        2.37499999999999989e-01,
    );
    let v = g.eval(x);
    let want = 1.01895037794897139e-163;
    assert!(((v - want) / want).abs() <= 1e-12, "{v:e}");
    // c ≤ 1 keeps the plain expression (bit for bit what it was)
    let h = brume::smoke::model::Rbf { density: 0.5, ..g };
    let a2q = 900.0 * x.length_squared();
    assert_eq!(h.eval(x).to_bits(), (0.5 * libm::exp(-a2q)).to_bits());
}

/// Extra array elements were silently dropped; now refused naming the key and both lengths.
#[test]
fn scene_arrays_of_the_wrong_length_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(
        support::fixture("fog/fogmap16.npy"),
        dir.path().join("fogmap16.npy"),
    )
    .unwrap();
    let text = std::fs::read_to_string(support::fixture("fog/scene16.toml")).unwrap();
    for (from, to, key) in [
        (
            "resolution = [48, 32]",
            "resolution = [48, 32, 3]",
            "resolution",
        ),
        ("origin = [0.0, 0.0]", "origin = [0.0, 0.0, 99.0]", "origin"),
        (
            "y = 0.0\ncolor = [0.3, 0.5, 0.25]",
            "y = 0.0\ncolor = [0.3, 0.5]",
            "color",
        ),
    ] {
        assert!(text.contains(from), "{from}");
        let p = dir.path().join("s.toml");
        std::fs::write(&p, text.replace(from, to)).unwrap();
        let e = brume::fog::Scene::load(&p).unwrap_err().to_string();
        assert!(
            e.contains("invalid length") && e.contains(key),
            "{key}: {e}"
        );
    }
    let smoke = std::fs::read_to_string(support::fixture("smoke/fig12_4_particles.toml")).unwrap();
    let bad = smoke.replacen(
        "center = [-0.35, 0.1, 0.0]",
        "center = [-0.35, 0.1, 0.0, 7.0]",
        1,
    );
    let e = brume::smoke::Scene::parse(&bad, std::path::Path::new("s.toml"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("invalid length 4") && e.contains("exactly 3"),
        "{e}"
    );
}

/// A finite value beyond the stored precision is refused rather than written as ±inf (f16:
/// 65504); 65504 itself is stored.
#[test]
fn storage_beyond_the_dtype_range_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("v.npy");
    let e = brume::io::write_npy(&p, &[2], &[1.0, 1e308], brume::real::Dtype::F16).unwrap_err();
    assert!(e.to_string().contains("[1]"), "{e}");
    assert!(!p.exists());
    brume::io::write_npy(&p, &[1], &[65504.0], brume::real::Dtype::F16).unwrap();
}

/// The sun direction [1e300, 1e300, 1e300] (its length overflows) is (1, 1, 1)/√3.
#[test]
fn sun_direction_of_huge_length_is_normalised() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(
        support::fixture("fog/fogmap16.npy"),
        dir.path().join("fogmap16.npy"),
    )
    .unwrap();
    let text = std::fs::read_to_string(support::fixture("fog/scene16.toml")).unwrap();
    let p = dir.path().join("s.toml");
    std::fs::write(
        &p,
        format!("{text}\n[sun]\ndirection = [1e300, 1e300, 1e300]\n"),
    )
    .unwrap();
    let s = brume::fog::Scene::load(&p).unwrap();
    let (d, _) = s.sun.unwrap();
    let want = 1.0 / 3f64.sqrt();
    for c in d.to_array() {
        assert!((c - want).abs() <= 2.0 * f64::EPSILON, "{d}");
    }
}

/// `beta = 1e308`: the image's radiance exceeds the f32 range; the render is an error naming
/// the pixel, and the CLI writes nothing and exits 2.
#[test]
fn render_beyond_the_image_range_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(
        support::fixture("fog/fogmap16.npy"),
        dir.path().join("fogmap16.npy"),
    )
    .unwrap();
    let text = std::fs::read_to_string(support::fixture("fog/scene16.toml")).unwrap();
    let p = dir.path().join("s.toml");
    std::fs::write(&p, text.replace("beta = 1.0", "beta = 1e308")).unwrap();
    let s = brume::fog::Scene::load(&p).unwrap();
    let e = brume::fog::render_scene(&s, &brume::fog::Integrator::Exact, None).unwrap_err();
    assert!(e.to_string().contains("image radiance"), "{e}");
}
