//! The fog model of thesis 8.2: ρ(x) = ρ^XZ(x, z) · ρ^Y(y) (eq. 8.7), with
//! ρ^Y = γ^{|fog_y − y|} (eq. 8.8), γ ∈ (0, 1] (γ = 1: no vertical falloff, handled exactly),
//! and ρ^XZ a sum of 2D layers Σ C·f_x·f_z (eq. 8.12–8.13; the fogmap's own spline
//! S = Σ C·φφ is the one-layer case).
//!
//! Coordinates (a contract): the fog lives in world x (horizontal, columns) and
//! z (horizontal, rows); coefficient `C[i][j]` of a layer of cell size `h_l` whose index offsets
//! are `(off_x, off_z)` multiplies `f_x((x − x0)/h_l − j − off_x) · f_z((z − z0)/h_l − i − off_z)`.
//! Axis 0 of every coefficient array is world z, axis 1 world x. All computations are done in
//! fog-local coordinates (world minus `origin`).

use super::basis::AxisPieces;
use crate::error::{Error, Result};

/// How a layer's coefficient grid extends beyond its stored coefficients (the fog's
/// counterpart of [`crate::wavelet::Extension`]; the scene key `fog.boundary`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LayerExtension {
    /// No density outside the coefficients' supports.
    Zero,
    /// The fog is one period `[x0, x0 + n_x·h) × [z0, z0 + n_z·h)` of the periodic spline and
    /// zero outside that box.
    Periodic,
}

/// One layer of ρ^XZ: a grid of coefficients times a tensor-product basis function.
#[derive(Clone, Debug)]
pub struct Layer {
    /// Human-readable name (`approx`, `detail_0_phi_psi`, `spline`, ...).
    pub name: String,
    /// Pyramid level (0 coarsest); used by culling (eq. 8.19).
    pub level: usize,
    /// World cell size of this level.
    pub h: f64,
    /// Coefficient rows (world z) and columns (world x).
    pub rows: usize,
    pub cols: usize,
    /// Row-major coefficients `C[i][j]` (`i` along z, `j` along x).
    pub coefs: Vec<f64>,
    /// Index offsets along x and z, in level cells (zero mode).
    pub off: [i64; 2],
    /// The 1D factor along x (the first factor of φψ & co.) and along z, as polynomial pieces.
    pub fx: AxisPieces,
    pub fz: AxisPieces,
    pub boundary: LayerExtension,
}

impl Layer {
    /// The grid of polynomial pieces of this layer in fog-local world coordinates (axis 0 = x,
    /// axis 1 = z): in zero mode the union of the supports, in periodic mode the period box.
    pub fn piece_grid(&self) -> crate::grid::dda2::CellGrid2 {
        let (px, pz) = (self.fx.per_unit, self.fz.per_unit);
        match self.boundary {
            LayerExtension::Periodic => crate::grid::dda2::CellGrid2 {
                min: [0.0, 0.0],
                cell: [self.h / px as f64, self.h / pz as f64],
                dims: [self.cols * px, self.rows * pz],
            },
            LayerExtension::Zero => crate::grid::dda2::CellGrid2 {
                min: [self.off[0] as f64 * self.h, self.off[1] as f64 * self.h],
                cell: [self.h / px as f64, self.h / pz as f64],
                dims: [
                    (self.cols - 1) * px + self.fx.pieces.len(),
                    (self.rows - 1) * pz + self.fz.pieces.len(),
                ],
            },
        }
    }

    /// The (coefficient index, piece index) pairs of the basis functions along one axis that are
    /// non-zero on piece cell `cell` (index in [`Layer::piece_grid`]); `n` coefficients,
    /// factor `f`. Calls `visit(coef_index, piece_index)`.
    #[inline]
    pub(crate) fn contributors(
        &self,
        f: &AxisPieces,
        n: usize,
        cell: usize,
        mut visit: impl FnMut(usize, usize),
    ) {
        let pu = f.per_unit;
        let np = f.pieces.len();
        let mut p = cell % pu;
        while p < np {
            // piece p of coefficient j covers piece cell j·pu + p
            if cell >= p {
                let j = (cell - p) / pu;
                match self.boundary {
                    LayerExtension::Zero => {
                        if j < n {
                            visit(j, p);
                        }
                    }
                    LayerExtension::Periodic => visit(j % n, p),
                }
            } else if self.boundary == LayerExtension::Periodic {
                // j negative: wrap
                let back = (p - cell).div_ceil(pu);
                let j = (n - back % n) % n;
                visit(j, p);
            }
            p += pu;
        }
    }

