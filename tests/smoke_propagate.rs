//! Smoke occlusion propagation (eq. 12.8-12.9, Algorithms 11-12, `smoke::propagate`) against
//! independent references (ping-pong passes, Manhattan shells, closed forms, the exact DDA).

mod support;
use brume::grid::Grid3;
use brume::num::rng::Lcg;
use brume::smoke::optical_depth::dda;
use brume::smoke::propagate::{
    propagate_manhattan, propagate_pingpong, Propagation, Propagator, SharedExtinction,
};
use glam::DVec3;
use support::in_pool;

// ---------------------------------------------------------------- propagation

fn random_medium(dims: [usize; 3], seed: u64) -> Grid3<f64> {
    let mut r = Lcg(seed);
    let mut g = Grid3::filled(dims, DVec3::splat(-1.0), DVec3::new(1.0, 1.2, 0.8), 0.0);
    for v in g.data.iter_mut() {
        *v = 3.0 * r.f();
    }
    g
}

/// Three implementations of each method: the ping-pong passes over every cell with visited
/// flags (Algorithm 11 as a GPU runs it), the sweep shell by shell in Manhattan order, and the
/// octant raster sweep. None is derived from another's bookkeeping; they must agree bit for
/// bit.
#[test]
fn sweep_equals_pingpong_bit_for_bit_for_every_method() {
    let k = random_medium([9, 11, 7], 1);
    let h = k.cell_size();
    let lights = [
        k.cell_center(4, 5, 3),                                    // at a cell centre
        k.cell_center(2, 8, 1) + DVec3::new(0.21, -0.33, 0.4) * h, // off centre
        k.min + DVec3::new(1e-12, 0.0, 0.0),                       // on the min corner
    ];
    for &l in &lights {
        for m in [
            Propagation::StatedLiteral,
            Propagation::Stated,
            Propagation::Corrected,
        ] {
            let s = Propagator::new(m).run(&k, l).unwrap();
            let (p, passes) = propagate_pingpong(&k, l, m).unwrap();
            assert_eq!(s.data, p.data, "{m:?} light {l}");
            let mh = propagate_manhattan(&k, l, m).unwrap();
            assert_eq!(s.data, mh.data, "{m:?} light {l}: Manhattan-order sweep");
            assert!(passes > 0);
            if let Some(i) = s.data.iter().position(|v| !(v.is_finite() && *v >= 0.0)) {
                panic!(
                    "{m:?} light {l}: cell {:?} = {}",
                    brume::io::unravel(i, &k.dims),
                    s.data[i]
                );
            }
        }
    }
}

#[test]
fn literal_equals_flag_aware_iff_light_at_cell_centre() {
    let k = random_medium([10, 10, 10], 2);
    let c = k.cell_center(3, 6, 4);
    let a = Propagator::new(Propagation::StatedLiteral)
        .run(&k, c)
        .unwrap();
    let b = Propagator::new(Propagation::Stated).run(&k, c).unwrap();
    assert_eq!(a.data, b.data);
    let h = k.cell_size();
    let off = c + DVec3::new(0.3, -0.2, 0.1) * h;
    let a = Propagator::new(Propagation::StatedLiteral)
        .run(&k, off)
        .unwrap();
    let b = Propagator::new(Propagation::Stated).run(&k, off).unwrap();
    let mut worst = 0.0f64;
    let mut count = 0;
    for (x, y) in a.data.iter().zip(&b.data) {
        if x != y {
            count += 1;
            worst = worst.max((x - y).abs() / y);
        }
    }
    // cells sharing a coordinate with the light's cell read an unreached neighbour as 0
    assert!(
        count > 0 && worst > 0.01,
        "differ in {count} cells, worst {worst}"
    );
    eprintln!(
        "literal vs flag-aware, light off centre: {count} cells differ, worst relative {worst:.3}"
    );
}

/// Closed form: in a homogeneous medium with the light at its cell's centre, the as-stated
/// volume is (Manhattan distance + 1)·K·h; the corrected one is K·|x − S| for any light.
#[test]
fn homogeneous_medium_closed_forms_stated_and_corrected() {
    let kk = 1.7;
    let n = 12;
    let k = Grid3::filled([n, n, n], DVec3::ZERO, DVec3::splat(3.0), kk);
    let h = 3.0 / n as f64;
    let l = [5usize, 2, 7];
    let lc = k.cell_center(l[0], l[1], l[2]);
    for m in [Propagation::StatedLiteral, Propagation::Stated] {
        let t = Propagator::new(m).run(&k, lc).unwrap();
        for i in 0..n {
            for j in 0..n {
                for z in 0..n {
                    let md = i.abs_diff(l[0]) + j.abs_diff(l[1]) + z.abs_diff(l[2]);
                    let want = (md + 1) as f64 * kk * h;
                    let got = t.data[t.index(i, j, z)];
                    assert!((got - want).abs() <= 1e-13 * want, "{m:?} {got} vs {want}");
                }
            }
        }
    }
    let mut r = Lcg(4);
    for _ in 0..3 {
        let s = lc + (r.v(DVec3::ZERO, DVec3::ONE) - 0.5) * h * 0.999;
        let t = Propagator::new(Propagation::Corrected).run(&k, s).unwrap();
        for i in 0..n {
            for j in 0..n {
                for z in 0..n {
                    let want = kk * (k.cell_center(i, j, z) - s).length();
                    let got = t.data[t.index(i, j, z)];
                    assert!(
                        (got - want).abs() <= 1e-12 * want.max(kk * h),
                        "{got} vs {want}"
                    );
                }
            }
        }
    }
    // non-cubic cells: the corrected variant stays exact
    let k2 = Grid3::filled([6, 9, 5], DVec3::ZERO, DVec3::new(1.0, 3.0, 0.7), kk);
    let s = k2.cell_center(2, 4, 1) + DVec3::new(0.01, -0.1, 0.03);
    let t = Propagator::new(Propagation::Corrected).run(&k2, s).unwrap();
    for f in 0..t.data.len() {
        let c = brume::io::unravel(f, &[6, 9, 5]);
        let want = kk * (k2.cell_center(c[0], c[1], c[2]) - s).length();
        assert!((t.data[f] - want).abs() <= 1e-12 * want.max(1e-3));
    }
}

