//! The sampled patch table (src/patch/table.rs) against its contract (src/patch/mod.rs docs).
//!
//! The reference for every entry is `segment_integral` (validated against an independent
//! Gauss–Legendre reference and closed forms in tests/patch_exact.rs) evaluated at sample
//! positions and texel addresses that this file computes by hand from the written contract,
//! plus closed forms for Haar and linear entries.

use brume::num::rng::Lcg;

use brume::bspline::BSpline;
use brume::patch::{
    closed_cell_integral, exact_patch, snap, snapped_value, table_error, AxisFunction, Patch,
    PatchTable, Product,
};
use glam::DVec2;

fn c(x: f64, y: f64) -> DVec2 {
    DVec2::new(x, y)
}

/// Texel address written out from the contract (rules 6–7), independently of the library.
fn contract_texel(m: usize, n: usize, p: Patch, [a, b, cc, d]: [usize; 4]) -> (usize, usize) {
    let s1 = m;
    let (fx, fy) = p.product.factors();
    let bx = if fx == AxisFunction::Phi {
        p.i
    } else {
        s1 + p.i
    };
    let by = if fy == AxisFunction::Phi {
        p.j
    } else {
        s1 + p.j
    };
    (bx * n * n + a * n + b, by * n * n + cc * n + d)
}

#[test]
fn table_layout_every_entry_vs_segment_integral() {
    for (m, n) in [(1, 4), (2, 3), (3, 2)] {
        let bs = BSpline::new(m).unwrap();
        let t = PatchTable::build(&bs, n).unwrap();
        let side = (m + 2 * m - 1) * n * n;
        assert_eq!(t.side(), side);
        assert_eq!(t.texels().len(), side * side);
        let patches = Patch::all(&bs);
        let (s1, s2) = (m, 2 * m - 1);
        assert_eq!(patches.len(), s1 * s1 + s1 * s2 + s2 * s1 + s2 * s2);
        let mut seen = vec![false; side * side];
        for p in patches {
            for a in 0..n {
                for b in 0..n {
                    for cc in 0..n {
                        for d in 0..n {
                            let (col, row) = contract_texel(m, n, p, [a, b, cc, d]);
                            assert_eq!(t.texel(p, a, b, cc, d).unwrap(), (col, row));
                            let u = |k: usize| k as f64 / (n - 1) as f64;
                            let (i, j) = (p.i as f64, p.j as f64);
                            let want = closed_cell_integral(
                                &bs,
                                p.product,
                                c(i + u(a), j + u(b)),
                                c(i + u(cc), j + u(d)),
                                (p.i as i64, p.j as i64),
                            )
                            .unwrap() as f32;
                            assert_eq!(t.texels()[row * side + col], want, "{p:?} {a}{b}{cc}{d}");
                            seen[row * side + col] = true;
                        }
                    }
                }
            }
        }
        // the patches tile the texture exactly
        assert!(seen.iter().all(|&s| s));
    }
}

