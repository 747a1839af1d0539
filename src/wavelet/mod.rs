//! Mallat's transform with the semi-orthogonal B-spline wavelets (thesis 4.4–4.5, eq. 4.28–4.29,
//! 4.38) and deconstruction (9.1.2, eq. 9.6–9.10).
//!
//! # What the coefficients represent
//! A map `C` of shape `[n0, n1]` (or `[n]` in 1D) is the finest level `L` of the pyramid: it is
//! the spline `S(u0, u1) = Σ_{i,k} C[i][k] · N_m(u1 − k) · N_m(u0 − i)` (axis 1 within a row,
//! axis 0 down the columns; `u1`, `u0` are the finest-level coordinates). A decomposition over
//! `L` levels yields an approximation at level 0 and three detail layers per level
//! `j = 0..L` (level 0 the coarsest, as in the thesis). **Element `[i][k]` of a level-`j` layer
//! multiplies `f(2^{j−L}·u1 − k − o1) · g(2^{j−L}·u0 − i − o0)`**, where `f` is the layer's
//! axis-1 function, `g` its axis-0 function and `(o0, o1)` its [`Subband::offset`]. Layer kinds
//! name the axis-1 function first: `phi_psi` = φ along axis 1 × ψ along axis 0.
//! Coefficients are unnormalised (eq. 4.26–4.27): no `2^{j/2}`; `Σ a_k = 1` so the
//! approximation carries the signal's integral. PyWavelets' orthonormal Haar coefficients
//! (`mode='periodization'`) are brume's times `2^{(L−j)/2}` in 1D and `2^{L−j}` in 2D, same
//! sign (measured: pywt 1.8, 3 levels); pywt's `(cH, cV, cD)` are brume's `phi_psi`,
//! `psi_phi`, `psi_psi`.
//!
//! # Boundary modes
//! - [`Extension::Periodic`]: every basis function is periodised with period `n_j = n·2^{j−L}`
//!   at level `j` (so `S` is the `n`-periodic spline). Critically sampled (`n → n/2 + n/2`);
//!   each axis' size must be a multiple of `2^L`. Offsets are zero. Exact to rounding. Two
//!   independent implementations ([`Filtering`]): the recursive filter on the Euler–Frobenius roots
//!   (default, fast) and the truncated FIR analysis filters `a_k`, `b_k`.
//! - [`Extension::Zero`]: `C` is zero outside the map (the thesis' fog: no density outside the
//!   fogmap) and the pyramid represents the non-periodic `S`. The exact decomposition has
//!   infinite, geometrically decaying tails; brume computes each level exactly from the
//!   previous (truncated) level on a finite span of translations, then truncates to that span.
//!   At level `j`, with `n_j = ⌈n·2^{j−L}⌉` and margin `K` ([`Margin`]): the approximation
//!   and every detail layer span translations `[−(m−1) − K, n_j − 1 + K]` (every φ overlapping
//!   the domain, plus `K` per side; the same span for ψ layers, the placement with the smallest
//!   residual among those tried, see `notes/errata.md`). `K = 0` is the thesis' growth (8.3.2.1:
//!   `m − 1` extra lines and columns per layer: one for linear, two for quadratic). The
//!   reconstruction of the truncated pyramid differs from `C`; the residual
//!   `r = max|C − reconstruction| / max|C|` (over the reconstruction's full support) is
//!   recorded in the pyramid ([`Pyramid::residual`]).
//!
//! # Orderings (4.5.2)
//! [`decompose_2d`] alternates rows (axis 1) and columns (axis 0) level by level, giving the
//! per-level φφ/φψ/ψφ/ψψ layers the fog renderer uses. [`rows_first()`] fully decomposes every
//! row, then every column: a different basis of mixed-level products (see `notes/errata.md`).

pub mod deconstruct;
pub mod grid2;
pub mod line;
pub mod map;
pub mod rows_first;
pub mod scalar;
pub mod store;

pub use line::Span;
pub use rows_first::{rows_first, Band, Packed};
pub use scalar::Scalar;