    /// ρ^XZ of this layer on piece cell `(cx, cz)` along the segment from local position
    /// `(ax0, az0)` to `(ax1, az1)` (coordinates within the cell, nominally in [0, 1]), as a
    /// polynomial in the segment parameter σ ∈ [0, 1]; returns its length (degree + 1).
    pub fn segment_poly(
        &self,
        cell: [usize; 2],
        a0: [f64; 2],
        a1: [f64; 2],
        out: &mut [f64; crate::num::expint::MAX_LEN],
    ) -> usize {
        use crate::num::poly::compose_affine;
        const M: usize = super::basis::MAX_ORDER;
        let dx = self.fx.pieces[0].len();
        let dz = self.fz.pieces[0].len();
        let len = dx + dz - 1;
        for o in out.iter_mut().take(len) {
            *o = 0.0;
        }
        // (coefficient column, x piece) pairs of this cell: at most 2·MAX_ORDER
        let mut xj = [(0usize, 0usize); 2 * M];
        let mut nx = 0;
        self.contributors(&self.fx, self.cols, cell[0], |j, p| {
            xj[nx] = (j, p);
            nx += 1;
        });
        if nx == 0 {
            return len;
        }
        let mut zp = [0.0; M];
        let mut xp = [0.0; M];
        self.contributors(&self.fz, self.rows, cell[1], |i, p| {
            // row polynomial Σ_r C[i][j_r] X_r(σ)
            let mut row = [0.0; M];
            let base = i * self.cols;
            let mut any = false;
            for &(j, px) in &xj[..nx] {
                let c = self.coefs[base + j];
                if c != 0.0 {
                    compose_affine(&self.fx.pieces[px], a0[0], a1[0] - a0[0], &mut xp[..dx]);
                    for k in 0..dx {
                        row[k] += c * xp[k];
                    }
                    any = true;
                }
            }
            if !any {
                return;
            }
            compose_affine(&self.fz.pieces[p], a0[1], a1[1] - a0[1], &mut zp[..dz]);
            for a in 0..dz {
                if zp[a] == 0.0 {
                    continue;
                }
                for b in 0..dx {
                    out[a + b] += zp[a] * row[b];
                }
            }
        });
        len
    }

    /// ρ^XZ of this layer at fog-local world position `(x, z)` (half-open knot intervals).
    pub fn eval(&self, x: f64, z: f64) -> f64 {
        let g = self.piece_grid();
        let ux = (x - g.min[0]) / g.cell[0];
        let uz = (z - g.min[1]) / g.cell[1];
        let (fx, fz) = (ux.floor(), uz.floor());
        if !(fx >= 0.0 && fz >= 0.0 && fx < g.dims[0] as f64 && fz < g.dims[1] as f64) {
            return 0.0;
        }
        let (cx, cz) = (fx as usize, fz as usize);
        let (ax, az) = (ux - fx, uz - fz);
        let mut sum = 0.0;
        let mut xv = [(0usize, 0.0f64); 2 * super::basis::MAX_ORDER];
        let mut n = 0;
        self.contributors(&self.fx, self.cols, cx, |j, p| {
            xv[n] = (j, crate::num::poly::horner(&self.fx.pieces[p], ax));
            n += 1;
        });
        self.contributors(&self.fz, self.rows, cz, |i, p| {
            let vz = crate::num::poly::horner(&self.fz.pieces[p], az);
            for &(j, vx) in &xv[..n] {
                sum += self.coefs[i * self.cols + j] * vx * vz;
            }
        });
        sum
    }
}

/// The vertical factor ρ^Y = γ^{|fog_y − y|} = e^{−λ|fog_y − y|}, λ = −ln γ ≥ 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Vertical {
    pub gamma: f64,
    /// λ = −ln γ (0 for γ = 1).
    pub lambda: f64,
    pub fog_y: f64,
}

