//! The rows-first 2D ordering (thesis 4.5.2 calls it "nonstandard"; the wavelet literature,
//! e.g. Stollnitz, DeRose & Salesin, calls it "standard"): every row is fully decomposed over
//! `L` levels, then every column of the result. Each axis is packed `[c_0 | d_0 | … | d_{L−1}]`
//! (coarsest first; `c_0` is the level-0 approximation, `d_j` the level-`j` details along that
//! axis), so block `(band_a along axis 0, band_b along axis 1)` holds the coefficients of
//! `f_b(2^{j_b−L}·u1 − k − o1) · g_a(2^{j_a−L}·u0 − i − o0)`: products of functions of
//! *different* levels when `j_a ≠ j_b`.
//!
//! Finding (tested, `notes/errata.md`): the thesis' claim that both orderings "generate the
//! same result" holds for the approximation, the three level-0 layers and the ψψ layers of
//! every level (operators along different axes commute); the alternating φψ and ψφ layers of
//! levels `j ≥ 1` have no counterpart here: rows-first has mixed-level products instead. Both
//! reconstruct the map exactly; they are different bases.

use super::grid2::{self, Coeffs, PassMode};
use super::line::Span;
use super::{AxisFunction, Extension, Scalar, Transform};
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// One band of a packed axis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Band {
    /// `c` (scaling functions, level 0) or `d` (wavelets).
    pub band: String,
    pub level: usize,
    /// First index of the band along the packed axis.
    pub start: usize,
    pub len: usize,
    /// Translation of the band's first element.
    pub offset: i64,
}

/// A rows-first decomposition.
#[derive(Clone, Debug, PartialEq)]
pub struct Packed<T> {
    pub transform: Transform,
    pub input_shape: Vec<usize>,
    /// `[Σ bands[0].len, Σ bands[1].len]` (periodic: the input's shape).
    pub shape: Vec<usize>,
    /// `bands[axis]`, coarsest first.
    pub bands: Vec<Vec<Band>>,
    pub data: Vec<T>,
}

fn expected_bands(t: &Transform, n: usize) -> Vec<Band> {
    let mut out = Vec::new();
    let mut start = 0;
    let c = t.span(n, 0, AxisFunction::Phi);
    out.push(Band {
        band: "c".into(),
        level: 0,
        start,
        len: c.len,
        offset: c.lo,
    });
    start += c.len;
    for j in 0..t.levels {
        let d = t.span(n, j, AxisFunction::Psi);
        out.push(Band {
            band: "d".into(),
            level: j,
            start,
            len: d.len,
            offset: d.lo,
        });
        start += d.len;
    }
    out
}

/// Fully decomposes `c` along `axis` (L levels) and packs the bands along that axis.
fn decompose_axis<T: Scalar>(t: &Transform, g: Coeffs<T>, axis: usize, n: usize) -> Coeffs<T> {
    let mode = match t.boundary {
        Extension::Periodic => PassMode::Periodic(t.filtering),
        Extension::Zero => PassMode::Zero,
    };
    let mut a = g;
    let mut details = Vec::new();
    for j in (0..t.levels).rev() {
        let (lo, hi) = grid2::analyze_axis(
            a.view(),
            axis,
            &t.basis,
            mode,
            t.span(n, j, AxisFunction::Phi),
            t.span(n, j, AxisFunction::Psi),
        );
        details.push(hi);
        a = lo;
    }
    let mut parts = vec![a];
    parts.extend(details.into_iter().rev());
    join(&parts, axis)
}

/// Concatenates arrays along `axis` (they share the other axis' span); the packed axis gets
/// the index span `[0, total)`.
fn join<T: Scalar>(parts: &[Coeffs<T>], axis: usize) -> Coeffs<T> {
    let other = 1 - axis;
    let total: usize = parts.iter().map(|p| p.spans[axis].len).sum();
    let mut spans = parts[0].spans;
    spans[axis] = Span::new(0, total);
    let mut out = Coeffs::zeros(spans);
    let cols = spans[1].len;
    let mut start = 0;
    for p in parts {
        debug_assert_eq!(p.spans[other], parts[0].spans[other]);
        for i in 0..p.rows() {
            for k in 0..p.cols() {
                let (oi, ok) = if axis == 0 {
                    (start + i, k)
                } else {
                    (i, start + k)
                };
                out.data[oi * cols + ok] = p.data[i * p.cols() + k];
            }
        }
        start += p.spans[axis].len;
    }
    out
}

/// Splits along `axis` into the bands (each given its translation span).
fn split<T: Scalar>(g: &Coeffs<T>, axis: usize, bands: &[Band]) -> Vec<Coeffs<T>> {
    bands
        .iter()
        .map(|b| {
            let mut spans = g.spans;
            spans[axis] = Span::new(b.offset, b.len);
            let mut out = Coeffs::zeros(spans);
            let oc = out.cols();
            for i in 0..out.rows() {
                for k in 0..oc {
                    let (si, sk) = if axis == 0 {
                        (b.start + i, k)
                    } else {
                        (i, b.start + k)
                    };
                    out.data[i * oc + k] = g.data[si * g.cols() + sk];
                }
            }
            out
        })
        .collect()
}

