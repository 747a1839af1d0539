//! `brume stress [--quick] [--markdown]`: the stress suite of `brume::stress`, printed as a table.
//! Exit code 0 when every case passes or is refused as documented, 1 when any case fails.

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
}

pub fn run(a: Args, g: Global) -> anyhow::Result<u8> {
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
