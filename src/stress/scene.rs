//! Scene-file values at and beyond their limits: arrays of the wrong length, magnitudes near
//! overflow in scene keys and maps, and the outputs they lead to. Each case is either refused
//! naming the key (or the output value and its index), or computed with a reference: the sun
//! direction against the exact `(1, 1, 1)/√3`, renders against "every value finite" (their
//! exactness is the integrators' cases).

use super::case::{Case, Extent, Outcome};
use crate::error::{Error, Result};
use crate::real::Dtype;
use std::path::Path;

const FOG_SCENE: &str = r#"
[fog]
fogmap = "map.npy"
basis = "linear"
levels = 0
boundary = "zero"
origin = [0.0, 0.0]
cell_size = 1.0
gamma = 0.5
fog_y = 0.5
beta = 1.0

[camera]
position = [4.0, 3.0, 12.0]
target = [4.0, 0.0, 4.0]
up = [0.0, 1.0, 0.0]
fov = 50.0
resolution = [6, 4]
"#;

const SMOKE_SCENE: &str = r#"
[volume]
min = [-1.0, -1.0, -1.0]
max = [1.0, 1.0, 1.0]
extinction_resolution = [8, 8, 8]
occlusion_resolution = [8, 8, 8]

[[rbf]]
center = [0.0, 0.0, 0.0]
density = 2.0
inverse_width = 3.0

[[light]]
position = [0.5, 0.5, 0.5]
intensity = 1.0

[camera]
position = [0.0, 0.0, 3.0]
target = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
fov = 40.0
resolution = [4, 3]
"#;

fn fog_desc(text: &str) -> Result<crate::fog::scene::SceneDesc> {
    toml::from_str(text).map_err(|e| Error::format("stress fog scene", e.to_string()))
}

fn smoke_scene(text: &str) -> Result<crate::smoke::Scene> {
    crate::smoke::Scene::parse(text, Path::new("stress-smoke.toml"))
}

/// A fog scene in a fresh folder with a `rows × cols` fogmap of `value`s.
fn fog_scene(dir: &Path, text: &str, value: f64, n: usize) -> Result<crate::fog::Scene> {
    crate::io::write_npy(
        &dir.join("map.npy"),
        &[n, n],
        &vec![value; n * n],
        Dtype::F64,
    )?;
    let p = dir.join("scene.toml");
    std::fs::write(&p, text).map_err(|e| Error::io(&p, e))?;
    crate::fog::Scene::load(&p)
}

fn array_cases(out: &mut Vec<Case>) {
    let fam = "scene arrays";
    let want = ["invalid length", "exactly"];
    out.push(Case::refusal(
        fam,
        "fog: camera resolution = [6, 4, 3]",
        fog_desc(&FOG_SCENE.replace("resolution = [6, 4]", "resolution = [6, 4, 3]")),
        &["invalid length 3", "exactly 2", "resolution"],
    ));
    out.push(Case::refusal(
        fam,
        "fog: fog.origin = [0, 0, 99]",
        fog_desc(&FOG_SCENE.replace("origin = [0.0, 0.0]", "origin = [0.0, 0.0, 99.0]")),
        &["invalid length 3", "exactly 2", "origin"],
    ));
    out.push(Case::refusal(
        fam,
        "fog: camera position = [4, 3]",
        fog_desc(&FOG_SCENE.replace("position = [4.0, 3.0, 12.0]", "position = [4.0, 3.0]")),
        &["invalid length 2", "exactly 3", "position"],
    ));
    out.push(Case::refusal(
        fam,
        "fog: [[boxes]] min of 4 numbers",
        fog_desc(&format!(
            "{FOG_SCENE}\n[[boxes]]\nmin = [0.0, 0.0, 0.0, 1.0]\nmax = [1.0, 1.0, 1.0]\n"
        )),
        &want,
    ));
    out.push(Case::refusal(
        fam,
        "fog: sun direction of 4 numbers",
        fog_desc(&format!(
            "{FOG_SCENE}\n[sun]\ndirection = [1.0, 1.0, 1.0, 1.0]\n"
        )),
        &want,
    ));
    out.push(Case::refusal(
        fam,
        "smoke: volume.min = [−1, −1, −1, −1]",
        smoke_scene(
            &SMOKE_SCENE.replace("min = [-1.0, -1.0, -1.0]", "min = [-1.0, -1.0, -1.0, -1.0]"),
        ),
        &["invalid length 4", "exactly 3", "min"],
    ));
    out.push(Case::refusal(
        fam,
        "smoke: extinction_resolution = [8, 8]",
        smoke_scene(&SMOKE_SCENE.replace(
            "extinction_resolution = [8, 8, 8]",
            "extinction_resolution = [8, 8]",
        )),
        &["invalid length 2", "extinction_resolution"],
    ));
    out.push(Case::refusal(
        fam,
        "smoke: rbf center = [0, 0]",
        smoke_scene(&SMOKE_SCENE.replace("center = [0.0, 0.0, 0.0]", "center = [0.0, 0.0]")),
        &["invalid length 2", "center"],
    ));
    out.push(Case::refusal(
        fam,
        "smoke: camera resolution = [4, 3, 1]",
        smoke_scene(&SMOKE_SCENE.replace("resolution = [4, 3]", "resolution = [4, 3, 1]")),
        &["invalid length 3", "resolution"],
    ));
    out.push(Case::refusal(
        fam,
        "smoke: light intensity = [1, 1, 1, 1]",
        smoke_scene(&SMOKE_SCENE.replace("intensity = 1.0", "intensity = [1.0, 1.0, 1.0, 1.0]")),
        &["intensity"],
    ));
}

