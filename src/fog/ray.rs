//! The ray every fog integrator integrates along.

use crate::error::{Error, Result};
use glam::DVec3;

/// A ray `origin + t·dir`, `t ∈ [0, t_max]`, `dir` of unit length, `t_max` possibly `+∞`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    pub origin: DVec3,
    pub dir: DVec3,
    pub t_max: f64,
}

impl Ray {
    /// A ray from an origin, a direction of any non-zero finite length (normalised here) and
    /// `t_max ≥ 0` (world units along the ray, `+∞` allowed). `index` names the ray in errors.
    ///
    /// Normalisation is scale-invariant ([`crate::num::unit::normalize`]): any finite non-zero
    /// vector, subnormal components included, gives `dir/|dir|` within 2 ulp per component.
    ///
    /// # Errors
    /// [`Error::Parameter`] for a non-finite origin, a zero or non-finite direction, or a negative
    /// or NaN `t_max`.
    pub fn new(origin: DVec3, dir: DVec3, t_max: f64, index: usize) -> Result<Ray> {
        if !origin.is_finite() {
            return Err(Error::param(
                format!("ray {index} origin"),
                "three finite numbers",
                format!("{origin}"),
            ));
        }
        let d = match crate::num::unit::normalize(dir) {
            Some(d) => d,
            None => {
                return Err(Error::param(
                    format!("ray {index} direction"),
                    "a finite non-zero vector",
                    format!("{dir}"),
                ))
            }
        };
        if !(t_max >= 0.0) {
            return Err(Error::param(
                format!("ray {index} t_max"),
                "a length ≥ 0 (inf allowed)",
                t_max,
            ));
        }
        Ok(Ray {
            origin,
            dir: d,
            t_max,
        })
    }

    /// Point at parameter `t`.
    #[inline]
    pub fn at(&self, t: f64) -> DVec3 {
        self.origin + t * self.dir
    }

    /// Rays from a K×7 array (origin xyz, direction xyz, t_max), as `brume fog optical-depth`
    /// reads them.
    ///
    /// # Errors
    /// [`Error::Shape`] unless the array is K×7; [`Error::NonFinite`] and those of [`Ray::new`]
    /// for an invalid row.
    pub fn from_rows(shape: &[usize], data: &[f64]) -> Result<Vec<Ray>> {
        if shape.len() != 2 || shape[1] != 7 {
            return Err(Error::Shape {
                what: "rays".into(),
                got: shape.to_vec(),
                expected: "K×7 (origin xyz, direction xyz, t_max)".into(),
            });
        }
        data.chunks_exact(7)
            .enumerate()
            .map(|(i, r)| {
                for (k, v) in r.iter().enumerate() {
                    if v.is_nan() || (k < 6 && !v.is_finite()) {
                        return Err(Error::NonFinite {
                            what: "rays".into(),
                            index: vec![i, k],
                            value: *v,
                        });
                    }
                }
                Ray::new(
                    DVec3::new(r[0], r[1], r[2]),
                    DVec3::new(r[3], r[4], r[5]),
                    r[6],
                    i,
                )
            })
            .collect()
    }

    /// The K×7 rows of a list of rays.
    pub fn to_rows(rays: &[Ray]) -> Vec<f64> {
        let mut v = Vec::with_capacity(rays.len() * 7);
        for r in rays {
            v.extend_from_slice(&[
                r.origin.x, r.origin.y, r.origin.z, r.dir.x, r.dir.y, r.dir.z, r.t_max,
            ]);
        }
        v
    }
}
