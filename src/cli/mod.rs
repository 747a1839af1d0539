//! Command-line front end (clap). Each subcommand lives in its own file and returns the process
//! exit code; errors are printed with their full cause chain and exit with code 2.

use clap::{Parser, Subcommand};
use std::process::ExitCode;

mod budget;
mod demo;
mod diff;
mod fixtures;
mod flag;
mod fog;
mod fog_options;
mod fogmap;
mod global;
mod merge;
mod patch;
mod progress;
mod shard;
mod smoke;
mod stress;
mod sweep;
mod wavelet;

pub use global::Global;

/// brume: the CPU reference and numerical oracle for Giroud (2012), participating media on the GPU.
#[derive(Parser, Debug)]
#[command(name = "brume", version, about, long_about = None)]
pub struct Cli {
    /// No progress bars and no report beyond errors.
    #[arg(long, global = true)]
    pub quiet: bool,
    /// Number of worker threads (default: all cores; at most 4 × the cores or 64, whichever is
    /// larger). Results do not depend on it.
    #[arg(long, global = true)]
    pub threads: Option<usize>,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Mallat decomposition, reconstruction and deconstruction of maps (thesis ch. 4, 9.1.2).
    #[command(subcommand)]
    Wavelet(wavelet::Command),
    /// Fogmap generators (thesis ch. 10).
    #[command(subcommand)]
    Fogmap(fogmap::Command),
    /// Integral patches: exact segment integrals and the sampled tables (thesis 8.3.2.2).
    #[command(subcommand)]
    Patch(patch::Command),
    /// Fog rendering and per-ray optical depths (thesis ch. 8, 9, 11).
    #[command(subcommand)]
    Fog(fog::Command),
    /// Smoke: injection, voxelisation, propagation, rendering (thesis ch. 12).
    #[command(subcommand)]
    Smoke(smoke::Command),
    /// Compare an output against a reference, with tolerances.
    Diff(diff::Args),
    /// The error a faithful GPU port should expect: emulated storage precision against f64.
    Budget(budget::Args),
    /// Run time against error for one accuracy knob: CSV and PNG with the Pareto front.
    Sweep(sweep::Args),
    /// Reassemble the parts written by `--shard I/N` runs into the single run's output.
    Merge(merge::Args),
    /// Golden outputs: recompute and diff them, or rewrite them deliberately.
    #[command(subcommand)]
    Fixtures(fixtures::Command),
    /// Run the reference scenes end to end and print a report.
    Demo(demo::Args),
    /// Every algorithm at its extremes against independent references: a table of case, error,
    /// bound and verdict (exit 1 if any case fails).
    Stress(stress::Args),
}

/// The smallest upper limit of `--threads`; the limit is this or 4 × the available cores,
/// whichever is larger. Results do not depend on the thread count, so more threads than that
/// only cost memory (a stack each) and start-up time.
const MIN_THREAD_LIMIT: usize = 64;

/// The largest `--threads` accepted on this machine.
fn thread_limit() -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    MIN_THREAD_LIMIT.max(cores.saturating_mul(4))
}

pub fn main() -> ExitCode {
    let cli = Cli::parse();
    // every command but `fixtures` (which rewrites its golden files on purpose) and `stress`
    // (whose cases write, reread and rewrite their own scratch files) refuses an output that
    // names one of its inputs or one of its earlier outputs
    if !matches!(cli.command, Command::Fixtures(_) | Command::Stress(_)) {
        brume::io::track_run();
    }
    // Ctrl-C: remove the temporary files of writes in flight, then exit 130 (outputs are only
    // ever renamed into place whole, so nothing half-written is left behind)
    let _ = ctrlc::set_handler(|| {
        brume::io::remove_inflight_temporaries();
        std::process::exit(130);
    });
    if let Some(n) = cli.threads {
        let limit = thread_limit();
        if n > limit {
            eprintln!(
                "error: parameter `threads`: expected at most {limit} (4 × the {} available cores, or {MIN_THREAD_LIMIT}), got {n}",
                std::thread::available_parallelism().map_or(1, |c| c.get())
            );
            return ExitCode::from(2);
        }
        if let Err(e) = rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build_global()
        {
            eprintln!("error: cannot start {n} threads: {e}");
            return ExitCode::from(2);
        }
    }
    let g = Global { quiet: cli.quiet };
    let r = match cli.command {
        Command::Wavelet(c) => wavelet::run(c, g),
        Command::Fogmap(c) => fogmap::run(c, g),
        Command::Patch(c) => patch::run(c, g),
        Command::Fog(c) => fog::run(c, g),
        Command::Smoke(c) => smoke::run(c, g),
        Command::Diff(a) => diff::run(a, g),
        Command::Budget(a) => budget::run(a, g),
        Command::Sweep(a) => sweep::run(a, g),
        Command::Merge(a) => merge::run(a, g),
        Command::Fixtures(c) => fixtures::run(c, g),
        Command::Demo(a) => demo::run(a, g),
        Command::Stress(a) => stress::run(a, g),
    };
    // an interrupt that cancelled a write: the handler is exiting with 130, and so does this
    if brume::io::interrupted() {
        return ExitCode::from(130);
    }
    match r {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}
