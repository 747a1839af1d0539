//! `brume fixtures check|regen`: golden outputs of brume's own commands.
//!
//! `fixtures/golden.toml` lists cases; each runs one or more `brume` command lines (with `{fixtures}`
//! replaced by the fixtures folder and `{out}` by a fresh output folder), and names the output
//! files that are compared with the copies kept under `fixtures/golden/<case>/`. `check` reruns
//! every case with 1, 2 and 8 threads, requires the three runs to be bit-identical, and diffs
//! them against the golden copies with the case's tolerance (bit-identical unless the case says
//! otherwise). `regen` rewrites the golden copies deliberately and reports, per file, how far the
//! new output is from the old one.
//!
//! Golden files guard against unintended change; they do not prove correctness, which the test
//! suite establishes against independent references.

use super::global::Global;
use anyhow::{bail, Context};
use brume::io::read_field;
use brume::oracle::{compare, Tolerance};
use std::path::{Path, PathBuf};

#[derive(clap::Subcommand, Debug)]
pub enum Command {
    /// Recompute every golden case and diff it against fixtures/golden/ (exit 1 on any change).
    Check(Args),
    /// Recompute every golden case and overwrite fixtures/golden/, saying what changed.
    Regen(Args),
}

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The fixtures folder (holding golden.toml).
    #[arg(long, default_value = "fixtures")]
    pub fixtures: PathBuf,
    /// Only the cases whose name contains this.
    #[arg(long)]
    pub only: Option<String>,
}

#[derive(serde::Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct Golden {
    #[serde(rename = "case", default)]
    cases: Vec<Case>,
}

#[derive(serde::Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct Case {
    name: String,
    /// `brume` command lines run in order (each without the program name); `{fixtures}` and
    /// `{out}` are substituted.
    run: Vec<Vec<String>>,
    /// Output files, relative to `{out}`.
    outputs: Vec<String>,
    #[serde(default)]
    abs: f64,
    #[serde(default)]
    rel: f64,
}

impl Case {
    /// The case's `abs` and `rel` as a comparison tolerance.
    fn tolerance(&self) -> Tolerance {
        Tolerance {
            abs: self.abs,
            rel: self.rel,
            ..Default::default()
        }
    }
}

fn run_case(case: &Case, fixtures: &Path, out: &Path, threads: usize) -> anyhow::Result<()> {
    for args in &case.run {
        run_command(case, args, fixtures, out, threads)?;
    }
    Ok(())
}

fn run_command(
    case: &Case,
    args: &[String],
    fixtures: &Path,
    out: &Path,
    threads: usize,
) -> anyhow::Result<()> {
    let exe = std::env::current_exe().context("locating the brume executable")?;
    let args: Vec<String> = args
        .iter()
        .map(|a| {
            a.replace("{fixtures}", &fixtures.display().to_string())
                .replace("{out}", &out.display().to_string())
        })
        .collect();
    let status = std::process::Command::new(exe)
        .arg("--quiet")
        .arg("--threads")
        .arg(threads.to_string())
        .args(&args)
        .status()
        .with_context(|| format!("case {}: running brume {}", case.name, args.join(" ")))?;
    if !status.success() {
        bail!(
            "case {}: `brume {}` exited with {status}",
            case.name,
            args.join(" ")
        );
    }
    Ok(())
}

/// Whether two outputs hold the same bits. EXR headers and JSON reports also carry their
/// provenance (the command line names the thread count and the run's folder), so those are
/// compared by content without it: EXR channels bit for bit, JSON values less `provenance`.
fn bit_equal(a: &Path, b: &Path) -> anyhow::Result<bool> {
    let read = |p: &Path| brume::io::read_bytes(p, brume::io::memory_limit(), "an output");
    let (x, y) = (read(a)?, read(b)?);
    if x == y {
        return Ok(true);
    }
    let ext = a.extension().and_then(|e| e.to_str()).unwrap_or("");
    Ok(match ext {
        "exr" => {
            let (p, q) = (brume::io::read_exr(a)?, brume::io::read_exr(b)?);
            let bits = |i: &brume::io::ExrImage| -> Vec<(String, Vec<u32>)> {
                i.channels
                    .iter()
                    .map(|(n, v)| (n.clone(), v.iter().map(|f| f.to_bits()).collect()))
                    .collect()
            };
            (p.width, p.height, bits(&p)) == (q.width, q.height, bits(&q))
        }
        "json" => {
            let strip = |bytes: &[u8]| -> Option<serde_json::Value> {
                let mut v: serde_json::Value = serde_json::from_slice(bytes).ok()?;
                if let Some(m) = v.as_object_mut() {
                    m.remove("provenance");
                }
                Some(v)
            };
            matches!((strip(&x), strip(&y)), (Some(p), Some(q)) if p == q)
        }
        _ => false,
    })
}

