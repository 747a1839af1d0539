//! `brume budget SCENE`: the error a faithful GPU implementation of the as-stated method should
//! expect, measured by emulation against the f64 run of the same method, as a per-element
//! tolerance map for `brume diff --budget`.
//!
//! What is emulated (and what is not yet):
//! - fog scenes: the `thesis` integrator (Algorithm 9, n = 8 patch table, eq. 8.11 fixed form)
//!   over the camera's rays, with the patch table and/or the coefficient layers stored as
//!   16-bit or 32-bit floats (round to nearest even). The traversal's arithmetic stays f64.
//! - smoke scenes: the flag-aware as-stated occlusion propagation volume of one light at every
//!   OPV cell ([`brume::smoke::occlusion_volume_in`]), with the extinction volume and/or the
//!   OPV stored as 16-bit or 32-bit floats, the sweep run in emulated f32 arithmetic
//!   ([`brume::real::Gpu32`]) with and without fused multiply-add, and f32 + FMA arithmetic
//!   combined with f16 EV and OPV storage (the thesis' texture format). With
//!   `--quantity render`: the stated render's radiance at every pixel
//!   ([`brume::smoke::render::render_emulated`]) with f32/f16 EV and OPV storage, the sweep in
//!   emulated f32 with/without FMA, and 8-bit fixed-point trilinear filter weights (trilinear
//!   scenes), and all combined.
//! Fast `exp`/`rcp` do not enter the smoke runs (the sweep divides but takes no exponential;
//! fast division is not in the default budget). f32 arithmetic in the fog traversal is not yet
//! threaded through the kernels; the budget states which runs it
//! covers.

use super::Global;
use anyhow::Context;
use brume::io::{write_json, write_npy, Dtype};
use brume::oracle::budget::{measure, EmulatedRun};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// A fog scene (with a [fog] table) or a smoke scene (with a [volume] table).
    pub scene: PathBuf,
    /// Output folder: budget.npy (the per-element tolerance map) and budget.json (summary).
    #[arg(long, default_value = "brume-budget")]
    pub out: PathBuf,
    /// Factor applied to the worst emulated error at each element.
    #[arg(long, default_value_t = 2.0)]
    pub safety: f64,
    /// Smoke: the light whose occlusion volume is budgeted.
    #[arg(long, default_value_t = 0)]
    pub light: usize,
    /// Smoke: what is budgeted — `opv` (one light's occlusion volume at every OPV cell) or
    /// `render` (the stated render's linear radiance, [height, width, 3], all lights).
    #[arg(long, default_value = "opv", value_parser = ["opv", "render"])]
    pub quantity: String,
}

#[derive(serde::Serialize)]
struct Summary<'a> {
    schema_version: u32,
    scene: &'a std::path::Path,
    kind: &'static str,
    quantity: &'static str,
    shape: &'a [usize],
    arithmetic: &'static str,
    budget: &'a brume::oracle::budget::Budget,
    map_max: Option<f64>,
}

fn fog(a: &Args) -> anyhow::Result<(Vec<usize>, Vec<f64>, Vec<EmulatedRun>)> {
    use brume::fog::{
        camera_rays, optical_depth, Integrator, IntegratorOptions, PatchSource, Scene,
    };
    let scene = Scene::load(&a.scene)?;
    let rays = camera_rays(&scene);
    let opts = IntegratorOptions::default();
    let thesis = Integrator::parse("thesis", &opts)?;
    let reference = optical_depth(&scene, &rays, &thesis)?;
    let Integrator::Thesis(lo, PatchSource::Build(n)) = thesis.clone() else {
        anyhow::bail!(
            "the thesis integrator's default options changed; expected an in-memory table"
        )
    };
    let bs = brume::bspline::BSpline::new(scene.fog.order)?;
    let table = brume::patch::PatchTable::build(&bs, n)?;
    let tmp = tempfile::tempdir()?;
    let mut runs = Vec::new();
    for (name, table_dt, coef_dt) in [
        ("f16 patch table", Some(Dtype::F16), None),
        ("f16 coefficients", None, Some(Dtype::F16)),
        (
            "f16 patch table + f16 coefficients",
            Some(Dtype::F16),
            Some(Dtype::F16),
        ),
    ] {
        let mut sc = scene.clone();
        if let Some(dt) = coef_dt {
            for layer in sc.fog.layers.iter_mut() {
                for c in layer.coefs.iter_mut() {
                    *c = dt.round(*c);
                }
            }
        }
        let integ = match table_dt {
            Some(dt) => {
                let p = tmp.path().join(format!("table_{}.exr", runs.len()));
                table.rounded(dt).write_exr(&p)?;
                Integrator::Thesis(lo.clone(), PatchSource::File(p))
            }
            None => thesis.clone(),
        };
        let values =
            optical_depth(&sc, &rays, &integ).with_context(|| format!("emulated run `{name}`"))?;
        runs.push(EmulatedRun {
            name: name.into(),
            values,
        });
    }
    Ok((vec![rays.len()], reference, runs))
}