#[test]
fn table_entries_vs_closed_forms_and_edge_rule() {
    // Haar, n = 2: samples at the corners. φφ patch (0,0) = 1 on [0,1)².
    let b1 = BSpline::new(1).unwrap();
    let t = PatchTable::build(&b1, 2).unwrap();
    let p = Patch::new(&b1, Product::PhiPhi, 0, 0).unwrap();
    let at = |p: Patch, q: [usize; 4]| {
        let (col, row) = t.texel(p, q[0], q[1], q[2], q[3]).unwrap();
        t.texels()[row * t.side() + col] as f64
    };
    assert_eq!(at(p, [0, 0, 1, 1]), std::f64::consts::SQRT_2 as f32 as f64);
    assert_eq!(at(p, [0, 0, 1, 0]), 1.0); // bottom edge belongs to the cell
    assert_eq!(at(p, [0, 1, 1, 1]), 1.0); // top edge: limit from inside (closed cell)
    assert_eq!(at(p, [0, 0, 0, 1]), 1.0); // left edge
    assert_eq!(at(p, [1, 0, 1, 1]), 1.0); // right edge: limit from inside
                                          // Haar ψφ patch (0,0): ψ = +1 on [0,½), −1 on [½,1): right edge sees −1, left edge +1
    let r = Patch::new(&b1, Product::PsiPhi, 0, 0).unwrap();
    assert_eq!(at(r, [1, 0, 1, 1]), -1.0);
    assert_eq!(at(r, [0, 0, 0, 1]), 1.0);
    assert_eq!(at(p, [1, 1, 1, 1]), 0.0); // zero length
                                          // Haar ψψ patch (0,0): ψ(x)ψ(y) = ±1; the diagonal sees +1 everywhere → √2
    let q = Patch::new(&b1, Product::PsiPsi, 0, 0).unwrap();
    assert_eq!(at(q, [0, 0, 1, 1]), std::f64::consts::SQRT_2 as f32 as f64);
    // the anti-diagonal: +1·(−1) on both halves → −√2
    assert_eq!(at(q, [0, 1, 1, 0]), -std::f64::consts::SQRT_2 as f32 as f64);

    // Linear, n = 3: φφ in cell (0,0) is x·y; in cell (1,0) it is (2 − x)·y.
    let b2 = BSpline::new(2).unwrap();
    let t2 = PatchTable::build(&b2, 3).unwrap();
    let look = |p: Patch, e: DVec2, x: DVec2| t2.lookup(p, e, x).unwrap();
    let p00 = Patch::new(&b2, Product::PhiPhi, 0, 0).unwrap();
    let p10 = Patch::new(&b2, Product::PhiPhi, 1, 0).unwrap();
    // diagonal of cell (0,0): √2 ∫ t² = √2/3
    let v = look(p00, c(0.0, 0.0), c(1.0, 1.0));
    assert!((v - std::f64::consts::SQRT_2 / 3.0).abs() < 1e-7, "{v}");
    // y = ½ across cell (1,0): ∫(1 − u)·½ du = ¼ (cell-local u = x − 1)
    let v = look(p10, c(0.0, 0.5), c(1.0, 0.5));
    assert!((v - 0.25).abs() < 1e-7, "{v}");
    // along the top edge y = 1 of cell (0,0): ∫ x·1 dx = ½; along the right edge: ∫ 1·y = ½
    let v = look(p00, c(0.0, 1.0), c(1.0, 1.0));
    assert!((v - 0.5).abs() < 1e-7, "{v}");
    let v = look(p00, c(1.0, 1.0), c(1.0, 0.0));
    assert!((v - 0.5).abs() < 1e-7, "{v}");
}

