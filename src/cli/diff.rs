//! `brume diff A B`: compare an output A against a reference B.

use super::global::Global;
use brume::io::provenance::Provenance;
use brume::io::{read_field, Field};
use brume::oracle::figure::{with_legend, Picture};
use brume::oracle::heatmap::heatmap_scaled;
use brume::oracle::report::differences;
use brume::oracle::{diff_report, Criteria, InputNames, Metrics, Tolerance, Verdict};
use std::path::{Path, PathBuf};

/// Compare A against the reference B: images (EXR any channels, PNG 8/16-bit) or arrays (.npy
/// f16/f32/f64, rank 1–4).
///
/// An element fails when |a − b| > abs + rel·|b| (+ the budget map's value), and, when --ulps N
/// is given, its f32 ULP distance (both values rounded to f32) also exceeds N. NaN/Inf
/// mismatches always fail. Pass criteria after OpenImageIO's idiff: the comparison fails when
/// more elements fail than allowed (max of --fail-count and --fail-percent of all elements;
/// default none), or any |a − b| exceeds --hard-fail; otherwise it warns when more elements
/// than --warn-percent exceed --warn-abs + --warn-rel·|b|, or any exceeds --hard-warn;
/// otherwise it passes. Elements are values (each channel of each pixel), where idiff counts
/// pixels.
///
/// Exit code: 0 pass or warn (the JSON's "verdict" tells them apart), 1 fail, 2 when the inputs
/// cannot be compared or an option is invalid. idiff's codes map as: 0 (OK) and 1 (warning)
/// → 0, 2 (failure) → 1, 3 and 4 (size or file errors) → 2.
#[derive(clap::Args, Debug)]
#[command(verbatim_doc_comment)]
pub struct Args {
    /// The output under test.
    pub a: PathBuf,
    /// The reference.
    pub b: PathBuf,
    /// Absolute tolerance of an element (idiff's -fail).
    #[arg(
        allow_hyphen_values = true,
        long = "abs",
        visible_alias = "fail",
        default_value_t = 0.0
    )]
    pub abs: f64,
    /// Relative tolerance (times |b|).
    #[arg(allow_hyphen_values = true, long = "rel", default_value_t = 0.0)]
    pub rel: f64,
    /// Also require the f32 ULP distance to exceed N before an element counts as over.
    #[arg(long)]
    pub ulps: Option<u64>,
    /// Peak for PSNR (default: the reference's maximum absolute value).
    #[arg(long, allow_hyphen_values = true)]
    pub peak: Option<f64>,
    /// Compare only these channels (comma-separated names, e.g. R,G,B).
    #[arg(long, value_delimiter = ',')]
    pub channels: Option<Vec<String>>,
    /// Per-element tolerance map (a .npy of the inputs' shape, or an EXR with their channels),
    /// as written by `brume budget`; added to abs + rel·|b|. Its values must be finite and ≥ 0.
    #[arg(long)]
    pub budget: Option<PathBuf>,
    /// Percentage (0–100) of the elements allowed to fail (idiff's -failpercent).
    #[arg(allow_hyphen_values = true, long, value_name = "P")]
    pub fail_percent: Option<f64>,
    /// Number of elements allowed to fail (idiff's -allowfailures).
    #[arg(long, value_name = "N")]
    pub fail_count: Option<usize>,
    /// Fail if any |a − b| exceeds V, whatever the allowance (idiff's -hardfail).
    #[arg(allow_hyphen_values = true, long, value_name = "V")]
    pub hard_fail: Option<f64>,
    /// Absolute warning threshold of an element (idiff's -warn).
    #[arg(
        allow_hyphen_values = true,
        long,
        visible_alias = "warn",
        value_name = "V"
    )]
    pub warn_abs: Option<f64>,
    /// Relative warning threshold (times |b|).
    #[arg(allow_hyphen_values = true, long, value_name = "V")]
    pub warn_rel: Option<f64>,
    /// Percentage (0–100) of the elements allowed to warn (idiff's -warnpercent).
    #[arg(allow_hyphen_values = true, long, value_name = "P")]
    pub warn_percent: Option<f64>,
    /// Warn if any |a − b| exceeds V (idiff's -hardwarn).
    #[arg(allow_hyphen_values = true, long, value_name = "V")]
    pub hard_warn: Option<f64>,
    /// Write the difference heatmap (PNG): max over channels of |a − b|, black → red → yellow
    /// → white, magnified to at least 480 pixels wide with a colour bar of its scale beneath.
    #[arg(long)]
    pub heatmap: Option<PathBuf>,
    /// The heatmap's white (default: the largest difference); larger differences saturate.
    #[arg(allow_hyphen_values = true, long, value_name = "V")]
    pub heatmap_max: Option<f64>,
    /// The heatmap alone, one pixel per element (rank 3: slices side by side), no colour bar.
    #[arg(long)]
    pub no_legend: bool,
    /// Write the float difference image: per channel |a − b| (a − b with --signed), as an f32
    /// EXR (rank-2 inputs; an array's channel is named Y) or an f64 .npy (any rank; several
    /// channels become a last axis in the inputs' channel order), by the extension.
    #[arg(long, value_name = "PATH")]
    pub diff_image: Option<PathBuf>,
    /// The difference image holds a − b instead of |a − b|.
    #[arg(long)]
    pub signed: bool,
    /// Write the JSON report; `-` writes it to standard output (the text report then goes to
    /// standard error).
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