pub use crate::bspline::AxisFunction;
use crate::bspline::BSpline;
use crate::error::{Error, Result};
pub use grid2::Filtering;
use grid2::{Coeffs, PassMode};

/// Boundary handling ([module docs](self)).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Extension {
    Periodic,
    Zero,
}

impl Extension {
    /// `periodic` (or `periodization`, PyWavelets' name for the same non-redundant periodic
    /// mode) or `zero`.
    ///
    /// # Errors
    /// [`Error::Parameter`] naming `boundary` for any other string.
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "periodic" | "periodization" => Ok(Extension::Periodic),
            "zero" => Ok(Extension::Zero),
            _ => Err(Error::param(
                "boundary",
                "periodic (PyWavelets' periodization) or zero",
                s,
            )),
        }
    }
    pub fn name(&self) -> &'static str {
        match self {
            Extension::Periodic => "periodic",
            Extension::Zero => "zero",
        }
    }
}

/// Zero-extended mode: extra translations per side of every layer beyond the thesis' growth.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Margin(pub usize);

/// Largest margin accepted.
pub const MAX_MARGIN: usize = 1 << 20;
/// Largest number of levels accepted.
pub const MAX_LEVELS: usize = 40;

/// What a layer's functions are: 1D `Phi`/`Psi`; 2D `PhiPhi`, `PhiPsi` (φ along axis 1, ψ along
/// axis 0), `PsiPhi`, `PsiPsi`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Phi,
    Psi,
    PhiPhi,
    PhiPsi,
    PsiPhi,
    PsiPsi,
}

impl Kind {
    /// `phi`, `psi`, `phi_phi`, `phi_psi`, `psi_phi`, `psi_psi`.
    pub fn name(&self) -> &'static str {
        match self {
            Kind::Phi => "phi",
            Kind::Psi => "psi",
            Kind::PhiPhi => "phi_phi",
            Kind::PhiPsi => "phi_psi",
            Kind::PsiPhi => "psi_phi",
            Kind::PsiPsi => "psi_psi",
        }
    }

    pub fn parse(s: &str) -> Option<Kind> {
        [
            Kind::Phi,
            Kind::Psi,
            Kind::PhiPhi,
            Kind::PhiPsi,
            Kind::PsiPhi,
            Kind::PsiPsi,
        ]
        .into_iter()
        .find(|k| k.name() == s)
    }

    /// The function along each axis, indexed by axis (`[axis 0]` in 1D, `[axis 0, axis 1]` in
    /// 2D).
    pub fn funcs(&self) -> Vec<AxisFunction> {
        use AxisFunction::*;
        match self {
            Kind::Phi => vec![Phi],
            Kind::Psi => vec![Psi],
            Kind::PhiPhi => vec![Phi, Phi],
            Kind::PhiPsi => vec![Psi, Phi],
            Kind::PsiPhi => vec![Phi, Psi],
            Kind::PsiPsi => vec![Psi, Psi],
        }
    }

    /// The 2D kind from the axis-0 and axis-1 functions.
    pub fn from_funcs(axis0: AxisFunction, axis1: AxisFunction) -> Kind {
        match (axis1, axis0) {
            (AxisFunction::Phi, AxisFunction::Phi) => Kind::PhiPhi,
            (AxisFunction::Phi, AxisFunction::Psi) => Kind::PhiPsi,
            (AxisFunction::Psi, AxisFunction::Phi) => Kind::PsiPhi,
            (AxisFunction::Psi, AxisFunction::Psi) => Kind::PsiPsi,
        }
    }
}

/// One layer of a pyramid: a dense array of coefficients of one kind at one level.
#[derive(Clone, Debug, PartialEq)]
pub struct Subband<T> {
    /// Level `j` (0 the coarsest; the input map is level `L`).
    pub level: usize,
    pub kind: Kind,
    /// `[n]` (1D) or `[n0, n1]` (2D).
    pub shape: Vec<usize>,
    /// Translation of element 0 along each axis (`[o]` or `[o0, o1]`); zero in periodic mode.
    pub offset: Vec<i64>,
    /// Row-major coefficients.
    pub data: Vec<T>,
}

