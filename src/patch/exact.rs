//! Exact arc-length integrals of the 2D basis functions φφ, φψ, ψφ, ψψ along straight segments
//! (thesis 8.3.2.2, the quantity "b" of eq. 8.17–8.18), and the primitive they are built on:
//! [`segment_pieces`], the basis function's restriction to a segment as a list of polynomials
//! in the segment's parameter.
//!
//! Coordinates are the function's own: x is the first factor's variable, y the second's, the
//! support starts at the origin (φ on `[0, m]`, ψ on `[0, 2m − 1]`). Knot intervals are
//! half-open per axis (`[k, k+1)` for φ, `[k/2, (k+1)/2)` for ψ), so a segment lying exactly on a
//! knot line takes the value of the cell on its + side, and the upper edge of the support is
//! outside it. Restricting to a unit cell `[I, I+1] × [J, J+1]` uses the same half-open rule:
//! the cell is `[I, I+1) × [J, J+1)`.

use crate::bspline::BSpline;
use crate::error::{Error, Result};
use crate::num::poly::Poly;
use glam::DVec2;

pub use crate::bspline::AxisFunction;

/// A 2D tensor-product basis function (thesis eq. 4.38): `Product::PhiPsi` is
/// `φ(x)·ψ(y)`, i.e. the first factor acts on x and the second on y.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Product {
    PhiPhi,
    PhiPsi,
    PsiPhi,
    PsiPsi,
}

impl Product {
    /// The four functions, in the order φφ, φψ, ψφ, ψψ.
    pub const ALL: [Product; 4] = [
        Product::PhiPhi,
        Product::PhiPsi,
        Product::PsiPhi,
        Product::PsiPsi,
    ];

    /// `(x factor, y factor)`.
    pub fn factors(self) -> (AxisFunction, AxisFunction) {
        match self {
            Product::PhiPhi => (AxisFunction::Phi, AxisFunction::Phi),
            Product::PhiPsi => (AxisFunction::Phi, AxisFunction::Psi),
            Product::PsiPhi => (AxisFunction::Psi, AxisFunction::Phi),
            Product::PsiPsi => (AxisFunction::Psi, AxisFunction::Psi),
        }
    }

    /// The function with the given factors.
    pub fn from_factors(x: AxisFunction, y: AxisFunction) -> Product {
        match (x, y) {
            (AxisFunction::Phi, AxisFunction::Phi) => Product::PhiPhi,
            (AxisFunction::Phi, AxisFunction::Psi) => Product::PhiPsi,
            (AxisFunction::Psi, AxisFunction::Phi) => Product::PsiPhi,
            (AxisFunction::Psi, AxisFunction::Psi) => Product::PsiPsi,
        }
    }

    /// `phi_phi`, `phi_psi`, `psi_phi` or `psi_psi` (the CLI's names).
    pub fn name(self) -> &'static str {
        match self {
            Product::PhiPhi => "phi_phi",
            Product::PhiPsi => "phi_psi",
            Product::PsiPhi => "psi_phi",
            Product::PsiPsi => "psi_psi",
        }
    }

    /// Parses [`Product::name`].
    ///
    /// # Errors
    /// [`Error::Parameter`] naming `function` for any other string.
    pub fn parse(s: &str) -> Result<Product> {
        Product::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| Error::param("function", "phi_phi, phi_psi, psi_phi or psi_psi", s))
    }

    /// Support size in unit cells, `(s_x, s_y)`: the support is `[0, s_x] × [0, s_y]`.
    pub fn support(self, bs: &BSpline) -> (usize, usize) {
        let (fx, fy) = self.factors();
        (fx.support(bs), fy.support(bs))
    }

    /// Point value `f(x)·g(y)` (half-open knot intervals; 0 outside the support).
    pub fn eval(self, bs: &BSpline, p: DVec2) -> f64 {
        let (fx, fy) = self.factors();
        fx.eval(bs, p.x) * fy.eval(bs, p.y)
    }

    /// `AxisFunction::magnitude` of both factors multiplied: a bound on `Σ_k |a_k| Δ^k` for every
    /// piece polynomial [`segment_pieces`] returns (`Δ = t1 − t0`), and on `|f|`.
    pub fn magnitude(self, bs: &BSpline) -> f64 {
        let (fx, fy) = self.factors();
        fx.magnitude(bs) * fy.magnitude(bs)
    }
}

