//! The continuous medium a GPU sampler reconstructs from an extinction volume, integrated
//! exactly: the reference for scenes whose medium is given as an `[volume] extinction` array
//! (what the renderer's exact method and `optical-depth --method exact` use for such scenes).
//!
//! With [`Sampler::Nearest`] the medium is piecewise constant per cell: a ray's optical depth
//! is the sum of the cell values times the exact lengths of the ray inside each cell (3D DDA,
//! [`crate::grid::dda3`]). With [`Sampler::Trilinear`] it is the trilinear interpolant of the
//! texel values at the cell centres, clamped to the edge in the half-cell rim
//! ([`super::texture_sampler::sample`]): inside each cell of the *dual* grid (cells bounded by the
//! planes through the texel centres, plus the box faces) every interpolation fraction is an
//! affine function of the ray parameter, so the density along the ray is a polynomial of degree
//! ≤ 3 there, integrated exactly by the 2-point Gauss–Legendre rule
//! ([`crate::num::quadrature::gauss_legendre_01`]). The dual cells crossed are found by the same DDA over
//! the grid of n + 1 cells spanning [min − h/2, max + h/2], clipped to the box. Outside the box
//! the medium is 0 (truncated to the box).

use super::texture_sampler::{sample, Sampler};
use crate::geometry::Aabb;
use crate::grid::dda3::{Dda3, GridGeom};
use crate::grid::Grid3;
use glam::DVec3;

/// One piece of a ray on which the reconstructed density is a polynomial (constant for
/// nearest, degree ≤ 3 for trilinear): parameters `[ta, tb]` and the exact integral of ρ over
/// it in world length units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DensityPiece {
    pub ta: f64,
    pub tb: f64,
    pub integral: f64,
}

/// A volume read through a sampler, as a continuous medium.
#[derive(Clone, Copy, Debug)]
pub struct SampledMedium<'a> {
    pub grid: &'a Grid3<f64>,
    pub sampler: Sampler,
    /// The 2-point Gauss–Legendre rule on [0, 1].
    gl: [(f64, f64); 2],
}

impl<'a> SampledMedium<'a> {
    /// The medium `grid` read through `sampler`. [`Sampler::Trilinear8`] is reconstructed as
    /// the ideal trilinear filter: the exact reference is the filter a GPU approximates with
    /// its 8-bit weights, whose error `brume budget` measures.
    pub fn new(grid: &'a Grid3<f64>, sampler: Sampler) -> Self {
        let sampler = match sampler {
            Sampler::Trilinear8 => Sampler::Trilinear,
            s => s,
        };
        let r = crate::num::quadrature::gauss_legendre_01(2);
        SampledMedium {
            grid,
            sampler,
            gl: [r[0], r[1]],
        }
    }

    /// ρ at `p` (exactly [`sample`]).
    #[inline]
    pub fn density(&self, p: DVec3) -> f64 {
        sample(self.grid, p, self.sampler)
    }

    /// The geometry whose cells bound the polynomial pieces: the grid itself (nearest) or the
    /// dual grid of texel-centre planes (trilinear).
    fn piece_geom(&self) -> GridGeom {
        let g = self.grid;
        match self.sampler {
            Sampler::Nearest => GridGeom::of(g),
            Sampler::Trilinear | Sampler::Trilinear8 => {
                let h = g.cell_size();
                GridGeom {
                    dims: [g.dims[0] + 1, g.dims[1] + 1, g.dims[2] + 1],
                    min: g.min - 0.5 * h,
                    max: g.max + 0.5 * h,
                }
            }
        }
    }

    /// ∫ ρ over `[ta, tb]` of the ray `o + t·d` (|d| = `len`), the interval lying inside one
    /// piece: the cell value times the length (nearest) or the 2-point Gauss–Legendre rule,
    /// exact for the cubic (trilinear).
    #[inline]
    fn piece_integral(
        &self,
        o: DVec3,
        d: DVec3,
        len: f64,
        ta: f64,
        tb: f64,
        cell: [usize; 3],
    ) -> f64 {
        let w = (tb - ta) * len;
        match self.sampler {
            Sampler::Nearest => self.grid.data[self.grid.index(cell[0], cell[1], cell[2])] * w,
            Sampler::Trilinear | Sampler::Trilinear8 => {
                let [(x0, w0), (x1, w1)] = self.gl;
                let f0 = self.density(o + (ta + (tb - ta) * x0) * d);
                let f1 = self.density(o + (ta + (tb - ta) * x1) * d);
                (w0 * f0 + w1 * f1) * w
            }
        }
    }