impl<T: Scalar> Subband<T> {
    fn from_coeffs(level: usize, kind: Kind, c: Coeffs<T>, dims: usize) -> Self {
        if dims == 1 {
            Subband {
                level,
                kind,
                shape: vec![c.spans[1].len],
                offset: vec![c.spans[1].lo],
                data: c.data,
            }
        } else {
            Subband {
                level,
                kind,
                shape: vec![c.spans[0].len, c.spans[1].len],
                offset: vec![c.spans[0].lo, c.spans[1].lo],
                data: c.data,
            }
        }
    }

    /// The layer as a borrowed coefficient array placed on its spans.
    pub fn view(&self) -> grid2::View<'_, T> {
        grid2::View {
            spans: self.spans(),
            data: &self.data,
        }
    }

    /// The translation spans of the layer (`[Span(0, 1), ·]` in 1D).
    pub fn spans(&self) -> [Span; 2] {
        if self.shape.len() == 1 {
            [Span::new(0, 1), Span::new(self.offset[0], self.shape[0])]
        } else {
            [
                Span::new(self.offset[0], self.shape[0]),
                Span::new(self.offset[1], self.shape[1]),
            ]
        }
    }

    /// The file stem of the layer in a pyramid directory: `approx`, `detail_{j}` (1D) or
    /// `detail_{j}_{kind}` (2D).
    pub fn file_stem(&self) -> String {
        match self.kind {
            Kind::Phi | Kind::PhiPhi => "approx".into(),
            Kind::Psi => format!("detail_{}", self.level),
            k => format!("detail_{}_{}", self.level, k.name()),
        }
    }
}

/// The parameters of a decomposition.
#[derive(Clone, Debug, PartialEq)]
pub struct Transform {
    pub basis: BSpline,
    pub levels: usize,
    pub boundary: Extension,
    /// Zero mode only (ignored in periodic mode).
    pub margin: Margin,
    /// Periodic mode only.
    pub filtering: Filtering,
}

impl Transform {
    /// A transform of `basis` over `levels` levels, thesis growth, recursive periodic method.
    pub fn new(basis: BSpline, levels: usize, boundary: Extension) -> Self {
        Transform {
            basis,
            levels,
            boundary,
            margin: Margin(0),
            filtering: Filtering::Recursive,
        }
    }

    pub fn with_margin(mut self, k: usize) -> Self {
        self.margin = Margin(k);
        self
    }

    pub fn with_filtering(mut self, filtering: Filtering) -> Self {
        self.filtering = filtering;
        self
    }

    fn mode(&self) -> PassMode {
        match self.boundary {
            Extension::Periodic => PassMode::Periodic(self.filtering),
            Extension::Zero => PassMode::Zero,
        }
    }

    /// Checks that an axis of `n` samples can be decomposed over the levels in this mode.
    ///
    /// # Errors
    /// [`Error::Parameter`] for more than [`MAX_LEVELS`] levels or a margin above [`MAX_MARGIN`];
    /// [`Error::Shape`] when `n` cannot be decomposed over the levels in this mode.
    pub fn check_size(&self, axis: usize, n: usize) -> Result<()> {
        let l = self.levels;
        if l > MAX_LEVELS {
            return Err(Error::param("levels", format!("at most {MAX_LEVELS}"), l));
        }
        if self.margin.0 > MAX_MARGIN {
            return Err(Error::param(
                "margin",
                format!("at most {MAX_MARGIN}"),
                self.margin.0,
            ));
        }
        if n == 0 {
            return Err(Error::Shape {
                what: format!("map axis {axis}"),
                got: vec![n],
                expected: "at least one sample".into(),
            });
        }
        match self.boundary {
            Extension::Periodic => {
                let unit = 1usize << l;
                if n % unit != 0 {
                    let below = n / unit * unit;
                    let above = below + unit;
                    let near = if below > 0 {
                        format!("{below} or {above}")
                    } else {
                        format!("{above}")
                    };
                    return Err(Error::Shape {
                        what: format!("map axis {axis} (periodic mode, {l} levels)"),
                        got: vec![n],
                        expected: format!(
                            "a multiple of 2^{l} = {unit} (nearest: {near}); or use at most {} levels, or --boundary zero",
                            n.trailing_zeros()
                        ),
                    });
                }
            }
            Extension::Zero => {
                let max_l = (usize::BITS - (n - 1).leading_zeros()) as usize; // ⌈log2 n⌉
                let max_l = if n == 1 { 0 } else { max_l };
                if l > max_l {
                    return Err(Error::Shape {
                        what: format!("map axis {axis} (zero mode, {l} levels)"),
                        got: vec![n],
                        expected: format!(
                            "at least 2^{} = {} samples ({n} samples allow at most {max_l} levels)",
                            l - 1,
                            1u64 << (l - 1)
                        ),
                    });
                }
            }
        }
        Ok(())
    }

