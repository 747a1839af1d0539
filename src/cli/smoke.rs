//! `brume smoke`: injection, voxelisation, propagation, optical depths, rendering (thesis ch. 12).

use super::global::Global;
use super::shard::ShardArg;
use anyhow::{bail, Context};
use brume::io::{write_npy, Dtype};
use brume::smoke::store::{write_rgba, write_volume};
use brume::smoke::{self, Layout, Propagation, Scene};
use glam::DVec3;
use std::path::{Path, PathBuf};

#[derive(clap::Subcommand, Debug)]
pub enum Command {
    /// Inject the RBFs into the extinction volume (12.3.2, Algorithm 10 with its sweep fixed).
    Inject(InjectArgs),
    /// Voxelise the scene's meshes (12.3.3): density and normals.
    Voxelize(VoxelizeArgs),
    /// Propagate the optical depth from every light through the occlusion volume (12.3.4).
    Propagate(PropagateArgs),
    /// Optical depths from world points to one light, by any method.
    OpticalDepth(OpticalDepthArgs),
    /// Render the scene (12.3.5): linear radiance in an EXR (R, G, B) plus a PNG preview.
    Render(RenderArgs),
    /// List each march step of one pixel's ray: density, optical depths, contribution.
    Trace(TraceArgs),
}

#[derive(clap::Args, Debug)]
pub struct VolumeOut {
    /// Output folder (created if needed).
    #[arg(long)]
    out: PathBuf,
    /// Axis order of .npy volumes read and written: xyz (C-order [ix, iy, iz]) or zyx (a GPU
    /// readback's [iz, iy, ix]).
    #[arg(long, default_value = "xyz")]
    layout: String,
    /// Storage precision of the written volumes: f16, f32 or f64.
    #[arg(long, default_value = "f32")]
    precision: String,
    /// Also write the shader-side packing of the thesis (RGBA f16 textures, [iz, iy, ix, 4]).
    #[arg(long)]
    gpu_layout: bool,
}

#[derive(clap::Args, Debug)]
pub struct InjectArgs {
    scene: PathBuf,
    #[command(flatten)]
    o: VolumeOut,
    /// point (ρ at cell centres) or average (exact cell means); default: the scene's.
    #[arg(long)]
    mode: Option<String>,
    /// Cut-off density tolerance; default: the scene's.
    #[arg(long, allow_hyphen_values = true)]
    tolerance: Option<f64>,
}

#[derive(clap::Args, Debug)]
pub struct VoxelizeArgs {
    scene: PathBuf,
    #[command(flatten)]
    o: VolumeOut,
    /// conservative (exact triangle–box overlap) or slices (the thesis' three slice
    /// rasterisations, averaged).
    #[arg(long, default_value = "conservative")]
    mode: String,
    /// Also run both modes and write compare.npy, the voxel-by-voxel classification (0 neither,
    /// 1 both, 2 conservative only, 3 slices only; a voxel is marked where its extinction is
    /// > 0), printing the count of each class.
    #[arg(long)]
    compare: bool,
}

#[derive(clap::Args, Debug)]
pub struct PropagateArgs {
    scene: PathBuf,
    #[command(flatten)]
    o: VolumeOut,
    /// opv (as stated, flag-aware), opv-literal (Algorithm 12 as written) or corrected.
    #[arg(long, default_value = "opv")]
    method: String,
    /// Run Algorithm 11's ping-pong passes over every cell instead of the single sweep (same
    /// result, bit for bit; O(N⁴)).
    #[arg(long)]
    pingpong: bool,
}

#[derive(clap::Args, Debug)]
pub struct OpticalDepthArgs {
    scene: PathBuf,
    /// K×3 world points (.npy).
    #[arg(long)]
    points: PathBuf,
    /// Light index (0-based).
    #[arg(long)]
    light: usize,
    /// opv | opv-literal | corrected | dda | exact.
    #[arg(long)]
    method: String,
    /// Output .npy of K optical depths (f64).
    #[arg(long)]
    out: PathBuf,
    /// Layout of the scene's extinction volume file, if any.
    #[arg(long, default_value = "xyz")]
    layout: String,
    /// Ranges of the points.
    #[command(flatten)]
    shard: ShardArg,
}

