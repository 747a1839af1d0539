//! Mallat's decomposition (analysis, thesis eq. 4.28) of a 1D or 2D map into a [`Pyramid`],
//! alternating the axes level by level (4.5.2), with the zero mode's residual.

use super::grid2::{self, Coeffs};
use super::headroom::{headroom_shift, nan_max, nan_max_abs};
use super::line::Span;
use super::pyramid::{Kind, Pyramid, Subband};
use super::scalar::Scalar;
use super::transform::{Extension, Transform};
use crate::bspline::AxisFunction;
use crate::error::{Error, Result};

/// Checks a map before it is decomposed: `data` has the elements of `shape`, every one finite.
///
/// # Errors
/// [`Error::Shape`] or [`Error::NonFinite`] naming `map`.
pub(super) fn check_data<T: Scalar>(shape: &[usize], data: &[T]) -> Result<()> {
    let n: usize = shape.iter().product();
    if n != data.len() {
        return Err(Error::Shape {
            what: "map".into(),
            got: shape.to_vec(),
            expected: format!("a shape with {} elements", data.len()),
        });
    }
    if let Some(i) = data.iter().position(|v| !v.to_f64().is_finite()) {
        return Err(Error::NonFinite {
            what: "map".into(),
            index: crate::io::unravel(i, shape),
            value: data[i].to_f64(),
        });
    }
    Ok(())
}

/// 1D decomposition (eq. 4.28) of `x` over `t.levels` levels.
///
/// Error bounds (tested): periodic round trip `max|x − reconstruct(decompose(x))| ≤
/// 16·ε·log2(n)·max|x|` for m ≤ 4 (4× that for m = 5, 6), ε of `T`, for magnitudes
/// 1e-300..1e300 in f64; the FIR and recursive methods agree coefficient-wise to the same
/// bound. Zero mode: the truncation residual is reported as [`Pyramid::residual`]; each kept
/// coefficient is the exact one (from the previous, truncated level) to a few ε·Σ|a_k|.
///
/// Every order `m ≤ 16` and level count: the periodic round trip and the coefficients of an
/// exact projection are within `64·ε·L·κ_m·max|x|`, `κ_m = (Σ|a_k| + Σ|b_k|)·(Σ|p_k| + Σ|q_k|)`
/// (`brume stress`, `notes/stability.md`). Maps within 2⁶⁴ of either end of the type's normal
/// range are transformed scaled by an exact power of two ([`HEADROOM_BITS`](super::HEADROOM_BITS)).
///
/// # Errors
/// [`Error::NonFinite`] for a non-finite sample; those of [`Transform::check_size`];
/// [`Error::Parameter`] naming `map magnitude` when a true coefficient exceeds the type's
/// largest finite value.
pub fn decompose_1d<T: Scalar>(t: &Transform, x: &[T]) -> Result<Pyramid<T>> {
    check_data(&[x.len()], x)?;
    t.check_size(0, x.len())?;
    decompose(t, &[x.len()], x)
}

/// 2D decomposition, rows and columns alternating level by level (4.5.2; the ordering the fog
/// renderer uses; error bounds as [`decompose_1d`] with `n` the longer axis): at each level the
/// approximation is split along axis 1 (within rows), then both halves along axis 0.
/// `x` is row-major of shape `[n0, n1]`.
///
/// # Errors
/// [`Error::Shape`] when `x.len()` is not `n0·n1`; [`Error::NonFinite`] for a non-finite sample;
/// those of [`Transform::check_size`] for either axis; [`Error::Parameter`] naming
/// `map magnitude` when a true coefficient exceeds the type's largest finite value.
pub fn decompose_2d<T: Scalar>(t: &Transform, x: &[T], shape: [usize; 2]) -> Result<Pyramid<T>> {
    check_data(&shape, x)?;
    t.check_size(0, shape[0])?;
    t.check_size(1, shape[1])?;
    decompose(t, &shape, x)
}

/// [`decompose_1d`] (`shape` of one axis) or [`decompose_2d`] of a map given away: the same
/// operations and bits, but in periodic mode the map's memory is released as soon as the first
/// level's pass along axis 1 has read it, before that level's layers are allocated.
///
/// # Errors
/// As [`decompose_1d`] and [`decompose_2d`].
pub(crate) fn decompose_owned<T: Scalar>(
    t: &Transform,
    x: Vec<T>,
    shape: &[usize],
) -> Result<Pyramid<T>> {
    check_data(shape, &x)?;
    for (axis, &n) in shape.iter().enumerate() {
        t.check_size(axis, n)?;
    }
    decompose_from(t, shape, Input::Owned(x))
}

