//! The pinhole look-at camera shared by the fog and smoke scenes (the `[camera]` table).
//!
//! Contract: right-handed, y up; `fov` in degrees across the axis named by `fov_axis` (`y`
//! default; `x`, `y`, `smaller`, `larger` or `diagonal`, as Mitsuba 3 names them); `resolution = [width, height]`; pixel row 0 at the top, column 0 at the left; the
//! ray of pixel (x, y) passes through the pixel's centre (x + ½, y + ½) unless a sub-pixel offset
//! is asked for. Directions are unit length.

use crate::error::{Error, Result};
use glam::DVec3;

/// Which image extent `fov` spans (Mitsuba 3's `fov_axis`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FovAxis {
    /// The width.
    X,
    /// The height.
    #[default]
    Y,
    /// The smaller of width and height (the width of a square image).
    Smaller,
    /// The larger of width and height (the width of a square image).
    Larger,
    /// The diagonal: the rays through opposite corners are `fov` apart.
    Diagonal,
}

/// The `[camera]` table as written in a scene file.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraDesc {
    #[serde(deserialize_with = "crate::fixed_array::exact")]
    pub position: [f64; 3],
    #[serde(deserialize_with = "crate::fixed_array::exact")]
    pub target: [f64; 3],
    #[serde(deserialize_with = "crate::fixed_array::exact")]
    pub up: [f64; 3],
    /// Full field of view in degrees, in (0, 180).
    pub fov: f64,
    #[serde(default)]
    pub fov_axis: FovAxis,
    /// `[width, height]` in pixels.
    #[serde(deserialize_with = "crate::fixed_array::exact")]
    pub resolution: [u32; 2],
}

/// A validated camera with its orthonormal frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    pub position: DVec3,
    /// Unit forward, right and (image) up vectors.
    pub forward: DVec3,
    pub right: DVec3,
    pub up: DVec3,
    pub width: u32,
    pub height: u32,
    /// tan(fov/2) along x and y.
    pub tan_half: [f64; 2],
}

/// Largest accepted image side, in pixels.
pub const MAX_RESOLUTION: u32 = 1 << 15;

impl Camera {
    /// Validates a `[camera]` table; errors name the key (prefixed `camera.`).
    ///
    /// # Errors
    /// [`Error::Parameter`] (`camera.<key>`) for a non-finite vector, a field of view outside
    /// (0, 180) degrees, a resolution outside the accepted sides, a target at the eye or an
    /// `up` vector zero or parallel to the view direction.
    pub fn new(d: &CameraDesc) -> Result<Self> {
        let v = |a: [f64; 3]| DVec3::from_array(a);
        let key = |k: &str, exp: &str, got: String| Error::param(format!("camera.{k}"), exp, got);
        for (k, a) in [("position", d.position), ("target", d.target), ("up", d.up)] {
            if !v(a).is_finite() {
                return Err(key(k, "three finite numbers", format!("{a:?}")));
            }
        }
        if !(d.fov > 0.0 && d.fov < 180.0) {
            return Err(key("fov", "degrees in (0, 180)", d.fov.to_string()));
        }
        let [w, h] = d.resolution;
        if w == 0 || h == 0 || w > MAX_RESOLUTION || h > MAX_RESOLUTION {
            return Err(key(
                "resolution",
                &format!("[width, height] each in 1..={MAX_RESOLUTION}"),
                format!("{:?}", d.resolution),
            ));
        }
        let forward = v(d.target) - v(d.position);
        if !(forward.length() > 0.0) {
            return Err(key(
                "target",
                "a point different from camera.position",
                format!("{:?}", d.target),
            ));
        }
        let forward = forward.normalize();
        let right = forward.cross(v(d.up));
        if !(right.length() > 1e-12 * v(d.up).length()) || !(v(d.up).length() > 0.0) {
            return Err(key(
                "up",
                "a non-zero vector not parallel to the view direction",
                format!("{:?}", d.up),
            ));
        }
        let right = right.normalize();
        let up = right.cross(forward);
        // libm, not the platform's tan: the same bits on every platform (< 1 ulp on (0, π/2),
        // tested below against a double-double reference)
        let t = libm::tan(d.fov.to_radians() * 0.5);
        let aspect = w as f64 / h as f64;
        let across_x = [t, t / aspect];
        let across_y = [t * aspect, t];
        let tan_half = match d.fov_axis {
            FovAxis::Y => across_y,
            FovAxis::X => across_x,
            FovAxis::Smaller if w <= h => across_x,
            FovAxis::Smaller => across_y,
            FovAxis::Larger if w >= h => across_x,
            FovAxis::Larger => across_y,
            FovAxis::Diagonal => {
                let (wf, hf) = (w as f64, h as f64);
                let diag = libm::hypot(wf, hf);
                [t * (wf / diag), t * (hf / diag)]
            }
        };
        Ok(Camera {
            position: v(d.position),
            forward,
            right,
            up,
            width: w,
            height: h,
            tan_half,
        })
    }

