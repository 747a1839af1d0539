//! The uniform grid over a set of triangle meshes ([`TriGrid`]) and the conservative cells of a
//! triangle in a grid, which build it.

use super::dda3::{Dda3, GridGeom};
use super::Grid3;
use crate::geometry::{ray_triangle, tri_box_overlap};
use glam::DVec3;

/// A mesh as the triangle grid reads it: `len()` triangles, triangle `t` by its vertices.
pub trait Triangles: Sync {
    /// Number of triangles.
    fn len(&self) -> usize;
    /// Whether there is no triangle.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// The vertices of triangle `t` (for valid results `t < len()`).
    fn triangle(&self, t: usize) -> [DVec3; 3];
}

impl Triangles for Vec<[DVec3; 3]> {
    fn len(&self) -> usize {
        <[[DVec3; 3]]>::len(self)
    }
    fn triangle(&self, t: usize) -> [DVec3; 3] {
        self[t]
    }
}

/// The cell range `[a, b]` (inclusive, per axis) of `g` covering the box `[lo, hi]`, clamped
/// to the grid; `None` when the box misses it.
pub(crate) fn cell_range(g: &Grid3<f64>, lo: DVec3, hi: DVec3) -> Option<([usize; 3], [usize; 3])> {
    let h = g.cell_size();
    let mut a = [0; 3];
    let mut b = [0; 3];
    for k in 0..3 {
        let l = ((lo[k] - g.min[k]) / h[k]).floor().max(0.0);
        let u = ((hi[k] - g.min[k]) / h[k])
            .floor()
            .min(g.dims[k] as f64 - 1.0);
        if !(l <= u) {
            return None;
        }
        a[k] = l as usize;
        b[k] = u as usize;
    }
    Some((a, b))
}

/// The cells of `g` whose closed boxes the triangle meets ([`tri_box_overlap`]), flat indices
/// ascending: the conservative voxelisation of one triangle.
pub(crate) fn conservative_cells(g: &Grid3<f64>, tri: [DVec3; 3]) -> Vec<usize> {
    let lo = tri[0].min(tri[1]).min(tri[2]);
    let hi = tri[0].max(tri[1]).max(tri[2]);
    let h = g.cell_size();
    let Some((a, b)) = cell_range(g, lo - h * 1e-9, hi + h * 1e-9) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for i in a[0]..=b[0] {
        for j in a[1]..=b[1] {
            for k in a[2]..=b[2] {
                if tri_box_overlap(g.cell_center(i, j, k), h * 0.5, tri) {
                    out.push(g.index(i, j, k));
                }
            }
        }
    }
    out
}

/// A uniform grid over all triangles of a set of meshes, traversed with the exact 3D DDA:
/// first hits and shadow tests in O(cells crossed × triangles per cell) instead of
/// O(triangles). Results are identical to the brute-force loops (the same ray–triangle test,
/// nearest hit kept; tested).
#[derive(Clone, Debug)]
pub struct TriGrid {
    geom: GridGeom,
    /// Cell → range in `items`.
    start: Vec<u32>,
    /// (mesh, triangle) pairs.
    items: Vec<(u32, u32)>,
    tris: Vec<[DVec3; 3]>,
    /// Index in `tris` of the first triangle of each mesh.
    offsets: Vec<usize>,
}

impl TriGrid {
    /// Builds the grid (about 2 triangles per cell on average, at most 128 cells a side).
    pub fn new<M: Triangles>(meshes: &[M]) -> TriGrid {
        let mut tris = Vec::new();
        let mut offsets = Vec::new();
        let mut owner = Vec::new();
        for (mi, m) in meshes.iter().enumerate() {
            offsets.push(tris.len());
            for t in 0..m.len() {
                tris.push(m.triangle(t));
                owner.push((mi as u32, t as u32));
            }
        }
        let (mut lo, mut hi) = (DVec3::splat(f64::MAX), DVec3::splat(f64::MIN));
        for t in &tris {
            for v in t {
                lo = lo.min(*v);
                hi = hi.max(*v);
            }
        }
        if tris.is_empty() {
            lo = DVec3::ZERO;
            hi = DVec3::ONE;
        }
        let ext = (hi - lo).max(DVec3::splat(1e-9));
        let pad = ext * 1e-6 + DVec3::splat(1e-12);
        let (lo, hi) = (lo - pad, hi + pad);
        let side = (libm::cbrt(tris.len() as f64 / 2.0).ceil() as usize).clamp(1, 128);
        let geom = GridGeom {
            dims: [side, side, side],
            min: lo,
            max: hi,
        };
        let g = Grid3::filled(geom.dims, lo, hi, 0.0);
        let per: Vec<Vec<usize>> = {
            use rayon::prelude::*;
            tris.par_iter()
                .map(|t| conservative_cells(&g, *t))
                .collect()
        };
        let n = side * side * side;
        let mut count = vec![0u32; n + 1];
        for cells in &per {
            for &c in cells {
                count[c + 1] += 1;
            }
        }
        for i in 0..n {
            count[i + 1] += count[i];
        }
        let mut fill = count.clone();
        let mut items = vec![(0u32, 0u32); count[n] as usize];
        for (ti, cells) in per.iter().enumerate() {
            for &c in cells {
                items[fill[c] as usize] = owner[ti];
                fill[c] += 1;
            }
        }
        TriGrid {
            geom,
            start: count,
            items,
            tris,
            offsets,
        }
    }