/// The map a decomposition reads: borrowed, or given away (then released once read).
enum Input<'a, T> {
    Borrowed(&'a [T]),
    Owned(Vec<T>),
}

impl<T> Input<'_, T> {
    fn as_slice(&self) -> &[T] {
        match self {
            Input::Borrowed(x) => x,
            Input::Owned(x) => x,
        }
    }
}

fn decompose<T: Scalar>(t: &Transform, shape: &[usize], x: &[T]) -> Result<Pyramid<T>> {
    decompose_from(t, shape, Input::Borrowed(x))
}

fn decompose_from<T: Scalar>(t: &Transform, shape: &[usize], x: Input<T>) -> Result<Pyramid<T>> {
    let dims = shape.len();
    let (n0, n1) = if dims == 1 {
        (1, shape[0])
    } else {
        (shape[0], shape[1])
    };
    // refuse absurd growth before allocating
    let biggest: u128 = (0..t.levels.max(1))
        .map(|j| {
            let s1 = t.span(n1, j, AxisFunction::Phi).len as u128;
            let s0 = if dims == 1 {
                1
            } else {
                t.span(n0, j, AxisFunction::Phi).len as u128
            };
            s0 * s1
        })
        .max()
        .unwrap_or(0);
    if biggest > crate::io::MAX_ELEMENTS as u128 {
        return Err(Error::param(
            "margin",
            "a margin whose layers fit in memory",
            t.margin.0,
        ));
    }
    // every layer of the pyramid (approximation and details, each level) against the memory
    // budget, before the first is allocated
    let layers: u128 = (0..t.levels.max(1))
        .map(|j| {
            let (c1, d1) = (
                t.span(n1, j, AxisFunction::Phi).len as u128,
                t.span(n1, j, AxisFunction::Psi).len as u128,
            );
            if dims == 1 {
                c1 + d1
            } else {
                let (c0, d0) = (
                    t.span(n0, j, AxisFunction::Phi).len as u128,
                    t.span(n0, j, AxisFunction::Psi).len as u128,
                );
                (c0 + d0) * (c1 + d1)
            }
        })
        .sum();
    crate::io::check_allocation(
        &format!(
            "a pyramid of {} levels with margin {} over {shape:?} samples",
            t.levels, t.margin.0
        ),
        u64::try_from(layers * std::mem::size_of::<T>() as u128).ok(),
    )?;
    // Headroom: a map whose largest magnitude is within 2^HEADROOM_BITS of either end of the
    // type's normal range is decomposed scaled by an exact power of two and unscaled afterwards
    // (exact unless a scaled sample falls below the normal range, an absolute change ≤
    // 2^−1074·2^s, negligible against max|C|·ε), so intermediate sums neither overflow nor lose
    // digits to gradual underflow.
    let max_c = nan_max_abs(x.as_slice().iter().map(|v| v.to_f64()));
    let shift = headroom_shift::<T>(max_c);
    let x: Input<T> = if shift != 0 {
        Input::Owned(
            x.as_slice()
                .iter()
                .map(|v| T::from_f64(libm::ldexp(v.to_f64(), -shift)))
                .collect(),
        )
    } else {
        x
    };
    // periodic mode reads the map only in the first pass: a map given away (or the scaled
    // copy) is released after it
    let release = t.boundary == Extension::Periodic && matches!(x, Input::Owned(_));
    let mut x = Some(x);
    let b = &t.basis;
    let mode = t.mode();
    let spans = [Span::new(0, n0), Span::new(0, n1)];
    let mut a: Option<Coeffs<T>> = None;
    let mut details_rev: Vec<Vec<Subband<T>>> = Vec::new();
    for j in (0..t.levels).rev() {
        let c1 = t.span(n1, j, AxisFunction::Phi);
        let d1 = t.span(n1, j, AxisFunction::Psi);
        let (lo, hi) = {
            let av = match (&a, &x) {
                (Some(c), _) => c.view(),
                (None, Some(x)) => grid2::View {
                    spans,
                    data: x.as_slice(),
                },
                (None, None) => unreachable!("the map is released only once it has been read"),
            };
            grid2::analyze_axis(av, 1, b, mode, c1, d1)
        };
        if release {
            x = None;
        }
        if dims == 1 {
            details_rev.push(vec![Subband::from_coeffs(j, Kind::Psi, hi, 1)]);
            a = Some(lo);
        } else {
            let c0 = t.span(n0, j, AxisFunction::Phi);
            let d0 = t.span(n0, j, AxisFunction::Psi);
            let ((ll, lh), (hl, hh)) = (
                grid2::analyze_axis(lo.view(), 0, b, mode, c0, d0),
                grid2::analyze_axis(hi.view(), 0, b, mode, c0, d0),
            );
            details_rev.push(vec![
                Subband::from_coeffs(j, Kind::PhiPsi, lh, 2),
                Subband::from_coeffs(j, Kind::PsiPhi, hl, 2),
                Subband::from_coeffs(j, Kind::PsiPsi, hh, 2),
            ]);
            a = Some(ll);
        }
    }
    let a = a.unwrap_or_else(|| Coeffs {
        spans,
        data: match x.take() {
            Some(Input::Owned(v)) => v,
            Some(Input::Borrowed(v)) => v.to_vec(),
            None => unreachable!("the map is released only once a level has read it"),
        },
    });
    let approx_kind = if dims == 1 { Kind::Phi } else { Kind::PhiPhi };
    let mut p = Pyramid {
        transform: t.clone(),
        input_shape: shape.to_vec(),
        approx: Subband::from_coeffs(0, approx_kind, a, dims),
        details: details_rev.into_iter().rev().flatten().collect(),
        residual: None,
        residual_inside: None,
    };
    if t.boundary == Extension::Zero {
        // zero mode keeps the map; with no level it became the approximation itself
        let x = x.as_ref().map(|x| x.as_slice()).unwrap_or(&p.approx.data);
        let (r, r_inside) = rel_residual(x, &p.reconstruct_full(), n0, n1);
        p.residual = Some(r);
        p.residual_inside = Some(r_inside);
    }
    if shift != 0 {
        for layer in std::iter::once(&mut p.approx).chain(p.details.iter_mut()) {
            for v in layer.data.iter_mut() {
                *v = T::from_f64(libm::ldexp(v.to_f64(), shift));
            }
        }
    }
    check_layers_finite(&p, max_c)?;
    Ok(p)
}