/// Accepted with every output finite, or refused naming one of `names`.
fn finite_or_refused<T>(name: &str, r: Result<T>, names: &[&str], note: &str) -> Case {
    match r {
        Ok(_) => Case {
            family: "scene extremes",
            name: name.into(),
            error: Some(0.0),
            bound: Some(0.0),
            outcome: Outcome::Pass,
            note: note.into(),
        },
        Err(e) => Case::refusal("scene extremes", name, Err::<(), _>(e), names),
    }
}

fn extreme_cases(out: &mut Vec<Case>) {
    let fam = "scene extremes";
    let dir = match tempfile::tempdir() {
        Ok(d) => d,
        Err(e) => {
            out.push(Case::unexpected(
                fam,
                "temporary folder",
                &Error::io("tempdir", e),
            ));
            return;
        }
    };
    let d = dir.path();
    let first = out.len();
    extreme_cases_in(out, d);
    strip_tmp(&mut out[first..], d);
}

fn extreme_cases_in(out: &mut Vec<Case>, d: &Path) {
    let fam = "scene extremes";
    let integ = crate::fog::Integrator::Exact;
    let render = |s: &crate::fog::Scene| crate::fog::render_scene(s, &integ, None);
    // β = 1e308: the fog's radiance β·L_fog·(1 − T) exceeds the f32 range of the image
    let r = fog_scene(d, &FOG_SCENE.replace("beta = 1.0", "beta = 1e308"), 1.0, 8)
        .and_then(|s| render(&s));
    out.push(finite_or_refused(
        "fog: beta = 1e308, render",
        r,
        &["image radiance", "f32 range"],
        "image finite and within f32",
    ));
    for v in [f64::MAX, -f64::MAX, 1e300] {
        let r = fog_scene(d, FOG_SCENE, v, 8).and_then(|s| render(&s));
        out.push(finite_or_refused(
            &format!("fog: fogmap of {v:e}, render"),
            r,
            &["image"],
            "image finite and within f32 (radiance of an opaque fog is β·L_fog)",
        ));
    }
    // the sun's direction normalised whatever its length
    let name = "fog: sun direction [1e300, 1e300, 1e300]";
    match fog_scene(
        d,
        &format!("{FOG_SCENE}\n[sun]\ndirection = [1e300, 1e300, 1e300]\n"),
        1.0,
        8,
    ) {
        Ok(s) => {
            let want = 1.0 / 3f64.sqrt();
            let e = match s.sun {
                Some((dir, _)) => super::case::max_err(
                    dir.to_array()
                        .iter()
                        .map(|&c| super::case::rel_err(c, want, want)),
                ),
                None => f64::NAN,
            };
            out.push(Case::measured(
                fam,
                name,
                e,
                2.0 * f64::EPSILON,
                "exact (1, 1, 1)/√3",
            ));
        }
        Err(e) => out.push(Case::unexpected(fam, name, &e)),
    }
    out.push(Case::refusal(
        fam,
        "fog: sun direction [0, 0, 0]",
        fog_scene(
            d,
            &format!("{FOG_SCENE}\n[sun]\ndirection = [0.0, 0.0, 0.0]\n"),
            1.0,
            8,
        ),
        &["sun.direction"],
    ));
    // smoke: a light of intensity 1e308 and a peak density of 1e308
    use crate::smoke::render::{render_scene, RenderMethod};
    use crate::smoke::Layout;
    let r = smoke_scene(&SMOKE_SCENE.replace("intensity = 1.0", "intensity = 1e308"))
        .and_then(|s| render_scene(&s, Layout::Xyz, RenderMethod::Exact, 1));
    out.push(finite_or_refused(
        "smoke: light intensity 1e308, exact render",
        r,
        &["image radiance"],
        "image finite and within f32",
    ));
    let r = smoke_scene(&SMOKE_SCENE.replace("density = 2.0", "density = 1e308"))
        .and_then(|s| render_scene(&s, Layout::Xyz, RenderMethod::Exact, 1));
    out.push(finite_or_refused(
        "smoke: rbf density 1e308, exact render",
        r,
        &["image"],
        "image finite and within f32",
    ));
    // storage: 1e308 into f16 (max 65504) and f32
    for (dt, v) in [
        (Dtype::F16, 1e308),
        (Dtype::F16, 65520.0),
        (Dtype::F32, 1e308),
    ] {
        out.push(Case::refusal(
            fam,
            format!("store {v:e} as {dt:?}"),
            crate::io::write_npy(&d.join("v.npy"), &[1], &[v], dt),
            &["exceeds the largest finite", "[0]"],
        ));
    }
    let r = crate::io::write_npy(&d.join("w.npy"), &[1], &[65504.0], Dtype::F16);
    out.push(finite_or_refused(
        "store 65504 (the f16 maximum) as F16",
        r,
        &["never"],
        "accepted: representable",
    ));
}

/// Every scene-file case.
pub fn cases(_extent: Extent) -> Vec<Case> {
    let mut out = Vec::new();
    array_cases(&mut out);
    extreme_cases(&mut out);
    out
}

/// The messages without the temporary folder's name (so the table is the same on every run).
fn strip_tmp(cases: &mut [Case], dir: &Path) {
    let d = dir.display().to_string();
    for c in cases {
        c.note = c.note.replace(&d, "<tmp>");
    }
}
