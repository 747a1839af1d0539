//! `Exact` (cell-by-cell DDA + closed-form polynomial×exponential) against the independent
//! reference of `support::fog` (pointwise Cox–de Boor evaluation, brute-force breakpoints,
//! composite Gauss–Legendre). The reference shares no code with the integrator beyond
//! `bspline::n_eval`'s point values.

mod support;
use brume::fog::{Exact, RayIntegrator};
use support::fog::*;

fn fog(m: usize, gamma: f64, periodic: bool, h: f64) -> RefFog {
    RefFog {
        map: fogmap(5, 6, m as u64 + 7),
        rows: 5,
        cols: 6,
        m,
        h,
        origin: [-1.3, 0.7],
        gamma,
        fog_y: 0.4,
        periodic,
    }
}

/// |τ − τ*| ≤ tol·∫|ρ| (plus a tiny absolute floor for rays that miss).
fn check(f: &RefFog, r: &brume::fog::Ray, tol: f64) {
    let model = f.model();
    let got = Exact::new(&model).optical_depth(r);
    let (want, abs) = f.integrate(r);
    assert!(
        (got - want).abs() <= tol * abs + 1e-300,
        "m={} γ={} periodic={} h={} ray={r:?}: exact {got} reference {want} (∫|ρ| {abs}, err {:e})",
        f.m,
        f.gamma,
        f.periodic,
        f.h,
        (got - want).abs() / abs.max(1e-300)
    );
}

#[test]
fn exact_vs_quadrature_random_rays_all_orders_gammas_boundaries() {
    let mut rng = Lcg(42);
    for m in 1..=4 {
        for &gamma in &[1.0, 0.9, 0.3, 1e-6] {
            for &periodic in &[false, true] {
                for &h in &[0.37, 1.0, 2.5] {
                    let f = fog(m, gamma, periodic, h);
                    let (ex, ez) = f.extent();
                    for _ in 0..6 {
                        let o = [
                            f.origin[0] + rng.range(-0.5, ex + 0.5) * h,
                            f.fog_y + rng.range(-2.0, 2.0),
                            f.origin[1] + rng.range(-0.5, ez + 0.5) * h,
                        ];
                        let d = [
                            rng.range(-1.0, 1.0),
                            rng.range(-0.4, 0.4),
                            rng.range(-1.0, 1.0),
                        ];
                        check(&f, &ray(o, d, rng.range(0.0, 3.0 * ex * h)), 1e-12);
                    }
                }
            }
        }
    }
}

#[test]
fn exact_vs_quadrature_axis_parallel_including_negative_zero() {
    for m in 1..=3 {
        let f = fog(m, 0.6, false, 1.0);
        for d in [
            [1.0, 0.0, 0.0],
            [-1.0, -0.0, 0.0],
            [0.0, 0.0, 1.0],
            [-0.0, 0.0, -1.0],
            [1.0, -0.0, -0.0],
            [0.0, -0.3, 1.0],
        ] {
            for &z in &[1.0 + 0.7, 2.5 + 0.7, 0.7] {
                // z = 0.7 + k: exactly on a knot line (the + side's value)
                let o = if d[0] != 0.0 {
                    [if d[0] > 0.0 { -3.0 } else { 10.0 }, 0.9, z]
                } else {
                    [z - 2.0, 0.9, if d[2] > 0.0 { -3.0 } else { 12.0 }]
                };
                check(&f, &ray(o, d, 30.0), 1e-12);
            }
        }
    }
}

#[test]
fn exact_vs_quadrature_along_cell_edges_and_through_corners() {
    for m in 1..=3 {
        let f = fog(m, 0.8, false, 1.0);
        // along the knot line x = x0 + 2 exactly, and along z = z0 + 3
        check(
            &f,
            &ray([-1.3 + 2.0, 0.1, -5.0], [0.0, 0.0, 1.0], 40.0),
            1e-12,
        );
        check(
            &f,
            &ray([20.0, 0.1, 0.7 + 3.0], [-1.0, 0.0, 0.0], 40.0),
            1e-12,
        );
        // diagonal through the knot corners (x0 + k, z0 + k)
        check(
            &f,
            &ray([-1.3 - 1.0, 0.9, 0.7 - 1.0], [1.0, 0.05, 1.0], 40.0),
            1e-12,
        );
        check(
            &f,
            &ray([-1.3 + 7.0, 0.9, 0.7 + 7.0], [-1.0, -0.05, -1.0], 40.0),
            1e-12,
        );
    }
}

#[test]
fn exact_reversed_ray_equals_forward() {
    // reference: the same integral walked the other way (DDA in the opposite direction)
    let f = fog(3, 0.5, false, 0.8);
    let model = f.model();
    let e = Exact::new(&model);
    let mut rng = Lcg(3);
    for _ in 0..50 {
        let a = glam::DVec3::new(
            rng.range(-3.0, 6.0),
            rng.range(-1.0, 2.0),
            rng.range(-2.0, 7.0),
        );
        let b = glam::DVec3::new(
            rng.range(-3.0, 6.0),
            rng.range(-1.0, 2.0),
            rng.range(-2.0, 7.0),
        );
        let l = (b - a).length();
        let fwd = e.optical_depth(&ray(a.to_array(), (b - a).to_array(), l));
        let bwd = e.optical_depth(&ray(b.to_array(), (a - b).to_array(), l));
        let (_, abs) = f.integrate(&ray(a.to_array(), (b - a).to_array(), l));
        assert!((fwd - bwd).abs() <= 1e-12 * abs + 1e-300, "{fwd} {bwd}");
    }
}

