//! RBF culling for the exact renderer: the Gaussians that matter for one view segment and light.

use crate::geometry::closest_on_triangle;
use crate::smoke::model::{Rbf, SQRT_PI};
use glam::DVec3;

/// The Gaussians that matter for the view segment a → b lit from s: each Gaussian's bound
/// c·max(1, √π/a)·e^{−a²d²} (d its distance to the triangle (a, b, s)) bounds both its density
/// on the segment and its optical depth along any segment inside the triangle; Gaussians are
/// dropped smallest bound first while the dropped bounds sum to at most `budget`.
pub fn cull(rbfs: &[Rbf], a: DVec3, b: DVec3, s: DVec3, budget: f64) -> Vec<Rbf> {
    let mut bounds: Vec<(f64, usize)> = rbfs
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let q = closest_on_triangle(r.center, a, b, s);
            let d2 = (q - r.center).length_squared();
            let w = r.inverse_width;
            let bound = r.density * (SQRT_PI / w).max(1.0) * libm::exp(-(w * w) * d2);
            (bound, i)
        })
        .collect();
    // a bound above the budget is never dropped: sort the others only (the keys are distinct,
    // so the unstable sort gives the stable order)
    bounds.retain(|b| !(b.0 > budget));
    bounds.sort_unstable_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
    let mut dropped = 0.0;
    let mut keep = vec![true; rbfs.len()];
    for &(bd, i) in &bounds {
        if dropped + bd > budget {
            break;
        }
        dropped += bd;
        keep[i] = false;
    }
    rbfs.iter()
        .zip(keep)
        .filter(|(_, k)| *k)
        .map(|(r, _)| *r)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference: each dropped Gaussian's bound, recomputed by brute force (its largest
    /// density over a dense sampling of the triangle is at most the bound), and the dropped
    /// bounds sum to at most the budget.
    #[test]
    fn culled_gaussians_stay_within_the_budget() {
        let mut g = crate::num::rng::Lcg(17);
        let rbfs: Vec<Rbf> = (0..80)
            .map(|_| Rbf {
                center: DVec3::new(g.range(-2.0, 2.0), g.range(-2.0, 2.0), g.range(-2.0, 2.0)),
                density: g.range(0.1, 2.0),
                inverse_width: g.range(0.5, 6.0),
            })
            .collect();
        let (a, b, s) = (
            DVec3::new(-1.0, 0.0, 0.0),
            DVec3::new(1.0, 0.2, 0.0),
            DVec3::Y,
        );
        let budget = 0.05;
        let kept = cull(&rbfs, a, b, s, budget);
        assert!(kept.len() < rbfs.len() && !kept.is_empty());
        let mut dropped = 0.0;
        for r in rbfs.iter().filter(|r| !kept.contains(r)) {
            let n = 50;
            let mut peak: f64 = 0.0;
            for i in 0..=n {
                for j in 0..=(n - i) {
                    let (u, v) = (i as f64 / n as f64, j as f64 / n as f64);
                    peak = peak.max(r.eval(a + u * (b - a) + v * (s - a)));
                }
            }
            dropped += peak;
        }
        assert!(dropped <= budget, "{dropped}");
    }
}