impl Vertical {
    /// Validates γ ∈ (0, 1] and a finite `fog_y`.
    ///
    /// # Errors
    /// [`Error::Parameter`] (`fog.gamma`, `fog.fog_y`) when either is out of range.
    pub fn new(gamma: f64, fog_y: f64) -> Result<Vertical> {
        if !(gamma > 0.0 && gamma <= 1.0) {
            return Err(Error::param("fog.gamma", "a number in (0, 1]", gamma));
        }
        if !fog_y.is_finite() {
            return Err(Error::param("fog.fog_y", "a finite number", fog_y));
        }
        Ok(Vertical {
            gamma,
            lambda: -libm::log(gamma),
            fog_y,
        })
    }

    /// ρ^Y at altitude `y`.
    #[inline]
    pub fn eval(&self, y: f64) -> f64 {
        if self.lambda == 0.0 {
            1.0
        } else {
            libm::exp(-self.lambda * (y - self.fog_y).abs())
        }
    }

    /// ρ^Y along the ray `y(t) = y0 + dy·t` ([`VerticalAlong`]).
    #[inline]
    pub fn along(&self, y0: f64, dy: f64) -> VerticalAlong {
        let y0r = y0 - self.fog_y;
        VerticalAlong {
            lambda: self.lambda,
            y0r,
            dy,
            t_split: if dy != 0.0 { -y0r / dy } else { f64::NAN },
        }
    }
}

/// How the vertical factor ρ^Y enters each cell's integral (eq. 8.11), in the crate's
/// stated / corrected / exact vocabulary.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VerticalForm {
    /// Eq. 8.11 as printed: `∫ρ^XZ dt · ∫ρ^Y dt` per cell segment.
    Stated,
    /// Eq. 8.11 with its evident dimensional fix: `∫ρ^XZ dt · (1/Δt)∫ρ^Y dt` (the name `fixed`
    /// is accepted for it).
    Corrected,
    /// `∫ρ^XZ·ρ^Y dt` exactly (no approximation).
    Exact,
}

impl VerticalForm {
    /// Parses `stated`, `fixed` (or `corrected`) or `exact`.
    ///
    /// # Errors
    /// [`Error::Parameter`] naming the parameter `vertical` for any other name.
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "stated" => Ok(VerticalForm::Stated),
            "fixed" | "corrected" => Ok(VerticalForm::Corrected),
            "exact" => Ok(VerticalForm::Exact),
            _ => Err(Error::param("vertical", "stated, fixed or exact", s)),
        }
    }
}

/// ρ^Y's exponent along a ray (eq. 8.8): `ln ρ^Y(y(t)) = −λ·|y0r + dy·t|`, with `y0r = y0 −
/// fog_y` the altitude relative to `fog_y`, and `t_split = −y0r/dy`, the parameter where the
/// ray crosses `fog_y` (NaN for a horizontal ray: never equal, never inside an interval). Every
/// integrator splits its pieces at `t_split`, so each side's exponent is affine in `t`.
#[derive(Clone, Copy, Debug)]
pub struct VerticalAlong {
    pub lambda: f64,
    pub y0r: f64,
    pub dy: f64,
    pub t_split: f64,
}

/// Bound on ρ^Y's exponent beyond which its factor is skipped as an exact zero
/// ([`VerticalAlong::underflow_window`]).
pub const UNDERFLOW_EXPONENT: f64 = 768.0;

impl VerticalAlong {
    /// `(t_lo, t_hi)` such that at every `t ≤ t_lo` and every `t ≥ t_hi` the exact exponent
    /// `−λ·|y0r + dy·t|` is below `−UNDERFLOW_EXPONENT` (= −768) to within the rounding of
    /// `t_lo`, `t_hi` (which moves it by at most `3ε·(768 + λ|y0r|) ≤ 0.34`), so that both
    /// computed forms, [`VerticalAlong::exponent`] and [`VerticalAlong::exponent_exact`]
    /// (absolute errors `≤ 4λε|y0r| + 4ε|e| ≤ 0.45 + 4ε|e|` there), are below −746, where
    /// `libm::exp` returns exactly 0; `t_split` lies strictly inside. `(−∞, +∞)` where no such
    /// bound is claimed (γ = 1, or `λ·|y0r| > 1e15`, where the exponent's rounding is not small
    /// against the margin), and `(+∞, −∞)` for a horizontal ray whose constant exponent
    /// underflows.
    pub fn underflow_window(&self) -> (f64, f64) {
        let none = (f64::NEG_INFINITY, f64::INFINITY);
        let (lambda, y0r, dy) = (self.lambda, self.y0r, self.dy);
        if !(lambda > 0.0) || !(lambda * y0r.abs() <= 1e15) {
            return none;
        }
        let l = UNDERFLOW_EXPONENT / lambda;
        if !l.is_finite() {
            return none;
        }
        if dy == 0.0 {
            // the exponent is −λ·|y0r| at every t, bit for bit (t_split is NaN)
            return if lambda * y0r.abs() >= UNDERFLOW_EXPONENT {
                (f64::INFINITY, f64::NEG_INFINITY)
            } else {
                none
            };
        }
        let (u, w) = ((-l - y0r) / dy, (l - y0r) / dy);
        if u < w {
            (u, w)
        } else {
            (w, u)
        }
    }

