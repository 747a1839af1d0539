//! Error budgets: the error a faithful GPU implementation should expect, measured by running an
//! as-stated kernel in emulated GPU arithmetic ([`crate::real::Gpu32`], f16 storage, hardware
//! filtering) against the same kernel in f64.
//!
//! The per-element tolerance map is `safety × max over runs |emulated − f64|`, so `brume diff
//! --budget MAP` accepts a GPU output that errs no more than the worst emulated configuration
//! (times the safety factor) at every element.

use super::metrics::{compare, Metrics, Tolerance};
use serde::Serialize;

/// One emulated run of a kernel: its configuration's name and its outputs.
#[derive(Clone, Debug)]
pub struct EmulatedRun {
    pub name: String,
    pub values: Vec<f64>,
}

/// A measured budget.
#[derive(Clone, Debug, Serialize)]
pub struct Budget {
    /// Safety factor applied to the map.
    pub safety: f64,
    /// Per-element tolerance (same layout as the outputs).
    #[serde(skip)]
    pub map: Vec<f64>,
    /// Each configuration's metrics against the f64 run.
    pub runs: Vec<(String, Metrics)>,
}

/// Builds the budget of `runs` against the f64 `reference`, C-order over `shape`. Runs whose
/// length differs from the reference's are a caller error.
pub fn measure(reference: &[f64], shape: &[usize], runs: &[EmulatedRun], safety: f64) -> Budget {
    let mut map = vec![0.0f64; reference.len()];
    let mut out = Vec::with_capacity(runs.len());
    for r in runs {
        assert_eq!(
            r.values.len(),
            reference.len(),
            "budget: run {} has the wrong length",
            r.name
        );
        for (m, (&v, &b)) in map.iter_mut().zip(r.values.iter().zip(reference)) {
            let d = (v - b).abs();
            *m = if d.is_nan() { f64::INFINITY } else { m.max(d) };
        }
        out.push((
            r.name.clone(),
            compare(&r.values, reference, shape, &Tolerance::default(), None),
        ));
    }
    for m in &mut map {
        *m *= safety;
    }
    Budget {
        safety,
        map,
        runs: out,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn map_is_the_scaled_worst_run() {
        let reference = [1.0, 2.0, 3.0];
        let runs = [
            EmulatedRun {
                name: "a".into(),
                values: vec![1.5, 2.0, 2.0],
            },
            EmulatedRun {
                name: "b".into(),
                values: vec![1.0, 2.25, 3.5],
            },
        ];
        let b = measure(&reference, &[3], &runs, 2.0);
        assert_eq!(b.map, vec![1.0, 0.5, 2.0]);
        assert_eq!(b.runs[0].1.max_abs, Some(1.0));
        assert_eq!(b.runs[1].1.max_abs_index, vec![2]);
        // a diff against the reference with this map is within tolerance for both runs
        for r in &runs {
            assert!(
                compare(
                    &r.values,
                    &reference,
                    &[3],
                    &Tolerance::default(),
                    Some(&b.map)
                )
                .within_tolerance
            );
        }
    }
}
