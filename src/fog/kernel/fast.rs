//! The kernel's fast path ([`super`]'s documentation, "The fast path"): the order-specialised
//! walk of one layer, its pieces composed with the ray (`compose2`), taken in pairs
//! ([`RegularPiece`]) and multiplied by the carried vertical factor ([`VerticalFactor`]).

use super::cell_cache::{cell_poly, LayerCtx};
use super::{LayerKernel, Span};
use crate::fog::piece::infinite_piece;
use crate::num::expint::{exp_moments_unchecked, piece_integral, MAX_LEN};

/// Pieces after which the carried vertical factor is recomputed by a libm `exp`.
pub const REANCHOR: usize = 32;

/// `f(a + b·σ)` for a polynomial of `M` coefficients (ascending), by Horner on polynomials.
#[inline(always)]
fn compose<const M: usize>(f: &[f64; M], a: f64, b: f64) -> [f64; M] {
    let mut r = [0.0; M];
    r[0] = f[M - 1];
    for k in (0..M - 1).rev() {
        // r ← r·(a + bσ) + f_k; r has degree M − 2 − k before the product, so its new top
        // coefficient is r_{len−1}·b alone (no `0·a +`: equal up to the sign of a zero)
        let len = M - 1 - k;
        r[len] = r[len - 1] * b;
        let mut i = len - 1;
        while i > 0 {
            r[i] = r[i] * a + r[i - 1] * b;
            i -= 1;
        }
        r[0] = r[0] * a + f[k];
    }
    r
}

/// `P(u0 + du·s, v0 + dv·s)` as `L = 2M − 1` coefficients in `s`, for the bivariate
/// `P(u, v) = Σ_b v^b·Σ_a p[b][a]·u^a`: each `v`-row composed with the `u` line, then Horner in
/// `v` on polynomials.
#[inline(always)]
fn compose2<const M: usize, const L: usize>(
    p: &[[f64; M]; M],
    u0: f64,
    du: f64,
    v0: f64,
    dv: f64,
) -> [f64; L] {
    let mut q = [0.0; L];
    let top = compose::<M>(&p[M - 1], u0, du);
    q[..M].copy_from_slice(&top);
    for b in (0..M - 1).rev() {
        let row = compose::<M>(&p[b], u0, du);
        // q ← q·(v0 + dv·s) + row; q has degree (M − 1) + (M − 2 − b) before the product (its
        // new top coefficient is q_{len−1}·dv alone, as in `compose`)
        let len = 2 * M - 2 - b;
        q[len] = q[len - 1] * dv;
        let mut i = len - 1;
        while i > 0 {
            q[i] = q[i] * v0 + q[i - 1] * dv;
            i -= 1;
        }
        q[0] *= v0;
        for a in 0..M {
            q[a] += row[a];
        }
    }
    q
}

/// The vertical factor e^{e(t)} at the next piece's start, carried from piece to piece
/// ([`super`]'s documentation): valid while `n > 0`, re-anchored by `libm::exp` every
/// [`REANCHOR`] pieces; it also finishes the [`RegularPiece`]s it multiplies.
struct VerticalFactor {
    e: f64,
    n: usize,
    /// The position it is valid at (checked in debug builds only).
    t: f64,
}

impl VerticalFactor {
    /// Finishes two consecutive regular pieces, their moments evaluated side by side (pairs
    /// measured fastest on the equal-error bench; batches of 4 spilled registers and were
    /// ≈ 25 % slower), visiting and summing them in order.
    #[inline(always)]
    fn pair<const L: usize, F: FnMut([usize; 2], f64, f64, f64)>(
        &mut self,
        a: &RegularPiece<L>,
        b: &RegularPiece<L>,
        expo: &impl Fn(f64) -> f64,
        visit: &mut F,
        sum: &mut f64,
    ) {
        let ma = exp_moments_unchecked::<L>(a.c);
        let mb = exp_moments_unchecked::<L>(b.c);
        self.emit(a, ma, expo, visit, sum);
        self.emit(b, mb, expo, visit, sum);
    }

    /// Finishes one regular piece (a pair's first whose second never came).
    #[inline(always)]
    fn one<const L: usize, F: FnMut([usize; 2], f64, f64, f64)>(
        &mut self,
        a: &RegularPiece<L>,
        expo: &impl Fn(f64) -> f64,
        visit: &mut F,
        sum: &mut f64,
    ) {
        self.emit(a, exp_moments_unchecked::<L>(a.c), expo, visit, sum);
    }

    /// The piece's integral from its moments `(J, e^c)` ([`RegularPiece::finish`]), visited and
    /// added to `sum`.
    #[inline(always)]
    fn emit<const L: usize, F: FnMut([usize; 2], f64, f64, f64)>(
        &mut self,
        q: &RegularPiece<L>,
        (mom, ec): ([f64; L], f64),
        expo: &impl Fn(f64) -> f64,
        visit: &mut F,
        sum: &mut f64,
    ) {
        let v = q.finish(&mom, ec, self, expo);
        visit(q.cell, q.sa, q.sb, v);
        *sum += v;
    }
}

