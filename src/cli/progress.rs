//! Progress display for long stages (indicatif), silent under `--quiet` or when stderr is not
//! a terminal.

use super::Global;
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
