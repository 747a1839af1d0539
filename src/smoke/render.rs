//! Rendering (12.3.5): the medium by ray marching, surfaces by Phong through the occlusion
//! volume, and the exact single-scattering reference of eq. 12.6.
//!
//! **Stated** ([`RenderMethod::Stated`]) — Algorithm 13 as printed, pinned down: for each light,
//! samples at t_k = k·Δ from the camera for k = 0 … ⌊D/Δ⌋, D the distance to the first surface
//! (or to the box's exit when the ray hits none); at each sample ρ is fetched from the EV and
//! *accumulated before* the exponential (density_accumulator += ρ), τ(X, S) fetched from the
//! flag-aware as-stated OPV, and radiance += ρ·J·|X − S|⁻²·e^{−Σρ − τ} — no Δ and no 1/(4π), as
//! written. The surface term adds e^{−Σρ − τ}·|X − S|⁻²·Phong with the *last sample's* τ and
//! attenuation, as written (12.12 asks for τ(P, S) and ‖S − P‖⁻²). Samples outside the box
//! contribute exactly 0 (ρ = 0 there), so the march starts at the first sample inside the box:
//! the result is the same bits. Eq. 12.10 is a back-to-front "over" operator,
//! L ← (1 − K)·L + K·L_in, i.e. ∫ with transmittance e^{−Σ K} per sample; Algorithm 13 marches
//! front to back and sums ρ·L_in·e^{−Σρ}: both are Riemann sums of eq. 12.6 missing Δ (a unit
//! step) and 1/(4π); they agree to first order in K only (notes/errata.md).
//!
//! **Corrected** ([`RenderMethod::Corrected`]) — the dimensionally consistent variant: the ray
//! inside the box, [t₀, t₁], cut into n = ⌈(t₁ − t₀)/Δ⌉ equal steps Δ' ≤ Δ sampled at their
//! midpoints; τ_cam at a sample = Δ'·(Σ previous ρ + ½ρ); in-scattering ρ·Δ'·J/(4π r²)·e^{−τ_cam −
//! τ_L}; τ_L from the corrected OPV; the surface term Phong·e^{−T(O,P) − τ(P,S)}/‖S − P‖² with τ
//! read at P. View rays read the medium alone (the G-buffer's surface ends the ray; geometry
//! voxels only block light — Algorithm 13, marching the full EV, lets a surface's own voxel
//! darken it by e^{−K_geom·Σ}). Second order in Δ for smooth media.
//!
//! **Exact** ([`RenderMethod::Exact`]) — eq. 12.6 for pure-RBF media: τ_cam and τ_L in closed
//! form ([`super::optical_depth::exact_rbf`]) and mesh shadows by exact ray–triangle tests; the
//! in-scattering integral split at each light's closest approach and at the Gaussians' closest
//! approaches, and integrated in θ = atan((t − t_c)/d) (which absorbs the 1/r² peak of a light
//! inside the medium: dt/r² = dθ/d) by adaptive Gauss–Kronrod (7/15) to a relative tolerance.
//! Gaussians are culled per ray and light when the sum of their bounds — c·max(1, √π/a)·
//! e^{−a²d²}, d the distance from the centre to the triangle (view segment, light) — stays below
//! tolerance/10, an absolute bound on both the omitted ρ and the omitted τ.
//! For scenes whose medium is an `[volume] extinction` array, the exact method integrates that
//! volume *as the scene's sampler reconstructs it* ([`super::sampled`]): piecewise constant
//! per cell (nearest, by 3D DDA) or piecewise cubic along the ray in the cells of the dual
//! grid (trilinear, 2-point Gauss–Legendre, exact), for τ_cam and τ_L alike; the in-scattering
//! integral is broken at every piece of the view ray and at the light's closest approach, and
//! integrated in θ by the same adaptive Gauss–Kronrod to `render.tolerance` (tested against a
//! dense composite Gauss–Legendre reference: ≤ 2× the tolerance; seen ≤ 0.2×). `smoke trace`
//! lists the view ray's pieces and every final panel (t and θ range, ρ, τ_cam, τ_L at its
//! midpoint, contribution, error estimate, running sum) for both media.
//!
//! **Empty space** (issue 4 part 5): the Stated and Corrected marchers skip samples that read
//! ρ = +0 — whole stretches of the ray outside the non-empty cells' bounding box (dilated by two
//! cells), and single samples whose cell's two-cell neighbourhood is zero — except where a
//! light sits at the sample (0·1/r² would be NaN there). Such samples add +0 to every sum, so
//! the images are bit-identical with and without skipping (tests); `Prepared::skipped` counts
//! the skipped sample evaluations and `smoke trace` (which marches every step) states the range.
//! On top, both marchers jump over empty bricks of [`BRICK`]³ cells ([`Bricks`], `skip_bricks`):
//! a sample in a brick whose two-cell neighbourhood is zero and which holds no light skips
//! every sample up to the ray's exit from the brick. Both marchers share one sample loop
//! ([`Prepared::march`]), the skip tests included; it is generic over [`crate::real::Real`],
//! and the stated marcher runs in any `Real` ([`Prepared::stated_radiance_in`]: f64 is the
//! oracle, bit for bit; [`crate::real::Gpu32`] what an f32 shader computes, for the render
//! budget of [`render_emulated`]).
//!
//! Sampler semantics ([`Sampler`]), as a GPU samples a 3D texture: texel centres at the cell
//! centres; nearest = the cell containing the point (half-open); trilinear = the 8 nearest
//! texel centres with clamp-to-edge in the half-cell rim; both read 0 outside the box (the
//! medium is truncated to the box; an OPV read outside the box is 0).
//! `trilinear-8bit` ([`Sampler::Trilinear8`]) rounds the three weights to multiples of 1/256
//! as texture units do (9-bit fixed point, 8 fractional bits).
//!
//! Phong (12.3.5.2): Ph = J ⊙ (k_d·max(n·l, 0) + k_s·max(r·v, 0)^shininess) with n the
//! geometric normal facing the viewer; the material's ambient term is added once, attenuated by
//! the camera transmittance.

use super::mesh::{Mesh, TriGrid};
use super::model::Rbf;
use super::optical_depth::exact_rbf;
use super::sampled::{RayDepth, SampledMedium};
use super::scene::{Sampler, Scene};
use super::{extinction_volume, occlusion_volumes, ExtinctionVolume, Layout, Method};
use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::grid::dda3::GridGeom;
use crate::grid::Grid3;
use crate::real::Real;
use glam::DVec3;
use rayon::prelude::*;
use std::fmt::Write;

/// Which renderer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RenderMethod {
    Stated,
    Corrected,
    Exact,
}

impl RenderMethod {
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "stated" => Ok(RenderMethod::Stated),
            "corrected" => Ok(RenderMethod::Corrected),
            "exact" => Ok(RenderMethod::Exact),
            _ => Err(Error::param("method", "stated, corrected or exact", s)),
        }
    }
}

/// A linear-radiance image, row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: usize,
    pub height: usize,
    /// `rgb[y * width + x]`.
    pub rgb: Vec<[f64; 3]>,
}

impl Image {
    /// Writes the linear radiance as an f32 EXR (channels R, G, B; row 0 at the top) and, when
    /// `png` is given, the 8-bit sRGB preview of [`preview_srgb`]; both atomically.
    pub fn write(&self, exr: &std::path::Path, png: Option<&std::path::Path>) -> Result<()> {
        let ch = |c: usize| -> Vec<f32> { self.rgb.iter().map(|p| p[c] as f32).collect() };
        let (r, g, b) = (ch(0), ch(1), ch(2));
        crate::io::write_exr(
            exr,
            self.width,
            self.height,
            &[("R", &r), ("G", &g), ("B", &b)],
        )?;
        if let Some(png) = png {
            crate::io::write_png_rgb8(png, self.width, self.height, preview_srgb(self))?;
        }
        Ok(())
    }
}

/// Samples a volume at `p` with GPU sampler semantics (see the module documentation).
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

