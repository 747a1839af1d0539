//! Chaotic fogmaps from Julia sets, and their animation (thesis ch. 10, eq. 10.1).
//!
//! A fogmap is a `[H, W]` row-major density map in `[0, 1]`; used as the finest-level
//! coefficients of a B-spline fog (the wavelet pyramid's input).
//!
//! # Definition (all choices documented; defaults in [`JuliaParams::default`])
//! - **Sampling positions**: pixel `(i, k)` (row `i`, column `k`; row 0 at the top) samples the
//!   pixel centre `z_0 = (x0 + (k + ½)·(x1 − x0)/W) + i·(y1 − (i + ½)·(y1 − y0)/H)`, so the
//!   window `[x0, x1] × [y0, y1]` of the complex plane is seen with the imaginary axis up.
//! - **Iteration** (eq. 10.1): `z_{n+1} = z_n² + c`, at most `iterations` times, until
//!   `|z_n| > R` (the bailout radius, default 256: large, so the smooth count is accurate).
//! - **Smooth escape time**: for the first `n` with `|z_n| > R`,
//!   `μ = n + 1 − log2(ln|z_n| / ln R)` (continuous in `z_0`; for `c = 0`,
//!   `μ = 1 + log2(ln R / ln|z_0|)` exactly, which the tests use).
//! - **Density**: stable points (no escape within `iterations`) have density 1, the highest;
//!   escaping points `ρ = clamp(μ / iterations, 0, 1)^γ` (default `γ = 0.5`), so the faster a
//!   point runs away, the closer its density is to zero (10.3).
//!
//! Transcendentals go through `libm`; rows are computed in parallel, each pixel
//! independently, so maps are bit-identical for any thread count.

use crate::error::{Error, Result};
use rayon::prelude::*;

/// Parameters of a Julia fogmap.
#[derive(Clone, Debug, PartialEq)]
pub struct JuliaParams {
    /// The constant `c = (re, im)`.
    pub c: (f64, f64),
    /// `[x0, y0, x1, y1]`: the window of the complex plane (x real, y imaginary).
    pub window: [f64; 4],
    /// `[W, H]`: columns and rows.
    pub size: [usize; 2],
    /// Iteration limit `N` (≥ 1).
    pub iterations: u32,
    /// Bailout radius `R` (> 2).
    pub bailout: f64,
    /// Density exponent `γ` (> 0).
    pub gamma: f64,
}

impl Default for JuliaParams {
    /// `c = −0.8 + 0.156i`, a zoom on the border of the stable area (`[−0.7, −0.35] ×
    /// [0.0, 0.35]`), 64 × 64, 64 iterations, `R = 256`, `γ = 0.5`.
    fn default() -> Self {
        JuliaParams {
            c: (-0.8, 0.156),
            window: [-0.7, 0.0, -0.35, 0.35],
            size: [64, 64],
            iterations: 64,
            bailout: 256.0,
            gamma: 0.5,
        }
    }
}

/// Largest fogmap side accepted.
pub const MAX_SIDE: usize = 1 << 15;
/// Largest number of pixels accepted (2 GiB of f64).
pub const MAX_PIXELS: usize = 1 << 28;

impl JuliaParams {
    /// Checks every parameter, naming the offending one.
    ///
    /// # Errors
    /// [`Error::Parameter`] naming the first offending parameter: a non-finite `c` or window
    /// bound, a window with `X1 ≤ X0` or `Y1 ≤ Y0`, a side outside `1..=MAX_SIDE`, or more than
    /// `MAX_PIXELS` pixels.
    pub fn validate(&self) -> Result<()> {
        let finite = |name: &str, v: f64| -> Result<()> {
            if v.is_finite() {
                Ok(())
            } else {
                Err(Error::param(name, "a finite number", v))
            }
        };
        finite("c.re", self.c.0)?;
        finite("c.im", self.c.1)?;
        for (i, &w) in self.window.iter().enumerate() {
            finite(&format!("window[{i}]"), w)?;
        }
        let [x0, y0, x1, y1] = self.window;
        if !(x1 > x0 && y1 > y0) {
            return Err(Error::param(
                "window",
                "X0,Y0,X1,Y1 with X1 > X0 and Y1 > Y0",
                format!("{x0},{y0},{x1},{y1}"),
            ));
        }
        for (name, s) in [("size W", self.size[0]), ("size H", self.size[1])] {
            if s == 0 || s > MAX_SIDE {
                return Err(Error::param(name, format!("1 ≤ side ≤ {MAX_SIDE}"), s));
            }
        }
        if self.size[0] * self.size[1] > MAX_PIXELS {
            return Err(Error::param(
                "size",
                format!("at most {MAX_PIXELS} pixels in all"),
                format!("{}×{}", self.size[0], self.size[1]),
            ));
        }
        if self.iterations == 0 || self.iterations > 1_000_000 {
            return Err(Error::param(
                "iterations",
                "1 ≤ N ≤ 1000000",
                self.iterations,
            ));
        }
        if !(self.bailout > 2.0 && self.bailout.is_finite() && self.bailout <= 1e150) {
            return Err(Error::param("bailout", "2 < R ≤ 1e150", self.bailout));
        }
        if !(self.gamma > 0.0 && self.gamma.is_finite()) {
            return Err(Error::param(
                "gamma",
                "a positive finite exponent",
                self.gamma,
            ));
        }
        Ok(())
    }

