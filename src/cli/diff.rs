//! `brume diff A B`: compare an output A against a reference B.

use super::global::Global;
use anyhow::Context;
use brume::io::{read_field, Field};
use brume::oracle::field_diff::diff_fields;
use brume::oracle::{heatmap::heatmap, Metrics, Tolerance};
use std::path::{Path, PathBuf};

/// Compare A against the reference B: images (EXR any channels, PNG 8/16-bit) or arrays (.npy
/// f16/f32/f64, rank 1–4).
///
/// An element is over tolerance when |a − b| > abs + rel·|b| (+ the budget map's value), and,
/// when --ulps N is given, its f32 ULP distance (both values rounded to f32) also exceeds N.
/// NaN/Inf mismatches always count as over tolerance. Exit code: 0 within tolerance, 1 over it,
/// 2 when the inputs cannot be compared.
#[derive(clap::Args, Debug)]
#[command(verbatim_doc_comment)]
pub struct Args {
    /// The output under test.
    pub a: PathBuf,
    /// The reference.
    pub b: PathBuf,
    /// Absolute tolerance.
    #[arg(long = "abs", default_value_t = 0.0)]
    pub abs: f64,
    /// Relative tolerance (times |b|).
    #[arg(long = "rel", default_value_t = 0.0)]
    pub rel: f64,
    /// Also require the f32 ULP distance to exceed N before an element counts as over.
    #[arg(long)]
    pub ulps: Option<u64>,
    /// Peak for PSNR (default: the reference's maximum absolute value).
    #[arg(long)]
    pub peak: Option<f64>,
    /// Compare only these channels (comma-separated names, e.g. R,G,B).
    #[arg(long, value_delimiter = ',')]
    pub channels: Option<Vec<String>>,
    /// Per-element tolerance map (a .npy of the inputs' shape, or an EXR with their channels),
    /// as written by `brume budget`; added to abs + rel·|b|.
    #[arg(long)]
    pub budget: Option<PathBuf>,
    /// Write a magnified difference image.
    #[arg(long)]
    pub heatmap: Option<PathBuf>,
    /// Write the JSON report.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

fn load(path: &Path, channels: &Option<Vec<String>>) -> anyhow::Result<Field> {
    let f = read_field(path)?;
    Ok(match channels {
        Some(c) => f.select(c, path)?,
        None => f,
    })
}

fn incomparable(msg: String) -> anyhow::Result<u8> {
    eprintln!("error: cannot compare: {msg}");
    Ok(2)
}

pub fn run(args: Args, g: Global) -> anyhow::Result<u8> {
    let (a, b) = match (load(&args.a, &args.channels), load(&args.b, &args.channels)) {
        (Ok(a), Ok(b)) => (a, b),
        (Err(e), _) | (_, Err(e)) => return incomparable(format!("{e:#}")),
    };
    let budget: Option<Field> = match &args.budget {
        None => None,
        Some(p) => Some(read_field(p).with_context(|| "reading the budget map")?),
    };
    let outputs: Vec<&std::path::Path> = args
        .heatmap
        .iter()
        .chain(&args.json)
        .map(|p| p.as_path())
        .collect();
    brume::io::guard::precheck_outputs(&outputs)?;
    let tol = Tolerance {
        abs: args.abs,
        rel: args.rel,
        ulps: args.ulps,
        peak: args.peak,
    };
    if !(tol.abs >= 0.0 && tol.rel >= 0.0) {
        anyhow::bail!("--abs and --rel must be non-negative numbers");
    }
    let names = [
        args.a.display().to_string(),
        args.b.display().to_string(),
        args.budget
            .as_ref()
            .map(|p| p.display().to_string())
            .unwrap_or_default(),
    ];
    let diff = match diff_fields(
        &a,
        &b,
        &tol,
        budget.as_ref(),
        [&names[0], &names[1], &names[2]],
    ) {
        Ok(d) => d,
        Err(e) => return incomparable(e.to_string()),
    };
    let n: usize = a.shape.iter().product();
    let (all, per_channel) = (&diff.all, &diff.channels);
    if !g.quiet {
        println!(
            "{} vs reference {} — shape {:?}",
            args.a.display(),
            args.b.display(),
            a.shape
        );
        let row = |name: &str, m: &Metrics| {
            let f = |v: Option<f64>| v.map_or("—".to_string(), |x| format!("{x:.6e}"));
            println!(
                "{name:>8} max_abs {} at {:?}  rms {}  rel_l2 {}  max_ulps_f32 {}  psnr {} dB  over {} ({:.4} %)  nan/inf mismatches {}",
                f(m.max_abs),
                m.max_abs_index,
                f(m.rms),
                f(m.rel_l2),
                m.max_ulps_f32,
                m.psnr.map_or("∞".into(), |v| format!("{v:.2}")),
                m.over_tolerance_count,
                100.0 * m.over_tolerance_fraction,
                m.nan_mismatch_count
            );
        };
        if let Some(per) = &per_channel {
            for (name, m) in per {
                row(name, m);
            }
        }
        row("all", all);
        println!(
            "{}",
            if all.within_tolerance {
                "within tolerance"
            } else {
                "OVER tolerance"
            }
        );
    }
    if let Some(path) = &args.heatmap {
        let d: Vec<f64> = (0..n)
            .map(|i| {
                a.channels
                    .iter()
                    .zip(&b.channels)
                    .map(|(ca, cb)| (ca.1[i] - cb.1[i]).abs())
                    .fold(0.0, |m: f64, v| {
                        if v.is_nan() || m.is_nan() {
                            f64::NAN
                        } else {
                            m.max(v)
                        }
                    })
            })
            .collect();
        let (w, h, rgb) = heatmap(&d, &a.shape).ok_or_else(|| {
            anyhow::anyhow!(
                "--heatmap supports ranks 1 to 3, the inputs have shape {:?}",
                a.shape
            )
        })?;
        brume::io::write_png_rgb8(path, w, h, rgb)?;
    }
    if let Some(path) = &args.json {
        let report = diff.report(
            [Some(&args.a), Some(&args.b), args.budget.as_deref()],
            &a.shape,
            &tol,
        );
        brume::io::write_json(path, &report)?;
    }
    Ok(if all.within_tolerance { 0 } else { 1 })
}