/// `p` rounded to `R`, component-wise.
fn v3<R: Real>(p: DVec3) -> [R; 3] {
    [R::from_f64(p.x), R::from_f64(p.y), R::from_f64(p.z)]
}

/// `o + t·d` in `R` (`d·t + o` as `mad`; for f64 the bits of glam's `o + t * d`).
fn ray_at<R: Real>(o: [R; 3], d: [R; 3], t: R) -> [R; 3] {
    [d[0].mad(t, o[0]), d[1].mad(t, o[1]), d[2].mad(t, o[2])]
}

/// `|a − b|²` in `R` (`z² + (y² + x²)` as `mad`s; for f64 the bits of glam's
/// `(a − b).length_squared()`, since IEEE addition commutes).
fn dist2<R: Real>(a: [R; 3], b: [R; 3]) -> R {
    let (x, y, z) = (a[0] - b[0], a[1] - b[1], a[2] - b[2]);
    z.mad(z, y.mad(y, x * x))
}

/// Whether the open segment p → s crosses a mesh triangle (brute force; the renderer uses
/// [`TriGrid::blocked`], which gives the same answer).
pub fn segment_blocked(meshes: &[Mesh], p: DVec3, s: DVec3) -> bool {
    let d = s - p;
    for m in meshes {
        for t in 0..m.triangles.len() {
            if let Some(th) = super::mesh::ray_triangle(p, d, m.tri(t), 1e-9) {
                if th < 1.0 - 1e-9 {
                    return true;
                }
            }
        }
    }
    false
}

/// Everything a renderer needs, prepared once per scene.
pub struct Prepared<'a> {
    pub scene: &'a Scene,
    pub camera: Camera,
    pub ev: ExtinctionVolume,
    /// One OPV per light (flag-aware for Stated, corrected for Corrected; empty for Exact).
    pub opv: Vec<Grid3<f64>>,
    pub method: RenderMethod,
    /// Ray acceleration over the scene's triangles.
    pub tris: TriGrid,
    /// Whether the Stated and Corrected marchers skip samples in empty space (default true;
    /// the images are the same bits either way, see [`EmptySpace`]).
    pub skip_empty: bool,
    /// Number of sample evaluations (one per march sample and light) skipped as empty, summed
    /// over every ray rendered with this `Prepared`: whole stretches of the ray outside the
    /// non-empty box, and single samples in cells whose neighbourhood is zero.
    pub skipped: std::sync::atomic::AtomicU64,
    /// The non-empty region of the EV's density (read by Stated) and medium (Corrected).
    density_live: EmptySpace,
    medium_live: EmptySpace,
    /// Per cell: whether every cell within two cells of it (Chebyshev distance) is zero, so a
    /// sample whose containing cell it is reads exactly +0 with either sampler (the trilinear
    /// footprint lies within one cell of the containing cell).
    density_zero: Vec<bool>,
    medium_zero: Vec<bool>,
    /// Whether the marchers also jump over whole empty bricks ([`Bricks`], default true; the
    /// images are the same bits either way).
    pub skip_bricks: bool,
    /// Number of brick jumps (each skipping one or more samples) made by the marchers.
    pub brick_jumps: std::sync::atomic::AtomicU64,
    density_bricks: Bricks,
    medium_bricks: Bricks,
}

/// Brick side, in cells, of the view rays' brick empty-space skipping.
pub const BRICK: usize = 8;

/// Bricks of [`BRICK`]³ cells for empty-space skipping along view rays: a brick is *empty*
/// when every cell within two cells of it is zero (so every sample within one cell of the
/// brick reads +0 with either sampler, as for the per-cell test) and no light lies in the
/// brick's box dilated by one cell (so no skipped sample can sit at a light, where 0·1/r² would
/// be NaN). A sample landing in an empty brick skips every march sample up to the ray's exit
/// from the brick's box: those lie in the brick, up to rounding far below a cell.
#[derive(Clone, Debug)]
struct Bricks {
    dims: [usize; 3],
    empty: Vec<bool>,
}

impl Bricks {
    /// From the per-cell zero-footprint flags of [`zero_footprint`].
    fn of(g: &Grid3<f64>, zero: &[bool], lights: &[super::model::Light]) -> Self {
        let dims = g.dims.map(|n| n.div_ceil(BRICK));
        let mut empty = vec![true; dims[0] * dims[1] * dims[2]];
        let [_, ny, nz] = g.dims;
        for (f, &z) in zero.iter().enumerate() {
            if !z {
                let c = [f / (ny * nz), (f / nz) % ny, f % nz];
                empty[Self::index_of(dims, c.map(|i| i / BRICK))] = false;
            }
        }
        let h = g.cell_size();
        // a sample outside a light's dilated brick is ≳ one cell from it: 1/r² stays finite
        // only if 1/h² does (otherwise no brick is skipped)
        let hmin = h.min_element();
        if !(1.0 / (hmin * hmin)).is_finite() {
            empty.iter_mut().for_each(|e| *e = false);
        }
        for (b, e) in empty.iter_mut().enumerate() {
            if *e {
                let bc = [
                    b / (dims[1] * dims[2]),
                    (b / dims[2]) % dims[1],
                    b % dims[2],
                ];
                let (lo, hi) = Self::bounds(g, bc);
                let (lo, hi) = (lo - h, hi + h);
                if lights
                    .iter()
                    .any(|l| l.position.cmpge(lo).all() && l.position.cmple(hi).all())
                {
                    *e = false;
                }
            }
        }
        Bricks { dims, empty }
    }

    fn index_of(dims: [usize; 3], b: [usize; 3]) -> usize {
        (b[0] * dims[1] + b[1]) * dims[2] + b[2]
    }

    /// World box of brick `b`.
    fn bounds(g: &Grid3<f64>, b: [usize; 3]) -> (DVec3, DVec3) {
        let h = g.cell_size();
        let at = |a: usize, i: usize| g.min[a] + (i.min(g.dims[a])) as f64 * h[a];
        (
            DVec3::new(
                at(0, b[0] * BRICK),
                at(1, b[1] * BRICK),
                at(2, b[2] * BRICK),
            ),
            DVec3::new(
                at(0, (b[0] + 1) * BRICK),
                at(1, (b[1] + 1) * BRICK),
                at(2, (b[2] + 1) * BRICK),
            ),
        )
    }

    /// The parameter at which the ray o + t·d leaves the empty brick holding cell `c`, or
    /// `None` when that brick is not empty.
    fn exit(&self, g: &Grid3<f64>, c: [usize; 3], o: DVec3, d: DVec3) -> Option<f64> {
        let b = c.map(|i| i / BRICK);
        if !self.empty[Self::index_of(self.dims, b)] {
            return None;
        }
        let (lo, hi) = Self::bounds(g, b);
        let mut t = f64::INFINITY;
        for a in 0..3 {
            if d[a] > 0.0 {
                t = t.min((hi[a] - o[a]) / d[a]);
            } else if d[a] < 0.0 {
                t = t.min((lo[a] - o[a]) / d[a]);
            }
        }
        t.is_finite().then_some(t)
    }
}

/// See [`Prepared`]'s `density_zero`: `!(dilation by 2 cells of the non-zero cells)`.
fn zero_footprint(g: &Grid3<f64>) -> Vec<bool> {
    let [_, ny, nz] = g.dims;
    let mut live: Vec<bool> = g.data.iter().map(|&v| v != 0.0).collect();
    let stride = [ny * nz, nz, 1];
    for a in 0..3 {
        let n = g.dims[a];
        let src = live.clone();
        for f in 0..live.len() {
            let c = [f / (ny * nz), (f / nz) % ny, f % nz][a];
            let lo = c.saturating_sub(2);
            let hi = (c + 2).min(n - 1);
            let base = f - c * stride[a];
            live[f] = (lo..=hi).any(|i| src[base + i * stride[a]]);
        }
    }
    live.iter().map(|&l| !l).collect()
}

