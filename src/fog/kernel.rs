//! The hot loop of the exact integrators ([`super::Exact`], [`super::ExactLayers`] and every
//! caller of [`super::integrate::layer_optical_depth_range`]), specialised at compile time for
//! the B-spline order `M` (1 to 4; higher orders take the generic path in
//! [`super::integrate`]).
//!
//! Per crossed polynomial cell it does what the generic path does — ρ^XZ restricted to the cell
//! composed with the ray's affine parametrisation (degree 2(M − 1) in the piece parameter σ),
//! times ρ^Y integrated in closed form — with three savings that keep the result exact to
//! rounding:
//! - the cell's overlapping coefficients are gathered first and a cell whose coefficients are
//!   all zero is skipped before any polynomial work; each factor piece is composed with the
//!   ray once per cell (not once per coefficient pair), in fixed-size arrays;
//! - the vertical factor `e^{e(t)}` at a piece's start is **carried** from the previous piece
//!   as `e^{e(t_a)}·e^{c}`, where `c = de/dt·(t_b − t_a)` is computed from the piece length
//!   (relative error 2ε, independent of |e|) and `e^{c} = 1 + c·∫_0^1 e^{cσ}dσ` comes out of
//!   the same series that integrates the piece; a libm `exp` re-anchors the carry at the
//!   first piece, after `fog_y`, after any piece with `|c| > 1` (which takes the generic,
//!   sub-divided path), when the carried value falls below 1e-280, and every
//!   [`REANCHOR`] pieces. The carried factor's relative error therefore stays below
//!   `≈ 4·REANCHOR·ε ≈ 128 ε` (a bound: about 2ε for the product, 2ε for `e^c`, per piece), inside
//!   the `64·ε·(D/h + n_c)` term of [`super::Exact`]'s bound and far inside `1e-12`;
//! - `|c| ≤ 1` pieces are integrated in place (no decaying re-orientation is needed there:
//!   the series' terms are bounded by `e^{|c|}·Σ|q_k|`, as for the decaying case), with the
//!   number of terms its stopping rule needs for `|c|`'s binade and tabulated
//!   `1/(n!·(n + k + 1))` instead of divisions, summed by Horner in `c²`.

use super::expint::{piece_integral, MAX_LEN};
use super::integrate::{infinite_piece, Ray};
use super::model::{Layer, Vertical};

/// Pieces after which the carried vertical factor is recomputed by a libm `exp`.
pub const REANCHOR: usize = 32;

/// Largest number of pieces of a factor (ψ of order 8: 2·(2·8 − 1)).
pub(crate) const MAX_PIECES: usize = 32;

/// Series length: the number of terms `N` of `Σ_{n<N} c^n/n!·…` needed for `|c|` in the binade
/// of biased exponent `b` — the smallest `N` with `ub^N/N!·2.72 ≤ 8.7·10⁻¹⁹` for `ub` the
/// binade's upper end (capped at 1), the stopping rule of [`super::expint`]'s series.
const NTERMS: [u8; 2048] = {
    let mut t = [22u8; 2048];
    let mut b = 1023usize;
    let mut ub = 1.0f64; // upper end of binade b (capped at 1)
    loop {
        let mut term = 1.0f64;
        let mut n = 0usize;
        loop {
            term *= ub / (n + 1) as f64;
            n += 1;
            if term * 2.72 <= 8.7e-19 || n >= 22 {
                break;
            }
        }
        t[b] = n as u8;
        if b == 0 {
            break;
        }
        b -= 1;
        ub = if b >= 1022 { 1.0 } else { ub * 0.5 };
    }
    t
};

/// `TT[n][k] = 1/(n!·(n + k + 1))` and `IF1[n] = 1/(n + 1)!`.
const TT: [[f64; 8]; 22] = {
    let mut t = [[0.0; 8]; 22];
    let mut inv_fact = 1.0f64;
    let mut n = 0;
    while n < 22 {
        let mut k = 0;
        while k < 8 {
            t[n][k] = inv_fact / (n + k + 1) as f64;
            k += 1;
        }
        n += 1;
        inv_fact /= n as f64;
    }
    t
};
const IF1: [f64; 22] = {
    let mut t = [0.0; 22];
    let mut f = 1.0f64;
    let mut n = 0;
    while n < 22 {
        f /= (n + 1) as f64;
        t[n] = f;
        n += 1;
    }
    t
};

