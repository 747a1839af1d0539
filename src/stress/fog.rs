//! Stress cases of the fog half: ray normalisation and the exact integrator
//! ([`crate::fog::Exact`]) over γ, geometry, cell sizes, coefficient magnitudes and map sizes.
//!
//! References, independent of the integrator:
//! - directions: the exact unit vectors `(1, 2, 2)/3` and `(3, 4, 12)/13`, scaled by powers of
//!   two and tens;
//! - optical depths in **closed form**: a fogmap of constant value `c` with zero extension is
//!   the spline `S ≡ c` on `[(m − 1)h, n·h]` along each axis (the B-splines' partition of unity),
//!   `S(u) = c·u/h` on `[0, h]` for m = 2; the vertical factor `γ^|y − fog_y|` integrates to
//!   `c·(−expm1(−k·a) − expm1(−k·b))/k`, `k = λ|d_y|`, `a`, `b` the lengths of the ray on
//!   either side of `fog_y` (`c·(a + b)` for γ = 1). Every ray below stays where `S` has that
//!   form.
//!
//! The bound is [`crate::fog::Exact`]'s: `1e−12·R` for rays starting within a few fog widths,
//! `64·ε·(D/h + n_c)·R` in general (`R = ∫|ρ|`, here the optical depth itself).

use super::case::{max_err, rel_err, Case, Extent};
use crate::error::Result;
use crate::fog::{
    check_optical_depths, Exact, FogModel, LayerExtension, Ray, RayIntegrator, Vertical,
};
use glam::DVec3;

const FAMILY: &str = "fog exact";

fn constant_fog(
    n: [usize; 2],
    c: f64,
    h: f64,
    origin: [f64; 2],
    gamma: f64,
    fog_y: f64,
) -> Result<FogModel> {
    let map = vec![c; n[0] * n[1]];
    FogModel::from_fogmap(
        &map,
        n[0],
        n[1],
        2,
        LayerExtension::Zero,
        origin,
        h,
        Vertical::new(gamma, fog_y)?,
    )
}

/// `∫ γ^{|y0r + dy·t|} dt` over `[0, t_max]` in closed form, `λ = −ln γ`.
fn vertical_closed_form(lambda: f64, y0r: f64, dy: f64, t_max: f64) -> f64 {
    if lambda == 0.0 {
        return t_max;
    }
    if dy == 0.0 {
        return t_max * libm::exp(-lambda * y0r.abs());
    }
    let k = lambda * dy.abs();
    let ts = -y0r / dy;
    // the ray's lengths on each side of fog_y (a side may be empty)
    let int_from = |e0: f64, len: f64| -> f64 {
        // ∫_0^len e^{e0 − k s} ds = e^{e0}·(−expm1(−k·len))/k
        libm::exp(e0) * (-libm::expm1(-k * len)) / k
    };
    if ts > 0.0 && ts < t_max {
        int_from(0.0, ts) + int_from(0.0, t_max - ts)
    } else if ts <= 0.0 {
        // moving away from fog_y from the start
        int_from(-lambda * y0r.abs(), t_max)
    } else {
        // approaching fog_y without reaching it: ∫_0^T e^{−k(ts − t)} dt
        libm::exp(-k * (ts - t_max)) * (-libm::expm1(-k * t_max)) / k
    }
}

