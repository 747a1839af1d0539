//! An independent plain-Rust-f32 re-implementation of the as-stated `thesis` integrator
//! (Algorithm 9 with the sampled patch table, eq. 8.11 fixed form) for a fog whose layers are
//! the single φφ layer of a `levels = 0` scene — what a straightforward shader port computes.
//! It shares no arithmetic with `brume::fog::Layered::walk_in`: only the cell sequence and the
//! crossing times come from the f64 oracle's DDA (`Layered::walk`), rounded to f32.

use brume::fog::{Layered, Ray, Scene, Vertical};
use brume::patch::{AxisFunction, Patch, PatchTable, Product};

/// One cell in plain f32 (no FMA, IEEE division): entry/exit unit coordinates
/// `(p + d·t)/h − cell` (plus `texel_shift`, 0 for a faithful port), their segment length, the
/// clamp, `Σ c·T` over the overlapping basis functions, the scale to world units.
pub fn cell_x_integral(
    scene: &Scene,
    table: &PatchTable,
    ray: &Ray,
    cell: [i64; 2],
    ta: f32,
    tb: f32,
    texel_shift: f32,
) -> f32 {
    let m = &scene.fog;
    let l = &m.layers[0];
    let p = [
        ray.origin.x as f32 - m.origin[0] as f32,
        ray.origin.z as f32 - m.origin[1] as f32,
    ];
    let d = [ray.dir.x as f32, ray.dir.z as f32];
    let h = l.h as f32;
    let unit = |t: f32| {
        [
            (p[0] + d[0] * t) / h - cell[0] as f32,
            (p[1] + d[1] * t) / h - cell[1] as f32,
        ]
    };
    let (ua, ub) = (unit(ta), unit(tb));
    let lu = ((ub[0] - ua[0]) * (ub[0] - ua[0]) + (ub[1] - ua[1]) * (ub[1] - ua[1])).sqrt();
    if !(lu > 0.0) {
        return 0.0;
    }
    let c = |u: [f32; 2]| {
        glam::DVec2::new(
            (u[0] + texel_shift).clamp(0.0, 1.0) as f64,
            (u[1] + texel_shift).clamp(0.0, 1.0) as f64,
        )
    };
    let (ea, eb) = (c(ua), c(ub));
    let scale = (tb - ta) / lu;
    let mut s = 0.0f32;
    let support = l.fx.support();
    for rz in 0..support {
        let i = cell[1] - rz as i64 - l.off[1];
        if i < 0 || i >= l.rows as i64 {
            continue;
        }
        for rx in 0..support {
            let j = cell[0] - rx as i64 - l.off[0];
            if j < 0 || j >= l.cols as i64 {
                continue;
            }
            let coef = l.coefs[i as usize * l.cols + j as usize];
            if coef == 0.0 {
                continue;
            }
            let patch = Patch {
                product: Product::from_factors(AxisFunction::Phi, AxisFunction::Phi),
                i: rx,
                j: rz,
            };
            s += coef as f32 * table.lookup(patch, ea, eb).unwrap() as f32;
        }
    }
    s * scale
}

/// `(1/(b − a))·∫_a^b ρ^Y(y0 + dy·t) dt` by the closed form of `e^{−λ|y − fog_y|}` on each side
/// of `fog_y`, in f64 (from whatever inputs the caller rounded).
pub fn mean_rho_y(v: &Vertical, y0: f64, dy: f64, a: f64, b: f64) -> f64 {
    let g = |t: f64| libm::exp(-v.lambda * (y0 + dy * t - v.fog_y).abs());
    let piece = |u: f64, w: f64| -> f64 {
        let k = v.lambda * dy;
        if (k * (w - u)).abs() < 1e-6 {
            (w - u) * g(0.5 * (u + w))
        } else {
            let above = y0 + dy * 0.5 * (u + w) > v.fog_y;
            let sigma = if above { 1.0 } else { -1.0 };
            (g(w) - g(u)) / (-sigma * k)
        }
    };
    if !(b > a) {
        return 0.0;
    }
    let ts = if dy != 0.0 {
        (v.fog_y - y0) / dy
    } else {
        f64::NAN
    };
    let int = if ts > a && ts < b {
        piece(a, ts) + piece(ts, b)
    } else {
        piece(a, b)
    };
    int / (b - a)
}

/// The optical depth of `ray` as the plain-f32 port computes it: per cell (in the oracle's
/// traversal order), `x·mean(ρ^Y)` rounded to f32 and summed in f32.
pub fn ray_optical_depth(
    scene: &Scene,
    table: &PatchTable,
    layered: &Layered,
    ray: &Ray,
    texel_shift: f32,
) -> f64 {
    let mut cells = Vec::new();
    layered.walk(ray, |_, c, ta, tb, _| cells.push((c, ta, tb)));
    let (y0, dy) = (ray.origin.y as f32 as f64, ray.dir.y as f32 as f64);
    let mut tau = 0.0f32;
    for (c, ta, tb) in cells {
        let (ta, tb) = (ta as f32, tb as f32);
        let x = cell_x_integral(scene, table, ray, c, ta, tb, texel_shift);
        if x != 0.0 {
            tau += x * mean_rho_y(&scene.fog.vertical, y0, dy, ta as f64, tb as f64) as f32;
        }
    }
    tau as f64
}
