//! Dense coefficient arrays placed on translation spans, and the per-axis Mallat passes over
//! them (parallel over rows, or over fixed strips of columns: each lane's arithmetic does not
//! depend on how lanes are batched, so results are bit-identical for any thread count).

use super::line::{self, Span};
use super::scalar::Scalar;
use super::Method;
use crate::bspline::BSpline;
use rayon::prelude::*;

/// A row-major array whose element `[i][k]` is the coefficient of translations
/// `(spans[0].lo + i, spans[1].lo + k)`; 1D arrays use `spans[0] = Span(0, 1)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Coeffs<T> {
    pub spans: [Span; 2],
    pub data: Vec<T>,
}

impl<T: Scalar> Coeffs<T> {
    pub fn zeros(spans: [Span; 2]) -> Self {
        Coeffs {
            spans,
            data: vec![T::zero(); spans[0].len * spans[1].len],
        }
    }

    pub fn rows(&self) -> usize {
        self.spans[0].len
    }

    pub fn cols(&self) -> usize {
        self.spans[1].len
    }

    /// Copies into a (larger or equal) span, zero elsewhere; parts outside `to` are dropped.
    pub fn embed(&self, to: [Span; 2]) -> Coeffs<T> {
        if to == self.spans {
            return self.clone();
        }
        let mut out = Coeffs::zeros(to);
        for i in 0..self.rows() {
            let ti = self.spans[0].lo + i as i64 - to[0].lo;
            if ti < 0 || ti as usize >= to[0].len {
                continue;
            }
            for k in 0..self.cols() {
                let tk = self.spans[1].lo + k as i64 - to[1].lo;
                if tk < 0 || tk as usize >= to[1].len {
                    continue;
                }
                out.data[ti as usize * to[1].len + tk as usize] = self.data[i * self.cols() + k];
            }
        }
        out
    }
}

/// The smallest span containing both.
pub fn union(a: Span, b: Span) -> Span {
    if a.len == 0 {
        return b;
    }
    if b.len == 0 {
        return a;
    }
    let lo = a.lo.min(b.lo);
    Span::new(lo, (a.hi().max(b.hi()) - lo) as usize)
}

/// Boundary handling of one pass.
#[derive(Clone, Copy, Debug)]
pub enum PassMode {
    Periodic(Method),
    Zero,
}

const STRIP: usize = 64;

fn analyze_line<T: Scalar>(
    x: &[T],
    xs: Span,
    w: usize,
    b: &BSpline,
    mode: PassMode,
    cs: Span,
    ds: Span,
    c: &mut [T],
    d: &mut [T],
    scratch: &mut Vec<T>,
) {
    match mode {
        PassMode::Periodic(Method::Fir) => {
            line::analyze_periodic_fir(x, xs.len, w, b.analysis(), c, d)
        }
        PassMode::Periodic(Method::Recursive) => {
            line::analyze_periodic_rec(x, xs.len, w, b.recursive(), c, d, scratch)
        }
        PassMode::Zero => line::analyze_zero(x, xs, w, b.analysis(), cs, c, ds, d),
    }
}