#[derive(clap::Args, Debug)]
pub struct RenderArgs {
    scene: PathBuf,
    /// stated (Algorithm 13 as stated, flag-aware OPV), corrected (the consistent variant with
    /// the corrected OPV) or exact (the single-scattering reference of eq. 12.6).
    #[arg(long, default_value = "stated")]
    method: String,
    /// Output EXR (linear radiance, R, G, B); a PNG preview is written beside it. An --out
    /// ending in .npy writes one [H, W, 3] array instead (R, G, B; row 0 the top; --dtype)
    /// with its layout in a JSON sidecar beside it (OUT.json).
    #[arg(long)]
    out: PathBuf,
    /// Element type of a .npy output: f32 or f64 (f16 also accepted).
    #[arg(long, default_value = "f32")]
    dtype: String,
    /// Samples per pixel (a square number: n×n stratified sub-pixel offsets); default 1 (pixel
    /// centres).
    #[arg(long, default_value_t = 1)]
    spp: u32,
    /// Layout of the scene's extinction volume file, if any.
    #[arg(long, default_value = "xyz")]
    layout: String,
    /// Rows of the image.
    #[command(flatten)]
    shard: ShardArg,
}

#[derive(clap::Args, Debug)]
pub struct TraceArgs {
    scene: PathBuf,
    /// Pixel as X,Y (column, row; row 0 at the top).
    #[arg(long)]
    pixel: String,
    /// stated or corrected.
    #[arg(long, default_value = "stated")]
    method: String,
    /// Layout of the scene's extinction volume file, if any.
    #[arg(long, default_value = "xyz")]
    layout: String,
}

pub fn run(c: Command, g: Global) -> anyhow::Result<u8> {
    match c {
        Command::Inject(a) => inject(a, g),
        Command::Voxelize(a) => voxelize(a, g),
        Command::Propagate(a) => propagate(a, g),
        Command::OpticalDepth(a) => optical_depth(a, g),
        Command::Render(a) => render(a, g),
        Command::Trace(a) => trace(a, g),
    }
}

fn load(p: &Path) -> anyhow::Result<Scene> {
    Ok(Scene::load(p)?)
}

fn inject(a: InjectArgs, g: Global) -> anyhow::Result<u8> {
    let mut scene = load(&a.scene)?;
    let layout = Layout::parse(&a.o.layout)?;
    let dtype = Dtype::parse(&a.o.precision)?;
    if let Some(m) = &a.mode {
        scene.inject_mode = smoke::InjectMode::parse(m)?;
    }
    if let Some(t) = a.tolerance {
        if !(t.is_finite() && t >= 0.0) {
            bail!("--tolerance: expected a finite number ≥ 0, got {t}");
        }
        scene.inject_tolerance = t;
    }
    brume::io::guard::check_output_folder(&a.o.out)?;
    let pb = super::progress::spinner(
        g,
        &format!(
            "injecting {} RBFs{} into {:?} cells",
            scene.rbfs.len(),
            if scene.meshes.is_empty() {
                ""
            } else {
                " and voxelising the meshes"
            },
            scene.volume.extinction_resolution
        ),
    );
    let ev = smoke::extinction_volume(&scene, layout);
    pb.finish_and_clear();
    let ev = ev?;
    let dims = ev.density.dims;
    write_volume(
        &a.o.out,
        "extinction",
        &scene,
        dims,
        &ev.density.data,
        layout,
        dtype,
        "extinction ρ per world unit (medium + voxelised geometry)",
        serde_json::json!({
            "mode": scene.inject_mode,
            "tolerance": scene.inject_tolerance,
            "cutoff_bound": ev.cutoff_bound,
            "rbfs": scene.rbfs.len(),
        }),
    )?;
    if a.o.gpu_layout {
        let n = &ev.normal;
        let nx: Vec<f64> = n.data.iter().map(|v| v[0]).collect();
        let ny: Vec<f64> = n.data.iter().map(|v| v[1]).collect();
        let nz: Vec<f64> = n.data.iter().map(|v| v[2]).collect();
        write_rgba(
            &a.o.out,
            "extinction_rgba",
            &scene,
            dims,
            [Some(&ev.density.data), Some(&nx), Some(&ny), Some(&nz)],
            ["density", "normal x", "normal y", "normal z"],
        )?;
    }
    if !g.quiet {
        eprintln!(
            "extinction volume {dims:?} written to {} (cut-off bound {:e})",
            a.o.out.display(),
            ev.cutoff_bound
        );
    }
    Ok(0)
}