impl std::fmt::Display for Product {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Product {
    type Err = Error;
    fn from_str(s: &str) -> Result<Product> {
        Product::parse(s)
    }
}

/// One piece of a basis function along a segment `P(t) = p0 + t·(p1 − p0)`, `t ∈ [0, 1]`:
/// on `t ∈ [t0, t0 + dt]` the function's value at `P(t)` is `poly(t − t0)`.
///
/// `poly` is a polynomial of degree ≤ 2(m − 1) in the *local* variable `τ = t − t0`,
/// `0 ≤ τ ≤ dt`, which keeps its coefficients well scaled for long segments. `dt` is the
/// piece's length in `t`, computed from coordinates near the support (accurate to a few ε
/// relative even when the segment is 10¹⁵ long); `t1 ≈ t0 + dt` is the rounded end, given for
/// ordering and display: integrate over `[0, dt]`, not over `[0, t1 − t0]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Piece {
    pub t0: f64,
    pub t1: f64,
    pub dt: f64,
    pub poly: Poly,
}

impl Piece {
    /// `∫_0^{dt} poly(τ) dτ` (multiply by the segment length for the arc-length integral).
    pub fn integral(&self) -> f64 {
        self.poly.integral(0.0, self.dt)
    }
}

fn check_point(what: &str, p: DVec2, first_index: usize) -> Result<()> {
    for (k, v) in [p.x, p.y].into_iter().enumerate() {
        if !v.is_finite() {
            return Err(Error::NonFinite {
                what: what.into(),
                index: vec![first_index + k],
                value: v,
            });
        }
    }
    Ok(())
}

/// Validates a segment: finite coordinates (error names the coordinate: index 0..3 of
/// `(x0, y0, x1, y1)`) and a finite difference `p1 − p0`.
///
/// # Errors
/// [`Error::NonFinite`] naming the first non-finite coordinate (its index in `(x0, y0, x1,
/// y1)`); [`Error::Parameter`] for a segment whose length overflows.
pub fn check_segment(p0: DVec2, p1: DVec2) -> Result<()> {
    check_point("segment (x0, y0, x1, y1)", p0, 0)?;
    check_point("segment (x0, y0, x1, y1)", p1, 2)?;
    let d = p1 - p0;
    if !(d.x.is_finite() && d.y.is_finite() && libm::hypot(d.x, d.y).is_finite()) {
        return Err(Error::param(
            "segment (x0, y0, x1, y1)",
            "a segment whose length is below f64::MAX",
            format!("({}, {}) -> ({}, {})", p0.x, p0.y, p1.x, p1.y),
        ));
    }
    Ok(())
}

/// The parameter range `[ta, tb]` (intersected with `[0, 1]`) where the coordinate
/// `x0 + t·dx` lies in `[lo, hi)`; for `dx = 0` the whole of `[0, 1]` or nothing (half-open).
fn axis_clip(x0: f64, dx: f64, lo: f64, hi: f64, closed: bool) -> Option<(f64, f64)> {
    if dx == 0.0 {
        let inside = lo <= x0 && (x0 < hi || (closed && x0 == hi));
        return inside.then_some((0.0, 1.0));
    }
    let (a, b) = ((lo - x0) / dx, (hi - x0) / dx);
    let (a, b) = if dx > 0.0 { (a, b) } else { (b, a) };
    Some((a.max(0.0), b.min(1.0)))
}

/// One coordinate of `P(t)`, from the nearer endpoint (exact at `t = 0` and `t = 1`).
#[inline]
fn coord(x0: f64, x1: f64, dx: f64, t: f64) -> f64 {
    if t <= 0.5 {
        x0 + t * dx
    } else {
        x1 - (1.0 - t) * dx
    }
}

/// Per-axis description of where the factor is non-zero inside the (optionally cell-restricted)
/// support: knot intervals `first..last` (exclusive), in units of the knot step `h`.
struct Axis {
    h: f64,
    first: i64,
    last: i64,
}