/// Empty-space skipping for view rays (issue 4 part 5): the box, in world coordinates, outside
/// which a volume samples to exactly +0 — the bounding box of its non-zero cells dilated by two
/// cells on every side (one for the trilinear footprint, which reaches the neighbouring texel
/// centres, one as a margin far larger than the rounding of sample positions and of the ray's
/// clip against the box). A sample outside it reads 0 with either sampler (nearest: its cell is
/// zero; trilinear: all eight texels are zero, and the lerps of zeros are +0), so it adds +0 to
/// every sum of the march: skipping it changes no bit, provided its other factors are finite —
/// the one exception is a sample exactly at a light (1/r² = ∞, 0·∞ = NaN), so a ray is skipped
/// only where every light lies inside the box dilated by one cell (a sample at it is never
/// skipped) or off the ray's line by more than rounding can cover.
#[derive(Clone, Copy, Debug)]
enum EmptySpace {
    /// No cell is non-zero.
    All,
    /// The live box [min, max] and that box shrunk by one cell (what must hold the lights).
    Live {
        min: DVec3,
        max: DVec3,
        inner_min: DVec3,
        inner_max: DVec3,
    },
}

impl EmptySpace {
    fn of(g: &Grid3<f64>) -> Self {
        let [_, ny, nz] = g.dims;
        let mut lo = [usize::MAX; 3];
        let mut hi = [0usize; 3];
        for (f, &v) in g.data.iter().enumerate() {
            if v != 0.0 {
                let c = [f / (ny * nz), (f / nz) % ny, f % nz];
                for a in 0..3 {
                    lo[a] = lo[a].min(c[a]);
                    hi[a] = hi[a].max(c[a]);
                }
            }
        }
        if lo[0] == usize::MAX {
            return EmptySpace::All;
        }
        let h = g.cell_size();
        let at = |a: usize, i: f64| g.min[a] + i * h[a];
        let b = |m: f64| {
            (
                DVec3::new(
                    at(0, lo[0] as f64 - m),
                    at(1, lo[1] as f64 - m),
                    at(2, lo[2] as f64 - m),
                ),
                DVec3::new(
                    at(0, hi[0] as f64 + 1.0 + m),
                    at(1, hi[1] as f64 + 1.0 + m),
                    at(2, hi[2] as f64 + 1.0 + m),
                ),
            )
        };
        let ((min, max), (inner_min, inner_max)) = (b(2.0), b(1.0));
        EmptySpace::Live {
            min,
            max,
            inner_min,
            inner_max,
        }
    }

    /// The parameter interval of the ray o + t·d outside which samples read +0 and may be
    /// skipped: `Some(None)` when every sample may be skipped, `Some(Some((ta, tb)))` a live
    /// interval, `None` when this ray must not skip (a light on it in empty space).
    fn live(
        &self,
        o: DVec3,
        d: DVec3,
        lights: &[super::model::Light],
    ) -> Option<Option<(f64, f64)>> {
        let scale = 1.0 + o.abs().max_element();
        for l in lights {
            let s = l.position;
            if let EmptySpace::Live {
                inner_min,
                inner_max,
                ..
            } = self
            {
                if s.cmpge(*inner_min).all() && s.cmple(*inner_max).all() {
                    continue;
                }
            }
            let dd = d.length_squared();
            if !(dd > 0.0) {
                return None;
            }
            let tc = (s - o).dot(d) / dd;
            let perp = (s - o - tc * d).length();
            if !(perp > 1e-9 * (scale + s.abs().max_element())) {
                return None;
            }
        }
        match self {
            EmptySpace::All => Some(None),
            EmptySpace::Live { min, max, .. } => {
                let g = GridGeom {
                    dims: [1, 1, 1],
                    min: *min,
                    max: *max,
                };
                Some(g.clip(o, d, 0.0, f64::INFINITY))
            }
        }
    }
}

impl<'a> Prepared<'a> {
    /// Injects, voxelises and propagates what `method` needs.
    pub fn new(scene: &'a Scene, layout: Layout, method: RenderMethod) -> Result<Self> {
        let camera = scene.camera()?.clone();
        let ev = extinction_volume(scene, layout)?;
        let opv = match method {
            RenderMethod::Stated => occlusion_volumes(scene, &ev, Method::FlagAware, false)?,
            RenderMethod::Corrected => occlusion_volumes(scene, &ev, Method::Corrected, false)?,
            RenderMethod::Exact => Vec::new(),
        };
        let tris = TriGrid::new(&ev.meshes);
        let density_live = EmptySpace::of(&ev.density);
        let medium_live = EmptySpace::of(&ev.medium);
        let density_zero = zero_footprint(&ev.density);
        let medium_zero = zero_footprint(&ev.medium);
        let density_bricks = Bricks::of(&ev.density, &density_zero, &scene.lights);
        let medium_bricks = Bricks::of(&ev.medium, &medium_zero, &scene.lights);
        Ok(Prepared {
            scene,
            camera,
            ev,
            opv,
            method,
            tris,
            skip_empty: true,
            skipped: std::sync::atomic::AtomicU64::new(0),
            density_live,
            medium_live,
            density_zero,
            medium_zero,
            skip_bricks: true,
            brick_jumps: std::sync::atomic::AtomicU64::new(0),
            density_bricks,
            medium_bricks,
        })
    }

    fn box_clip(&self, o: DVec3, d: DVec3, t_max: f64) -> Option<(f64, f64)> {
        let g = GridGeom {
            dims: [1, 1, 1],
            min: self.scene.volume.min,
            max: self.scene.volume.max,
        };
        g.clip(o, d, 0.0, t_max)
    }

    fn phong(&self, mesh: usize, p: DVec3, n: DVec3, v: DVec3, light: usize) -> [f64; 3] {
        let m = &self.ev.meshes[mesh].material;
        let l = self.scene.lights[light];
        let ld = (l.position - p).normalize_or_zero();
        let ndl = n.dot(ld);
        if !(ndl > 0.0) {
            return [0.0; 3];
        }
        let r = 2.0 * ndl * n - ld;
        let spec = libm::pow(r.dot(v).max(0.0), m.shininess);
        let mut out = [0.0; 3];
        for c in 0..3 {
            out[c] = l.intensity[c] * (m.diffuse[c] * ndl + m.specular[c] * spec);
        }
        out
    }

    /// Radiance along one ray; `log` receives one line per march step when given.
    pub fn radiance(&self, o: DVec3, d: DVec3, mut log: Option<&mut String>) -> [f64; 3] {
        let hit = first_hit(self, o, d);
        match self.method {
            RenderMethod::Stated => self.stated(o, d, hit, log.as_deref_mut()),
            RenderMethod::Corrected => self.corrected(o, d, hit, log.as_deref_mut()),
            RenderMethod::Exact => self.exact(o, d, hit, log.as_deref_mut()),
        }
    }

    /// The march samples k ∈ [k0, k1] that may be non-zero, k_of(t) mapping a ray parameter to
    /// the (fractional) sample index; an empty range is returned as (k1 + 1, k1)… with k0 > k1.
    /// Counts the skipped samples; with `tracing` nothing is skipped (the trace lists every
    /// step) and a line elsewhere says what a render skips.
    #[allow(clippy::too_many_arguments)]
    fn skip_range(
        &self,
        live: &EmptySpace,
        o: DVec3,
        d: DVec3,
        k0: u64,
        k1: u64,
        tracing: bool,
        k_of: impl Fn(f64) -> f64,
    ) -> (u64, u64) {
        if !self.skip_empty || tracing || k0 > k1 {
            return (k0, k1);
        }
        let (a, b) = match live.live(o, d, &self.scene.lights) {
            None => return (k0, k1),
            Some(None) => (k1 + 1, k1),
            Some(Some((ta, tb))) => {
                let (fa, fb) = (k_of(ta).ceil(), k_of(tb).floor());
                if !(fa <= fb) || fb < k0 as f64 || fa > k1 as f64 {
                    (k1 + 1, k1)
                } else {
                    ((fa.max(k0 as f64) as u64).max(k0), (fb as u64).min(k1))
                }
            }
        };
        let kept = if a > b { 0 } else { b - a + 1 };
        let skipped = ((k1 - k0 + 1) - kept) * self.scene.lights.len() as u64;
        if skipped > 0 {
            self.skipped
                .fetch_add(skipped, std::sync::atomic::Ordering::Relaxed);
        }
        if a > b {
            (k1 + 1, k1)
        } else {
            (a, b)
        }
    }

