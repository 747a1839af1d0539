//! Triangle meshes: OBJ loading (tobj), well-formedness checks (12.3.5.2 needs a clear inside
//! and outside), brute-force first hits and shadow tests (references for
//! [`crate::grid::TriGrid`]), and the Newell teapot tessellated from its
//! public-domain Bézier patches.

use super::scene::{Material, MeshDesc, MeshSource, Scene};
use crate::error::{Error, Result};
use crate::geometry::ray_triangle;
pub use crate::grid::TriGrid;
use glam::DVec3;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Largest accepted number of triangles (or vertices) in one mesh.
pub const MAX_TRIANGLES: usize = 1 << 24;

/// Largest OBJ file read (2 GiB): beyond any mesh of [`MAX_TRIANGLES`] the voxeliser can use.
pub const MAX_OBJ_BYTES: u64 = 1 << 31;

/// What the checks found; a mesh is well formed when closed, manifold and consistently wound.
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct MeshCheck {
    pub vertices: usize,
    pub triangles: usize,
    /// Triangles with two equal vertices or zero area (dropped).
    pub degenerate: usize,
    /// Edges used by one triangle only (the mesh is open).
    pub boundary_edges: usize,
    /// Edges used by more than two triangles.
    pub non_manifold_edges: usize,
    /// Edges used twice in the same direction (inconsistent winding).
    pub inconsistent_edges: usize,
}

impl MeshCheck {
    pub fn well_formed(&self) -> bool {
        self.boundary_edges == 0 && self.non_manifold_edges == 0 && self.inconsistent_edges == 0
    }
    pub fn summary(&self) -> String {
        if self.well_formed() {
            return format!("well formed ({} triangles)", self.triangles);
        }
        format!(
            "not well formed: {} boundary edges (open), {} non-manifold edges, {} edges with \
             inconsistent winding, {} degenerate triangles dropped, of {} triangles; 12.3.5.2's \
             self-occlusion rule assumes a clear inside and outside",
            self.boundary_edges,
            self.non_manifold_edges,
            self.inconsistent_edges,
            self.degenerate,
            self.triangles
        )
    }
}

/// A triangle mesh in world space with its material.
#[derive(Clone, Debug)]
pub struct Mesh {
    pub path: PathBuf,
    pub positions: Vec<DVec3>,
    pub triangles: Vec<[u32; 3]>,
    pub check: MeshCheck,
    pub extinction: f64,
    pub material: Material,
}

impl Mesh {
    /// The vertices of triangle `t`.
    #[inline]
    pub fn tri(&self, t: usize) -> [DVec3; 3] {
        let [a, b, c] = self.triangles[t];
        [
            self.positions[a as usize],
            self.positions[b as usize],
            self.positions[c as usize],
        ]
    }
}

impl crate::grid::Triangles for Mesh {
    fn len(&self) -> usize {
        self.triangles.len()
    }
    fn triangle(&self, t: usize) -> [DVec3; 3] {
        self.tri(t)
    }
}

/// Counts boundary, non-manifold and inconsistently wound edges, and drops degenerate
/// triangles.
pub fn check_mesh(positions: &[DVec3], tris: &mut Vec<[u32; 3]>) -> MeshCheck {
    let before = tris.len();
    tris.retain(|&[a, b, c]| {
        if a == b || b == c || a == c {
            return false;
        }
        let (p, q, r) = (
            positions[a as usize],
            positions[b as usize],
            positions[c as usize],
        );
        (q - p).cross(r - p).length_squared() > 0.0
    });
    let mut edges: HashMap<(u32, u32), (u32, u32)> = HashMap::new();
    for &[a, b, c] in tris.iter() {
        for (u, v) in [(a, b), (b, c), (c, a)] {
            let e = edges.entry((u.min(v), u.max(v))).or_insert((0, 0));
            if u < v {
                e.0 += 1
            } else {
                e.1 += 1
            }
        }
    }
    let mut m = MeshCheck {
        vertices: positions.len(),
        triangles: tris.len(),
        degenerate: before - tris.len(),
        ..Default::default()
    };
    let mut counts: Vec<_> = edges.into_values().collect();
    counts.sort_unstable();
    for (f, b) in counts {
        match f + b {
            1 => m.boundary_edges += 1,
            2 => {
                if f != 1 {
                    m.inconsistent_edges += 1
                }
            }
            _ => m.non_manifold_edges += 1,
        }
    }
    m
}