fn voxelize(a: VoxelizeArgs, g: Global) -> anyhow::Result<u8> {
    let scene = load(&a.scene)?;
    let layout = Layout::parse(&a.o.layout)?;
    let dtype = Dtype::parse(&a.o.precision)?;
    let mode = smoke::voxelise::Mode::parse(&a.mode)?;
    brume::io::guard::check_output_folder(&a.o.out)?;
    let meshes = smoke::mesh::load_scene_meshes(&scene)?;
    let dims = scene.volume.extinction_resolution;
    let pb = super::progress::spinner(
        g,
        &format!("voxelising {} meshes into {dims:?} cells", meshes.len()),
    );
    let vox = smoke::voxelise::voxelise_scene(&scene, &meshes, dims, mode);
    pb.finish_and_clear();
    let report: Vec<serde_json::Value> = meshes
        .iter()
        .map(|m| serde_json::to_value(&m.check).unwrap_or_default())
        .collect();
    write_volume(
        &a.o.out,
        "geometry",
        &scene,
        dims,
        &vox.density.data,
        layout,
        dtype,
        "extinction of the voxelised geometry per world unit",
        serde_json::json!({"mode": a.mode, "meshes": report}),
    )?;
    for (c, name) in ["normal_x", "normal_y", "normal_z"].iter().enumerate() {
        let d: Vec<f64> = vox.normal.data.iter().map(|v| v[c]).collect();
        write_volume(
            &a.o.out,
            name,
            &scene,
            dims,
            &d,
            layout,
            dtype,
            "component of the unit mean surface normal in the voxel (0 where empty)",
            serde_json::Value::Null,
        )?;
    }
    if a.o.gpu_layout {
        let n = &vox.normal;
        let nx: Vec<f64> = n.data.iter().map(|v| v[0]).collect();
        let ny: Vec<f64> = n.data.iter().map(|v| v[1]).collect();
        let nz: Vec<f64> = n.data.iter().map(|v| v[2]).collect();
        write_rgba(
            &a.o.out,
            "geometry_rgba",
            &scene,
            dims,
            [Some(&vox.density.data), Some(&nx), Some(&ny), Some(&nz)],
            ["density", "normal x", "normal y", "normal z"],
        )?;
    }
    if a.compare {
        use smoke::voxelise::{compare, voxelise_scene, Comparison, Mode};
        let other = |m: Mode| {
            if m == mode {
                vox.clone()
            } else {
                voxelise_scene(&scene, &meshes, dims, m)
            }
        };
        let pb = super::progress::spinner(g, "voxelising in the other mode to compare");
        let cmp = compare(&other(Mode::Conservative), &other(Mode::Slices));
        pb.finish_and_clear();
        let cmp = cmp?;
        let counts: serde_json::Map<String, serde_json::Value> = Comparison::NAMES
            .iter()
            .zip(cmp.counts)
            .map(|(n, c)| (n.to_string(), c.into()))
            .collect();
        let data: Vec<f64> = cmp.class.data.iter().map(|&c| c as f64).collect();
        write_volume(
            &a.o.out,
            "compare",
            &scene,
            dims,
            &data,
            layout,
            dtype,
            "voxel class: 0 neither, 1 both, 2 conservative only, 3 slices only (marked: extinction > 0)",
            serde_json::json!({"counts": counts}),
        )?;
        println!(
            "voxels {dims:?}: neither {}, both {}, conservative only {}, slices only {}",
            cmp.counts[0], cmp.counts[1], cmp.counts[2], cmp.counts[3]
        );
    }
    for m in &meshes {
        if !m.check.well_formed() && !g.quiet {
            eprintln!("warning: {}: {}", m.path.display(), m.check.summary());
        }
    }
    if !g.quiet {
        eprintln!("geometry volume {dims:?} written to {}", a.o.out.display());
    }
    Ok(0)
}

fn parse_method(s: &str) -> anyhow::Result<Propagation> {
    match Propagation::parse(s) {
        Ok(m) => Ok(m),
        Err(_) => bail!("--method: expected opv, opv-literal or corrected, got {s}"),
    }
}