/// One analysis pass along `axis`: returns the φ part on `cs` and the ψ part on `ds` (in
/// periodic mode both are `Span(0, n/2)`).
pub fn analyze_axis<T: Scalar>(
    g: &Coeffs<T>,
    axis: usize,
    b: &BSpline,
    mode: PassMode,
    cs: Span,
    ds: Span,
) -> (Coeffs<T>, Coeffs<T>) {
    let mut cspans = g.spans;
    let mut dspans = g.spans;
    cspans[axis] = cs;
    dspans[axis] = ds;
    let mut c = Coeffs::zeros(cspans);
    let mut d = Coeffs::zeros(dspans);
    if axis == 1 {
        let (n1, c1, d1) = (g.cols(), cs.len, ds.len);
        c.data
            .par_chunks_mut(c1.max(1))
            .zip(d.data.par_chunks_mut(d1.max(1)))
            .zip(g.data.par_chunks(n1.max(1)))
            .for_each_init(Vec::new, |scratch, ((cr, dr), xr)| {
                analyze_line(xr, g.spans[1], 1, b, mode, cs, ds, cr, dr, scratch)
            });
    } else {
        let w = g.cols();
        let n0 = g.rows();
        let strips: Vec<(usize, usize)> = (0..w)
            .step_by(STRIP)
            .map(|s| (s, STRIP.min(w - s)))
            .collect();
        let results: Vec<(Vec<T>, Vec<T>)> = strips
            .par_iter()
            .map_init(Vec::new, |scratch, &(s, ws)| {
                let mut x = Vec::with_capacity(n0 * ws);
                for i in 0..n0 {
                    x.extend_from_slice(&g.data[i * w + s..i * w + s + ws]);
                }
                let mut cb = vec![T::zero(); cs.len * ws];
                let mut db = vec![T::zero(); ds.len * ws];
                analyze_line(
                    &x, g.spans[0], ws, b, mode, cs, ds, &mut cb, &mut db, scratch,
                );
                (cb, db)
            })
            .collect();
        scatter_strips(&mut c.data, w, &strips, results.iter().map(|r| &r.0));
        scatter_strips(&mut d.data, w, &strips, results.iter().map(|r| &r.1));
    }
    (c, d)
}

fn scatter_strips<'a, T: Scalar>(
    out: &mut [T],
    w: usize,
    strips: &[(usize, usize)],
    parts: impl Iterator<Item = &'a Vec<T>>,
) {
    let parts: Vec<&Vec<T>> = parts.collect();
    out.par_chunks_mut(w.max(1))
        .enumerate()
        .for_each(|(i, row)| {
            for (&(s, ws), part) in strips.iter().zip(&parts) {
                row[s..s + ws].copy_from_slice(&part[i * ws..(i + 1) * ws]);
            }
        });
}

/// One synthesis pass along `axis`: `c` (φ) and `d` (ψ) must share the span of the other axis.
/// Periodic: output `Span(0, 2n)`; zero: the full support ([`line::synthesis_span`]).
pub fn synthesize_axis<T: Scalar>(
    c: &Coeffs<T>,
    d: &Coeffs<T>,
    axis: usize,
    b: &BSpline,
    periodic: bool,
) -> Coeffs<T> {
    let other = 1 - axis;
    debug_assert_eq!(c.spans[other], d.spans[other]);
    let (cs, ds) = (c.spans[axis], d.spans[axis]);
    let os = if periodic {
        Span::new(0, 2 * cs.len)
    } else {
        line::synthesis_span(cs, ds, b.order())
    };
    let mut spans = c.spans;
    spans[axis] = os;
    let mut out = Coeffs::zeros(spans);
    let (p, q) = (b.p(), b.q());
    let run = |cx: &[T], dx: &[T], w: usize, o: &mut [T]| {
        if periodic {
            line::synthesize_periodic(cx, dx, cs.len, w, p, q, o)
        } else {
            line::synthesize_zero(cx, cs, dx, ds, w, p, q, os, o)
        }
    };
    if axis == 1 {
        out.data
            .par_chunks_mut(os.len.max(1))
            .zip(c.data.par_chunks(cs.len.max(1)))
            .zip(d.data.par_chunks(ds.len.max(1)))
            .for_each(|((o, cr), dr)| run(cr, dr, 1, o));
    } else {
        let w = c.cols();
        let strips: Vec<(usize, usize)> = (0..w)
            .step_by(STRIP)
            .map(|s| (s, STRIP.min(w - s)))
            .collect();
        let gather = |g: &Coeffs<T>, s: usize, ws: usize| -> Vec<T> {
            let mut x = Vec::with_capacity(g.rows() * ws);
            for i in 0..g.rows() {
                x.extend_from_slice(&g.data[i * w + s..i * w + s + ws]);
            }
            x
        };
        let results: Vec<Vec<T>> = strips
            .par_iter()
            .map(|&(s, ws)| {
                let cx = gather(c, s, ws);
                let dx = gather(d, s, ws);
                let mut o = vec![T::zero(); os.len * ws];
                run(&cx, &dx, ws, &mut o);
                o
            })
            .collect();
        scatter_strips(&mut out.data, w, &strips, results.iter());
    }
    out
}
