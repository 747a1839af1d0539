//! `brume wavelet decompose | reconstruct | deconstruct` (thesis ch. 4, 9.1.2). The directory
//! layout is documented in `brume::wavelet::store`.

use super::global::Global;
use anyhow::{bail, Context};
use brume::bspline::BSpline;
use brume::io::{self, Dtype};
use brume::wavelet::map::decompose_map_to_dir;
use brume::wavelet::store::{self, LayerEntry, Stored, SCHEMA_VERSION};
use brume::wavelet::{self, Extension, Scalar, Transform};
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
    #[arg(long)]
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

#[derive(serde::Serialize)]
struct DeconstructionManifest {
    schema_version: u32,
    content: &'static str,
    basis: String,
    m: usize,
    levels: usize,
    boundary: Extension,
    margin: usize,
    r: f64,
    precision: Dtype,
    input_shape: Vec<usize>,
    p_det: Vec<LayerEntry>,
    p_app: Vec<LayerEntry>,
    convention: &'static str,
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
    let write = |out: &Path| -> brume::Result<()> {
        let entries =
            |layers: &[wavelet::Subband<f64>], prefix: &str| -> brume::Result<Vec<LayerEntry>> {
                let mut v = Vec::new();
                for l in layers {
                    let file = format!("{prefix}_{}.npy", l.level);
                    io::write_npy(&out.join(&file), &l.shape, &l.data, man.precision)?;
                    v.push(LayerEntry {
                        file,
                        level: l.level,
                        kind: l.kind.name().into(),
                        shape: l.shape.clone(),
                        offset: l.offset.clone(),
                    });
                }
                Ok(v)
            };
        let p_det = entries(&d.p_det, "p_det")?;
        let p_app = entries(&d.p_app, "p_app")?;
        let m = DeconstructionManifest {
            schema_version: SCHEMA_VERSION,
            content: "deconstruction (thesis 9.1.2.4): p_det[j] = level-j phi coefficients of the details of level j-1 (p_det[0] = approximation); p_app[j] = p_app[j-1] refined + p_det[j]",
            basis: man.basis.clone(),
            m: man.m,
            levels: man.levels,
            boundary: man.boundary,
            margin: man.margin,
            r: man.r,
            precision: man.precision,
            input_shape: man.input_shape.clone(),
            p_det,
            p_app,
            convention: "element [i][k] of a level-j layer multiplies phi(2^(j-L)*u1 - k - o1) * phi(2^(j-L)*u0 - i - o0)",
        };
        io::write_json(
            &out.join("manifest.json"),
            &io::provenance::Provenance::new(&[dir]).attach(&m)?,
        )
    };
    // the folder is replaced as a whole or not at all, like a pyramid
    io::write_dir(out, write)?;
    if !g.quiet {
        println!(
            "{}: P_det and P_app, {} levels each",
            out.display(),
            d.p_det.len()
        );
    }
    Ok(0)
}