#[test]
fn lookup_snapping_rule() {
    assert_eq!(snap(3, 0.0), 0);
    assert_eq!(snap(3, 0.2499), 0);
    assert_eq!(snap(3, 0.25), 1); // tie goes up
    assert_eq!(snap(3, 0.74), 1);
    assert_eq!(snap(3, 0.75), 2);
    assert_eq!(snap(3, 1.0), 2);
    assert_eq!(snap(3, 1.5), 2);
    assert_eq!(snap(3, -0.3), 0);
    assert_eq!(snap(3, f64::NAN), 0);
    assert_eq!(snap(17, 1.0 - 1e-17), 16);
    let bs = BSpline::new(2).unwrap();
    let t = PatchTable::build(&bs, 3).unwrap();
    let p = Patch::new(&bs, Product::PsiPhi, 2, 1).unwrap();
    // (0.26, 0) → sample (1, 0); (1, 0.74) → sample (2, 1)
    let (col, row) = t.texel(p, 1, 0, 2, 1).unwrap();
    assert_eq!((col, row), contract_texel(2, 3, p, [1, 0, 2, 1]));
    let want = t.texels()[row * t.side() + col] as f64;
    assert_eq!(t.lookup(p, c(0.26, 0.0), c(1.0, 0.74)).unwrap(), want);
    // a hand-computed address: ψφ patch (2,1), start (1,2), end (0,1), n = 3:
    // bx = s1 + 2 = 4, by = 1 → (4·9 + 1·3 + 2, 1·9 + 0·3 + 1) = (41, 10)
    assert_eq!(t.texel(p, 1, 2, 0, 1).unwrap(), (41, 10));
    // lookup agrees with snapped_value (computed without the table) on random points
    let mut lcg = Lcg(1);
    let mut u = || lcg.f();
    for n in [2, 3, 5] {
        let t = PatchTable::build(&bs, n).unwrap();
        for p in Patch::all(&bs) {
            for _ in 0..10 {
                let (e, x) = (c(u(), u()), c(u(), u()));
                assert_eq!(
                    t.lookup(p, e, x).unwrap(),
                    snapped_value(&bs, n, p, e, x).unwrap()
                );
                // the exact counterpart at the snapped samples, rounded to f32, is the texel
                let sp = |v: f64| snap(n, v) as f64 / (n - 1) as f64;
                let (es, xs) = (c(sp(e.x), sp(e.y)), c(sp(x.x), sp(x.y)));
                let ex = exact_patch(&bs, p, es, xs).unwrap() as f32 as f64;
                assert_eq!(t.lookup(p, e, x).unwrap(), ex);
            }
        }
    }
}

#[test]
fn exr_file_row_order_and_round_trip() {
    let bs = BSpline::new(2).unwrap();
    let t = PatchTable::build(&bs, 3).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.exr");
    t.write_exr(&path).unwrap();
    // read with the exr crate directly: pixel (x, y) with y = 0 the file's first line
    use exr::prelude::{ReadChannels as _, ReadLayers as _};
    let img = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(&path)
        .unwrap();
    let layer = img.layer_data;
    assert_eq!((layer.size.0, layer.size.1), (t.side(), t.side()));
    assert_eq!(layer.channel_data.list.len(), 1);
    assert_eq!(layer.channel_data.list[0].name.to_string(), "R");
    let data: Vec<f32> = layer.channel_data.list[0]
        .sample_data
        .values_as_f32()
        .collect();
    let p = Patch::new(&bs, Product::PhiPsi, 1, 2).unwrap();
    let (col, row) = t.texel(p, 0, 1, 2, 2).unwrap();
    assert!(row > t.side() / 2); // φψ sits in the lower block rows
    assert_eq!(data[row * t.side() + col], t.texels()[row * t.side() + col]);
    assert_eq!(data, t.texels());
    // round trip through brume's reader
    let back = PatchTable::read_exr(&path, &bs).unwrap();
    assert_eq!(back, t);
    // wrong basis: the side does not fit (s1 + s2)·n² = 8·n²
    let err = PatchTable::read_exr(&path, &BSpline::new(3).unwrap()).unwrap_err();
    assert!(err.to_string().contains("not a patch table"), "{err}");
}

#[test]
fn build_is_bit_identical_across_thread_counts() {
    let bs = BSpline::new(3).unwrap();
    let build = |k: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(k)
            .build()
            .unwrap()
            .install(|| PatchTable::build(&bs, 3).unwrap())
    };
    let a = build(1);
    assert_eq!(a, build(2));
    assert_eq!(a, build(8));
}

#[test]
fn table_error_decreases_with_n() {
    for m in [1, 2, 3] {
        let bs = BSpline::new(m).unwrap();
        for interior in [false, true] {
            let e: Vec<f64> = [2, 4, 8, 16]
                .iter()
                .map(|&n| table_error(&bs, n, 2000, interior, 42).unwrap().rel_rms)
                .collect();
            assert!(e[0] > e[1] && e[1] > e[2] && e[2] > e[3], "m={m} {e:?}");
            assert!(e[3] > 1e-4 && e[3] < 0.2, "m={m} {e:?}");
        }
    }
}

