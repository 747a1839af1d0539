//! `grid::dda2` against a brute-force reference: every face crossing of the segment found by
//! solving for each grid line, sorted, and the cell of each sub-interval's midpoint taken with
//! `floor` (half-open cells). Zero-length sub-intervals (corners) are dropped on both sides.

use brume::grid::dda2::{CellGrid2, Dda2Step};

use brume::num::rng::Lcg;

fn brute(g: &CellGrid2, p: [f64; 2], d: [f64; 2], t0: f64, t1: f64) -> Vec<([usize; 2], f64, f64)> {
    let Some((lo, hi, _)) = g.clip(p, d, t0, t1) else {
        return vec![];
    };
    let mut ts = vec![lo, hi];
    for a in 0..2 {
        if d[a] != 0.0 {
            for k in 0..=g.dims[a] {
                let t = (g.min[a] + k as f64 * g.cell[a] - p[a]) / d[a];
                if t > lo && t < hi {
                    ts.push(t);
                }
            }
        }
    }
    ts.sort_by(|a, b| a.partial_cmp(b).unwrap());
    ts.dedup();
    let mut out: Vec<([usize; 2], f64, f64)> = Vec::new();
    for w in ts.windows(2) {
        let mid = if w[1].is_infinite() {
            w[0] + 1.0
        } else {
            0.5 * (w[0] + w[1])
        };
        let c = [0, 1].map(|a| {
            (((p[a] + d[a] * mid) - g.min[a]) / g.cell[a])
                .floor()
                .clamp(0.0, (g.dims[a] - 1) as f64) as usize
        });
        out.push((c, w[0], w[1]));
    }
    out
}

fn check(g: CellGrid2, p: [f64; 2], d: [f64; 2], t0: f64, t1: f64) {
    let got: Vec<_> = g
        .traverse(p, d, t0, t1)
        .filter(|s| s.t_exit > s.t_enter)
        .collect();
    let want = brute(&g, p, d, t0, t1);
    assert_eq!(
        got.len(),
        want.len(),
        "{g:?} p={p:?} d={d:?}: {got:?} vs {want:?}"
    );
    let scale = 1e-12 * (1.0 + p[0].abs().max(p[1].abs()) / g.cell[0].min(g.cell[1]));
    for (s, w) in got.iter().zip(&want) {
        assert_eq!(s.cell, w.0, "{g:?} p={p:?} d={d:?}");
        assert!((s.t_enter - w.1).abs() <= scale * (1.0 + w.1.abs()) || s.t_enter == w.1);
        assert!(s.t_exit == w.2 || (s.t_exit - w.2).abs() <= scale * (1.0 + w.2.abs()));
    }
    check_tiling(&g, &g.traverse(p, d, t0, t1).collect::<Vec<_>>());
}

/// The steps tile the clipped interval without gaps, and there are at most `n0 + n1 + 1`.
fn check_tiling(g: &CellGrid2, steps: &[Dda2Step]) {
    for w in steps.windows(2) {
        assert_eq!(w[0].t_exit, w[1].t_enter);
    }
    assert!(steps.len() <= g.dims[0] + g.dims[1] + 1);
}

/// A random ray near `grid(h)`: origin up to one cell outside the 7×5 grid, direction in
/// [−1, 1)².
fn random_ray(r: &mut impl FnMut() -> f64, g: &CellGrid2, h: [f64; 2]) -> ([f64; 2], [f64; 2]) {
    let p = [
        g.min[0] + (r() * 9.0 - 1.0) * h[0],
        g.min[1] + (r() * 7.0 - 1.0) * h[1],
    ];
    let d = [r() * 2.0 - 1.0, r() * 2.0 - 1.0];
    (p, d)
}

fn grid(h: [f64; 2]) -> CellGrid2 {
    CellGrid2 {
        min: [-1.5, 2.0],
        cell: h,
        dims: [7, 5],
    }
}