    /// The sample loop shared by both marchers, in arithmetic `R`: calls `eval(k, x)` in order
    /// for the samples k ∈ [ka, kb] at x = `pos(k)` (computed in `R`) that may read non-zero,
    /// and returns how many it skipped. With `skip` (a render, not a trace) a sample is skipped
    /// when it reads +0 (outside the box, or in a cell whose two-cell neighbourhood is zero:
    /// `zero` from [`zero_footprint`]; the cell of `x` converted to f64 — the margin of two
    /// cells dwarfs `R`'s rounding) and 1/r² (in `R`) is finite for every one of `lights`
    /// (0·1/r² would be NaN at a light; the stated marcher multiplies by it); with
    /// `skip_bricks` a sample in an empty brick ([`Bricks`]) also skips every later sample up
    /// to the ray's exit from the brick, computed in f64 on the ray o + t·d (`k_of` maps a ray
    /// parameter to the fractional sample index). Skipped samples add +0 to every sum of the
    /// marchers, so the images are the same bits.
    #[allow(clippy::too_many_arguments)]
    fn march<R: Real>(
        &self,
        (g, zero, bricks): (&Grid3<f64>, &[bool], &Bricks),
        lights: &[[R; 3]],
        o: DVec3,
        d: DVec3,
        (ka, kb): (u64, u64),
        skip: bool,
        pos: impl Fn(u64) -> [R; 3],
        k_of: impl Fn(f64) -> f64,
        mut eval: impl FnMut(u64, [R; 3]),
    ) -> u64 {
        let mut skipped = 0u64;
        let mut k = ka;
        while k <= kb {
            let x = pos(k);
            if skip {
                let cell = g.cell_of(DVec3::new(x[0].to_f64(), x[1].to_f64(), x[2].to_f64()));
                if self.skip_bricks {
                    if let Some(te) = cell.and_then(|c| bricks.exit(g, c, o, d)) {
                        let last = k_of(te).floor();
                        if last >= k as f64 {
                            let last = (last as u64).min(kb);
                            skipped += last - k + 1;
                            self.brick_jumps
                                .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                            k = last + 1;
                            continue;
                        }
                    }
                }
                let reads_zero = match cell {
                    None => true,
                    Some([i, j, kk]) => zero[g.index(i, j, kk)],
                };
                if reads_zero
                    && lights
                        .iter()
                        .all(|&l| dist2(x, l).recip().to_f64().is_finite())
                {
                    skipped += 1;
                    k += 1;
                    continue;
                }
            }
            eval(k, x);
            k += 1;
        }
        skipped
    }

    /// Samples a render of the ray o + t·d skips as empty (0 when skipping is off or the ray
    /// may not skip), for the trace.
    fn would_skip(&self, o: DVec3, d: DVec3) -> Option<(f64, f64)> {
        let live = match self.method {
            RenderMethod::Stated => &self.density_live,
            RenderMethod::Corrected => &self.medium_live,
            RenderMethod::Exact => return None,
        };
        match live.live(o, d, &self.scene.lights)? {
            None => Some((f64::INFINITY, f64::NEG_INFINITY)),
            Some(iv) => Some(iv),
        }
    }

    fn stated(
        &self,
        o: DVec3,
        d: DVec3,
        hit: Option<(f64, usize, DVec3)>,
        log: Option<&mut String>,
    ) -> [f64; 3] {
        self.stated_in::<f64>(o, d, hit, log)
    }

    /// The stated radiance (Algorithm 13) along one ray, marched in arithmetic `R`
    /// ([`crate::real`]): with `R = f64` the oracle's stated method, bit for bit; with
    /// [`crate::real::Gpu32`] what a shader marching in f32 computes, ± FMA, ± the vendor-bound
    /// fast `exp`/`rcp`/division. Requires the flag-aware OPVs (a `Prepared` built for
    /// [`RenderMethod::Stated`]); an error otherwise.
    /// - in `R`: the ray's origin and direction (rounded once), the number of steps
    ///   ⌊D/Δ⌋ (D, the G-buffer depth, rounded to `R`), each sample's position o + (k·Δ)·d,
    ///   the EV and OPV fetches ([`sample_in`]: texel coordinates, lerps, texels rounded as
    ///   fetched), the density accumulator, e^{−Σρ − τ} (`R::exp`), 1/|X − S|² (`R::recip`),
    ///   ρ·J·att·e accumulated by `mad`, the surface term and the ambient term (`mad`), the
    ///   sum over lights;
    /// - not in `R`: which samples are marched — the box clip and the empty-space skipping,
    ///   decided in f64 on samples that read exactly +0 (see [`Prepared::march`]) — the
    ///   G-buffer (first hit, normal) and the Phong factor J⊙(k_d·n·l + k_s·(r·v)^s) (computed in
    ///   f64, rounded to `R`).
    ///
    /// Error of the f32 runs against the f64 one: a relative error of a few f32 ulps per sample
    /// and per operation, growing with the number of samples through the accumulated Σρ (an
    /// absolute error of ~ Σρ·2⁻²⁴ in the exponent), plus texel or weight steps where a
    /// rounded coordinate crosses a boundary and, rarely, one sample more or less where D/Δ is
    /// within an ulp of an integer; measured by `brume budget --quantity render`, not bounded
    /// a priori.
    pub fn stated_radiance_in<R: Real>(&self, o: DVec3, d: DVec3) -> Result<[f64; 3]> {
        if self.method != RenderMethod::Stated {
            return Err(Error::param(
                "method",
                "a Prepared built for the stated method (flag-aware OPVs)",
                format!("{:?}", self.method),
            ));
        }
        Ok(self.stated_in::<R>(o, d, first_hit(self, o, d), None))
    }

    fn stated_in<R: Real>(
        &self,
        o: DVec3,
        d: DVec3,
        hit: Option<(f64, usize, DVec3)>,
        mut log: Option<&mut String>,
    ) -> [f64; 3] {
        let r = R::from_f64;
        let sc = self.scene;
        let dt = sc.step;
        let depth = match hit {
            Some((t, ..)) => t,
            None => self.box_clip(o, d, f64::INFINITY).map_or(0.0, |c| c.1),
        };
        let dtr = r(dt);
        let nb = (r(depth) / dtr).to_f64().floor() as u64;
        // samples outside the box add exactly 0 (ρ = 0 there): march only those inside
        let (k0, k1) = match self.box_clip(o, d, f64::INFINITY) {
            Some((t0, t1)) => (
                ((t0 / dt).ceil() as u64).min(nb + 1),
                ((t1 / dt).floor() as u64 + 1).min(nb),
            ),
            None => (nb + 1, nb),
        };
        let (k0, k1) = self.skip_range(&self.density_live, o, d, k0, k1, log.is_some(), |t| t / dt);
        let skip = self.skip_empty && log.is_none();
        let (or, dr) = (v3::<R>(o), v3::<R>(d));
        let pos = |k: u64| ray_at(or, dr, r(k as f64) * dtr);
        let mut skipped = 0u64;
        let mut px = [R::zero(); 3];
        for (li, light) in sc.lights.iter().enumerate() {
            let opv = &self.opv[li];
            let lp = v3::<R>(light.position);
            let j = light.intensity.map(r);
            let mut dens = R::zero();
            let mut rad = [R::zero(); 3];
            skipped += self.march(
                (&self.ev.density, &self.density_zero, &self.density_bricks),
                &[lp],
                o,
                d,
                (k0, k1),
                skip,
                pos,
                |t| t / dt,
                |k, x| {
                    let rho = sample_in(&self.ev.density, x, sc.sampler);
                    dens += rho;
                    let occ = sample_in(opv, x, sc.sampler);
                    let att = dist2(x, lp).recip();
                    let e = (-dens - occ).exp();
                    for c in 0..3 {
                        rad[c] = (rho * j[c] * att).mad(e, rad[c]);
                    }
                    if let Some(l) = log.as_deref_mut() {
                        let f = |v: R| v.to_f64();
                        let _ = writeln!(
                            l,
                            "light {li} step {k} t {:.6} pos {:.5} {:.5} {:.5} rho {:.6e} density_acc {:.6e} occlusion {:.6e} contribution {:.6e}",
                            f(r(k as f64) * dtr), f(x[0]), f(x[1]), f(x[2]), f(rho), f(dens), f(occ), f(rho * j[0] * att * e)
                        );
                    }
                },
            );
            if let Some((_, mi, n)) = hit {
                // as written: the last sample's occlusion and attenuation
                let last = pos(nb);
                let occ = sample_in(opv, last, sc.sampler);
                let att = dist2(last, lp).recip();
                let p = o + depth * d;
                let ph = self.phong(mi, p, n, -d, li);
                let e = (-dens - occ).exp();
                for c in 0..3 {
                    rad[c] = (e * att).mad(r(ph[c]), rad[c]);
                }
            }
            for c in 0..3 {
                px[c] += rad[c];
            }
        }
        if skipped > 0 {
            self.skipped
                .fetch_add(skipped, std::sync::atomic::Ordering::Relaxed);
        }
        if let Some((_, mi, _)) = hit {
            let mut dens = R::zero();
            for k in k0..=k1 {
                dens += sample_in(&self.ev.density, pos(k), sc.sampler);
            }
            let amb = self.ev.meshes[mi].material.ambient;
            let e = (-dens).exp();
            for c in 0..3 {
                px[c] = r(amb[c]).mad(e, px[c]);
            }
        }
        px.map(R::to_f64)
    }

