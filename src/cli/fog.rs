//! `brume fog`: per-ray optical depths, camera rays, rendering and step-by-step traces of the
//! fog integrators (thesis ch. 8, 9, 11).

use super::fog_options::IntegratorArgs;
use super::global::Global;
use super::shard::ShardArg;
use anyhow::Context;
use brume::fog::{self, Integrator, Ray, Scene};
use brume::io::provenance::Provenance;
use brume::io::{read_npy, write_npy, Dtype};
use std::path::{Path, PathBuf};

#[derive(clap::Subcommand, Debug)]
pub enum Command {
    /// Optical depths ∫ρ ds (world units) of given rays: R is K×7 (origin xyz, direction xyz of
    /// any non-zero length, t_max possibly inf); T holds the K values. The exact integrators
    /// integrate the whole segment (no slab, distance or threshold culling).
    OpticalDepth {
        scene: PathBuf,
        #[arg(long)]
        rays: PathBuf,
        #[command(flatten)]
        integrator: IntegratorArgs,
        #[arg(long)]
        out: PathBuf,
        #[command(flatten)]
        shard: ShardArg,
    },
    /// Writes the camera's rays (one per pixel centre, row-major from the top-left, t_max at the
    /// first surface or the G-buffer depth, inf if none) as a K×7 .npy.
    Rays {
        scene: PathBuf,
        #[arg(long)]
        out: PathBuf,
        #[command(flatten)]
        shard: ShardArg,
    },
    /// Renders the scene (EXR: linear R, G, B, optical_depth, transmittance; plus a PNG preview
    /// beside it). With --rays, renders those rays instead as a K×1 image. An --out ending in
    /// .npy writes one [H, W, 5] array instead (channels R, G, B, optical_depth, transmittance;
    /// row 0 the top; --dtype) with its layout in a JSON sidecar beside it (OUT.json).
    Render {
        scene: PathBuf,
        #[arg(long)]
        rays: Option<PathBuf>,
        #[command(flatten)]
        integrator: IntegratorArgs,
        #[arg(long)]
        out: PathBuf,
        /// Element type of a .npy output: f32 or f64 (f16 also accepted).
        #[arg(long, default_value = "f32")]
        dtype: String,
        /// PNG preview path (default: OUT with the extension .png).
        #[arg(long)]
        png: Option<PathBuf>,
        /// Light the fog by the scene's [sun] (chapter 11): stated | fixed | exact. exact
        /// integrates the fogmap's spline; stated and fixed the stored layers (fog.levels) with
        /// --d-ref/--mu culling, in one traversal merged across levels. --integrator is ignored.
        #[arg(long)]
        sun: Option<String>,
        /// --sun exact: Gauss–Legendre nodes per polynomial piece of the view ray.
        #[arg(long, default_value_t = 8)]
        sun_nodes: usize,
        /// Rows of the camera image; with --rays, ranges of the rays.
        #[command(flatten)]
        shard: ShardArg,
    },
    /// One pixel's ray step by step, for every integrator, each line with its entry and exit
    /// parameters, its integral and the running sum (the last one is the optical depth):
    /// exact-patch / thesis: Algorithm 9, every visited cell per level with each overlapping
    /// function's coefficient and patch integral; exact / exact-layers: every polynomial cell
    /// of the spline / of each layer with its exact integral; fixed-step: every sample with ρ;
    /// sparse: every coefficient whose support the ray crosses; non-regular: every larger cell.
    Trace {
        scene: PathBuf,
        /// Pixel column and row, `X,Y` (row 0 at the top).
        #[arg(long, value_parser = parse_pixel)]
        pixel: (u32, u32),
        #[command(flatten)]
        integrator: IntegratorArgs,
        /// Also write the trace as JSON.
        #[arg(long)]
        json: Option<PathBuf>,
    },
}

fn parse_pixel(s: &str) -> Result<(u32, u32), String> {
    let (a, b) = s
        .split_once(',')
        .ok_or_else(|| format!("expected X,Y, got `{s}`"))?;
    let p = |v: &str| {
        v.trim()
            .parse::<u32>()
            .map_err(|e| format!("`{v}` in `{s}`: {e}"))
    };
    Ok((p(a)?, p(b)?))
}

fn load(scene: &Path) -> anyhow::Result<Scene> {
    Scene::load(scene).with_context(|| format!("loading scene {}", scene.display()))
}

fn read_rays(path: &Path) -> anyhow::Result<Vec<Ray>> {
    let a = read_npy(path)?;
    Ray::from_rows(&a.shape, &a.data)
        .with_context(|| format!("reading rays from {}", path.display()))
}

