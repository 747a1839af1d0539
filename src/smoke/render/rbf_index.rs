//! Which Gaussians matter where, for one view segment and one light: the sums of the exact
//! renderer (ρ at a point of the view ray, τ_cam from the segment's entry to that point, τ_L
//! from that point to the light) over the Gaussians whose terms there can exceed a stated
//! absolute threshold ε, found through bins along the view segment instead of by visiting
//! every Gaussian at every point.
//!
//! The view segment is x(t) = o + t·d, t ∈ [t₀, t₁] (|d| = 1), the light is at s; the
//! Gaussians are a list of K (the ones the renderer's cull kept). With the threshold
//! ε = B/K for a budget B (one for ρ, B_ρ, one for each optical depth, B_τ), each sum below
//! differs from the plain sum over the K Gaussians
//! (eq. 12.1's ρ, [`crate::smoke::model::Rbf::line_integral`]'s closed form) by at most K·ε = B
//! (plus each term's few-ulp rounding): every term is either computed in closed form,
//! replaced by a value within ε of it, or dropped because it is at most ε. The bounds used:
//! - ρᵢ(x) = cᵢ·e^{−aᵢ²‖x − bᵢ‖²} ≤ ε wherever aᵢ²‖x − bᵢ‖² ≥ ln(cᵢ/ε);
//! - ∫ρᵢ over a segment at distance δ from bᵢ is ≤ cᵢ·(√π/aᵢ)·e^{−aᵢ²δ²} (the perpendicular
//!   factor times the Gaussian's integral along the line beyond the segment's nearest end,
//!   erfc(y) ≤ e^{−y²}), so ≤ ε wherever aᵢ²δ² ≥ ln(cᵢ√π/(aᵢε)) =: Lᵢ, i.e. δ ≥ Rᵢ = √Lᵢ/aᵢ.
//!
//! The three sums:
//! - **ρ(x(t))**: with t_b the Gaussian's closest approach to the view line and d_⊥ its
//!   distance, ρᵢ(x(t)) = cᵢe^{−aᵢ²d_⊥²}·e^{−aᵢ²(t − t_b)²} (the first factor once per segment);
//!   computed where |t − t_b| ≤ √(ln(cᵢ/ε)/aᵢ² − d_⊥²), dropped elsewhere (≤ ε there).
//! - **τ_cam(t)** = Σ ∫_{t₀}^{t} ρᵢ: with w = √(Rᵢ² − d_⊥²), for t < t_b − w the integral over
//!   [t₀, t] is ≤ ε (dropped); for t > t_b + w the rest over [t, t₁] is ≤ ε, so the whole
//!   segment's integral (computed once) stands for it, summed in advance in the order of
//!   t_b + w (a prefix sum, found by binary search: the reuse of τ_cam along the ray); in between
//!   the closed form cᵢe^{−aᵢ²d_⊥²}·√π/(2aᵢ)·[erf(aᵢ(t − t_b)) − erf(aᵢ(t₀ − t_b))]. A Gaussian
//!   with d_⊥ ≥ Rᵢ is dropped from τ_cam entirely.
//! - **τ_L(x(t))**, the segment x(t) → s clipped to the box: every segment of one bin
//!   [t_j, t_{j+1}] of the view segment (width h) lies within h/2 of the bin's middle segment
//!   x(t_mid) → s (point for point, s + λ(x(t) − s) against s + λ(x(t_mid) − s)), so a Gaussian
//!   farther than Rᵢ + h/2 from the middle segment is dropped for the whole bin; the others are
//!   tested per segment (its distance from the clipped segment ≥ Rᵢ: dropped) and computed in
//!   closed form — or, when both ends of the segment are at least Rᵢ from bᵢ, as the whole
//!   line's integral cᵢe^{−aᵢ²d_⊥²}·√π/aᵢ (each of the two tails beyond the ends is ≤ ε/2 by
//!   the bound above, so the replacement is within ε). A Gaussian's bins are taken as the run
//!   from the first to the last bin it is near, searched inside the groups of eight bins it is
//!   near by the same bound (a group's segments lie within half its width of its middle one).
//!
//! The sums do not depend on the bins (their number or the search): a bin's list only has to
//! hold every Gaussian that the per-point windows or the per-segment test keep, and it holds
//! them in the Gaussians' order. Every sum is taken in a fixed order, so the results depend on
//! the inputs alone (not on threads). Valid for any K ≥ 1, B > 0 and
//! non-negative densities; a Gaussian with cᵢ = 0 or a bound prefactor below ε is dropped
//! everywhere.