    /// The pieces of the ray `o + t·d`, `t ∈ [t0, t1]`, inside the box, in order, each with its
    /// exact integral. Empty when the ray misses the box.
    pub fn pieces(&self, o: DVec3, d: DVec3, t0: f64, t1: f64) -> Vec<DensityPiece> {
        let g = self.grid;
        let Some((a, b)) = Aabb::new(g.min, g.max).clip(o, d, t0, t1) else {
            return Vec::new();
        };
        let len = d.length();
        Dda3::ray(self.piece_geom(), o, d, a, b)
            .map(|(c, ta, tb)| DensityPiece {
                ta,
                tb,
                integral: self.piece_integral(o, d, len, ta, tb, c),
            })
            .collect()
    }

    /// ∫ ρ ds along the segment `p → s` (0 outside the box).
    ///
    /// Error bound: nearest — that of [`super::optical_depth::dda`] (the same DDA, the same
    /// sums: equal to it bit for bit); trilinear — |error| ≤ (pieces + 2)·4ε·∫|ρ| ds plus the
    /// pieces' end parameters' rounding (a few ulps of |p − s| per crossing) times ρ max, i.e.
    /// ~1e-14 relative on ordinary grids (tested against independent crossings + 5-point
    /// Gauss–Legendre, and the linear-field closed form).
    pub fn optical_depth(&self, p: DVec3, s: DVec3) -> f64 {
        let d = s - p;
        let len = d.length();
        if !(len > 0.0) {
            return 0.0;
        }
        match self.sampler {
            Sampler::Nearest => super::optical_depth::dda(self.grid, p, s),
            Sampler::Trilinear | Sampler::Trilinear8 => {
                let g = self.grid;
                let Some((a, b)) = Aabb::new(g.min, g.max).clip(p, d, 0.0, 1.0) else {
                    return 0.0;
                };
                let mut t = 0.0;
                for (c, ta, tb) in Dda3::ray(self.piece_geom(), p, d, a, b) {
                    t += self.piece_integral(p, d, len, ta, tb, c);
                }
                t
            }
        }
    }

    /// ∫ ρ over `[ta, t]` of the ray, `[ta, t]` inside one piece (the optical depth from a
    /// piece's start to a point in it): exact for the piece's polynomial.
    #[inline]
    pub fn partial(&self, o: DVec3, d: DVec3, ta: f64, t: f64) -> f64 {
        let len = d.length();
        match self.sampler {
            Sampler::Nearest => self.density(o + (0.5 * (ta + t)) * d) * ((t - ta) * len),
            Sampler::Trilinear | Sampler::Trilinear8 => {
                self.piece_integral(o, d, len, ta, t, [0; 3])
            }
        }
    }
}

/// Cumulative optical depth along a ray from its first piece, for τ_cam(t) queries.
#[derive(Clone, Debug)]
pub struct RayDepth<'a> {
    medium: SampledMedium<'a>,
    o: DVec3,
    d: DVec3,
    pieces: Vec<DensityPiece>,
    /// `cum[i]` = Σ integrals of pieces before i.
    cum: Vec<f64>,
}

impl<'a> RayDepth<'a> {
    pub fn new(medium: SampledMedium<'a>, o: DVec3, d: DVec3, t0: f64, t1: f64) -> Self {
        let pieces = medium.pieces(o, d, t0, t1);
        let mut cum = Vec::with_capacity(pieces.len() + 1);
        let mut acc = 0.0;
        for p in &pieces {
            cum.push(acc);
            acc += p.integral;
        }
        cum.push(acc);
        RayDepth {
            medium,
            o,
            d,
            pieces,
            cum,
        }
    }

    pub fn pieces(&self) -> &[DensityPiece] {
        &self.pieces
    }

    /// Total optical depth over the ray's pieces.
    pub fn total(&self) -> f64 {
        *self.cum.last().unwrap_or(&0.0)
    }

    /// τ from the ray's first piece start to `t` (0 before it, the total after the last).
    pub fn at(&self, t: f64) -> f64 {
        let i = self.pieces.partition_point(|p| p.tb <= t);
        if i >= self.pieces.len() {
            return self.total();
        }
        let p = self.pieces[i];
        if t <= p.ta {
            return self.cum[i];
        }
        self.cum[i] + self.medium.partial(self.o, self.d, p.ta, t)
    }
}