fn direction_cases(out: &mut Vec<Case>, extent: Extent) {
    // (494839, 739482, −1480074)/1726939: a Pythagorean quadruple of 21-bit integers (from
    // Euler's parametrisation, m, n, p, q = 1000, 333, 777, 111), whose squares need 42 bits
    let vecs = [
        ([1.0, 2.0, 2.0], 3.0),
        ([3.0, -4.0, 12.0], 13.0),
        ([494839.0, 739482.0, -1480074.0], 1726939.0),
    ];
    // powers of two: the scaled integer vectors are exact, subnormal ones included
    let mut exps: Vec<i32> = vec![-1074, -1070, -1030, -1000, -548, -531, 0, 531, 1000, 1019];
    if extent == Extent::Full {
        exps.extend([-1060, -1022, -700, -300, 300, 700, 1010]);
    }
    for (v, den) in vecs {
        for &k in &exps {
            let d = DVec3::new(
                libm::ldexp(v[0], k),
                libm::ldexp(v[1], k),
                libm::ldexp(v[2], k),
            );
            if !d.is_finite() {
                continue;
            }
            let name = format!(
                "ray direction ({}, {}, {})·2^{k} (|d| ≈ {:.1e})",
                v[0],
                v[1],
                v[2],
                d.abs().max_element()
            );
            match Ray::new(DVec3::ZERO, d, 1.0, 0) {
                Ok(r) => {
                    let e = max_err((0..3).map(|i| {
                        let want = v[i] / den;
                        rel_err(r.dir[i], want, want.abs())
                    }));
                    out.push(Case::measured(
                        "fog ray",
                        name,
                        e,
                        2.0 * f64::EPSILON,
                        "exact unit vector (relative error per component)",
                    ));
                }
                Err(e) => out.push(Case::unexpected("fog ray", name, &e)),
            }
        }
    }
    out.push(Case::refusal(
        "fog ray",
        "ray direction (0, 0, 0)",
        Ray::new(DVec3::ZERO, DVec3::ZERO, 1.0, 3),
        &["ray 3 direction", "non-zero"],
    ));
    out.push(Case::refusal(
        "fog ray",
        "ray direction (1, NaN, 0)",
        Ray::new(DVec3::ZERO, DVec3::new(1.0, f64::NAN, 0.0), 1.0, 0),
        &["direction", "finite"],
    ));
    out.push(Case::refusal(
        "fog ray",
        "ray t_max = −1",
        Ray::new(DVec3::ZERO, DVec3::X, -1.0, 0),
        &["t_max"],
    ));
}

