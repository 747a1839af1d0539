//! Closed-form integrals of one piece along a ray shared by the integrators: the vertical
//! factor ρ^Y alone ([`vertical_integral`]) and a piece of infinite length
//! (`infinite_piece`).

use super::model::{Layer, Vertical};
use super::ray::Ray;
use crate::num::expint::{piece_integral, MAX_LEN};

/// `∫_a^b ρ^Y(y(t)) dt` along a ray, in closed form (split where the ray crosses `fog_y`);
/// `b` finite.
pub fn vertical_integral(v: &Vertical, ray: &Ray, a: f64, b: f64) -> f64 {
    let va = v.along(ray.origin.y, ray.dir.y);
    let t_split = va.t_split;
    let expo = |t: f64| va.exponent(t);
    let one = [1.0];
    if t_split > a && t_split < b {
        piece_integral(&one, t_split - a, expo(a), 0.0)
            + piece_integral(&one, b - t_split, 0.0, expo(b))
    } else {
        piece_integral(&one, b - a, expo(a), expo(b))
    }
}

/// A piece of infinite length: the ray does not move horizontally (or not measurably), so
/// ρ^XZ is the constant value at the piece's start; the vertical integral is
/// `e^{−λ|y_r|}/(λ|dy|)` when moving away from `fog_y`, infinite for γ = 1.
pub(crate) fn infinite_piece(
    layer: &Layer,
    cell: [usize; 2],
    a: [f64; 2],
    v: &Vertical,
    yr: f64,
    dy: f64,
    q: &mut [f64; MAX_LEN],
) -> f64 {
    let n = layer.segment_poly(cell, a, a, q);
    let c = if n > 0 { q[0] } else { 0.0 };
    if c == 0.0 {
        return 0.0;
    }
    let away = dy * yr >= 0.0 && dy != 0.0;
    if v.lambda > 0.0 && away {
        c * libm::exp(-v.lambda * yr.abs()) / (v.lambda * dy.abs())
    } else {
        c * f64::INFINITY
    }
}