    /// Unit direction of the ray through image point (x + ox, y + oy), where (x, y) is a pixel and
    /// (ox, oy) ∈ [0, 1)² the offset within it; (0.5, 0.5) is the pixel centre.
    pub fn direction(&self, x: u32, y: u32, ox: f64, oy: f64) -> DVec3 {
        let sx = (2.0 * (x as f64 + ox) / self.width as f64 - 1.0) * self.tan_half[0];
        let sy = (1.0 - 2.0 * (y as f64 + oy) / self.height as f64) * self.tan_half[1];
        (self.forward + sx * self.right + sy * self.up).normalize()
    }

    /// The ray through the centre of pixel (x, y): (origin, unit direction).
    pub fn pixel_ray(&self, x: u32, y: u32) -> (DVec3, DVec3) {
        (self.position, self.direction(x, y, 0.5, 0.5))
    }

    /// The `n`×`n` stratified sub-pixel offsets (cell centres of an n×n grid) used for `--spp`
    /// = n² supersampling; deterministic.
    pub fn stratified_offsets(n: u32) -> Vec<(f64, f64)> {
        let n = n.max(1);
        let mut out = Vec::with_capacity((n * n) as usize);
        for j in 0..n {
            for i in 0..n {
                out.push(((i as f64 + 0.5) / n as f64, (j as f64 + 0.5) / n as f64));
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn desc() -> CameraDesc {
        CameraDesc {
            position: [0.0, 0.0, 0.0],
            target: [0.0, 0.0, -1.0],
            up: [0.0, 1.0, 0.0],
            fov: 90.0,
            fov_axis: FovAxis::Y,
            resolution: [4, 2],
        }
    }

    #[test]
    fn frame_is_right_handed_row_zero_on_top() {
        let c = Camera::new(&desc()).unwrap();
        assert!((c.right - DVec3::X).length() < 1e-15);
        assert!((c.up - DVec3::Y).length() < 1e-15);
        // top-left pixel looks up and to the left
        let d = c.direction(0, 0, 0.5, 0.5);
        assert!(d.x < 0.0 && d.y > 0.0 && d.z < 0.0);
        // image corner (x = 0, y = 0 offset 0) lies on the fov_y edge: tan = 1 vertically,
        // aspect 2 horizontally
        let e = c.direction(0, 0, 0.0, 0.0);
        assert!((e.y / -e.z - 1.0).abs() < 1e-14);
        assert!((e.x / -e.z + 2.0).abs() < 1e-14);
    }

    #[test]
    fn bad_cameras_name_the_key() {
        let mut d = desc();
        d.up = [0.0, 0.0, -3.0];
        assert!(Camera::new(&d)
            .unwrap_err()
            .to_string()
            .contains("camera.up"));
        let mut d = desc();
        d.resolution = [0, 2];
        assert!(Camera::new(&d)
            .unwrap_err()
            .to_string()
            .contains("camera.resolution"));
        let mut d = desc();
        d.fov = 180.0;
        assert!(Camera::new(&d)
            .unwrap_err()
            .to_string()
            .contains("camera.fov"));
    }

    /// Double-double (≈106-bit) arithmetic for the tan reference: error-free sums and products.
    fn two_sum(a: f64, b: f64) -> (f64, f64) {
        let s = a + b;
        let bb = s - a;
        (s, (a - (s - bb)) + (b - bb))
    }
    fn dd_add(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
        let (s, e) = two_sum(a.0, b.0);
        two_sum(s, e + a.1 + b.1)
    }
    fn dd_mul(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
        let p = a.0 * b.0;
        let e = a.0.mul_add(b.0, -p);
        two_sum(p, e + a.0 * b.1 + a.1 * b.0)
    }
    fn dd_div(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
        let q1 = a.0 / b.0;
        let r = dd_add(a, dd_mul((-q1, 0.0), b));
        let q2 = r.0 / b.0;
        let r = dd_add(r, dd_mul((-q2, 0.0), b));
        let q3 = r.0 / b.0;
        dd_add(two_sum(q1, q2), (q3, 0.0))
    }

    /// tan x for x ∈ (0, π/2) as sin/cos, both by their Taylor series summed in double-double
    /// (no argument reduction needed; the terms' cancellation in cos near π/2 costs < 30 of the
    /// 106 bits for the arguments below).
    fn tan_reference(x: f64) -> (f64, f64) {
        let x2 = dd_mul((x, 0.0), (x, 0.0));
        let (mut s, mut c) = ((x, 0.0), (1.0, 0.0));
        let (mut ts, mut tc) = ((x, 0.0), (1.0, 0.0));
        for k in 1..40 {
            let n = (2 * k) as f64;
            tc = dd_div(dd_mul(tc, x2), (-(n - 1.0) * n, 0.0));
            ts = dd_div(dd_mul(ts, x2), (-n * (n + 1.0), 0.0));
            c = dd_add(c, tc);
            s = dd_add(s, ts);
        }
        dd_div(s, c)
    }

    /// `libm::tan` on the camera's range fov/2 ∈ (0, π/2) (fov in (0°, 180°)) is within 1 ulp
    /// of the double-double reference, the bound libm documents; plus the published IEEE value
    /// tan(fl(π/4)) = 0.9999999999999999.
    /// The angle between the rays through image points (x0, y0) and (x1, y1) (pixel units from
    /// the top-left corner).
    fn angle(c: &Camera, p0: [f64; 2], p1: [f64; 2]) -> f64 {
        let d = |p: [f64; 2]| c.direction(0, 0, p[0], p[1]);
        d(p0).angle_between(d(p1)).to_degrees()
    }

    #[test]
    fn fov_axis_spans_the_named_extent() {
        // 300×200 and 200×300: the rays through the ends of the named extent are fov apart
        for (w, h) in [(300u32, 200u32), (200, 300), (250, 250)] {
            let (wf, hf) = (w as f64, h as f64);
            let width = ([0.0, hf / 2.0], [wf, hf / 2.0]);
            let height = ([wf / 2.0, 0.0], [wf / 2.0, hf]);
            let diagonal = ([0.0, 0.0], [wf, hf]);
            let (smaller, larger) = if w <= h {
                (width, height)
            } else {
                (height, width)
            };
            for (axis, ends) in [
                (FovAxis::X, width),
                (FovAxis::Y, height),
                (FovAxis::Smaller, smaller),
                (FovAxis::Larger, larger),
                (FovAxis::Diagonal, diagonal),
            ] {
                let d = CameraDesc {
                    position: [0.0, 0.0, 0.0],
                    target: [0.0, 0.0, -1.0],
                    up: [0.0, 1.0, 0.0],
                    fov: 50.0,
                    fov_axis: axis,
                    resolution: [w, h],
                };
                let c = Camera::new(&d).unwrap();
                let a = angle(&c, ends.0, ends.1);
                assert!((a - 50.0).abs() < 1e-9, "{axis:?} {w}x{h}: {a}");
            }
        }
    }

    #[test]
    fn libm_tan_is_within_one_ulp_on_the_fov_range() {
        assert_eq!(libm::tan(std::f64::consts::FRAC_PI_4), 0.9999999999999999);
        let fixtures = [30.0, 38.0, 40.0, 45.0, 50.0, 55.0, 60.0, 90.0];
        let sweep = (1..20_000).map(|i| 180.0 * i as f64 / 20_000.0);
        let mut worst = 0.0f64;
        for fov in fixtures.into_iter().chain(sweep).chain([1e-3, 179.999]) {
            let x = f64::to_radians(fov) * 0.5;
            let t = libm::tan(x);
            let (hi, lo) = tan_reference(x);
            let ulp = f64::from_bits(hi.to_bits() + 1) - hi;
            let err = ((t - hi) - lo).abs() / ulp;
            worst = worst.max(err);
            assert!(
                err < 1.0,
                "fov {fov}: libm::tan({x:e}) = {t:e}, reference {hi:e} + {lo:e}: {err} ulp"
            );
        }
        assert!(worst > 0.0, "the reference carries more bits than f64");
    }
}
