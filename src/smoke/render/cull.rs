//! RBF culling for the exact renderer: the Gaussians that matter for one view segment and light.

use crate::geometry::{closest_on_triangle, tri_box_overlap};
use crate::smoke::model::{Rbf, SQRT_PI};
use glam::DVec3;

/// Gaussian `r`'s bound on the triangle (a, b, s) of [`cull`]: c·max(1, √π/a)·e^{−a²d²}, d the
/// distance from its centre to the triangle's computed closest point.
#[inline]
fn bound(r: &Rbf, a: DVec3, b: DVec3, s: DVec3) -> f64 {
    let q = closest_on_triangle(r.center, a, b, s);
    let d2 = (q - r.center).length_squared();
    let w = r.inverse_width;
    r.density * (SQRT_PI / w).max(1.0) * libm::exp(-(w * w) * d2)
}

/// The Gaussians that matter for the view segment a → b lit from s: each Gaussian's bound
/// c·max(1, √π/a)·e^{−a²d²} (d its distance to the triangle (a, b, s)) bounds both its density
/// on the segment and its optical depth along any segment inside the triangle; Gaussians are
/// dropped smallest bound first while the dropped bounds sum to at most `budget`.
///
/// Cost O(N log N) per call; see also [`CullIndex::cull`] (the same list from a spatial index,
/// in O(log N) plus the Gaussians near the triangle).
pub fn cull(rbfs: &[Rbf], a: DVec3, b: DVec3, s: DVec3, budget: f64) -> Vec<Rbf> {
    let all: Vec<usize> = (0..rbfs.len()).collect();
    cull_among(rbfs, &all, a, b, s, budget)
}

/// [`cull`] over the Gaussians `among` (ascending indices into `rbfs`) only, the others taken
/// as dropped: the same list as [`cull`] whenever every Gaussian outside `among` has a bound of
/// exactly `+0` (those are dropped first and leave the dropped sum at `+0`; the rest sort by
/// the same keys, bound then index).
fn cull_among(
    rbfs: &[Rbf],
    among: &[usize],
    a: DVec3,
    b: DVec3,
    s: DVec3,
    budget: f64,
) -> Vec<Rbf> {
    // keyed by the slot in `among`: ascending, so (bound, slot) sorts as (bound, index)
    let mut bounds: Vec<(f64, usize)> = among
        .iter()
        .enumerate()
        .map(|(k, &i)| (bound(&rbfs[i], a, b, s), k))
        .collect();
    // a bound above the budget is never dropped: sort the others only (the keys are distinct,
    // so the unstable sort gives the stable order)
    bounds.retain(|b| !(b.0 > budget));
    bounds.sort_unstable_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
    let mut dropped = 0.0;
    let mut keep = vec![true; among.len()];
    for &(bd, k) in &bounds {
        if dropped + bd > budget {
            break;
        }
        dropped += bd;
        keep[k] = false;
    }
    among
        .iter()
        .zip(keep)
        .filter(|(_, k)| *k)
        .map(|(&i, _)| rbfs[i])
        .collect()
}

/// `e^{−x}` is exactly 0 in `libm::exp` for `x > 745.14`; a Gaussian farther than
/// `REACH/a` from the triangle has `a²d² ≥ 750·1.05²` there, with a 5 % margin on the distance
/// for the rounding of the computed closest point (module documentation of [`CullIndex`]).
const REACH: f64 = 1.05 * 27.386_127_875_258_307; // 1.05·√750

/// Smallest `sin²` of the triangle's angles for which [`CullIndex`] answers; thinner
/// triangles (a light within 1e-3 rad of the view line) fall back to [`cull`].
const MIN_SIN2: f64 = 1e-6;

/// A bounding-volume hierarchy over the Gaussians' zero-bound spheres, built once per scene and
/// shared read-only by every pixel: [`CullIndex::cull`] returns exactly [`cull`]'s list (the
/// same Gaussians in the same order, bit for bit) from the Gaussians whose sphere meets the
/// triangle, found in O(log N) node visits plus those near it — a ray whose triangle meets no
/// sphere costs O(log N) instead of [`cull`]'s O(N log N). The spheres are large (radius
/// ≈ 28.8/a, where the bound underflows to exactly 0; the bound exceeds a budget η/10 only
/// within about `√ln(10c/η)/a`): a Gaussian with a tiny non-zero bound can still change the
/// dropped sum's last bit and so the list, so only exact zeros may be left out. Where the
/// Gaussians are wide relative to their spacing, most of them are candidates and the index
/// saves little.
///
/// Why the list is the same: Gaussian i's sphere has radius `REACH/aᵢ` (`REACH = 1.05·√750`)
/// plus `1e-9·(1 + max |centre coordinate|)`, and a node's box, padded by `1e-9·(1 + max
/// |triangle coordinate|)` for the rounding of the separating-axis test
/// ([`crate::geometry::tri_box_overlap`]), is tested against the triangle. A Gaussian not
/// returned is farther than `REACH/aᵢ` from the triangle; its computed closest point is a
/// point of the triangle up to rounding (vertex and edge regions: convex combinations with
/// weights in [0, 1]; the face region: barycentrics from the Voronoi tests, whose relative
/// error is a few ε/sin² of the smallest angle, ≤ 1e-9 for triangles with all `sin² ≥ 1e-6`,
/// checked per query, thinner ones fall back to [`cull`]), so its computed `a²d²` is above
/// `750·(1 − 1e-8) > 745.14`, `e^{−a²d²}` is exactly 0 and its bound is `+0` — which
/// `cull_among` shows changes nothing. Tested against [`cull`] bit for bit on random scenes
/// (smoke_render_exact_cull tests).
#[derive(Clone, Debug)]
pub struct CullIndex {
    nodes: Vec<Node>,
    /// Gaussian indices, each leaf a contiguous range.
    items: Vec<usize>,
}

