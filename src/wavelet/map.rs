//! Decomposing a whole map the way `wavelet::store` records it: the pyramid in the requested
//! precision, the zero mode's margin widened until a residual tolerance is met, and the round
//! trip's relative residual `r` measured against the map as that precision holds it.
//!
//! One driver for every front end (command line, Python), so the stored `r` and the layers are
//! the same bits whichever calls it.

use super::grid2::Coeffs;
use super::store::{self};
use super::{
    decompose_1d, decompose_2d, rows_first, Extension, Packed, Pyramid, Scalar, Transform,
};
use crate::error::{Error, Result};
use crate::io::Dtype;
use std::path::Path;

/// The pyramid of a map, in one of the two orderings (4.5.2).
#[derive(Clone, Debug, PartialEq)]
pub enum MapPyramid<T> {
    /// Per-level φφ/φψ/ψφ/ψψ layers ([`decompose_1d`], [`decompose_2d`]).
    Alternating(Pyramid<T>),
    /// Rows fully decomposed, then columns ([`rows_first()`]), one packed array.
    RowsFirst(Packed<T>),
}

/// A decomposed map with the residual recorded beside it.
#[derive(Clone, Debug, PartialEq)]
pub struct MapDecomposition<T> {
    pub pyramid: MapPyramid<T>,
    /// The transform finally used (the margin may have been widened for `tolerance`).
    pub transform: Transform,
    /// `max|C − reconstruction| / max|C|` over the reconstruction's full support, `C` the map
    /// rounded to `T` (0 for an all-zero map). Periodic mode: the rounding of the round trip.
    pub r: f64,
    /// The same maximum over the map's own samples only.
    pub r_inside: f64,
}

/// Relative residual of a full-support reconstruction against the map `x` (`[n0, n1]`, 1D as
/// `n0 = 1`), over the full support and over the map's samples only.
fn rel_residual(x: &[f64], full: &Coeffs<f64>, n0: usize, n1: usize) -> (f64, f64) {
    let max_c = x.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let (mut all, mut inside) = (0.0f64, 0.0f64);
    for i in 0..full.rows() {
        for k in 0..full.cols() {
            let (ti, tk) = (full.spans[0].lo + i as i64, full.spans[1].lo + k as i64);
            let ins = ti >= 0 && (ti as usize) < n0 && tk >= 0 && (tk as usize) < n1;
            let o = if ins {
                x[ti as usize * n1 + tk as usize]
            } else {
                0.0
            };
            let e = (full.data[i * full.cols() + k] - o).abs();
            all = super::nan_max(all, e);
            if ins {
                inside = super::nan_max(inside, e);
            }
        }
    }
    if max_c == 0.0 {
        (0.0, 0.0)
    } else {
        (all / max_c, inside / max_c)
    }
}

fn to_f64_coeffs<T: Scalar>(c: Coeffs<T>) -> Coeffs<f64> {
    Coeffs {
        spans: c.spans,
        data: c.data.into_iter().map(|v| v.to_f64()).collect(),
    }
}

