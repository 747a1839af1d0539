//! Exact segment integrals of φφ, φψ, ψφ, ψψ (src/patch/exact.rs) against independent
//! references.
//!
//! The main reference, `gl_reference`, shares nothing with the code under test but the point
//! evaluators `BSpline::phi` / `BSpline::psi` (the value recursion of N_m and the two-scale sum
//! for ψ, not the polynomial pieces): it splits the segment at every half-integer line in a
//! window around the support (a superset of both factors' knots and of the cell edges), computed
//! as plain `(k − x0)/dx`, and integrates each sub-interval with 16-point Gauss–Legendre, exact
//! for polynomials of degree ≤ 31 (the integrand has degree 2(m − 1) ≤ 10 here). Its rounding is
//! of the same kind as the code's and no larger, so comparisons allow twice the stated bound.

mod support;

use brume::bspline::BSpline;
use brume::patch::{
    closed_cell_integral, integral_of_pieces, segment_integral, segment_integral_bound,
    segment_pieces, AxisFunction, Product,
};
use brume::Error;
use glam::DVec2;
use support::fog::gauss_legendre_pm1;

fn in_cell(p: DVec2, cell: Option<(i64, i64)>) -> bool {
    match cell {
        None => true,
        Some((i, j)) => {
            let (i, j) = (i as f64, j as f64);
            i <= p.x && p.x < i + 1.0 && j <= p.y && p.y < j + 1.0
        }
    }
}

fn gl_reference(bs: &BSpline, f: Product, p0: DVec2, p1: DVec2, cell: Option<(i64, i64)>) -> f64 {
    let d = p1 - p0;
    let len = (d.x * d.x + d.y * d.y).sqrt();
    if len == 0.0 {
        return 0.0;
    }
    let (sx, sy) = f.support(bs);
    let top = 2 * sx.max(sy) as i64 + 4;
    let mut ts = vec![0.0, 1.0];
    for k in -4..=top {
        let v = k as f64 * 0.5;
        for (c, dc) in [(p0.x, d.x), (p0.y, d.y)] {
            if dc != 0.0 {
                let t = (v - c) / dc;
                if t > 0.0 && t < 1.0 {
                    ts.push(t);
                }
            }
        }
    }
    ts.sort_by(f64::total_cmp);
    let gl = gauss_legendre_pm1(16);
    let mut sum = 0.0;
    for w in ts.windows(2) {
        let (a, b) = (w[0], w[1]);
        if b <= a {
            continue;
        }
        let (c, r) = (0.5 * (a + b), 0.5 * (b - a));
        for &(x, wt) in &gl {
            let p = p0 + (c + r * x) * d;
            if in_cell(p, cell) {
                sum += wt * r * f.eval(bs, p);
            }
        }
    }
    sum * len
}

/// Gauss–Legendre reference of the closed-cell integral: the integrand is f on the closed
/// cell; on its upper/right edge the limit from inside, which for m ≥ 2 is f itself (φ, ψ
/// continuous) and for Haar (piecewise constant) is f a hair inside the cell.
fn gl_reference_closed(bs: &BSpline, f: Product, p0: DVec2, p1: DVec2, cell: (i64, i64)) -> f64 {
    let d = p1 - p0;
    let len = (d.x * d.x + d.y * d.y).sqrt();
    if len == 0.0 {
        return 0.0;
    }
    let (ci, cj) = (cell.0 as f64, cell.1 as f64);
    let mut ts = vec![0.0, 1.0];
    for k in -4..=40 {
        let v = k as f64 * 0.5;
        for (c, dc) in [(p0.x, d.x), (p0.y, d.y)] {
            if dc != 0.0 {
                let t = (v - c) / dc;
                if t > 0.0 && t < 1.0 {
                    ts.push(t);
                }
            }
        }
    }
    ts.sort_by(f64::total_cmp);
    let gl = gauss_legendre_pm1(16);
    let mut sum = 0.0;
    for w in ts.windows(2) {
        let (a, b) = (w[0], w[1]);
        if b <= a {
            continue;
        }
        let (c, r) = (0.5 * (a + b), 0.5 * (b - a));
        for &(x, wt) in &gl {
            let mut p = p0 + (c + r * x) * d;
            if !(ci <= p.x && p.x <= ci + 1.0 && cj <= p.y && p.y <= cj + 1.0) {
                continue;
            }
            if bs.order() == 1 {
                if p.x == ci + 1.0 {
                    p.x -= 1e-9;
                }
                if p.y == cj + 1.0 {
                    p.y -= 1e-9;
                }
            }
            sum += wt * r * f.eval(bs, p);
        }
    }
    sum * len
}