#[test]
fn invalid_inputs_are_clear_errors() {
    let bs = BSpline::new(2).unwrap();
    assert!(PatchTable::build(&bs, 1).is_err());
    assert!(PatchTable::build(&bs, 0).is_err());
    assert!(PatchTable::build(&bs, usize::MAX).is_err());
    assert!(PatchTable::build(&bs, 58).is_err()); // 5·58² = 16820 > 16384
    assert!(Patch::new(&bs, Product::PhiPsi, 2, 0).is_err());
    assert!(Patch::new(&bs, Product::PhiPsi, 1, 2).is_ok());
    let t = PatchTable::build(&bs, 2).unwrap();
    let p = Patch::new(&bs, Product::PsiPsi, 2, 2).unwrap();
    assert!(t.lookup(p, c(f64::NAN, 0.0), c(1.0, 1.0)).is_err());
    // a patch valid for another order is refused by this table
    let b3 = BSpline::new(3).unwrap();
    let p3 = Patch::new(&b3, Product::PsiPsi, 4, 0).unwrap();
    assert!(t.lookup(p3, c(0.0, 0.0), c(1.0, 1.0)).is_err());
    assert!(t.texel(p, 2, 0, 0, 0).is_err());
}

#[test]
fn half_precision_table_rounds_every_texel_once() {
    let bs = BSpline::new(2).unwrap();
    let t = PatchTable::build(&bs, 3).unwrap();
    let h = t.rounded(brume::io::Dtype::F16);
    assert_eq!(h.side(), t.side());
    let mut changed = 0;
    for (a, b) in t.texels().iter().zip(h.texels()) {
        // reference: the half crate's own conversion, texel by texel
        assert_eq!(*b, half::f16::from_f32(*a).to_f32());
        assert!((a - b).abs() <= a.abs() * 4.9e-4 + 6e-8);
        changed += (a != b) as usize;
    }
    assert!(changed > 0);
    assert_eq!(t.rounded(brume::io::Dtype::F32), t);
}

/// Eq. 8.18 with the documented patch indexing: in grid cell (p, q) the function of coefficient
/// (p − r, q − s) is read from its patch (r, s). The sum over the cells a segment crosses of
/// Σ_{r,s} C[p−r][q−s]·exact_patch(patch (r, s), entry, exit) must equal the reference
/// Σ_{k,l} C[k][l]·∫ f(x − k, y − l) ds over the whole segment (segment_integral on the
/// shifted segment, no cells) — two different decompositions of the same integral.
#[test]
fn eq_8_18_cell_sum_of_patches_vs_whole_segment_integrals() {
    let mut lcg = Lcg(77);
    let mut u = || lcg.f();
    for m in 1..=3 {
        let bs = BSpline::new(m).unwrap();
        for f in Product::ALL {
            let (dx, dy) = f.support(&bs);
            let (nk, nl) = (4usize, 3usize);
            let coef: Vec<f64> = (0..nk * nl).map(|_| u() * 2.0 - 1.0).collect();
            let w = (nk + dx) as f64;
            let h = (nl + dy) as f64;
            for _ in 0..10 {
                let p0 = c(u() * w - 0.5, u() * h - 0.5);
                let p1 = c(u() * w - 0.5, u() * h - 0.5);
                let mut reference = 0.0;
                for k in 0..nk {
                    for l in 0..nl {
                        let o = c(k as f64, l as f64);
                        reference += coef[k * nl + l]
                            * brume::patch::segment_integral(&bs, f, p0 - o, p1 - o, None).unwrap();
                    }
                }
                let d = p1 - p0;
                let len = d.length();
                let mut sum = 0.0;
                for p in -1..(nk + dx) as i64 + 1 {
                    for q in -1..(nl + dy) as i64 + 1 {
                        // clip the segment to the cell [p, p+1) × [q, q+1) (Liang–Barsky)
                        let (mut t0, mut t1) = (0.0f64, 1.0f64);
                        for (a, da, lo) in [(p0.x, d.x, p as f64), (p0.y, d.y, q as f64)] {
                            if da == 0.0 {
                                if !(a >= lo && a < lo + 1.0) {
                                    t1 = -1.0;
                                }
                            } else {
                                let (ea, eb) = ((lo - a) / da, (lo + 1.0 - a) / da);
                                t0 = t0.max(ea.min(eb));
                                t1 = t1.min(ea.max(eb));
                            }
                        }
                        if t1 <= t0 || len == 0.0 {
                            continue;
                        }
                        let cell = c(p as f64, q as f64);
                        let e = p0 + t0 * d - cell;
                        let x = p0 + t1 * d - cell;
                        for r in 0..dx {
                            for s in 0..dy {
                                let (k, l) = (p - r as i64, q - s as i64);
                                if k < 0 || l < 0 || k >= nk as i64 || l >= nl as i64 {
                                    continue;
                                }
                                let patch = Patch::new(&bs, f, r, s).unwrap();
                                sum += coef[k as usize * nl + l as usize]
                                    * exact_patch(&bs, patch, e, x).unwrap();
                            }
                        }
                    }
                }
                let scale: f64 = coef.iter().map(|v| v.abs()).sum::<f64>() * f.magnitude(&bs);
                assert!(
                    (sum - reference).abs() <= 1e-12 * scale * (1.0 + len),
                    "m={m} {f}: {sum} vs {reference}"
                );
            }
        }
    }
}