impl Axis {
    fn new(bs: &BSpline, factor: AxisFunction, cell: Option<i64>) -> Option<Axis> {
        let per = factor.intervals_per_cell();
        let s = factor.support(bs) as i64 * per;
        let (mut first, mut last) = (0, s);
        if let Some(i) = cell {
            let lo = i.checked_mul(per)?;
            let hi = lo.checked_add(per)?;
            first = first.max(lo);
            last = last.min(hi);
        }
        (first < last).then_some(Axis {
            h: factor.knot_step(),
            first,
            last,
        })
    }

    fn lo(&self) -> f64 {
        self.first as f64 * self.h
    }

    fn hi(&self) -> f64 {
        self.last as f64 * self.h
    }

    /// Knot interval containing the coordinate `x`, clamped to the axis' range (rounding can put
    /// the midpoint of a tiny piece a hair outside).
    fn interval_of(&self, x: f64) -> i64 {
        let k = libm::floor(x / self.h);
        if k.is_nan() {
            return self.first;
        }
        (k.max(self.first as f64).min((self.last - 1) as f64)) as i64
    }

    /// The local parameter range `[s_in, s_out]` where `c + s·dc` lies in `[lo, hi]`
    /// (`dc ≠ 0`).
    fn window(&self, c: f64, dc: f64) -> (f64, f64) {
        let (e, x) = ((self.lo() - c) / dc, (self.hi() - c) / dc);
        if dc > 0.0 {
            (e, x)
        } else {
            (x, e)
        }
    }
}

/// **The core primitive**: a 2D basis function restricted to the segment `p0 → p1` (and to the
/// unit cell `[I, I+1) × [J, J+1)` when `cell = Some((I, J))`), as pieces in the segment's
/// parameter `t ∈ [0, 1]`, `P(t) = p0 + t·(p1 − p0)`.
///
/// - Pieces are returned in increasing `t`, do not overlap, and cover the part of `[0, 1]`
///   where `P(t)` lies in the (cell-restricted) support; the function is 0 elsewhere. Each piece
///   lies inside one knot interval of each axis (the segment is split at every knot line of
///   both factors: integers for φ, half-integers for ψ), so its `poly` is the exact product
///   `f(x(t))·g(y(t))` there, in the local variable `τ = t − t0 ∈ [0, dt]`.
/// - Arc-length integral: `|p1 − p0| · Σ piece.integral()` ([`segment_integral`]). Other
///   integrands (the fog's exponential vertical factor) can be multiplied in piece by piece.
/// - A zero-length segment (`p0 == p1`) inside the support gives one constant piece on
///   `[0, 1]` holding the point value (useful for a vertical 3D ray, whose horizontal
///   projection is a point); outside it gives no piece. A segment along a knot line or cell
///   edge takes the values of the + side (half-open intervals); so does a point.
///
/// Method and error: the line is anchored at a point `A = P(t_a)` where it enters the support
/// box, and every breakpoint, piece length and piece start coordinate is computed from `A` and
/// the knot coordinates (small numbers), never as a difference of two global parameters. The
/// result is therefore the exact decomposition for the line through a point within
/// `δ = 2ε·(R + L)` of `A` (R = max |coordinate|, L = |p1 − p0|: the input's own resolution),
/// with breakpoints and start coordinates rounded to a few ε of the support's size and the
/// coefficients carrying the composition's rounding (≤ 8(m + 1)²·ε·[`Product::magnitude`] in the
/// scale of `Σ_k |a_k| dt^k`). [`segment_integral`] states the resulting bound on the integral.
///
/// Any cell is accepted; a cell outside the support yields no piece. See also [`pieces_into`],
/// the unchecked sibling that appends to a caller's buffer.
///
/// # Errors
/// [`Error::NonFinite`] for a non-finite coordinate, [`Error::Parameter`] for a segment whose
/// length overflows ([`check_segment`]).
pub fn segment_pieces(
    bs: &BSpline,
    f: Product,
    p0: DVec2,
    p1: DVec2,
    cell: Option<(i64, i64)>,
) -> Result<Vec<Piece>> {
    check_segment(p0, p1)?;
    let mut out = Vec::new();
    pieces_into(bs, f, p0, p1, cell, &mut out);
    Ok(out)
}