    fn corrected(
        &self,
        o: DVec3,
        d: DVec3,
        hit: Option<(f64, usize, DVec3)>,
        mut log: Option<&mut String>,
    ) -> [f64; 3] {
        let sc = self.scene;
        let t_hit = hit.map_or(f64::INFINITY, |h| h.0);
        let mut px = [0.0; 3];
        let mut t_cam = 0.0;
        if let Some((t0, t1)) = self.box_clip(o, d, t_hit) {
            let n = ((t1 - t0) / sc.step).ceil().max(1.0) as u64;
            let dt = (t1 - t0) / n as f64;
            let mut acc = 0.0;
            // samples k sit at t0 + (k + ½)·Δ'
            let (ka, kb) = self.skip_range(&self.medium_live, o, d, 0, n - 1, log.is_some(), |t| {
                (t - t0) / dt - 0.5
            });
            let skip = self.skip_empty && log.is_none();
            let lights: Vec<[f64; 3]> = sc.lights.iter().map(|l| l.position.to_array()).collect();
            let t_of = |k: u64| t0 + (k as f64 + 0.5) * dt;
            let (oa, da) = (o.to_array(), d.to_array());
            let skipped = self.march(
                (&self.ev.medium, &self.medium_zero, &self.medium_bricks),
                &lights,
                o,
                d,
                (ka, kb),
                skip,
                |k| ray_at(oa, da, t_of(k)),
                |t| (t - t0) / dt - 0.5,
                |k, x| {
                    let x = DVec3::from_array(x);
                    let t = t_of(k);
                    // the medium only: the surface ends the ray, its voxels only block light
                    let rho = sample(&self.ev.medium, x, sc.sampler);
                    let tc = dt * (acc + 0.5 * rho);
                    for (li, light) in sc.lights.iter().enumerate() {
                        let occ = sample(&self.opv[li], x, sc.sampler);
                        let r2 = (x - light.position).length_squared();
                        let w = rho * dt / (4.0 * std::f64::consts::PI * r2) * libm::exp(-tc - occ);
                        for c in 0..3 {
                            px[c] += w * light.intensity[c];
                        }
                        if let Some(l) = log.as_deref_mut() {
                            let _ = writeln!(
                                l,
                                "light {li} step {k} t {t:.6} pos {:.5} {:.5} {:.5} rho {rho:.6e} tau_cam {tc:.6e} tau_light {occ:.6e} contribution {:.6e}",
                                x.x, x.y, x.z, w * light.intensity[0]
                            );
                        }
                    }
                    acc += rho;
                },
            ) * sc.lights.len() as u64;
            t_cam = dt * acc;
            if skipped > 0 {
                self.skipped
                    .fetch_add(skipped, std::sync::atomic::Ordering::Relaxed);
            }
        }
        if let Some((t, mi, nrm)) = hit {
            let p = o + t * d;
            for (li, light) in sc.lights.iter().enumerate() {
                let occ = sample(&self.opv[li], p, sc.sampler);
                let ph = self.phong(mi, p, nrm, -d, li);
                let w = libm::exp(-t_cam - occ) / (p - light.position).length_squared();
                for c in 0..3 {
                    px[c] += w * ph[c];
                }
            }
            let amb = self.ev.meshes[mi].material.ambient;
            for c in 0..3 {
                px[c] += amb[c] * libm::exp(-t_cam);
            }
        }
        px
    }

    fn exact(
        &self,
        o: DVec3,
        d: DVec3,
        hit: Option<(f64, usize, DVec3)>,
        mut log: Option<&mut String>,
    ) -> [f64; 3] {
        let sc = self.scene;
        if sc.volume.extinction.is_some() {
            return self.exact_volume(o, d, hit, log);
        }
        let (bmin, bmax) = (sc.volume.min, sc.volume.max);
        let tol = sc.render_tolerance;
        let t_hit = hit.map_or(f64::INFINITY, |h| h.0);
        let mut px = [0.0; 3];
        let clip = self.box_clip(o, d, t_hit);
        // the medium's exact optical depth between two points (the surface terms')
        let tau = |a: DVec3, b: DVec3| exact_rbf(&sc.rbfs, bmin, bmax, a, b);
        for (li, light) in sc.lights.iter().enumerate() {
            let s = light.position;
            if let Some((t0, t1)) = clip {
                let a = o + t0 * d;
                let b = o + t1 * d;
                let rbfs = cull(&sc.rbfs, a, b, s, tol * 0.1);
                let view: Vec<Rbf> = rbfs.clone();
                let tcam = |t: f64| exact_rbf(&view, bmin, bmax, a, o + t * d);
                let f = |t: f64| -> f64 {
                    let x = o + t * d;
                    let rho = super::model::density(&rbfs, x);
                    if rho == 0.0 {
                        return 0.0;
                    }
                    if self.tris.blocked(x, s) {
                        return 0.0;
                    }
                    rho * libm::exp(-tcam(t) - exact_rbf(&rbfs, bmin, bmax, x, s))
                };
                let (tc, dist) = closest_approach(o, d, s, bmin, bmax);
                let mut brk = vec![t0, t1];
                // break at the closest approaches of the Gaussians that dominate the ray: the
                // 32 largest on-ray peaks c·e^{−a²d²} within 1e-3 of the largest (the adaptive
                // rule refines the rest)
                let mut peaks: Vec<(f64, f64)> = rbfs
                    .iter()
                    .filter_map(|r| {
                        let tb = (r.center - o).dot(d);
                        let dd = (r.center - o - tb * d).length_squared();
                        let w = r.inverse_width;
                        (tb > t0 && tb < t1).then(|| (r.density * libm::exp(-(w * w) * dd), tb))
                    })
                    .collect();
                peaks.sort_by(|x, y| y.0.total_cmp(&x.0).then(x.1.total_cmp(&y.1)));
                let top = peaks.first().map_or(0.0, |p| p.0);
                for &(pk, tb) in peaks.iter().take(32) {
                    if pk >= 1e-3 * top {
                        brk.push(tb);
                    }
                }
                let (integral, panels) = in_scatter((tc, dist), brk, 2, 600, tol, &f);
                let integral = integral / (4.0 * std::f64::consts::PI);
                for c in 0..3 {
                    px[c] += integral * light.intensity[c];
                }
                if let Some(l) = log.as_deref_mut() {
                    log_panels(l, li, (tc, dist), &panels, light.intensity[0], |t| {
                        let x = o + t * d;
                        (
                            super::model::density(&rbfs, x),
                            tcam(t),
                            exact_rbf(&rbfs, bmin, bmax, x, s),
                        )
                    });
                    let _ = writeln!(
                        l,
                        "light {li}: in-scattering {integral:.9e} × J over t ∈ [{t0:.6}, {t1:.6}], {} Gaussians after culling, closest approach t = {tc:.6} at distance {dist:.3e}, {} panels",
                        rbfs.len(),
                        panels.len()
                    );
                }
            }
            self.exact_surface_light(o, d, hit, li, &tau, &mut px, log.as_deref_mut());
        }
        self.exact_ambient(o, d, hit, &tau, &mut px);
        px
    }

