//! GPU texture sampling of a volume ([`Sampler`]), as a shader's 3D-texture fetch does it:
//! texel centres at the cell centres; nearest = the cell containing the point (half-open);
//! trilinear = the 8 nearest texel centres with clamp-to-edge in the half-cell rim; both read 0
//! outside the box (the medium is truncated to the box; an OPV read outside the box is 0).
//! `trilinear-8bit` ([`Sampler::Trilinear8`]) rounds the three weights to multiples of 1/256
//! as texture units do (9-bit fixed point, 8 fractional bits).

use crate::error::{Error, Result};
use crate::grid::Grid3;
use crate::real::Real;
use glam::DVec3;

/// GPU sampler semantics for EV and OPV lookups (texel-centre convention, clamp to edge,
/// 0 outside the box).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Sampler {
    #[default]
    Nearest,
    Trilinear,
    /// Trilinear with the interpolation weights held as a GPU texture unit holds them: NVIDIA
    /// documents the fraction α of linear filtering as "stored in 9-bit fixed point format
    /// with 8 bits of fractional value" (CUDA C++ Programming Guide, appendix "Texture
    /// Fetching", linear filtering), so α ∈ {0, 1/256, …, 1}; brume rounds α·256 to nearest
    /// (the rounding mode is not documented). The texel values and the lerps stay f64. TOML
    /// name `trilinear-8bit`.
    #[serde(rename = "trilinear-8bit")]
    Trilinear8,
}

impl Sampler {
    /// Parses a TOML/CLI name: `nearest`, `trilinear` or `trilinear-8bit`.
    ///
    /// # Errors
    /// A parameter error naming the accepted values for any other string.
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "nearest" => Ok(Sampler::Nearest),
            "trilinear" => Ok(Sampler::Trilinear),
            "trilinear-8bit" => Ok(Sampler::Trilinear8),
            _ => Err(Error::param(
                "sampler",
                "nearest, trilinear or trilinear-8bit",
                s,
            )),
        }
    }
}

impl std::str::FromStr for Sampler {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        Sampler::parse(s)
    }
}

/// The precision of a texture unit's trilinear filter weights — a device parameter of a GPU
/// port's error budget. Mesa's lavapipe filters float textures with exact (f32) weights and
/// 8-bit unorm textures with 8-bit weights; NVIDIA documents 8 fractional bits for linear
/// filtering ([`Sampler::Trilinear8`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum FilterWeights {
    /// The weights as computed (`Sampler::Trilinear`).
    Exact,
    /// Weights rounded to multiples of 1/256 (`Sampler::Trilinear8`).
    #[serde(rename = "8bit")]
    Fixed8,
}

impl FilterWeights {
    /// Parses `exact` or `8bit`.
    ///
    /// # Errors
    /// A parameter error naming `filter` and the accepted values for any other string.
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "exact" => Ok(FilterWeights::Exact),
            "8bit" => Ok(FilterWeights::Fixed8),
            _ => Err(Error::param("filter", "exact or 8bit", s)),
        }
    }

    /// The sampler a trilinear scene is read with under these weights (a nearest scene is
    /// unchanged: it filters nothing).
    pub fn sampler(self, scene: Sampler) -> Sampler {
        match (scene, self) {
            (Sampler::Nearest, _) => Sampler::Nearest,
            (_, FilterWeights::Exact) => Sampler::Trilinear,
            (_, FilterWeights::Fixed8) => Sampler::Trilinear8,
        }
    }
}

/// Samples a volume at `p` with GPU sampler semantics (see the module documentation: texel centres at the cell centres, 0 outside the box)..
pub fn sample(g: &Grid3<f64>, p: DVec3, sampler: Sampler) -> f64 {
    sample_in::<f64>(g, [p.x, p.y, p.z], sampler)
}

/// [`sample`] in arithmetic `R` ([`crate::real`]), as a shader's texture fetch computes it: the
/// texel coordinate `(p − min)/h` (the box corner and the cell size rounded to `R`), the
/// in-box test, the trilinear fractions `u − ⌊u⌋` and the three levels of lerps
/// `a + (b − a)·t` (as `mad`) in `R`, each texel rounded to `R` as it is fetched; the 8-bit
/// weights of [`Sampler::Trilinear8`] are exact multiples of 1/256 (fixed point, not `R`
/// arithmetic). For `R = f64` these are the very operations of [`sample`] (which calls it).
/// Error against the f64 sampler: a few `R` ulps of the result for a smooth volume, plus a
/// whole texel step (nearest) or weight step (8-bit) where the `R`-rounded coordinate crosses
/// a boundary — measured by `brume budget --quantity render`, not bounded a priori.
pub fn sample_in<R: Real>(g: &Grid3<f64>, p: [R; 3], sampler: Sampler) -> R {
    let r = R::from_f64;
    let h = g.cell_size();
    let mut u = [R::zero(); 3];
    let mut cell = [0usize; 3];
    for a in 0..3 {
        // Grid3::cell_of's test, in R
        u[a] = (p[a] - r(g.min[a])) / r(h[a]);
        if !(u[a] >= R::zero()) || !(p[a] < r(g.max[a])) {
            return R::zero();
        }
        cell[a] = (u[a].to_f64().floor() as usize).min(g.dims[a] - 1);
    }
    let v = |i: usize, j: usize, k: usize| r(g.data[g.index(i, j, k)]);
    match sampler {
        Sampler::Nearest => v(cell[0], cell[1], cell[2]),
        Sampler::Trilinear | Sampler::Trilinear8 => {
            let mut i0 = [0usize; 3];
            let mut i1 = [0usize; 3];
            let mut f = [R::zero(); 3];
            for a in 0..3 {
                let u = u[a] - r(0.5);
                let fl = u.to_f64().floor();
                let n = g.dims[a] as i64;
                let lo = (fl as i64).clamp(0, n - 1);
                let hi = (fl as i64 + 1).clamp(0, n - 1);
                i0[a] = lo as usize;
                i1[a] = hi as usize;
                f[a] = u - r(fl);
                if sampler == Sampler::Trilinear8 {
                    // 9-bit fixed point, 8 fractional bits (see Sampler::Trilinear8)
                    f[a] = r((f[a].to_f64() * 256.0).round() / 256.0);
                }
            }
            let lerp = |a: R, b: R, t: R| (b - a).mad(t, a);
            let c00 = lerp(v(i0[0], i0[1], i0[2]), v(i1[0], i0[1], i0[2]), f[0]);
            let c10 = lerp(v(i0[0], i1[1], i0[2]), v(i1[0], i1[1], i0[2]), f[0]);
            let c01 = lerp(v(i0[0], i0[1], i1[2]), v(i1[0], i0[1], i1[2]), f[0]);
            let c11 = lerp(v(i0[0], i1[1], i1[2]), v(i1[0], i1[1], i1[2]), f[0]);
            lerp(lerp(c00, c10, f[1]), lerp(c01, c11, f[1]), f[2])
        }
    }
}