/// [`segment_pieces`] without validation, appending to `out` (for callers that validated the
/// segment with [`check_segment`] and want to reuse an allocation). Non-finite input yields
/// meaningless pieces but never panics.
pub fn pieces_into(
    bs: &BSpline,
    f: Product,
    p0: DVec2,
    p1: DVec2,
    cell: Option<(i64, i64)>,
    out: &mut Vec<Piece>,
) {
    pieces_impl(bs, f, p0, p1, cell, false, out)
}

/// The closed-cell variant used by the sampled tables: the function's own polynomial pieces of
/// cell `(I, J)` on the *closed* cell `[I, I+1] × [J, J+1]`, so a segment lying on the cell's
/// upper or right edge gets the limit from inside the cell instead of 0 (elsewhere, including
/// the lower and left edges and ψ's interior half-integer knot lines, the + side as usual).
/// For m ≥ 2 the limit from inside equals the function's value there, φ and ψ being
/// continuous; for Haar it is the cell's own constant. Same error bound as [`segment_integral`].
///
/// # Errors
/// [`Error::NonFinite`] for a non-finite coordinate, [`Error::Parameter`] for a segment whose
/// length overflows ([`check_segment`]).
pub fn closed_cell_integral(
    bs: &BSpline,
    f: Product,
    p0: DVec2,
    p1: DVec2,
    cell: (i64, i64),
) -> Result<f64> {
    check_segment(p0, p1)?;
    Ok(integrate_walk(bs, f, p0, p1, Some(cell), true))
}

/// [`closed_cell_integral`]'s pieces, appended to `out`, without validation.
pub fn closed_cell_pieces_into(
    bs: &BSpline,
    f: Product,
    p0: DVec2,
    p1: DVec2,
    cell: (i64, i64),
    out: &mut Vec<Piece>,
) {
    pieces_impl(bs, f, p0, p1, Some(cell), true, out)
}

/// Geometry of one piece found by [`walk`]: knot intervals `ix`, `iy` (indices into the
/// factors' pieces), the piece's start coordinates `ux`, `uy` in those intervals' local
/// variables, and its parameter range.
#[derive(Clone, Copy, Debug)]
struct PieceGeom {
    ix: usize,
    iy: usize,
    ux: f64,
    uy: f64,
    t0: f64,
    t1: f64,
    dt: f64,
}

/// Largest number of breakpoints a segment can have (two per knot interval of both axes of the
/// largest support, plus the ends).
const MAX_BREAKS: usize = 4 * (2 * crate::bspline::MAX_ORDER) + 4;

