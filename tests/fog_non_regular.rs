//! NonRegular (9.1.3) against Exact::layers and Exact. References: Exact::layers (exact layer
//! integration, checked against pointwise quadrature) — at d_ε = 0 the non-regular grid is the
//! same function; and, for d_ε > 0, a pointwise reference built here from its definition
//! (each finest cell's level, density = P_app of that level), integrated by support::fog's
//! quadrature.

mod support;
use brume::fog::layers::{decompose, deconstructed};
use brume::fog::{
    Exact, FogModel, LayerExtension, NonRegular, RayIntegrator, Vertical, VerticalForm,
};
use support::fog::*;

fn model(m: usize, b: LayerExtension, map: &[f64]) -> FogModel {
    let mut f = FogModel::from_fogmap(
        map,
        8,
        8,
        m,
        b,
        [0.5, -1.0],
        1.0,
        Vertical::new(0.6, 0.1).unwrap(),
    )
    .unwrap();
    decompose(&mut f, 2).unwrap();
    f
}

fn rays(n: usize, seed: u64) -> Vec<brume::fog::Ray> {
    let mut r = Lcg(seed);
    (0..n)
        .map(|k| {
            let o = [r.range(-2.0, 10.0), r.range(-1.0, 1.5), r.range(-3.0, 8.0)];
            let d = if k % 3 == 0 {
                [-0.0, 0.0, 1.0]
            } else {
                [r.range(-1.0, 1.0), r.range(-0.2, 0.2), r.range(-1.0, 1.0)]
            };
            ray(o, d, r.range(1.0, 15.0))
        })
        .collect()
}

#[test]
fn non_regular_at_zero_threshold_equals_exact_layers() {
    for m in 1..=3 {
        for b in [LayerExtension::Zero, LayerExtension::Periodic] {
            let f = model(m, b, &fogmap(8, 8, m as u64));
            let e = Exact::layers(&f);
            let nr = NonRegular::new(&f, 2, 0.0, VerticalForm::Exact, f64::INFINITY).unwrap();
            for r in rays(12, 3) {
                let (a, c) = (nr.optical_depth(&r), e.optical_depth(&r));
                assert!(
                    (a - c).abs() <= 1e-11 * (1.0 + c.abs()),
                    "m={m} {b:?}: non-regular {a} vs exact-layers {c}"
                );
            }
        }
    }
}