#[test]
fn closed_cell_integral_vs_gauss_legendre_reference() {
    let mut rng = Rng(0xC105ED);
    for m in 1..=4 {
        let bs = BSpline::new(m).unwrap();
        for f in Product::ALL {
            let (sx, sy) = f.support(&bs);
            for k in 0..60 {
                let cell = ((k % sx) as i64, ((k / 2) % sy) as i64);
                let (ci, cj) = (cell.0 as f64, cell.1 as f64);
                let q = |r: &mut Rng| c(ci + r.range(-0.2, 1.2), cj + r.range(-0.2, 1.2));
                let (p0, p1) = (q(&mut rng), q(&mut rng));
                // on every edge of the cell (both directions), and a random segment
                let edges = [
                    (c(ci, cj + 1.0), c(ci + 1.0, cj + 1.0)),
                    (c(ci + 1.0, cj + 1.0), c(ci + 1.0, cj)),
                    (c(ci, cj), c(ci + 1.0, cj)),
                    (c(ci, cj + 0.2), c(ci, cj + 0.9)),
                    (c(ci + 1.0, cj + 0.3), c(ci + 1.0, cj + 0.3)), // a point on the edge
                    (p0, p1),
                ];
                for (a, b) in edges {
                    let v = closed_cell_integral(&bs, f, a, b, cell).unwrap();
                    let r = gl_reference_closed(&bs, f, a, b, cell);
                    let bound = segment_integral_bound(&bs, f, a, b, Some(cell)).unwrap();
                    assert!(
                        (v - r).abs() <= 2.0 * bound,
                        "m={m} {f} {a:?}->{b:?} cell {cell:?}: {v} vs {r}"
                    );
                    // away from the upper/right edges it is the half-open integral
                    if a.x < ci + 1.0 && b.x < ci + 1.0 && a.y < cj + 1.0 && b.y < cj + 1.0 {
                        let h = segment_integral(&bs, f, a, b, Some(cell)).unwrap();
                        assert!((v - h).abs() <= 2.0 * bound);
                    }
                }
                // not vacuous: the upper edge of a φφ cell of a linear spline is non-zero
                if m == 2 && f == Product::PhiPhi && cell == (0, 0) {
                    let v = closed_cell_integral(&bs, f, c(0.0, 1.0), c(1.0, 1.0), cell).unwrap();
                    assert!((v - 0.5).abs() < 1e-15);
                }
            }
        }
    }
}

/// SplitMix64: the deterministic generator of test inputs.
use brume::num::rng::SplitMix64 as Rng;

fn check(bs: &BSpline, f: Product, p0: DVec2, p1: DVec2, cell: Option<(i64, i64)>) -> f64 {
    let v = segment_integral(bs, f, p0, p1, cell).unwrap();
    let r = gl_reference(bs, f, p0, p1, cell);
    let b = segment_integral_bound(bs, f, p0, p1, cell).unwrap();
    assert!(
        (v - r).abs() <= 2.0 * b,
        "m={} {f} {p0:?}->{p1:?} cell={cell:?}: exact {v:e} reference {r:e} diff {:e} bound {b:e}",
        bs.order(),
        (v - r).abs()
    );
    v
}

fn c(x: f64, y: f64) -> DVec2 {
    DVec2::new(x, y)
}

#[test]
fn exact_vs_gauss_legendre_reference_random_segments() {
    let mut rng = Rng(0x5EED_0001);
    for m in 1..=5 {
        let bs = BSpline::new(m).unwrap();
        for f in Product::ALL {
            let (sx, sy) = f.support(&bs);
            for k in 0..120 {
                let p0 = c(
                    rng.range(-1.0, sx as f64 + 1.0),
                    rng.range(-1.0, sy as f64 + 1.0),
                );
                let p1 = c(
                    rng.range(-1.0, sx as f64 + 1.0),
                    rng.range(-1.0, sy as f64 + 1.0),
                );
                check(&bs, f, p0, p1, None);
                // every cell of the support, and one outside it
                let cell = ((k % (sx + 1)) as i64, ((k / 3) % (sy + 1)) as i64);
                check(&bs, f, p0, p1, Some(cell));
                // the bound is not vacuous: tiny against the scale of the integral
                let b = segment_integral_bound(&bs, f, p0, p1, None).unwrap();
                assert!(
                    b <= 1e-11 * f.magnitude(&bs) * (sx + sy) as f64,
                    "bound {b:e}"
                );
            }
        }
    }
}

