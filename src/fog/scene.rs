//! Fog scenes: the TOML contract scripts and GPU harnesses write.
//!
//! ```toml
//! [fog]
//! fogmap = "map.npy"      # .npy, grayscale PNG or single-channel EXR, relative to this file
//! basis = "linear"        # haar | linear | quadratic | bspline:M, or the order M as an integer
//! levels = 0              # 0 = the fogmap rendered directly (Table 8.1)
//! boundary = "zero"       # zero | periodic
//! origin = [0.0, 0.0]     # [x0, z0]
//! cell_size = 1.0         # h, finest level, world units
//! gamma = 0.5             # (0, 1]
//! fog_y = 0.0
//! # optional, with defaults:
//! beta = 1.0              # β of eq. 8.6
//! color = [1.0, 1.0, 1.0] # L_fog of eq. 8.6 (linear RGB)
//! slab = 12.0             # half-height for the as-stated integrators (default from γ, 1e-9)
//! margin = 0              # zero boundary, levels > 0: the decomposition's zero-extension
//!                         # margin K (0 = the thesis' growth; see brume::wavelet)
//!
//! [camera]                # see brume::camera: position, target, up, fov, fov_axis, resolution
//!
//! # surfaces, all optional:
//! background = [0.0, 0.0, 0.0]       # radiance of rays that hit nothing
//! [ground]                           # the plane y = ground.y, seen from both sides
//! y = -1.0
//! color = [0.4, 0.4, 0.4]
//! [[boxes]]                          # axis-aligned boxes
//! min = [0, 0, 0]
//! max = [1, 1, 1]
//! color = [0.8, 0.2, 0.2]
//! [gbuffer]                          # a GPU pipeline's own G-buffer, camera-resolution EXRs:
//! color = "color.exr"                # R, G, B channels: L(P)
//! depth = "depth.exr"                # one channel: distance along each pixel's ray (inf = none)
//! ```
//!
//! The fogmap's axis 0 (rows) runs along z and axis 1 (columns) along x: `C[i][j]` multiplies
//! `φ((x − x0)/h − j)·φ((z − z0)/h − i)`. Unknown keys are refused; every error names the file
//! and the key.

use super::model::{FogModel, LayerExtension, Vertical};
use crate::camera::{Camera, CameraDesc};
use crate::error::{Error, Result};
use glam::DVec3;
use std::path::{Path, PathBuf};

/// Largest fogmap side accepted.
pub const MAX_FOGMAP_SIDE: usize = 1 << 14;

/// `basis` as written: a name or an order.
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(untagged)]
pub enum BasisDesc {
    Order(i64),
    Name(String),
}

impl BasisDesc {
    /// The B-spline order m.
    pub fn order(&self) -> Option<usize> {
        match self {
            BasisDesc::Order(m) if *m >= 1 => Some(*m as usize),
            BasisDesc::Order(_) => None,
            BasisDesc::Name(s) => crate::bspline::BSpline::parse(s).ok().map(|b| b.order()),
        }
    }
}

/// The `[fog]` table.
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct FogDesc {
    pub fogmap: PathBuf,
    pub basis: BasisDesc,
    pub levels: i64,
    pub boundary: LayerExtension,
    #[serde(deserialize_with = "crate::fixed_array::exact")]
    pub origin: [f64; 2],
    pub cell_size: f64,
    pub gamma: f64,
    pub fog_y: f64,
    #[serde(default = "one")]
    pub beta: f64,
    #[serde(default = "white", deserialize_with = "crate::fixed_array::exact")]
    pub color: [f64; 3],
    #[serde(default)]
    pub slab: Option<f64>,
    /// Zero-extension margin K of the decomposition (zero boundary only; default 0).
    #[serde(default)]
    pub margin: Option<i64>,
}

/// Largest `fog.margin` accepted.
pub const MAX_MARGIN: usize = 1024;

fn one() -> f64 {
    1.0
}
fn white() -> [f64; 3] {
    [1.0; 3]
}

/// The `[ground]` table.
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct GroundDesc {
    pub y: f64,
    #[serde(default = "grey", deserialize_with = "crate::fixed_array::exact")]
    pub color: [f64; 3],
}

