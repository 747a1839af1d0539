//! Deconstruction (thesis 9.1.2, eq. 9.6–9.10): every detail layer rewritten as φφ
//! coefficients of the next finer level, giving the pyramids `P_det` and `P_app` of 9.1.2.4.
//!
//! - 1D (eq. 9.6, read through the two-scale relation 4.7/9.3): a level-`j` ψ layer becomes the
//!   level-`(j+1)` φ coefficients `d_{j+1,n} = Σ_l d_{j,l} q_{n−2l}`. (The thesis indexes
//!   `d_{j, n/2 − k}`, which is not an integer for odd `n`; see `notes/errata.md`.)
//! - 2D (eq. 9.7–9.9): along each axis `p` for a φ factor and `q` for a ψ factor:
//!   `phi_psi` (φ along axis 1, ψ along axis 0) uses `p` along axis 1 and `q` along axis 0, etc.
//! - `P_det` (eq. 9.10): level 0 is the approximation; level `j + 1` is the sum of the three
//!   converted level-`j` detail layers. All layers are φφ (1D: φ) layers with the element
//!   convention of [`crate::wavelet`].
//! - `P_app`: level 0 the approximation; level `j + 1` = the level-`j` layer refined by the
//!   two-scale relation (eq. 4.17) plus `P_det_{j+1}`; so `P_app_L` is the reconstruction.
//!
//! Summing `P_det` (each layer refined to level `L`) reproduces the reconstruction to
//! rounding (tested), i.e. the map itself in periodic mode and the map up to `r` in zero mode.
//! In zero mode every layer keeps its full support (offsets in the layers).

use super::grid2::{self, Coeffs};
use super::line::Span;
use super::{AxisFunction, Extension, Kind, Pyramid, Scalar, Subband};

/// `P_det` and `P_app`, each `L + 1` layers, level 0 first.
#[derive(Clone, Debug, PartialEq)]
pub struct Deconstruction<T> {
    pub p_det: Vec<Subband<T>>,
    pub p_app: Vec<Subband<T>>,
}

/// `out_l = Σ_k taps_{l−2k} g_k` along `axis` (periodic: indices modulo `2n`; zero: the full
/// support `[2·lo, 2·(hi − 1) + len(taps))`).
pub fn upsample<T: Scalar>(g: &Coeffs<T>, axis: usize, taps: &[f64], periodic: bool) -> Coeffs<T> {
    let s = g.spans[axis];
    let os = if periodic {
        Span::new(0, 2 * s.len)
    } else if s.len == 0 {
        Span::new(2 * s.lo, 0)
    } else {
        Span::new(2 * s.lo, 2 * (s.len - 1) + taps.len())
    };
    let mut spans = g.spans;
    spans[axis] = os;
    let mut out = Coeffs::zeros(spans);
    let (rows, cols) = (g.rows(), g.cols());
    let oc = out.cols();
    let tt: Vec<T> = taps.iter().map(|&v| T::from_f64(v)).collect();
    for i in 0..rows {
        for k in 0..cols {
            let v = g.data[i * cols + k];
            let idx = if axis == 0 { i } else { k };
            for (t, &tv) in tt.iter().enumerate() {
                let mut l = 2 * idx + t;
                if periodic {
                    l %= os.len;
                }
                let (oi, ok) = if axis == 0 { (l, k) } else { (i, l) };
                out.data[oi * oc + ok] += tv * v;
            }
        }
    }
    out
}

fn add<T: Scalar>(a: Coeffs<T>, b: &Coeffs<T>) -> Coeffs<T> {
    let spans = [
        grid2::union(a.spans[0], b.spans[0]),
        grid2::union(a.spans[1], b.spans[1]),
    ];
    let mut out = a.embed(spans);
    let bb = b.embed(spans);
    for (o, v) in out.data.iter_mut().zip(&bb.data) {
        *o += *v;
    }
    out
}

fn layer_coeffs<T: Scalar>(l: &Subband<T>) -> Coeffs<T> {
    let spans = if l.shape.len() == 1 {
        [Span::new(0, 1), Span::new(l.offset[0], l.shape[0])]
    } else {
        [
            Span::new(l.offset[0], l.shape[0]),
            Span::new(l.offset[1], l.shape[1]),
        ]
    };
    Coeffs {
        spans,
        data: l.data.clone(),
    }
}

fn to_layer<T: Scalar>(c: Coeffs<T>, level: usize, dims: usize) -> Subband<T> {
    let kind = if dims == 1 { Kind::Phi } else { Kind::PhiPhi };
    Subband::from_coeffs(level, kind, c, dims)
}

/// Refines a φ(φ) layer one level by the two-scale relation along every axis.
pub fn refine<T: Scalar>(c: &Coeffs<T>, p: &[f64], dims: usize, periodic: bool) -> Coeffs<T> {
    let r = upsample(c, 1, p, periodic);
    if dims == 1 {
        r
    } else {
        upsample(&r, 0, p, periodic)
    }
}

impl<T: Scalar> Pyramid<T> {
    /// `P_det` and `P_app` of this pyramid (eq. 9.6–9.10).
    pub fn deconstruct(&self) -> Deconstruction<T> {
        let t = &self.transform;
        let periodic = t.boundary == Extension::Periodic;
        let (p, q) = (t.basis.p(), t.basis.q());
        let dims = self.dims();
        let approx = layer_coeffs(&self.approx);
        let mut det = vec![approx.clone()];
        for j in 0..t.levels {
            let mut sum: Option<Coeffs<T>> = None;
            for layer in self.details.iter().filter(|l| l.level == j) {
                let funcs = layer.kind.funcs();
                let mut c = layer_coeffs(layer);
                // axis 1 (the only axis in 1D: funcs[0] there), then axis 0
                let f1 = if dims == 1 { funcs[0] } else { funcs[1] };
                c = upsample(&c, 1, if f1 == AxisFunction::Phi { p } else { q }, periodic);
                if dims == 2 {
                    c = upsample(
                        &c,
                        0,
                        if funcs[0] == AxisFunction::Phi { p } else { q },
                        periodic,
                    );
                }
                sum = Some(match sum {
                    None => c,
                    Some(s) => add(s, &c),
                });
            }
            det.push(sum.expect("every level has detail layers"));
        }
        let mut app = vec![approx];
        for j in 0..t.levels {
            let refined = refine(&app[j], p, dims, periodic);
            app.push(add(refined, &det[j + 1]));
        }
        Deconstruction {
            p_det: det
                .into_iter()
                .enumerate()
                .map(|(j, c)| to_layer(c, j, dims))
                .collect(),
            p_app: app
                .into_iter()
                .enumerate()
                .map(|(j, c)| to_layer(c, j, dims))
                .collect(),
        }
    }
}

impl<T: Scalar> Deconstruction<T> {
    /// Σ_j P_det_j, each refined to the finest level (eq. 4.17 applied `L − j` times):
    /// the reconstruction, with its spans.
    pub fn sum_det(&self, p: &[f64], periodic: bool) -> Coeffs<T> {
        let dims = self.p_det[0].shape.len();
        let levels = self.p_det.len() - 1;
        let mut total: Option<Coeffs<T>> = None;
        for layer in &self.p_det {
            let mut c = layer_coeffs(layer);
            for _ in layer.level..levels {
                c = refine(&c, p, dims, periodic);
            }
            total = Some(match total {
                None => c,
                Some(s) => add(s, &c),
            });
        }
        total.expect("at least the approximation")
    }
}