    /// The exponent at `t`: `−λ·|y0r + dy·t|`, exactly 0 when λ = 0 (γ = 1) and at `t_split`
    /// itself (where the rounded `y0r + dy·t_split` need not vanish), so the two pieces beside
    /// a crossing both start from the exact peak. Elsewhere three roundings: absolute error
    /// ≤ λ·ε·(|y0r| + 3·|dy·t|) + ε·|result| (ε = 2⁻⁵³), tested against a fused reference.
    #[inline]
    pub fn exponent(&self, t: f64) -> f64 {
        if self.lambda == 0.0 || t == self.t_split {
            0.0
        } else {
            -self.lambda * (self.y0r + self.dy * t).abs()
        }
    }

    /// [`VerticalAlong::exponent`] as the exact integrator evaluates it: near a crossing of a
    /// steep falloff (`λ·|y0r| > 64` and `|t − t_split| ≤ |t_split|/2`), where `y0r + dy·t`
    /// cancels, it is computed as `−λ·|dy|·|t − t_split|` (`t − t_split` exact by Sterbenz'
    /// lemma): consistent with the exact zero at `t_split`, so a piece beside the crossing keeps
    /// a relative error of a few ε instead of `λ·ε·|y0r|` (which reached 2.6e−12 for
    /// γ ≤ 1e−300). Its absolute error there is ≤ λ·ε·|y0r| + 2ε·|result|, inside
    /// `exponent`'s bound; elsewhere it is `exponent` bit for bit (the as-stated integrators keep
    /// `exponent`, their recorded outputs are bit-identity tests).
    #[inline]
    pub fn exponent_exact(&self, t: f64) -> f64 {
        if self.lambda == 0.0 || t == self.t_split {
            0.0
        } else if self.lambda * self.y0r.abs() > 64.0
            && (t - self.t_split).abs() <= 0.5 * self.t_split.abs()
        {
            -self.lambda * self.dy.abs() * (t - self.t_split).abs()
        } else {
            -self.lambda * (self.y0r + self.dy * t).abs()
        }
    }
}

/// A validated fog: its vertical factor and ρ^XZ in two forms, the fogmap's own spline
/// (what `exact` integrates) and the stored pyramid layers (what the layered integrators and
/// `exact-layers` integrate; equal to `[spline]` when `levels = 0`).
#[derive(Clone, Debug)]
pub struct FogModel {
    /// B-spline order m (1 Haar, 2 linear, 3 quadratic).
    pub order: usize,
    pub boundary: LayerExtension,
    /// World (x0, z0) of the fog's index origin.
    pub origin: [f64; 2],
    /// Finest cell size h.
    pub cell_size: f64,
    pub vertical: Vertical,
    /// S = Σ C·φφ at cell size h: the fog as designed.
    pub spline: Layer,
    /// The pyramid's layers (coarsest first).
    pub layers: Vec<Layer>,
    /// Number of decomposition levels.
    pub levels: usize,
    /// Zero mode: the decomposition's zero-extension margin K (extra translations per side of
    /// every layer, [`crate::wavelet::Transform::with_margin`]); 0 is the thesis' growth
    /// (8.3.2.1). Read by [`super::layers::decompose`] and [`super::layers::deconstructed`];
    /// ignored in periodic mode. Set it before decomposing.
    pub margin: usize,
}