/// γ from 1 to the smallest positive double, rays crossing fog_y steeply.
fn gamma_cases(out: &mut Vec<Case>, extent: Extent) {
    let mut gammas = vec![1.0, 0.5, 1e-10, 1e-100, 1e-200, 1e-300, 5e-324];
    if extent == Extent::Full {
        gammas.extend([0.999_999_999, 1e-50, 1e-150, 1e-250, 2.2e-308, 1e-320]);
    }
    let heights: &[f64] = match extent {
        Extent::Quick => &[0.5, 3.0, 100.0],
        Extent::Full => &[1e-3, 0.5, 3.0, 30.0, 100.0],
    };
    for &g in &gammas {
        let model = match constant_fog([16, 16], 1.0, 1.0, [0.0, 0.0], g, 0.25) {
            Ok(m) => m,
            Err(e) => {
                out.push(Case::unexpected(FAMILY, format!("γ = {g:e}"), &e));
                continue;
            }
        };
        let ex = Exact::new(&model);
        for &y0r in heights {
            // steep: horizontal travel 0.022 per unit of t, over at most 2·y0r/|dy|
            let ray = Ray::new(
                DVec3::new(8.0, 0.25 + y0r, 8.0),
                DVec3::new(0.01, -1.0, 0.02),
                2.0 * y0r + 0.7,
                0,
            )
            .expect("valid ray");
            let want = vertical_closed_form(model.vertical.lambda, y0r, ray.dir.y, ray.t_max);
            let got = ex.optical_depth(&ray);
            out.push(Case::measured(
                FAMILY,
                format!("γ = {g:e}, crossing fog_y from {y0r} above"),
                rel_err(got, want, want),
                1e-12,
                "closed form (constant fog × γ^|y|)",
            ));
        }
        // a shallow ray crossing fog_y exactly on a cell boundary (x = 202): the piece ending at
        // the boundary is integrated up to the exponent's value there, where y0r + dy·t cancels
        let big = constant_fog([8, 256], 1.0, 1.0, [0.0, 0.0], g, 0.25).expect("valid fog");
        for &y0r in &[10.0, 100.0] {
            let ray = Ray::new(
                DVec3::new(2.0, 0.25 + y0r, 4.5),
                DVec3::new(200.0, -y0r, 0.0),
                (200.0f64 * 200.0 + y0r * y0r).sqrt() * 1.2,
                0,
            )
            .expect("valid ray");
            let want = vertical_closed_form(big.vertical.lambda, y0r, ray.dir.y, ray.t_max);
            let got = Exact::new(&big).optical_depth(&ray);
            out.push(Case::measured(
                FAMILY,
                format!("γ = {g:e}, crossing fog_y on a cell boundary from {y0r} above"),
                rel_err(got, want, want),
                1e-12,
                "closed form (constant fog × γ^|y|)",
            ));
        }
        // the same rays through a ramp S(x) = x − 1 (fogmap C[i][k] = k): a degree-1 polynomial
        // times the exponential on every piece
        let ramp_map: Vec<f64> = (0..8 * 256).map(|i| (i % 256) as f64).collect();
        let ramp = FogModel::from_fogmap(
            &ramp_map,
            8,
            256,
            2,
            LayerExtension::Zero,
            [0.0, 0.0],
            1.0,
            Vertical::new(g, 0.25).expect("valid γ"),
        )
        .expect("valid fog");
        // (the crossing lands at x = 2 + run: a cell boundary lies 0.002 or 0.0005 cells before
        // or after it, within the exponential's width 1/k for γ ≤ 1e-100)
        for &(y0r, run) in &[
            (10.0, 200.0),
            (100.0, 200.002),
            (100.0, 199.9995),
            (30.0, 120.0005),
            (3.0, 37.3),
            (0.5, 150.0),
        ] {
            let ray = Ray::new(
                DVec3::new(2.0, 0.25 + y0r, 4.5),
                DVec3::new(run, -y0r, 0.0),
                (run * run + y0r * y0r).sqrt() * 1.2,
                0,
            )
            .expect("valid ray");
            let want = ramp_closed_form(ramp.vertical.lambda, &ray, 0.25);
            let got = Exact::new(&ramp).optical_depth(&ray);
            out.push(Case::measured(
                FAMILY,
                format!("γ = {g:e}, ramp S = x − 1, crossing from {y0r} above over {run} cells"),
                rel_err(got, want, want),
                1e-12,
                "closed form ∫(α + βs)·e^{−ks} ds on both sides of fog_y",
            ));
        }
        // nearly horizontal at fog_y: from just above, just below and on it
        for &(y0r, dy) in &[(1e-15, -1e-12), (-1e-13, 1e-12), (0.0, 1e-9), (0.3, 0.0)] {
            let ray = Ray::new(
                DVec3::new(1.5, 0.25 + y0r, 8.0),
                DVec3::new(1.0, dy, 0.0),
                13.0,
                0,
            )
            .expect("valid ray");
            let want = vertical_closed_form(model.vertical.lambda, y0r, ray.dir.y, ray.t_max);
            let got = ex.optical_depth(&ray);
            out.push(Case::measured(
                FAMILY,
                format!("γ = {g:e}, near-horizontal dy = {dy:e} at fog_y {y0r:+e}"),
                rel_err(got, want, want.max(f64::MIN_POSITIVE)),
                1e-12,
                "closed form (constant fog × γ^|y|)",
            ));
        }
    }
    out.push(Case::refusal(
        FAMILY,
        "γ = 0",
        Vertical::new(0.0, 0.0),
        &["fog.gamma", "(0, 1]"],
    ));
    out.push(Case::refusal(
        FAMILY,
        "γ = 1.5",
        Vertical::new(1.5, 0.0),
        &["fog.gamma"],
    ));
    out.push(Case::refusal(
        FAMILY,
        "fog_y = inf",
        Vertical::new(0.5, f64::INFINITY),
        &["fog.fog_y"],
    ));
}