/// The smoke render budget: the stated render (Algorithm 13) under [`GpuEmulation`]s against
/// the f64 oracle's.
fn smoke_render(a: &Args) -> anyhow::Result<(Vec<usize>, Vec<f64>, Vec<EmulatedRun>)> {
    use brume::smoke::render::{render_emulated, GpuEmulation, SweepArith};
    let scene = brume::smoke::Scene::load(&a.scene)?;
    let flat = |em: GpuEmulation, name: &str| -> anyhow::Result<Vec<f64>> {
        let img = render_emulated(&scene, em).with_context(|| format!("run `{name}`"))?;
        Ok(img.rgb.iter().flatten().copied().collect())
    };
    let cam = scene.camera()?;
    let shape = vec![cam.height as usize, cam.width as usize, 3];
    let reference = flat(GpuEmulation::ORACLE, "f64 oracle")?;
    let em = |storage, sweep, filter8| GpuEmulation {
        storage,
        sweep,
        filter8,
    };
    let mut list = vec![
        ("f32 EV and OPV", em(Dtype::F32, SweepArith::F64, false)),
        ("f16 EV and OPV", em(Dtype::F16, SweepArith::F64, false)),
        (
            "f32 sweep arithmetic",
            em(Dtype::F64, SweepArith::F32, false),
        ),
        ("f32 + FMA sweep", em(Dtype::F64, SweepArith::F32Fma, false)),
    ];
    if scene.sampler == brume::smoke::Sampler::Trilinear {
        list.push((
            "8-bit filter weights",
            em(Dtype::F64, SweepArith::F64, true),
        ));
        list.push((
            "f16 + f32 FMA sweep + 8-bit weights",
            em(Dtype::F16, SweepArith::F32Fma, true),
        ));
    } else {
        list.push((
            "f16 + f32 FMA sweep",
            em(Dtype::F16, SweepArith::F32Fma, false),
        ));
    }
    let mut runs = Vec::new();
    for (name, e) in list {
        runs.push(EmulatedRun {
            name: name.into(),
            values: flat(e, name)?,
        });
    }
    Ok((shape, reference, runs))
}

fn smoke(a: &Args) -> anyhow::Result<(Vec<usize>, Vec<f64>, Vec<EmulatedRun>)> {
    if a.quantity == "render" {
        return smoke_render(a);
    }
    use brume::real::Gpu32;
    use brume::smoke::{occlusion_volume_in, Method, Scene};
    let scene = Scene::load(&a.scene)?;
    scene.light(a.light)?;
    let dims = scene.volume.occlusion_resolution;
    let points = scene.volume.grid(dims, 0.0).cell_centers();
    let reference = super::sweep::stored_optical_depths(
        &scene,
        &points,
        a.light,
        Method::FlagAware,
        Dtype::F64,
    )?;
    let mut runs = Vec::new();
    for (name, dt) in [
        ("f32 EV and OPV", Dtype::F32),
        ("f16 EV and OPV", Dtype::F16),
    ] {
        let values =
            super::sweep::stored_optical_depths(&scene, &points, a.light, Method::FlagAware, dt)?;
        runs.push(EmulatedRun {
            name: name.into(),
            values,
        });
    }
    // emulated GPU arithmetic in the sweep (and, for the last, f16 storage as well)
    let read = |opv: brume::grid::Grid3<f64>| -> anyhow::Result<Vec<f64>> {
        points
            .iter()
            .enumerate()
            .map(|(i, &p)| {
                brume::smoke::propagate::read_cell(&opv, p)
                    .with_context(|| format!("OPV cell centre {i} = {p} outside the box"))
            })
            .collect()
    };
    let f = Method::FlagAware;
    for (name, opv) in [
        (
            "f32 arithmetic",
            occlusion_volume_in::<Gpu32<false, false>>(&scene, a.light, f, Dtype::F64),
        ),
        (
            "f32 + FMA",
            occlusion_volume_in::<Gpu32<true, false>>(&scene, a.light, f, Dtype::F64),
        ),
        (
            "f32 + FMA + f16 EV and OPV",
            occlusion_volume_in::<Gpu32<true, false>>(&scene, a.light, f, Dtype::F16),
        ),
    ] {
        let values = read(opv.with_context(|| format!("emulated run `{name}`"))?)?;
        runs.push(EmulatedRun {
            name: name.into(),
            values,
        });
    }
    Ok((dims.to_vec(), reference, runs))
}

