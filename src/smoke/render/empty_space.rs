//! Empty-space skipping along view rays: the live box of a volume (`EmptySpace`), the
//! per-cell zero footprint and the empty bricks of [`BRICK`]³ cells (`Bricks`). The Stated and
//! Corrected marchers skip samples that read ρ = +0 — whole stretches of the ray outside the
//! non-empty cells' bounding box (dilated by two cells), single samples whose cell's two-cell
//! neighbourhood is zero, and every sample up to the ray's exit from an empty brick — except
//! where a light sits at the sample (0·1/r² would be NaN there). Such samples add +0 to every
//! sum, so the images are bit-identical with and without skipping (tested).

use super::super::model::Light;
use crate::geometry::Aabb;
use crate::grid::Grid3;
use glam::DVec3;

/// Brick side, in cells, of the view rays' brick empty-space skipping.
pub const BRICK: usize = 8;

/// Bricks of [`BRICK`]³ cells for empty-space skipping along view rays: a brick is *empty*
/// when every cell within two cells of it is zero (so every sample within one cell of the
/// brick reads +0 with either sampler, as for the per-cell test) and no light lies in the
/// brick's box dilated by one cell (so no skipped sample can sit at a light, where 0·1/r² would
/// be NaN). A sample landing in an empty brick skips every march sample up to the ray's exit
/// from the brick's box: those lie in the brick, up to rounding far below a cell.
#[derive(Clone, Debug)]
pub(super) struct Bricks {
    dims: [usize; 3],
    empty: Vec<bool>,
}

impl Bricks {
    /// From the per-cell zero-footprint flags of [`zero_footprint`].
    pub(super) fn of(g: &Grid3<f64>, zero: &[bool], lights: &[Light]) -> Self {
        let dims = g.dims.map(|n| n.div_ceil(BRICK));
        let mut empty = vec![true; dims[0] * dims[1] * dims[2]];
        let [_, ny, nz] = g.dims;
        for (f, &z) in zero.iter().enumerate() {
            if !z {
                let c = [f / (ny * nz), (f / nz) % ny, f % nz];
                empty[Self::index_of(dims, c.map(|i| i / BRICK))] = false;
            }
        }
        let h = g.cell_size();
        // a sample outside a light's dilated brick is ≳ one cell from it: 1/r² stays finite
        // only if 1/h² does (otherwise no brick is skipped)
        let hmin = h.min_element();
        if !(1.0 / (hmin * hmin)).is_finite() {
            empty.iter_mut().for_each(|e| *e = false);
        }
        for (b, e) in empty.iter_mut().enumerate() {
            if *e {
                let bc = [
                    b / (dims[1] * dims[2]),
                    (b / dims[2]) % dims[1],
                    b % dims[2],
                ];
                let (lo, hi) = Self::bounds(g, bc);
                let (lo, hi) = (lo - h, hi + h);
                if lights
                    .iter()
                    .any(|l| l.position.cmpge(lo).all() && l.position.cmple(hi).all())
                {
                    *e = false;
                }
            }
        }
        Bricks { dims, empty }
    }

    fn index_of(dims: [usize; 3], b: [usize; 3]) -> usize {
        (b[0] * dims[1] + b[1]) * dims[2] + b[2]
    }

    /// World box of brick `b`.
    fn bounds(g: &Grid3<f64>, b: [usize; 3]) -> (DVec3, DVec3) {
        let h = g.cell_size();
        let at = |a: usize, i: usize| g.min[a] + (i.min(g.dims[a])) as f64 * h[a];
        (
            DVec3::new(
                at(0, b[0] * BRICK),
                at(1, b[1] * BRICK),
                at(2, b[2] * BRICK),
            ),
            DVec3::new(
                at(0, (b[0] + 1) * BRICK),
                at(1, (b[1] + 1) * BRICK),
                at(2, (b[2] + 1) * BRICK),
            ),
        )
    }

    /// The parameter at which the ray o + t·d leaves the empty brick holding cell `c`, or
    /// `None` when that brick is not empty.
    pub(super) fn exit(&self, g: &Grid3<f64>, c: [usize; 3], o: DVec3, d: DVec3) -> Option<f64> {
        let b = c.map(|i| i / BRICK);
        if !self.empty[Self::index_of(self.dims, b)] {
            return None;
        }
        let (lo, hi) = Self::bounds(g, b);
        let mut t = f64::INFINITY;
        for a in 0..3 {
            if d[a] > 0.0 {
                t = t.min((hi[a] - o[a]) / d[a]);
            } else if d[a] < 0.0 {
                t = t.min((lo[a] - o[a]) / d[a]);
            }
        }
        t.is_finite().then_some(t)
    }
}

