//! Geometry voxelisation (12.3.3): meshes turned into extinction voxels with their normals.
//!
//! - [`Mode::Conservative`] (exact): a voxel is solid iff a triangle meets its closed cell box
//!   (separating-axis triangle–box test, Akenine-Möller's 13 axes). Geometry thinner than a cell
//!   (a wall, a handle) is always caught. The voxel's normal is the normalised area-weighted sum
//!   of the face normals of the triangles meeting it.
//! - [`Mode::Slices`] (the thesis as stated): three orthographic slice rasterisations, one per
//!   axis. For axis a and slab k (between the cell planes k and k+1 on a), each triangle is
//!   clipped to the slab (the near and far planes) and projected along a; a pixel (a cell of the
//!   slab) is covered iff its centre lies inside the projected polygon, edges included — a
//!   surface parallel to a projects to zero area and is caught only by the other two volumes,
//!   as 12.3.3 says. The pixel's colour is the surface normal. The three volumes are averaged:
//!   density = extinction × (number of volumes covering the voxel)/3, normal = the normalised
//!   mean of their normals.
//!
//! Every Slices voxel is a Conservative voxel (a covered pixel centre is a point of the triangle
//! inside the cell), tested. Determinism: triangles are processed in parallel into per-triangle
//! lists, accumulated sequentially in triangle order.

use super::mesh::Mesh;
use super::scene::Scene;
use crate::error::{Error, Result};
use crate::grid::tri_grid::{cell_range, conservative_cells};
use crate::grid::Grid3;
use glam::DVec3;
use rayon::prelude::*;

/// Voxelisation mode (12.3.3). Under the Stated / Corrected / Exact rule `Slices` is the
/// stated method and `Conservative` the exact one.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Every cell the surface touches (exact triangle-box overlap); TOML/CLI `conservative`.
    Conservative,
    /// The thesis' three slice rasterisations, averaged; TOML/CLI `slices`.
    Slices,
}

impl Mode {
    /// Parses a TOML/CLI name: `conservative` or `slices`.
    ///
    /// # Errors
    /// A parameter error naming the accepted values for any other string.
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "conservative" => Ok(Mode::Conservative),
            "slices" => Ok(Mode::Slices),
            _ => Err(Error::param(
                "voxelisation mode",
                "conservative or slices",
                s,
            )),
        }
    }
}

impl std::str::FromStr for Mode {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        Mode::parse(s)
    }
}

/// Voxelised geometry: extinction per cell and unit normals (zero where empty).
#[derive(Clone, Debug)]
pub struct Voxels {
    pub density: Grid3<f64>,
    pub normal: Grid3<[f64; 3]>,
}

/// Sutherland–Hodgman: the part of polygon `p` with `x[a]·sign ≤ c·sign`.
fn clip(p: &[DVec3], a: usize, c: f64, keep_below: bool) -> Vec<DVec3> {
    let inside = |v: &DVec3| if keep_below { v[a] <= c } else { v[a] >= c };
    let mut out = Vec::with_capacity(p.len() + 2);
    for i in 0..p.len() {
        let (s, e) = (p[i], p[(i + 1) % p.len()]);
        match (inside(&s), inside(&e)) {
            (true, true) => out.push(e),
            (true, false) | (false, true) => {
                let t = (c - s[a]) / (e[a] - s[a]);
                let mut x = s + t * (e - s);
                x[a] = c;
                out.push(x);
                if inside(&e) {
                    out.push(e);
                }
            }
            (false, false) => {}
        }
    }
    out
}

/// Whether the 2D point `q` lies in the convex polygon `p` (edges included).
fn in_convex(p: &[(f64, f64)], q: (f64, f64)) -> bool {
    let mut pos = false;
    let mut neg = false;
    for i in 0..p.len() {
        let (a, b) = (p[i], p[(i + 1) % p.len()]);
        let c = (b.0 - a.0) * (q.1 - a.1) - (b.1 - a.1) * (q.0 - a.0);
        pos |= c > 0.0;
        neg |= c < 0.0;
    }
    !(pos && neg)
}

