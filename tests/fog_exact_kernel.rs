//! The exact kernel's new paths: the φ-function moments of `num::expint::exp_moments` against
//! Gauss–Legendre quadrature of `exp` (the reference shares no code with the routine: it
//! samples `libm::exp` at 40 nodes per sub-interval) and closed forms; the cached integrators
//! (`Exact::new`, `Exact::layers`) against their uncached forms, bit for bit (the cache
//! stores what the uncached path computes, so any difference is a cache-indexing bug), and
//! against the independent quadrature reference of `support::fog` on rays whose pieces span
//! every branch of the kernel (|c| ≤ 1/4, 1/4 < |c| ≤ 1, |c| > 1, γ = 1, near-horizontal,
//! vertical).

mod support;
use brume::fog::{Exact, RayIntegrator};
use brume::num::expint::exp_moments;
use support::fog::*;

const EPS: f64 = f64::EPSILON;

/// `∫_0^1 s^k e^{c(1−s)} ds` by 4 panels of 40-node Gauss–Legendre (exact for polynomials of
/// degree 79 per panel; the exponential's Taylor remainder on a quarter interval with |c| ≤ 1
/// is below 1e-100).
fn moment_ref(k: usize, c: f64) -> f64 {
    let gl = gauss_legendre(40);
    let mut sum = 0.0;
    for panel in 0..4 {
        let a = panel as f64 * 0.25;
        for &(x, w) in &gl {
            let s = a + 0.25 * x;
            sum += 0.25 * w * s.powi(k as i32) * libm::exp(c * (1.0 - s));
        }
    }
    sum
}

fn c_values() -> Vec<f64> {
    let mut v = vec![
        0.0,
        -0.0,
        1e-300,
        5e-324,
        1e-17,
        1e-8,
        1e-3,
        0.0625,
        0.1,
        0.3,
        0.49999999,
        0.5,
        0.5000000001,
        0.7,
        0.9,
        0.999999,
        1.0,
    ];
    let neg: Vec<f64> = v.iter().map(|x| -x).collect();
    v.extend(neg);
    v
}

#[test]
fn exp_moments_vs_gauss_legendre_at_tiny_threshold_and_unit_c() {
    let mut worst = 0.0f64;
    for c in c_values() {
        let (j, ec) = exp_moments::<7>(c).unwrap();
        for (k, &got) in j.iter().enumerate() {
            let want = moment_ref(k, c);
            let rel = (got - want).abs() / want;
            worst = worst.max(rel);
            // documented: 4(L + 3)·ε with L = 7 (the reference itself carries a few ε)
            assert!(
                rel <= 40.0 * EPS,
                "c={c} k={k}: {got} vs {want} (rel {rel:e})"
            );
        }
        // e^c against libm (correctly rounded to < 1 ulp): documented 8ε
        let want = libm::exp(c);
        assert!(
            (ec - want).abs() <= 8.0 * EPS * want,
            "c={c}: e^c {ec} vs {want}"
        );
    }
    println!("worst relative moment error {:.2} ε", worst / EPS);
}

#[test]
fn exp_moments_closed_forms_zero_and_first_moment() {
    // c = 0: J_k = 1/(k + 1), exactly up to the rounding of 1/(k + 1) and of k!·(1/(k+1)!)
    for c in [0.0, -0.0] {
        let (j, ec) = exp_moments::<7>(c).unwrap();
        assert_eq!(ec, 1.0);
        for (k, &v) in j.iter().enumerate() {
            let want = 1.0 / (k + 1) as f64;
            assert!((v - want).abs() <= 2.0 * EPS * want, "k={k}: {v}");
        }
    }
    // J_0 = (e^c − 1)/c = expm1(c)/c (libm expm1: no cancellation), J_1 = (e^c − 1 − c)/c²
    for c in [1e-6, -1e-6, 0.01, -0.01, 0.4, -0.4, 0.6, -0.6, 1.0, -1.0] {
        let (j, _) = exp_moments::<3>(c).unwrap();
        let j0 = libm::expm1(c) / c;
        assert!(
            (j[0] - j0).abs() <= 4.0 * EPS * j0,
            "c={c}: {} vs {j0}",
            j[0]
        );
    }
    // every length gives the same leading moments as L = 7 does, up to rounding
    for c in c_values() {
        let (j7, e7) = exp_moments::<7>(c).unwrap();
        let (j1, e1) = exp_moments::<1>(c).unwrap();
        let (j3, e3) = exp_moments::<3>(c).unwrap();
        let (j5, e5) = exp_moments::<5>(c).unwrap();
        for (a, b) in [(j1[0], j7[0]), (j3[2], j7[2]), (j5[4], j7[4])] {
            assert!((a - b).abs() <= 64.0 * EPS * b.abs(), "c={c}: {a} vs {b}");
        }
        for e in [e1, e3, e5] {
            assert!((e - e7).abs() <= 16.0 * EPS * e7, "c={c}: {e} vs {e7}");
        }
    }
}