pub fn run(c: Command, g: Global) -> anyhow::Result<u8> {
    match c {
        Command::OpticalDepth {
            scene,
            rays,
            integrator,
            out,
            shard,
        } => {
            let s = load(&scene)?;
            let rays_path = rays;
            let rays = read_rays(&rays_path)?;
            brume::io::guard::precheck_outputs(&[&out])?;
            let integ = integrator.build()?;
            if let Some(sh) = shard.get()? {
                let r = sh.range(rays.len());
                let pb = super::progress::spinner(g, "optical depths");
                let start = r.start;
                let tau = fog::optical_depth(&s, &rays[r], &integ)
                    .map_err(|e| brume::shard::in_whole(e, 0, start))?;
                pb.finish_and_clear();
                let keys = super::shard::input_keys(&[("scene", &scene), ("rays", &rays_path)])?;
                let keys = integrator.keys(keys);
                let meta = brume::shard::PartMeta::new(
                    "fog optical-depth",
                    sh,
                    "rays",
                    rays.len(),
                    &out,
                    &[],
                    keys,
                );
                return super::shard::write(g, &meta, &tau, &[&scene, &rays_path]);
            }
            let pb = super::progress::spinner(g, "optical depths");
            let tau = fog::optical_depth(&s, &rays, &integ)?;
            pb.finish_and_clear();
            write_npy(&out, &[tau.len()], &tau, Dtype::F64)?;
        }
        Command::Rays { scene, out, shard } => {
            let s = load(&scene)?;
            let rays = fog::camera_rays(&s)?;
            if let Some(sh) = shard.get()? {
                let rows = Ray::to_rows(&rays[sh.range(rays.len())]);
                let keys = super::shard::input_keys(&[("scene", &scene)])?;
                let meta = brume::shard::PartMeta::new(
                    "fog rays",
                    sh,
                    "rays",
                    rays.len(),
                    &out,
                    &[7],
                    keys,
                );
                return super::shard::write(g, &meta, &rows, &[&scene]);
            }
            write_npy(&out, &[rays.len(), 7], &Ray::to_rows(&rays), Dtype::F64)?;
        }
        Command::Render {
            scene,
            rays,
            integrator,
            out,
            dtype,
            png,
            sun,
            sun_nodes,
            shard,
        } => {
            let dtype_name = dtype;
            let dtype = Dtype::parse(&dtype_name).context("--dtype")?;
            let mut inputs = vec![scene.clone()];
            inputs.extend(rays.clone());
            let s = load(&scene)?;
            let png_given = png.clone();
            let png = png.unwrap_or_else(|| out.with_extension("png"));
            brume::io::guard::precheck_outputs(&[&out, &png])?;
            let integ = integrator.build()?;
            if let Some(sh) = shard.get()? {
                return render_shard(
                    g,
                    sh,
                    &s,
                    &scene,
                    rays.as_deref(),
                    &integrator,
                    &integ,
                    sun.as_deref(),
                    sun_nodes,
                    &out,
                    &dtype_name,
                    png_given.as_deref(),
                );
            }
            let rows = u64::from(s.camera.as_ref().map_or(0, |c| c.height));
            let img = match (rays, sun) {
                (Some(_), Some(_)) => anyhow::bail!("--sun renders the camera view: drop --rays"),
                (None, Some(form)) => {
                    let form = fog::sun::SunForm::parse(&form)?;
                    let culling = integrator.options().layered()?.culling;
                    let r = fog::sun::SunRenderer::new(&s, form, sun_nodes)?.with_culling(culling);
                    let pb = super::progress::bar(g, rows, "rendering rows (sun)");
                    let img = fog::render::render_sun(&s, &r, Some(&|| pb.inc(1)))?;
                    pb.finish_and_clear();
                    img
                }
                (Some(r), None) => {
                    let rays = read_rays(&r)?;
                    let pb = super::progress::spinner(g, "rendering rays");
                    let img = fog::render_given_rays(&s, &rays, &integ)?;
                    pb.finish_and_clear();
                    img
                }
                (None, None) => {
                    let pb = super::progress::bar(g, rows, "rendering rows");
                    let img = fog::render_scene(&s, &integ, Some(&|| pb.inc(1)))?;
                    pb.finish_and_clear();
                    img
                }
            };
            img.write_as(&out, Some(&png), dtype, &Provenance::new(&inputs))?;
        }
        Command::Trace {
            scene,
            pixel,
            integrator,
            json,
        } => {
            let s = load(&scene)?;
            let (x, y) = pixel;
            let cam = s.camera()?;
            if x >= cam.width || y >= cam.height {
                anyhow::bail!(
                    "--pixel {x},{y}: outside the {}x{} image",
                    cam.width,
                    cam.height
                );
            }
            let name = integrator.integrator.clone();
            let integ = integrator.build()?.build(&s)?;
            let (ray, _) = s.pixel(x, y)?;
            let steps = integ.trace(&ray);
            println!(
                "pixel ({x}, {y}), integrator {name}: origin {:?} direction {:?} t_max {}",
                ray.origin.to_array(),
                ray.dir.to_array(),
                ray.t_max
            );
            println!(
                "{:<22} level  cell(x,z)      t_enter       t_exit        {:<14}  integral        running sum",
                "layer",
                match name.as_str() {
                    "fixed-step" => "density",
                    "sparse" => "coefficient",
                    _ => "",
                }
            );
            for c in &steps {
                let extra = c
                    .density
                    .or(c.coefficient)
                    .map_or(String::new(), |v| format!("{v:+.6e}"));
                println!(
                    "{:<22} {:>5}  {:>5},{:<5}  {:<12.6} {:<12.6}  {:<14}  {:<+14.8e}  {:.10e}",
                    c.what,
                    c.level,
                    c.cell[0],
                    c.cell[1],
                    c.t_enter,
                    c.t_exit,
                    extra,
                    c.integral,
                    c.running_sum
                );
                for t in &c.terms {
                    if t.coefficient != 0.0 {
                        println!(
                            "         {:<20} C[{},{}] = {:<+12.6e} patch ({},{}) ∫ = {:.8e}",
                            t.layer,
                            t.index[0],
                            t.index[1],
                            t.coefficient,
                            t.patch[0],
                            t.patch[1],
                            t.patch_integral
                        );
                    }
                }
            }
            let total = steps.last().map_or(0.0, |c| c.running_sum);
            println!(
                "optical depth {total:.12e}, transmittance {:.12e}",
                libm::exp(-total)
            );
            if let Some(j) = json {
                brume::io::write_json(&j, &steps)?;
            }
        }
    }
    Ok(0)
}

