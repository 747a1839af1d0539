//! Maps, fog models and rays shared by the fog skipping tests (tests/fog_skip*.rs).

use brume::fog::{FogModel, LayerExtension, Ray, Vertical};
use brume::num::rng::Lcg;
use glam::DVec3;

/// A `rows × cols` map: `kind` 0 dense random, 1 a few isolated non-zero coefficients, 2 two
/// small clusters (non-negative), 3 all zero, 4 dense with large empty blocks.
pub fn map(rows: usize, cols: usize, kind: u32, rng: &mut Lcg) -> Vec<f64> {
    let mut m = vec![0.0; rows * cols];
    match kind {
        0 => m.iter_mut().for_each(|v| *v = rng.range(-0.3, 1.0)),
        1 => {
            for _ in 0..4 {
                let k = (rng.f() * (rows * cols) as f64) as usize % (rows * cols);
                m[k] = rng.range(-0.5, 1.0);
            }
        }
        2 => {
            for _ in 0..2 {
                let (i0, j0) = (
                    (rng.f() * rows as f64) as usize % rows,
                    (rng.f() * cols as f64) as usize % cols,
                );
                for i in i0..(i0 + 3).min(rows) {
                    for j in j0..(j0 + 2).min(cols) {
                        m[i * cols + j] = rng.range(0.1, 1.0);
                    }
                }
            }
            // a negative zero counts as zero
            m[0] = -0.0;
        }
        4 => {
            for i in 0..rows {
                for j in 0..cols {
                    if (i / 5 + j / 7) % 3 == 0 {
                        m[i * cols + j] = rng.range(0.0, 1.0);
                    }
                }
            }
        }
        _ => {}
    }
    m
}

/// The fog model of map `m` (`rows × cols`, B-spline `order`, zero or periodic extension,
/// vertical decay `gamma`), piece grid from (0.25, −0.5), cell 0.5.
pub fn model(
    m: &[f64],
    rows: usize,
    cols: usize,
    order: usize,
    periodic: bool,
    gamma: f64,
) -> FogModel {
    FogModel::from_fogmap(
        m,
        rows,
        cols,
        order,
        if periodic {
            LayerExtension::Periodic
        } else {
            LayerExtension::Zero
        },
        [0.25, -0.5],
        0.5,
        Vertical::new(gamma, 1.0).unwrap(),
    )
    .unwrap()
}

/// A ray from `o` along `d` up to `t`.
pub fn ray(o: [f64; 3], d: [f64; 3], t: f64) -> Ray {
    Ray::new(DVec3::from_array(o), DVec3::from_array(d), t, 0).unwrap()
}

/// What differs between the skipping tests' ray sets ([`rays`]).
pub struct RaySet<'a> {
    /// Number of random rays (the edge-aligned case adds two more each).
    pub count: usize,
    /// Ray heights, cycled.
    pub heights: &'a [f64],
    /// Half-range of the random direction's y component.
    pub dy: f64,
    /// Whether one ray in eight descends steeply towards `fog_y` (or climbs away).
    pub steep: bool,
}

/// Rays of every kind over the box `b` (world x, z; `h` the cell along z): through the fog,
/// far above it, horizontal, grazing, along cell edges and through corners, finite and
/// infinite.
pub fn rays(rng: &mut Lcg, b: [[f64; 2]; 2], h: f64, set: &RaySet) -> Vec<Ray> {
    let (w, dz) = (b[0][1] - b[0][0], b[1][1] - b[1][0]);
    let mut out = Vec::new();
    for k in 0..set.count {
        let y = set.heights[k % set.heights.len()];
        let o = [
            b[0][0] + rng.range(-0.5, 1.5) * w,
            y + rng.range(-1.0, 1.0) * (k % 3) as f64,
            b[1][0] + rng.range(-0.5, 1.5) * dz,
        ];
        let mut d = [
            rng.range(-1.0, 1.0),
            rng.range(-set.dy, set.dy),
            rng.range(-1.0, 1.0),
        ];
        match k % 8 {
            // horizontal
            0 => d[1] = 0.0,
            // grazing: nearly along x or z
            1 => d = [1.0, rng.range(-1e-3, 1e-3), rng.range(-1e-12, 1e-12)],
            2 => d = [rng.range(-1e-9, 1e-9), -0.01, -1.0],
            // along a cell edge (an exact multiple of the cell from the box's corner)
            3 => {
                let j = (rng.f() * 8.0).floor();
                out.push(ray(
                    [b[0][0] - 1.0, y, b[1][0] + j * h],
                    [1.0, 0.0, 0.0],
                    w + 2.0,
                ));
                out.push(ray(
                    [b[0][0] + j * h, y, b[1][1] + 1.0],
                    [0.0, -1e-6, -1.0],
                    f64::INFINITY,
                ));
                // through cell corners
                d = [1.0, 0.0, 1.0];
            }
            // steeply descending towards fog_y from far above, or climbing away
            4 if set.steep => d[1] = -(0.2 + rng.f()) * d[1].signum(),
            _ => {}
        }
        let t = match k % 5 {
            0 => f64::INFINITY,
            1 => 0.0,
            _ => rng.range(0.0, 3.0) * (w + dz),
        };
        out.push(ray(o, d, t));
    }
    out
}
