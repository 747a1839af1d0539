//! The fog's pyramid layers (eq. 8.12–8.13) from the wavelet decomposition of the fogmap
//! ([`crate::wavelet::decompose_2d`], alternating ordering).
//!
//! Mapping (a contract): a wavelet layer of level `j` (0 coarsest) of an `L`-level pyramid has
//! axis 0 = world z and axis 1 = world x, cell size `h_j = h·2^{L−j}`; its kind names the
//! axis-1 (x) function first, so `phi_psi` is φ along x times ψ along z; its offsets
//! `[o0, o1]` become the fog layer's `off = [o1, o0]` (x, z). The approximation is level 0, as
//! are the coarsest details (`detail_0_*`), which eq. 8.19 never culls.

use super::basis::AxisPieces;
use super::model::{FogModel, Layer, LayerExtension};
use crate::bspline::BSpline;
use crate::error::Result;
use crate::wavelet::{self, AxisFunction, Kind, Transform};

/// Replaces `fog.layers` by the `levels`-step decomposition of the fogmap (`fog.spline`'s
/// coefficients), zero mode with `fog.margin` extra translations per side; `levels = 0`
/// restores the single spline layer. Returns the zero mode's
/// truncation residual `r` (see [`crate::wavelet::Pyramid::residual`]).
///
/// # Errors
/// Those of the wavelet transform's construction and 2D decomposition (e.g. a grid too small
/// for `levels`) and of [`AxisPieces::phi`] / [`AxisPieces::psi`].
pub fn decompose(fog: &mut FogModel, levels: usize) -> Result<Option<f64>> {
    if levels == 0 {
        fog.layers = vec![fog.spline.clone()];
        fog.levels = 0;
        return Ok(None);
    }
    let s = &fog.spline;
    let boundary = match fog.boundary {
        LayerExtension::Zero => wavelet::Extension::Zero,
        LayerExtension::Periodic => wavelet::Extension::Periodic,
    };
    let t = transform(fog, levels, boundary)?;
    let pyr = wavelet::decompose_2d(&t, &s.coefs, [s.rows, s.cols])?;
    let phi = AxisPieces::phi(fog.order)?;
    let psi = AxisPieces::psi(fog.order)?;
    let factor = |f: AxisFunction| {
        if f == AxisFunction::Phi {
            phi.clone()
        } else {
            psi.clone()
        }
    };
    let mut layers = Vec::new();
    for l in pyr.layers() {
        let funcs = l.kind.funcs(); // [axis 0 (z), axis 1 (x)]
        let h = fog.cell_size * libm::ldexp(1.0, (levels - l.level) as i32);
        layers.push(Layer {
            name: if l.kind == Kind::PhiPhi {
                "approx".into()
            } else {
                l.file_stem()
            },
            level: l.level,
            h,
            rows: l.shape[0],
            cols: l.shape[1],
            coefs: l.data.clone(),
            off: [l.offset[1], l.offset[0]],
            fx: factor(funcs[1]),
            fz: factor(funcs[0]),
            boundary: fog.boundary,
        });
    }
    fog.layers = layers;
    fog.levels = levels;
    Ok(pyr.residual)
}

/// The transform of a fog's decomposition: its basis, `levels`, its boundary and (zero mode)
/// its margin.
fn transform(fog: &FogModel, levels: usize, boundary: wavelet::Extension) -> Result<Transform> {
    let t = Transform::new(BSpline::new(fog.order)?, levels, boundary);
    Ok(match boundary {
        wavelet::Extension::Zero => t.with_margin(fog.margin),
        wavelet::Extension::Periodic => t,
    })
}

/// The deconstructed pyramid (eq. 9.6–9.10, [`crate::wavelet::Pyramid::deconstruct`]) of the
/// fogmap over `levels` levels (zero mode: margin `fog.margin`), as φφ fog layers:
/// `(P_det, P_app)`, each `levels + 1` layers, level 0 first (cell size `h·2^{levels−j}`).
///
/// # Errors
/// As [`decompose`].
pub fn deconstructed(fog: &FogModel, levels: usize) -> Result<(Vec<Layer>, Vec<Layer>)> {
    let s = &fog.spline;
    let boundary = match fog.boundary {
        LayerExtension::Zero => wavelet::Extension::Zero,
        LayerExtension::Periodic => wavelet::Extension::Periodic,
    };
    let t = transform(fog, levels, boundary)?;
    let pyr = wavelet::decompose_2d(&t, &s.coefs, [s.rows, s.cols])?;
    let d = pyr.deconstruct();
    let phi = AxisPieces::phi(fog.order)?;
    let conv = |v: &[wavelet::Subband<f64>], what: &str| -> Vec<Layer> {
        v.iter()
            .map(|l| Layer {
                name: format!("{what}_{}", l.level),
                level: l.level,
                h: fog.cell_size * libm::ldexp(1.0, (levels - l.level) as i32),
                rows: l.shape[0],
                cols: l.shape[1],
                coefs: l.data.clone(),
                off: [l.offset[1], l.offset[0]],
                fx: phi.clone(),
                fz: phi.clone(),
                boundary: fog.boundary,
            })
            .collect()
    };
    Ok((conv(&d.p_det, "p_det"), conv(&d.p_app, "p_app")))
}