    fn cell_items(&self, c: [usize; 3]) -> &[(u32, u32)] {
        let [_, ny, nz] = self.geom.dims;
        let f = (c[0] * ny + c[1]) * nz + c[2];
        &self.items[self.start[f] as usize..self.start[f + 1] as usize]
    }

    /// Nearest hit with t in (t_min, t_max): (t, mesh, triangle), ties broken by the smallest
    /// (mesh, triangle).
    pub fn first_hit(
        &self,
        o: DVec3,
        d: DVec3,
        t_min: f64,
        t_max: f64,
    ) -> Option<(f64, usize, usize)> {
        let mut best: Option<(f64, usize, usize)> = None;
        for (c, _ta, tb) in Dda3::ray(self.geom, o, d, 0.0, f64::INFINITY) {
            for &(mi, ti) in self.cell_items(c) {
                let tri = self.tris[self.offsets[mi as usize] + ti as usize];
                if let Some(t) = ray_triangle(o, d, tri, t_min) {
                    if t < t_max {
                        let cand = (t, mi as usize, ti as usize);
                        if best.map_or(true, |b| (cand.0, cand.1, cand.2) < (b.0, b.1, b.2)) {
                            best = Some(cand);
                        }
                    }
                }
            }
            if let Some(b) = best {
                // a hit inside the cells crossed so far is final (rounding margin)
                if b.0 <= tb * (1.0 - 1e-12) {
                    break;
                }
            }
        }
        best
    }

    /// Whether the segment p → s (parameters in (1e-9, 1 − 1e-9)) crosses a triangle.
    pub fn blocked(&self, p: DVec3, s: DVec3) -> bool {
        let d = s - p;
        for (c, _, _) in Dda3::ray(self.geom, p, d, 0.0, 1.0) {
            for &(mi, ti) in self.cell_items(c) {
                let tri = self.tris[self.offsets[mi as usize] + ti as usize];
                if let Some(t) = ray_triangle(p, d, tri, 1e-9) {
                    if t < 1.0 - 1e-9 {
                        return true;
                    }
                }
            }
        }
        false
    }

    /// Unit geometric normal of a triangle, facing against `d`.
    pub fn normal(&self, mesh: usize, tri: usize, d: DVec3) -> DVec3 {
        let t = self.tris[self.offsets[mesh] + tri];
        let n = (t[1] - t[0]).cross(t[2] - t[0]).normalize_or_zero();
        if n.dot(d) > 0.0 {
            -n
        } else {
            n
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference: the brute-force loops over every triangle.
    #[test]
    fn grid_first_hit_and_blocked_match_brute_force() {
        let mut g = crate::num::rng::Lcg(21);
        let mut r = || g.range(-1.0, 1.0);
        let soup: Vec<[DVec3; 3]> = (0..60)
            .map(|_| {
                let c = DVec3::new(r(), r(), r());
                [
                    c,
                    c + DVec3::new(r(), r(), r()) * 0.3,
                    c + DVec3::new(r(), r(), r()) * 0.3,
                ]
            })
            .collect();
        let meshes = vec![soup[..30].to_vec(), soup[30..].to_vec()];
        let grid = TriGrid::new(&meshes);
        let mut hits = 0;
        for _ in 0..500 {
            let o = DVec3::new(r(), r(), r()) * 2.0;
            let s = DVec3::new(r(), r(), r()) * 2.0;
            let d = s - o;
            let mut best: Option<(f64, usize, usize)> = None;
            let mut blocked = false;
            for (mi, m) in meshes.iter().enumerate() {
                for (ti, tri) in m.iter().enumerate() {
                    if let Some(t) = ray_triangle(o, d, *tri, 0.0) {
                        if best.map_or(true, |b| (t, mi, ti) < b) {
                            best = Some((t, mi, ti));
                        }
                    }
                    if let Some(t) = ray_triangle(o, d, *tri, 1e-9) {
                        blocked |= t < 1.0 - 1e-9;
                    }
                }
            }
            assert_eq!(grid.first_hit(o, d, 0.0, f64::INFINITY), best);
            assert_eq!(grid.blocked(o, s), blocked);
            hits += best.is_some() as usize;
        }
        assert!(hits > 20, "{hits}");
    }
}
