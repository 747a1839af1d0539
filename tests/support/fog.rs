//! Independent references for the fog tests: brute-force point evaluation of the spline with
//! `bspline::n_eval` (the Cox–de Boor recursion, no polynomial pieces), brute-force breakpoint
//! enumeration (every knot line and `fog_y` crossing, found by solving for each line, no DDA),
//! and composite Gauss–Legendre quadrature on each smooth interval.
#![allow(dead_code)]

use brume::bspline::n_eval;
use brume::fog::{FogModel, LayerExtension, Ray, Vertical};
use glam::DVec3;

pub use brume::num::rng::Lcg;

/// Gauss–Legendre nodes and weights on [0, 1] (Newton on P_n).
pub fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    gauss_legendre_pm1(n)
        .into_iter()
        .map(|(x, w)| ((1.0 - x) / 2.0, w / 2.0))
        .collect()
}

/// The `n`-point Gauss–Legendre nodes and weights on [−1, 1] by Newton's iteration on P_n,
/// nodes descending (the tests' own rule, independent of `brume::num::quadrature`).
pub fn gauss_legendre_pm1(n: usize) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 0.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, x);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
            let dx = p1 / dp;
            x -= dx;
            if dx.abs() < 1e-17 {
                break;
            }
        }
        out.push((x, 2.0 / ((1.0 - x * x) * dp * dp)));
    }
    out
}

/// A small random-ish fogmap (deterministic LCG), values in [−0.3, 1).
pub fn fogmap(rows: usize, cols: usize, seed: u64) -> Vec<f64> {
    // the shared LCG, its first draw skipped (as this stream always did)
    let mut lcg = Lcg(seed);
    lcg.f();
    (0..rows * cols).map(|_| lcg.f() * 1.3 - 0.3).collect()
}

/// The reference fog: a fogmap spline evaluated pointwise.
pub struct RefFog {
    pub map: Vec<f64>,
    pub rows: usize,
    pub cols: usize,
    pub m: usize,
    pub h: f64,
    pub origin: [f64; 2],
    pub gamma: f64,
    pub fog_y: f64,
    pub periodic: bool,
}

impl RefFog {
    pub fn model(&self) -> FogModel {
        FogModel::from_fogmap(
            &self.map,
            self.rows,
            self.cols,
            self.m,
            if self.periodic {
                LayerExtension::Periodic
            } else {
                LayerExtension::Zero
            },
            self.origin,
            self.h,
            Vertical::new(self.gamma, self.fog_y).unwrap(),
        )
        .unwrap()
    }

    /// Horizontal extent in local knot units [0, nx) × [0, nz).
    pub fn extent(&self) -> (f64, f64) {
        if self.periodic {
            (self.cols as f64, self.rows as f64)
        } else {
            (
                (self.cols + self.m - 1) as f64,
                (self.rows + self.m - 1) as f64,
            )
        }
    }

    pub fn rho_xz(&self, x: f64, z: f64) -> f64 {
        let u = (x - self.origin[0]) / self.h;
        let v = (z - self.origin[1]) / self.h;
        let (ex, ez) = self.extent();
        if !(u >= 0.0 && u < ex && v >= 0.0 && v < ez) {
            return 0.0;
        }
        let mut s = 0.0;
        let m = self.m as i64;
        let (jlo, jhi, ilo, ihi) = if self.periodic {
            (
                -2 * m - self.cols as i64,
                self.cols as i64 + 1,
                -2 * m - self.rows as i64,
                self.rows as i64 + 1,
            )
        } else {
            (0, self.cols as i64, 0, self.rows as i64)
        };
        for i in ilo..ihi {
            let fz = n_eval(self.m, v - i as f64);
            if fz == 0.0 {
                continue;
            }
            for j in jlo..jhi {
                let fx = n_eval(self.m, u - j as f64);
                if fx == 0.0 {
                    continue;
                }
                let ii = i.rem_euclid(self.rows as i64) as usize;
                let jj = j.rem_euclid(self.cols as i64) as usize;
                s += self.map[ii * self.cols + jj] * fx * fz;
            }
        }
        s
    }

    pub fn rho(&self, p: DVec3) -> f64 {
        self.rho_xz(p.x, p.z) * libm::pow(self.gamma, (self.fog_y - p.y).abs())
    }

