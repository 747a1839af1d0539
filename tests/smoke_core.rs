//! Smoke (ch. 12): injection, optical-depth references and occlusion propagation, each against
//! an independent reference (closed forms, brute force, a second algorithm).

mod support;
use brume::grid::dda3::{Dda3, GridGeom};
use brume::grid::Grid3;
use brume::num::rng::Lcg;
use brume::smoke::inject::{inject, inject_dense, inject_stated};
use brume::smoke::model::{Rbf, SQRT_PI};
use brume::smoke::optical_depth::{dda, exact_rbf};
use brume::smoke::propagate::{
    propagate, propagate_all, propagate_manhattan, propagate_pingpong, Propagation,
};
use brume::smoke::InjectMode;
use glam::DVec3;

fn mixed_particles(n: usize, seed: u64) -> Vec<Rbf> {
    let mut r = Lcg(seed);
    (0..n)
        .map(|i| Rbf {
            center: r.v(DVec3::splat(-1.2), DVec3::splat(1.2)),
            density: 0.5 + 3.0 * r.f(),
            // alternate narrow and wide particles
            inverse_width: if i % 3 == 0 {
                1.0 + r.f()
            } else {
                6.0 + 10.0 * r.f()
            },
        })
        .collect()
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn in_pool<T: Send>(n: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .unwrap()
        .install(f)
}

// ---------------------------------------------------------------- injection (Algorithm 10)

/// Reference: `inject_dense` evaluates every particle at every cell with `Rbf::eval` /
/// `Rbf::box_average` (no sweep, no cut-off, no separable factorisation).
#[test]
fn sweep_injection_matches_dense_reference_within_cutoff_bound_both_modes() {
    let rbfs = mixed_particles(40, 7);
    let (min, max) = (DVec3::splat(-1.0), DVec3::new(1.0, 1.5, 1.0));
    let dims = [17, 20, 19];
    for mode in [InjectMode::Point, InjectMode::Average] {
        let dense = inject_dense(&rbfs, dims, min, max, mode);
        let full = inject(&rbfs, dims, min, max, mode, 0.0);
        let peak = dense.data.iter().fold(0.0f64, |a, &b| a.max(b));
        assert!(
            max_abs_diff(&full.ev.data, &dense.data) <= 1e-13 * peak,
            "{mode:?} tol 0"
        );
        for tol in [1e-8, 1e-4, 1e-2] {
            let cut = inject(&rbfs, dims, min, max, mode, tol);
            let err = max_abs_diff(&cut.ev.data, &dense.data);
            assert!(
                err <= cut.cutoff_bound + 1e-13 * peak,
                "{mode:?} tol {tol}: error {err} > bound {}",
                cut.cutoff_bound
            );
            assert!(cut.evaluations < full.evaluations);
        }
    }
}

/// Algorithm 10 as printed sorts on centres but tests extents and lags its bounds by a slice:
/// a wide particle sorted behind a narrow one is missed. The fixed sweep is checked against the
/// dense reference on the same scene.
#[test]
fn alg10_as_stated_misses_wide_particle_behind_narrow_one_fixed_sweep_does_not() {
    let (min, max) = (DVec3::splat(-1.0), DVec3::splat(1.0));
    let dims = [16, 16, 16];
    let rbfs = vec![
        // narrow, centre z = 0.1
        Rbf {
            center: DVec3::new(0.0, 0.0, 0.1),
            density: 1.0,
            inverse_width: 20.0,
        },
        // wide, centre z = 0.2: sorted behind the narrow one, reaches down to the first slice
        Rbf {
            center: DVec3::new(0.0, 0.0, 0.2),
            density: 1.0,
            inverse_width: 1.5,
        },
    ];
    let tol = 1e-6;
    let dense = inject_dense(&rbfs, dims, min, max, InjectMode::Point);
    let fixed = inject(&rbfs, dims, min, max, InjectMode::Point, tol);
    let stated = inject_stated(&rbfs, dims, min, max, tol);
    let ef = max_abs_diff(&fixed.ev.data, &dense.data);
    let es = max_abs_diff(&stated.data, &dense.data);
    assert!(ef <= fixed.cutoff_bound, "fixed sweep error {ef}");
    // the wide particle's density at z ≈ −0.5 is ~e^{-1.5²·0.49} ≈ 0.33: missed entirely
    assert!(es > 0.2, "as-stated error only {es}");
    // slice 0 (z centre −0.9375): the wide particle reaches it; the stated sweep draws nothing
    let c = dense.index(8, 8, 0);
    assert!(dense.data[c] > 0.01 && stated.data[c] == 0.0);
}

/// Independent closed form: the cell averages of a particle well inside the box integrate to
/// its total mass c·(√π/a)³.
#[test]
fn average_injection_conserves_mass_closed_form() {
    let g = Rbf {
        center: DVec3::new(0.05, -0.1, 0.13),
        density: 2.0,
        inverse_width: 7.0,
    };
    let (min, max) = (DVec3::splat(-1.0), DVec3::splat(1.0));
    let inj = inject(&[g], [9, 13, 11], min, max, InjectMode::Average, 0.0);
    let h = inj.ev.cell_size();
    let mass: f64 = inj.ev.data.iter().sum::<f64>() * h.x * h.y * h.z;
    let exact = 2.0 * (SQRT_PI / 7.0).powi(3);
    assert!(((mass - exact) / exact).abs() < 1e-12, "{mass} vs {exact}");
}

#[test]
fn injection_is_bit_identical_with_1_2_8_threads() {
    let rbfs = mixed_particles(30, 11);
    let run = || {
        inject(
            &rbfs,
            [12, 14, 16],
            DVec3::splat(-1.0),
            DVec3::splat(1.0),
            InjectMode::Average,
            1e-6,
        )
        .ev
        .data
    };
    let a = in_pool(1, run);
    assert_eq!(a, in_pool(2, run));
    assert_eq!(a, in_pool(8, run));
}

// ---------------------------------------------------------------- exact optical depth

/// An independent DDA reference: all plane crossings collected and sorted, each piece's cell
/// found from its midpoint by `Grid3::cell_of`.
fn sorted_crossings(ev: &Grid3<f64>, p0: DVec3, p1: DVec3) -> f64 {
    let d = p1 - p0;
    let len = d.length();
    let h = ev.cell_size();
    let mut ts = vec![0.0, 1.0];
    for a in 0..3 {
        if d[a] != 0.0 {
            for i in 0..=ev.dims[a] {
                let x = ev.min[a] + i as f64 * h[a];
                let t = (x - p0[a]) / d[a];
                if t > 0.0 && t < 1.0 {
                    ts.push(t);
                }
            }
        }
    }
    ts.sort_by(f64::total_cmp);
    let mut s = 0.0;
    for w in ts.windows(2) {
        if w[1] > w[0] {
            let m = p0 + 0.5 * (w[0] + w[1]) * d;
            if let Some([i, j, k]) = ev.cell_of(m) {
                s += ev.data[ev.index(i, j, k)] * (w[1] - w[0]) * len;
            }
        }
    }
    s
}

#[test]
fn dda_optical_depth_matches_sorted_crossings_reference_including_edge_cases() {
    let mut r = Lcg(3);
    let (min, max) = (DVec3::new(-1.0, -0.5, 0.0), DVec3::new(1.0, 1.5, 1.0));
    let mut ev = Grid3::filled([8, 10, 6], min, max, 0.0);
    for v in ev.data.iter_mut() {
        *v = 5.0 * r.f();
    }
    let mut segs = Vec::new();
    for _ in 0..400 {
        segs.push((r.v(min - 0.3, max + 0.3), r.v(min - 0.3, max + 0.3)));
    }
    // axis-parallel with −0.0, along a face plane, along an edge, through corners, zero length
    let h = ev.cell_size();
    segs.push((DVec3::new(-2.0, 0.1, 0.3), DVec3::new(2.0, 0.1, 0.3)));
    segs.push((
        DVec3::new(0.3, -0.0, 0.5),
        DVec3::new(0.3, -0.0 - 0.0, 0.5) + DVec3::new(-0.0, 0.0, 0.4),
    ));
    segs.push((
        DVec3::new(-2.0, min.y + 2.0 * h.y, 0.5),
        DVec3::new(2.0, min.y + 2.0 * h.y, 0.5),
    ));
    segs.push((
        DVec3::new(-2.0, min.y + 3.0 * h.y, min.z + h.z),
        DVec3::new(2.0, min.y + 3.0 * h.y, min.z + h.z),
    ));
    segs.push((min, min + 6.0 * h));
    segs.push((DVec3::new(0.1, 0.2, 0.3), DVec3::new(0.1, 0.2, 0.3)));
    for (p0, p1) in segs {
        let a = dda(&ev, p0, p1);
        let b = sorted_crossings(&ev, p0, p1);
        assert!(
            (a - b).abs() <= 1e-13 * (1.0 + b),
            "{p0} → {p1}: dda {a} vs reference {b}"
        );
        // reversed segment: same integral
        assert!((dda(&ev, p1, p0) - a).abs() <= 1e-13 * (1.0 + a));
    }
}

#[test]
fn constant_medium_gives_k_times_length_on_dda_and_closed_form() {
    let (min, max) = (DVec3::splat(-1.0), DVec3::splat(1.0));
    let k = 2.75;
    let ev = Grid3::filled([7, 9, 8], min, max, k);
    // a Gaussian of inverse width 1e-9 is constant to rounding over the box
    let flat = [Rbf {
        center: DVec3::ZERO,
        density: k,
        inverse_width: 1e-9,
    }];
    let mut r = Lcg(5);
    for i in 0..200 {
        let p = r.v(min, max);
        let s = if i % 4 == 0 {
            // on-axis and diagonal directions, grazing lengths
            p + DVec3::new(0.0, 0.0, 1e-9)
        } else {
            r.v(min, max)
        };
        let want = k * (s - p).length();
        let a = dda(&ev, p, s);
        let b = exact_rbf(&flat, min, max, p, s);
        assert!(
            (a - want).abs() <= 1e-14 * want.max(1e-300) * 8.0,
            "dda {a} vs {want}"
        );
        assert!(
            (b - want).abs() <= 1e-14 * want.max(1e-300) * 8.0,
            "erf {b} vs {want}"
        );
    }
    // truncated to the box: a segment from outside counts only its inside part
    let p = DVec3::new(-3.0, 0.0, 0.0);
    let s = DVec3::new(0.5, 0.0, 0.0);
    assert!((dda(&ev, p, s) - k * 1.5).abs() < 1e-14);
    assert!((exact_rbf(&flat, min, max, p, s) - k * 1.5).abs() < 1e-14);
}

/// Reference: composite Simpson on the clipped segment with 20 000 panels, evaluating ρ point
/// by point (no erf at all).
#[test]
fn closed_form_rbf_optical_depth_matches_fine_quadrature() {
    let rbfs = mixed_particles(12, 21);
    let (min, max) = (DVec3::splat(-1.0), DVec3::splat(1.0));
    let mut r = Lcg(9);
    for _ in 0..20 {
        let p = r.v(DVec3::splat(-0.9), DVec3::splat(0.9));
        let s = r.v(DVec3::splat(-2.0), DVec3::splat(2.0));
        let Some((a, b)) = brume::smoke::optical_depth::clip_to_box(min, max, p, s) else {
            continue;
        };
        let n = 20000;
        let len = (b - a).length();
        let mut q = 0.0;
        for i in 0..=n {
            let w = if i == 0 || i == n {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            q += w * brume::smoke::model::density(&rbfs, a + (i as f64 / n as f64) * (b - a));
        }
        q *= len / n as f64 / 3.0;
        let e = exact_rbf(&rbfs, min, max, p, s);
        assert!((e - q).abs() <= 1e-9 * (1.0 + q), "{e} vs {q}");
    }
}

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
            let s = propagate(&k, l, m).unwrap();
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
    let a = propagate(&k, c, Propagation::StatedLiteral).unwrap();
    let b = propagate(&k, c, Propagation::Stated).unwrap();
    assert_eq!(a.data, b.data);
    let h = k.cell_size();
    let off = c + DVec3::new(0.3, -0.2, 0.1) * h;
    let a = propagate(&k, off, Propagation::StatedLiteral).unwrap();
    let b = propagate(&k, off, Propagation::Stated).unwrap();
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
        let t = propagate(&k, lc, m).unwrap();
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
        let t = propagate(&k, s, Propagation::Corrected).unwrap();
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
    let t = propagate(&k2, s, Propagation::Corrected).unwrap();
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
    let t = propagate(&k, lc, Propagation::Stated).unwrap();
    let c = propagate(&k, lc, Propagation::Corrected).unwrap();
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
    let t = propagate(&k, s, Propagation::Corrected).unwrap();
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
    let e = propagate(&k, DVec3::new(5.0, 0.0, 0.0), Propagation::Stated)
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
        for g in propagate_all(&k, &lights, Propagation::Corrected).unwrap() {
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

#[test]
fn dda_iterator_handles_huge_and_tiny_magnitudes() {
    let g = GridGeom {
        dims: [4, 4, 4],
        min: DVec3::splat(-1e12),
        max: DVec3::splat(1e12),
    };
    let v: Vec<_> = Dda3::segment(g, DVec3::splat(-2e12), DVec3::splat(2e12)).collect();
    assert_eq!(v.len(), 4);
    let g = GridGeom {
        dims: [3, 3, 3],
        min: DVec3::ZERO,
        max: DVec3::splat(3e-200),
    };
    let v: Vec<_> = Dda3::segment(
        g,
        DVec3::new(0.5e-200, 0.5e-200, 0.0),
        DVec3::new(0.5e-200, 0.5e-200, 3e-200),
    )
    .collect();
    assert_eq!(v.len(), 3);
    let total: f64 = v.iter().map(|c| c.2 - c.1).sum();
    assert!((total - 1.0).abs() < 1e-15);
}