/// `(∫_0^1 q(σ) e^{cσ} dσ, e^{c})` for `|c| ≤ 1` (either sign): the power series
/// `Σ_n c^n/n! · Σ_k q_k/(n + k + 1)` of [`super::expint`], with as many terms as its stopping
/// rule needs for `|c|`'s binade ([`NTERMS`], rounded up to even), summed by Horner in `c²`, and
/// `e^c = 1 + c·Σ_n c^n/(n + 1)!` from the same loop.
#[inline(always)]
fn series_exp<const L: usize>(q: &[f64; L], c: f64) -> (f64, f64) {
    // an even number of terms (one more is only more accurate), summed two at a time
    // (Horner in c², halving the dependency chain)
    let nt = (NTERMS[((c.to_bits() >> 52) & 0x7ff) as usize] as usize + 1) & !1;
    let c2 = c * c;
    let mut s = 0.0;
    let mut i0 = 0.0;
    let mut n = nt;
    while n >= 2 {
        n -= 2;
        let (t0, t1) = (&TT[n], &TT[n + 1]);
        let (mut a0, mut a1) = (0.0, 0.0);
        for k in 0..L {
            a0 += q[k] * t0[k];
            a1 += q[k] * t1[k];
        }
        s = s * c2 + (a0 + c * a1);
        i0 = i0 * c2 + (IF1[n] + c * IF1[n + 1]);
    }
    (s, 1.0 + c * i0)
}

/// `f(a + b·σ)` for a polynomial of `M` coefficients (ascending), by Horner on polynomials.
#[inline(always)]
fn compose<const M: usize>(f: &[f64; M], a: f64, b: f64) -> [f64; M] {
    let mut r = [0.0; M];
    r[0] = f[M - 1];
    for k in (0..M - 1).rev() {
        // r ← r·(a + bσ) + f_k; r has degree M − 2 − k before the product
        let len = M - 1 - k;
        let mut i = len;
        while i > 0 {
            r[i] = r[i] * a + r[i - 1] * b;
            i -= 1;
        }
        r[0] = r[0] * a + f[k];
    }
    r
}

/// The (coefficient index, piece index) pairs of one axis' basis functions that are non-zero on
/// piece cell `cell` — [`Layer::contributors`] for `per_unit ∈ {1, 2}` with shifts instead of
/// integer divisions (`pu` pieces per unit, `np` pieces, `n` coefficients). Returns the count.
#[inline(always)]
fn gather(
    pu: usize,
    np: usize,
    n: usize,
    periodic: bool,
    cell: usize,
    out: &mut [(usize, usize); 2 * super::basis::MAX_ORDER],
) -> usize {
    let shift = pu - 1; // pu = 1 or 2
    let mut k = 0;
    let mut p = cell & shift;
    while p < np {
        // piece p of coefficient j covers piece cell j·pu + p
        if cell >= p {
            let j = (cell - p) >> shift;
            // periodic: cell < n·pu, so j < n already
            if j < n {
                out[k] = (j, p);
                k += 1;
            }
        } else if periodic {
            let mut back = (p - cell + shift) >> shift;
            while back >= n {
                back -= n;
            }
            out[k] = (if back == 0 { 0 } else { n - back }, p);
            k += 1;
        }
        p += pu;
    }
    k
}

/// One factor's pieces in fixed-size storage.
struct Pieces<const M: usize> {
    p: [[f64; M]; MAX_PIECES],
}

impl<const M: usize> Pieces<M> {
    fn new(f: &super::basis::Factor) -> Pieces<M> {
        let mut p = [[0.0; M]; MAX_PIECES];
        for (dst, src) in p.iter_mut().zip(&f.pieces) {
            dst.copy_from_slice(&src[..M]);
        }
        Pieces { p }
    }
}