/// The as-stated error against the exact τ, by direction: in a homogeneous medium, the exact
/// τ from the light's centre to a cell m steps away is K·h·m (on axis), K·h·m√2 (face diagonal,
/// m steps per axis), K·h·m√3 (body diagonal); the as-stated values are (m+1), (2m+1), (3m+1)
/// cells. Both the DDA reference and the closed form agree with the exact value.
#[test]
fn stated_error_by_direction_matches_manhattan_closed_form() {
    let kk = 1.0;
    let n = 17;
    let k = Grid3::filled([n, n, n], DVec3::ZERO, DVec3::splat(n as f64), kk);
    let lc = k.cell_center(0, 0, 0);
    let t = Propagator::new(Propagation::Stated).run(&k, lc).unwrap();
    let c = Propagator::new(Propagation::Corrected).run(&k, lc).unwrap();
    let m = n - 1;
    for (name, cell, exact, cells) in [
        ("axis", [m, 0, 0], m as f64, m + 1),
        ("face", [m, m, 0], m as f64 * 2f64.sqrt(), 2 * m + 1),
        ("body", [m, m, m], m as f64 * 3f64.sqrt(), 3 * m + 1),
    ] {
        let x = k.cell_center(cell[0], cell[1], cell[2]);
        let d = dda(&k, lc, x);
        assert!((d - exact).abs() < 1e-12 * exact);
        let stated = t.data[t.index(cell[0], cell[1], cell[2])];
        assert!((stated - cells as f64).abs() < 1e-12 * stated);
        let corr = c.data[c.index(cell[0], cell[1], cell[2])];
        assert!((corr - exact).abs() < 1e-12 * exact);
        eprintln!("{name}: stated/exact = {:.4}", stated / exact);
    }
}

/// Reference: the exact DDA through the same piecewise-constant volume. Along the axes through
/// a light at its cell's centre every step crosses half of two cells, which the corrected
/// variant's trapezoid reproduces exactly.
#[test]
fn corrected_equals_dda_on_axes_through_light_at_cell_centre() {
    let k = random_medium([11, 9, 13], 8);
    let l = [5usize, 4, 6];
    let s = k.cell_center(l[0], l[1], l[2]);
    let t = Propagator::new(Propagation::Corrected).run(&k, s).unwrap();
    let mut checked = 0;
    for a in 0..3 {
        for i in 0..k.dims[a] {
            let mut c = l;
            c[a] = i;
            let e = dda(&k, k.cell_center(c[0], c[1], c[2]), s);
            let v = t.data[t.index(c[0], c[1], c[2])];
            assert!(
                (v - e).abs() <= 1e-13 * e.max(1e-300) + 1e-15,
                "{c:?}: {v} vs {e}"
            );
            checked += 1;
        }
    }
    assert_eq!(checked, 11 + 9 + 13);
}

#[test]
fn light_outside_volume_is_refused_with_reason() {
    let k = random_medium([4, 4, 4], 3);
    let e = Propagator::new(Propagation::Stated)
        .run(&k, DVec3::new(5.0, 0.0, 0.0))
        .unwrap_err()
        .to_string();
    assert!(e.contains("outside") && e.contains("exact"), "{e}");
    assert!(propagate_pingpong(&k, DVec3::splat(f64::NAN), Propagation::StatedLiteral).is_err());
}

#[test]
fn propagation_is_bit_identical_with_1_2_8_threads() {
    let k = random_medium([10, 9, 8], 6);
    let h = k.cell_size();
    let lights: Vec<DVec3> = (0..5)
        .map(|i| k.cell_center(i, 8 - i, 2 + i) + 0.1 * h * i as f64)
        .collect();
    let run = || {
        let mut v = Vec::new();
        for g in Propagator::new(Propagation::Corrected)
            .volumes(&SharedExtinction::new(&k, &lights).unwrap(), None)
            .unwrap()
        {
            v.extend(g.data);
        }
        v.extend(
            propagate_pingpong(&k, lights[1], Propagation::StatedLiteral)
                .unwrap()
                .0
                .data,
        );
        v
    };
    let a = in_pool(1, run);
    assert_eq!(a, in_pool(2, run));
    assert_eq!(a, in_pool(8, run));
}