#[test]
fn exp_moments_refuses_outside_its_domain() {
    for c in [
        1.0000000001,
        -1.5,
        64.0,
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ] {
        assert!(exp_moments::<3>(c).is_none(), "c={c}");
    }
    assert!(exp_moments::<0>(0.1).is_none());
    assert!(exp_moments::<8>(0.1).is_none());
}

fn fog(m: usize, gamma: f64, periodic: bool, h: f64) -> RefFog {
    RefFog {
        map: fogmap(6, 7, m as u64 + 11),
        rows: 6,
        cols: 7,
        m,
        h,
        origin: [0.4, -1.1],
        gamma,
        fog_y: 0.3,
        periodic,
    }
}

#[test]
fn cached_exact_equals_uncached_exact_bit_for_bit() {
    // reference: Exact::uncached, which computes each cell's polynomial as it goes; the cached
    // form must only avoid that work
    let mut rng = Lcg(77);
    for m in 1..=4 {
        for &periodic in &[false, true] {
            for &gamma in &[1.0, 0.5, 1e-4] {
                let f = fog(m, gamma, periodic, 0.8);
                let model = f.model();
                let (c, u) = (Exact::new(&model), Exact::uncached(&model));
                let (cl, ul) = (Exact::layers(&model), Exact::layers_uncached(&model));
                let (ex, ez) = f.extent();
                for _ in 0..40 {
                    let o = [
                        f.origin[0] + rng.range(-1.0, ex + 1.0) * f.h,
                        f.fog_y + rng.range(-2.0, 2.0),
                        f.origin[1] + rng.range(-1.0, ez + 1.0) * f.h,
                    ];
                    let d = [
                        rng.range(-1.0, 1.0),
                        rng.range(-1.0, 1.0),
                        rng.range(-1.0, 1.0),
                    ];
                    let r = ray(o, d, rng.range(0.0, 20.0));
                    let a = c.optical_depth(&r);
                    assert_eq!(a.to_bits(), u.optical_depth(&r).to_bits(), "m={m} {r:?}");
                    assert_eq!(
                        cl.optical_depth(&r).to_bits(),
                        ul.optical_depth(&r).to_bits(),
                        "m={m} {r:?}"
                    );
                }
            }
        }
    }
}

/// |τ − τ*| ≤ 1e-12·∫|ρ| against the independent reference.
fn check(f: &RefFog, r: &brume::fog::Ray) {
    let model = f.model();
    let got = Exact::new(&model).optical_depth(r);
    let (want, abs) = f.integrate(r);
    assert!(
        (got - want).abs() <= 1e-12 * abs + 1e-300,
        "m={} γ={} ray={r:?}: {got} vs {want} (rel {:e})",
        f.m,
        f.gamma,
        (got - want).abs() / abs.max(1e-300)
    );
}

#[test]
fn exact_vs_quadrature_pieces_in_every_exponent_branch() {
    // c = λ·|dy|·len per piece; h = 1 and |d_xz| ≈ 1 give len ≲ 1.4, so λ·|dy| from 0.05 to
    // 6 puts pieces below 1/4, between 1/4 and 1, and above 1 (the sub-divided path)
    for m in 1..=4 {
        for &lambda in &[0.05f64, 0.45, 0.9, 1.6, 6.0] {
            let f = fog(m, libm::exp(-lambda), false, 1.0);
            for &dy in &[0.1, 0.5, 0.95] {
                for &(dx, dz) in &[(1.0, 0.31), (-0.27, 1.0), (0.7, -0.7)] {
                    // start above fog_y so the rays cross it
                    check(&f, &ray([-0.5, 0.3 + 1.5 * dy, -1.9], [dx, -dy, dz], 9.0));
                    check(&f, &ray([8.0, 0.3 - 0.2, 5.5], [-dx, dy, -dz], 9.0));
                }
            }
        }
    }
}

#[test]
fn exact_vs_quadrature_gamma_one_near_horizontal_and_vertical() {
    for m in 1..=4 {
        for &gamma in &[1.0, 0.6] {
            let f = fog(m, gamma, m % 2 == 0, 0.9);
            // γ = 1 / horizontal: c = 0 on every piece
            check(&f, &ray([-0.5, 0.5, -1.5], [1.0, 0.0, 0.6], 12.0));
            // near-horizontal, crossing fog_y within a cell
            check(&f, &ray([-0.5, 0.3 + 1e-9, -1.5], [1.0, -1e-8, 0.6], 12.0));
            // vertical and near-vertical, through fog_y
            check(&f, &ray([2.0, 3.0, 1.0], [0.0, -1.0, 0.0], 6.0));
            check(&f, &ray([2.0, 3.0, 1.0], [1e-7, -1.0, -1e-7], 6.0));
            check(&f, &ray([2.0, 3.0, 1.0], [0.05, -1.0, 0.02], 6.0));
        }
    }
}