#[test]
fn dda2_vs_brute_force_random_segments_and_level_cell_sizes() {
    let mut lcg = Lcg(12345);
    let mut r = || lcg.f();
    // coarse levels: cell sizes 1, 2, 4, 8 and anisotropic (ψ half cells)
    for h in [
        [1.0, 1.0],
        [2.0, 2.0],
        [4.0, 4.0],
        [8.0, 8.0],
        [0.5, 1.0],
        [0.37, 0.37],
    ] {
        let g = grid(h);
        for _ in 0..200 {
            let (p, d) = random_ray(&mut r, &g, h);
            check(g, p, d, 0.0, r() * 20.0 * h[0]);
        }
    }
}

#[test]
fn dda2_axis_parallel_negative_zero_edges_corners_reversed() {
    let g = grid([1.0, 1.0]);
    for d in [
        [1.0, 0.0],
        [-1.0, 0.0],
        [0.0, 1.0],
        [0.0, -1.0],
        [1.0, -0.0],
        [-0.0, -1.0],
        [-1.0, -0.0],
    ] {
        for &off in &[0.5, 0.0, 1.0, 3.0] {
            // off = 0, 1, 3: on a grid line (belongs to the + side)
            let p = if d[0] != 0.0 {
                [if d[0] > 0.0 { -3.0 } else { 8.0 }, 2.0 + off]
            } else {
                [-1.5 + off, if d[1] > 0.0 { 0.0 } else { 9.0 }]
            };
            check(g, p, d, 0.0, f64::INFINITY);
        }
    }
    // a ray on the max face is outside (half-open)
    assert_eq!(g.traverse([5.5, 0.0], [0.0, 1.0], 0.0, 100.0).count(), 0);
    // along the min face it is inside
    assert_eq!(g.traverse([-1.5, 0.0], [0.0, 1.0], 0.0, 100.0).count(), 5);
    // through corners, both diagonals, both ways
    for (p, d) in [
        ([-2.5, 1.0], [1.0, 1.0]),
        ([6.5, 8.0], [-1.0, -1.0]),
        ([-2.5, 8.0], [1.0, -1.0]),
        ([6.5, 1.0], [-1.0, 1.0]),
    ] {
        check(g, p, d, 0.0, f64::INFINITY);
        let cells: Vec<_> = g.traverse(p, d, 0.0, f64::INFINITY).collect();
        assert!(cells.len() <= 5);
    }
    // reversed segment visits the same cells in reverse order
    let a = [-1.0, 2.3];
    let b = [4.9, 6.1];
    let d = [b[0] - a[0], b[1] - a[1]];
    let fwd: Vec<_> = g.traverse(a, d, 0.0, 1.0).map(|s| s.cell).collect();
    let mut bwd: Vec<_> = g
        .traverse(b, [-d[0], -d[1]], 0.0, 1.0)
        .map(|s| s.cell)
        .collect();
    bwd.reverse();
    assert_eq!(fwd, bwd);
}

#[test]
fn dda2_boundary_start_zero_length_infinite_and_far_away() {
    let g = grid([1.0, 1.0]);
    // starting on the boundary, going in / out
    check(g, [-1.5, 3.2], [1.0, 0.3], 0.0, 50.0);
    assert_eq!(g.traverse([-1.5, 3.2], [-1.0, 0.3], 0.0, 50.0).count(), 0);
    check(g, [5.5, 3.2], [-1.0, 0.3], 0.0, 50.0);
    // zero length and empty ranges yield nothing
    assert_eq!(g.traverse([0.0, 3.0], [1.0, 0.0], 2.0, 2.0).count(), 0);
    assert_eq!(g.traverse([0.0, 3.0], [0.0, 0.0], 0.0, 0.0).count(), 0);
    // a zero direction with a positive range: one cell, the whole range
    let v: Vec<_> = g
        .traverse([0.0, 3.0], [0.0, -0.0], 0.0, f64::INFINITY)
        .collect();
    assert_eq!(v.len(), 1);
    assert_eq!(
        (v[0].cell, v[0].t_enter, v[0].t_exit),
        ([1, 1], 0.0, f64::INFINITY)
    );
    // 1e6 cells away: same cells as the ray started near the grid
    let d = [0.8, 0.6];
    let far = [-1e6 * 0.8, 3.1 - 1e6 * 0.6];
    let near: Vec<_> = g
        .traverse([-8.0, 3.1 - 6.0], d, 0.0, f64::INFINITY)
        .map(|s| s.cell)
        .collect();
    let got: Vec<_> = g
        .traverse(far, d, 0.0, f64::INFINITY)
        .map(|s| s.cell)
        .collect();
    assert_eq!(near, got);
    // and the loop stays bounded by the number of cells crossable even for huge t ranges
    assert!(g.traverse(far, d, 0.0, 1e300).count() <= 13);
}