pub fn run(a: Args, g: Global) -> anyhow::Result<u8> {
    if !(a.safety >= 1.0 && a.safety.is_finite()) {
        anyhow::bail!("--safety must be a finite number ≥ 1, got {}", a.safety);
    }
    let kind = super::sweep::scene_kind(&a.scene)?;
    let pb = super::progress::spinner(g, &format!("budget: emulated runs of the {kind} scene"));
    let (shape, reference, runs) = if kind == "fog" { fog(&a)? } else { smoke(&a)? };
    pb.finish_and_clear();
    let b = measure(&reference, &shape, &runs, a.safety);
    std::fs::create_dir_all(&a.out).with_context(|| a.out.display().to_string())?;
    write_npy(&a.out.join("budget.npy"), &shape, &b.map, Dtype::F64)?;
    let map_max = b
        .map
        .iter()
        .cloned()
        .fold(None, |m: Option<f64>, v| Some(m.map_or(v, |m| m.max(v))));
    let (quantity, arithmetic) = if kind == "fog" {
        (
            "optical depth of each camera ray (row-major pixels), thesis integrator",
            "f64 (f32/FMA/fast-exp emulation not yet threaded through the traversal)",
        )
    } else if a.quantity == "render" {
        (
            "linear radiance R, G, B of the stated render (Algorithm 13) at each pixel centre \
             ([height, width, 3]), all lights, EV point-sampled",
            "the march in f64; runs: EV and OPV stored in f32 or f16, the occlusion sweep in \
             emulated f32 with/without FMA (brume::real::Gpu32), 8-bit fixed-point trilinear \
             filter weights (only for a trilinear scene: NVIDIA's 9-bit fixed point with 8 \
             fractional bits), and the three combined",
        )
    } else {
        (
            "optical depth to the light at each OPV cell ([nx, ny, nz]), flag-aware as-stated OPV",
            "runs `f32 arithmetic`, `f32 + FMA` and `f32 + FMA + f16 EV and OPV`: the sweep in \
             emulated f32 (brume::real::Gpu32, IEEE round to nearest, FMA fused with one \
             rounding, IEEE division); the storage runs: f64 arithmetic",
        )
    };
    write_json(
        &a.out.join("budget.json"),
        &Summary {
            schema_version: 1,
            scene: &a.scene,
            kind,
            quantity,
            shape: &shape,
            arithmetic,
            budget: &b,
            map_max,
        },
    )?;
    if !g.quiet {
        println!(
            "budget for {} ({kind}): {quantity}; safety ×{}",
            a.scene.display(),
            a.safety
        );
        println!(
            "{:<38} {:>12} {:>12} {:>12} {:>10}",
            "emulated run", "max |Δ|", "rms", "rel_l2", "max ulps"
        );
        for (name, m) in &b.runs {
            let f = |v: Option<f64>| v.map_or("—".into(), |x| format!("{x:.3e}"));
            println!(
                "{name:<38} {:>12} {:>12} {:>12} {:>10}",
                f(m.max_abs),
                f(m.rms),
                f(m.rel_l2),
                m.max_ulps_f32
            );
        }
        println!(
            "tolerance map: {} (max {:.3e}); use `brume diff GPU.npy REF.npy --budget` with it",
            a.out.join("budget.npy").display(),
            map_max.unwrap_or(0.0)
        );
    }
    Ok(0)
}
