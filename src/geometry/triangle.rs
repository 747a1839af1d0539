//! Triangles: the ray–triangle intersection (Möller–Trumbore), the triangle–box overlap test
//! (separating axes) and the closest point of a triangle to a point.

use glam::DVec3;

/// Möller–Trumbore ray–triangle intersection: the parameter t > `t_min` of the hit (in
/// units of `d`), or `None`. Exact up to rounding; rays within ~1e-12 relative of an edge may
/// hit either side.
pub fn ray_triangle(o: DVec3, d: DVec3, tri: [DVec3; 3], t_min: f64) -> Option<f64> {
    let e1 = tri[1] - tri[0];
    let e2 = tri[2] - tri[0];
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let inv = 1.0 / det;
    let s = o - tri[0];
    let u = s.dot(p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let qv = s.cross(e1);
    let v = d.dot(qv) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = e2.dot(qv) * inv;
    (t > t_min).then_some(t)
}

/// Separating-axis test: does the triangle meet the closed box `centre ± half`?
/// Exact up to rounding of the projections (touching counts as overlap).
pub fn tri_box_overlap(centre: DVec3, half: DVec3, tri: [DVec3; 3]) -> bool {
    let v = [tri[0] - centre, tri[1] - centre, tri[2] - centre];
    // box face normals
    for a in 0..3 {
        let mn = v[0][a].min(v[1][a]).min(v[2][a]);
        let mx = v[0][a].max(v[1][a]).max(v[2][a]);
        if mn > half[a] || mx < -half[a] {
            return false;
        }
    }
    let e = [v[1] - v[0], v[2] - v[1], v[0] - v[2]];
    // triangle normal
    let n = e[0].cross(e[1]);
    let r = half.x * n.x.abs() + half.y * n.y.abs() + half.z * n.z.abs();
    let d = n.dot(v[0]);
    if d.abs() > r {
        return false;
    }
    // nine edge × axis directions
    for ed in e {
        for a in 0..3 {
            let mut axis = DVec3::ZERO;
            axis[a] = 1.0;
            let ax = ed.cross(axis);
            if ax == DVec3::ZERO {
                continue;
            }
            let p = [ax.dot(v[0]), ax.dot(v[1]), ax.dot(v[2])];
            let mn = p[0].min(p[1]).min(p[2]);
            let mx = p[0].max(p[1]).max(p[2]);
            let r = half.x * ax.x.abs() + half.y * ax.y.abs() + half.z * ax.z.abs();
            if mn > r || mx < -r {
                return false;
            }
        }
    }
    true
}

/// Closest point of triangle (a, b, c) to p (Ericson, Real-Time Collision Detection 5.1.5).
pub fn closest_on_triangle(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> DVec3 {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    if !denom.is_finite() {
        // degenerate triangle: nearest of the three edges' end points
        let mut best = a;
        for q in [b, c] {
            if (q - p).length_squared() < (best - p).length_squared() {
                best = q;
            }
        }
        return best;
    }
    a + ab * (vb * denom) + ac * (vc * denom)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ray_triangle_hits_inside_misses_outside() {
        let tri = [DVec3::ZERO, DVec3::X, DVec3::Y];
        let t = ray_triangle(DVec3::new(0.2, 0.2, 1.0), -DVec3::Z, tri, 0.0).unwrap();
        assert!((t - 1.0).abs() < 1e-15);
        assert!(ray_triangle(DVec3::new(0.8, 0.8, 1.0), -DVec3::Z, tri, 0.0).is_none());
    }

    /// Reference for the ray–triangle test: the ray's crossing of the triangle's plane, tested
    /// for being inside by the signs of the three edge cross products.
    #[test]
    fn ray_triangle_matches_plane_crossing_reference() {
        let mut g = crate::num::rng::Lcg(11);
        let mut r = || g.range(-1.0, 1.0);
        let mut hits = 0;
        for _ in 0..4000 {
            let tri = [
                DVec3::new(r(), r(), r()),
                DVec3::new(r(), r(), r()),
                DVec3::new(r(), r(), r()),
            ];
            let o = DVec3::new(r(), r(), r()) * 3.0;
            // aimed at a point of the triangle's plane near it (about half inside)
            let (u, v) = (0.5 * (r() + 1.0), 0.5 * (r() + 1.0));
            let aim = tri[0] + u * (tri[1] - tri[0]) + v * (tri[2] - tri[0]);
            let d = (aim - o) * (1.0 + 0.5 * r());
            let n = (tri[1] - tri[0]).cross(tri[2] - tri[0]);
            let t = n.dot(tri[0] - o) / n.dot(d);
            let x = o + t * d;
            let side = |a: DVec3, b: DVec3| (b - a).cross(x - a).dot(n);
            let s = [
                side(tri[0], tri[1]),
                side(tri[1], tri[2]),
                side(tri[2], tri[0]),
            ];
            let margin = 1e-9 * n.length();
            let inside = s.iter().all(|&v| v > margin) && t > 1e-9;
            let outside = s.iter().any(|&v| v < -margin) || t < -1e-9;
            let got = ray_triangle(o, d, tri, 0.0);
            if inside {
                let th = got.expect("hit inside");
                assert!((th - t).abs() < 1e-9 * (1.0 + t.abs()), "{th} vs {t}");
                hits += 1;
            } else if outside {
                assert!(got.is_none(), "{tri:?} {o} {d}");
            }
        }
        assert!(hits > 200, "{hits}");
    }

    /// Reference for the closest point: the minimum over a dense barycentric sampling.
    #[test]
    fn closest_point_is_no_farther_than_any_sampled_point_of_the_triangle() {
        let mut g = crate::num::rng::Lcg(5);
        let mut r = || g.range(-1.0, 1.0);
        for _ in 0..200 {
            let (a, b, c) = (
                DVec3::new(r(), r(), r()),
                DVec3::new(r(), r(), r()),
                DVec3::new(r(), r(), r()),
            );
            let p = DVec3::new(r(), r(), r()) * 2.0;
            let q = closest_on_triangle(p, a, b, c);
            let dq = (q - p).length();
            let n = 60;
            let mut best = f64::INFINITY;
            for i in 0..=n {
                for j in 0..=(n - i) {
                    let (u, v) = (i as f64 / n as f64, j as f64 / n as f64);
                    let x = a + u * (b - a) + v * (c - a);
                    best = best.min((x - p).length());
                }
            }
            assert!(dq <= best + 1e-12, "{dq} > sampled {best}");
            // and it is (close to) a point of the triangle: within the sampling's spacing
            assert!(best - dq < 0.05 * (b - a).length().max((c - a).length()));
        }
        // degenerate triangle: an end point
        let z = DVec3::ZERO;
        assert_eq!(closest_on_triangle(DVec3::X, z, z, z), z);
    }

    /// Reference for the overlap test: a dense point sampling of the triangle, any point inside
    /// the (slightly shrunk) box means overlap; overlap must then be reported.
    #[test]
    fn tri_box_overlap_is_reported_whenever_a_sampled_point_lies_in_the_box() {
        let mut g = crate::num::rng::Lcg(3);
        let mut r = || g.range(-1.0, 1.0);
        let half = DVec3::new(0.3, 0.2, 0.25);
        let inner = half * (1.0 - 1e-9);
        for _ in 0..1000 {
            let tri = [
                DVec3::new(r(), r(), r()),
                DVec3::new(r(), r(), r()),
                DVec3::new(r(), r(), r()),
            ];
            let n = 40;
            let mut any = false;
            for i in 0..=n {
                for j in 0..=(n - i) {
                    let (u, v) = (i as f64 / n as f64, j as f64 / n as f64);
                    let x = tri[0] + u * (tri[1] - tri[0]) + v * (tri[2] - tri[0]);
                    any |= x.abs().cmple(inner).all();
                }
            }
            if any {
                assert!(tri_box_overlap(DVec3::ZERO, half, tri), "{tri:?}");
            }
        }
    }
}