/// The one traversal behind [`segment_pieces`], [`segment_integral`] and the closed-cell
/// variants: calls `visit` for every piece in increasing `t`, without allocating. A point
/// (zero-length segment) inside the box yields one piece with `t0 = 0, dt = 1`.
// `!(a > b)` on purpose: it is also true for NaN, which must yield no piece.
#[allow(clippy::neg_cmp_op_on_partial_ord)]
fn walk(
    bs: &BSpline,
    f: Product,
    p0: DVec2,
    p1: DVec2,
    cell: Option<(i64, i64)>,
    closed: bool,
    mut visit: impl FnMut(PieceGeom),
) {
    let (fx, fy) = f.factors();
    let (Some(ax), Some(ay)) = (
        Axis::new(bs, fx, cell.map(|c| c.0)),
        Axis::new(bs, fy, cell.map(|c| c.1)),
    ) else {
        return;
    };
    let d = p1 - p0;
    let (Some((xa, xb)), Some((ya, yb))) = (
        axis_clip(p0.x, d.x, ax.lo(), ax.hi(), closed),
        axis_clip(p0.y, d.y, ay.lo(), ay.hi(), closed),
    ) else {
        return;
    };
    if d.x == 0.0 && d.y == 0.0 {
        // A point inside the box: one constant piece.
        let (ix, iy) = (ax.interval_of(p0.x), ay.interval_of(p0.y));
        visit(PieceGeom {
            ix: ix as usize,
            iy: iy as usize,
            ux: (p0.x - ix as f64 * ax.h).clamp(0.0, ax.h),
            uy: (p0.y - iy as f64 * ay.h).clamp(0.0, ay.h),
            t0: 0.0,
            t1: 1.0,
            dt: 1.0,
        });
        return;
    }
    let (ta, tb) = (xa.max(ya), xb.min(yb));
    if !(tb > ta) {
        return;
    }
    // Anchor A = P(ta) near the support; local parameter s = t − ta.
    let a = DVec2::new(coord(p0.x, p1.x, d.x, ta), coord(p0.y, p1.y, d.y, ta));
    let sig = |q: DVec2| {
        if d.x.abs() >= d.y.abs() {
            (q.x - a.x) / d.x
        } else {
            (q.y - a.y) / d.y
        }
    };
    let (mut s_lo, mut s_hi) = (sig(p0), sig(p1));
    for (axis, c, dc) in [(&ax, a.x, d.x), (&ay, a.y, d.y)] {
        if dc != 0.0 {
            let (e, x) = axis.window(c, dc);
            s_lo = s_lo.max(e);
            s_hi = s_hi.min(x);
        }
    }
    if !(s_hi > s_lo) {
        return;
    }
    let mut buf = [0.0f64; MAX_BREAKS];
    let mut len = 0;
    buf[len] = s_lo;
    len += 1;
    for (axis, c, dc) in [(&ax, a.x, d.x), (&ay, a.y, d.y)] {
        if dc != 0.0 {
            for k in axis.first + 1..axis.last {
                let s = (k as f64 * axis.h - c) / dc;
                if s > s_lo && s < s_hi && len < MAX_BREAKS - 1 {
                    buf[len] = s;
                    len += 1;
                }
            }
        }
    }
    buf[1..len].sort_unstable_by(f64::total_cmp);
    buf[len] = s_hi;
    len += 1;
    for w in buf[..len].windows(2) {
        let (sa, sb) = (w[0], w[1]);
        if !(sb > sa) {
            continue;
        }
        let sm = 0.5 * (sa + sb);
        let ix = ax.interval_of(a.x + sm * d.x);
        let iy = ay.interval_of(a.y + sm * d.y);
        visit(PieceGeom {
            ix: ix as usize,
            iy: iy as usize,
            ux: (a.x + sa * d.x - ix as f64 * ax.h).clamp(0.0, ax.h),
            uy: (a.y + sa * d.y - iy as f64 * ay.h).clamp(0.0, ay.h),
            t0: ta + sa,
            t1: ta + sb,
            dt: sb - sa,
        });
    }
}

fn pieces_impl(
    bs: &BSpline,
    f: Product,
    p0: DVec2,
    p1: DVec2,
    cell: Option<(i64, i64)>,
    closed: bool,
    out: &mut Vec<Piece>,
) {
    let (fx, fy) = f.factors();
    let (px, py) = (fx.pieces(bs), fy.pieces(bs));
    let d = p1 - p0;
    walk(bs, f, p0, p1, cell, closed, |g| {
        let qx = px.pieces[g.ix].compose_affine(g.ux, d.x);
        let qy = py.pieces[g.iy].compose_affine(g.uy, d.y);
        let mut poly = qx.mul(&qy);
        if d.x == 0.0 && d.y == 0.0 {
            poly = Poly::constant(poly.eval(0.0));
        }
        out.push(Piece {
            t0: g.t0,
            t1: g.t1,
            dt: g.dt,
            poly,
        });
    });
}

/// `Σ_pieces ∫_0^{dt} f(P(t0 + τ)) dτ` by an m-point Gauss–Legendre rule on each piece, exact
/// for the product's degree 2(m − 1), evaluating each factor's piece by Horner inside its knot
/// interval (no expansion, no allocation).
fn integrate_walk(
    bs: &BSpline,
    f: Product,
    p0: DVec2,
    p1: DVec2,
    cell: Option<(i64, i64)>,
    closed: bool,
) -> f64 {
    let d = p1 - p0;
    let len = libm::hypot(d.x, d.y);
    if len == 0.0 {
        return 0.0;
    }
    let (fx, fy) = f.factors();
    let (px, py) = (fx.pieces(bs), fy.pieces(bs));
    let rule = crate::num::quadrature::gauss_legendre_01_cached(bs.order());
    let mut sum = 0.0;
    walk(bs, f, p0, p1, cell, closed, |g| {
        let (qx, qy) = (&px.pieces[g.ix], &py.pieces[g.iy]);
        let (sx, sy) = (d.x * g.dt, d.y * g.dt);
        let mut s = 0.0;
        for &(tau, w) in rule {
            s += w * qx.eval(g.ux + sx * tau) * qy.eval(g.uy + sy * tau);
        }
        sum += s * g.dt;
    });
    len * sum
}