fn grey() -> [f64; 3] {
    [0.5; 3]
}

/// One `[[boxes]]` entry.
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct BoxDesc {
    #[serde(deserialize_with = "crate::fixed_array::exact")]
    pub min: [f64; 3],
    #[serde(deserialize_with = "crate::fixed_array::exact")]
    pub max: [f64; 3],
    #[serde(default = "grey", deserialize_with = "crate::fixed_array::exact")]
    pub color: [f64; 3],
}

/// The `[gbuffer]` table.
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct GBufferDesc {
    pub color: PathBuf,
    pub depth: PathBuf,
}

/// The `[sun]` table (chapter 11): a directional source (see [`super::sun`]).
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct SunDesc {
    /// Direction *towards* the sun (any non-zero length).
    #[serde(deserialize_with = "crate::fixed_array::exact")]
    pub direction: [f64; 3],
    /// Radiance J of the sun (linear RGB).
    #[serde(default = "white", deserialize_with = "crate::fixed_array::exact")]
    pub color: [f64; 3],
}

/// A scene file as written.
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct SceneDesc {
    pub fog: FogDesc,
    /// Needed only to render or to make camera rays ([`Scene::camera`]).
    #[serde(default)]
    pub camera: Option<CameraDesc>,
    #[serde(default, deserialize_with = "crate::fixed_array::exact_opt")]
    pub background: Option<[f64; 3]>,
    #[serde(default)]
    pub ground: Option<GroundDesc>,
    #[serde(default)]
    pub boxes: Vec<BoxDesc>,
    #[serde(default)]
    pub gbuffer: Option<GBufferDesc>,
    #[serde(default)]
    pub sun: Option<SunDesc>,
}

/// An analytic surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Surface {
    /// The plane `y = y0`.
    Ground { y: f64, color: DVec3 },
    /// An axis-aligned box.
    Box {
        min: DVec3,
        max: DVec3,
        color: DVec3,
    },
}

/// A G-buffer: per-pixel surface radiance and distance along the pixel's ray.
#[derive(Clone, Debug, PartialEq)]
pub struct GBuffer {
    pub width: usize,
    pub height: usize,
    pub color: Vec<DVec3>,
    pub depth: Vec<f64>,
}

/// A validated scene.
#[derive(Clone, Debug)]
pub struct Scene {
    pub fog: FogModel,
    /// The `[camera]` table, when the scene has one ([`Scene::camera`]).
    pub camera: Option<Camera>,
    /// β and L_fog of eq. 8.6.
    pub beta: f64,
    pub fog_color: DVec3,
    /// Half-height of the slab for the as-stated integrators (`None`: derived from γ).
    pub slab: Option<f64>,
    pub background: DVec3,
    pub surfaces: Vec<Surface>,
    pub gbuffer: Option<GBuffer>,
    pub sun: Option<(DVec3, DVec3)>,
    /// The fogmap as read (rows along z), for layered decompositions.
    pub fogmap: crate::io::Array,
    /// Where the scene came from (for messages).
    pub path: PathBuf,
}

fn key_err(path: &Path, key: &str, expected: &str) -> Error {
    Error::Key {
        path: path.to_path_buf(),
        key: key.into(),
        expected: expected.into(),
    }
}

fn color(path: &Path, key: &str, c: [f64; 3]) -> Result<DVec3> {
    let v = DVec3::from_array(c);
    if !v.is_finite() || v.min_element() < 0.0 {
        return Err(key_err(
            path,
            key,
            "three finite non-negative numbers [r, g, b]",
        ));
    }
    Ok(v)
}

impl Scene {
    /// Reads and validates a scene file; relative paths are resolved against its folder.
    ///
    /// # Errors
    /// Those of reading the TOML file and of [`Scene::from_desc`].
    pub fn load(path: &Path) -> Result<Scene> {
        let desc: SceneDesc = crate::io::read_toml(path)?;
        Scene::from_desc(desc, path)
    }