#[test]
fn cells_partition_the_whole_integral() {
    // Sum over every unit cell of the support (restricted integrals) = the unrestricted one:
    // a consistency check of the half-open cell rule, including segments on cell edges.
    let mut rng = Rng(7);
    for m in 1..=4 {
        let bs = BSpline::new(m).unwrap();
        for f in Product::ALL {
            let (sx, sy) = f.support(&bs);
            let mut segs: Vec<(DVec2, DVec2)> = (0..30)
                .map(|_| {
                    (
                        c(
                            rng.range(-0.5, sx as f64 + 0.5),
                            rng.range(-0.5, sy as f64 + 0.5),
                        ),
                        c(
                            rng.range(-0.5, sx as f64 + 0.5),
                            rng.range(-0.5, sy as f64 + 0.5),
                        ),
                    )
                })
                .collect();
            segs.push((c(1.0, -1.0), c(1.0, 9.0))); // along a cell edge
            segs.push((c(-1.0, 1.0), c(9.0, 1.0)));
            segs.push((c(0.0, 0.0), c(sx as f64, sy as f64))); // through corners
            for (p0, p1) in segs {
                let whole = segment_integral(&bs, f, p0, p1, None).unwrap();
                let mut sum = 0.0;
                let mut bound = 0.0;
                for i in 0..sx as i64 {
                    for j in 0..sy as i64 {
                        sum += segment_integral(&bs, f, p0, p1, Some((i, j))).unwrap();
                        bound += segment_integral_bound(&bs, f, p0, p1, Some((i, j))).unwrap();
                    }
                }
                bound += segment_integral_bound(&bs, f, p0, p1, None).unwrap();
                assert!((whole - sum).abs() <= bound, "m={m} {f} {p0:?}->{p1:?}");
            }
        }
    }
}