/// `∫_0^{t_max} (x(t) − 1)·e^{−λ|y(t) − fog_y|} dt` for a ray crossing `fog_y` (with
/// `x(t) − 1 ≥ 0` along it), in closed form on either side of the crossing:
/// `∫_0^L (α + βs)e^{−ks} ds = α·(−expm1(−kL))/k + β·(−expm1(−kL) − kL·e^{−kL})/k²`
/// (the second term by its series for small `kL`).
fn ramp_closed_form(lambda: f64, ray: &Ray, fog_y: f64) -> f64 {
    let (x0, dx) = (ray.origin.x, ray.dir.x);
    let y0r = ray.origin.y - fog_y;
    let dy = ray.dir.y;
    let ts = -y0r / dy;
    let alpha = x0 + dx * ts - 1.0;
    let f = |beta: f64, len: f64| -> f64 {
        if lambda == 0.0 {
            return alpha * len + beta * len * len / 2.0;
        }
        let k = lambda * dy.abs();
        let u = k * len;
        let e1 = -libm::expm1(-u);
        // (1 − e^{−u}(1 + u))/u², by its alternating series Σ_{n≥2} (−1)^n (n − 1) u^{n−2}/n!
        // below u = 0.5 (the closed form cancels there)
        let g = if u < 0.5 {
            let (mut term, mut sum) = (0.5f64, 0.0f64); // u^{n−2}/n! at n = 2
            for n in 2..40 {
                let sign = if n % 2 == 0 { 1.0 } else { -1.0 };
                sum += sign * (n - 1) as f64 * term;
                term *= u / (n + 1) as f64;
            }
            sum
        } else {
            (e1 - u * libm::exp(-u)) / (u * u)
        };
        alpha * e1 / k + beta * g * len * len
    };
    f(-dx, ts) + f(dx, ray.t_max - ts)
}

/// Cell sizes 1e−300..1e300 and coefficients over the exponent range, γ = 1.
fn scale_cases(out: &mut Vec<Case>, extent: Extent) {
    let hs: &[f64] = match extent {
        Extent::Quick => &[1e-300, 1e-100, 1.0, 1e100, 1e300],
        Extent::Full => &[
            1e-300, 1e-200, 1e-100, 1e-10, 1.0, 1e10, 1e100, 1e200, 1e300,
        ],
    };
    for &h in hs {
        let name = format!("cell size h = {h:e}, diagonal ray of length 10h");
        match constant_fog([16, 16], 1.0, h, [0.0, 0.0], 1.0, 0.0) {
            Ok(model) => {
                let d = DVec3::new(1.0, 0.5, 1.0).normalize();
                let ray = Ray::new(DVec3::new(2.0 * h, 0.0, 3.0 * h), d, 10.0 * h, 0).unwrap();
                let got = Exact::new(&model).optical_depth(&ray);
                let want = ray.t_max;
                out.push(Case::measured(
                    FAMILY,
                    name,
                    rel_err(got, want, want),
                    1e-12,
                    "closed form c·length (S ≡ c)",
                ));
            }
            Err(e) => out.push(Case::unexpected(FAMILY, name, &e)),
        }
    }
    for &h in &[0.0, f64::INFINITY, -1.0] {
        out.push(Case::refusal(
            FAMILY,
            format!("cell size h = {h}"),
            constant_fog([4, 4], 1.0, h, [0.0, 0.0], 1.0, 0.0),
            &["fog.cell_size"],
        ));
    }
    let cs: &[f64] = &[5e-324, 1e-310, 1e-300, 1e-100, 1e100, 1e300, 1e307];
    for &c in cs {
        let name = format!("coefficients c = {c:e}, ray of length 10 in S ≡ c");
        match constant_fog([16, 16], c, 1.0, [0.0, 0.0], 1.0, 0.0) {
            Ok(model) => {
                let ray = Ray::new(DVec3::new(2.0, 0.0, 5.0), DVec3::X, 10.0, 0).unwrap();
                let got = Exact::new(&model).optical_depth(&ray);
                let want = 10.0 * c;
                // subnormal c: the products carry an absolute error of a few subnormal ulps
                let bound = if c < f64::MIN_POSITIVE {
                    64.0 * 5e-324 / want
                } else {
                    1e-12
                };
                out.push(Case::measured(
                    FAMILY,
                    name,
                    rel_err(got, want, want),
                    bound,
                    "closed form c·length",
                ));
            }
            Err(e) => out.push(Case::unexpected(FAMILY, name, &e)),
        }
    }
    // an optical depth beyond the double range along a finite ray: refused, never ∞ with exit 0
    let name = "coefficients c = 1.7e308, ray of length 10 (τ = 1.7e309)";
    match constant_fog([16, 16], f64::MAX, 1.0, [0.0, 0.0], 1.0, 0.0) {
        Ok(model) => {
            let ray = Ray::new(DVec3::new(2.0, 0.0, 5.0), DVec3::X, 10.0, 7).unwrap();
            let tau = [Exact::new(&model).optical_depth(&ray)];
            out.push(Case::refusal(
                FAMILY,
                name,
                check_optical_depths(&[ray], &tau),
                &["optical depth", "[0]"],
            ));
        }
        Err(e) => out.push(Case::refusal(FAMILY, name, Err::<(), _>(e), &["fogmap"])),
    }
}

