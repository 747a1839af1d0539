//! Wall-clock timing of a sweep's runs.

use crate::error::Result;
use std::time::Instant;

/// The median of the wall times of `repeats` runs of `f`, and the output of the last run (every
/// run computes the same bits); `on_run` is called after each run, outside the timed interval.
/// Stops at the first error.
///
/// # Panics
/// If `repeats` is 0.
///
/// # Errors
/// The first error of `f` (the runs after it are not made).
pub fn timed<T>(
    repeats: usize,
    on_run: &mut dyn FnMut(),
    mut f: impl FnMut() -> Result<T>,
) -> Result<(T, f64)> {
    assert!(repeats >= 1, "timed: repeats ≥ 1");
    let mut times = Vec::with_capacity(repeats);
    let mut out = None;
    for _ in 0..repeats {
        let t = Instant::now();
        let v = f()?;
        times.push(t.elapsed().as_secs_f64());
        out = Some(v);
        on_run();
    }
    times.sort_by(f64::total_cmp);
    let n = times.len();
    let med = if n % 2 == 1 {
        times[n / 2]
    } else {
        0.5 * (times[n / 2 - 1] + times[n / 2])
    };
    Ok((out.expect("repeats ≥ 1"), med))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `timed` runs `f` `repeats` times, calls `on_run` once per run (the sweep's progress bar
    /// counts values × repeats), returns the last output, and stops at the first error.
    #[test]
    fn timed_calls_on_run_once_per_repeat() {
        let mut ticks = 0;
        let mut calls = 0;
        let (v, secs) = timed(3, &mut || ticks += 1, || {
            calls += 1;
            Ok(calls)
        })
        .unwrap();
        assert_eq!((v, calls, ticks), (3, 3, 3));
        assert!(secs >= 0.0);
        let r: Result<((), f64)> = timed(2, &mut || ticks += 1, || {
            Err(crate::Error::Unsupported("no".into()))
        });
        assert!(r.is_err());
        assert_eq!(ticks, 3);
    }
}