/// Decomposes the map `x` of shape `[n]` or `[n0, n1]` in the arithmetic `T`.
///
/// `rows_first` selects the packed ordering (2D only). `tolerance` (zero mode, alternating
/// ordering only): the margin is widened, doubling from `t.margin` (or 1), until the
/// decomposition's residual is at most `tolerance`, up to [`super::MAX_MARGIN`]. The values are
/// first rounded to `T`; `r` is measured against those rounded values.
///
/// # Errors
/// [`Error::Parameter`] naming `shape`, `tolerance` or `ordering` for a combination outside the
/// above, or when no margin up to the limit reaches the tolerance; those of [`decompose_1d`],
/// [`decompose_2d`] and [`rows_first()`] (sizes, levels, non-finite values).
pub fn decompose_map<T: Scalar>(
    t: &Transform,
    x: &[f64],
    shape: &[usize],
    rows_first_ordering: bool,
    tolerance: Option<f64>,
) -> Result<MapDecomposition<T>> {
    if shape.is_empty() || shape.len() > 2 {
        return Err(Error::param(
            "shape",
            "a 1D or 2D map",
            format!("{shape:?}"),
        ));
    }
    let xt: Vec<T> = x.iter().map(|&v| T::from_f64(v)).collect();
    let xr: Vec<f64> = xt.iter().map(|v| v.to_f64()).collect();
    let (n0, n1) = if shape.len() == 1 {
        (1, shape[0])
    } else {
        (shape[0], shape[1])
    };
    if rows_first_ordering {
        if shape.len() != 2 {
            return Err(Error::param(
                "ordering",
                "alternating for a 1D map (rows-first needs a 2D map)",
                format!("rows-first with shape {shape:?}"),
            ));
        }
        if let Some(tol) = tolerance {
            return Err(Error::param(
                "tolerance",
                "none with the rows-first ordering (alternating only)",
                tol,
            ));
        }
        let p = rows_first(t, &xt, [shape[0], shape[1]])?;
        let (r, r_inside) = rel_residual(&xr, &to_f64_coeffs(p.reconstruct_full()), n0, n1);
        return Ok(MapDecomposition {
            pyramid: MapPyramid::RowsFirst(p),
            transform: t.clone(),
            r,
            r_inside,
        });
    }
    let mut t = t.clone();
    let decompose = |t: &Transform| -> Result<Pyramid<T>> {
        if shape.len() == 1 {
            decompose_1d(t, &xt)
        } else {
            decompose_2d(t, &xt, [shape[0], shape[1]])
        }
    };
    let mut p = decompose(&t)?;
    if let Some(tol) = tolerance {
        if t.boundary != Extension::Zero {
            return Err(Error::param(
                "tolerance",
                "none in periodic mode (zero mode only)",
                tol,
            ));
        }
        if !(tol > 0.0 && tol.is_finite()) {
            return Err(Error::param("tolerance", "a positive number", tol));
        }
        // r includes the round trip's rounding, a few ε of the precision: no margin reaches a
        // tolerance below 4ε
        let floor = 4.0 * T::EPSILON;
        if tol < floor {
            return Err(Error::param(
                "tolerance",
                format!(
                    "at least {floor:e} (4 ε of the precision: r includes the round trip's rounding, so no margin reaches less)"
                ),
                format!("{tol:e}"),
            ));
        }
        let mut k = t.margin.0.max(1);
        while p.residual.unwrap_or(0.0) > tol {
            if k > super::MAX_MARGIN {
                return Err(Error::param(
                    "tolerance",
                    format!(
                        "a residual reached with a margin up to {} (last r = {:e})",
                        super::MAX_MARGIN,
                        p.residual.unwrap_or(0.0)
                    ),
                    tol,
                ));
            }
            t = t.clone().with_margin(k);
            p = decompose(&t)?;
            k *= 2;
        }
    }
    let (r, r_inside) = rel_residual(&xr, &to_f64_coeffs(p.reconstruct_full()), n0, n1);
    p.residual_inside = Some(r_inside);
    Ok(MapDecomposition {
        pyramid: MapPyramid::Alternating(p),
        transform: t,
        r,
        r_inside,
    })
}

impl<T: Scalar> MapDecomposition<T> {
    /// Writes the decomposition to `dir` ([`store::write_pyramid`] or [`store::write_packed`]),
    /// the arrays in `precision`.
    ///
    /// # Errors
    /// Those of the two writers.
    pub fn write(&self, dir: &Path, precision: Dtype) -> Result<()> {
        match &self.pyramid {
            MapPyramid::Alternating(p) => store::write_pyramid(dir, p, self.r, precision),
            MapPyramid::RowsFirst(p) => store::write_packed(dir, p, self.r, precision),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bspline::BSpline;

    /// Reference: the residual by its definition on a hand-made full-support grid.
    #[test]
    fn rel_residual_is_max_error_over_max_value() {
        use super::super::Span;
        // map 1×2 = [2, -4]; reconstruction on span [-1, 2] = [0.5, 2, -3, 0.25]
        let full = Coeffs {
            spans: [Span { lo: 0, len: 1 }, Span { lo: -1, len: 4 }],
            data: vec![0.5, 2.0, -3.0, 0.25],
        };
        let (all, inside) = rel_residual(&[2.0, -4.0], &full, 1, 2);
        assert_eq!(all, 1.0 / 4.0); // |-3 - -4| = 1 over max 4
        assert_eq!(inside, 1.0 / 4.0);
        let full2 = Coeffs {
            data: vec![2.0, 2.0, -4.0, 0.0],
            ..full
        };
        let (all, inside) = rel_residual(&[2.0, -4.0], &full2, 1, 2);
        assert_eq!((all, inside), (0.5, 0.0)); // outside element 2 over max 4
    }

    #[test]
    fn periodic_haar_round_trip_and_refusals() {
        let t = Transform::new(BSpline::parse("haar").unwrap(), 2, Extension::Periodic);
        let x: Vec<f64> = (0..16).map(|i| (i * i) as f64 / 7.0).collect();
        let d = decompose_map::<f64>(&t, &x, &[4, 4], false, None).unwrap();
        assert!(d.r < 1e-15, "{}", d.r);
        let e = decompose_map::<f64>(&t, &x, &[4, 4], false, Some(1e-3)).unwrap_err();
        assert!(e.to_string().contains("tolerance"), "{e}");
        let e = decompose_map::<f64>(&t, &x, &[16], true, None).unwrap_err();
        assert!(e.to_string().contains("ordering"), "{e}");
        let e = decompose_map::<f64>(&t, &x, &[2, 2, 4], false, None).unwrap_err();
        assert!(e.to_string().contains("shape"), "{e}");
    }
}
