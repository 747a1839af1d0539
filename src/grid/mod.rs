//! Dense 2D and 3D grids with their world placement, and (in submodules) the digital
//! differential analysers that walk rays through them and the uniform grid over a triangle set
//! that they walk for first hits and shadow tests ([`tri_grid`]).
//!
//! Cell conventions (a contract): along an axis of `n` cells starting at `min` with cell length
//! `h`, cell `i` spans the half-open interval `[min + i·h, min + (i+1)·h)` — a point on a face
//! belongs to the cell on its + side — and its centre is `min + (i + ½)·h`.

pub mod dda2;
pub mod dda3;
pub mod tri_grid;

pub use tri_grid::{TriGrid, Triangles};

/// A dense row-major 2D grid: `data[i * cols + j]` is row `i`, column `j`.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid2<T> {
    pub rows: usize,
    pub cols: usize,
    pub data: Vec<T>,
}

impl<T: Clone> Grid2<T> {
    /// A grid filled with `value`.
    pub fn filled(rows: usize, cols: usize, value: T) -> Self {
        Grid2 {
            rows,
            cols,
            data: vec![value; rows * cols],
        }
    }
}

impl<T> Grid2<T> {
    /// Element at row `i`, column `j`.
    #[inline]
    pub fn at(&self, i: usize, j: usize) -> &T {
        &self.data[i * self.cols + j]
    }
    /// Mutable element at row `i`, column `j`.
    #[inline]
    pub fn at_mut(&mut self, i: usize, j: usize) -> &mut T {
        &mut self.data[i * self.cols + j]
    }
}

/// A dense 3D grid of `dims = [nx, ny, nz]` cells over the world box `[min, max)`, stored
/// C-order `[ix, iy, iz]` (`iz` fastest), as brume's `.npy` volumes are.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid3<T> {
    pub dims: [usize; 3],
    pub min: glam::DVec3,
    pub max: glam::DVec3,
    pub data: Vec<T>,
}

impl<T: Clone> Grid3<T> {
    /// A grid filled with `value`.
    pub fn filled(dims: [usize; 3], min: glam::DVec3, max: glam::DVec3, value: T) -> Self {
        Grid3 {
            dims,
            min,
            max,
            data: vec![value; dims[0] * dims[1] * dims[2]],
        }
    }
}

impl<T> Grid3<T> {
    /// Cell lengths along x, y, z.
    #[inline]
    pub fn cell_size(&self) -> glam::DVec3 {
        (self.max - self.min)
            / glam::DVec3::new(
                self.dims[0] as f64,
                self.dims[1] as f64,
                self.dims[2] as f64,
            )
    }
    /// Flat index of cell `(ix, iy, iz)`.
    #[inline]
    pub fn index(&self, ix: usize, iy: usize, iz: usize) -> usize {
        (ix * self.dims[1] + iy) * self.dims[2] + iz
    }
    /// World position of the centre of cell `(ix, iy, iz)`.
    #[inline]
    pub fn cell_center(&self, ix: usize, iy: usize, iz: usize) -> glam::DVec3 {
        self.min + (glam::DVec3::new(ix as f64, iy as f64, iz as f64) + 0.5) * self.cell_size()
    }
    /// The centres of every cell, in storage (C) order.
    pub fn cell_centers(&self) -> Vec<glam::DVec3> {
        let [nx, ny, nz] = self.dims;
        let mut v = Vec::with_capacity(nx * ny * nz);
        for i in 0..nx {
            for j in 0..ny {
                for k in 0..nz {
                    v.push(self.cell_center(i, j, k));
                }
            }
        }
        v
    }

    /// The cell containing world point `p` (half-open cells), or `None` outside the box.
    pub fn cell_of(&self, p: glam::DVec3) -> Option<[usize; 3]> {
        let h = self.cell_size();
        let mut c = [0usize; 3];
        for a in 0..3 {
            let u = (p[a] - self.min[a]) / h[a];
            if !(u >= 0.0) || !(p[a] < self.max[a]) {
                return None;
            }
            c[a] = (u.floor() as usize).min(self.dims[a] - 1);
        }
        Some(c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    #[test]
    fn cells_are_half_open() {
        let g = Grid3::filled([4, 2, 1], DVec3::ZERO, DVec3::new(4.0, 2.0, 1.0), 0u8);
        assert_eq!(g.cell_of(DVec3::new(1.0, 0.0, 0.0)), Some([1, 0, 0]));
        assert_eq!(g.cell_of(DVec3::new(0.999, 1.0, 0.5)), Some([0, 1, 0]));
        assert_eq!(g.cell_of(DVec3::new(4.0, 0.0, 0.0)), None);
        assert_eq!(g.cell_of(DVec3::new(-1e-300, 0.0, 0.0)), None);
        assert_eq!(g.cell_of(DVec3::new(f64::NAN, 0.0, 0.0)), None);
        assert_eq!(g.cell_center(3, 1, 0), DVec3::new(3.5, 1.5, 0.5));
        assert_eq!(g.index(1, 1, 0), 3);
        let c = g.cell_centers();
        assert_eq!(c.len(), 8);
        assert_eq!(c[g.index(3, 1, 0)], g.cell_center(3, 1, 0));
    }
}