impl FogModel {
    /// A one-level fog from a fogmap (`rows` along z, `cols` along x, row-major).
    #[allow(clippy::too_many_arguments)]
    pub fn from_fogmap(
        fogmap: &[f64],
        rows: usize,
        cols: usize,
        order: usize,
        boundary: LayerExtension,
        origin: [f64; 2],
        cell_size: f64,
        vertical: Vertical,
    ) -> Result<FogModel> {
        if rows == 0 || cols == 0 || rows * cols != fogmap.len() {
            return Err(Error::Shape {
                what: "fogmap".into(),
                got: vec![rows, cols],
                expected: format!("a non-empty 2D map of {} values", fogmap.len()),
            });
        }
        if !(cell_size > 0.0 && cell_size.is_finite()) {
            return Err(Error::param(
                "fog.cell_size",
                "a positive finite length",
                cell_size,
            ));
        }
        if !(origin[0].is_finite() && origin[1].is_finite()) {
            return Err(Error::param(
                "fog.origin",
                "two finite numbers [x0, z0]",
                format!("{origin:?}"),
            ));
        }
        crate::io::check_finite("fogmap", &[rows, cols], fogmap)?;
        let phi = AxisPieces::phi(order)?;
        let spline = Layer {
            name: "spline".into(),
            level: 0,
            h: cell_size,
            rows,
            cols,
            coefs: fogmap.to_vec(),
            off: [0, 0],
            fx: phi.clone(),
            fz: phi,
            boundary,
        };
        Ok(FogModel {
            order,
            boundary,
            origin,
            cell_size,
            vertical,
            layers: vec![spline.clone()],
            spline,
            levels: 0,
            margin: 0,
        })
    }

    /// ρ^XZ of the fogmap's spline at world (x, z).
    pub fn density_xz(&self, x: f64, z: f64) -> f64 {
        self.spline.eval(x - self.origin[0], z - self.origin[1])
    }

    /// ρ of the fogmap's spline at a world point.
    pub fn density(&self, p: glam::DVec3) -> f64 {
        self.density_xz(p.x, p.z) * self.vertical.eval(p.y)
    }

    /// Σ of all stored layers' ρ^XZ at world (x, z).
    pub fn layers_density_xz(&self, x: f64, z: f64) -> f64 {
        let (lx, lz) = (x - self.origin[0], z - self.origin[1]);
        self.layers.iter().map(|l| l.eval(lx, lz)).sum()
    }

    /// The fog's horizontal bounding box `[xmin, xmax] × [zmin, zmax]` in world coordinates (the
    /// union of the layers' piece grids).
    pub fn bbox_xz(&self) -> [[f64; 2]; 2] {
        let mut b = [[f64::INFINITY, f64::NEG_INFINITY]; 2];
        for l in self.layers.iter().chain(std::iter::once(&self.spline)) {
            let g = l.piece_grid();
            for a in 0..2 {
                b[a][0] = b[a][0].min(g.min[a] + self.origin[a]);
                b[a][1] = b[a][1].max(g.max(a) + self.origin[a]);
            }
        }
        b
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `VerticalAlong::exponent` against a reference whose affine part is rounded once
    /// (`f64::mul_add`, the exact `dy·t + y0r` rounded to nearest), at γ = 1, at the split,
    /// on horizontal rays and with huge and tiny magnitudes.
    #[test]
    fn vertical_exponent_meets_its_bound() {
        let eps = f64::EPSILON / 2.0;
        for &gamma in &[1.0, 0.999_999, 0.5, 1e-6] {
            let v = Vertical::new(gamma, 0.7).unwrap();
            for &(y0, dy) in &[
                (3.0, -0.25),
                (0.7, 0.0),
                (-1e6, 1e-3),
                (1e-300, -1e-300),
                (0.7, 2.0),
            ] {
                let a = v.along(y0, dy);
                if dy == 0.0 {
                    assert!(a.t_split.is_nan());
                } else if v.lambda > 0.0 {
                    assert_eq!(a.exponent(a.t_split), 0.0);
                }
                for &t in &[0.0, 0.5, 7.25, 1e3, 1e9, -2.0] {
                    let e = a.exponent(t);
                    if v.lambda == 0.0 {
                        assert_eq!(e, 0.0);
                        continue;
                    }
                    let r = -v.lambda * dy.mul_add(t, a.y0r).abs();
                    let bound =
                        v.lambda * eps * (a.y0r.abs() + 3.0 * (dy * t).abs()) + eps * r.abs();
                    assert!(
                        (e - r).abs() <= bound,
                        "γ {gamma} y0 {y0} dy {dy} t {t}: {e} vs {r}"
                    );
                }
            }
        }
    }
}
