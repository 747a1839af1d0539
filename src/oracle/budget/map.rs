//! The budget map: the per-element tolerance measured from emulated runs against the f64
//! reference.

use crate::error::{Error, Result};
use crate::oracle::metrics::{compare, Metrics, Tolerance};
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
    /// The relative floor (the largest relative L2 error among the runs; 0 without runs).
    pub rel_floor: f64,
    /// Per-element tolerance (same layout as the outputs).
    #[serde(skip)]
    pub map: Vec<f64>,
    /// Each configuration's metrics against the f64 run.
    pub runs: Vec<(String, Metrics)>,
}

/// Checks a requested budget's safety factor: finite and ≥ 1 (a budget no tighter than the
/// worst emulated error), as `budget` requests take it; [`measure`] itself accepts any finite
/// factor ≥ 0.
///
/// # Errors
/// [`Error::Parameter`] (`safety`) otherwise.
pub fn check_safety(safety: f64) -> Result<()> {
    if !(safety >= 1.0 && safety.is_finite()) {
        return Err(Error::param("safety", "a finite number ≥ 1", safety));
    }
    Ok(())
}

/// Builds the budget of `runs` against the f64 `reference`, C-order over `shape`.
///
/// Every tolerance of the map is finite: a budget that would be infinite (a NaN or infinite
/// reference or run value, or a difference that overflows once scaled by `safety`) would pass
/// anything, so it is refused instead.
///
/// # Errors
/// [`Error::Parameter`] for a `safety` that is not finite and ≥ 0; [`Error::NonFinite`] naming
/// the first element whose tolerance would be infinite or NaN, with the runs' values there in
/// `what`.
///
/// # Panics
/// If a run's length differs from the reference's.
pub fn measure(
    reference: &[f64],
    shape: &[usize],
    runs: &[EmulatedRun],
    safety: f64,
) -> Result<Budget> {
    if !(safety.is_finite() && safety >= 0.0) {
        return Err(Error::param("safety", "a finite number ≥ 0", safety));
    }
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
    let rel_floor = out.iter().filter_map(|(_, m)| m.rel_l2).fold(0.0, f64::max);
    for (m, &b) in map.iter_mut().zip(reference) {
        *m = safety * m.max(rel_floor * b.abs());
    }
    if let Some(i) = map.iter().position(|m| !m.is_finite()) {
        let values: Vec<String> = runs
            .iter()
            .map(|r| format!("{} = {:e}", r.name, r.values[i]))
            .collect();
        return Err(Error::NonFinite {
            what: format!(
                "budget tolerance (an infinite budget would pass anything; f64 reference = {:e}, {}, safety {safety}, relative floor {rel_floor:e})",
                reference[i],
                values.join(", ")
            ),
            index: crate::io::unravel(i, shape),
            value: map[i],
        });
    }
    Ok(Budget {
        safety,
        rel_floor,
        map,
        runs: out,
    })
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
        let b = measure(&reference, &[3], &runs, 2.0).unwrap();
        // relative L2: a = √(0.25 + 0 + 1)/√14, b = √(0 + 0.0625 + 0.25)/√14; the floor is a's
        let floor = (1.25f64 / 14.0).sqrt();
        assert_eq!(b.rel_floor, floor);
        // worst |Δ| per element: 0.5, 0.25, 1.0; floor·|ref|: 0.299, 0.598, 0.896
        assert_eq!(b.map, vec![1.0, 2.0 * (floor * 2.0), 2.0]);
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

    #[test]
    fn an_infinite_budget_is_refused() {
        let reference = [1.0, 2.0];
        let nan_run = [EmulatedRun {
            name: "f16".into(),
            values: vec![1.0, f64::NAN],
        }];
        let e = measure(&reference, &[2], &nan_run, 2.0).unwrap_err();
        match &e {
            Error::NonFinite { index, value, .. } => {
                assert_eq!(index, &vec![1]);
                assert!(value.is_infinite());
            }
            other => panic!("{other}"),
        }
        // overflow once scaled: |Δ| = 1e308 times safety 4 is inf in f64
        let big = [EmulatedRun {
            name: "f32".into(),
            values: vec![1.0, -1e308 + 2.0],
        }];
        assert!(measure(&reference, &[2], &big, 4.0).is_err());
        assert!(measure(&reference, &[2], &[], f64::NAN).is_err());
    }
}