/// The fast path of [`super::integrate::layer_optical_depth_range`] for order `M` (both
/// factors of `M` coefficients per piece); `L = 2M − 1` is the length of ρ^XZ along a segment.
#[allow(clippy::too_many_arguments)]
pub(crate) fn layer_range<const M: usize, const L: usize, F: FnMut([usize; 2], f64, f64, f64)>(
    layer: &Layer,
    v: &Vertical,
    origin: [f64; 2],
    ray: &Ray,
    t0: f64,
    t1: f64,
    visit: &mut F,
) -> f64 {
    debug_assert!(L == 2 * M - 1);
    let grid = layer.piece_grid();
    let p = [ray.origin.x - origin[0], ray.origin.z - origin[1]];
    let d = [ray.dir.x, ray.dir.z];
    let y0r = ray.origin.y - v.fog_y;
    let dy = ray.dir.y;
    let t_split = if dy != 0.0 { -y0r / dy } else { f64::NAN };
    let expo = |t: f64| -> f64 {
        if v.lambda == 0.0 || t == t_split {
            0.0
        } else {
            -v.lambda * (y0r + dy * t).abs()
        }
    };
    // the ray in the piece grid's units (cell-local coordinate = pl − index + dl·t)
    let pl = [
        (p[0] - grid.min[0]) / grid.cell[0],
        (p[1] - grid.min[1]) / grid.cell[1],
    ];
    let dl = [d[0] / grid.cell[0], d[1] / grid.cell[1]];
    let periodic = layer.boundary == super::model::Boundary::Periodic;
    let (npx, npz) = (layer.fx.pieces.len(), layer.fz.pieces.len());
    let fx = Pieces::<M>::new(&layer.fx);
    let fz = Pieces::<M>::new(&layer.fz);
    let (cols, rows) = (layer.cols, layer.rows);
    let coefs = &layer.coefs[..];
    let mut qbuf = [0.0; MAX_LEN];
    // carried e^{e(t)}: valid at `carry_t` when `carry_n > 0`
    let mut carry_t = f64::NAN;
    let mut carry_e = 0.0;
    let mut carry_n = 0usize;
    let mut sum = 0.0;
    // contributors of the current cell: (coefficient index, piece index)
    let mut xs = [(0usize, 0usize); 2 * super::basis::MAX_ORDER];
    let mut zs = [(0usize, 0usize); 2 * super::basis::MAX_ORDER];
    for step in grid.traverse(p, d, t0, t1) {
        let (ta, tb) = (step.t_enter, step.t_exit);
        if !(tb > ta) {
            continue;
        }
        let cell = step.cell;
        let nx = gather(layer.fx.per_unit, npx, cols, periodic, cell[0], &mut xs);
        let nz = gather(layer.fz.per_unit, npz, rows, periodic, cell[1], &mut zs);
        let any = zs[..nz]
            .iter()
            .any(|&(i, _)| xs[..nx].iter().any(|&(j, _)| coefs[i * cols + j] != 0.0));
        if !any {
            // ρ^XZ ≡ 0 on this cell: every piece integrates to 0 (the carry is dropped)
            carry_n = 0;
            if t_split > ta && t_split < tb {
                visit(cell, ta, t_split, 0.0);
                visit(cell, t_split, tb, 0.0);
            } else {
                visit(cell, ta, tb, 0.0);
            }
            continue;
        }
        let (cxf, czf) = (pl[0] - cell[0] as f64, pl[1] - cell[1] as f64);
        let local = |t: f64| -> [f64; 2] { [cxf + dl[0] * t, czf + dl[1] * t] };
        let mut piece = |sa: f64, sb: f64, reset: bool| {
            if reset {
                carry_n = 0;
            }
            let val = if sb.is_infinite() {
                carry_n = 0;
                infinite_piece(layer, cell, local(sa), v, y0r + dy * sa, dy, &mut qbuf)
            } else {
                let len = sb - sa;
                let a0 = local(sa);
                let (ux, uz) = (dl[0] * len, dl[1] * len);
                // ρ^XZ on the piece: Σ_i Z_i(σ)·Σ_j C_ij X_j(σ)
                let mut xc = [[0.0; M]; 2 * super::basis::MAX_ORDER];
                for r in 0..nx {
                    xc[r] = compose(&fx.p[xs[r].1], a0[0], ux);
                }
                let mut q = [0.0; L];
                for &(i, pz) in &zs[..nz] {
                    let base = i * cols;
                    let mut row = [0.0; M];
                    let mut nonzero = false;
                    for r in 0..nx {
                        let c = coefs[base + xs[r].0];
                        if c != 0.0 {
                            nonzero = true;
                            for b in 0..M {
                                row[b] += c * xc[r][b];
                            }
                        }
                    }
                    if !nonzero {
                        continue;
                    }
                    let zc = compose(&fz.p[pz], a0[1], uz);
                    for a in 0..M {
                        for b in 0..M {
                            q[a + b] += zc[a] * row[b];
                        }
                    }
                }
                // slope of the exponent on this side of fog_y, times the length
                let mid = y0r + dy * (0.5 * (sa + sb));
                let c = if v.lambda == 0.0 || dy == 0.0 {
                    0.0
                } else if mid >= 0.0 {
                    -v.lambda * dy * len
                } else {
                    v.lambda * dy * len
                };
                if c.abs() <= 1.0 {
                    let ea = if carry_n > 0 && carry_n < REANCHOR && carry_t == sa {
                        carry_e
                    } else {
                        carry_n = 0;
                        libm::exp(expo(sa))
                    };
                    let (s, ec) = series_exp(&q, c);
                    let next = ea * ec;
                    if next >= 1e-280 {
                        carry_e = next;
                        carry_t = sb;
                        carry_n += 1;
                    } else {
                        carry_n = 0;
                    }
                    len * ea * s
                } else {
                    carry_n = 0;
                    qbuf[..L].copy_from_slice(&q);
                    piece_integral(&qbuf[..L], len, expo(sa), expo(sb))
                }
            };
            visit(cell, sa, sb, val);
            sum += val;
        };
        if t_split > ta && t_split < tb {
            piece(ta, t_split, false);
            piece(t_split, tb, true);
        } else {
            piece(ta, tb, false);
        }
    }
    sum
}