/// A regular piece of the exact kernel waiting for its moments: ρ^XZ along it from the far end
/// (`r`), its length and the exponent's change `c` along it (`|c| ≤ 1`).
#[derive(Clone, Copy)]
struct RegularPiece<const L: usize> {
    cell: [usize; 2],
    sa: f64,
    sb: f64,
    len: f64,
    c: f64,
    r: [f64; L],
}

impl<const L: usize> RegularPiece<L> {
    const EMPTY: RegularPiece<L> = RegularPiece {
        cell: [0, 0],
        sa: 0.0,
        sb: 0.0,
        len: 0.0,
        c: 0.0,
        r: [0.0; L],
    };

    /// The piece's integral `len·e^{e(sa)}·Σ r_k J_k(c)` from its moments, advancing the carry.
    #[inline(always)]
    fn finish(
        &self,
        mom: &[f64; L],
        ec: f64,
        carry: &mut VerticalFactor,
        expo: &impl Fn(f64) -> f64,
    ) -> f64 {
        let ea = if carry.n > 0 && carry.n < REANCHOR {
            debug_assert!(carry.t == self.sa, "DDA steps are contiguous");
            carry.e
        } else {
            carry.n = 0;
            libm::exp(expo(self.sa))
        };
        let mut s = self.r[0] * mom[0];
        for k in 1..L {
            s += self.r[k] * mom[k];
        }
        let next = ea * ec;
        if next >= 1e-280 {
            carry.e = next;
            carry.n += 1;
            if cfg!(debug_assertions) {
                carry.t = self.sb;
            }
        } else {
            carry.n = 0;
        }
        self.len * ea * s
    }
}