    /// Light `li`'s surface term of eq. 12.6 at the hit (if any), exact: the Phong term
    /// attenuated by e^{−τ(o, p) − τ(p, s)} over the distance² to the light, zero where a mesh
    /// blocks the light (tested from a point 1e-9 box diagonals off the surface); `tau(a, b)`
    /// is the medium's exact optical depth between two points. Added to `px`.
    #[allow(clippy::too_many_arguments)]
    fn exact_surface_light(
        &self,
        o: DVec3,
        d: DVec3,
        hit: Option<(f64, usize, DVec3)>,
        li: usize,
        tau: impl Fn(DVec3, DVec3) -> f64,
        px: &mut [f64; 3],
        log: Option<&mut String>,
    ) {
        let Some((t, mi, nrm)) = hit else { return };
        let (bmin, bmax) = (self.scene.volume.min, self.scene.volume.max);
        let s = self.scene.lights[li].position;
        let p = o + t * d;
        let p_off = p + nrm * 1e-9 * (bmax - bmin).length();
        if self.tris.blocked(p_off, s) {
            return;
        }
        let tau = tau(o, p) + tau(p, s);
        let ph = self.phong(mi, p, nrm, -d, li);
        let w = libm::exp(-tau) / (p - s).length_squared();
        for c in 0..3 {
            px[c] += w * ph[c];
        }
        if let Some(l) = log {
            let _ = writeln!(
                l,
                "light {li}: surface at t {t:.6} tau {tau:.6e} contribution {:.6e}",
                w * ph[0]
            );
        }
    }

    /// The ambient surface term at the hit (if any), exact: the material's ambient colour
    /// attenuated by e^{−τ(o, p)}. Added to `px`.
    fn exact_ambient(
        &self,
        o: DVec3,
        d: DVec3,
        hit: Option<(f64, usize, DVec3)>,
        tau: impl Fn(DVec3, DVec3) -> f64,
        px: &mut [f64; 3],
    ) {
        if let Some((t, mi, _)) = hit {
            let tau = tau(o, o + t * d);
            let amb = self.ev.meshes[mi].material.ambient;
            for c in 0..3 {
                px[c] += amb[c] * libm::exp(-tau);
            }
        }
    }

    /// Eq. 12.6 for a medium given as an extinction volume, read through the scene's sampler
    /// ([`super::sampled`]): τ_cam and τ_L exact for that reconstruction (piecewise constant or
    /// piecewise cubic along the ray), mesh shadows by exact ray–triangle tests, the
    /// in-scattering integral by [`in_scatter`] with breaks at every piece of the view ray (ρ
    /// is a polynomial inside each, discontinuous across them for nearest) and at the light's
    /// closest approach, to the relative tolerance `render.tolerance` (its error estimate;
    /// tested against dense Gauss–Legendre).
    fn exact_volume(
        &self,
        o: DVec3,
        d: DVec3,
        hit: Option<(f64, usize, DVec3)>,
        mut log: Option<&mut String>,
    ) -> [f64; 3] {
        let sc = self.scene;
        let (bmin, bmax) = (sc.volume.min, sc.volume.max);
        let med = SampledMedium::new(&self.ev.medium, sc.sampler);
        let tau = |a: DVec3, b: DVec3| med.optical_depth(a, b);
        let t_hit = hit.map_or(f64::INFINITY, |h| h.0);
        let mut px = [0.0; 3];
        let ray = self
            .box_clip(o, d, t_hit)
            .map(|(t0, t1)| (t0, t1, RayDepth::new(med, o, d, t0, t1)));
        if let (Some((t0, t1, ray)), Some(l)) = (&ray, log.as_deref_mut()) {
            let mut run = 0.0;
            for (i, p) in ray.pieces().iter().enumerate() {
                run += p.integral;
                let _ = writeln!(
                    l,
                    "view piece {i} t [{:.6}, {:.6}] integral of rho {:.6e} tau_cam {:.6e}",
                    p.ta, p.tb, p.integral, run
                );
            }
            let _ = writeln!(
                l,
                "view ray: {} pieces over t ∈ [{t0:.6}, {t1:.6}], sampler {:?}",
                ray.pieces().len(),
                sc.sampler
            );
        }
        for (li, light) in sc.lights.iter().enumerate() {
            let s = light.position;
            if let Some((t0, t1, ray)) = &ray {
                let f = |t: f64| -> f64 {
                    let x = o + t * d;
                    let rho = med.density(x);
                    if rho == 0.0 || self.tris.blocked(x, s) {
                        return 0.0;
                    }
                    rho * libm::exp(-ray.at(t) - med.optical_depth(x, s))
                };
                let mut brk = vec![*t0, *t1];
                brk.extend(ray.pieces().iter().map(|p| p.ta));
                let max_panels = 600.max(8 * ray.pieces().len());
                let (integral, panels) = in_scatter(
                    closest_approach(o, d, s, bmin, bmax),
                    brk,
                    1,
                    max_panels,
                    sc.render_tolerance,
                    &f,
                );
                let integral = integral / (4.0 * std::f64::consts::PI);
                for c in 0..3 {
                    px[c] += integral * light.intensity[c];
                }
                if let Some(l) = log.as_deref_mut() {
                    let (tc, dist) = closest_approach(o, d, s, bmin, bmax);
                    log_panels(l, li, (tc, dist), &panels, light.intensity[0], |t| {
                        let x = o + t * d;
                        (med.density(x), ray.at(t), med.optical_depth(x, s))
                    });
                    let _ = writeln!(
                        l,
                        "light {li}: in-scattering {integral:.9e} × J over t ∈ [{t0:.6}, {t1:.6}], closest approach t = {tc:.6} at distance {dist:.3e}, {} panels",
                        panels.len()
                    );
                }
            }
            self.exact_surface_light(o, d, hit, li, &tau, &mut px, log.as_deref_mut());
        }
        self.exact_ambient(o, d, hit, &tau, &mut px);
        px
    }
}

/// Closest point of triangle (a, b, c) to p (Ericson, Real-Time Collision Detection 5.1.5).
fn closest_on_triangle(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> DVec3 {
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
            let bound = r.density * (super::model::SQRT_PI / w).max(1.0) * libm::exp(-(w * w) * d2);
            (bound, i)
        })
        .collect();
    bounds.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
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

const XGK: [f64; 8] = [
    0.991_455_371_120_812_6,
    0.949_107_912_342_758_5,
    0.864_864_423_359_769_1,
    0.741_531_185_599_394_4,
    0.586_087_235_467_691_1,
    0.405_845_151_377_397_2,
    0.207_784_955_007_898_5,
    0.0,
];
const WGK: [f64; 8] = [
    0.022_935_322_010_529_22,
    0.063_092_092_629_978_55,
    0.104_790_010_322_250_2,
    0.140_653_259_715_525_9,
    0.169_004_726_639_267_9,
    0.190_350_578_064_785_4,
    0.204_432_940_075_298_9,
    0.209_482_141_084_727_8,
];
const WG: [f64; 4] = [
    0.129_484_966_168_869_7,
    0.279_705_391_489_276_7,
    0.381_830_050_505_118_9,
    0.417_959_183_673_469_4,
];