/// `Dda2Fast` (division-free crossings, the exact kernel's traversal) against `Dda2` (the
/// reference: crossings by one division each from world coordinates, itself checked against
/// the brute force above) and against the brute force: the same cells in the same order, and
/// crossing times within `Dda2Fast`'s documented bound
/// `8·ε·(|t| + (|pl| + |pl + dl·t| + 1)/|dl|)` of `Dda2`'s (the larger over the moving axes).
fn check_recip(g: CellGrid2, p: [f64; 2], d: [f64; 2], t0: f64, t1: f64) {
    let want: Vec<_> = g.traverse(p, d, t0, t1).collect();
    let got: Vec<_> = g.traverse_fast(p, d, t0, t1).collect();
    let cells = |v: &[Dda2Step]| -> Vec<[usize; 2]> { v.iter().map(|s| s.cell).collect() };
    assert_eq!(
        cells(&got),
        cells(&want),
        "{g:?} p={p:?} d={d:?} [{t0}, {t1}]"
    );
    let bound = |t: f64| -> f64 {
        if t.is_infinite() {
            return 0.0;
        }
        // the larger of the two axes' bounds: a crossing comes from one axis
        let mut b: f64 = 0.0;
        for a in 0..2 {
            let pl = (p[a] - g.min[a]) / g.cell[a];
            let dl = d[a] / g.cell[a];
            if dl != 0.0 {
                b = b.max(
                    8.0 * f64::EPSILON / 2.0
                        * (t.abs() + (pl.abs() + (pl + dl * t).abs() + 1.0) / dl.abs()),
                );
            }
        }
        b
    };
    for (s, w) in got.iter().zip(&want) {
        for (x, y) in [(s.t_enter, w.t_enter), (s.t_exit, w.t_exit)] {
            assert!(
                x == y || (x - y).abs() <= bound(y),
                "{g:?} p={p:?} d={d:?}: {x} vs Dda2 {y} (bound {})",
                bound(y)
            );
        }
    }
    // tiling without gaps, bounded length, and agreement with the brute force
    check_tiling(&g, &got);
    let nz: Vec<_> = got
        .iter()
        .filter(|s| s.t_exit > s.t_enter)
        .map(|s| s.cell)
        .collect();
    let brute_cells: Vec<_> = brute(&g, p, d, t0, t1).iter().map(|w| w.0).collect();
    assert_eq!(nz, brute_cells, "{g:?} p={p:?} d={d:?}");
}

#[test]
fn dda2_recip_vs_dda2_random_rays_and_cell_sizes() {
    let mut lcg = Lcg(987654321);
    let mut r = || lcg.f();
    for h in [
        [1.0, 1.0],
        [2.0, 2.0],
        [8.0, 8.0],
        [0.5, 1.0],
        [0.37, 0.37],
        [0.1, 0.3],
    ] {
        let g = grid(h);
        for _ in 0..300 {
            let (p, d) = random_ray(&mut r, &g, h);
            check_recip(g, p, d, 0.0, r() * 20.0 * h[0]);
            check_recip(g, p, d, r(), f64::INFINITY);
        }
    }
    // a 64² grid as in the equal-error bench, long rays from outside
    let g = CellGrid2 {
        min: [0.0, 0.0],
        cell: [1.0, 1.0],
        dims: [64, 64],
    };
    for _ in 0..500 {
        let p = [r() * 200.0 - 68.0, r() * 200.0 - 68.0];
        let d = [r() * 2.0 - 1.0, r() * 2.0 - 1.0];
        check_recip(g, p, d, 0.0, f64::INFINITY);
    }
}

