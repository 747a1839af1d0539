//! A decomposed map (thesis 4.4–4.5): its layers ([`Subband`], of a [`Kind`]) and the
//! [`Pyramid`] holding them, with reconstruction (synthesis, eq. 4.29) and evaluation of the
//! spline the pyramid represents.

use super::grid2::{self, Coeffs};
use super::headroom::{headroom_shift, nan_max_abs};
use super::line::Span;
use super::scalar::Scalar;
use super::transform::{Extension, Transform};
use crate::bspline::{AxisFunction, BSpline};
use crate::error::{Error, Result};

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
    pub(super) fn from_coeffs(level: usize, kind: Kind, c: Coeffs<T>, dims: usize) -> Self {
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