/// Reads an OBJ file (polygons triangulated), refusing non-finite coordinates, bad indices and
/// absurd sizes; errors name the file.
///
/// # Errors
/// Those of [`crate::io::read_bytes`] (a regular file of at most [`MAX_OBJ_BYTES`], within
/// the memory budget); a format error (naming the file) for an unparsable OBJ, non-finite coordinates, out-of-range indices or no faces.
pub fn load_obj(path: &Path) -> Result<(Vec<DVec3>, Vec<[u32; 3]>)> {
    let bytes = crate::io::read_bytes(path, MAX_OBJ_BYTES, "an OBJ file")?;
    crate::io::note_input(path);
    let opts = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ..Default::default()
    };
    // materials are not used: `mtllib` lines open nothing (a hostile one could name a device)
    let (models, _) = tobj::load_obj_buf(&mut std::io::Cursor::new(&bytes), &opts, |_| {
        Err(tobj::LoadError::OpenFileFailed)
    })
    .map_err(|e| Error::format(path, format!("cannot read OBJ: {e}")))?;
    let mut positions = Vec::new();
    let mut tris = Vec::new();
    for m in &models {
        let base = positions.len();
        let p = &m.mesh.positions;
        if p.len() % 3 != 0 || m.mesh.indices.len() % 3 != 0 {
            return Err(Error::format(
                path,
                format!("model `{}` is malformed", m.name),
            ));
        }
        for (i, c) in p.chunks(3).enumerate() {
            let v = DVec3::new(c[0] as f64, c[1] as f64, c[2] as f64);
            if !v.is_finite() {
                return Err(Error::format(
                    path,
                    format!("model `{}`: vertex {i} is not finite", m.name),
                ));
            }
            positions.push(v);
        }
        let nv = p.len() / 3;
        for t in m.mesh.indices.chunks(3) {
            if t.iter().any(|&i| i as usize >= nv) {
                return Err(Error::format(
                    path,
                    format!("model `{}`: face index out of range", m.name),
                ));
            }
            tris.push([
                (t[0] as usize + base) as u32,
                (t[1] as usize + base) as u32,
                (t[2] as usize + base) as u32,
            ]);
        }
        if positions.len() > MAX_TRIANGLES || tris.len() > MAX_TRIANGLES {
            return Err(Error::format(
                path,
                format!("more than {MAX_TRIANGLES} vertices or triangles"),
            ));
        }
    }
    if tris.is_empty() {
        return Err(Error::format(path, "the OBJ holds no faces"));
    }
    Ok((positions, tris))
}

/// Writes an OBJ (1-based indices), atomically.
///
/// # Errors
/// An I/O error (naming the file) if it cannot be written or renamed into place.
pub fn write_obj(path: &Path, positions: &[DVec3], tris: &[[u32; 3]]) -> Result<()> {
    use std::io::Write;
    crate::io::atomic_write(path, |w| {
        let io = |e| Error::io(path, e);
        writeln!(w, "# written by brume").map_err(io)?;
        for p in positions {
            writeln!(w, "v {:?} {:?} {:?}", p.x, p.y, p.z).map_err(io)?;
        }
        for t in tris {
            writeln!(w, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1).map_err(io)?;
        }
        Ok(())
    })
}

fn bernstein(t: f64) -> [f64; 4] {
    let s = 1.0 - t;
    [s * s * s, 3.0 * t * s * s, 3.0 * t * t * s, t * t * t]
}

