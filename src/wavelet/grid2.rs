//! Dense coefficient arrays placed on translation spans, and the per-axis Mallat passes over
//! them. Axis 1 (within rows): rows in parallel, one signal each. Axis 0 (down the columns):
//! the whole row width as lanes, the kernels splitting output rows (FIR parts) or the two
//! outputs (recursions) over rayon. Each lane's arithmetic never depends on the split, so
//! results are bit-identical for any thread count.

use super::line::{self, Span};
use super::scalar::Scalar;
use crate::bspline::BSpline;
use rayon::prelude::*;

/// Which periodic implementation to run (both exact to rounding; they agree to the round-trip
/// bound, tested).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Filtering {
    /// Polyphase FIR + cascade of first-order recursions on the Euler–Frobenius roots.
    #[default]
    Recursive,
    /// The truncated analysis filters `a_k`, `b_k` (eq. 4.31), folded modulo the period.
    Fir,
}

/// A row-major array whose element `[i][k]` is the coefficient of translations
/// `(spans[0].lo + i, spans[1].lo + k)`; 1D arrays use `spans[0] = Span(0, 1)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Coeffs<T> {
    pub spans: [Span; 2],
    pub data: Vec<T>,
}

/// A borrowed [`Coeffs`].
#[derive(Clone, Copy, Debug)]
pub struct View<'a, T> {
    pub spans: [Span; 2],
    pub data: &'a [T],
}

impl<'a, T: Scalar> View<'a, T> {
    pub fn rows(&self) -> usize {
        self.spans[0].len
    }
    pub fn cols(&self) -> usize {
        self.spans[1].len
    }
    /// Copies into another span, zero elsewhere; parts outside `to` are dropped.
    pub fn embed(&self, to: [Span; 2]) -> Coeffs<T> {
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

impl<T: Scalar> Coeffs<T> {
    pub fn zeros(spans: [Span; 2]) -> Self {
        Coeffs {
            spans,
            data: vec![T::zero(); spans[0].len * spans[1].len],
        }
    }

    pub fn view(&self) -> View<'_, T> {
        View {
            spans: self.spans,
            data: &self.data,
        }
    }

    pub fn rows(&self) -> usize {
        self.spans[0].len
    }

    pub fn cols(&self) -> usize {
        self.spans[1].len
    }

    /// Copies into another span, zero elsewhere; parts outside `to` are dropped.
    pub fn embed(&self, to: [Span; 2]) -> Coeffs<T> {
        if to == self.spans {
            return self.clone();
        }
        self.view().embed(to)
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

/// Arrays smaller than this are processed on the calling thread (rayon's wake-ups cost more
/// than they save).
pub const PAR_ELEMENTS: usize = 1 << 16;

/// Boundary handling of one pass.
#[derive(Clone, Copy, Debug)]
pub enum PassMode {
    Periodic(Filtering),
    Zero,
}

#[allow(clippy::too_many_arguments)]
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
) {
    match mode {
        PassMode::Periodic(Filtering::Fir) => {
            line::analyze_periodic_fir(x, xs.len, w, b.analysis(), c, d)
        }
        PassMode::Periodic(Filtering::Recursive) => {
            line::analyze_periodic_rec(x, xs.len, w, b.recursive(), c, d)
        }
        PassMode::Zero => line::analyze_zero(x, xs, w, b.analysis(), cs, c, ds, d),
    }
}

/// One analysis pass along `axis`: returns the φ part on `cs` and the ψ part on `ds` (in
/// periodic mode both are `Span(0, n/2)`).
pub fn analyze_axis<T: Scalar>(
    g: View<'_, T>,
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
    if g.rows() == 0 || g.cols() == 0 {
        return (c, d);
    }
    if axis == 1 {
        let (n1, c1, d1) = (g.cols(), cs.len, ds.len);
        if g.data.len() >= PAR_ELEMENTS {
            c.data
                .par_chunks_mut(c1.max(1))
                .zip(d.data.par_chunks_mut(d1.max(1)))
                .zip(g.data.par_chunks(n1))
                .for_each(|((cr, dr), xr)| {
                    analyze_line(xr, g.spans[1], 1, b, mode, cs, ds, cr, dr)
                });
        } else {
            c.data
                .chunks_mut(c1.max(1))
                .zip(d.data.chunks_mut(d1.max(1)))
                .zip(g.data.chunks(n1))
                .for_each(|((cr, dr), xr)| {
                    analyze_line(xr, g.spans[1], 1, b, mode, cs, ds, cr, dr)
                });
        }
    } else {
        analyze_line(
            g.data,
            g.spans[0],
            g.cols(),
            b,
            mode,
            cs,
            ds,
            &mut c.data,
            &mut d.data,
        );
    }
    (c, d)
}

/// One synthesis pass along `axis`: `c` (φ) and `d` (ψ) must share the span of the other axis.
/// Periodic: output `Span(0, 2n)`; zero: the full support ([`line::synthesis_span`]).
pub fn synthesize_axis<T: Scalar>(
    c: View<'_, T>,
    d: View<'_, T>,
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
    if out.data.is_empty() {
        return out;
    }
    let (p, q) = (b.p(), b.q());
    let run = |cx: &[T], dx: &[T], w: usize, o: &mut [T]| {
        if periodic {
            line::synthesize_periodic(cx, dx, cs.len, w, p, q, o)
        } else {
            line::synthesize_zero(cx, cs, dx, ds, w, p, q, os, o)
        }
    };
    if axis == 1 {
        let empty: [T; 0] = [];
        let one = |(i, o): (usize, &mut [T])| {
            let cr = if cs.len > 0 {
                &c.data[i * cs.len..(i + 1) * cs.len]
            } else {
                &empty[..]
            };
            let dr = if ds.len > 0 {
                &d.data[i * ds.len..(i + 1) * ds.len]
            } else {
                &empty[..]
            };
            run(cr, dr, 1, o)
        };
        if out.data.len() >= PAR_ELEMENTS {
            out.data.par_chunks_mut(os.len).enumerate().for_each(one);
        } else {
            out.data.chunks_mut(os.len).enumerate().for_each(one);
        }
    } else {
        run(c.data, d.data, c.cols(), &mut out.data);
    }
    out
}