pub fn run(c: Command, g: Global) -> anyhow::Result<u8> {
    let (args, regen) = match c {
        Command::Check(a) => (a, false),
        Command::Regen(a) => (a, true),
    };
    let manifest = args.fixtures.join("golden.toml");
    let golden: Golden = brume::io::read_toml(&manifest)?;
    for (i, case) in golden.cases.iter().enumerate() {
        case.tolerance().validate().map_err(|e| {
            anyhow::anyhow!("{}: case[{i}] ({}): {e}", manifest.display(), case.name)
        })?;
    }
    let mut failures = 0;
    let cases: Vec<&Case> = golden
        .cases
        .iter()
        .filter(|case| {
            args.only
                .as_ref()
                .map_or(true, |o| case.name.contains(o.as_str()))
        })
        .collect();
    let ran = cases.len();
    const THREADS: [usize; 3] = [1, 2, 8];
    let pb = super::progress::bar(
        g,
        (ran * THREADS.len()) as u64,
        if regen {
            "fixtures regen"
        } else {
            "fixtures check"
        },
    );
    let say = |line: String| super::progress::println(&pb, &line);
    for case in cases {
        let tmp = tempfile::tempdir()?;
        let runs: Vec<PathBuf> = THREADS
            .iter()
            .map(|&t| {
                pb.set_message(format!("{} at {t} thread(s)", case.name));
                let dir = tmp.path().join(format!("t{t}"));
                std::fs::create_dir_all(&dir)?;
                run_case(case, &args.fixtures, &dir, t)?;
                pb.inc(1);
                Ok(dir)
            })
            .collect::<anyhow::Result<_>>()?;
        let gold_dir = args.fixtures.join("golden").join(&case.name);
        for f in &case.outputs {
            for r in &runs[1..] {
                if !bit_equal(&runs[0].join(f), &r.join(f))? {
                    say(format!(
                        "FAIL {}: {f} differs between 1 and {} threads",
                        case.name,
                        r.display()
                    ));
                    failures += 1;
                }
            }
            let new = runs[0].join(f);
            let old = gold_dir.join(f);
            let line = if old.exists() {
                let (a, b) = (read_field(&new)?, read_field(&old)?);
                if a.shape != b.shape || a.names() != b.names() {
                    format!(
                        "shape/channels changed: {:?}{:?} → {:?}{:?}",
                        b.shape,
                        b.names(),
                        a.shape,
                        a.names()
                    )
                } else {
                    let tol = case.tolerance();
                    let mut worst = 0.0f64;
                    let mut over = 0;
                    for (ca, cb) in a.channels.iter().zip(&b.channels) {
                        let m = compare(&ca.1, &cb.1, &a.shape, &tol, None);
                        worst = worst.max(m.max_abs.unwrap_or(f64::INFINITY));
                        over += m.over_tolerance_count;
                    }
                    if over == 0 {
                        String::new()
                    } else {
                        format!("{over} elements over tolerance, max |Δ| = {worst:e}")
                    }
                }
            } else {
                "no golden copy yet".to_string()
            };
            if regen {
                std::fs::create_dir_all(old.parent().unwrap_or(Path::new(".")))?;
                let bytes = brume::io::read_bytes(&new, brume::io::memory_limit(), "an output")?;
                brume::io::write_bytes(&old, &bytes)?;
                if !g.quiet {
                    say(format!(
                        "{} {f}: {}",
                        case.name,
                        if line.is_empty() {
                            "unchanged".into()
                        } else {
                            line
                        }
                    ));
                }
            } else if !line.is_empty() {
                say(format!("FAIL {} {f}: {line}", case.name));
                failures += 1;
            } else if !g.quiet {
                say(format!("ok   {} {f}", case.name));
            }
        }
    }
    pb.finish_and_clear();
    if ran == 0 {
        bail!("{}: no case matched", manifest.display());
    }
    if !g.quiet || failures > 0 {
        println!("fixtures: {ran} cases, {failures} failures");
    }
    Ok(if failures == 0 || regen { 0 } else { 1 })
}