fn shown(p: &Path) -> String {
    p.display().to_string()
}

pub fn run(args: Args, g: Global) -> anyhow::Result<u8> {
    let (a, b) = match (load(&args.a, &args.channels), load(&args.b, &args.channels)) {
        (Ok(a), Ok(b)) => (a, b),
        (Err(e), _) | (_, Err(e)) => return incomparable(format!("{e:#}")),
    };
    let budget: Option<Field> = match &args.budget {
        None => None,
        Some(p) => match read_field(p) {
            Ok(f) => Some(f),
            Err(e) => return incomparable(format!("reading the budget map: {e:#}")),
        },
    };
    let outputs: Vec<&Path> = args
        .heatmap
        .iter()
        .chain(&args.diff_image)
        .chain(args.json.iter().filter(|p| p.as_os_str() != "-"))
        .map(|p| p.as_path())
        .collect();
    brume::io::guard::precheck_outputs(&outputs)?;
    if let Some(m) = args.heatmap_max {
        if !(m.is_finite() && m > 0.0) {
            anyhow::bail!("--heatmap-max: expected a finite number > 0, got {m}");
        }
    }
    let criteria = Criteria {
        tolerance: Tolerance {
            abs: args.abs,
            rel: args.rel,
            ulps: args.ulps,
            peak: args.peak,
        },
        fail_percent: args.fail_percent,
        fail_count: args.fail_count,
        hard_fail: args.hard_fail,
        warn_abs: args.warn_abs,
        warn_rel: args.warn_rel,
        warn_percent: args.warn_percent,
        hard_warn: args.hard_warn,
    };
    if let Err(e) = criteria.validate() {
        // name the option, not the field
        anyhow::bail!(
            "{}",
            e.to_string()
                .replace('_', "-")
                .replacen("parameter `", "option `--", 1)
        );
    }
    let mut inputs = vec![args.a.clone(), args.b.clone()];
    inputs.extend(args.budget.clone());
    let names = InputNames {
        a: shown(&args.a),
        b: shown(&args.b),
        budget: args.budget.as_deref().map(shown),
    };
    let report = match diff_report(
        &a,
        &b,
        budget.as_ref(),
        &criteria,
        names,
        Provenance::new(&inputs),
    ) {
        Ok(r) => r,
        Err(e) => return incomparable(e.to_string()),
    };
    let to_stdout = args.json.as_deref() == Some(Path::new("-"));
    if !g.quiet {
        let mut text = String::new();
        text.push_str(&format!(
            "{} vs reference {} — shape {:?}\n",
            args.a.display(),
            args.b.display(),
            a.shape
        ));
        let row = |name: &str, m: &Metrics| {
            let f = |v: Option<f64>| v.map_or("—".to_string(), |x| format!("{x:.6e}"));
            format!(
                "{name:>8} max_abs {} at {:?}  rms {}  rel_l2 {}  max_ulps_f32 {}  psnr {} dB  over {} ({:.4} %)  nan/inf mismatches {}\n",
                f(m.max_abs),
                m.max_abs_index,
                f(m.rms),
                f(m.rel_l2),
                m.max_ulps_f32,
                m.psnr.map_or("∞".into(), |v| format!("{v:.2}")),
                m.over_tolerance_count,
                100.0 * m.over_tolerance_fraction,
                m.nan_mismatch_count
            )
        };
        if let Some(per) = &report.channels {
            for (name, m) in per {
                text.push_str(&row(name, m));
            }
        }
        text.push_str(&row("all", &report.all));
        text.push_str(if report.all.within_tolerance {
            "within tolerance\n"
        } else {
            "OVER tolerance\n"
        });
        let c = &report.criteria;
        text.push_str(&format!(
            "verdict: {} ({} failing, {} allowed{})\n",
            match report.verdict {
                Verdict::Pass => "PASS",
                Verdict::Warn => "WARN",
                Verdict::Fail => "FAIL",
            },
            report.all.over_tolerance_count,
            c.allowed_failures,
            match (report.warn_count, c.allowed_warnings) {
                (Some(w), Some(aw)) => format!("; {w} warning, {aw} allowed"),
                _ => String::new(),
            }
        ));
        if to_stdout {
            eprint!("{text}");
        } else {
            print!("{text}");
        }
    }
    let n: usize = a.shape.iter().product();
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
        let (w, h, rgb, scale) =
            heatmap_scaled(&d, &a.shape, args.heatmap_max).ok_or_else(|| {
                anyhow::anyhow!(
                    "--heatmap supports ranks 1 to 3, the inputs have shape {:?}",
                    a.shape
                )
            })?;
        let pic = Picture::from_rgb(w, h, rgb)?;
        if args.no_legend {
            pic.write_png(path)?;
        } else {
            let what = if a.channels.len() > 1 {
                "max over channels of |a − b|"
            } else {
                "|a − b|"
            };
            let label = if args.heatmap_max.is_some() {
                format!("{what} (fixed scale; magenta: NaN/Inf)")
            } else {
                format!("{what} (white = largest; magenta: NaN/Inf)")
            };
            with_legend(&pic, scale, &label)?.write_png(path)?;
        }
    }
    if let Some(path) = &args.diff_image {
        write_difference(path, &a, &b, args.signed, &Provenance::new(&inputs))?;
    }
    if let Some(path) = &args.json {
        if to_stdout {
            println!("{}", serde_json::to_string_pretty(&report)?);
        } else {
            brume::io::write_json(path, &report)?;
        }
    }
    Ok(if report.verdict == Verdict::Fail {
        1
    } else {
        0
    })
}