/// cell_patch_integrals (one walk for all patches) vs exact_patch called per patch (one walk
/// each, on the patch's own cell in function coordinates): two implementations sharing the
/// piece evaluation but not the geometry.
#[test]
fn cell_patch_integrals_vs_exact_patch_per_patch() {
    use brume::patch::{cell_patch_integrals, segment_integral_bound};
    let mut lcg = Lcg(5);
    let mut u = || lcg.f();
    for m in 1..=4 {
        let bs = BSpline::new(m).unwrap();
        for f in Product::ALL {
            let (sx, sy) = f.support(&bs);
            let mut out = vec![0.0; sx * sy];
            let mut segs: Vec<(DVec2, DVec2)> =
                (0..15).map(|_| (c(u(), u()), c(u(), u()))).collect();
            segs.extend([
                (c(0.0, 1.0), c(1.0, 1.0)), // upper edge
                (c(1.0, 0.0), c(1.0, 1.0)), // right edge
                (c(0.0, 0.0), c(1.0, 1.0)), // corner to corner
                (c(0.5, 0.0), c(0.5, 1.0)), // on ψ's half-integer knot
                (c(0.3, 0.3), c(0.3, 0.3)), // zero length
            ]);
            for (e, x) in segs {
                cell_patch_integrals(&bs, f, e, x, &mut out).unwrap();
                for r in 0..sx {
                    for q in 0..sy {
                        let p = Patch::new(&bs, f, r, q).unwrap();
                        let want = exact_patch(&bs, p, e, x).unwrap();
                        let o = c(r as f64, q as f64);
                        let b = segment_integral_bound(
                            &bs,
                            f,
                            o + e,
                            o + x,
                            Some((r as i64, q as i64)),
                        )
                        .unwrap();
                        let got = out[r * sy + q];
                        assert!(
                            (got - want).abs() <= 2.0 * b + 1e-300,
                            "m={m} {f} ({r},{q}) {e:?}->{x:?}: {got} vs {want}"
                        );
                    }
                }
            }
            assert!(
                cell_patch_integrals(&bs, f, c(0.0, 0.0), c(1.0, 1.0), &mut [0.0; 1000]).is_err()
            );
            assert!(cell_patch_integrals(&bs, f, c(f64::NAN, 0.0), c(1.0, 1.0), &mut out).is_err());
        }
    }
}