#[test]
fn non_regular_coarsens_flat_regions_and_matches_its_definition() {
    // A map flat on its left half: the grid must use coarse cells there, and with d_ε = 0 still
    // integrate exactly (coarse P_app equals the full spline where finer details vanish).
    // Haar details vanish exactly where the map is flat, so d_ε = 0 already coarsens there
    // (for m ≥ 2 the semi-orthogonal analysis filters are infinite: details near a flat region
    // are tiny but not zero, and d_ε = 0 coarsens nothing — see notes/errata.md).
    for m in [1usize] {
        let mut map = fogmap(8, 8, 11);
        for i in 0..8 {
            for j in 0..4 {
                map[i * 8 + j] = 0.5;
            }
        }
        let f = model(m, LayerExtension::Periodic, &map);
        let nr = NonRegular::new(&f, 2, 0.0, VerticalForm::Exact, f64::INFINITY).unwrap();
        let per = nr.cells_per_level();
        assert!(
            per[0] + per[1] > 0,
            "m={m}: no coarse cell in a flat region: {per:?}"
        );
        let e = Exact::layers(&f);
        for r in rays(10, 5) {
            let (a, c) = (nr.optical_depth(&r), e.optical_depth(&r));
            assert!(
                (a - c).abs() <= 1e-11 * (1.0 + c.abs()),
                "m={m}: {a} vs {c}"
            );
        }
    }
    // d_ε > 0 (Haar): against the definition evaluated pointwise — density in each finest cell
    // = P_app at the cell's level, where the level is the coarsest whose cell has no
    // significant finer P_det coefficient (Haar: supports are the cells).
    let f = model(1, LayerExtension::Zero, &fogmap(8, 8, 2));
    let d_eps = 0.08;
    let nr = NonRegular::new(&f, 2, d_eps, VerticalForm::Exact, f64::INFINITY).unwrap();
    let (det, app) = deconstructed(&f, 2).unwrap();
    let sig = |k: usize, x: i64, z: i64| -> bool {
        let d = &det[k];
        let (j, i) = (x - d.off[0], z - d.off[1]);
        j >= 0
            && i >= 0
            && (j as usize) < d.cols
            && (i as usize) < d.rows
            && d.coefs[i as usize * d.cols + j as usize].abs() > d_eps
    };
    let level_of = |fx: i64, fz: i64| -> usize {
        'j: for j in 0..=2usize {
            for k in j + 1..=2 {
                let s = 2 - k;
                // every level-k cell inside the level-j cell of (fx, fz)
                let (bx, bz) = (
                    fx.div_euclid(1 << (2 - j)) << (k - j),
                    fz.div_euclid(1 << (2 - j)) << (k - j),
                );
                for dz in 0..(1i64 << (k - j)) {
                    for dx in 0..(1i64 << (k - j)) {
                        let _ = s;
                        if sig(k, bx + dx, bz + dz) {
                            continue 'j;
                        }
                    }
                }
            }
            return j;
        }
        2
    };
    let rho = |p: glam::DVec3| -> f64 {
        let (x, z) = (p.x - f.origin[0], p.z - f.origin[1]);
        let (fx, fz) = (x.floor() as i64, z.floor() as i64);
        let j = level_of(fx, fz);
        app[j].eval(x, z) * f.vertical.eval(p.y)
    };
    let mut coarse = 0;
    for r in rays(12, 8) {
        let got = nr.optical_depth(&r);
        let (want, abs) =
            integrate_fn(&rho, 1.0, f.origin, f.vertical.fog_y, f.vertical.lambda, &r);
        assert!(
            (got - want).abs() <= 1e-12 * abs + 1e-300,
            "{got} vs {want}"
        );
        coarse += 1;
    }
    assert!(coarse > 0);
    let per = nr.cells_per_level();
    assert!(
        per[0] + per[1] > 0,
        "d_ε = {d_eps} coarsened nothing: {per:?}"
    );
    // linear, flat half, small threshold: coarse cells appear and the result stays close
    let mut map = fogmap(8, 8, 11);
    for i in 0..8 {
        for j in 0..4 {
            map[i * 8 + j] = 0.5;
        }
    }
    let f = model(2, LayerExtension::Periodic, &map);
    let zero = NonRegular::new(&f, 2, 0.0, VerticalForm::Exact, f64::INFINITY).unwrap();
    assert_eq!(zero.cells_per_level()[2], 64);
    // the coarsening is monotone in d_ε (a larger threshold never refines a cell)
    let mut prev = 0;
    for de in [1e-3, 1e-2, 0.1, 0.3, 1.0] {
        let per = NonRegular::new(&f, 2, de, VerticalForm::Exact, f64::INFINITY)
            .unwrap()
            .cells_per_level();
        let coarse = per[0] + per[1];
        assert!(coarse >= prev, "{de}: {per:?}");
        prev = coarse;
    }
    assert!(prev > 0, "linear: nothing coarsened even at d_ε = 1");
    // and the m = 2 grid integrates its own definition: P_app of each cell's level
    let nr = NonRegular::new(&f, 2, 0.3, VerticalForm::Exact, f64::INFINITY).unwrap();
    let (_, app) = deconstructed(&f, 2).unwrap();
    let rho = |p: glam::DVec3| -> f64 {
        let (x, z) = (p.x - f.origin[0], p.z - f.origin[1]);
        match nr.level_at(x, z) {
            Some(j) => app[j].eval(x, z) * f.vertical.eval(p.y),
            None => 0.0,
        }
    };
    for r in rays(12, 8) {
        let got = nr.optical_depth(&r);
        let (want, abs) =
            integrate_fn(&rho, 1.0, f.origin, f.vertical.fog_y, f.vertical.lambda, &r);
        assert!(
            (got - want).abs() <= 1e-12 * abs + 1e-300,
            "m=2: {got} vs {want}"
        );
    }
}