#[test]
fn dda2_recip_vs_dda2_axis_parallel_zeros_corners_knot_lines_boundaries() {
    let g = grid([1.0, 1.0]);
    for d in [
        [1.0, 0.0],
        [-1.0, 0.0],
        [0.0, 1.0],
        [0.0, -1.0],
        [1.0, -0.0],
        [-0.0, -1.0],
        [-1.0, -0.0],
        [-0.0, 0.0],
    ] {
        for &off in &[0.5, 0.0, 1.0, 3.0] {
            let p = if d[0] != 0.0 {
                [if d[0] > 0.0 { -3.0 } else { 8.0 }, 2.0 + off]
            } else {
                [-1.5 + off, if d[1] > 0.0 { 0.0 } else { 9.0 }]
            };
            for t1 in [f64::INFINITY, 4.0, 0.0] {
                check_recip(g, p, d, 0.0, t1);
            }
        }
    }
    // half-open box: on the max face outside, along the min face inside
    assert_eq!(
        g.traverse_fast([5.5, 0.0], [0.0, 1.0], 0.0, 100.0).count(),
        0
    );
    assert_eq!(
        g.traverse_fast([-1.5, 0.0], [0.0, 1.0], 0.0, 100.0).count(),
        5
    );
    // through corners (both axes step at once), both diagonals, both ways, and slope 2
    for (p, d) in [
        ([-2.5, 1.0], [1.0, 1.0]),
        ([6.5, 8.0], [-1.0, -1.0]),
        ([-2.5, 8.0], [1.0, -1.0]),
        ([6.5, 1.0], [-1.0, 1.0]),
        ([-1.5, 2.0], [1.0, 2.0]),
        ([-1.5, 2.0], [0.5, 0.25]),
        ([5.5, 7.0], [-2.0, -1.0]),
    ] {
        check_recip(g, p, d, 0.0, f64::INFINITY);
        assert!(g.traverse_fast(p, d, 0.0, f64::INFINITY).count() <= 7);
    }
    // starting on the boundary, going in / out; zero length; zero direction
    check_recip(g, [-1.5, 3.2], [1.0, 0.3], 0.0, 50.0);
    assert_eq!(
        g.traverse_fast([-1.5, 3.2], [-1.0, 0.3], 0.0, 50.0).count(),
        0
    );
    check_recip(g, [5.5, 3.2], [-1.0, 0.3], 0.0, 50.0);
    assert_eq!(g.traverse_fast([0.0, 3.0], [1.0, 0.0], 2.0, 2.0).count(), 0);
    assert_eq!(g.traverse_fast([0.0, 3.0], [0.0, 0.0], 0.0, 0.0).count(), 0);
    assert_eq!(g.traverse_fast([0.0, 3.0], [1.0, 0.0], 3.0, 2.0).count(), 0);
    let v: Vec<_> = g
        .traverse_fast([0.0, 3.0], [0.0, -0.0], 0.0, f64::INFINITY)
        .collect();
    assert_eq!(
        v.iter()
            .map(|s| (s.cell, s.t_enter, s.t_exit))
            .collect::<Vec<_>>(),
        vec![([1, 1], 0.0, f64::INFINITY)]
    );
    // non-finite inputs yield nothing, as Dda2
    assert_eq!(
        g.traverse_fast([f64::NAN, 3.0], [1.0, 0.0], 0.0, 9.0)
            .count(),
        0
    );
    assert_eq!(
        g.traverse_fast([0.0, 3.0], [f64::INFINITY, 0.0], 0.0, 9.0)
            .count(),
        0
    );
    assert_eq!(
        g.traverse_fast([0.0, 3.0], [1.0, 0.0], f64::NAN, 9.0)
            .count(),
        0
    );
    // far away: same cells as Dda2, bounded
    let d = [0.8, 0.6];
    let far = [-1e6 * 0.8, 3.1 - 1e6 * 0.6];
    check_recip(g, far, d, 0.0, f64::INFINITY);
    assert!(g.traverse_fast(far, d, 0.0, 1e300).count() <= 13);
}