/// Closed forms written by hand: Haar (φ = 1 on [0,1), ψ = ±1 on the halves) and linear.
#[test]
fn exact_vs_closed_forms_haar_and_linear() {
    let b1 = BSpline::new(1).unwrap();
    let pp = Product::PhiPhi;
    let r2 = std::f64::consts::SQRT_2;
    // Haar φφ: length of the part inside [0,1)²
    assert!(
        (segment_integral(&b1, pp, c(-1.0, -1.0), c(2.0, 2.0), None).unwrap() - r2).abs() < 1e-15
    );
    assert!(
        (segment_integral(&b1, pp, c(-1.0, 0.5), c(0.5, 0.5), None).unwrap() - 0.5).abs() < 1e-15
    );
    // on knot lines: + side
    assert_eq!(
        segment_integral(&b1, pp, c(-1.0, 0.0), c(2.0, 0.0), None).unwrap(),
        1.0
    );
    assert_eq!(
        segment_integral(&b1, pp, c(-1.0, 1.0), c(2.0, 1.0), None).unwrap(),
        0.0
    );
    assert_eq!(
        segment_integral(&b1, pp, c(0.0, -1.0), c(0.0, 2.0), None).unwrap(),
        1.0
    );
    assert_eq!(
        segment_integral(&b1, pp, c(1.0, 2.0), c(1.0, -1.0), None).unwrap(),
        0.0
    );
    // Haar ψψ along the diagonal: ψ(x)² = 1 → √2; φψ along the diagonal: ∫ψ = 0
    let v = segment_integral(&b1, Product::PsiPsi, c(0.0, 0.0), c(1.0, 1.0), None).unwrap();
    assert!((v - r2).abs() < 1e-15);
    let v = segment_integral(&b1, Product::PhiPsi, c(0.0, 0.0), c(1.0, 1.0), None).unwrap();
    assert!(v.abs() < 1e-15);
    // along ψ's knot line y = ½: ψ(½) = −1 (+ side), both directions
    for (p0, p1) in [(c(0.0, 0.5), c(1.0, 0.5)), (c(1.0, 0.5), c(0.0, 0.5))] {
        let v = segment_integral(&b1, Product::PhiPsi, p0, p1, None).unwrap();
        assert!((v + 1.0).abs() < 1e-15, "{v}");
    }

    let b2 = BSpline::new(2).unwrap();
    // linear φφ on the diagonal: √2 ∫_0^2 N_2(x)² dx = √2·2/3
    let v = segment_integral(&b2, pp, c(0.0, 0.0), c(2.0, 2.0), None).unwrap();
    assert!((v - r2 * 2.0 / 3.0).abs() < 1e-15, "{v}");
    // along the knot line x = 1 (N_2(1) = 1): ∫N_2(y) dy = 1; in cell (0, ·) it belongs to
    // cell 1 (half-open), so 0; in cells (1,0) and (1,1) it is ½ each
    let (p0, p1) = (c(1.0, -3.0), c(1.0, 5.0));
    assert!((segment_integral(&b2, pp, p0, p1, None).unwrap() - 1.0).abs() < 1e-15);
    assert_eq!(
        segment_integral(&b2, pp, p0, p1, Some((0, 0))).unwrap(),
        0.0
    );
    assert!((segment_integral(&b2, pp, p0, p1, Some((1, 0))).unwrap() - 0.5).abs() < 1e-15);
    assert!((segment_integral(&b2, pp, p0, p1, Some((1, 1))).unwrap() - 0.5).abs() < 1e-15);
    // any order: a horizontal line y = y0 through the support integrates ∫φ = 1, ∫ψ = 0
    for m in 1..=6 {
        let bs = BSpline::new(m).unwrap();
        for f in Product::ALL {
            let (fx, fy) = f.factors();
            let y0 = 0.37 * fy.support(&bs) as f64;
            let v =
                segment_integral(&bs, f, c(-2.0, y0), c(2.0 * m as f64 + 3.0, y0), None).unwrap();
            let expect = match fx {
                AxisFunction::Phi => fy.eval(&bs, y0),
                AxisFunction::Psi => 0.0,
            };
            assert!((v - expect).abs() < 1e-13, "m={m} {f}: {v} vs {expect}");
        }
    }
}

#[test]
fn zero_length_reversed_axis_parallel_and_corners() {
    let mut rng = Rng(99);
    for m in 1..=4 {
        let bs = BSpline::new(m).unwrap();
        for f in Product::ALL {
            let (sx, sy) = f.support(&bs);
            // zero length: 0, and one constant piece holding the point value (half-open)
            for p in [
                c(0.0, 0.0),
                c(1.0, 0.5),
                c(0.3, 0.7),
                c(sx as f64, 0.2),
                c(-0.1, 0.2),
            ] {
                assert_eq!(segment_integral(&bs, f, p, p, None).unwrap(), 0.0);
                let pieces = segment_pieces(&bs, f, p, p, None).unwrap();
                let inside = p.x >= 0.0 && p.x < sx as f64 && p.y >= 0.0 && p.y < sy as f64;
                assert_eq!(pieces.len(), inside as usize, "{p:?}");
                if inside {
                    let want = f.eval(&bs, p);
                    assert!((pieces[0].poly.eval(0.0) - want).abs() <= 1e-13 * f.magnitude(&bs));
                    assert_eq!((pieces[0].t0, pieces[0].dt), (0.0, 1.0));
                }
            }
            for _ in 0..20 {
                let p0 = c(
                    rng.range(-1.0, sx as f64 + 1.0),
                    rng.range(-1.0, sy as f64 + 1.0),
                );
                let p1 = c(
                    rng.range(-1.0, sx as f64 + 1.0),
                    rng.range(-1.0, sy as f64 + 1.0),
                );
                let a = segment_integral(&bs, f, p0, p1, None).unwrap();
                let b = segment_integral(&bs, f, p1, p0, None).unwrap();
                let bound = segment_integral_bound(&bs, f, p0, p1, None).unwrap()
                    + segment_integral_bound(&bs, f, p1, p0, None).unwrap();
                assert!((a - b).abs() <= bound, "reversed m={m} {f}");
                // axis-parallel, on and off knot lines, forward and reversed
                let k = (rng.next_u64() % (2 * sy as u64 + 1)) as f64 * 0.5;
                for y in [k, p0.y] {
                    check(&bs, f, c(p0.x, y), c(p1.x, y), None);
                    check(&bs, f, c(p1.x, y), c(p0.x, y), Some((1, (y as i64).max(0))));
                }
                let kx = (rng.next_u64() % (2 * sx as u64 + 1)) as f64 * 0.5;
                for x in [kx, p0.x] {
                    check(&bs, f, c(x, p0.y), c(x, p1.y), None);
                    check(&bs, f, c(x, p1.y), c(x, p0.y), Some(((x as i64).max(0), 0)));
                }
            }
            // through corners of the knot lattice at several angles
            for (p0, p1) in [
                (c(0.0, 0.0), c(sx as f64, sy as f64)),
                (c(0.5, 1.5), c(1.5, 0.5)),
                (c(-1.0, 3.0), c(3.0, -1.0)),
                (c(0.0, 1.0), c(2.0, 2.0)),
                (c(1.0, 1.0), c(1.5, 1.5)),
            ] {
                check(&bs, f, p0, p1, None);
                check(&bs, f, p1, p0, Some((1, 1)));
                check(&bs, f, p0, p1, Some((0, 0)));
            }
        }
    }
}