fn reconstruct_axis<T: Scalar>(
    t: &Transform,
    g: &Coeffs<T>,
    axis: usize,
    bands: &[Band],
) -> Coeffs<T> {
    let parts = split(g, axis, bands);
    let periodic = t.boundary == Extension::Periodic;
    let mut a = parts[0].clone();
    for d in &parts[1..] {
        a = grid2::synthesize_axis(a.view(), d.view(), axis, &t.basis, periodic);
    }
    a
}

/// Rows-first decomposition of a row-major `[n0, n1]` map.
///
/// # Errors
/// [`Error::Shape`] when `x.len()` is not `n0·n1`; [`Error::NonFinite`] for a non-finite sample;
/// those of [`Transform::check_size`] for either axis.
pub fn rows_first<T: Scalar>(t: &Transform, x: &[T], shape: [usize; 2]) -> Result<Packed<T>> {
    super::decompose::check_data(&shape, x)?;
    t.check_size(0, shape[0])?;
    t.check_size(1, shape[1])?;
    // the same exact power-of-two headroom scaling as the alternating transform
    let max_c = super::nan_max_abs(x.iter().map(|v| v.to_f64()));
    let shift = super::headroom_shift::<T>(max_c);
    let g = Coeffs {
        spans: [Span::new(0, shape[0]), Span::new(0, shape[1])],
        data: x
            .iter()
            .map(|v| {
                if shift != 0 {
                    T::from_f64(libm::ldexp(v.to_f64(), -shift))
                } else {
                    *v
                }
            })
            .collect(),
    };
    let g = decompose_axis(t, g, 1, shape[1]);
    let mut g = decompose_axis(t, g, 0, shape[0]);
    if shift != 0 {
        for v in g.data.iter_mut() {
            *v = T::from_f64(libm::ldexp(v.to_f64(), shift));
        }
    }
    if let Some(i) = g.data.iter().position(|v| !v.to_f64().is_finite()) {
        return Err(Error::param(
            "map magnitude",
            format!(
                "max |sample| small enough that every coefficient is finite (packed element {i} overflows {:e})",
                T::MAX
            ),
            format!("{max_c:e}"),
        ));
    }
    Ok(Packed {
        transform: t.clone(),
        input_shape: shape.to_vec(),
        shape: vec![g.rows(), g.cols()],
        bands: vec![expected_bands(t, shape[0]), expected_bands(t, shape[1])],
        data: g.data,
    })
}

impl<T: Scalar> Packed<T> {
    /// Checks shape and band tables against the transform.
    ///
    /// # Errors
    /// [`Error::Shape`] when the shape or a band table disagrees with the transform.
    pub fn validate(&self) -> Result<()> {
        if self.input_shape.len() != 2 || self.shape.len() != 2 {
            return Err(Error::Shape {
                what: "rows-first pyramid".into(),
                got: self.shape.clone(),
                expected: "a 2D map (rows-first is a 2D ordering)".into(),
            });
        }
        for axis in 0..2 {
            let want = expected_bands(&self.transform, self.input_shape[axis]);
            if self.bands.get(axis) != Some(&want) {
                return Err(Error::Shape {
                    what: format!("band table of axis {axis}"),
                    got: self
                        .bands
                        .get(axis)
                        .map(|b| b.iter().map(|b| b.len).collect())
                        .unwrap_or_default(),
                    expected: format!("{want:?}"),
                });
            }
            let total: usize = want.iter().map(|b| b.len).sum();
            if self.shape[axis] != total {
                return Err(Error::Shape {
                    what: "packed array".into(),
                    got: self.shape.clone(),
                    expected: format!("{total} along axis {axis}"),
                });
            }
        }
        if self.data.len() != self.shape[0] * self.shape[1] {
            return Err(Error::Shape {
                what: "packed data".into(),
                got: vec![self.data.len()],
                expected: format!("{} elements", self.shape[0] * self.shape[1]),
            });
        }
        Ok(())
    }

    /// The block of band `a` (axis 0) × band `b` (axis 1), row-major.
    pub fn block(&self, a: usize, b: usize) -> Vec<T> {
        let (ba, bb) = (&self.bands[0][a], &self.bands[1][b]);
        let mut out = Vec::with_capacity(ba.len * bb.len);
        for i in 0..ba.len {
            let row = (ba.start + i) * self.shape[1];
            out.extend_from_slice(&self.data[row + bb.start..row + bb.start + bb.len]);
        }
        out
    }

    /// Reconstruction over the full support (undo the columns, then the rows).
    pub fn reconstruct_full(&self) -> Coeffs<T> {
        let g = Coeffs {
            spans: [Span::new(0, self.shape[0]), Span::new(0, self.shape[1])],
            data: self.data.clone(),
        };
        let g = reconstruct_axis(&self.transform, &g, 0, &self.bands[0]);
        reconstruct_axis(&self.transform, &g, 1, &self.bands[1])
    }

    /// Reconstruction cropped to the map's shape.
    pub fn reconstruct(&self) -> Vec<T> {
        let full = self.reconstruct_full();
        full.embed([
            Span::new(0, self.input_shape[0]),
            Span::new(0, self.input_shape[1]),
        ])
        .data
    }
}