/// `fog render --shard`: the shard's rows of the camera image (or its range of the given rays)
/// written as a part.
#[allow(clippy::too_many_arguments)]
fn render_shard(
    g: Global,
    sh: brume::shard::Shard,
    s: &Scene,
    scene: &Path,
    rays: Option<&Path>,
    integrator: &IntegratorArgs,
    integ: &Integrator,
    sun: Option<&str>,
    sun_nodes: usize,
    out: &Path,
    dtype: &str,
    png: Option<&Path>,
) -> anyhow::Result<u8> {
    // an error names its pixel or ray as the single run does: [row, column] of the whole image
    let (img, total, by_rows, start) = match (rays, sun) {
        (Some(_), Some(_)) => anyhow::bail!("--sun renders the camera view: drop --rays"),
        (None, Some(form)) => {
            let total = s.camera()?.height as usize;
            let r = sh.range(total);
            let form = fog::sun::SunForm::parse(form)?;
            let culling = integrator.options().layered()?.culling;
            let sr = fog::sun::SunRenderer::new(s, form, sun_nodes)?.with_culling(culling);
            let pb = super::progress::bar(g, r.len() as u64, "rendering rows (sun)");
            let start = r.start;
            let img = fog::render::render_sun_rows(s, &sr, Some(r), Some(&|| pb.inc(1)))?;
            pb.finish_and_clear();
            (img, total, true, start)
        }
        (Some(path), None) => {
            let all = read_rays(path)?;
            let r = sh.range(all.len());
            let start = r.start;
            let pb = super::progress::spinner(g, "rendering rays");
            let img = if all.is_empty() {
                // the single run's refusal of an empty ray set
                fog::render_given_rays(s, &all, integ)?
            } else {
                let built = integ.build(s)?;
                fog::render::render_rays(s, &all[r], built.as_ref())
            };
            pb.finish_and_clear();
            (img, all.len(), false, start)
        }
        (None, None) => {
            let total = s.camera()?.height as usize;
            let r = sh.range(total);
            let pb = super::progress::bar(g, r.len() as u64, "rendering rows");
            let start = r.start;
            let img = fog::render_scene_rows(s, integ, Some(r), Some(&|| pb.inc(1)))
                .map_err(|e| brume::shard::in_whole(e, 0, start))?;
            pb.finish_and_clear();
            (img, total, true, start)
        }
    };
    img.check_finite()
        .map_err(|e| brume::shard::in_whole(e, if by_rows { 0 } else { 1 }, start))?;
    let mut named = vec![("scene", scene)];
    named.extend(rays.map(|r| ("rays", r)));
    let keys = super::shard::input_keys(&named)?;
    let keys = integrator
        .keys(keys)
        .with_debug("option.sun", &sun)
        .with("option.sun_nodes", sun_nodes)
        .with("output.dtype", dtype)
        .with(
            "output.png",
            png.map_or("(default)".into(), |p| p.display().to_string()),
        );
    let keys = brume::shard::image_keys(keys, &img, by_rows);
    let meta = brume::shard::PartMeta::new(
        "fog render",
        sh,
        if by_rows { "rows" } else { "rays" },
        total,
        out,
        &brume::shard::image_item_shape(&img, by_rows),
        keys,
    );
    let mut inputs = vec![scene];
    inputs.extend(rays);
    super::shard::write(g, &meta, &img.to_hwc(), &inputs)
}
