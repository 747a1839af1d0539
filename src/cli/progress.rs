//! Progress display for long stages (indicatif), silent under `--quiet` or when stderr is not
//! a terminal. Loops over a known count (demo steps, budget runs, fixtures cases, sweep values,
//! table-error sizes) show a [`bar`]; single long library calls show a [`spinner`].
//!
//! Per-row progress inside library calls: the library knows nothing of indicatif; its long
//! renders take a plain `Option<&(dyn Fn() + Sync)>` hook ([`brume::image::Progress`]:
//! [`brume::fog::render::render`], [`brume::smoke::render::render`]) that the parallel row
//! loop calls after each finished row, from rayon workers in completion order. It only feeds
//! the bar, never the results, so outputs stay bit-identical whatever the thread count.

use super::global::Global;
use indicatif::{ProgressBar, ProgressStyle};
use std::time::Duration;

/// A spinner for a stage of unknown length; shows its name and elapsed time.
pub fn spinner(g: Global, name: &str) -> ProgressBar {
    if g.quiet {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new_spinner().with_style(
        ProgressStyle::with_template("{spinner} {msg} [{elapsed_precise}]")
            .expect("valid template"),
    );
    pb.set_message(name.to_string());
    pb.enable_steady_tick(Duration::from_millis(120));
    pb
}

/// A bar over `len` steps.
pub fn bar(g: Global, len: u64, name: &str) -> ProgressBar {
    if g.quiet {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(len).with_style(
        ProgressStyle::with_template(
            "{msg} [{bar:40}] {pos}/{len} [{elapsed_precise}<{eta_precise}]",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    pb.set_message(name.to_string());
    pb.enable_steady_tick(Duration::from_millis(250));
    pb
}

/// Prints `line` to stdout without tearing `pb` (also when `pb` is hidden).
pub fn println(pb: &ProgressBar, line: &str) {
    pb.suspend(|| println!("{line}"));
}
