//! Smoke scenes: the TOML contract, parsed and validated.
//!
//! ```toml
//! [volume]
//! min = [-1, -1, -1]                 # world box [min, max)
//! max = [1, 1, 1]
//! extinction_resolution = [32, 32, 32]
//! occlusion_resolution = [16, 16, 16]
//! extinction = "ev.npy"              # optional: [nx, ny, nz] volume used instead of the RBFs
//!
//! [[rbf]]
//! center = [0, 0, 0]
//! density = 4.0                      # c, peak density (per world unit)
//! inverse_width = 3.0                # a, in c·exp(−a²‖x − b‖²)
//!
//! [[light]]
//! position = [0, 0.9, 0]
//! intensity = 1.0                    # J, or [r, g, b]
//!
//! [[mesh]]                           # optional
//! obj = "box.obj"                    # relative to the scene file, or
//! # builtin = "teapot"  tessellation = 8   (Newell's teapot, y up, height 3.15)
//! extinction = 50.0                  # extinction of its voxels (per world unit)
//! scale = 1.0                        # optional, then translate
//! translate = [0, 0, 0]
//! diffuse = [0.8, 0.8, 0.8]          # Phong material (optional, these defaults)
//! specular = [0.0, 0.0, 0.0]
//! shininess = 16.0
//! ambient = [0.0, 0.0, 0.0]
//!
//! [camera]                           # see brume::camera (required for rendering only)
//! ...
//!
//! [injection]                        # optional
//! mode = "point"                     # "point" (cell centres) or "average" (exact cell means)
//! tolerance = 1e-6                   # Gaussians cut off below this density
//!
//! [render]                           # optional
//! step = 0.01                        # Δ of Algorithm 13 (default: ½ the smallest EV cell)
//! sampler = "nearest"                # or "trilinear", "trilinear-8bit" (8-bit filter weights)
//! tolerance = 1e-4                   # relative tolerance of the exact reference
//! ```
//!
//! Unknown keys are refused (a misspelt key is an error, not a silent default); every error
//! names the file, the key (`rbf[3].inverse_width`) and the expected form.