/// [`Exact`]'s relative bound for a ray starting `d` cells from the fog's origin crossing `n_c`
/// cells: the larger of `1e−12` and `64·ε·(D/h + n_c)`.
fn exact_bound(d: f64, n_c: f64) -> f64 {
    (64.0 * f64::EPSILON * (d + n_c)).max(1e-12)
}

/// Rays starting far from the fog and crossing the largest maps.
fn geometry_cases(out: &mut Vec<Case>, extent: Extent) {
    let dists: &[f64] = match extent {
        Extent::Quick => &[1e3, 1e6, 1e9],
        Extent::Full => &[1e3, 1e6, 1e9, 1e12, 1e15],
    };
    let model = constant_fog([16, 16], 1.0, 1.0, [0.0, 0.0], 1.0, 0.0).unwrap();
    for &dist in dists {
        // from x = −dist to x = 14 at z = 8: ∫ S = ½ (x ∈ [0, 1], S = x) + 13
        let ray = Ray::new(DVec3::new(-dist, 0.0, 8.0), DVec3::X, dist + 14.0, 0).unwrap();
        let got = Exact::new(&model).optical_depth(&ray);
        let want = 13.5;
        out.push(Case::measured(
            FAMILY,
            format!("ray from {dist:e} away, along x"),
            rel_err(got, want, want),
            exact_bound(dist, 16.0),
            "closed form ½ + 13 (linear ramp + S ≡ 1)",
        ));
    }
    // fog placed far from the world origin, the ray starting next to it
    for &o in &[1e8, 1e15] {
        let m = constant_fog([16, 16], 1.0, 1.0, [o, -o], 1.0, 0.0).unwrap();
        let ray = Ray::new(DVec3::new(o + 2.0, 0.0, -o + 8.0), DVec3::X, 10.0, 0).unwrap();
        let got = Exact::new(&m).optical_depth(&ray);
        // the ray's own start is rounded to a multiple of ulp(o): the segment is still inside
        // S ≡ 1, so the exact answer is its length
        let want = 10.0;
        out.push(Case::measured(
            FAMILY,
            format!("fog at world offset ±{o:e}"),
            rel_err(got, want, want),
            exact_bound((2f64 * 2.0 + 8.0 * 8.0).sqrt(), 16.0),
            "closed form length (S ≡ 1)",
        ));
    }
    let sides: &[usize] = match extent {
        Extent::Quick => &[1024],
        Extent::Full => &[1024, crate::fog::scene::MAX_FOGMAP_SIDE],
    };
    for &n in sides {
        let name = format!("ray across a {n}×4 map");
        match constant_fog([4, n], 1.0, 1.0, [0.0, 0.0], 1.0, 0.0) {
            Ok(m) => {
                let ray =
                    Ray::new(DVec3::new(-1.0, 0.0, 2.0), DVec3::X, n as f64 + 3.0, 0).unwrap();
                let got = Exact::new(&m).optical_depth(&ray);
                let want = n as f64;
                out.push(Case::measured(
                    FAMILY,
                    name,
                    rel_err(got, want, want),
                    exact_bound(2.0, n as f64 + 3.0),
                    "closed form ½ + (n − 1) + ½",
                ));
            }
            Err(e) => out.push(Case::unexpected(FAMILY, name, &e)),
        }
    }
}

/// Every fog case.
pub fn cases(extent: Extent) -> Vec<Case> {
    let mut out = Vec::new();
    direction_cases(&mut out, extent);
    gamma_cases(&mut out, extent);
    scale_cases(&mut out, extent);
    geometry_cases(&mut out, extent);
    out
}