/// All the patches of `f` for one segment inside one grid cell at once (eq. 8.18 with exact
/// patches): `out[r·s_y + s]` = the integral of patch `(r, s)` from `entry` to `exit`, both in
/// the cell's local coordinates, on the closed cell — i.e. [`crate::patch::exact_patch`] for
/// every `r < s_x`, `s < s_y` — from one traversal of the segment (the breakpoints inside a
/// unit cell are the same for every patch of a product). `out` must hold `s_x·s_y` values
/// (error otherwise); non-finite points are an error. Same error bound as
/// [`segment_integral`] per value. Cost: one walk plus `s_x·s_y` products per Gauss node,
/// instead of `s_x·s_y` walks.
///
/// # Errors
/// [`Error::NonFinite`] for a non-finite coordinate, [`Error::Parameter`] for a segment whose
/// length overflows ([`check_segment`]);
/// [`Error::Shape`] when `out` has the wrong length.
pub fn cell_patch_integrals(
    bs: &BSpline,
    f: Product,
    entry: DVec2,
    exit: DVec2,
    out: &mut [f64],
) -> Result<()> {
    check_segment(entry, exit)?;
    let (fx, fy) = f.factors();
    let (sx, sy) = f.support(bs);
    if out.len() != sx * sy {
        return Err(Error::Shape {
            what: format!(
                "cell_patch_integrals output for {f} of order {}",
                bs.order()
            ),
            got: vec![out.len()],
            expected: format!("s_x·s_y = {sx}·{sy} = {} values", sx * sy),
        });
    }
    out.fill(0.0);
    let d = exit - entry;
    let len = libm::hypot(d.x, d.y);
    if len == 0.0 {
        return Ok(());
    }
    let (px, py) = (fx.pieces(bs), fy.pieces(bs));
    let (per_x, per_y) = (
        fx.intervals_per_cell() as usize,
        fy.intervals_per_cell() as usize,
    );
    let rule = crate::num::quadrature::gauss_legendre_01_cached(bs.order());
    let k = rule.len();
    // factor values at the Gauss nodes of the current piece, for every patch row/column
    let mut vx = [0.0f64; 2 * crate::bspline::MAX_ORDER * crate::bspline::MAX_ORDER];
    let mut vy = [0.0f64; 2 * crate::bspline::MAX_ORDER * crate::bspline::MAX_ORDER];
    walk(bs, f, entry, exit, Some((0, 0)), true, |g| {
        let (ex, ey) = (d.x * g.dt, d.y * g.dt);
        for r in 0..sx {
            let q = &px.pieces[g.ix + r * per_x];
            for (node, &(tau, _)) in rule.iter().enumerate() {
                vx[r * k + node] = q.eval(g.ux + ex * tau);
            }
        }
        for s in 0..sy {
            let q = &py.pieces[g.iy + s * per_y];
            for (node, &(tau, _)) in rule.iter().enumerate() {
                vy[s * k + node] = q.eval(g.uy + ey * tau);
            }
        }
        for r in 0..sx {
            for s in 0..sy {
                let mut acc = 0.0;
                for (node, &(_, w)) in rule.iter().enumerate() {
                    acc += w * vx[r * k + node] * vy[s * k + node];
                }
                out[r * sy + s] += acc * g.dt;
            }
        }
    });
    for v in out.iter_mut() {
        *v *= len;
    }
    Ok(())
}