/// Cells covered by one triangle in the slice volume of axis `a`.
fn slice_cells(g: &Grid3<f64>, tri: [DVec3; 3], a: usize) -> Vec<usize> {
    let (u, v) = ((a + 1) % 3, (a + 2) % 3);
    let h = g.cell_size();
    let lo = tri[0].min(tri[1]).min(tri[2]);
    let hi = tri[0].max(tri[1]).max(tri[2]);
    let Some((ra, rb)) = cell_range(g, lo, hi) else {
        return Vec::new();
    };
    let nrm = (tri[1] - tri[0]).cross(tri[2] - tri[0]);
    if nrm[a] == 0.0 {
        return Vec::new(); // parallel to the view axis: zero projected area
    }
    let mut out = Vec::new();
    for k in ra[a]..=rb[a] {
        let z0 = g.min[a] + k as f64 * h[a];
        let z1 = g.min[a] + (k + 1) as f64 * h[a];
        let p = clip(&clip(&tri, a, z0, false), a, z1, true);
        if p.len() < 3 {
            continue;
        }
        let p2: Vec<(f64, f64)> = p.iter().map(|x| (x[u], x[v])).collect();
        let (mut pl, mut ph) = ((f64::MAX, f64::MAX), (f64::MIN, f64::MIN));
        for q in &p2 {
            pl = (pl.0.min(q.0), pl.1.min(q.1));
            ph = (ph.0.max(q.0), ph.1.max(q.1));
        }
        let iu0 = (((pl.0 - g.min[u]) / h[u] - 0.5).ceil().max(0.0)) as usize;
        let iu1 = ((ph.0 - g.min[u]) / h[u] - 0.5).floor();
        let iv0 = (((pl.1 - g.min[v]) / h[v] - 0.5).ceil().max(0.0)) as usize;
        let iv1 = ((ph.1 - g.min[v]) / h[v] - 0.5).floor();
        if iu1 < 0.0 || iv1 < 0.0 {
            continue;
        }
        let iu1 = (iu1 as usize).min(g.dims[u] - 1);
        let iv1 = (iv1 as usize).min(g.dims[v] - 1);
        for iu in iu0..=iu1 {
            for iv in iv0..=iv1 {
                let c = (
                    g.min[u] + (iu as f64 + 0.5) * h[u],
                    g.min[v] + (iv as f64 + 0.5) * h[v],
                );
                if in_convex(&p2, c) {
                    let mut idx = [0; 3];
                    idx[a] = k;
                    idx[u] = iu;
                    idx[v] = iv;
                    out.push(g.index(idx[0], idx[1], idx[2]));
                }
            }
        }
    }
    out
}

/// Voxelises `meshes` into a grid of `dims` over the scene's box. Overlapping meshes: the
/// larger extinction wins.
pub fn voxelise(meshes: &[Mesh], dims: [usize; 3], min: DVec3, max: DVec3, mode: Mode) -> Voxels {
    let mut density = Grid3::filled(dims, min, max, 0.0);
    if meshes.is_empty() {
        // nothing to mark: zero extinction and normals (zeroed allocations, not written)
        return Voxels {
            density,
            normal: Grid3::filled(dims, min, max, [0.0; 3]),
        };
    }
    let n = density.data.len();
    let mut nsum = vec![DVec3::ZERO; n];
    let mut cover = vec![0u8; n];
    for m in meshes {
        let g = &density;
        let per_tri: Vec<(DVec3, Vec<usize>, [Vec<usize>; 3])> = (0..m.triangles.len())
            .into_par_iter()
            .map(|t| {
                let tri = m.tri(t);
                let an = (tri[1] - tri[0]).cross(tri[2] - tri[0]) * 0.5;
                match mode {
                    Mode::Conservative => (an, conservative_cells(g, tri), Default::default()),
                    Mode::Slices => (
                        an,
                        Vec::new(),
                        [
                            slice_cells(g, tri, 0),
                            slice_cells(g, tri, 1),
                            slice_cells(g, tri, 2),
                        ],
                    ),
                }
            })
            .collect();
        let mut covered = vec![0u8; n];
        for (an, cells, slices) in &per_tri {
            match mode {
                Mode::Conservative => {
                    for &c in cells {
                        covered[c] = 3;
                        nsum[c] += *an;
                    }
                }
                Mode::Slices => {
                    // one bit per slice volume
                    for (a, list) in slices.iter().enumerate() {
                        for &c in list {
                            covered[c] |= 1 << a;
                            nsum[c] += *an;
                        }
                    }
                }
            }
        }
        for c in 0..n {
            if covered[c] != 0 {
                let frac = match mode {
                    Mode::Conservative => 1.0,
                    Mode::Slices => covered[c].count_ones() as f64 / 3.0,
                };
                let v = m.extinction * frac;
                if v > density.data[c] {
                    density.data[c] = v;
                }
                cover[c] = 1;
            }
        }
    }
    let mut normal = Grid3::filled(dims, min, max, [0.0; 3]);
    for c in 0..n {
        if cover[c] != 0 && nsum[c].length_squared() > 0.0 {
            normal.data[c] = nsum[c].normalize().to_array();
        }
    }
    Voxels { density, normal }
}