use super::model::{Light, Rbf};
pub use super::texture_sampler::Sampler;
use crate::camera::{Camera, CameraDesc};
use crate::error::{Error, Result};
use crate::grid::Grid3;
use glam::DVec3;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Largest accepted side of a volume.
pub const MAX_SIDE: usize = 4096;
/// Largest accepted number of cells of a volume (2²⁸; 2 GiB as f64).
pub const MAX_CELLS: usize = 1 << 28;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScene {
    volume: RawVolume,
    #[serde(default)]
    rbf: Vec<RawRbf>,
    #[serde(default)]
    light: Vec<RawLight>,
    #[serde(default)]
    mesh: Vec<RawMesh>,
    camera: Option<CameraDesc>,
    #[serde(default)]
    injection: Option<RawInjection>,
    #[serde(default)]
    render: Option<RawRender>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawVolume {
    #[serde(deserialize_with = "crate::fixed_array::exact")]
    min: [f64; 3],
    #[serde(deserialize_with = "crate::fixed_array::exact")]
    max: [f64; 3],
    #[serde(deserialize_with = "crate::fixed_array::exact")]
    extinction_resolution: [i64; 3],
    #[serde(deserialize_with = "crate::fixed_array::exact")]
    occlusion_resolution: [i64; 3],
    extinction: Option<PathBuf>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRbf {
    #[serde(deserialize_with = "crate::fixed_array::exact")]
    center: [f64; 3],
    density: f64,
    inverse_width: f64,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum RawIntensity {
    Grey(f64),
    #[serde(deserialize_with = "crate::fixed_array::exact")]
    Rgb([f64; 3]),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLight {
    #[serde(deserialize_with = "crate::fixed_array::exact")]
    position: [f64; 3],
    intensity: RawIntensity,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMesh {
    obj: Option<PathBuf>,
    builtin: Option<String>,
    tessellation: Option<i64>,
    extinction: f64,
    scale: Option<f64>,
    #[serde(default, deserialize_with = "crate::fixed_array::exact_opt")]
    translate: Option<[f64; 3]>,
    #[serde(default, deserialize_with = "crate::fixed_array::exact_opt")]
    diffuse: Option<[f64; 3]>,
    #[serde(default, deserialize_with = "crate::fixed_array::exact_opt")]
    specular: Option<[f64; 3]>,
    shininess: Option<f64>,
    #[serde(default, deserialize_with = "crate::fixed_array::exact_opt")]
    ambient: Option<[f64; 3]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawInjection {
    mode: Option<String>,
    tolerance: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRender {
    step: Option<f64>,
    sampler: Option<String>,
    tolerance: Option<f64>,
}

/// The `[volume]` table, validated.
#[derive(Clone, Debug, PartialEq)]
pub struct Volume {
    pub min: DVec3,
    pub max: DVec3,
    pub extinction_resolution: [usize; 3],
    pub occlusion_resolution: [usize; 3],
    /// Absolute path of the optional extinction volume.
    pub extinction: Option<PathBuf>,
}

impl Volume {
    /// An empty (zero) grid of `dims` over this box.
    pub fn grid<T: Clone>(&self, dims: [usize; 3], v: T) -> Grid3<T> {
        Grid3::filled(dims, self.min, self.max, v)
    }
}

/// A Phong material (12.3.5.2): `ambient + Σ_lights J/r²·e^{−τ}·(kd·max(n·l, 0) +
/// ks·max(r·v, 0)^shininess)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    pub diffuse: [f64; 3],
    pub specular: [f64; 3],
    pub shininess: f64,
    pub ambient: [f64; 3],
}

/// The triangles of a `[[mesh]]`: an OBJ file (`obj = "path"`, relative to the scene), or the
/// built-in Newell teapot (`builtin = "teapot"`, `tessellation = n` quads per patch side,
/// default 8).
#[derive(Clone, Debug, PartialEq)]
pub enum MeshSource {
    Obj(PathBuf),
    Teapot(usize),
}

/// A `[[mesh]]` entry, validated (the OBJ is loaded by [`super::mesh`]).
#[derive(Clone, Debug, PartialEq)]
pub struct MeshDesc {
    /// Where the triangles come from.
    pub source: MeshSource,
    /// Extinction of the mesh's voxels, per world unit.
    pub extinction: f64,
    pub scale: f64,
    pub translate: DVec3,
    pub material: Material,
}

/// How the EV is filled from the RBFs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum InjectMode {
    /// ρ at each cell centre (what a shader computes).
    #[default]
    Point,
    /// The exact mean of ρ over each cell.
    Average,
}

impl InjectMode {
    /// Parses a TOML/CLI name: `point` or `average`.
    ///
    /// # Errors
    /// A parameter error naming the accepted values for any other string.
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "point" => Ok(InjectMode::Point),
            "average" => Ok(InjectMode::Average),
            _ => Err(Error::param("injection mode", "point or average", s)),
        }
    }
}

impl std::str::FromStr for InjectMode {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        InjectMode::parse(s)
    }
}

/// A validated smoke scene.
#[derive(Clone, Debug)]
pub struct Scene {
    /// The file it was read from (for error messages).
    pub path: PathBuf,
    pub volume: Volume,
    pub rbfs: Vec<Rbf>,
    pub lights: Vec<Light>,
    pub meshes: Vec<MeshDesc>,
    pub camera: Option<Camera>,
    pub inject_mode: InjectMode,
    /// Absolute density below which a Gaussian is cut off (default 1e-6).
    pub inject_tolerance: f64,
    /// Ray-marching step Δ (world units).
    pub step: f64,
    pub sampler: Sampler,
    /// Relative tolerance of the exact single-scattering reference (default 1e-4).
    pub render_tolerance: f64,
}

fn finite3(path: &Path, key: &str, v: [f64; 3]) -> Result<DVec3> {
    let d = DVec3::from_array(v);
    if d.is_finite() {
        Ok(d)
    } else {
        Err(Error::Key {
            path: path.into(),
            key: key.into(),
            expected: format!("three finite numbers, got {v:?}"),
        })
    }
}

fn key_err(path: &Path, key: impl Into<String>, expected: impl Into<String>) -> Error {
    Error::Key {
        path: path.into(),
        key: key.into(),
        expected: expected.into(),
    }
}

/// Validates a resolution `[nx, ny, nz]`: each side in 1..=[`MAX_SIDE`], product ≤
/// [`MAX_CELLS`]; checked before anything is allocated.
///
/// # Errors
/// A key error naming `key` for a side outside 1..=[`MAX_SIDE`] or more than
/// [`MAX_CELLS`] cells.
pub fn check_resolution(path: &Path, key: &str, r: [i64; 3]) -> Result<[usize; 3]> {
    let ok = r.iter().all(|&n| n >= 1 && n as usize <= MAX_SIDE)
        && r.iter().map(|&n| n as u128).product::<u128>() <= MAX_CELLS as u128;
    if !ok {
        return Err(key_err(
            path,
            key,
            format!(
                "[nx, ny, nz], each in 1..={MAX_SIDE} and at most {MAX_CELLS} cells in all, got {r:?}"
            ),
        ));
    }
    Ok([r[0] as usize, r[1] as usize, r[2] as usize])
}

impl Scene {
    /// Reads and validates a scene file. Relative paths inside it are resolved against the
    /// file's folder. Nothing large is allocated here (the optional extinction volume is read by
    /// [`super::medium_volume`]).
    ///
    /// # Errors
    /// Those of [`crate::io::read_text`] (a regular file of at most
    /// [`crate::io::MAX_TEXT_BYTES`]); [`Scene::parse`]'s errors.
    pub fn load(path: &Path) -> Result<Scene> {
        let text = crate::io::read_text(path, "a smoke scene")?;
        crate::io::note_input(path);
        Self::parse(&text, path)
    }

    /// Parses scene text; `path` names the file in errors and anchors relative paths.
    ///
    /// # Errors
    /// A format error for text that is not a smoke scene (TOML syntax, unknown or missing
    /// keys); a key error naming the key for an invalid value (non-finite numbers, an empty or
    /// inverted box, a bad resolution, ...).
    pub fn parse(text: &str, path: &Path) -> Result<Scene> {
        let raw: RawScene = toml::from_str(text)
            .map_err(|e| Error::format(path, format!("invalid smoke scene: {e}")))?;
        let dir = path
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from("."));
        let resolve = |p: &Path| {
            if p.is_absolute() {
                p.to_path_buf()
            } else {
                dir.join(p)
            }
        };

        let v = &raw.volume;
        let min = finite3(path, "volume.min", v.min)?;
        let max = finite3(path, "volume.max", v.max)?;
        for a in 0..3 {
            if !(max[a] > min[a]) {
                return Err(key_err(
                    path,
                    "volume.max",
                    format!("greater than volume.min on every axis, got min {min} max {max}"),
                ));
            }
        }
        let volume = Volume {
            min,
            max,
            extinction_resolution: check_resolution(
                path,
                "volume.extinction_resolution",
                v.extinction_resolution,
            )?,
            occlusion_resolution: check_resolution(
                path,
                "volume.occlusion_resolution",
                v.occlusion_resolution,
            )?,
            extinction: v.extinction.as_deref().map(resolve),
        };

        let mut rbfs = Vec::with_capacity(raw.rbf.len());
        for (i, r) in raw.rbf.iter().enumerate() {
            let center = finite3(path, &format!("rbf[{i}].center"), r.center)?;
            if !(r.density.is_finite() && r.density >= 0.0) {
                return Err(key_err(
                    path,
                    format!("rbf[{i}].density"),
                    format!("a finite peak density ≥ 0, got {}", r.density),
                ));
            }
            if !(r.inverse_width.is_finite() && r.inverse_width > 0.0) {
                return Err(key_err(
                    path,
                    format!("rbf[{i}].inverse_width"),
                    format!("a finite inverse width > 0, got {}", r.inverse_width),
                ));
            }
            rbfs.push(Rbf {
                center,
                density: r.density,
                inverse_width: r.inverse_width,
            });
        }

        let mut lights = Vec::with_capacity(raw.light.len());
        for (i, l) in raw.light.iter().enumerate() {
            let position = finite3(path, &format!("light[{i}].position"), l.position)?;
            let intensity = match l.intensity {
                RawIntensity::Grey(j) => [j; 3],
                RawIntensity::Rgb(j) => j,
            };
            if !intensity.iter().all(|j| j.is_finite() && *j >= 0.0) {
                return Err(key_err(
                    path,
                    format!("light[{i}].intensity"),
                    format!("a finite number ≥ 0 or [r, g, b] of them, got {intensity:?}"),
                ));
            }
            lights.push(Light {
                position,
                intensity,
            });
        }

        let mut meshes = Vec::with_capacity(raw.mesh.len());
        for (i, m) in raw.mesh.iter().enumerate() {
            let k = |s: &str| format!("mesh[{i}].{s}");
            if !(m.extinction.is_finite() && m.extinction >= 0.0) {
                return Err(key_err(path, k("extinction"), "a finite number ≥ 0"));
            }
            let scale = m.scale.unwrap_or(1.0);
            if !(scale.is_finite() && scale > 0.0) {
                return Err(key_err(path, k("scale"), "a finite number > 0"));
            }
            let translate = finite3(path, &k("translate"), m.translate.unwrap_or([0.0; 3]))?;
            let col = |key: &str, v: Option<[f64; 3]>, d: f64| -> Result<[f64; 3]> {
                let v = v.unwrap_or([d; 3]);
                if v.iter().all(|x| x.is_finite() && *x >= 0.0) {
                    Ok(v)
                } else {
                    Err(key_err(path, k(key), "[r, g, b], finite and ≥ 0"))
                }
            };
            let shininess = m.shininess.unwrap_or(16.0);
            if !(shininess.is_finite() && shininess >= 0.0) {
                return Err(key_err(path, k("shininess"), "a finite number ≥ 0"));
            }
            let source = match (&m.obj, &m.builtin) {
                (Some(o), None) => MeshSource::Obj(resolve(o)),
                (None, Some(b)) if b == "teapot" => {
                    let n = m.tessellation.unwrap_or(8);
                    if !(1..=64).contains(&n) {
                        return Err(key_err(path, k("tessellation"), "an integer in 1..=64"));
                    }
                    MeshSource::Teapot(n as usize)
                }
                _ => {
                    return Err(key_err(
                        path,
                        k("obj"),
                        "exactly one of obj = \"file.obj\" or builtin = \"teapot\"",
                    ))
                }
            };
            meshes.push(MeshDesc {
                source,
                extinction: m.extinction,
                scale,
                translate,
                material: Material {
                    diffuse: col("diffuse", m.diffuse, 0.8)?,
                    specular: col("specular", m.specular, 0.0)?,
                    shininess,
                    ambient: col("ambient", m.ambient, 0.0)?,
                },
            });
        }

        let camera = match &raw.camera {
            None => None,
            Some(c) => Some(Camera::new(c).map_err(|e| match e {
                Error::Parameter {
                    name,
                    expected,
                    got,
                } => Error::Key {
                    path: path.into(),
                    key: name,
                    expected: format!("{expected}, got {got}"),
                },
                other => other,
            })?),
        };

        let (mut inject_mode, mut inject_tolerance) = (InjectMode::Point, 1e-6);
        if let Some(inj) = &raw.injection {
            if let Some(m) = &inj.mode {
                inject_mode = InjectMode::parse(m)
                    .map_err(|_| key_err(path, "injection.mode", "\"point\" or \"average\""))?;
            }
            if let Some(t) = inj.tolerance {
                if !(t.is_finite() && t >= 0.0) {
                    return Err(key_err(path, "injection.tolerance", "a finite number ≥ 0"));
                }
                inject_tolerance = t;
            }
        }

        let ev_h = (max - min)
            / DVec3::new(
                volume.extinction_resolution[0] as f64,
                volume.extinction_resolution[1] as f64,
                volume.extinction_resolution[2] as f64,
            );
        let (mut step, mut sampler, mut render_tolerance) =
            (0.5 * ev_h.min_element(), Sampler::Nearest, 1e-4);
        if let Some(r) = &raw.render {
            if let Some(s) = r.step {
                let diag = (max - min).length();
                if !(s.is_finite() && s > 0.0 && s >= diag * 1e-7) {
                    return Err(key_err(
                        path,
                        "render.step",
                        format!("a step > 0 and ≥ 1e-7 × the box diagonal ({diag}), got {s}"),
                    ));
                }
                step = s;
            }
            if let Some(s) = &r.sampler {
                sampler = Sampler::parse(s)
                    .map_err(|_| key_err(path, "render.sampler", "\"nearest\" or \"trilinear\""))?;
            }
            if let Some(t) = r.tolerance {
                if !(t.is_finite() && t > 0.0 && t < 1.0) {
                    return Err(key_err(path, "render.tolerance", "a number in (0, 1)"));
                }
                render_tolerance = t;
            }
        }

        Ok(Scene {
            path: path.to_path_buf(),
            volume,
            rbfs,
            lights,
            meshes,
            camera,
            inject_mode,
            inject_tolerance,
            step,
            sampler,
            render_tolerance,
        })
    }

    /// The light `i`, or a parameter error naming the number of lights.
    ///
    /// # Errors
    /// A parameter error naming the valid range for `i` ≥ the number of lights.
    pub fn light(&self, i: usize) -> Result<&Light> {
        self.lights.get(i).ok_or_else(|| {
            Error::param("light", format!("an index in 0..{}", self.lights.len()), i)
        })
    }

    /// The camera, or an error saying that rendering needs a `[camera]` table.
    ///
    /// # Errors
    /// A key error if the scene has no `[camera]` table.
    pub fn camera(&self) -> Result<&Camera> {
        self.camera
            .as_ref()
            .ok_or_else(|| key_err(&self.path, "camera", "a [camera] table (needed to render)"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
[volume]
min = [-1, -1, -1]
max = [1, 1, 1]
extinction_resolution = [8, 8, 8]
occlusion_resolution = [4, 4, 4]
[[rbf]]
center = [0, 0, 0]
density = 2.0
inverse_width = 3.0
[[light]]
position = [0, 0.5, 0]
intensity = [1, 2, 3]
[[light]]
position = [0, -0.5, 0]
intensity = 4
"#;

    fn err(text: &str) -> String {
        Scene::parse(text, Path::new("s.toml"))
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn parses_the_contract() {
        let s = Scene::parse(GOOD, Path::new("/x/s.toml")).unwrap();
        assert_eq!(s.volume.extinction_resolution, [8, 8, 8]);
        assert_eq!(s.volume.occlusion_resolution, [4, 4, 4]);
        assert_eq!(s.rbfs[0].density, 2.0);
        assert_eq!(s.rbfs[0].inverse_width, 3.0);
        assert_eq!(s.lights[0].intensity, [1.0, 2.0, 3.0]);
        assert_eq!(s.lights[1].intensity, [4.0; 3]);
        assert_eq!(s.step, 0.125);
        assert!(s.camera.is_none());
    }

    #[test]
    fn errors_name_the_key_and_the_expected_form() {
        let e = err(&GOOD.replace("density = 2.0", "density = -2.0"));
        assert!(e.contains("rbf[0].density") && e.contains("≥ 0"), "{e}");
        let e = err(&GOOD.replace("density = 2.0", "density = nan"));
        assert!(e.contains("rbf[0].density"), "{e}");
        let e = err(&GOOD.replace("inverse_width = 3.0", "inverse_width = 0"));
        assert!(e.contains("rbf[0].inverse_width"), "{e}");
        let e = err(&GOOD.replace("[8, 8, 8]", "[8, 0, 8]"));
        assert!(e.contains("volume.extinction_resolution"), "{e}");
        let e = err(&GOOD.replace("[4, 4, 4]", "[100000, 100000, 100000]"));
        assert!(e.contains("volume.occlusion_resolution"), "{e}");
        let e = err(&GOOD.replace("max = [1, 1, 1]", "max = [1, -1, 1]"));
        assert!(e.contains("volume.max"), "{e}");
        let e = err(&GOOD.replace("inverse_width", "inverse_widht"));
        assert!(e.contains("inverse_widht") || e.contains("unknown"), "{e}");
        let e = err(&GOOD.replace("intensity = 4", "intensity = \"bright\""));
        assert!(e.contains("s.toml"), "{e}");
        let e = err(&GOOD.replace("intensity = 4", "intensity = -4"));
        assert!(e.contains("light[1].intensity"), "{e}");
        let e = err("[volume]\nmin = [0,0]\n");
        assert!(e.contains("s.toml"), "{e}");
    }
}
