//! `brume budget SCENE`: the error a faithful GPU implementation of the as-stated method should
//! expect, measured by emulation against the f64 run of the same method, as a per-element
//! tolerance map for `brume diff --budget`.
//!
//! What is emulated (and what is not yet):
//! - fog scenes ([`brume::oracle::budget::thesis_fog_runs`], the library's list): the `thesis`
//!   integrator (Algorithm 9, n = 8 patch table, eq. 8.11 fixed form) over the camera's rays, with (a) the patch table and/or the coefficient layers stored as
//!   16-bit floats (round to nearest even; the table is held in f32 otherwise), the traversal
//!   in f64; (b) the traversal's arithmetic in emulated GPU f32
//!   ([`brume::fog::Layered::walk_in`] with [`brume::real::Gpu32`]): IEEE f32, with and
//!   without fused multiply-add, with and without the vendor-bound fast `exp`/`rcp`/division,
//!   and f32 + FMA (± fast functions) combined with the thesis' f16 table and coefficients.
//!   What stays f64 in the f32 runs is listed at `walk_in`: the DDA's choice of cells (its
//!   crossing times are recomputed in f32) and the table's texel snapping on the f32
//!   coordinates.
//! - smoke scenes: the flag-aware as-stated occlusion propagation volume of one light at every
//!   OPV cell ([`brume::smoke::occlusion_volume_in`]), with the extinction volume and/or the
//!   OPV stored as 16-bit or 32-bit floats, the sweep run in emulated f32 arithmetic
//!   ([`brume::real::Gpu32`]) with and without fused multiply-add, with FMA and fast division,
//!   and f32 + FMA arithmetic combined with f16 EV and OPV storage (the thesis' texture
//!   format). Fast `exp`/`rcp` do not enter the OPV runs (the sweep divides but takes no
//!   exponential).
//! - smoke scenes with `--quantity render`: the stated render's radiance at every pixel
//!   ([`brume::smoke::render::render_emulated`]) with f32/f16 EV and OPV storage, the sweep in
//!   emulated f32 with/without FMA, 8-bit fixed-point trilinear filter weights (trilinear
//!   scenes), and those combined (march in f64); the march itself
//!   ([`brume::smoke::render::Prepared::stated_radiance_in`]) in emulated f32 with and without
//!   FMA, with and without the vendor-bound fast `exp`/`rcp`/division (sample positions, the
//!   EV/OPV fetches' coordinates and lerps, the density accumulation, the exponentials,
//!   1/|X − S|², the light, surface and ambient terms, the sum over lights); and the thesis'
//!   configuration — f16 EV and OPV, 8-bit weights (trilinear scenes), sweep and march in f32
//!   + FMA, with and without the fast functions. What stays f64 in the f32 marches is listed
//!   at `stated_radiance_in`: which samples are marched (box clip, empty-space skipping of
//!   samples that read +0), the G-buffer (first hit, normal) and the Phong factor (rounded to
//!   f32).
//! The fog's table lookup is a nearest-texel fetch, which has no filter weights. The JSON's
//! `arithmetic` says which runs the budget covers.

use super::Global;
use anyhow::Context;
use brume::io::{write_json, write_npy, Dtype};
use brume::oracle::budget::{measure, EmulatedRun};
use indicatif::ProgressBar;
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

fn fog(a: &Args, pb: &ProgressBar) -> anyhow::Result<(Vec<usize>, Vec<f64>, Vec<EmulatedRun>)> {
    let scene = brume::fog::Scene::load(&a.scene)?;
    let rays = brume::fog::camera_rays(&scene);
    pb.set_length(1 + brume::oracle::budget::THESIS_FOG_RUNS.len() as u64);
    let (reference, runs) =
        brume::oracle::budget::thesis_fog_runs(&scene, &rays, &mut || pb.inc(1))
            .context("emulated runs of the thesis integrator")?;
    Ok((vec![rays.len()], reference, runs))
}