    /// Validates a parsed scene; `path` is the scene file (relative paths resolve against its
    /// folder, errors name it).
    ///
    /// # Errors
    /// An error naming the scene file and the key for every value out of its documented range
    /// (module documentation), and those of loading the fogmap, the camera and the
    /// decomposition ([`crate::fog::layers::decompose`]).
    pub fn from_desc(desc: SceneDesc, path: &Path) -> Result<Scene> {
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let f = &desc.fog;
        let order = f.basis.order().ok_or_else(|| {
            key_err(
                path,
                "fog.basis",
                "haar, linear, quadratic, bspline:M, or the order M as an integer",
            )
        })?;
        super::basis::check_order(order).map_err(|_| {
            key_err(
                path,
                "fog.basis",
                &format!("an order in 1..={}", super::basis::MAX_ORDER),
            )
        })?;
        if f.levels < 0 || f.levels > 16 {
            return Err(key_err(path, "fog.levels", "an integer in 0..=16"));
        }
        if !(f.cell_size > 0.0 && f.cell_size.is_finite()) {
            return Err(key_err(path, "fog.cell_size", "a positive finite length"));
        }
        if !(f.origin[0].is_finite() && f.origin[1].is_finite()) {
            return Err(key_err(path, "fog.origin", "[x0, z0], two finite numbers"));
        }
        if !(f.gamma > 0.0 && f.gamma <= 1.0) {
            return Err(key_err(path, "fog.gamma", "a number in (0, 1]"));
        }
        if !f.fog_y.is_finite() {
            return Err(key_err(path, "fog.fog_y", "a finite number"));
        }
        if !(f.beta >= 0.0 && f.beta.is_finite()) {
            return Err(key_err(path, "fog.beta", "a finite number ≥ 0"));
        }
        if let Some(s) = f.slab {
            if !(s > 0.0) {
                return Err(key_err(
                    path,
                    "fog.slab",
                    "a positive half-height (inf allowed)",
                ));
            }
        }
        let fog_color = color(path, "fog.color", f.color)?;
        let map_path = dir.join(&f.fogmap);
        let fogmap = crate::io::read_map(&map_path)?;
        if fogmap.shape.len() != 2
            || fogmap.shape[0] == 0
            || fogmap.shape[1] == 0
            || fogmap.shape[0] > MAX_FOGMAP_SIDE
            || fogmap.shape[1] > MAX_FOGMAP_SIDE
        {
            return Err(Error::Shape {
                what: format!("{} (fog.fogmap)", map_path.display()),
                got: fogmap.shape.clone(),
                expected: format!(
                    "a 2D map [rows along z, columns along x], sides 1..={MAX_FOGMAP_SIDE}"
                ),
            });
        }
        let margin = match f.margin {
            None => 0,
            Some(k) => {
                if f.boundary == LayerExtension::Periodic {
                    return Err(key_err(
                        path,
                        "fog.margin",
                        "no margin with boundary = \"periodic\" (periodic layers have no \
                         zero extension); drop the key or use boundary = \"zero\"",
                    ));
                }
                let side = fogmap.shape[0].max(fogmap.shape[1]);
                if k < 0 || k as usize > MAX_MARGIN || side + 2 * k as usize > MAX_FOGMAP_SIDE {
                    return Err(key_err(
                        path,
                        "fog.margin",
                        &format!(
                            "an integer in 0..={} (at most {MAX_MARGIN}, and the fogmap's \
                             longest side {side} plus twice the margin at most \
                             {MAX_FOGMAP_SIDE})",
                            MAX_MARGIN.min((MAX_FOGMAP_SIDE - side.min(MAX_FOGMAP_SIDE)) / 2)
                        ),
                    ));
                }
                k as usize
            }
        };
        let vertical = Vertical::new(f.gamma, f.fog_y)?;
        let mut fog = FogModel::from_fogmap(
            &fogmap.data,
            fogmap.shape[0],
            fogmap.shape[1],
            order,
            f.boundary,
            f.origin,
            f.cell_size,
            vertical,
        )?;
        fog.margin = margin;
        if f.levels > 0 {
            super::layers::decompose(&mut fog, f.levels as usize).map_err(|e| Error::Key {
                path: path.to_path_buf(),
                key: "fog.levels".into(),
                expected: format!("a decomposition the fogmap allows: {e}"),
            })?;
        }
        let camera = desc.camera.as_ref().map(Camera::new).transpose()?;
        let mut surfaces = Vec::new();
        if let Some(g) = &desc.ground {
            if !g.y.is_finite() {
                return Err(key_err(path, "ground.y", "a finite altitude"));
            }
            surfaces.push(Surface::Ground {
                y: g.y,
                color: color(path, "ground.color", g.color)?,
            });
        }
        for (i, b) in desc.boxes.iter().enumerate() {
            let (mn, mx) = (DVec3::from_array(b.min), DVec3::from_array(b.max));
            if !mn.is_finite() || !mx.is_finite() || mn.cmpge(mx).any() {
                return Err(key_err(
                    path,
                    &format!("boxes[{i}]"),
                    "finite min and max with min < max on every axis",
                ));
            }
            surfaces.push(Surface::Box {
                min: mn,
                max: mx,
                color: color(path, &format!("boxes[{i}].color"), b.color)?,
            });
        }
        let background = match desc.background {
            Some(c) => color(path, "background", c)?,
            None => DVec3::ZERO,
        };
        let gbuffer = match (&desc.gbuffer, &camera) {
            (None, _) => None,
            (Some(_), None) => {
                return Err(key_err(
                    path,
                    "camera",
                    "a [camera] table: the [gbuffer] is at the camera's resolution",
                ))
            }
            (Some(g), Some(cam)) => {
                Some(load_gbuffer(&dir.join(&g.color), &dir.join(&g.depth), cam)?)
            }
        };
        let sun = match &desc.sun {
            None => None,
            Some(s) => {
                // scale-invariant: [1e300, 1e300, 1e300] is the direction (1, 1, 1)/√3; glam's
                // v·(1/|v|) where the unscaled length is accurate (the bits of existing scenes)
                let v = DVec3::from_array(s.direction);
                let d = crate::num::unit::normalize(v).ok_or_else(|| {
                    key_err(
                        path,
                        "sun.direction",
                        "a finite non-zero vector towards the sun",
                    )
                })?;
                let big = v.abs().max_element();
                let d = if big >= libm::ldexp(1.0, -500) && big < libm::ldexp(1.0, 501) {
                    v.normalize()
                } else {
                    d
                };
                Some((d, color(path, "sun.color", s.color)?))
            }
        };
        Ok(Scene {
            fog,
            camera,
            beta: f.beta,
            fog_color,
            slab: f.slab,
            background,
            surfaces,
            gbuffer,
            sun,
            fogmap,
            path: path.to_path_buf(),
        })
    }