    /// The spans of the approximation (`AxisFunction::Phi`) or detail (`AxisFunction::Psi`)
    /// layers at level `j` along an axis of `n` samples (`j = levels` returns the input's
    /// `[0, n)`).
    pub fn span(&self, n: usize, j: usize, f: AxisFunction) -> Span {
        let l = self.levels;
        if j >= l {
            return Span::new(0, n);
        }
        match self.boundary {
            Extension::Periodic => Span::new(0, n >> (l - j)),
            Extension::Zero => {
                let m = self.basis.order() as i64;
                let k = self.margin.0 as i64;
                let nj = n.div_ceil(1usize << (l - j)) as i64;
                let len = (nj + m - 1 + 2 * k) as usize;
                // the same span for φ and ψ layers: of the placements tried, the one with the
                // smallest r for linear and quadratic (notes/errata.md)
                let _ = f;
                Span::new(-(m - 1) - k, len)
            }
        }
    }
}

/// A decomposed map: the approximation (level 0) and the detail layers, level 0 first, and
/// within a level `phi_psi`, `psi_phi`, `psi_psi` (2D) or the single `psi` layer (1D).
#[derive(Clone, Debug, PartialEq)]
pub struct Pyramid<T> {
    pub transform: Transform,
    /// Shape of the decomposed map (`[n]` or `[n0, n1]`).
    pub input_shape: Vec<usize>,
    pub approx: Subband<T>,
    pub details: Vec<Subband<T>>,
    /// Zero mode: `r = max|C − reconstruction| / max|C|` over the reconstruction's full
    /// support (0 for an all-zero map). Periodic mode: `None` (the round trip is exact to
    /// rounding; the CLI measures and records that rounding error as `r`).
    pub residual: Option<f64>,
    /// Zero mode: the same maximum taken over the map's own samples only.
    pub residual_inside: Option<f64>,
}

