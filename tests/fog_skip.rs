//! The exact integrators' skipping of provably-zero work against the walk that integrates every
//! crossed cell, bit for bit: `Exact::new` / `Exact::layers` (cached, skipping empty blocks
//! of an occupancy pyramid, the outside of the occupied cells' bounding box and the stretches
//! where the vertical factor underflows) against `without_skipping()` and `uncached()` (every
//! cell integrated), on random sparse, dense and empty maps of orders 1–4, zero and periodic,
//! with rays along cell edges, grazing, horizontal, crossing fog_y, far above and below it
//! (γ^|Δy| below the smallest double), starting inside and outside the map, finite and
//! infinite. And the walk's skip itself, `Dda2Fast::advance_past`, against stepping the walk.

use brume::fog::layers::decompose;
use brume::fog::{Exact, Ray, RayIntegrator};
use brume::grid::dda2::{CellGrid2, Dda2Step};
use brume::num::rng::Lcg;
mod support;
use support::fog_skip::{map, model, ray, RaySet};

/// Rays of every kind over a map whose piece grid spans about `[x0, x1] × [z0, z1]` (world):
/// the shared set, with rays far below the fog and steep ones, then rays descending through
/// the underflow bound.
fn rays(rng: &mut Lcg, b: [[f64; 2]; 2], h: f64) -> Vec<Ray> {
    let w = b[0][1] - b[0][0];
    let heights = [1.0, 1.3, 0.2, 10_000.0, -10_000.0, 701.0, -6_999.0];
    let set = RaySet {
        count: 160,
        heights: &heights,
        dy: 1.0,
        steep: true,
    };
    let mut out = support::fog_skip::rays(rng, b, h, &set);
    // rays descending from y = 10 000 over the whole fog: the exponent rises through the
    // underflow bound along the ray
    for k in 0..12 {
        let o = [b[0][0] - 5.0, 10_000.0, b[1][0] + k as f64 * 0.37];
        let dy = -10_000.0 / (w + 10.0);
        out.push(ray(o, [1.0, dy, 0.1], f64::INFINITY));
        out.push(ray(
            [o[0] + w + 10.0, 1.0, o[2]],
            [-1.0, -dy, 0.05],
            f64::INFINITY,
        ));
    }
    out
}

fn check_all(label: &str, a: &dyn RayIntegrator, refs: &[&dyn RayIntegrator], rays: &[Ray]) {
    for (i, r) in rays.iter().enumerate() {
        let got = a.optical_depth(r);
        for b in refs {
            let want = b.optical_depth(r);
            assert_eq!(
                got.to_bits(),
                want.to_bits(),
                "{label} ray {i} {r:?}: skipped {got:e} vs unskipped {want:e} ({})",
                b.name()
            );
        }
    }
}

#[test]
fn skipping_exact_is_bit_identical_to_the_full_walk() {
    let mut rng = Lcg(2024);
    let mut nonzero_seen = 0;
    for order in 1..=4 {
        for periodic in [false, true] {
            for kind in 0..4 {
                for gamma in [1.0, 0.9, 0.5, 1e-4, 1e-100] {
                    let (rows, cols) = (9 + kind as usize, 23 - 2 * kind as usize);
                    let m = map(rows, cols, kind, &mut rng);
                    let fm = model(&m, rows, cols, order, periodic, gamma);
                    let (a, b, c) = (
                        Exact::new(&fm),
                        Exact::new(&fm).without_skipping(),
                        Exact::uncached(&fm),
                    );
                    let bx = fm.bbox_xz();
                    let rs = rays(&mut rng, bx, 0.5 / fm.spline.fx.per_unit as f64);
                    nonzero_seen += rs.iter().filter(|r| b.optical_depth(r) != 0.0).count();
                    let label = format!("order {order} periodic {periodic} map {kind} γ {gamma}");
                    check_all(&label, &a, &[&b, &c], &rs);
                }
            }
        }
    }
    // the comparison is not vacuous: many rays meet non-zero density
    assert!(nonzero_seen > 2000, "{nonzero_seen}");
}

#[test]
fn skipping_exact_on_large_sparse_maps_is_bit_identical_to_the_full_walk() {
    // maps large enough for the occupancy's blocks to keep the bounding boxes of their occupied
    // cells, so that the walk leaves occupied blocks it provably misses
    let mut rng = Lcg(31);
    let mut nonzero_seen = 0;
    for order in [1, 2, 4] {
        for kind in [1, 2] {
            for gamma in [0.9, 1e-100] {
                let (rows, cols) = (150, 120);
                let m = map(rows, cols, kind, &mut rng);
                let fm = model(&m, rows, cols, order, false, gamma);
                let (a, b) = (Exact::new(&fm), Exact::new(&fm).without_skipping());
                let rs = rays(&mut rng, fm.bbox_xz(), 0.5 / fm.spline.fx.per_unit as f64);
                nonzero_seen += rs.iter().filter(|r| b.optical_depth(r) != 0.0).count();
                let label = format!("order {order} map {kind} γ {gamma} {rows}×{cols}");
                check_all(&label, &a, &[&b], &rs);
            }
        }
    }
    assert!(nonzero_seen > 20, "{nonzero_seen}");
}

#[test]
fn skipping_exact_layers_is_bit_identical_to_the_full_walk() {
    let mut rng = Lcg(99);
    for order in 1..=3 {
        for periodic in [false, true] {
            for kind in 0..4 {
                for gamma in [0.9, 1e-4] {
                    let (rows, cols) = (16, 24);
                    let m = map(rows, cols, kind, &mut rng);
                    let mut fm = model(&m, rows, cols, order, periodic, gamma);
                    decompose(&mut fm, 2).unwrap();
                    let (a, b, c) = (
                        Exact::layers(&fm),
                        Exact::layers(&fm).without_skipping(),
                        Exact::layers_uncached(&fm),
                    );
                    let rs = rays(&mut rng, fm.bbox_xz(), 0.5);
                    let label = format!("layers order {order} periodic {periodic} map {kind}");
                    check_all(&label, &a, &[&b, &c], &rs);
                }
            }
        }
    }
}