use crate::num::special::erf_diff_w;
use crate::smoke::model::{Rbf, SQRT_PI};
use crate::smoke::optical_depth::clip_to_box;
use glam::DVec3;

/// Bins per group in the search for a Gaussian's bins.
const GROUP: usize = 8;

/// Relative slack on the squared distances that decide a bin's lists (covers the rounding of
/// the closest-point computations; a wider list only costs time).
const SLACK: f64 = 1e-6;

/// The bins of one view segment and light (see the module documentation).
#[derive(Clone, Debug)]
pub struct FanIndex {
    o: DVec3,
    d: DVec3,
    t0: f64,
    s: DVec3,
    bmin: DVec3,
    bmax: DVec3,
    /// Bin width and count along [t₀, t₁].
    h: f64,
    bins: usize,
    // per Gaussian (the kept list's order)
    center: Vec<DVec3>,
    a: Vec<f64>,
    a2: Vec<f64>,
    /// Lᵢ = ln(cᵢ√π/(aᵢε)), the line-integral threshold (−∞ where cᵢ = 0).
    l_line: Vec<f64>,
    /// cᵢ (the full line integral's factor uses cᵢ·√π/aᵢ).
    c: Vec<f64>,
    /// t_b, the closest approach to the view line.
    tb: Vec<f64>,
    /// cᵢe^{−aᵢ²d_⊥²}.
    g: Vec<f64>,
    /// cᵢe^{−aᵢ²d_⊥²}·√π/(2aᵢ).
    gh: Vec<f64>,
    /// ρ window [rho_lo, rho_hi] (empty: lo > hi).
    rho_lo: Vec<f64>,
    rho_hi: Vec<f64>,
    /// τ_cam window [cam_lo, cam_hi] (empty: lo > hi).
    cam_lo: Vec<f64>,
    cam_hi: Vec<f64>,
    /// The Gaussians whose τ_cam is complete, by window end: ends ascending and prefix sums of
    /// their whole-segment integrals.
    done_end: Vec<f64>,
    done_sum: Vec<f64>,
    /// Per bin (CSR), the Gaussians with a ρ or τ_cam window meeting it.
    view_start: Vec<u32>,
    view: Vec<u32>,
    /// Per bin (CSR), the Gaussians within Rᵢ of its triangle with the light.
    light_start: Vec<u32>,
    light: Vec<u32>,
}

/// c·e^{−q} with c ≥ 0, in the log domain where e^{−q} underflows and c > 1.
#[inline]
fn scaled_exp(c: f64, q: f64) -> f64 {
    let g = libm::exp(-q);
    if g >= f64::MIN_POSITIVE || !(c > 1.0) {
        c * g
    } else {
        libm::exp(libm::log(c) - q)
    }
}