    /// (∫ρ ds, ∫|ρ| ds) along the ray by composite Gauss–Legendre between brute-force
    /// breakpoints. Rays must have a finite range inside the fog's box unless vertical.
    pub fn integrate(&self, ray: &Ray) -> (f64, f64) {
        let (ex, ez) = self.extent();
        let box_x = (self.origin[0], self.origin[0] + ex * self.h);
        let box_z = (self.origin[1], self.origin[1] + ez * self.h);
        // clip to the box (closed; the half-open edge carries zero density anyway)
        let mut lo = 0.0f64;
        let mut hi = ray.t_max;
        for (o, d, (a, b)) in [
            (ray.origin.x, ray.dir.x, box_x),
            (ray.origin.z, ray.dir.z, box_z),
        ] {
            if d == 0.0 {
                if !(o >= a && o < b) {
                    return (0.0, 0.0);
                }
            } else {
                let (t0, t1) = ((a - o) / d, (b - o) / d);
                lo = lo.max(t0.min(t1));
                hi = hi.min(t0.max(t1));
            }
        }
        if !(lo < hi) {
            return (0.0, 0.0);
        }
        if hi.is_infinite() {
            // vertical: closed form of the vertical integral
            let c = self.rho_xz(ray.origin.x, ray.origin.z);
            if c == 0.0 {
                return (0.0, 0.0);
            }
            let y0 = ray.origin.y + ray.dir.y * lo - self.fog_y;
            let lam = -libm::log(self.gamma);
            assert!(
                lam > 0.0 && ray.dir.y * y0 >= 0.0,
                "reference: infinite integral"
            );
            let v = libm::pow(self.gamma, y0.abs()) / (lam * ray.dir.y.abs());
            return (c * v, c.abs() * v);
        }
        let mut br = vec![lo, hi];
        for (o, d, base) in [
            (ray.origin.x, ray.dir.x, self.origin[0]),
            (ray.origin.z, ray.dir.z, self.origin[1]),
        ] {
            if d != 0.0 {
                let k0 = ((o + d * lo - base) / self.h)
                    .min((o + d * hi - base) / self.h)
                    .floor() as i64
                    - 1;
                let k1 = ((o + d * lo - base) / self.h)
                    .max((o + d * hi - base) / self.h)
                    .ceil() as i64
                    + 1;
                for k in k0..=k1 {
                    let t = (base + k as f64 * self.h - o) / d;
                    if t > lo && t < hi {
                        br.push(t);
                    }
                }
            }
        }
        if ray.dir.y != 0.0 {
            let t = (self.fog_y - ray.origin.y) / ray.dir.y;
            if t > lo && t < hi {
                br.push(t);
            }
        }
        composite_gauss_legendre(br, -libm::log(self.gamma), ray, &|p| self.rho(p))
    }
}

pub fn ray(o: [f64; 3], d: [f64; 3], t: f64) -> Ray {
    Ray::new(DVec3::from_array(o), DVec3::from_array(d), t, 0).unwrap()
}

/// (∫ρ, ∫|ρ|) of any point-evaluable density along a finite ray: breakpoints at every multiple
/// of `knot` (world units, from `origin`) along x and z and at `fog_y`, composite
/// Gauss–Legendre between them. `lambda` bounds the exponent's slope (for sub-division).
pub fn integrate_fn(
    rho: &dyn Fn(DVec3) -> f64,
    knot: f64,
    origin: [f64; 2],
    fog_y: f64,
    lambda: f64,
    ray: &Ray,
) -> (f64, f64) {
    let (lo, hi) = (0.0, ray.t_max);
    assert!(hi.is_finite());
    let mut br = vec![lo, hi];
    for (o, d, base) in [
        (ray.origin.x, ray.dir.x, origin[0]),
        (ray.origin.z, ray.dir.z, origin[1]),
    ] {
        if d != 0.0 {
            let a = (o + d * lo - base) / knot;
            let b = (o + d * hi - base) / knot;
            for k in (a.min(b).floor() as i64 - 1)..=(a.max(b).ceil() as i64 + 1) {
                let t = (base + k as f64 * knot - o) / d;
                if t > lo && t < hi {
                    br.push(t);
                }
            }
        }
    }
    if ray.dir.y != 0.0 {
        let t = (fog_y - ray.origin.y) / ray.dir.y;
        if t > lo && t < hi {
            br.push(t);
        }
    }
    composite_gauss_legendre(br, lambda, ray, rho)
}

/// (∫ρ, ∫|ρ|) along `ray` between consecutive sorted `breaks`: a 10-point Gauss–Legendre rule
/// on each stretch, sub-divided so that the exponent (slope ≤ `lambda`·|d_y|) changes by at most
/// 0.25 per panel.
fn composite_gauss_legendre(
    mut breaks: Vec<f64>,
    lambda: f64,
    ray: &Ray,
    rho: &dyn Fn(DVec3) -> f64,
) -> (f64, f64) {
    breaks.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let gl = gauss_legendre(10);
    let (mut s, mut sa) = (0.0, 0.0);
    for w in breaks.windows(2) {
        let (a, b) = (w[0], w[1]);
        if !(b > a) {
            continue;
        }
        let n = ((lambda * ray.dir.y.abs() * (b - a)) / 0.25)
            .ceil()
            .clamp(1.0, 1e5) as usize;
        let dt = (b - a) / n as f64;
        for k in 0..n {
            let t0 = a + k as f64 * dt;
            for &(x, wt) in &gl {
                let r = rho(ray.at(t0 + x * dt));
                s += wt * dt * r;
                sa += wt * dt * r.abs();
            }
        }
    }
    (s, sa)
}