    /// The sampling position of pixel `(row i, column k)`.
    pub fn position(&self, i: usize, k: usize) -> (f64, f64) {
        let [x0, y0, x1, y1] = self.window;
        let [w, h] = self.size;
        (
            x0 + (k as f64 + 0.5) * (x1 - x0) / w as f64,
            y1 - (i as f64 + 0.5) * (y1 - y0) / h as f64,
        )
    }
}

/// The smooth escape time `μ` of `z_0` under `z ← z² + c`, or `None` if it does not escape
/// within `iterations` (see the module docs).
pub fn smooth_escape(z0: (f64, f64), c: (f64, f64), iterations: u32, bailout: f64) -> Option<f64> {
    let (mut x, mut y) = z0;
    let r2 = bailout * bailout;
    let ln_r = libm::log(bailout);
    for n in 0..=iterations {
        let m2 = x * x + y * y;
        if m2 > r2 {
            // ln|z_n| = ½ ln|z_n|²
            let ln_z = 0.5 * libm::log(m2);
            return Some(n as f64 + 1.0 - libm::log2(ln_z / ln_r));
        }
        if n == iterations {
            break;
        }
        let nx = x * x - y * y + c.0;
        y = 2.0 * x * y + c.1;
        x = nx;
    }
    None
}

/// The density of one sampling position (module docs).
pub fn density(z0: (f64, f64), p: &JuliaParams) -> f64 {
    match smooth_escape(z0, p.c, p.iterations, p.bailout) {
        None => 1.0,
        Some(mu) => {
            let t = (mu / p.iterations as f64).clamp(0.0, 1.0);
            if t == 0.0 {
                0.0
            } else {
                libm::pow(t, p.gamma)
            }
        }
    }
}

/// A Julia fogmap, `[H, W]` row-major, values in `[0, 1]`.
///
/// # Errors
/// Those of [`JuliaParams::validate`].
pub fn julia(p: &JuliaParams) -> Result<Vec<f64>> {
    p.validate()?;
    let [w, h] = p.size;
    let mut out = vec![0.0; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(i, row)| {
        for (k, v) in row.iter_mut().enumerate() {
            *v = density(p.position(i, k), p);
        }
    });
    Ok(out)
}

/// An animation: `frames` fogmaps with `c` moving linearly from `p.c` to `c_to`
/// (`c_f = c + (c_to − c)·f/(frames − 1)`; one frame is `p.c` alone), as in 10.3.
///
/// # Errors
/// Those of [`JuliaParams::validate`]; [`Error::Parameter`] for `frames` outside `1..=100000` or a
/// non-finite `c_to`.
pub fn julia_animation(p: &JuliaParams, c_to: (f64, f64), frames: usize) -> Result<Vec<Vec<f64>>> {
    julia_animation_frames(p, c_to, frames, 0..frames)
}

/// The frames `which` (indices into `0..frames`, clamped to it) of [`julia_animation`]: each
/// frame is the one [`julia_animation`] computes, bit for bit (frame `f`'s `c` depends on `f`
/// and `frames` only).
///
/// # Errors
/// As [`julia_animation`].
pub fn julia_animation_frames(
    p: &JuliaParams,
    c_to: (f64, f64),
    frames: usize,
    which: std::ops::Range<usize>,
) -> Result<Vec<Vec<f64>>> {
    if frames == 0 || frames > 100_000 {
        return Err(Error::param("frames", "1 ≤ K ≤ 100000", frames));
    }
    if !(c_to.0.is_finite() && c_to.1.is_finite()) {
        return Err(Error::param(
            "c-to",
            "finite RE,IM",
            format!("{},{}", c_to.0, c_to.1),
        ));
    }
    (which.start.min(frames)..which.end.min(frames))
        .map(|f| {
            let s = if frames == 1 {
                0.0
            } else {
                f as f64 / (frames - 1) as f64
            };
            let mut q = p.clone();
            q.c = (p.c.0 + (c_to.0 - p.c.0) * s, p.c.1 + (c_to.1 - p.c.1) * s);
            julia(&q)
        })
        .collect()
}