impl FanIndex {
    /// The index of the Gaussians `rbfs` for the view segment o + t·d, t ∈ [`t0`, `t1`]
    /// (|d| = 1, t0 ≤ t1; the renderer passes the view ray clipped to the box, and τ_cam is
    /// integrated along that segment as given), lit from `s`, in the box `[bmin, bmax]` (which
    /// clips τ_L's segments), with the budgets (B_ρ, B_τ) (> 0) of the density and of each
    /// optical depth: ε = B/len(rbfs) for the density's terms and for the optical depths'.
    /// The sums are meant for t ∈ [t0, t1].
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        rbfs: &[Rbf],
        (o, d): (DVec3, DVec3),
        (t0, t1): (f64, f64),
        s: DVec3,
        (bmin, bmax): (DVec3, DVec3),
        (budget_rho, budget_tau): (f64, f64),
    ) -> Self {
        let ln_n = libm::log(rbfs.len().max(1) as f64);
        let (ln_eps_rho, ln_eps) = (libm::log(budget_rho) - ln_n, libm::log(budget_tau) - ln_n);
        let len = (t1 - t0).max(0.0);
        let mut ix = FanIndex {
            o,
            d,
            t0,
            s,
            bmin,
            bmax,
            h: 0.0,
            bins: 1,
            center: Vec::with_capacity(rbfs.len()),
            a: Vec::with_capacity(rbfs.len()),
            a2: Vec::with_capacity(rbfs.len()),
            l_line: Vec::with_capacity(rbfs.len()),
            c: Vec::with_capacity(rbfs.len()),
            tb: Vec::with_capacity(rbfs.len()),
            g: Vec::with_capacity(rbfs.len()),
            gh: Vec::with_capacity(rbfs.len()),
            rho_lo: Vec::with_capacity(rbfs.len()),
            rho_hi: Vec::with_capacity(rbfs.len()),
            cam_lo: Vec::with_capacity(rbfs.len()),
            cam_hi: Vec::with_capacity(rbfs.len()),
            done_end: Vec::new(),
            done_sum: Vec::new(),
            view_start: Vec::new(),
            view: Vec::new(),
            light_start: Vec::new(),
            light: Vec::new(),
        };
        let mut radius_sum = 0.0;
        let mut radius_n = 0usize;
        for r in rbfs {
            let a = r.inverse_width;
            let a2 = a * a;
            let (l_rho, l_line) = if r.density > 0.0 {
                (
                    libm::log(r.density) - ln_eps_rho,
                    libm::log(r.density * SQRT_PI / a) - ln_eps,
                )
            } else {
                (f64::NEG_INFINITY, f64::NEG_INFINITY)
            };
            let w = r.center - o;
            let tb = w.dot(d);
            let perp = w - tb * d;
            let d2 = perp.length_squared();
            let q = a2 * d2;
            let g = scaled_exp(r.density, q);
            let (mut rho_lo, mut rho_hi, mut cam_lo, mut cam_hi) = (1.0, 0.0, 1.0, 0.0);
            if l_rho > q {
                let wr = libm::sqrt((l_rho - q) / a2);
                (rho_lo, rho_hi) = (tb - wr, tb + wr);
            }
            if l_line > q {
                let wl = libm::sqrt((l_line - q) / a2);
                (cam_lo, cam_hi) = (tb - wl, tb + wl);
            }
            if l_line > 0.0 {
                radius_sum += libm::sqrt(l_line / a2);
                radius_n += 1;
            }
            ix.center.push(r.center);
            ix.a.push(a);
            ix.a2.push(a2);
            ix.l_line.push(l_line);
            ix.c.push(r.density);
            ix.tb.push(tb);
            ix.g.push(g);
            ix.gh.push(g * (SQRT_PI / (2.0 * a)));
            ix.rho_lo.push(rho_lo);
            ix.rho_hi.push(rho_hi);
            ix.cam_lo.push(cam_lo);
            ix.cam_hi.push(cam_hi);
        }
        // about eight bins per mean radius Rᵢ, at most 512
        if radius_n > 0 && len > 0.0 {
            let mean = radius_sum / radius_n as f64;
            let want = (8.0 * len / mean).ceil();
            ix.bins = if want >= 512.0 {
                512
            } else {
                (want as usize).max(1)
            };
        }
        ix.h = if len > 0.0 { len / ix.bins as f64 } else { 1.0 };
        ix.build_done(t1);
        ix.build_view();
        ix.build_light();
        ix
    }

    /// The bin of parameter t (clamped to the segment).
    #[inline]
    fn bin(&self, t: f64) -> usize {
        let u = (t - self.t0) / self.h;
        if !(u > 0.0) {
            0
        } else if u >= (self.bins - 1) as f64 {
            self.bins - 1
        } else {
            u as usize
        }
    }

    /// The point x(t).
    #[inline]
    fn at(&self, t: f64) -> DVec3 {
        self.o + t * self.d
    }

    fn build_done(&mut self, t1: f64) {
        let mut order: Vec<usize> = (0..self.tb.len())
            .filter(|&i| self.cam_lo[i] <= self.cam_hi[i] && self.cam_hi[i] < t1)
            .collect();
        order.sort_by(|&i, &j| self.cam_hi[i].total_cmp(&self.cam_hi[j]).then(i.cmp(&j)));
        let mut run = 0.0;
        self.done_sum.push(0.0);
        for &i in &order {
            let whole = self.gh[i]
                * erf_diff_w(
                    self.a[i] * (self.t0 - self.tb[i]),
                    self.a[i] * (t1 - self.t0),
                );
            run += whole;
            self.done_end.push(self.cam_hi[i]);
            self.done_sum.push(run);
        }
    }

    fn build_view(&mut self) {
        let runs: Vec<_> = (0..self.tb.len())
            .map(|i| {
                let windows = [
                    (self.rho_lo[i], self.rho_hi[i]),
                    (self.cam_lo[i], self.cam_hi[i]),
                ];
                let (lo, hi) = windows
                    .iter()
                    .filter(|w| w.0 <= w.1)
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), w| {
                        (lo.min(w.0), hi.max(w.1))
                    });
                (lo <= hi).then(|| (self.bin(lo), self.bin(hi)))
            })
            .collect();
        (self.view_start, self.view) = csr(self.bins, &runs);
    }

    /// Whether Gaussian i can exceed ε on a segment x(t) → s with |t − t_mid| ≤ half: its
    /// distance to the middle segment x(t_mid) → s less `half` (every point s + λ(x(t) − s)
    /// is within λ·|t − t_mid| ≤ half of the middle segment's point s + λ(x(t_mid) − s)) is a
    /// lower bound of its distance to each of them, robust for any triangle shape.
    fn near(&self, i: usize, t_mid: f64, half: f64) -> bool {
        let v = self.at(t_mid) - self.s;
        let w = self.center[i] - self.s;
        let vv = v.length_squared();
        let lam = if vv > 0.0 {
            (w.dot(v) / vv).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let dist = (w - lam * v).length() - half;
        let dist = dist.max(0.0) * (1.0 - SLACK);
        self.a2[i] * dist * dist < self.l_line[i]
    }

    /// Whether Gaussian i can exceed ε on a segment of bins `j..j + n` (n bins).
    fn near_bins(&self, i: usize, j: usize, n: usize) -> bool {
        let t_mid = self.t0 + (j as f64 + 0.5 * n as f64) * self.h;
        // a little over half the width, for the rounding of t_mid
        self.near(i, t_mid, 0.5 * n as f64 * self.h * (1.0 + SLACK))
    }

    /// Each Gaussian's run of bins: groups of [`GROUP`] bins first (a bin is near only if its
    /// group is), then the first and last near bin inside the near groups.
    fn build_light(&mut self) {
        let groups = self.bins.div_ceil(GROUP);
        let runs: Vec<_> = (0..self.tb.len())
            .map(|i| {
                if !(self.l_line[i] > 0.0) {
                    return None;
                }
                let size = |g: usize| GROUP.min(self.bins - g * GROUP);
                let g_lo = (0..groups).find(|&g| self.near_bins(i, g * GROUP, size(g)))?;
                let g_hi = (g_lo..groups)
                    .rev()
                    .find(|&g| self.near_bins(i, g * GROUP, size(g)))?;
                let (b_lo, b_hi) = (g_lo * GROUP, g_hi * GROUP + size(g_hi));
                let lo = (b_lo..b_hi).find(|&j| self.near_bins(i, j, 1))?;
                let hi = (lo..b_hi).rev().find(|&j| self.near_bins(i, j, 1))?;
                Some((lo, hi))
            })
            .collect();
        (self.light_start, self.light) = csr(self.bins, &runs);
    }

    /// The number of Gaussians indexed.
    pub fn len(&self) -> usize {
        self.tb.len()
    }

    /// Whether no Gaussian is indexed.
    pub fn is_empty(&self) -> bool {
        self.tb.is_empty()
    }

    /// ρ(x(t)) over the indexed Gaussians, within the budget (see the module documentation).
    pub fn density(&self, t: f64) -> f64 {
        let j = self.bin(t);
        let mut s = 0.0;
        for &i in &self.view[self.view_start[j] as usize..self.view_start[j + 1] as usize] {
            let i = i as usize;
            if self.rho_lo[i] <= t && t <= self.rho_hi[i] {
                let dt = t - self.tb[i];
                s += self.g[i] * libm::exp(-self.a2[i] * dt * dt);
            }
        }
        s
    }

    /// τ_cam(t) = ∫_{t₀}^{t} ρ over the indexed Gaussians, within the budget.
    pub fn tau_cam(&self, t: f64) -> f64 {
        let k = self.done_end.partition_point(|&e| e < t);
        let mut s = self.done_sum[k];
        let j = self.bin(t);
        for &i in &self.view[self.view_start[j] as usize..self.view_start[j + 1] as usize] {
            let i = i as usize;
            if self.cam_lo[i] <= t && t <= self.cam_hi[i] {
                let ai = self.a[i];
                s += self.gh[i] * erf_diff_w(ai * (self.t0 - self.tb[i]), ai * (t - self.t0));
            }
        }
        s
    }

    /// τ_L(x(t)): ∫ρ over the part of x(t) → s inside the box, over the indexed Gaussians,
    /// within the budget.
    pub fn tau_light(&self, t: f64) -> f64 {
        let Some((p, q)) = clip_to_box(self.bmin, self.bmax, self.at(t), self.s) else {
            return 0.0;
        };
        let v = q - p;
        let len = v.length();
        if !(len > 0.0) {
            return 0.0;
        }
        let u = v / len;
        let j = self.bin(t);
        let mut s = 0.0;
        for &i in &self.light[self.light_start[j] as usize..self.light_start[j + 1] as usize] {
            let i = i as usize;
            let w = self.center[i] - p;
            let tc = w.dot(u);
            let perp = w - tc * u;
            let d2 = perp.length_squared();
            let a2 = self.a2[i];
            let l = self.l_line[i];
            let (before, after) = (tc, len - tc);
            let out = if before < 0.0 {
                -before
            } else if after < 0.0 {
                -after
            } else {
                0.0
            };
            if a2 * (d2 + out * out) >= l {
                continue;
            }
            let ai = self.a[i];
            if a2 * (d2 + before * before) >= l && a2 * (d2 + after * after) >= l {
                // both tails beyond the ends ≤ ε/2: the whole line's integral
                s += scaled_exp(self.c[i], a2 * d2) * (SQRT_PI / ai);
            } else {
                s += scaled_exp(self.c[i], a2 * d2)
                    * (SQRT_PI / (2.0 * ai))
                    * erf_diff_w(-ai * tc, ai * len);
            }
        }
        s
    }
}

/// Compressed lists per bin from each item's run of bins (`None`: in no bin), items in order.
fn csr(bins: usize, runs: &[Option<(usize, usize)>]) -> (Vec<u32>, Vec<u32>) {
    let mut count = vec![0u32; bins + 1];
    for &(lo, hi) in runs.iter().flatten() {
        for c in &mut count[lo..=hi] {
            *c += 1;
        }
    }
    let mut start = vec![0u32; bins + 1];
    for j in 0..bins {
        start[j + 1] = start[j] + count[j];
    }
    let mut fill = start.clone();
    let mut list = vec![0u32; start[bins] as usize];
    for (i, run) in runs.iter().enumerate() {
        if let Some((lo, hi)) = *run {
            for f in &mut fill[lo..=hi] {
                list[*f as usize] = i as u32;
                *f += 1;
            }
        }
    }
    (start, list)
}