/// Relative residual of a full-support reconstruction against the map `x` (`[n0, n1]`, 1D as
/// `n0 = 1`), over the full support and over the map's samples only: max |error| / max |x|, NaN
/// when either is NaN (a NaN never reads as a small residual).
pub(crate) fn rel_residual<T: Scalar>(
    x: &[T],
    full: &Coeffs<T>,
    n0: usize,
    n1: usize,
) -> (f64, f64) {
    let max_c = nan_max_abs(x.iter().map(|v| v.to_f64()));
    let (mut all, mut inside) = (0.0f64, 0.0f64);
    if full.spans[0].lo == 0
        && full.spans[0].len == n0
        && full.spans[1].lo == 0
        && full.spans[1].len == n1
    {
        // the reconstruction covers the map exactly (periodic mode): one pass, no outside
        for (r, o) in full.data.iter().zip(x) {
            inside = nan_max(inside, (r.to_f64() - o.to_f64()).abs());
        }
        all = inside;
    } else {
        for i in 0..full.rows() {
            for k in 0..full.cols() {
                let (ti, tk) = (full.spans[0].lo + i as i64, full.spans[1].lo + k as i64);
                let ins = ti >= 0 && (ti as usize) < n0 && tk >= 0 && (tk as usize) < n1;
                let o = if ins {
                    x[ti as usize * n1 + tk as usize].to_f64()
                } else {
                    0.0
                };
                let e = (full.data[i * full.cols() + k].to_f64() - o).abs();
                all = nan_max(all, e);
                if ins {
                    inside = nan_max(inside, e);
                }
            }
        }
    }
    if max_c == 0.0 {
        (0.0, 0.0)
    } else {
        (all / max_c, inside / max_c)
    }
}

/// Every coefficient of `p` is finite, or an error naming the map's magnitude and the limit.
fn check_layers_finite<T: Scalar>(p: &Pyramid<T>, max_c: f64) -> Result<()> {
    for layer in p.layers() {
        if let Some(i) = layer.data.iter().position(|v| !v.to_f64().is_finite()) {
            return Err(Error::param(
                "map magnitude",
                format!(
                    "max |sample| small enough that every coefficient is finite in {} \
                     (layer {} element {i} overflows the largest finite value {:e}; {} {}, {} levels)",
                    if T::MAX == f64::MAX { "f64" } else { "f32" },
                    layer.file_stem(),
                    T::MAX,
                    p.transform.basis.name(),
                    p.transform.boundary.name(),
                    p.transform.levels
                ),
                format!("{max_c:e}"),
            ));
        }
    }
    Ok(())
}
