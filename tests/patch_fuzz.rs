//! No panic on any input: arbitrary f64 bit patterns (NaN, ±∞, subnormals, ±0, 1e308) for the
//! segment, any cell, any order. Non-finite input must be an error; finite input must give a
//! finite value within the stated bound of a recomputation on the reversed segment.

use brume::bspline::BSpline;
use brume::patch::{
    closed_cell_integral, exact_patch, segment_integral, segment_integral_bound, segment_pieces,
    Patch, PatchTable, Product,
};
use glam::DVec2;
use proptest::prelude::*;

fn any_coord() -> impl Strategy<Value = f64> {
    prop_oneof![
        any::<f64>(),
        -3.0f64..8.0,
        Just(0.0),
        Just(-0.0),
        Just(1.0),
        Just(0.5),
        Just(f64::MIN_POSITIVE / 4.0),
        Just(1e300),
        Just(f64::NAN),
        Just(f64::INFINITY),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]
    #[test]
    fn never_panics_and_refuses_non_finite(
        x0 in any_coord(), y0 in any_coord(), x1 in any_coord(), y1 in any_coord(),
        m in 1usize..=4, k in 0usize..4, ci in -2i64..6, cj in -2i64..6, use_cell in any::<bool>()
    ) {
        let bs = BSpline::new(m).unwrap();
        let f = Product::ALL[k];
        let (p0, p1) = (DVec2::new(x0, y0), DVec2::new(x1, y1));
        let cell = use_cell.then_some((ci, cj));
        let finite = [x0, y0, x1, y1].iter().all(|v| v.is_finite());
        let r = segment_integral(&bs, f, p0, p1, cell);
        let _ = segment_pieces(&bs, f, p0, p1, cell);
        let _ = closed_cell_integral(&bs, f, p0, p1, (ci, cj));
        if !finite {
            prop_assert!(r.is_err());
        } else if let Ok(v) = r {
            prop_assert!(v.is_finite());
            let w = segment_integral(&bs, f, p1, p0, cell).unwrap();
            let b = segment_integral_bound(&bs, f, p0, p1, cell).unwrap()
                + segment_integral_bound(&bs, f, p1, p0, cell).unwrap();
            prop_assert!((v - w).abs() <= b, "{v} vs reversed {w}, bound {b}");
        }
        let t = PatchTable::build(&bs, 2).unwrap();
        let (sx, sy) = f.support(&bs);
        let patch = Patch { product: f, i: (ci.unsigned_abs() as usize) % (sx + 1), j: (cj.unsigned_abs() as usize) % (sy + 1) };
        let l = t.lookup(patch, p0, p1);
        let e = exact_patch(&bs, patch, p0, p1);
        if !finite || patch.i >= sx || patch.j >= sy {
            prop_assert!(l.is_err());
        } else {
            prop_assert!(l.unwrap().is_finite());
        }
        if let Ok(e) = e { prop_assert!(e.is_finite()); }
    }
}