/// The smoke render budget: the stated render (Algorithm 13) under [`GpuEmulation`]s against
/// the f64 oracle's.
fn smoke_render(
    a: &Args,
    pb: &ProgressBar,
) -> anyhow::Result<(Vec<usize>, Vec<f64>, Vec<EmulatedRun>)> {
    use brume::smoke::render::{render_emulated, GpuEmulation, MarchArith, SweepArith};
    let scene = brume::smoke::Scene::load(&a.scene)?;
    let flat = |em: GpuEmulation, name: &str| -> anyhow::Result<Vec<f64>> {
        let img = render_emulated(&scene, em).with_context(|| format!("run `{name}`"))?;
        Ok(img.rgb.iter().flatten().copied().collect())
    };
    let cam = scene.camera()?;
    let shape = vec![cam.height as usize, cam.width as usize, 3];
    let reference = flat(GpuEmulation::ORACLE, "f64 oracle")?;
    pb.inc(1);
    let em = |storage, sweep, filter8, march| GpuEmulation {
        storage,
        sweep,
        filter8,
        march,
    };
    use MarchArith as M;
    let tri = scene.sampler == brume::smoke::Sampler::Trilinear;
    let mut list = vec![
        (
            "f32 EV and OPV",
            em(Dtype::F32, SweepArith::F64, false, M::F64),
        ),
        (
            "f16 EV and OPV",
            em(Dtype::F16, SweepArith::F64, false, M::F64),
        ),
        (
            "f32 sweep arithmetic",
            em(Dtype::F64, SweepArith::F32, false, M::F64),
        ),
        (
            "f32 + FMA sweep",
            em(Dtype::F64, SweepArith::F32Fma, false, M::F64),
        ),
    ];
    if tri {
        list.push((
            "8-bit filter weights",
            em(Dtype::F64, SweepArith::F64, true, M::F64),
        ));
        list.push((
            "f16 + f32 FMA sweep + 8-bit weights",
            em(Dtype::F16, SweepArith::F32Fma, true, M::F64),
        ));
    } else {
        list.push((
            "f16 + f32 FMA sweep",
            em(Dtype::F16, SweepArith::F32Fma, false, M::F64),
        ));
    }
    // the march itself in emulated GPU arithmetic (Prepared::stated_radiance_in)
    list.extend([
        ("f32 march", em(Dtype::F64, SweepArith::F64, false, M::F32)),
        (
            "f32 + FMA march",
            em(Dtype::F64, SweepArith::F64, false, M::F32Fma),
        ),
        (
            "f32 + fast exp/rcp march",
            em(Dtype::F64, SweepArith::F64, false, M::F32Approx),
        ),
        (
            "f32 + FMA + fast exp/rcp march",
            em(Dtype::F64, SweepArith::F64, false, M::F32FmaApprox),
        ),
    ]);
    // the thesis' configuration: f16 textures, 8-bit weights (trilinear scenes), everything
    // computed in f32 with FMA, with and without the fast functions
    let thesis = if tri {
        "f16 + 8-bit weights + f32 FMA sweep and march"
    } else {
        "f16 + f32 FMA sweep and march"
    };
    list.push((thesis, em(Dtype::F16, SweepArith::F32Fma, tri, M::F32Fma)));
    let thesis_fast = if tri {
        "f16 + 8-bit weights + f32 FMA sweep + FMA fast march"
    } else {
        "f16 + f32 FMA sweep + FMA fast march"
    };
    list.push((
        thesis_fast,
        em(Dtype::F16, SweepArith::F32Fma, tri, M::F32FmaApprox),
    ));
    pb.set_length(pb.position() + list.len() as u64);
    let mut runs = Vec::new();
    for (name, e) in list {
        runs.push(EmulatedRun {
            name: name.into(),
            values: flat(e, name)?,
        });
        pb.inc(1);
    }
    Ok((shape, reference, runs))
}

fn smoke(a: &Args, pb: &ProgressBar) -> anyhow::Result<(Vec<usize>, Vec<f64>, Vec<EmulatedRun>)> {
    if a.quantity == "render" {
        return smoke_render(a, pb);
    }
    use brume::real::Gpu32;
    use brume::smoke::{occlusion_volume_in, Method, Scene};
    let scene = Scene::load(&a.scene)?;
    scene.light(a.light)?;
    let dims = scene.volume.occlusion_resolution;
    let points = scene.volume.grid(dims, 0.0).cell_centers();
    pb.set_length(3);
    let reference = super::sweep::stored_optical_depths(
        &scene,
        &points,
        a.light,
        Method::FlagAware,
        Dtype::F64,
    )?;
    pb.inc(1);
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
        pb.inc(1);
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
    type OpvFn = fn(&Scene, usize, Method, Dtype) -> brume::Result<brume::grid::Grid3<f64>>;
    let arithmetic: [(&str, OpvFn, Dtype); 4] = [
        (
            "f32 arithmetic",
            occlusion_volume_in::<Gpu32<false, false>>,
            Dtype::F64,
        ),
        (
            "f32 + FMA",
            occlusion_volume_in::<Gpu32<true, false>>,
            Dtype::F64,
        ),
        (
            "f32 + FMA + fast division",
            occlusion_volume_in::<Gpu32<true, true>>,
            Dtype::F64,
        ),
        (
            "f32 + FMA + f16 EV and OPV",
            occlusion_volume_in::<Gpu32<true, false>>,
            Dtype::F16,
        ),
    ];
    pb.set_length(pb.position() + arithmetic.len() as u64);
    for (name, opv, dt) in arithmetic {
        let opv = opv(&scene, a.light, f, dt);
        let values = read(opv.with_context(|| format!("emulated run `{name}`"))?)?;
        runs.push(EmulatedRun {
            name: name.into(),
            values,
        });
        pb.inc(1);
    }
    Ok((dims.to_vec(), reference, runs))
}

