//! `brume wavelet decompose | reconstruct | deconstruct` (thesis ch. 4, 9.1.2). The directory
//! layout is documented in `brume::wavelet::store`.

use super::global::Global;
use anyhow::{bail, Context};
use brume::bspline::BSpline;
use brume::io::{self, Dtype};
use brume::wavelet::map::decompose_map_to_dir;
use brume::wavelet::store::{self, Stored};
use brume::wavelet::{Extension, Scalar, Transform};
use std::path::{Path, PathBuf};

#[derive(clap::Subcommand, Debug)]
pub enum Command {
    /// Decompose a map (.npy 1D/2D f32/f64, grayscale PNG, single-channel EXR) into DIR.
    Decompose(DecomposeArgs),
    /// Reconstruct the map from a pyramid directory.
    Reconstruct {
        /// Pyramid directory written by `decompose`.
        dir: PathBuf,
        /// Output .npy (the map's shape, the pyramid's precision).
        #[arg(long)]
        out: PathBuf,
    },
    /// Write the P_det and P_app pyramids (thesis 9.1.2.4) of an alternating pyramid.
    Deconstruct {
        dir: PathBuf,
        /// Output directory (manifest.json, p_det_{j}.npy, p_app_{j}.npy).
        #[arg(long)]
        out: PathBuf,
    },
}

#[derive(clap::Args, Debug)]
pub struct DecomposeArgs {
    /// Input map.
    input: PathBuf,
    /// haar, linear, quadratic or bspline:M.
    #[arg(long)]
    basis: String,
    /// Number of decomposition levels L.
    #[arg(long)]
    levels: usize,
    /// periodic or zero.
    #[arg(long)]
    boundary: String,
    /// Zero mode: extra coefficients per side of every layer beyond the thesis' growth
    /// (m − 1 per layer). Default 0 (as stated).
    #[arg(long)]
    margin: Option<usize>,
    /// Zero mode: widen the margin (doubling from --margin, or 1) until r ≤ TOL.
    #[arg(long, allow_hyphen_values = true)]
    tolerance: Option<f64>,
    /// alternating (per-level φφ/φψ/ψφ/ψψ layers) or rows-first (packed).
    #[arg(long, default_value = "alternating")]
    ordering: String,
    /// f32 or f64: the arithmetic and the stored arrays.
    #[arg(long, default_value = "f64")]
    precision: String,
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
}

pub fn run(c: Command, g: Global) -> anyhow::Result<u8> {
    match c {
        Command::Decompose(a) => decompose(a, g),
        Command::Reconstruct { dir, out } => reconstruct(&dir, &out, g),
        Command::Deconstruct { dir, out } => deconstruct(&dir, &out, g),
    }
}

fn decompose_as<T: Scalar>(
    a: &DecomposeArgs,
    t: &Transform,
    x: Vec<f64>,
    shape: &[usize],
    precision: Dtype,
    g: Global,
) -> anyhow::Result<()> {
    let rows_first = match a.ordering.as_str() {
        "alternating" => false,
        "rows-first" => true,
        other => bail!("parameter `ordering`: expected alternating or rows-first, got {other}"),
    };
    if rows_first && shape.len() != 2 {
        bail!(
            "--ordering rows-first needs a 2D map; {} has shape {shape:?}",
            a.input.display()
        );
    }
    if let Some(tol) = a.tolerance {
        if rows_first {
            bail!("--tolerance is supported with --ordering alternating only");
        }
        if t.boundary != Extension::Zero {
            bail!("--tolerance applies to --boundary zero only");
        }
        if !(tol > 0.0 && tol.is_finite()) {
            bail!("parameter `tolerance`: expected a positive number, got {tol}");
        }
    }
    // the map is read again for r rather than held beside the pyramid and its round trip
    let reload = || -> brume::Result<Vec<f64>> { Ok(io::read_map(&a.input)?.data) };
    let d = decompose_map_to_dir::<T>(
        t,
        x,
        shape,
        rows_first,
        a.tolerance,
        &a.out,
        precision,
        Some(&reload),
    )?;
    if !g.quiet {
        let r = d.r;
        match &d.packed_shape {
            None => println!(
                "{}: {} layers, {} levels, {} {}, margin {}, r = {r:.3e} (inside the map {:.3e})",
                a.out.display(),
                d.layers,
                d.transform.levels,
                d.transform.basis.name(),
                d.transform.boundary.name(),
                d.transform.margin.0,
                d.r_inside
            ),
            Some(shape) => {
                println!("{}: packed {shape:?}, r = {r:.3e}", a.out.display())
            }
        }
    }
    Ok(())
}

fn decompose(a: DecomposeArgs, g: Global) -> anyhow::Result<u8> {
    let basis = BSpline::parse(&a.basis)?;
    let boundary = Extension::parse(&a.boundary)?;
    let precision = match a.precision.as_str() {
        "f32" => Dtype::F32,
        "f64" => Dtype::F64,
        other => bail!("parameter `precision`: expected f32 or f64, got {other}"),
    };
    if boundary == Extension::Periodic && a.margin.is_some() {
        bail!("--margin applies to --boundary zero only (periodic mode has no margins)");
    }
    let t = Transform::new(basis, a.levels, boundary).with_margin(a.margin.unwrap_or(0));
    let map = io::read_map(&a.input)?;
    map.expect_rank(&a.input.display().to_string(), &[1, 2])?;
    let (data, shape) = (map.data, map.shape);
    match precision {
        Dtype::F32 => decompose_as::<f32>(&a, &t, data, &shape, precision, g),
        _ => decompose_as::<f64>(&a, &t, data, &shape, precision, g),
    }
    .with_context(|| format!("decomposing {}", a.input.display()))?;
    Ok(0)
}

fn reconstruct(dir: &Path, out: &Path, g: Global) -> anyhow::Result<u8> {
    let (stored, man) = store::read_pyramid(dir)?;
    let data = match &stored {
        Stored::Alternating(p) => p.try_reconstruct()?,
        Stored::RowsFirst(p) => p.reconstruct(),
    };
    io::write_npy(out, &man.input_shape, &data, man.precision)?;
    if !g.quiet {
        println!("{}: shape {:?}", out.display(), man.input_shape);
    }
    Ok(0)
}

fn deconstruct(dir: &Path, out: &Path, g: Global) -> anyhow::Result<u8> {
    let (stored, man) = store::read_pyramid(dir)?;
    let p = match stored {
        Stored::Alternating(p) => p,
        Stored::RowsFirst(_) => bail!(
            "{}: deconstruction needs per-level layers, but this pyramid was decomposed with --ordering rows-first (packed); decompose with --ordering alternating",
            dir.display()
        ),
    };
    let d = p.deconstruct();
    store::write_deconstruction(out, &d, &man, dir)?;
    if !g.quiet {
        println!(
            "{}: P_det and P_app, {} levels each",
            out.display(),
            d.p_det.len()
        );
    }
    Ok(0)
}