#[derive(Clone, Copy, Debug)]
struct Node {
    lo: DVec3,
    hi: DVec3,
    /// Leaf: the items `start..end`; inner node: `start` and `end` are the children's nodes.
    start: usize,
    end: usize,
    leaf: bool,
}

/// Gaussians per leaf at most.
const LEAF: usize = 16;

impl CullIndex {
    /// The hierarchy over `rbfs` (median splits along the widest axis of the centres).
    pub fn new(rbfs: &[Rbf]) -> CullIndex {
        let scale = rbfs
            .iter()
            .map(|r| r.center.abs().max_element())
            .fold(0.0, f64::max);
        let pad = 1e-9 * (1.0 + scale);
        let boxes: Vec<(DVec3, DVec3)> = rbfs
            .iter()
            .map(|r| {
                let e = DVec3::splat(REACH / r.inverse_width + pad);
                (r.center - e, r.center + e)
            })
            .collect();
        let mut items: Vec<usize> = (0..rbfs.len()).collect();
        let mut nodes = Vec::new();
        if !items.is_empty() {
            build(&mut nodes, &mut items, 0, rbfs, &boxes);
        }
        CullIndex { nodes, items }
    }

    /// The Gaussians whose sphere may meet the triangle (a, b, s), ascending; `false` (and
    /// `out` untouched) for a triangle too thin for the index's guarantee.
    pub fn candidates(&self, a: DVec3, b: DVec3, s: DVec3, out: &mut Vec<usize>) -> bool {
        let (ab, ac, bc) = (b - a, s - a, s - b);
        let c2 = ab.cross(ac).length_squared();
        let (l_ab, l_ac, l_bc) = (
            ab.length_squared(),
            ac.length_squared(),
            bc.length_squared(),
        );
        let thick = c2.is_finite()
            && c2 >= MIN_SIN2 * l_ab * l_ac
            && c2 >= MIN_SIN2 * l_ab * l_bc
            && c2 >= MIN_SIN2 * l_ac * l_bc;
        if !thick {
            return false;
        }
        if self.nodes.is_empty() {
            return true;
        }
        let pad = 1e-9
            * (1.0
                + a.abs()
                    .max_element()
                    .max(b.abs().max_element())
                    .max(s.abs().max_element()));
        let tri = [a, b, s];
        let (tlo, thi) = (a.min(b).min(s), a.max(b).max(s));
        let start = out.len();
        let mut stack = vec![0usize];
        while let Some(k) = stack.pop() {
            let n = &self.nodes[k];
            let (lo, hi) = (n.lo - DVec3::splat(pad), n.hi + DVec3::splat(pad));
            if tlo.cmpgt(hi).any() || thi.cmplt(lo).any() {
                continue;
            }
            if !tri_box_overlap(0.5 * (lo + hi), 0.5 * (hi - lo), tri) {
                continue;
            }
            if n.leaf {
                out.extend_from_slice(&self.items[n.start..n.end]);
            } else {
                stack.push(n.end);
                stack.push(n.start);
            }
        }
        out[start..].sort_unstable();
        true
    }

    /// [`cull`]'s list for the view segment a → b lit from s, from the index: bit for bit the
    /// same Gaussians in the same order (see the type's documentation), computed over the
    /// Gaussians near the triangle only (all of them for a triangle too thin for the index).
    pub fn cull(&self, rbfs: &[Rbf], a: DVec3, b: DVec3, s: DVec3, budget: f64) -> Vec<Rbf> {
        let mut near = Vec::new();
        if self.items.len() == rbfs.len() && self.candidates(a, b, s, &mut near) {
            cull_among(rbfs, &near, a, b, s, budget)
        } else {
            cull(rbfs, a, b, s, budget)
        }
    }
}

/// Appends the subtree over `items` (offset `base` in the index's item list) to `nodes`;
/// returns its root.
fn build(
    nodes: &mut Vec<Node>,
    items: &mut [usize],
    base: usize,
    rbfs: &[Rbf],
    boxes: &[(DVec3, DVec3)],
) -> usize {
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    let (mut clo, mut chi) = (lo, hi);
    for &i in items.iter() {
        lo = lo.min(boxes[i].0);
        hi = hi.max(boxes[i].1);
        clo = clo.min(rbfs[i].center);
        chi = chi.max(rbfs[i].center);
    }
    let k = nodes.len();
    nodes.push(Node {
        lo,
        hi,
        start: base,
        end: base + items.len(),
        leaf: true,
    });
    if items.len() <= LEAF {
        return k;
    }
    let ext = chi - clo;
    let axis = if ext.x >= ext.y && ext.x >= ext.z {
        0
    } else if ext.y >= ext.z {
        1
    } else {
        2
    };
    let mid = items.len() / 2;
    items.select_nth_unstable_by(mid, |&x, &y| {
        rbfs[x].center[axis]
            .total_cmp(&rbfs[y].center[axis])
            .then(x.cmp(&y))
    });
    let (left, right) = items.split_at_mut(mid);
    let l = build(nodes, left, base, rbfs, boxes);
    let r = build(nodes, right, base + mid, rbfs, boxes);
    nodes[k] = Node {
        lo,
        hi,
        start: l,
        end: r,
        leaf: false,
    };
    k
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