#[test]
fn exact_starting_on_boundary_zero_length_and_infinite() {
    let f = fog(2, 0.5, false, 1.0);
    let model = f.model();
    let e = Exact::new(&model);
    // starting exactly on the fog's min faces, going in
    check(&f, &ray([-1.3, 0.2, 2.0], [1.0, 0.1, 0.3], 20.0), 1e-12);
    check(&f, &ray([1.0, 0.2, 0.7], [0.2, 0.0, 1.0], 20.0), 1e-12);
    // starting on the max face going in
    check(
        &f,
        &ray([-1.3 + 7.0, 0.2, 2.0], [-1.0, 0.0, 0.1], 20.0),
        1e-12,
    );
    // zero length: exactly zero
    assert_eq!(
        e.optical_depth(&ray([1.0, 0.4, 2.0], [1.0, 0.0, 0.0], 0.0)),
        0.0
    );
    // t_max = ∞ on a slanted ray equals the ray clipped far beyond the fog
    let a = e.optical_depth(&ray([-4.0, 0.0, 1.0], [1.0, 0.2, 0.4], f64::INFINITY));
    let b = e.optical_depth(&ray([-4.0, 0.0, 1.0], [1.0, 0.2, 0.4], 1e4));
    assert_eq!(a, b);
    check(&f, &ray([-4.0, 0.0, 1.0], [1.0, 0.2, 0.4], 1e4), 1e-12);
    // vertical, infinite, both directions away from fog_y, and crossing fog_y: closed form
    check(
        &f,
        &ray([1.1, 3.0, 2.2], [0.0, 1.0, 0.0], f64::INFINITY),
        1e-13,
    );
    check(
        &f,
        &ray([1.1, -3.0, 2.2], [-0.0, -2.0, 0.0], f64::INFINITY),
        1e-13,
    );
    let down = e.optical_depth(&ray([1.1, 3.0, 2.2], [0.0, -1.0, 0.0], f64::INFINITY));
    let up_part = f
        .integrate(&ray([1.1, 3.0, 2.2], [0.0, -1.0, 0.0], 3.0 - 0.4))
        .0;
    let below = f
        .integrate(&ray([1.1, 0.4, 2.2], [0.0, -1.0, 0.0], f64::INFINITY))
        .0;
    assert!((down - (up_part + below)).abs() <= 1e-13 * (up_part + below).abs());
    // γ = 1: the infinite vertical integral diverges
    let g1 = fog(2, 1.0, false, 1.0);
    let m1 = g1.model();
    let v = Exact::new(&m1).optical_depth(&ray([1.1, 3.0, 2.2], [0.0, 1.0, 0.0], f64::INFINITY));
    assert!(v.is_infinite() && g1.rho_xz(1.1, 2.2).signum() == v.signum());
}

#[test]
fn exact_vs_quadrature_vertical_and_near_vertical() {
    for m in 1..=3 {
        for &gamma in &[1.0, 0.7, 1e-3] {
            let f = fog(m, gamma, false, 1.0);
            check(&f, &ray([1.1, 3.0, 2.2], [0.0, -1.0, 0.0], 6.0), 1e-12);
            check(&f, &ray([1.1, 3.0, 2.2], [1e-9, -1.0, 0.0], 6.0), 1e-12);
            check(&f, &ray([1.1, 3.0, 2.2], [1e-5, -1.0, -3e-6], 6.0), 1e-12);
            check(&f, &ray([1.1, 3.0, 2.2], [0.03, -1.0, 0.02], 6.0), 1e-12);
        }
    }
}

#[test]
fn exact_vs_quadrature_extreme_gamma_and_near_horizontal() {
    for m in 1..=3 {
        for &gamma in &[1.0 - 1e-12, 1.0 - 1e-6, 1e-12, 1e-30] {
            let f = fog(m, gamma, false, 1.0);
            check(
                &f,
                &ray([-2.0, 0.4 + 1e-3, 1.0], [1.0, 1e-7, 0.3], 12.0),
                1e-12,
            );
            check(&f, &ray([-2.0, 0.9, 1.0], [1.0, -0.05, 0.3], 12.0), 1e-12);
            check(&f, &ray([1.0, 2.0, 1.0], [0.2, -1.0, 0.3], 4.0), 1e-12);
        }
    }
}

#[test]
fn exact_far_from_origin_meets_stated_bound() {
    // A ray starting 1e6 cells away, aimed through the fog, against the reference along the
    // same line started near the fog (its optical depth is the same: no density in between).
    // Stated bound: 64·ε·(D/h + cells crossed)·∫|ρ|.
    for m in 1..=3 {
        let f = fog(m, 0.7, false, 1.0);
        let model = f.model();
        let e = Exact::new(&model);
        let dir = glam::DVec3::new(1.0, 1e-7, 0.37).normalize();
        let near = glam::DVec3::new(-3.0, 0.5, 0.0);
        let d_far = 1e6;
        let far = near - dir * d_far;
        let got = e.optical_depth(&ray(far.to_array(), dir.to_array(), d_far + 20.0));
        let (want, abs) = f.integrate(&ray(near.to_array(), dir.to_array(), 20.0));
        let bound = 64.0 * f64::EPSILON * (d_far / f.h + 20.0) * abs;
        assert!(
            (got - want).abs() <= bound,
            "m={m}: {got} vs {want}, bound {bound:e}"
        );
    }
}