/// Writes the float difference image of `a` against `b` (see `--diff-image`).
fn write_difference(
    path: &Path,
    a: &Field,
    b: &Field,
    signed: bool,
    provenance: &Provenance,
) -> anyhow::Result<()> {
    let d = differences(a, b, signed);
    match path.extension().and_then(|e| e.to_str()) {
        Some("exr") => {
            let [h, w] = a.shape[..] else {
                anyhow::bail!(
                    "--diff-image: an EXR needs inputs of rank 2, these have shape {:?}; write a .npy instead",
                    a.shape
                );
            };
            let f32s: Vec<(String, Vec<f32>)> = d
                .iter()
                .map(|(n, v)| {
                    (
                        if n.is_empty() {
                            "Y".to_string()
                        } else {
                            n.clone()
                        },
                        v.iter().map(|&x| x as f32).collect(),
                    )
                })
                .collect();
            let refs: Vec<(&str, &[f32])> = f32s
                .iter()
                .map(|(n, v)| (n.as_str(), v.as_slice()))
                .collect();
            brume::io::write_exr_with(path, w, h, &refs, provenance)?;
        }
        Some("npy") => {
            let n: usize = a.shape.iter().product();
            let (shape, data) = if d.len() == 1 {
                (a.shape.clone(), d[0].1.clone())
            } else {
                let mut s = a.shape.clone();
                s.push(d.len());
                let mut v = Vec::with_capacity(n * d.len());
                for i in 0..n {
                    for c in &d {
                        v.push(c.1[i]);
                    }
                }
                (s, v)
            };
            brume::io::write_npy(path, &shape, &data, brume::io::Dtype::F64)?;
        }
        _ => anyhow::bail!(
            "--diff-image {}: expected a .exr or .npy file name",
            path.display()
        ),
    }
    Ok(())
}