    /// Nearest analytic surface hit by `o + t·d`, `t ∈ (0, t_max]`: (t, colour).
    pub fn hit(&self, o: DVec3, d: DVec3, t_max: f64) -> Option<(f64, DVec3)> {
        let mut best: Option<(f64, DVec3)> = None;
        for s in &self.surfaces {
            let t = match *s {
                Surface::Ground { y, .. } => {
                    if d.y != 0.0 {
                        let t = (y - o.y) / d.y;
                        if t > 0.0 {
                            Some(t)
                        } else {
                            None
                        }
                    } else {
                        None
                    }
                }
                Surface::Box { min, max, .. } => {
                    let mut lo = 0.0f64;
                    let mut hi = f64::INFINITY;
                    let mut ok = true;
                    for a in 0..3 {
                        if d[a] == 0.0 {
                            if !(o[a] >= min[a] && o[a] <= max[a]) {
                                ok = false;
                            }
                            continue;
                        }
                        let (t0, t1) = ((min[a] - o[a]) / d[a], (max[a] - o[a]) / d[a]);
                        lo = lo.max(t0.min(t1));
                        hi = hi.min(t0.max(t1));
                    }
                    if ok && lo <= hi && lo > 0.0 {
                        Some(lo)
                    } else {
                        None
                    }
                }
            };
            if let Some(t) = t {
                if t <= t_max && best.map_or(true, |(b, _)| t < b) {
                    let c = match *s {
                        Surface::Ground { color, .. } | Surface::Box { color, .. } => color,
                    };
                    best = Some((t, c));
                }
            }
        }
        best
    }