/// Gauss–Kronrod 7/15 on [a, b]: (Kronrod estimate, |Kronrod − Gauss|).
pub fn gk15(f: &impl Fn(f64) -> f64, a: f64, b: f64) -> (f64, f64) {
    let c = 0.5 * (a + b);
    let h = 0.5 * (b - a);
    let fc = f(c);
    let mut k = WGK[7] * fc;
    let mut g = WG[3] * fc;
    for j in 0..7 {
        let x = h * XGK[j];
        let s = f(c - x) + f(c + x);
        k += WGK[j] * s;
        if j % 2 == 1 {
            g += WG[j / 2] * s;
        }
    }
    (k * h, ((k - g) * h).abs())
}

/// A panel of [`adaptive_gk_panels`]: `[a, b]`, its Kronrod estimate and |Kronrod − Gauss|.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Panel {
    pub a: f64,
    pub b: f64,
    pub value: f64,
    pub error: f64,
}

/// Globally adaptive Gauss–Kronrod over the initial `panels`: the panel of largest error is
/// bisected until Σ error ≤ tol·|I| (or `max_panels` is reached). Deterministic.
pub fn adaptive_gk(
    f: &impl Fn(f64) -> f64,
    panels: &[(f64, f64)],
    tol: f64,
    max_panels: usize,
) -> f64 {
    adaptive_gk_panels(f, panels, tol, max_panels)
        .iter()
        .map(|p| p.value)
        .sum()
}

/// [`adaptive_gk`]'s final panels, in the order the refinement left them (their values
/// summed in this order give [`adaptive_gk`]'s result).
pub fn adaptive_gk_panels(
    f: &impl Fn(f64) -> f64,
    panels: &[(f64, f64)],
    tol: f64,
    max_panels: usize,
) -> Vec<Panel> {
    let mut list: Vec<Panel> = panels
        .iter()
        .map(|&(a, b)| {
            let (value, error) = gk15(f, a, b);
            Panel { a, b, value, error }
        })
        .collect();
    loop {
        let total: f64 = list.iter().map(|p| p.value).sum();
        let err: f64 = list.iter().map(|p| p.error).sum();
        if err <= tol * total.abs() || list.len() >= max_panels || err == 0.0 {
            return list;
        }
        let (wi, _) = list.iter().enumerate().fold((0, -1.0), |acc, (i, p)| {
            if p.error > acc.1 {
                (i, p.error)
            } else {
                acc
            }
        });
        let Panel { a, b, .. } = list[wi];
        let m = 0.5 * (a + b);
        if !(m > a && m < b) {
            return list;
        }
        let (v1, e1) = gk15(f, a, m);
        let (v2, e2) = gk15(f, m, b);
        list[wi] = Panel {
            a,
            b: m,
            value: v1,
            error: e1,
        };
        list.push(Panel {
            a: m,
            b,
            value: v2,
            error: e2,
        });
    }
}

/// The light's closest approach to the ray o + t·d (|d| = 1): its parameter and its distance
/// to the line (at least 1e-9 × the box diagonal, so a light on the ray stays finite).
fn closest_approach(o: DVec3, d: DVec3, s: DVec3, bmin: DVec3, bmax: DVec3) -> (f64, f64) {
    let tc = (s - o).dot(d);
    let dist = (s - o - tc * d).length().max(1e-9 * (bmax - bmin).length());
    (tc, dist)
}

/// ∫ f(t)/r(t)² dt over [min brk, max brk] for a light whose closest approach to the ray
/// o + t·d (|d| = 1) is at t_c, at distance `dist` (r² = (t − t_c)² + dist², see
/// [`closest_approach`]): split at the breaks and at t_c (when inside),
/// `per_piece` panels per piece, in θ = atan((t − t_c)/dist) (dt/r² = dθ/dist absorbs the 1/r²
/// peak), by [`adaptive_gk_panels`] to the relative tolerance `tol` (its error estimate
/// Σ|Kronrod − Gauss| ≤ tol·|I|, or `max_panels`). Returns the integral and the final panels
/// (in θ), for traces.
#[allow(clippy::too_many_arguments)]
fn in_scatter(
    (tc, dist): (f64, f64),
    mut brk: Vec<f64>,
    per_piece: usize,
    max_panels: usize,
    tol: f64,
    f: &impl Fn(f64) -> f64,
) -> (f64, Vec<Panel>) {
    let (lo, hi) = brk
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &t| {
            (a.min(t), b.max(t))
        });
    if tc > lo && tc < hi {
        brk.push(tc);
    }
    brk.sort_by(f64::total_cmp);
    brk.dedup();
    let g = |th: f64| f(tc + dist * libm::tan(th)) / dist;
    let th = |t: f64| libm::atan((t - tc) / dist);
    let mut panels: Vec<(f64, f64)> = Vec::new();
    for w in brk.windows(2) {
        if w[1] > w[0] {
            let (ta, tb) = (th(w[0]), th(w[1]));
            for q in 0..per_piece {
                let u0 = ta + (tb - ta) * q as f64 / per_piece as f64;
                let u1 = ta + (tb - ta) * (q + 1) as f64 / per_piece as f64;
                panels.push((u0, u1));
            }
        }
    }
    let list = adaptive_gk_panels(&g, &panels, tol, max_panels.max(panels.len()));
    let total = list.iter().map(|p| p.value).sum();
    (total, list)
}

/// The steps of an exact in-scattering integral for `smoke trace`: one line per final panel,
/// in order along the ray, with its parameter interval (t and θ), the density and the optical
/// depths to the camera and to the light at its midpoint (`at(t)` → (ρ, τ_cam, τ_L)), its
/// contribution ∫ρ·e^{−τ}/(4π r²) dt × J (J the light's first channel), its error estimate and
/// the running sum.
fn log_panels(
    l: &mut String,
    li: usize,
    (tc, dist): (f64, f64),
    panels: &[Panel],
    j: f64,
    at: impl Fn(f64) -> (f64, f64, f64),
) {
    let mut sorted = panels.to_vec();
    sorted.sort_by(|a, b| a.a.total_cmp(&b.a));
    let t_of = |th: f64| tc + dist * libm::tan(th);
    let k = j / (4.0 * std::f64::consts::PI);
    let mut run = 0.0;
    for (i, p) in sorted.iter().enumerate() {
        let c = p.value * k;
        run += c;
        let tm = t_of(0.5 * (p.a + p.b));
        let (rho, tcam, tl) = at(tm);
        let _ = writeln!(
            l,
            "light {li} panel {i} t [{:.6}, {:.6}] theta [{:.6}, {:.6}] mid rho {rho:.6e} tau_cam {tcam:.6e} tau_light {tl:.6e} contribution {c:.6e} error estimate {:.3e} running {run:.6e}",
            t_of(p.a),
            t_of(p.b),
            p.a,
            p.b,
            p.error * k
        );
    }
}

/// Renders the scene by `method` with `n`×`n` stratified samples per pixel (n = 1: pixel
/// centres). Pixels in parallel, each computed independently: bit-identical whatever the
/// thread count.
pub fn render_scene(scene: &Scene, layout: Layout, method: RenderMethod, n: u32) -> Result<Image> {
    let prep = Prepared::new(scene, layout, method)?;
    Ok(render_prepared(&prep, n))
}

/// [`render_scene`] with the volumes already prepared.
pub fn render_prepared(prep: &Prepared, n: u32) -> Image {
    render_prepared_progress(prep, n, &|| {})
}

/// [`render_prepared`], calling `on_row` once per finished image row (from any worker thread,
/// in no particular order): a front end's progress bar. The image does not depend on it.
pub fn render_prepared_progress(prep: &Prepared, n: u32, on_row: &(dyn Fn() + Sync)) -> Image {
    render_with(prep, n, on_row, |o, d| prep.radiance(o, d, None))
}