fn check_data<T: Scalar>(shape: &[usize], data: &[T]) -> Result<()> {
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
/// range are transformed scaled by an exact power of two ([`HEADROOM_BITS`]).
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

/// Bits of headroom kept below the overflow threshold during a transform: the coefficients
/// and every intermediate sum of the transforms brume accepts stay below `2^HEADROOM_BITS ·
/// max|C|` (measured growth at m = 16, 40 levels: below 2^12).
pub const HEADROOM_BITS: i32 = 64;

/// The power of two `s` that brings `max_abs · 2^−s` within `2^HEADROOM_BITS` of neither end of
/// the type's normal range: `s > 0` near overflow, `s < 0` for maps of tiny (subnormal)
/// magnitude, 0 otherwise (and for 0 or non-finite `max_abs`). Scaling by `2^−s` is exact.
pub(crate) fn headroom_shift<T: Scalar>(max_abs: f64) -> i32 {
    if !(max_abs > 0.0 && max_abs.is_finite()) {
        return 0;
    }
    let hi = libm::ldexp(T::MAX, -HEADROOM_BITS);
    let lo = libm::ldexp(T::MIN_POSITIVE, HEADROOM_BITS);
    if max_abs > hi {
        libm::ilogb(max_abs) - libm::ilogb(hi) + 1
    } else if max_abs < lo {
        libm::ilogb(max_abs) - libm::ilogb(lo)
    } else {
        0
    }
}

/// `max(a, b)` that propagates NaN (`f64::max` drops it): an error figure that saw a NaN is NaN.
pub fn nan_max(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

/// `max |v|` over the values, NaN if any is NaN (0 for none).
pub fn nan_max_abs(values: impl Iterator<Item = f64>) -> f64 {
    values.fold(0.0, |acc, v| nan_max(acc, v.abs()))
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

impl<T: Scalar> Pyramid<T> {
    /// Number of dimensions of the decomposed map.
    pub fn dims(&self) -> usize {
        self.input_shape.len()
    }

    /// The approximation followed by every detail layer.
    pub fn layers(&self) -> impl Iterator<Item = &Subband<T>> {
        std::iter::once(&self.approx).chain(self.details.iter())
    }

    /// The detail layer of a level and kind.
    pub fn detail(&self, level: usize, kind: Kind) -> Option<&Subband<T>> {
        self.details
            .iter()
            .find(|l| l.level == level && l.kind == kind)
    }

    /// Checks the layer structure against the transform (used on pyramids read from files).
    ///
    /// # Errors
    /// [`Error::Shape`] naming the first layer whose level, kind, shape or offset disagrees with
    /// the transform.
    pub fn validate(&self) -> Result<()> {
        let t = &self.transform;
        let dims = self.dims();
        if !(dims == 1 || dims == 2) {
            return Err(Error::Shape {
                what: "pyramid input".into(),
                got: self.input_shape.clone(),
                expected: "rank 1 or 2".into(),
            });
        }
        for (axis, &n) in self.input_shape.iter().enumerate() {
            t.check_size(axis, n)?;
        }
        let kinds: Vec<Kind> = if dims == 1 {
            vec![Kind::Psi]
        } else {
            vec![Kind::PhiPsi, Kind::PsiPhi, Kind::PsiPsi]
        };
        if self.details.len() != t.levels * kinds.len() {
            return Err(Error::Shape {
                what: "pyramid detail layers".into(),
                got: vec![self.details.len()],
                expected: format!("{} layers", t.levels * kinds.len()),
            });
        }
        let expect = |layer: &Subband<T>, level: usize, kind: Kind| -> Result<()> {
            let funcs = kind.funcs();
            let mut shape = Vec::new();
            let mut offset = Vec::new();
            for (axis, f) in funcs.iter().enumerate() {
                let s = t.span(self.input_shape[axis], level, *f);
                shape.push(s.len);
                offset.push(s.lo);
            }
            if layer.kind != kind || layer.level != level {
                return Err(Error::Shape {
                    what: format!("layer {}", layer.file_stem()),
                    got: layer.shape.clone(),
                    expected: format!("level {level} kind {}", kind.name()),
                });
            }
            if layer.shape != shape || layer.offset != offset {
                return Err(Error::Shape {
                    what: format!("layer {} (offset {:?})", layer.file_stem(), layer.offset),
                    got: layer.shape.clone(),
                    expected: format!("shape {shape:?} with offset {offset:?}"),
                });
            }
            if layer.data.len() != shape.iter().product::<usize>() {
                return Err(Error::Shape {
                    what: format!("layer {} data", layer.file_stem()),
                    got: vec![layer.data.len()],
                    expected: format!("{} elements", shape.iter().product::<usize>()),
                });
            }
            Ok(())
        };
        let approx_kind = if dims == 1 { Kind::Phi } else { Kind::PhiPhi };
        expect(&self.approx, 0, approx_kind)?;
        for j in 0..t.levels {
            for (i, &k) in kinds.iter().enumerate() {
                expect(&self.details[j * kinds.len() + i], j, k)?;
            }
        }
        Ok(())
    }

    /// Reconstruction (eq. 4.29) onto every finest-level translation where it can be non-zero
    /// (periodic: the map's own shape). Returns the coefficients with their spans. Coefficients
    /// within `2^HEADROOM_BITS` of either end of the normal range are reconstructed scaled by an exact
    /// power of two and unscaled afterwards, so a pyramid of a finite map reconstructs finite;
    /// a value whose true result overflows comes out infinite ([`Pyramid::try_reconstruct`]
    /// refuses it).
    pub fn reconstruct_full(&self) -> Coeffs<T> {
        let max = nan_max_abs(
            self.layers()
                .flat_map(|l| l.data.iter().map(|v| v.to_f64())),
        );
        let shift = headroom_shift::<T>(max);
        if shift == 0 {
            return self.reconstruct_full_unscaled();
        }
        let mut scaled = self.clone();
        for layer in std::iter::once(&mut scaled.approx).chain(scaled.details.iter_mut()) {
            for v in layer.data.iter_mut() {
                *v = T::from_f64(libm::ldexp(v.to_f64(), -shift));
            }
        }
        let mut out = scaled.reconstruct_full_unscaled();
        for v in out.data.iter_mut() {
            *v = T::from_f64(libm::ldexp(v.to_f64(), shift));
        }
        out
    }

    /// [`Pyramid::reconstruct`] that refuses a non-finite result.
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming the first map sample that is NaN or infinite (a coefficient
    /// in the pyramid was, or the true value overflows the type).
    pub fn try_reconstruct(&self) -> Result<Vec<T>> {
        let out = self.reconstruct();
        if let Some(i) = out.iter().position(|v| !v.to_f64().is_finite()) {
            return Err(Error::NonFinite {
                what: "reconstructed map".into(),
                index: crate::io::unravel(i, &self.input_shape),
                value: out[i].to_f64(),
            });
        }
        Ok(out)
    }

    fn reconstruct_full_unscaled(&self) -> Coeffs<T> {
        let t = &self.transform;
        let b = &t.basis;
        let periodic = t.boundary == Extension::Periodic;
        let mut a: Option<Coeffs<T>> = None;
        let per = if self.dims() == 1 { 1 } else { 3 };
        for j in 0..t.levels {
            let ls = &self.details[j * per..(j + 1) * per];
            let av = a.as_ref().map(|c| c.view()).unwrap_or(self.approx.view());
            if self.dims() == 1 {
                a = Some(grid2::synthesize_axis(av, ls[0].view(), 1, b, periodic));
            } else {
                let (lo, hi) = synthesize_level_axis0(
                    av,
                    [ls[0].view(), ls[1].view(), ls[2].view()],
                    b,
                    periodic,
                );
                a = Some(synthesize_level_axis1(lo, hi, b, periodic));
            }
        }
        a.unwrap_or_else(|| Coeffs {
            spans: self.approx.spans(),
            data: self.approx.data.clone(),
        })
    }

    /// Reconstruction cropped to the map's shape (row-major). In zero mode the parts of the
    /// reconstruction outside the map (of size ≤ r·max|C|) are dropped.
    pub fn reconstruct(&self) -> Vec<T> {
        let full = self.reconstruct_full();
        let (n0, n1) = if self.dims() == 1 {
            (1, self.input_shape[0])
        } else {
            (self.input_shape[0], self.input_shape[1])
        };
        let to = [Span::new(0, n0), Span::new(0, n1)];
        if full.spans == to {
            full.data
        } else {
            full.view().embed(to).data
        }
    }

    /// Evaluates the pyramid's spline at finest-level coordinates `u` (`[u]` or `[u0, u1]`):
    /// `Σ_layers Σ_{i,k} coefficient · f(2^{j−L}u1 − k − o1) · g(2^{j−L}u0 − i − o0)`, periodised
    /// in periodic mode. Equals the map's spline `S(u)` up to the round-trip error (plus
    /// `r·max|C|·max N` in zero mode). Accurate to ≈ 8·m·ε·Σ|coefficient·basis| per layer.
    /// Returns NaN if `u` does not have one finite coordinate per axis.
    pub fn eval(&self, u: &[f64]) -> f64 {
        if u.len() != self.dims() || !u.iter().all(|v| v.is_finite()) {
            return f64::NAN;
        }
        let t = &self.transform;
        let l = t.levels;
        let periodic = t.boundary == Extension::Periodic;
        let b = &t.basis;
        let mut total = 0.0;
        for layer in self.layers() {
            let scale = libm::ldexp(1.0, layer.level as i32 - l as i32);
            let funcs = layer.kind.funcs();
            // per axis: (index, weight) contributions
            let mut per_axis: Vec<Vec<(usize, f64)>> = Vec::new();
            for (axis, f) in funcs.iter().enumerate() {
                let support = match f {
                    AxisFunction::Phi => b.phi_support(),
                    AxisFunction::Psi => b.psi_support(),
                } as f64;
                let x = scale * u[axis];
                let n = layer.shape[axis];
                let o = layer.offset[axis];
                let mut list = Vec::new();
                let tlo = (x - support).floor() as i64;
                let thi = x.floor() as i64;
                for tr in tlo..=thi {
                    let v = match f {
                        AxisFunction::Phi => b.phi(x - tr as f64),
                        AxisFunction::Psi => b.psi(x - tr as f64),
                    };
                    if v == 0.0 {
                        continue;
                    }
                    let idx = tr - o;
                    if periodic {
                        list.push((idx.rem_euclid(n as i64) as usize, v));
                    } else if idx >= 0 && (idx as usize) < n {
                        list.push((idx as usize, v));
                    }
                }
                per_axis.push(list);
            }
            if per_axis.len() == 1 {
                for &(i, w) in &per_axis[0] {
                    total += layer.data[i].to_f64() * w;
                }
            } else {
                let n1 = layer.shape[1];
                for &(i, w0) in &per_axis[0] {
                    for &(k, w1) in &per_axis[1] {
                        total += layer.data[i * n1 + k].to_f64() * w0 * w1;
                    }
                }
            }
        }
        total
    }
}

/// The first half of one level of 2D synthesis: along axis 0, (LL, LH) → L and (HL, HH) → H,
/// LL and LH first embedded in the union of their axis-1 spans; the two halves run in parallel
/// from [`grid2::PAR_ELEMENTS`] elements. `[lh, hl, hh]` are the level's details in pyramid
/// order.
pub(crate) fn synthesize_level_axis0<T: Scalar>(
    ll: grid2::View<'_, T>,
    [lh, hl, hh]: [grid2::View<'_, T>; 3],
    b: &BSpline,
    periodic: bool,
) -> (Coeffs<T>, Coeffs<T>) {
    let u1 = grid2::union(ll.spans[1], lh.spans[1]);
    let (ll_own, lh_own);
    let ll = if ll.spans[1] == u1 {
        ll
    } else {
        ll_own = ll.embed([ll.spans[0], u1]);
        ll_own.view()
    };
    let lh = if lh.spans[1] == u1 {
        lh
    } else {
        lh_own = lh.embed([lh.spans[0], u1]);
        lh_own.view()
    };
    if ll.data.len() >= grid2::PAR_ELEMENTS {
        rayon::join(
            || grid2::synthesize_axis(ll, lh, 0, b, periodic),
            || grid2::synthesize_axis(hl, hh, 0, b, periodic),
        )
    } else {
        (
            grid2::synthesize_axis(ll, lh, 0, b, periodic),
            grid2::synthesize_axis(hl, hh, 0, b, periodic),
        )
    }
}

/// The second half of one level of 2D synthesis: (L, H) of [`synthesize_level_axis0`], embedded
/// in the union of their axis-0 spans, synthesised along axis 1 into the finer approximation.
pub(crate) fn synthesize_level_axis1<T: Scalar>(
    lo: Coeffs<T>,
    hi: Coeffs<T>,
    b: &BSpline,
    periodic: bool,
) -> Coeffs<T> {
    let u0 = grid2::union(lo.spans[0], hi.spans[0]);
    let lo = if lo.spans[0] == u0 {
        lo
    } else {
        lo.view().embed([u0, lo.spans[1]])
    };
    let hi = if hi.spans[0] == u0 {
        hi
    } else {
        hi.view().embed([u0, hi.spans[1]])
    };
    grid2::synthesize_axis(lo.view(), hi.view(), 1, b, periodic)
}