/// Exact arc-length integral `∫ f ds` of the basis function `f` along `p0 → p1`, optionally
/// restricted to the unit cell `[I, I+1) × [J, J+1)`, on the pieces of [`segment_pieces`]:
/// `L·Σ ∫ piece`, `L = |p1 − p0|`, summed in increasing `t` (deterministic). Each piece's
/// polynomial (degree 2(m − 1)) is integrated by the m-point Gauss–Legendre rule, exact for
/// degree 2m − 1, with each factor evaluated by Horner in its own knot interval — the same
/// value as [`integral_of_pieces`] on the expanded pieces, better conditioned and allocation
/// free.
///
/// Error bound (evaluated by [`segment_integral_bound`]; tests/patch_exact.rs checks it against
/// an independent Gauss–Legendre reference built from point values):
///
/// `|I − I*| ≤ ε·M·[8(m+1)²·L_in + 4(N+1)·(L_in + 2D)] + δ·M·[16(m−1)²/h·L_in + 2(N+1)·J]`
///
/// with ε = 2⁻⁵², M = [`Product::magnitude`] (≥ |f|), L_in the length of the segment inside the
/// (cell-restricted) support, N the number of pieces, D the diagonal of the support, h the
/// smallest knot step of the two factors (1 or ½), δ = 2ε·(R + L) the anchor's offset from the
/// line (R = max |coordinate|), and J = L / min(|dx|, |dy|) over the moving axes (1/sin of the
/// angle at which knot lines are crossed) when f is discontinuous (m = 1, or a cell
/// restriction), 0 otherwise. Terms: polynomial arithmetic; breakpoints rounded relative to the
/// support's size; the line's offset δ times f's Lipschitz constant (Markov's inequality on each
/// piece) and, for a discontinuous f, times the jumps it moves along the line. For segments far
/// from the origin δ dominates: the integral is then only as well defined as the f64 input.
///
/// # Errors
/// [`Error::NonFinite`] for a non-finite coordinate, [`Error::Parameter`] for a segment whose
/// length overflows ([`check_segment`]).
pub fn segment_integral(
    bs: &BSpline,
    f: Product,
    p0: DVec2,
    p1: DVec2,
    cell: Option<(i64, i64)>,
) -> Result<f64> {
    check_segment(p0, p1)?;
    Ok(integrate_walk(bs, f, p0, p1, cell, false))
}

/// `|p1 − p0| · Σ piece.integral()`, summed in order.
pub fn integral_of_pieces(p0: DVec2, p1: DVec2, pieces: &[Piece]) -> f64 {
    if pieces.is_empty() {
        return 0.0;
    }
    let d = p1 - p0;
    let len = libm::hypot(d.x, d.y);
    if len == 0.0 {
        return 0.0;
    }
    let s: f64 = pieces.iter().map(Piece::integral).sum();
    len * s
}

/// The error bound stated on [`segment_integral`], for this segment.
///
/// # Errors
/// As [`segment_integral`].
pub fn segment_integral_bound(
    bs: &BSpline,
    f: Product,
    p0: DVec2,
    p1: DVec2,
    cell: Option<(i64, i64)>,
) -> Result<f64> {
    let pieces = segment_pieces(bs, f, p0, p1, cell)?;
    let d = p1 - p0;
    let len = libm::hypot(d.x, d.y);
    if len == 0.0 {
        return Ok(0.0);
    }
    let l_in = len * pieces.iter().map(|p| p.dt).sum::<f64>();
    let m = bs.order() as f64;
    let (fx, fy) = f.factors();
    let h = fx.knot_step().min(fy.knot_step());
    let (sx, sy) = f.support(bs);
    let diag = libm::hypot(sx as f64, sy as f64);
    let r = [p0.x, p0.y, p1.x, p1.y]
        .into_iter()
        .fold(0.0, |a: f64, v| a.max(v.abs()));
    let n = pieces.len() as f64;
    let eps = f64::EPSILON;
    // summed after scaling: r + len overflows for coordinates near f64::MAX (found by the fuzz
    // test: an infinite delta times a zero term gave a NaN bound)
    let delta = 2.0 * eps * r + 2.0 * eps * len;
    let discontinuous = bs.order() == 1 || cell.is_some();
    let jump = if discontinuous {
        let dmin = [d.x.abs(), d.y.abs()]
            .into_iter()
            .filter(|&v| v > 0.0)
            .fold(f64::INFINITY, f64::min);
        len / dmin
    } else {
        0.0
    };
    let mag = f.magnitude(bs);
    Ok(
        eps * mag * (8.0 * (m + 1.0) * (m + 1.0) * l_in + 4.0 * (n + 1.0) * (l_in + 2.0 * diag))
            + delta * mag * (16.0 * (m - 1.0) * (m - 1.0) / h * l_in + 2.0 * (n + 1.0) * jump),
    )
}