/// Newell's teapot, each of its 32 bicubic patches tessellated into `n`×`n` quads (two
/// triangles each), y up (the patch data's z axis), seams welded, degenerate triangles at the
/// poles dropped. Height 3.15, spout to handle −3 … 3.525 in x. Not well formed, as the
/// original (the lid and body do not meet and spout and handle pierce the body):
/// [`check_mesh`] reports it.
pub fn teapot(n: usize) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    use super::teapot_data::{PATCHES, POINTS};
    let n = n.clamp(1, 64);
    let mut positions: Vec<DVec3> = Vec::new();
    let mut index: HashMap<[i64; 3], u32> = HashMap::new();
    let mut tris = Vec::new();
    let q = 1e9;
    for patch in PATCHES.iter() {
        let mut ids = vec![0u32; (n + 1) * (n + 1)];
        for i in 0..=n {
            let bu = bernstein(i as f64 / n as f64);
            for j in 0..=n {
                let bv = bernstein(j as f64 / n as f64);
                let mut p = DVec3::ZERO;
                for (r, bur) in bu.iter().enumerate() {
                    for (c, bvc) in bv.iter().enumerate() {
                        let cp = POINTS[patch[r * 4 + c] as usize];
                        p += bur * bvc * DVec3::new(cp[0], cp[2], -cp[1]);
                    }
                }
                let key = [
                    (p.x * q).round() as i64,
                    (p.y * q).round() as i64,
                    (p.z * q).round() as i64,
                ];
                let id = *index.entry(key).or_insert_with(|| {
                    positions.push(p);
                    (positions.len() - 1) as u32
                });
                ids[i * (n + 1) + j] = id;
            }
        }
        for i in 0..n {
            for j in 0..n {
                let a = ids[i * (n + 1) + j];
                let b = ids[(i + 1) * (n + 1) + j];
                let c = ids[(i + 1) * (n + 1) + j + 1];
                let d = ids[i * (n + 1) + j + 1];
                // Newell's patches are wound inward; flipped so that normals point outward
                tris.push([a, c, b]);
                tris.push([a, d, c]);
            }
        }
    }
    (positions, tris)
}

/// Loads every `[[mesh]]` of the scene (scaled, then translated) and checks it.
///
/// # Errors
/// The first entry's error from [`load_mesh`].
pub fn load_scene_meshes(scene: &Scene) -> Result<Vec<Mesh>> {
    scene.meshes.iter().map(load_mesh).collect()
}

/// Loads one mesh entry.
///
/// # Errors
/// [`load_obj`]'s errors for an OBJ source (the built-in teapot cannot fail).
pub fn load_mesh(d: &MeshDesc) -> Result<Mesh> {
    let (path, (mut positions, mut tris)) = match &d.source {
        MeshSource::Obj(p) => (p.clone(), load_obj(p)?),
        MeshSource::Teapot(n) => (PathBuf::from("builtin:teapot"), teapot(*n)),
    };
    for p in positions.iter_mut() {
        *p = *p * d.scale + d.translate;
    }
    let check = check_mesh(&positions, &mut tris);
    Ok(Mesh {
        path,
        positions,
        triangles: tris,
        check,
        extinction: d.extinction,
        material: d.material,
    })
}

/// The nearest hit of a ray among all meshes: (t, mesh index, unit geometric normal facing the
/// ray's origin).
pub fn first_hit(meshes: &[Mesh], o: DVec3, d: DVec3, t_max: f64) -> Option<(f64, usize, DVec3)> {
    let mut best: Option<(f64, usize, DVec3)> = None;
    for (mi, m) in meshes.iter().enumerate() {
        for t in 0..m.triangles.len() {
            let tri = m.tri(t);
            if let Some(th) = ray_triangle(o, d, tri, 0.0) {
                if th < t_max && best.map_or(true, |b| th < b.0) {
                    let mut n = (tri[1] - tri[0]).cross(tri[2] - tri[0]).normalize();
                    if n.dot(d) > 0.0 {
                        n = -n;
                    }
                    best = Some((th, mi, n));
                }
            }
        }
    }
    best
}