    /// The ray of pixel (x, y) with `t_max` at the first surface (G-buffer depth if given), and
    /// the surface radiance L(P) (the background if nothing is hit).
    ///
    /// # Errors
    /// Those of [`Scene::camera`].
    pub fn pixel(&self, x: u32, y: u32) -> Result<(super::ray::Ray, DVec3)> {
        Ok(self.pixel_of(self.camera()?, x, y))
    }

    /// The camera, or an error naming the scene file and the key `camera` when the scene has no
    /// `[camera]` table (only rendering and camera rays need one: optical depths of given rays
    /// do not).
    ///
    /// # Errors
    /// [`Error::Key`] (`camera`) when the scene has no camera.
    pub fn camera(&self) -> Result<&Camera> {
        self.camera.as_ref().ok_or_else(|| {
            key_err(
                &self.path,
                "camera",
                "a [camera] table (rendering and camera rays need one)",
            )
        })
    }

    /// [`Scene::pixel`] through the given camera (the scene's own: the G-buffer, if any, is at
    /// its resolution).
    pub(crate) fn pixel_of(&self, camera: &Camera, x: u32, y: u32) -> (super::ray::Ray, DVec3) {
        let (o, d) = camera.pixel_ray(x, y);
        if let Some(g) = &self.gbuffer {
            let i = y as usize * g.width + x as usize;
            let t = g.depth[i];
            let ray = super::ray::Ray {
                origin: o,
                dir: d,
                t_max: t,
            };
            let c = if t.is_finite() {
                g.color[i]
            } else {
                self.background
            };
            return (ray, c);
        }
        self.surface_ray(o, d, f64::INFINITY)
    }

    /// A ray clipped at its first analytic surface within `t_max`, with L(P).
    pub fn surface_ray(&self, o: DVec3, d: DVec3, t_max: f64) -> (super::ray::Ray, DVec3) {
        match self.hit(o, d, t_max) {
            Some((t, c)) => (
                super::ray::Ray {
                    origin: o,
                    dir: d,
                    t_max: t,
                },
                c,
            ),
            None => (
                super::ray::Ray {
                    origin: o,
                    dir: d,
                    t_max,
                },
                self.background,
            ),
        }
    }
}

fn load_gbuffer(color_path: &Path, depth_path: &Path, cam: &Camera) -> Result<GBuffer> {
    let (w, h) = (cam.width as usize, cam.height as usize);
    let c = crate::io::read_exr(color_path)?;
    if (c.width, c.height) != (w, h) {
        return Err(Error::Shape {
            what: format!("{} (gbuffer.color)", color_path.display()),
            got: vec![c.height, c.width],
            expected: format!("the camera's resolution [{h}, {w}]"),
        });
    }
    let mut chans = Vec::new();
    for n in ["R", "G", "B"] {
        chans.push(c.channel(n).ok_or_else(|| {
            Error::format(
                color_path,
                format!("gbuffer.color: expected channels R, G, B; {n} is missing"),
            )
        })?);
    }
    let mut color = Vec::with_capacity(w * h);
    for i in 0..w * h {
        let v = DVec3::new(chans[0][i] as f64, chans[1][i] as f64, chans[2][i] as f64);
        if !v.is_finite() {
            return Err(Error::NonFinite {
                what: format!("{} (gbuffer.color)", color_path.display()),
                index: vec![i / w, i % w],
                value: v.x + v.y + v.z,
            });
        }
        color.push(v);
    }
    let d = crate::io::read_exr(depth_path)?;
    if (d.width, d.height) != (w, h) || d.channels.len() != 1 {
        return Err(Error::Shape {
            what: format!("{} (gbuffer.depth)", depth_path.display()),
            got: vec![d.height, d.width, d.channels.len()],
            expected: format!("one channel at the camera's resolution [{h}, {w}]"),
        });
    }
    let mut depth = Vec::with_capacity(w * h);
    for (i, &v) in d.channels[0].1.iter().enumerate() {
        let v = v as f64;
        if !(v >= 0.0) {
            return Err(Error::NonFinite {
                what: format!(
                    "{} (gbuffer.depth: distances ≥ 0 or inf)",
                    depth_path.display()
                ),
                index: vec![i / w, i % w],
                value: v,
            });
        }
        depth.push(v);
    }
    Ok(GBuffer {
        width: w,
        height: h,
        color,
        depth,
    })
}
