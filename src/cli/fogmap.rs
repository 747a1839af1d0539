//! `brume fogmap julia ...` (thesis ch. 10). The density definition is in `brume::fogmap`.

use super::global::Global;
use anyhow::{bail, Context};
use brume::fogmap::{self, JuliaParams};
use brume::io::{self, Dtype};
use std::path::{Path, PathBuf};

#[derive(clap::Subcommand, Debug)]
pub enum Command {
    /// A Julia-set fogmap (smooth escape time; density 1 at stable points).
    Julia(JuliaArgs),
}

#[derive(clap::Args, Debug)]
pub struct JuliaArgs {
    /// The constant c as RE,IM (default -0.8,0.156).
    #[arg(long, allow_hyphen_values = true)]
    c: Option<String>,
    /// The window X0,Y0,X1,Y1 of the complex plane (default -0.7,0,-0.35,0.35).
    #[arg(long, allow_hyphen_values = true)]
    window: Option<String>,
    /// W,H in pixels (default 64,64).
    #[arg(long)]
    size: Option<String>,
    /// Iteration limit N (default 64).
    #[arg(long)]
    iterations: Option<u32>,
    /// Bailout radius R (default 256).
    #[arg(long, allow_hyphen_values = true)]
    bailout: Option<f64>,
    /// Density exponent γ: ρ = (μ/N)^γ for escaping points (default 0.5).
    #[arg(long, allow_hyphen_values = true)]
    gamma: Option<f64>,
    /// Number of animation frames (with --c-to).
    #[arg(long)]
    frames: Option<usize>,
    /// End value of c for the animation, RE,IM.
    #[arg(long, allow_hyphen_values = true)]
    c_to: Option<String>,
    /// Output: .npy (f64 [H, W]), .png (16-bit grayscale, v·65535) or .exr (channel Y).
    /// Animations write STEM_000.EXT, STEM_001.EXT, ...
    #[arg(long)]
    out: PathBuf,
    /// Frames of the animation (--frames).
    #[command(flatten)]
    shard: super::shard::ShardArg,
}

fn parse_list(name: &str, s: &str, n: usize) -> anyhow::Result<Vec<f64>> {
    let v: Result<Vec<f64>, _> = s.split(',').map(|t| t.trim().parse::<f64>()).collect();
    match v {
        Ok(v) if v.len() == n && v.iter().all(|x| x.is_finite()) => Ok(v),
        _ => bail!("parameter `{name}`: expected {n} comma-separated finite numbers, got `{s}`"),
    }
}

pub(super) fn write_map(path: &Path, w: usize, h: usize, data: &[f64]) -> anyhow::Result<()> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        "npy" => io::write_npy(path, &[h, w], data, Dtype::F64)?,
        "png" => io::write_png_gray16(path, w, h, data)?,
        "exr" => {
            let f: Vec<f32> = data.iter().map(|&v| v as f32).collect();
            io::write_exr(path, w, h, &[("Y", &f)])?
        }
        _ => bail!(
            "{}: unknown output type; expected .npy, .png or .exr",
            path.display()
        ),
    }
    Ok(())
}

pub fn run(c: Command, g: Global) -> anyhow::Result<u8> {
    match c {
        Command::Julia(a) => julia(a, g),
    }
}

fn julia(a: JuliaArgs, g: Global) -> anyhow::Result<u8> {
    let mut p = JuliaParams::default();
    if let Some(c) = &a.c {
        let v = parse_list("c", c, 2)?;
        p.c = (v[0], v[1]);
    }
    if let Some(w) = &a.window {
        let v = parse_list("window", w, 4)?;
        p.window = [v[0], v[1], v[2], v[3]];
    }
    if let Some(s) = &a.size {
        let v: Result<Vec<usize>, _> = s.split(',').map(|t| t.trim().parse::<usize>()).collect();
        match v {
            Ok(v) if v.len() == 2 => p.size = [v[0], v[1]],
            _ => bail!("parameter `size`: expected W,H (two positive integers), got `{s}`"),
        }
    }
    if let Some(n) = a.iterations {
        p.iterations = n;
    }
    if let Some(r) = a.bailout {
        p.bailout = r;
    }
    if let Some(gm) = a.gamma {
        p.gamma = gm;
    }
    p.validate()?;
    let [w, h] = p.size;
    match (a.frames, &a.c_to) {
        (None, None) => {
            if a.shard.shard.is_some() {
                bail!("--shard splits an animation's frames: it needs --frames K and --c-to RE,IM");
            }
            let m = fogmap::julia(&p)?;
            write_map(&a.out, w, h, &m)?;
            if !g.quiet {
                println!(
                    "{}: {w}×{h} Julia fogmap, c = {}{:+}i",
                    a.out.display(),
                    p.c.0,
                    p.c.1
                );
            }
        }
        (Some(k), Some(ct)) => {
            let v = parse_list("c-to", ct, 2)?;
            let (dir, stem, ext) = frame_names(&a.out)?;
            if let Some(sh) = a.shard.get()? {
                if !["npy", "png", "exr"].contains(&ext.to_ascii_lowercase().as_str()) {
                    bail!(
                        "{}: unknown output type; expected .npy, .png or .exr",
                        a.out.display()
                    );
                }
                let r = sh.range(k);
                let frames = fogmap::julia_animation_frames(&p, (v[0], v[1]), k, r)?;
                let keys = brume::shard::Fingerprint::new()
                    .with_debug("option.c", &p.c)
                    .with_debug("option.c_to", &(v[0], v[1]))
                    .with_debug("option.window", &p.window)
                    .with_debug("option.size", &p.size)
                    .with("option.iterations", p.iterations)
                    .with_debug("option.bailout", &p.bailout)
                    .with_debug("option.gamma", &p.gamma);
                let meta = brume::shard::PartMeta::new(
                    "fogmap julia",
                    sh,
                    "frames",
                    k,
                    &a.out,
                    &[h, w],
                    keys,
                );
                let data: Vec<f64> = frames.concat();
                let none: [&Path; 0] = [];
                return super::shard::write(g, &meta, &data, &none);
            }
            let frames = fogmap::julia_animation(&p, (v[0], v[1]), k)?;
            write_frames(&a.out, w, h, frames.iter().map(Vec::as_slice))?;
            if !g.quiet {
                println!(
                    "{}: {k} frames {stem}_000.{ext} … in {}",
                    a.out.display(),
                    dir.display()
                );
            }
        }
        _ => bail!("an animation needs both --frames K and --c-to RE,IM"),
    }
    Ok(0)
}

/// The folder, stem and extension of an animation's frame files `STEM_000.EXT`, … from --out.
fn frame_names(out: &Path) -> anyhow::Result<(PathBuf, String, String)> {
    let stem = out
        .file_stem()
        .and_then(|s| s.to_str())
        .context("--out needs a file name")?
        .to_string();
    let ext = out
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("npy")
        .to_string();
    let dir = match out.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    Ok((dir, stem, ext))
}

/// Writes an animation's frames (each H×W, row-major) as `STEM_000.EXT`, … beside `out`.
pub(super) fn write_frames<'a>(
    out: &Path,
    w: usize,
    h: usize,
    frames: impl Iterator<Item = &'a [f64]>,
) -> anyhow::Result<()> {
    let (dir, stem, ext) = frame_names(out)?;
    for (f, m) in frames.enumerate() {
        write_map(&dir.join(format!("{stem}_{f:03}.{ext}")), w, h, m)?;
    }
    Ok(())
}