fn propagate(a: PropagateArgs, g: Global) -> anyhow::Result<u8> {
    let scene = load(&a.scene)?;
    let layout = Layout::parse(&a.o.layout)?;
    let dtype = Dtype::parse(&a.o.precision)?;
    let method = parse_method(&a.method)?;
    if scene.lights.is_empty() {
        bail!(
            "{}: the scene has no [[light]]; nothing to propagate",
            a.scene.display()
        );
    }
    brume::io::guard::check_output_folder(&a.o.out)?;
    let pb = super::progress::spinner(
        g,
        &format!(
            "injecting {} RBFs into {:?} cells",
            scene.rbfs.len(),
            scene.volume.extinction_resolution
        ),
    );
    let ev = smoke::extinction_volume(&scene, layout);
    pb.finish_and_clear();
    let ev = ev?;
    let lights = smoke::SceneLights::new(&scene, &ev)?;
    let propagator = smoke::Propagator::new(method).schedule(smoke::Schedule::pingpong(a.pingpong));
    let dims = scene.volume.occlusion_resolution;
    // the wavefront pass reports each light; ping-pong each pass, at most nx + ny + nz − 2 a light
    let steps = if a.pingpong {
        (dims.iter().sum::<usize>() as u64).saturating_sub(2)
    } else {
        1
    };
    let pb = super::progress::bar(
        g,
        scene.lights.len() as u64 * steps,
        &format!(
            "propagating lights through {dims:?} cells ({})",
            if a.pingpong {
                "ping-pong passes, at most"
            } else {
                "sweep"
            }
        ),
    );
    let write = |i: usize, v: &brume::grid::Grid3<f64>| {
        write_volume(
            &a.o.out,
            &format!("occlusion_{i}"),
            &scene,
            dims,
            &v.data,
            layout,
            dtype,
            &format!("optical depth τ(X, S) from light {i} to the cell centre X (world units)"),
            serde_json::json!({"method": a.method, "light": i,
            "position": scene.lights[i].position.to_array(), "pingpong": a.pingpong}),
        )
    };
    if !a.o.gpu_layout {
        // each volume written by the worker that computed it, as soon as it is done, its
        // buffers then reused for the worker's next light; the first failure in light order
        // is the one reported
        let done = propagator.volumes_each(&lights, Some(&|| pb.inc(1)), write);
        pb.finish_and_clear();
        done?;
        if !g.quiet {
            eprintln!(
                "{} occlusion volume(s) {dims:?} written to {}",
                scene.lights.len(),
                a.o.out.display()
            );
        }
        return Ok(0);
    }
    let vols = propagator.volumes(&lights, Some(&|| pb.inc(1)));
    pb.finish_and_clear();
    let vols = vols?;
    // one volume per worker thread (the files are independent); the first failure in light
    // order is the one reported
    use rayon::prelude::*;
    let written: Vec<brume::Result<()>> = vols
        .par_iter()
        .enumerate()
        .map(|(i, v)| write(i, v))
        .collect();
    for w in written {
        w?;
    }
    if a.o.gpu_layout {
        for (t, group) in vols.chunks(4).enumerate() {
            let mut ch: [Option<&[f64]>; 4] = [None; 4];
            let mut names = ["unused"; 4];
            let labels: Vec<String> = (0..group.len())
                .map(|c| format!("τ light {}", 4 * t + c))
                .collect();
            for (c, v) in group.iter().enumerate() {
                ch[c] = Some(&v.data);
                names[c] = &labels[c];
            }
            write_rgba(
                &a.o.out,
                &format!("occlusion_rgba_{t}"),
                &scene,
                dims,
                ch,
                names,
            )?;
        }
    }
    if !g.quiet {
        eprintln!(
            "{} occlusion volume(s) {dims:?} written to {}",
            vols.len(),
            a.o.out.display()
        );
    }
    Ok(0)
}