/// The larger-cell traversal (`optical_depth`) against the reference finest-cell walk
/// (`optical_depth_finest_walk`: the finest DDA, consecutive finest cells of one larger cell
/// merged): both must integrate the same intervals, so they agree bit for bit — on random rays
/// and on the DDA's edge cases (axis-parallel with ±0.0 components, along cell edges and
/// larger-cell edges, through corners, reversed, starting on the boundary or inside, zero
/// length, t_max = ∞), over coarsened grids (Haar, a half-flat map, d_ε > 0; linear, quadratic;
/// zero and periodic), 3 levels so larger cells span 2, 4 and 8 finest cells. The trace (one
/// step per larger cell) must also have fewer steps than the finest walk has cells somewhere.
#[test]
fn larger_cell_traversal_equals_finest_walk_bitwise_on_edge_rays() {
    // a map flat on its left half (coarsens) and varied on its right half
    let n = 16;
    let base = fogmap(n, n, 11);
    let map: Vec<f64> = (0..n * n)
        .map(|k| if k % n < n / 2 { 0.5 } else { base[k] })
        .collect();
    let mut edge_rays = Vec::new();
    for (o, dir, t) in [
        ([-3.0, 0.2, 2.0], [1.0, 0.0, -0.0], 40.0),
        ([-3.0, 0.2, 3.0], [1.0, 0.0, 0.0], 40.0), // along a finest edge (z0 = -1 + 4)
        ([-3.0, 0.2, 7.0], [1.0, 0.0, 0.0], f64::INFINITY), // along a larger-cell edge
        ([4.5, 0.2, -5.0], [-0.0, 0.1, 1.0], 40.0), // along x = 4.5 (an edge)
        ([0.5, 0.3, -1.0], [1.0, 0.0, 1.0], 40.0), // through the corners of every level
        ([16.5, 0.3, 15.0], [-1.0, 0.0, -1.0], 40.0), // reversed, from the far corner
        ([8.5, 0.3, 3.0], [1.0, 0.0, 2.0], 40.0),  // from the boundary between halves
        ([6.1, 0.4, 5.2], [0.3, -0.05, -0.8], 9.0), // from inside
        ([6.1, 0.4, 5.2], [0.3, -0.05, -0.8], 0.0), // zero length
        ([6.1, 0.4, 5.2], [0.0, 1.0, 0.0], f64::INFINITY), // vertical, t_max = ∞
        ([-2.0, 0.3, -3.0], [2.0, 0.0, 1.0], 60.0), // crosses corners of coarse cells
    ] {
        edge_rays.push(ray(o, dir, t));
    }
    let mut r = Lcg(5);
    for _ in 0..60 {
        let o = [r.range(-4.0, 20.0), r.range(-1.0, 1.5), r.range(-5.0, 18.0)];
        let d = [r.range(-1.0, 1.0), r.range(-0.2, 0.2), r.range(-1.0, 1.0)];
        edge_rays.push(ray(o, d, r.range(0.5, 40.0)));
    }
    let mut fewer = false;
    for (m, b, eps) in [
        (1, LayerExtension::Zero, 0.0),
        (1, LayerExtension::Zero, 0.05),
        (1, LayerExtension::Periodic, 0.05),
        (2, LayerExtension::Zero, 0.1),
        (2, LayerExtension::Periodic, 0.1),
        (3, LayerExtension::Zero, 0.2),
    ] {
        let mut f = FogModel::from_fogmap(
            &map,
            n,
            n,
            m,
            b,
            [0.5, -1.0],
            1.0,
            Vertical::new(0.6, 0.1).unwrap(),
        )
        .unwrap();
        decompose(&mut f, 3).unwrap();
        for form in [VerticalForm::Exact, VerticalForm::Corrected] {
            let nr = NonRegular::new(&f, 3, eps, form, f64::INFINITY).unwrap();
            let per = nr.cells_per_level();
            assert!(
                per[..3].iter().sum::<usize>() > 0,
                "m={m} {b:?}: nothing coarsened"
            );
            for (k, ray) in edge_rays.iter().enumerate() {
                let (a, c) = (nr.optical_depth(ray), nr.optical_depth_finest_walk(ray));
                assert_eq!(
                    a.to_bits(),
                    c.to_bits(),
                    "m={m} {b:?} ε={eps} ray {k}: larger cells {a} vs finest walk {c}"
                );
                let steps = nr.trace(ray);
                let g = f.spline.piece_grid();
                let fine_cells = g
                    .traverse(
                        [ray.origin.x - 0.5, ray.origin.z + 1.0],
                        [ray.dir.x, ray.dir.z],
                        0.0,
                        ray.t_max,
                    )
                    .count();
                fewer |= steps.len() * 2 <= fine_cells && fine_cells > 4;
            }
        }
    }
    assert!(fewer, "no ray crossed larger cells");
}