#[test]
fn huge_and_tiny_segments() {
    for m in 1..=4 {
        let bs = BSpline::new(m).unwrap();
        for f in Product::ALL {
            let (sx, sy) = f.support(&bs);
            // The line y = x + 0.25 from ±2^40 away vs. a short segment on the same line that
            // covers the support: same arc-length integral. Every crossing parameter here is
            // exact in f64, so the agreement is far tighter than the (R-dominated) bound.
            let big = (2.0f64).powi(40);
            let hp0 = c(-big, -big + 0.25);
            let hp1 = c(big, big + 0.25);
            let s = sx.max(sy) as f64 + 1.0;
            let short = segment_integral(&bs, f, c(-1.0, -0.75), c(s, s + 0.25), None).unwrap();
            let huge = segment_integral(&bs, f, hp0, hp1, None).unwrap();
            let bound = segment_integral_bound(&bs, f, hp0, hp1, None).unwrap();
            assert!((huge - short).abs() <= bound);
            assert!(
                (huge - short).abs() <= 1e-13,
                "m={m} {f}: {huge} vs {short}"
            );
            check(&bs, f, c(-1.0, -0.75), c(s, s + 0.25), None);
            // an axis-parallel line from 1e15 away: crossing parameters are NOT exact here;
            // the anchor construction keeps the result accurate anyway.
            let y0 = 0.3 * sy as f64;
            let far = segment_integral(&bs, f, c(-1e15, y0), c(1e15, y0), None).unwrap();
            let near = segment_integral(&bs, f, c(-1.0, y0), c(s, y0), None).unwrap();
            assert!((far - near).abs() <= 1e-12, "m={m} {f}: {far} vs {near}");
            // one end far away, the other inside the support
            let far = segment_integral(&bs, f, c(-1e15, y0), c(0.6, y0), None).unwrap();
            let near = segment_integral(&bs, f, c(-1.0, y0), c(0.6, y0), None).unwrap();
            assert!((far - near).abs() <= 1e-12, "m={m} {f}: {far} vs {near}");
            // a slanted line from far away: compare with the short segment of the same line
            // through the same two points near the support (R-dominated bound)
            let q0 = c(0.25, 0.5);
            let dir = c(3.0, 1.0);
            let a = q0 - dir * 2.0f64.powi(30);
            let b = q0 + dir * 2.0f64.powi(30);
            let v = segment_integral(&bs, f, a, b, None).unwrap();
            let w = segment_integral(&bs, f, q0 - dir * 4.0, q0 + dir * 4.0, None).unwrap();
            let bound = segment_integral_bound(&bs, f, a, b, None).unwrap();
            assert!(
                (v - w).abs() <= bound,
                "m={m} {f}: {v} vs {w} bound {bound:e}"
            );
            // tiny segments: ∫ ≈ L·f(midpoint) (f smooth inside a knot interval), and the
            // reference agrees
            for len in [1e-3, 1e-9, 1e-15, 1e-200] {
                let p0 = c(0.3, 0.2);
                let p1 = p0 + c(0.6, 0.8) * len;
                let d = p1 - p0;
                let l = (d.x * d.x + d.y * d.y).sqrt(); // the representable length (0 for 1e-200)
                let v = check(&bs, f, p0, p1, None);
                let mid = f.eval(&bs, p0 + 0.5 * d);
                assert!(
                    (v - l * mid).abs() <= 1e-12 * l + 1e3 * l * l,
                    "len {len}: {v}"
                );
            }
            // tiny coordinates: a segment of length ~1e-200 next to the origin corner
            let p0 = c(1e-200, 2e-200);
            let p1 = c(3e-200, 1e-200);
            check(&bs, f, p0, p1, None);
            check(&bs, f, p0, p1, Some((0, 0)));
            if m == 1 {
                let v = segment_integral(&bs, f, p0, p1, None).unwrap();
                let l = 5.0f64.sqrt() * 1e-200;
                assert!((v - l).abs() <= 1e-15 * l, "{v:e}");
            }
        }
    }
}

