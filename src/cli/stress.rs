//! `brume stress [--quick] [--markdown]`: the stress suite of `brume::stress`, printed as a table;
//! `brume stress --fuzz N [--seed S]`: N cases of the mutation fuzzer of every parser and file
//! entry point instead. Exit code 0 when every case passes or is refused as documented (fuzz:
//! ends in success or a clear error), 1 when any case fails (fuzz: a panic, an empty error
//! message or a case slower than its limit).

use super::global::Global;
use brume::stress::{self, Extent};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// A bounded subset (every family, fewer orders, sizes and magnitudes): seconds.
    #[arg(long)]
    quick: bool,
    /// Print the table as Markdown (the form notes/stability.md is generated from).
    #[arg(long)]
    markdown: bool,
    /// Run N cases of the mutation fuzzer (every parser and file entry point) instead of the
    /// numerical cases.
    #[arg(long, value_name = "N", conflicts_with_all = ["quick", "markdown"])]
    fuzz: Option<u64>,
    /// The fuzzer's seed (the same seed and N give the same cases).
    #[arg(long, default_value_t = 1, requires = "fuzz")]
    seed: u64,
}

pub fn run(a: Args, g: Global) -> anyhow::Result<u8> {
    if let Some(cases) = a.fuzz {
        let report = stress::fuzz::run(cases, a.seed)?;
        print!("{report}");
        return Ok(if report.failures.is_empty() { 0 } else { 1 });
    }
    let extent = if a.quick { Extent::Quick } else { Extent::Full };
    let quiet = g.quiet;
    let report = stress::run(extent, &mut |family| {
        if !quiet {
            eprintln!("stress: {family}");
        }
    });
    if a.markdown {
        print!("{}", report.markdown());
    } else {
        print!("{}", report.table());
    }
    Ok(if report.ok() { 0 } else { 1 })
}