fn optical_depth(a: OpticalDepthArgs, g: Global) -> anyhow::Result<u8> {
    let scene = load(&a.scene)?;
    let layout = Layout::parse(&a.layout)?;
    let light = *scene.light(a.light)?;
    let pts = brume::io::read_npy(&a.points)?;
    if pts.ndim() != 2 || pts.shape[1] != 3 {
        bail!(
            "{}: expected a K×3 array of world points, got shape {:?}",
            a.points.display(),
            pts.shape
        );
    }
    brume::io::check_finite(&a.points.display().to_string(), &pts.shape, &pts.data)?;
    let points: Vec<DVec3> = pts
        .data
        .chunks(3)
        .map(|c| DVec3::new(c[0], c[1], c[2]))
        .collect();
    let shard = a.shard.get()?;
    let range = shard.map_or(0..points.len(), |s| s.range(points.len()));
    let start = range.start;
    let pb = super::progress::spinner(g, &format!("optical depths ({})", a.method));
    let taus = smoke::OpticalDepthMethod::parse(&a.method)
        .and_then(|m| smoke::optical_depths(&scene, layout, &points[range], a.light, m))
        .map_err(|e| brume::shard::in_whole(e, 0, start))
        .with_context(|| format!("light {} at {}", a.light, light.position))?;
    pb.finish_and_clear();
    if let Some(sh) = shard {
        let keys = super::shard::input_keys(&[("scene", &a.scene), ("points", &a.points)])?
            .with("option.light", a.light)
            .with("option.method", &a.method)
            .with("option.layout", &a.layout);
        let meta = brume::shard::PartMeta::new(
            "smoke optical-depth",
            sh,
            "points",
            points.len(),
            &a.out,
            &[],
            keys,
        );
        return super::shard::write(g, &meta, &taus, &[&a.scene, &a.points]);
    }
    write_npy(&a.out, &[taus.len()], &taus, Dtype::F64)?;
    if !g.quiet {
        eprintln!(
            "{} optical depths written to {}",
            taus.len(),
            a.out.display()
        );
    }
    Ok(0)
}

fn render(a: RenderArgs, g: Global) -> anyhow::Result<u8> {
    let scene = load(&a.scene)?;
    let layout = Layout::parse(&a.layout)?;
    let method = smoke::render::RenderMethod::parse(&a.method)?;
    let n = (a.spp as f64).sqrt().round() as u32;
    if a.spp == 0 || n * n != a.spp || n > 64 {
        bail!(
            "--spp: expected a square number of samples per pixel (1, 4, 9, …, 4096), got {}",
            a.spp
        );
    }
    let pb = super::progress::spinner(g, &format!("preparing volumes ({})", a.method));
    let renderer = method.build(&scene, layout)?;
    pb.finish_and_clear();
    let png = a.out.with_extension("png");
    brume::io::guard::precheck_outputs(&[&a.out, &png])?;
    let shard = a.shard.get()?;
    let height = renderer.setup().camera.height as usize;
    let rows = shard.map_or(0..height, |s| s.range(height));
    let start = rows.start;
    let pb = super::progress::bar(
        g,
        rows.len() as u64,
        &format!("rendering rows ({})", a.method),
    );
    let img =
        smoke::render::pixels::render_rows(renderer.as_ref(), n, Some(rows), Some(&|| pb.inc(1)));
    pb.finish_and_clear();
    if let Some(sh) = shard {
        img.check_finite()
            .map_err(|e| brume::shard::in_whole(e, 0, start))?;
        Dtype::parse(&a.dtype).context("--dtype")?;
        let keys = super::shard::input_keys(&[("scene", &a.scene)])?
            .with("option.method", &a.method)
            .with("option.spp", a.spp)
            .with("option.layout", &a.layout)
            .with("output.dtype", &a.dtype)
            .with("output.png", "(default)");
        let keys = brume::shard::image_keys(keys, &img, true);
        let meta = brume::shard::PartMeta::new(
            "smoke render",
            sh,
            "rows",
            height,
            &a.out,
            &brume::shard::image_item_shape(&img, true),
            keys,
        );
        return super::shard::write(g, &meta, &img.to_hwc(), &[&a.scene]);
    }
    let (w, h) = (img.width, img.height);
    let dtype = Dtype::parse(&a.dtype).context("--dtype")?;
    img.write_as(
        &a.out,
        Some(&png),
        dtype,
        &brume::io::provenance::Provenance::new(&[&a.scene]),
    )?;
    if !g.quiet {
        eprintln!(
            "{w}×{h} image ({}) written to {} and {}",
            a.method,
            a.out.display(),
            png.display()
        );
    }
    Ok(0)
}

fn trace(a: TraceArgs, _g: Global) -> anyhow::Result<u8> {
    let scene = load(&a.scene)?;
    let layout = Layout::parse(&a.layout)?;
    let method = smoke::render::RenderMethod::parse(&a.method)?;
    let (x, y) = a
        .pixel
        .split_once(',')
        .and_then(|(x, y)| Some((x.trim().parse::<u32>().ok()?, y.trim().parse::<u32>().ok()?)))
        .with_context(|| format!("--pixel: expected X,Y (two integers), got {}", a.pixel))?;
    let t = smoke::render::trace_pixel(&scene, layout, method, x, y)?;
    print!("{}", t);
    Ok(0)
}