/// Per cell: whether every cell within two cells of it (Chebyshev distance) is zero, so a
/// sample whose containing cell it is reads exactly +0 with either sampler (the trilinear
/// footprint lies within one cell of the containing cell): `!(dilation by 2 cells of the
/// non-zero cells)`.
pub(super) fn zero_footprint(g: &Grid3<f64>) -> Vec<bool> {
    let [_, ny, nz] = g.dims;
    let mut live: Vec<bool> = g.data.iter().map(|&v| v != 0.0).collect();
    let stride = [ny * nz, nz, 1];
    for a in 0..3 {
        let n = g.dims[a];
        let src = live.clone();
        for f in 0..live.len() {
            let c = [f / (ny * nz), (f / nz) % ny, f % nz][a];
            let lo = c.saturating_sub(2);
            let hi = (c + 2).min(n - 1);
            let base = f - c * stride[a];
            live[f] = (lo..=hi).any(|i| src[base + i * stride[a]]);
        }
    }
    live.iter().map(|&l| !l).collect()
}

/// Empty-space skipping for view rays: the box, in world coordinates, outside
/// which a volume samples to exactly +0 — the bounding box of its non-zero cells dilated by two
/// cells on every side (one for the trilinear footprint, which reaches the neighbouring texel
/// centres, one as a margin far larger than the rounding of sample positions and of the ray's
/// clip against the box). A sample outside it reads 0 with either sampler (nearest: its cell is
/// zero; trilinear: all eight texels are zero, and the lerps of zeros are +0), so it adds +0 to
/// every sum of the march: skipping it changes no bit, provided its other factors are finite —
/// the one exception is a sample exactly at a light (1/r² = ∞, 0·∞ = NaN), so a ray is skipped
/// only where every light lies inside the box dilated by one cell (a sample at it is never
/// skipped) or off the ray's line by more than rounding can cover.
#[derive(Clone, Copy, Debug)]
pub(super) enum EmptySpace {
    /// No cell is non-zero.
    All,
    /// The live box [min, max] and that box shrunk by one cell (what must hold the lights).
    Live {
        min: DVec3,
        max: DVec3,
        inner_min: DVec3,
        inner_max: DVec3,
    },
}

impl EmptySpace {
    pub(super) fn of(g: &Grid3<f64>) -> Self {
        let [_, ny, nz] = g.dims;
        let mut lo = [usize::MAX; 3];
        let mut hi = [0usize; 3];
        for (f, &v) in g.data.iter().enumerate() {
            if v != 0.0 {
                let c = [f / (ny * nz), (f / nz) % ny, f % nz];
                for a in 0..3 {
                    lo[a] = lo[a].min(c[a]);
                    hi[a] = hi[a].max(c[a]);
                }
            }
        }
        if lo[0] == usize::MAX {
            return EmptySpace::All;
        }
        let h = g.cell_size();
        let at = |a: usize, i: f64| g.min[a] + i * h[a];
        let b = |m: f64| {
            (
                DVec3::new(
                    at(0, lo[0] as f64 - m),
                    at(1, lo[1] as f64 - m),
                    at(2, lo[2] as f64 - m),
                ),
                DVec3::new(
                    at(0, hi[0] as f64 + 1.0 + m),
                    at(1, hi[1] as f64 + 1.0 + m),
                    at(2, hi[2] as f64 + 1.0 + m),
                ),
            )
        };
        let ((min, max), (inner_min, inner_max)) = (b(2.0), b(1.0));
        EmptySpace::Live {
            min,
            max,
            inner_min,
            inner_max,
        }
    }

    /// The parameter interval of the ray o + t·d outside which samples read +0 and may be
    /// skipped: `Some(None)` when every sample may be skipped, `Some(Some((ta, tb)))` a live
    /// interval, `None` when this ray must not skip (a light on it in empty space).
    pub(super) fn live(&self, o: DVec3, d: DVec3, lights: &[Light]) -> Option<Option<(f64, f64)>> {
        let scale = 1.0 + o.abs().max_element();
        for l in lights {
            let s = l.position;
            if let EmptySpace::Live {
                inner_min,
                inner_max,
                ..
            } = self
            {
                if s.cmpge(*inner_min).all() && s.cmple(*inner_max).all() {
                    continue;
                }
            }
            let dd = d.length_squared();
            if !(dd > 0.0) {
                return None;
            }
            let tc = (s - o).dot(d) / dd;
            let perp = (s - o - tc * d).length();
            if !(perp > 1e-9 * (scale + s.abs().max_element())) {
                return None;
            }
        }
        match self {
            EmptySpace::All => Some(None),
            EmptySpace::Live { min, max, .. } => {
                Some(Aabb::new(*min, *max).clip(o, d, 0.0, f64::INFINITY))
            }
        }
    }
}

/// The empty-space structures of one volume, built once per scene: its live box
/// ([`EmptySpace`]), its per-cell zero footprint ([`zero_footprint`]) and its empty bricks
/// ([`Bricks`]).
#[derive(Clone, Debug)]
pub(super) struct EmptySpaceGrid {
    pub(super) live: EmptySpace,
    pub(super) zero: Vec<bool>,
    pub(super) bricks: Bricks,
}

impl EmptySpaceGrid {
    pub(super) fn of(g: &Grid3<f64>, lights: &[Light]) -> Self {
        let live = EmptySpace::of(g);
        let zero = zero_footprint(g);
        let bricks = Bricks::of(g, &zero, lights);
        EmptySpaceGrid { live, zero, bricks }
    }
}