/// [`voxelise`] with the scene's box.
pub fn voxelise_scene(scene: &Scene, meshes: &[Mesh], dims: [usize; 3], mode: Mode) -> Voxels {
    voxelise(meshes, dims, scene.volume.min, scene.volume.max, mode)
}

/// Voxel-by-voxel comparison of two voxelisations (12.3.3): each cell classified by where it is
/// marked (density > 0) — [`Comparison::NEITHER`] 0, [`Comparison::BOTH`] 1,
/// [`Comparison::CONSERVATIVE_ONLY`] 2, [`Comparison::SLICES_ONLY`] 3.
#[derive(Clone, Debug)]
pub struct Comparison {
    /// The class of each cell (same dims and box as the inputs).
    pub class: Grid3<u8>,
    /// Cells per class, indexed by class.
    pub counts: [usize; 4],
}

impl Comparison {
    pub const NEITHER: u8 = 0;
    pub const BOTH: u8 = 1;
    pub const CONSERVATIVE_ONLY: u8 = 2;
    pub const SLICES_ONLY: u8 = 3;
    /// Names of the classes, indexed by class.
    pub const NAMES: [&'static str; 4] = ["neither", "both", "conservative only", "slices only"];
}

/// Compares the conservative voxelisation `conservative` with the slice voxelisation `slices`
/// cell by cell (see [`Comparison`]); refuses volumes of different dims.
///
/// # Errors
/// A shape error if the two voxelisations have different dims.
pub fn compare(conservative: &Voxels, slices: &Voxels) -> Result<Comparison> {
    let (a, b) = (&conservative.density, &slices.density);
    if a.dims != b.dims {
        return Err(Error::Shape {
            what: "slice voxelisation".into(),
            got: b.dims.to_vec(),
            expected: format!("{:?}, the conservative voxelisation's dims", a.dims),
        });
    }
    let mut counts = [0usize; 4];
    let data: Vec<u8> = a
        .data
        .iter()
        .zip(&b.data)
        .map(|(&x, &y)| {
            let c = match (x > 0.0, y > 0.0) {
                (false, false) => Comparison::NEITHER,
                (true, true) => Comparison::BOTH,
                (true, false) => Comparison::CONSERVATIVE_ONLY,
                (false, true) => Comparison::SLICES_ONLY,
            };
            counts[c as usize] += 1;
            c
        })
        .collect();
    Ok(Comparison {
        class: Grid3 {
            dims: a.dims,
            min: a.min,
            max: a.max,
            data,
        },
        counts,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::tri_box_overlap;

    /// Independent reference for the SAT test: clip the triangle by the six box planes
    /// (Sutherland–Hodgman) and check that something is left.
    fn clip_nonempty(centre: DVec3, half: DVec3, tri: [DVec3; 3]) -> bool {
        let mut p = tri.to_vec();
        for a in 0..3 {
            p = clip(&p, a, centre[a] - half[a], false);
            if p.is_empty() {
                return false;
            }
            p = clip(&p, a, centre[a] + half[a], true);
            if p.is_empty() {
                return false;
            }
        }
        true
    }

    #[test]
    fn sat_overlap_matches_polygon_clipping_reference() {
        let mut g = crate::num::rng::Lcg(99);
        let mut r = || g.range(-1.0, 1.0);
        let half = DVec3::new(0.3, 0.2, 0.25);
        let mut hits = 0;
        for _ in 0..5000 {
            let tri = [
                DVec3::new(r(), r(), r()),
                DVec3::new(r(), r(), r()),
                DVec3::new(r(), r(), r()),
            ];
            let a = tri_box_overlap(DVec3::ZERO, half, tri);
            let b = clip_nonempty(DVec3::ZERO, half, tri);
            if a != b {
                // disagreement only allowed when touching (measure-zero); shrink/grow to check
                let shr = tri_box_overlap(DVec3::ZERO, half * (1.0 - 1e-9), tri);
                let gro = tri_box_overlap(DVec3::ZERO, half * (1.0 + 1e-9), tri);
                assert!(shr != gro, "{tri:?}: sat {a}, clip {b}");
            }
            hits += a as usize;
        }
        assert!(hits > 500 && hits < 4500);
    }
}