#[test]
fn pieces_reconstruct_point_values_and_expanded_integral_matches_gauss_legendre() {
    // Each piece's polynomial evaluated at τ equals the point evaluation f(P(t0 + τ)) from
    // BSpline::phi/psi (independent of the polynomial pieces).
    let mut rng = Rng(3);
    for m in 1..=5 {
        let bs = BSpline::new(m).unwrap();
        for f in Product::ALL {
            let (sx, sy) = f.support(&bs);
            for _ in 0..20 {
                let p0 = c(
                    rng.range(-1.0, sx as f64 + 1.0),
                    rng.range(-1.0, sy as f64 + 1.0),
                );
                let p1 = c(
                    rng.range(-1.0, sx as f64 + 1.0),
                    rng.range(-1.0, sy as f64 + 1.0),
                );
                let pieces = segment_pieces(&bs, f, p0, p1, None).unwrap();
                // two implementations of the integral: the expanded polynomials integrated
                // through their antiderivatives vs. segment_integral's Gauss–Legendre rule on
                // the unexpanded factors; they share only the breakpoints
                let expanded = integral_of_pieces(p0, p1, &pieces);
                let gl = segment_integral(&bs, f, p0, p1, None).unwrap();
                let bound = segment_integral_bound(&bs, f, p0, p1, None).unwrap();
                assert!(
                    (expanded - gl).abs() <= bound,
                    "m={m} {f}: {expanded} vs {gl}"
                );
                let mut prev = 0.0;
                for pc in &pieces {
                    assert!(pc.t0 >= prev && pc.dt > 0.0 && pc.t1 <= 1.0);
                    prev = pc.t1;
                    for frac in [0.1, 0.5, 0.9] {
                        let tau = frac * pc.dt;
                        let p = p0 + (pc.t0 + tau) * (p1 - p0);
                        let want = f.eval(&bs, p);
                        let got = pc.poly.eval(tau);
                        assert!(
                            (got - want).abs() <= 1e-12 * f.magnitude(&bs),
                            "m={m} {f}: {got} vs {want}"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn invalid_segments_are_clear_errors() {
    let bs = BSpline::new(2).unwrap();
    let f = Product::PhiPsi;
    match segment_integral(&bs, f, c(0.0, f64::NAN), c(1.0, 1.0), None) {
        Err(Error::NonFinite { index, .. }) => assert_eq!(index, vec![1]),
        other => panic!("{other:?}"),
    }
    match segment_pieces(&bs, f, c(0.0, 0.0), c(f64::INFINITY, 1.0), None) {
        Err(Error::NonFinite { index, .. }) => assert_eq!(index, vec![2]),
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        segment_integral(&bs, f, c(-1e308, 0.0), c(1e308, 1.0), None),
        Err(Error::Parameter { .. })
    ));
    // cells far outside (even near i64 limits) are simply empty
    assert_eq!(
        segment_integral(&bs, f, c(0.0, 0.0), c(1.0, 1.0), Some((i64::MAX, i64::MIN))).unwrap(),
        0.0
    );
    assert_eq!(
        segment_integral(&bs, f, c(0.0, 0.0), c(1.0, 1.0), Some((-1, 0))).unwrap(),
        0.0
    );
    assert!(Product::parse("phi").is_err());
    assert_eq!(Product::parse("psi_phi").unwrap(), Product::PsiPhi);
}