/// Whether the open segment p → s crosses a mesh triangle (brute force; [`TriGrid::blocked`]
/// gives the same answer faster). See also [`first_hit`], its first-hit sibling.
pub fn segment_blocked(meshes: &[Mesh], p: DVec3, s: DVec3) -> bool {
    let d = s - p;
    for m in meshes {
        for t in 0..m.triangles.len() {
            if let Some(th) = ray_triangle(p, d, m.tri(t), 1e-9) {
                if th < 1.0 - 1e-9 {
                    return true;
                }
            }
        }
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube() -> (Vec<DVec3>, Vec<[u32; 3]>) {
        let p: Vec<DVec3> = (0..8)
            .map(|i| DVec3::new((i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64))
            .collect();
        let quads = [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ];
        let mut t = Vec::new();
        for q in quads {
            t.push([q[0], q[1], q[2]]);
            t.push([q[0], q[2], q[3]]);
        }
        (p, t)
    }

    #[test]
    fn closed_cube_is_well_formed_and_defects_are_reported() {
        let (p, mut t) = cube();
        assert!(check_mesh(&p, &mut t.clone()).well_formed());
        t.pop();
        let c = check_mesh(&p, &mut t.clone());
        assert_eq!(c.boundary_edges, 3);
        let (p, mut t) = cube();
        t[0] = [t[0][0], t[0][2], t[0][1]];
        let c = check_mesh(&p, &mut t);
        assert!(c.inconsistent_edges > 0 && !c.well_formed());
    }

    #[test]
    fn teapot_round_trips_through_obj_and_is_reported_open() {
        let (p, t) = teapot(4);
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("teapot.obj");
        write_obj(&f, &p, &t).unwrap();
        let (p2, t2) = load_obj(&f).unwrap();
        assert_eq!(t2.len(), t.len());
        for (ta, tb) in t.iter().zip(&t2) {
            for k in 0..3 {
                let (a, b) = (p[ta[k] as usize], p2[tb[k] as usize]);
                assert!((a - b).length() < 1e-6, "{a} vs {b}");
            }
        }
        let mut t3 = t.clone();
        let c = check_mesh(&p, &mut t3);
        assert!(c.degenerate > 0 && !c.well_formed(), "{c:?}");
        // outward winding: the signed volume Σ a·(b×c)/6 is positive
        let vol: f64 = t3
            .iter()
            .map(|tr| {
                let (a, b, c) = (p[tr[0] as usize], p[tr[1] as usize], p[tr[2] as usize]);
                a.dot(b.cross(c)) / 6.0
            })
            .sum();
        assert!(vol > 20.0, "signed volume {vol}");
        // bounding box of the classic teapot (y up)
        let (mn, mx) = p
            .iter()
            .fold((DVec3::splat(1e9), DVec3::splat(-1e9)), |(a, b), v| {
                (a.min(*v), b.max(*v))
            });
        assert!((mn.y - 0.0).abs() < 1e-12 && (mx.y - 3.15).abs() < 1e-12);
        assert!(
            (mn.x + 3.0).abs() < 0.01 && mx.x > 3.3 && mx.x < 3.53,
            "{mn} {mx}"
        );
    }

    #[test]
    fn bad_obj_files_are_refused_with_the_file_named() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("bad.obj");
        std::fs::write(&f, "v 0 0 0\nv 1 0 0\nf 1 2 9\n").unwrap();
        let e = load_obj(&f).unwrap_err().to_string();
        assert!(e.contains("bad.obj"), "{e}");
        std::fs::write(&f, "v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
        assert!(load_obj(&f).is_err());
        assert!(load_obj(&dir.path().join("missing.obj")).is_err());
    }
}