#[test]
fn rays_far_above_the_fog_and_outside_the_support_give_positive_zero() {
    // independent of the code: γ^|Δy| = 0.9^9999 ≈ e^−1053 is below the smallest double, and
    // a ray missing the non-zero coefficients' support meets ρ = 0 exactly
    let mut rng = Lcg(5);
    let m = map(12, 12, 1, &mut rng);
    let fm = model(&m, 12, 12, 3, false, 0.9);
    let e = Exact::new(&fm);
    for k in 0..50 {
        let r = ray(
            [-2.0, 10_000.0, k as f64 * 0.13 - 0.5],
            [1.0, 0.0, rng.range(-0.3, 0.3)],
            20.0,
        );
        assert_eq!(e.optical_depth(&r).to_bits(), 0, "{r:?}");
    }
    let zero = model(&vec![0.0; 144], 12, 12, 3, false, 0.9);
    let ez = Exact::new(&zero);
    for k in 0..20 {
        let r = ray(
            [-2.0, 1.2, k as f64 * 0.3],
            [1.0, -0.01, 0.2],
            f64::INFINITY,
        );
        assert_eq!(ez.optical_depth(&r).to_bits(), 0, "{r:?}");
    }
}

/// The steps of a full walk whose exit crossing (before clamping to the range's end) exceeds
/// `tau`, from the first one on — what `advance_past(tau)` must leave — as reported steps.
fn expected_after(all: &[Dda2Step], exits: &[f64], tau: f64) -> Vec<Dda2Step> {
    match exits.iter().position(|&x| !(x <= tau)) {
        Some(k) => all[k..].to_vec(),
        None => vec![],
    }
}

/// `advance_past(τ)` of a 2D DDA (`traverse` or `traverse_fast`, the as-stated and the exact
/// walks' stepping) against stepping one cell at a time: the same steps, bit for bit, after it.
macro_rules! advance_past_test {
    ($name:ident, $traverse:ident, $seed:expr) => {
        #[test]
        fn $name() {
            let mut rng = Lcg($seed);
            let mut jumps = 0;
            for case in 0..4000 {
                let n = [1 + (rng.f() * 40.0) as usize, 1 + (rng.f() * 40.0) as usize];
                let g = CellGrid2 {
                    min: [rng.range(-3.0, 3.0), rng.range(-3.0, 3.0)],
                    cell: [rng.range(0.1, 2.0), rng.range(0.1, 2.0)],
                    dims: n,
                };
                let mut p = [rng.range(-30.0, 60.0), rng.range(-30.0, 60.0)];
                let mut d = [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)];
                match case % 6 {
                    0 => d[(case / 6) % 2] = 0.0,
                    1 => {
                        // along a grid line, through corners
                        p[0] = g.min[0] + (rng.f() * 5.0).floor() * g.cell[0];
                        d = [g.cell[0], g.cell[1]];
                    }
                    2 => d[1] *= 1e-13,
                    _ => {}
                }
                let t1 = if case % 7 == 0 {
                    f64::INFINITY
                } else {
                    rng.range(0.0, 200.0)
                };
                let all: Vec<Dda2Step> = g.$traverse(p, d, 0.0, t1).collect();
                if all.is_empty() {
                    continue;
                }
                // a step's exit crossing before clamping: the reported exit except at the last step
                let mut exits: Vec<f64> = all.iter().map(|s| s.t_exit).collect();
                *exits.last_mut().unwrap() = f64::INFINITY;
                for _ in 0..4 {
                    // every step prefix and arbitrary values between crossings
                    let k = (rng.f() * all.len() as f64) as usize % all.len();
                    let tau = match rng.next_u64() % 3 {
                        0 => all[k].t_exit,
                        1 => all[k].t_enter + rng.f() * (all[k].t_exit - all[k].t_enter),
                        _ => rng.range(-10.0, 300.0),
                    };
                    // after `s` steps taken one by one
                    let s = (rng.f() * (k + 1) as f64) as usize;
                    let mut it = g.$traverse(p, d, 0.0, t1);
                    for _ in 0..s {
                        it.next();
                    }
                    it.advance_past(tau);
                    let got: Vec<Dda2Step> = it.collect();
                    let mut want = expected_after(&all[s..], &exits[s..], tau);
                    // the last step's own exit crossing is only known to be ≥ the range's end: at
                    // tau ≥ the end it may have been skipped too
                    let end = all.last().unwrap().t_exit;
                    if tau >= end && want.len() == 1 && got.is_empty() {
                        want.clear();
                    }
                    assert_eq!(
                        got.len(),
                        want.len(),
                        "case {case} tau {tau} s {s}: {got:?} vs {want:?}"
                    );
                    for (a, b) in got.iter().zip(&want) {
                        assert_eq!(a.cell, b.cell, "case {case}");
                        assert_eq!(a.t_enter.to_bits(), b.t_enter.to_bits(), "case {case}");
                        assert_eq!(a.t_exit.to_bits(), b.t_exit.to_bits(), "case {case}");
                    }
                    jumps += usize::from(want.len() + 1 < all.len() - s);
                }
            }
            assert!(jumps > 1500, "{jumps}");
        }
    };
}

advance_past_test!(
    advance_past_leaves_the_walk_where_stepping_would,
    traverse_fast,
    31
);
advance_past_test!(
    dda2_advance_past_leaves_the_walk_where_stepping_would,
    traverse,
    77
);
