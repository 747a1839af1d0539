//! The part of a ray that can meet the fog: the fog's horizontal box and the slab
//! `|y − fog_y| ≤ H` around its reference altitude.

use super::model::FogModel;
use super::ray::Ray;

/// The ray's parameter interval inside the fog's horizontal bounding box and (when
/// `slab` is finite) the slab `|y − fog_y| ≤ slab`; `None` if it misses.
pub fn fog_interval(model: &FogModel, ray: &Ray, slab: f64) -> Option<(f64, f64)> {
    let b = model.bbox_xz();
    let mut lo = 0.0f64;
    let mut hi = ray.t_max;
    let axes = [
        (ray.origin.x, ray.dir.x, b[0][0], b[0][1]),
        (ray.origin.z, ray.dir.z, b[1][0], b[1][1]),
        (
            ray.origin.y,
            ray.dir.y,
            model.vertical.fog_y - slab,
            model.vertical.fog_y + slab,
        ),
    ];
    for (k, &(o, d, mn, mx)) in axes.iter().enumerate() {
        if k == 2 && !slab.is_finite() {
            continue;
        }
        if d == 0.0 {
            if !(o >= mn && o <= mx) {
                return None;
            }
            continue;
        }
        let (a, c) = ((mn - o) / d, (mx - o) / d);
        let (near, far) = if d > 0.0 { (a, c) } else { (c, a) };
        lo = lo.max(near);
        hi = hi.min(far);
    }
    if lo < hi {
        Some((lo, hi))
    } else {
        None
    }
}

/// Half-height `H` of the slab outside which ρ^Y < `tol`: `γ^H = tol`, i.e.
/// `H = ln(tol)/ln(γ)`; `∞` for γ = 1.
pub fn slab_height(gamma: f64, tol: f64) -> f64 {
    if gamma >= 1.0 {
        f64::INFINITY
    } else {
        libm::log(tol) / libm::log(gamma)
    }
}
