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