impl LayerKernel<'_> {
    /// The fast path of [`LayerKernel::range`] for order `M` (both factors of `M` coefficients
    /// per piece); `L = 2M − 1` is the length of ρ^XZ along a segment. With a [`super::LayerSkip`],
    /// the pieces it skips are not visited.
    pub(super) fn range_fast<
        const M: usize,
        const L: usize,
        F: FnMut([usize; 2], f64, f64, f64),
    >(
        &self,
        span: &Span,
        visit: &mut F,
    ) -> f64 {
        debug_assert!(L == 2 * M - 1);
        let LayerKernel {
            layer,
            vertical: v,
            cache,
            skip,
            ..
        } = *self;
        debug_assert!(cache.is_none_or(|c| c.order() == M));
        let grid = layer.piece_grid();
        let Span {
            p,
            d,
            along,
            t0,
            t1,
        } = *span;
        let (y0r, dy, t_split) = (along.y0r, along.dy, along.t_split);
        let expo = |t: f64| along.exponent_exact(t);
        // pieces inside t ≤ t_lo or t ≥ t_hi integrate to ±0 and leave the carry dropped
        let (t_lo, t_hi) = match skip {
            Some(s) if s.underflow => along.underflow_window(),
            _ => (f64::NEG_INFINITY, f64::INFINITY),
        };
        if t1 <= t_lo || t0 >= t_hi {
            // every piece integrates to ±0, and a sum of zeros from +0 is +0
            return 0.0;
        }
        if skip.is_some_and(|s| s.occupancy.bbox().is_none()) {
            // no cell of the layer holds a non-zero coefficient: every piece integrates to 0
            return 0.0;
        }
        // consulted before computing a cell's polynomial (with a cache, its own test is as cheap)
        let occupancy = match cache {
            None => skip.map(|s| &s.occupancy),
            Some(_) => None,
        };
        // the ray in the piece grid's units (cell-local coordinate = pl − index + dl·t)
        let pl = [
            (p[0] - grid.min[0]) / grid.cell[0],
            (p[1] - grid.min[1]) / grid.cell[1],
        ];
        let dl = [d[0] / grid.cell[0], d[1] / grid.cell[1]];
        // slope of the exponent above and below fog_y (0 for γ = 1 or horizontal rays)
        let slope = if v.lambda == 0.0 || dy == 0.0 {
            0.0
        } else {
            -v.lambda * dy
        };
        // the factors in fixed-size storage, only where cell polynomials are computed on the fly,
        // built at the first cell that needs it
        let mut ctx: Option<LayerCtx<M>> = None;
        let mut qbuf = [0.0; MAX_LEN];
        let mut sum = 0.0;
        // ρ^Y's exponent is affine in t on each side of fog_y: each side is traversed on its own,
        // so a piece is exactly one DDA step and the exponent's slope has one sign per side
        let split = t_split > t0 && t_split < t1;
        let sides = [(t0, if split { t_split } else { t1 }), (t_split, t1)];
        for &(ra, rb) in &sides[..1 + split as usize] {
            // the side of fog_y: y0r + dy·t at an interior point (its sign is constant inside), or
            // for an unbounded side the direction the ray moves to
            let above = if rb.is_finite() {
                y0r + dy * (0.5 * ra + 0.5 * rb) >= 0.0
            } else if dy != 0.0 {
                dy > 0.0
            } else {
                y0r >= 0.0
            };
            let kappa = if above { slope } else { -slope };
            // carried e^{e(t)}: valid at the next piece's start when `carry.n > 0` (the DDA's
            // steps are contiguous, t_enter = the previous t_exit); restarts on each side
            let mut carry = VerticalFactor {
                e: 0.0,
                n: 0,
                t: f64::NAN,
            };
            // Regular pieces (finite, |c| ≤ 1, non-zero cell) go in pairs: the first waits in
            // `prev` (while `waiting`) so that the moments of two consecutive pieces are evaluated
            // side by side — two independent dependency chains the CPU overlaps — and both are then
            // finished, visited and summed in order (the same operations in the same order as one
            // at a time: bit-identical).
            let mut prev = RegularPiece::<L>::EMPTY;
            let mut waiting = false;
            let mut walk = grid.traverse_fast(p, d, ra, rb);
            // the pieces before t_lo are zeros that drop the carry: at a side's start nothing is
            // pending and the carry is fresh, so skipping them changes nothing
            walk.advance_past(t_lo);
            // whether the walk just jumped (or starts): the next cell is then likely empty too
            let mut after_jump = true;
            while let Some(step) = walk.next() {
                let (sa, sb) = (step.t_enter, step.t_exit);
                if !(sb > sa) {
                    continue;
                }
                if sa >= t_hi {
                    // this piece and every later one integrate to ±0
                    break;
                }
                let cell = step.cell;
                // after a jump, the pyramid from the top down first: on a large map cheaper than
                // the cache's or the level-0 bit's read (an empty cell for one is empty for the
                // others: `LayerSkip`)
                let empty_until = match skip {
                    Some(s) if after_jump => s.empty_until(&walk, cell),
                    _ => None,
                };
                let poly = match cache {
                    _ if empty_until.is_some() => None,
                    _ if occupancy.is_some_and(|o| !o.occupied(cell)) => None,
                    Some(c) => c.get::<M>(cell),
                    None => cell_poly::<M>(ctx.get_or_insert_with(|| LayerCtx::new(layer)), cell),
                };
                after_jump = false;
                // (through i64: the same value for any index < 2⁶³, one signed conversion instead
                // of the unsigned sequence x86-64 needs)
                let (cxf, czf) = (pl[0] - cell[0] as i64 as f64, pl[1] - cell[1] as i64 as f64);
                let local = |t: f64| -> [f64; 2] { [cxf + dl[0] * t, czf + dl[1] * t] };
                let len = sb - sa;
                // the exponent's change along the piece
                let c = kappa * len;
                let regular = sb.is_finite() & (c.abs() <= 1.0);
                if let (Some(poly), true) = (poly, regular) {
                    // ρ^XZ from the far end backwards: r(s) = P(local(sb) − s·(ux, uz))
                    let (ux, uz) = (dl[0] * len, dl[1] * len);
                    let b = local(sb);
                    let r = compose2::<M, L>(&poly, b[0], -ux, b[1], -uz);
                    let q = RegularPiece {
                        cell,
                        sa,
                        sb,
                        len,
                        c,
                        r,
                    };
                    if waiting {
                        carry.pair(&prev, &q, &expo, visit, &mut sum);
                    } else {
                        prev = q;
                    }
                    waiting = !waiting;
                    continue;
                }
                // an irregular piece: a pending one goes first
                if waiting {
                    carry.one(&prev, &expo, visit, &mut sum);
                    waiting = false;
                }
                carry.n = 0;
                let val = match poly {
                    // ρ^XZ ≡ 0 on this cell: the piece integrates to 0 (the carry is dropped), and
                    // so does every piece up to the end of the empty region around it
                    None => {
                        if let Some(s) = skip {
                            let tau = empty_until.or_else(|| s.empty_until(&walk, cell));
                            walk.advance_past(tau.unwrap_or(f64::NEG_INFINITY));
                            after_jump = true;
                        }
                        0.0
                    }
                    Some(_) if sb.is_infinite() => {
                        infinite_piece(layer, cell, local(sa), v, y0r + dy * sa, dy, &mut qbuf)
                    }
                    Some(poly) => {
                        let (ux, uz) = (dl[0] * len, dl[1] * len);
                        let a = local(sa);
                        let q = compose2::<M, L>(&poly, a[0], ux, a[1], uz);
                        qbuf[..L].copy_from_slice(&q);
                        piece_integral(&qbuf[..L], len, expo(sa), expo(sb))
                    }
                };
                visit(cell, sa, sb, val);
                sum += val;
            }
            if waiting {
                carry.one(&prev, &expo, visit, &mut sum);
            }
        }
        sum
    }
}
