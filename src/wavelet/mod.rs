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

mod decompose;
pub mod deconstruct;
pub mod grid2;
mod headroom;
pub mod line;
pub mod map;
mod pyramid;
pub mod rows_first;
pub mod scalar;
pub mod store;
mod transform;

pub use line::Span;
pub use rows_first::{rows_first, Band, Packed};
pub use scalar::Scalar;

pub use crate::bspline::AxisFunction;
pub use decompose::{decompose_1d, decompose_2d};
pub(crate) use decompose::{decompose_owned, rel_residual};
pub use grid2::Filtering;
pub(crate) use headroom::headroom_shift;
pub use headroom::{nan_max, nan_max_abs, HEADROOM_BITS};
pub(crate) use pyramid::{synthesize_level_axis0, synthesize_level_axis1};
pub use pyramid::{Kind, Pyramid, Subband};
pub use transform::{Extension, Margin, Transform, MAX_LEVELS, MAX_MARGIN};