pub fn run(a: Args, g: Global) -> anyhow::Result<u8> {
    if !(a.safety >= 1.0 && a.safety.is_finite()) {
        anyhow::bail!("--safety must be a finite number ≥ 1, got {}", a.safety);
    }
    let kind = super::sweep::scene_kind(&a.scene)?;
    let pb = super::progress::bar(g, 1, &format!("budget: emulated runs of the {kind} scene"));
    let (shape, reference, runs) = if kind == "fog" {
        fog(&a, &pb)?
    } else {
        smoke(&a, &pb)?
    };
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
            "runs `f32 …`: the traversal (Algorithm 9) in emulated f32 (brume::real::Gpu32, IEEE \
             round to nearest, FMA fused with one rounding, fast exp/rcp/division within the \
             vendors' documented ulp bounds), the DDA's cell choice and the texel snapping in \
             f64; the storage-only runs: f64 arithmetic",
        )
    } else if a.quantity == "render" {
        (
            "linear radiance R, G, B of the stated render (Algorithm 13) at each pixel centre \
             ([height, width, 3]), all lights, EV point-sampled",
            "runs `… march`: the march (sample positions, fetches, density accumulation, exp, \
             1/r², light/surface/ambient terms) in emulated f32 (brume::real::Gpu32, IEEE round \
             to nearest, FMA fused with one rounding, fast exp/rcp/division within the vendors' \
             documented ulp bounds), the choice of samples, the G-buffer and Phong in f64; the \
             other runs march in f64: EV and OPV stored in f32 or f16, the occlusion sweep in \
             emulated f32 with/without FMA, 8-bit fixed-point trilinear filter weights (only \
             for a trilinear scene: NVIDIA's 9-bit fixed point with 8 fractional bits), and \
             those combined; the runs `f16 + … sweep and march` / `… fast march` are the \
             thesis' configuration (f16 textures, 8-bit weights, everything in f32 + FMA)",
        )
    } else {
        (
            "optical depth to the light at each OPV cell ([nx, ny, nz]), flag-aware as-stated OPV",
            "runs `f32 arithmetic`, `f32 + FMA`, `f32 + FMA + fast division` and `f32 + FMA + f16 EV and OPV`: the sweep in \
             emulated f32 (brume::real::Gpu32, IEEE round to nearest, FMA fused with one \
             rounding, IEEE or fast division); the storage runs: f64 arithmetic",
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
        let w = b
            .runs
            .iter()
            .map(|r| r.0.chars().count())
            .fold(12, usize::max);
        println!(
            "{:<w$} {:>12} {:>12} {:>12} {:>10}",
            "emulated run", "max |Δ|", "rms", "rel_l2", "max ulps"
        );
        for (name, m) in &b.runs {
            let f = |v: Option<f64>| v.map_or("—".into(), |x| format!("{x:.3e}"));
            println!(
                "{name:<w$} {:>12} {:>12} {:>12} {:>10}",
                f(m.max_abs),
                f(m.rms),
                f(m.rel_l2),
                m.max_ulps_f32
            );
        }
        println!(
            "relative floor {:.3e} (the largest rel_l2 above)",
            b.rel_floor
        );
        println!(
            "tolerance map: {} (max {:.3e}); use `brume diff GPU.npy REF.npy --budget` with it",
            a.out.join("budget.npy").display(),
            map_max.unwrap_or(0.0)
        );
    }
    Ok(0)
}