/// The pixel loop of [`render_prepared`] with `radiance(o, d)` for each camera ray: rows in
/// parallel, `on_row` after each.
fn render_with(
    prep: &Prepared,
    n: u32,
    on_row: &(dyn Fn() + Sync),
    radiance: impl Fn(DVec3, DVec3) -> [f64; 3] + Sync,
) -> Image {
    let cam = &prep.camera;
    let (w, h) = (cam.width as usize, cam.height as usize);
    let offs = Camera::stratified_offsets(n);
    let pixel = |x: u32, y: u32| -> [f64; 3] {
        let mut acc = [0.0; 3];
        for &(ox, oy) in &offs {
            let d = cam.direction(x, y, ox, oy);
            let r = radiance(cam.position, d);
            for c in 0..3 {
                acc[c] += r[c];
            }
        }
        let k = offs.len() as f64;
        [acc[0] / k, acc[1] / k, acc[2] / k]
    };
    let mut rgb = vec![[0.0; 3]; w * h];
    rgb.par_chunks_mut(w.max(1))
        .enumerate()
        .for_each(|(y, row)| {
            for (x, px) in row.iter_mut().enumerate() {
                *px = pixel(x as u32, y as u32);
            }
            on_row();
        });
    Image {
        width: w,
        height: h,
        rgb,
    }
}

/// The arithmetic of the occlusion sweep in [`render_emulated`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SweepArith {
    F64,
    /// Emulated f32, no fused multiply-add ([`crate::real::Gpu32`]).
    F32,
    /// Emulated f32 with fused multiply-add.
    F32Fma,
}

/// The arithmetic of the stated march in [`render_emulated`] ([`Prepared::stated_radiance_in`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MarchArith {
    F64,
    /// Emulated f32, IEEE `exp`/division, no fused multiply-add (`Gpu32<false, false>`).
    F32,
    /// Emulated f32 with fused multiply-add (`Gpu32<true, false>`).
    F32Fma,
    /// Emulated f32 with the vendor-bound fast `exp`/`rcp`/division (`Gpu32<false, true>`).
    F32Approx,
    /// Both (`Gpu32<true, true>`).
    F32FmaApprox,
}

/// What a GPU port of the stated renderer (Algorithm 13) does differently from the f64
/// oracle, for error budgets (issue 5): the EV and OPV stored in `storage` (round to nearest
/// even), the occlusion sweep run in `sweep` arithmetic, with `filter8` a trilinear scene
/// sampled with 8-bit fixed-point filter weights ([`Sampler::Trilinear8`]; no effect on a
/// nearest scene), and the march in `march` arithmetic ([`Prepared::stated_radiance_in`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GpuEmulation {
    pub storage: crate::io::Dtype,
    pub sweep: SweepArith,
    pub filter8: bool,
    pub march: MarchArith,
}

impl GpuEmulation {
    /// The oracle itself: f64 storage and arithmetic, exact filter weights.
    pub const ORACLE: GpuEmulation = GpuEmulation {
        storage: crate::io::Dtype::F64,
        sweep: SweepArith::F64,
        filter8: false,
        march: MarchArith::F64,
    };
}

/// The stated render (pixel centres) of `scene` under `em`, the EV point-sampled at cell
/// centres whatever the scene's injection mode (as a GPU pipeline injects). With
/// [`GpuEmulation::ORACLE`] it is `render_scene(.., Stated, 1)` of that point-mode scene, bit
/// for bit (the OPVs are [`super::occlusion_volume_in`]'s, which equal the oracle's at f64,
/// and the f64 march is the oracle's).
pub fn render_emulated(scene: &Scene, em: GpuEmulation) -> Result<Image> {
    use crate::real::Gpu32;
    let mut sc = scene.clone();
    sc.inject_mode = super::scene::InjectMode::Point;
    if em.filter8 && sc.sampler == Sampler::Trilinear {
        sc.sampler = Sampler::Trilinear8;
    }
    let mut prep = Prepared::new(&sc, Layout::Xyz, RenderMethod::Stated)?;
    if em.storage != crate::io::Dtype::F64 || em.sweep != SweepArith::F64 {
        let ev = &mut prep.ev;
        for grid in [&mut ev.medium, &mut ev.geometry, &mut ev.density] {
            for v in grid.data.iter_mut() {
                *v = em.storage.round(*v);
            }
        }
        for i in 0..sc.lights.len() {
            let m = Method::FlagAware;
            prep.opv[i] = match em.sweep {
                SweepArith::F64 => super::occlusion_volume_in::<f64>(&sc, i, m, em.storage)?,
                SweepArith::F32 => {
                    super::occlusion_volume_in::<Gpu32<false, false>>(&sc, i, m, em.storage)?
                }
                SweepArith::F32Fma => {
                    super::occlusion_volume_in::<Gpu32<true, false>>(&sc, i, m, em.storage)?
                }
            };
        }
    }
    // the march in R (prep is built for Stated, as stated_in requires)
    fn marched<R: Real>(prep: &Prepared) -> Image {
        render_with(prep, 1, &|| {}, |o, d| {
            prep.stated_in::<R>(o, d, first_hit(prep, o, d), None)
        })
    }
    Ok(match em.march {
        MarchArith::F64 => render_prepared(&prep, 1),
        MarchArith::F32 => marched::<Gpu32<false, false>>(&prep),
        MarchArith::F32Fma => marched::<Gpu32<true, false>>(&prep),
        MarchArith::F32Approx => marched::<Gpu32<false, true>>(&prep),
        MarchArith::F32FmaApprox => marched::<Gpu32<true, true>>(&prep),
    })
}

/// The G-buffer of the ray o + t·d: first hit's distance, mesh and viewer-facing normal.
fn first_hit(prep: &Prepared, o: DVec3, d: DVec3) -> Option<(f64, usize, DVec3)> {
    prep.tris
        .first_hit(o, d, 0.0, f64::INFINITY)
        .map(|(t, m, tri)| (t, m, prep.tris.normal(m, tri, d)))
}

/// The march of one pixel's centre ray, step by step, as text.
pub fn trace_pixel(
    scene: &Scene,
    layout: Layout,
    method: RenderMethod,
    x: u32,
    y: u32,
) -> Result<String> {
    let prep = Prepared::new(scene, layout, method)?;
    let cam = &prep.camera;
    if x >= cam.width || y >= cam.height {
        return Err(Error::param(
            "pixel",
            format!("X in 0..{}, Y in 0..{}", cam.width, cam.height),
            format!("{x},{y}"),
        ));
    }
    let (o, d) = cam.pixel_ray(x, y);
    let mut log = String::new();
    let _ = writeln!(
        log,
        "pixel {x},{y} ray origin {o} direction {d} method {method:?} step {} sampler {:?}",
        scene.step, scene.sampler
    );
    let r = prep.radiance(o, d, Some(&mut log));
    match prep.would_skip(o, d) {
        Some((ta, tb)) if ta <= tb => {
            let _ = writeln!(
                log,
                "empty space: a render skips the samples outside t ∈ [{ta:.6}, {tb:.6}] (ρ = 0 there), and inside it those whose cell has a zero neighbourhood"
            );
        }
        Some(_) => {
            let _ = writeln!(
                log,
                "empty space: a render skips every sample of this ray (ρ = 0)"
            );
        }
        None => {}
    }
    let _ = writeln!(log, "radiance R {:.9e} G {:.9e} B {:.9e}", r[0], r[1], r[2]);
    Ok(log)
}

/// An 8-bit sRGB preview: each channel tone-mapped by v/(1 + v) after scaling the image's 99th
/// luminance percentile to 1, then sRGB-encoded.
pub fn preview_srgb(img: &Image) -> Vec<u8> {
    let mut lum: Vec<f64> = img
        .rgb
        .iter()
        .map(|p| 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2])
        .filter(|v| v.is_finite())
        .collect();
    lum.sort_by(f64::total_cmp);
    let p99 = lum.get(lum.len() * 99 / 100).copied().unwrap_or(1.0);
    let scale = if p99 > 0.0 { 1.0 / p99 } else { 1.0 };
    let enc = |v: f64| {
        let v = v * scale;
        let v = if v.is_finite() {
            (v / (1.0 + v)).clamp(0.0, 1.0)
        } else {
            1.0
        };
        let s = if v <= 0.003_130_8 {
            12.92 * v
        } else {
            1.055 * libm::pow(v, 1.0 / 2.4) - 0.055
        };
        (s * 255.0).round() as u8
    };
    img.rgb
        .iter()
        .flat_map(|p| [enc(p[0]), enc(p[1]), enc(p[2])])
        .collect()
}
