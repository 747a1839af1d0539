//! The comparison report of an output against its reference (the `brume diff --json` document):
//! the [`Metrics`] of all elements and of each channel, and a pass / warn / fail verdict by
//! pass criteria modelled on OpenImageIO's `idiff`.
//!
//! # Criteria (a contract)
//! An element *fails* when it is over the [`Tolerance`] with the budget map ([`compare`]'s
//! definition: |a − b| > abs + rel·|b| + budget, gated by the ULP tolerance when one is given;
//! a NaN/Inf mismatch always fails). With `n` elements in all (every channel of every pixel: an
//! element is one value, where `idiff` counts pixels) and `f` failing elements:
//! - allowed failures `F = max(fail_count, ⌊fail_percent / 100 · n⌋)` (both default 0; `idiff`'s
//!   `-allowfailures` and `-failpercent`);
//! - the verdict is **fail** when `f > F`, or when some finite |a − b| exceeds `hard_fail`, or when
//!   `hard_fail` is given and there is a NaN/Inf mismatch (`idiff`'s `-hardfail`: an error beyond
//!   it fails whatever the allowance);
//! - otherwise, when a warning criterion is given, an element *warns* when it is a NaN/Inf
//!   mismatch or |a − b| > warn_abs + warn_rel·|b| (no budget map, no ULP gate), `w` elements
//!   in all; allowed warnings `W = ⌊warn_percent / 100 · n⌋`; the verdict is **warn** when
//!   `w > W` or some |a − b| exceeds `hard_warn` (`-warn`, `-warnpercent`, `-hardwarn`);
//! - otherwise **pass**.
//!
//! Without any of the new criteria the verdict is fail exactly when `within_tolerance` is false,
//! so the report's older keys keep their meaning. `idiff` compares `|a − b| > fail` and
//! separately a relative test; brume keeps its one limit abs + rel·|b| for both tiers.
//!
//! # JSON layout
//! The keys of [`DiffReport`] in order, with [`Metrics`]' keys flattened into the top level (all
//! elements together) and, for inputs with several channels, `channels` mapping each channel's
//! name to its own [`Metrics`]. `schema_version` ([`DIFF_SCHEMA_VERSION`]) changes only when a
//! key is removed or changes meaning; keys are only ever added.

use super::metrics::{compare, Metrics, Tolerance};
use crate::error::{Error, Result};
use crate::io::provenance::Provenance;
use crate::io::Field;
use serde::Serialize;

/// Version of the layout of the diff report ([`DiffReport`]).
pub const DIFF_SCHEMA_VERSION: u32 = 1;

/// The pass criteria of a comparison (see the module documentation for their meaning).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Criteria {
    /// The per-element failure threshold.
    #[serde(skip)]
    pub tolerance: Tolerance,
    /// Percentage (0–100) of the elements allowed to fail.
    pub fail_percent: Option<f64>,
    /// Number of elements allowed to fail.
    pub fail_count: Option<usize>,
    /// Any |a − b| above it fails, whatever the allowance.
    pub hard_fail: Option<f64>,
    /// Absolute warning threshold.
    pub warn_abs: Option<f64>,
    /// Relative warning threshold (times |b|).
    pub warn_rel: Option<f64>,
    /// Percentage (0–100) of the elements allowed to warn.
    pub warn_percent: Option<f64>,
    /// Any |a − b| above it warns.
    pub hard_warn: Option<f64>,
}

impl Criteria {
    /// Whether a warning criterion is given (the warning tier is evaluated).
    pub fn warns(&self) -> bool {
        self.warn_abs.is_some()
            || self.warn_rel.is_some()
            || self.warn_percent.is_some()
            || self.hard_warn.is_some()
    }

    /// Checks every threshold: finite and ≥ 0, percentages at most 100, a given PSNR peak > 0.
    ///
    /// # Errors
    /// [`Error::Parameter`] naming the first offending criterion (by its field name) and its
    /// value.
    pub fn validate(&self) -> Result<()> {
        let t = &self.tolerance;
        let check = |name: &str, v: Option<f64>, max: f64| -> Result<()> {
            match v {
                Some(x) if !(x.is_finite() && (0.0..=max).contains(&x)) => Err(Error::param(
                    name,
                    if max.is_finite() {
                        format!("a number in [0, {max}]")
                    } else {
                        "a finite number ≥ 0".to_string()
                    },
                    x,
                )),
                _ => Ok(()),
            }
        };
        let inf = f64::INFINITY;
        t.validate()?;
        check("fail_percent", self.fail_percent, 100.0)?;
        check("hard_fail", self.hard_fail, inf)?;
        check("warn_abs", self.warn_abs, inf)?;
        check("warn_rel", self.warn_rel, inf)?;
        check("warn_percent", self.warn_percent, 100.0)?;
        check("hard_warn", self.hard_warn, inf)?;
        if let Some(p) = t.peak {
            if !(p.is_finite() && p > 0.0) {
                return Err(Error::param("peak", "a finite number > 0", p));
            }
        }
        Ok(())
    }
}

/// The verdict of a comparison.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    Pass,
    Warn,
    Fail,
}

/// The criteria as applied: the given thresholds and the allowances they give for this input.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AppliedCriteria {
    #[serde(flatten)]
    pub given: Criteria,
    /// `F`: the number of failing elements allowed.
    pub allowed_failures: usize,
    /// `W`: the number of warning elements allowed (`None` without a warning criterion).
    pub allowed_warnings: Option<usize>,
}

/// What the report calls its inputs (paths as given, or names a caller chooses).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct InputNames {
    pub a: String,
    pub b: String,
    pub budget: Option<String>,
}

/// The report of [`diff_report`]; serialised, the `brume diff --json` document.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DiffReport {
    pub schema_version: u32,
    pub provenance: Provenance,
    /// The output under test.
    pub a: String,
    /// The reference.
    pub b: String,
    /// The inputs' shape (without the channel axis).
    pub shape: Vec<usize>,
    /// The per-element failure threshold.
    pub tolerance: Tolerance,
    /// The budget map's name, when one is used.
    pub budget: Option<String>,
    /// All elements together (every channel).
    #[serde(flatten)]
    pub all: Metrics,
    /// Channel the overall `max_abs` occurs in (inputs with several channels only).
    pub max_abs_channel: Option<String>,
    /// Per channel, in the inputs' order (inputs with several channels only).
    #[serde(serialize_with = "channels_as_map")]
    pub channels: Option<Vec<(String, Metrics)>>,
    /// Pass, warn or fail by [`AppliedCriteria`].
    pub verdict: Verdict,
    /// The verdict is not fail.
    pub passed: bool,
    pub criteria: AppliedCriteria,
    /// Elements over the warning threshold (`None` without a warning criterion).
    pub warn_count: Option<usize>,
    /// `warn_count / count`.
    pub warn_fraction: Option<f64>,
}

fn cols(f: &Field) -> Vec<&[f64]> {
    f.channels.iter().map(|c| c.1.as_slice()).collect()
}

fn channels_as_map<S: serde::Serializer>(
    channels: &Option<Vec<(String, Metrics)>>,
    s: S,
) -> std::result::Result<S::Ok, S::Error> {
    match channels {
        None => s.serialize_none(),
        Some(c) => s.collect_map(c.iter().map(|(n, m)| (n, m))),
    }
}

/// Checks a budget map: every value finite and ≥ 0.
///
/// # Errors
/// [`Error::NonFinite`] for a NaN or infinite value and [`Error::Parameter`] for a negative one,
/// both naming `what`, the channel and the element's C-order index over `shape`.
pub fn validate_budget(budget: &Field, what: &str) -> Result<()> {
    for (name, values) in &budget.channels {
        let label = if name.is_empty() {
            what.to_string()
        } else {
            format!("{what}, channel {name}")
        };
        for (i, &v) in values.iter().enumerate() {
            let index = crate::io::unravel(i, &budget.shape);
            if !v.is_finite() {
                return Err(Error::NonFinite {
                    what: label,
                    index,
                    value: v,
                });
            }
            if v < 0.0 {
                return Err(Error::param(
                    label,
                    "budget values ≥ 0",
                    format!("{v} at index {index:?}"),
                ));
            }
        }
    }
    Ok(())
}

/// Compares the output `a` against the reference `b` (same shape, same channel names in the
/// same order) under `criteria`, with an optional per-element budget map (one channel used for
/// every channel, or one channel per input channel, by name), and builds the report.
///
/// Deterministic: sequential sums in index order ([`compare`]), so a report is bit-identical
/// across runs and thread counts.
///
/// # Errors
/// [`Error::Shape`] when the shapes differ or the budget's shape is not the inputs';
/// [`Error::Unsupported`] when the channel names differ, or the budget has several channels and
/// lacks one of the inputs'; those of [`Criteria::validate`] and [`validate_budget`].
pub fn diff_report(
    a: &Field,
    b: &Field,
    budget: Option<&Field>,
    criteria: &Criteria,
    names: InputNames,
    provenance: Provenance,
) -> Result<DiffReport> {
    criteria.validate()?;
    if a.shape != b.shape {
        return Err(Error::Shape {
            what: format!("{} has shape {:?} but {}", names.a, a.shape, names.b),
            got: b.shape.clone(),
            expected: format!("{:?}", a.shape),
        });
    }
    if a.names() != b.names() {
        return Err(Error::Unsupported(format!(
            "{} has channels {:?} but {} has channels {:?}",
            names.a,
            a.names(),
            names.b,
            b.names()
        )));
    }
    let n: usize = a.shape.iter().product();
    for (f, what) in [(a, &names.a), (b, &names.b)] {
        if let Some(c) = f.channels.iter().find(|c| c.1.len() != n) {
            return Err(Error::Shape {
                what: format!("{what}: channel `{}`", c.0),
                got: vec![c.1.len()],
                expected: format!("{n} values (shape {:?})", f.shape),
            });
        }
    }
    let budget_name = names.budget.clone().unwrap_or_else(|| "budget".into());
    if let Some(f) = budget {
        if f.shape != a.shape || f.channels.iter().any(|c| c.1.len() != n) {
            return Err(Error::Shape {
                what: format!("budget {budget_name}"),
                got: f.shape.clone(),
                expected: format!("the inputs' shape {:?}", a.shape),
            });
        }
        if f.channels.len() > 1 {
            if let Some(c) = a.names().into_iter().find(|c| !f.names().contains(c)) {
                return Err(Error::Unsupported(format!(
                    "budget {budget_name} has no channel `{c}`"
                )));
            }
        }
        validate_budget(f, &format!("budget {budget_name}"))?;
    }
    let budget_for = |name: &str| -> Option<&[f64]> {
        let f = budget?;
        if f.channels.len() == 1 {
            return Some(&f.channels[0].1);
        }
        f.channels
            .iter()
            .find(|c| c.0 == name)
            .map(|c| c.1.as_slice())
    };
    let tol = &criteria.tolerance;
    let nc = a.channels.len();
    // all channels together: the channel is the last (fastest) axis
    let interleave = |cols: Vec<&[f64]>| -> Vec<f64> {
        let mut v = Vec::with_capacity(n * nc);
        for i in 0..n {
            for c in &cols {
                v.push(c[i]);
            }
        }
        v
    };
    let (all_a, all_b, all_budget, shape_all) = if nc == 1 {
        (
            a.channels[0].1.clone(),
            b.channels[0].1.clone(),
            budget_for(&a.channels[0].0).map(<[f64]>::to_vec),
            a.shape.clone(),
        )
    } else {
        let mut s = a.shape.clone();
        s.push(nc);
        let bud = budget.map(|_| {
            interleave(
                a.channels
                    .iter()
                    .map(|c| budget_for(&c.0).expect("checked above"))
                    .collect(),
            )
        });
        (interleave(cols(a)), interleave(cols(b)), bud, s)
    };
    let mut all = compare(&all_a, &all_b, &shape_all, tol, all_budget.as_deref());
    let (max_abs_channel, channels) = if nc == 1 {
        (None, None)
    } else {
        let ch = all.max_abs_index.pop().map(|c| a.channels[c].0.clone());
        let per = a
            .channels
            .iter()
            .zip(&b.channels)
            .map(|(ca, cb)| {
                (
                    ca.0.clone(),
                    compare(&ca.1, &cb.1, &a.shape, tol, budget_for(&ca.0)),
                )
            })
            .collect();
        (ch, Some(per))
    };
    let count = all.count;
    let share = |p: Option<f64>| (p.unwrap_or(0.0) / 100.0 * count as f64).floor() as usize;
    let allowed_failures = criteria
        .fail_count
        .unwrap_or(0)
        .max(share(criteria.fail_percent));
    let max_abs = all.max_abs.unwrap_or(0.0);
    let failed = all.over_tolerance_count > allowed_failures
        || criteria
            .hard_fail
            .is_some_and(|h| max_abs > h || all.nan_mismatch_count > 0);
    let (warn_count, allowed_warnings) = if criteria.warns() {
        let warn_tol = Tolerance {
            abs: criteria.warn_abs.unwrap_or(0.0),
            rel: criteria.warn_rel.unwrap_or(0.0),
            ulps: None,
            peak: None,
        };
        let w = compare(&all_a, &all_b, &shape_all, &warn_tol, None).over_tolerance_count;
        (Some(w), Some(share(criteria.warn_percent)))
    } else {
        (None, None)
    };
    let warned = match (warn_count, allowed_warnings) {
        (Some(w), Some(allowed)) => w > allowed || criteria.hard_warn.is_some_and(|h| max_abs > h),
        _ => false,
    };
    let verdict = if failed {
        Verdict::Fail
    } else if warned {
        Verdict::Warn
    } else {
        Verdict::Pass
    };
    Ok(DiffReport {
        schema_version: DIFF_SCHEMA_VERSION,
        provenance,
        a: names.a,
        b: names.b,
        shape: a.shape.clone(),
        tolerance: tol.clone(),
        budget: budget.map(|_| budget_name),
        all,
        max_abs_channel,
        channels,
        verdict,
        passed: verdict != Verdict::Fail,
        criteria: AppliedCriteria {
            given: criteria.clone(),
            allowed_failures,
            allowed_warnings,
        },
        warn_count,
        warn_fraction: warn_count.map(|w| {
            if count > 0 {
                w as f64 / count as f64
            } else {
                0.0
            }
        }),
    })
}

/// Per-element differences of `a` against `b` for a difference image, channel by channel:
/// `a − b` when `signed`, else |a − b|. Non-finite where either value is (NaN − NaN is NaN,
/// as in the inputs). Callers check that the shapes and channels agree.
pub fn differences(a: &Field, b: &Field, signed: bool) -> Vec<(String, Vec<f64>)> {
    a.channels
        .iter()
        .zip(&b.channels)
        .map(|(ca, cb)| {
            let d =
                ca.1.iter()
                    .zip(&cb.1)
                    .map(|(x, y)| if signed { x - y } else { (x - y).abs() })
                    .collect();
            (ca.0.clone(), d)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field(shape: &[usize], channels: &[(&str, &[f64])]) -> Field {
        Field {
            shape: shape.to_vec(),
            channels: channels
                .iter()
                .map(|(n, v)| (n.to_string(), v.to_vec()))
                .collect(),
        }
    }

    fn report(a: &Field, b: &Field, c: &Criteria) -> DiffReport {
        diff_report(
            a,
            b,
            None,
            c,
            InputNames::default(),
            Provenance::new::<&str>(&[]),
        )
        .unwrap()
    }

    /// Reference: the verdicts worked out by hand from idiff's rules for ten elements of which
    /// three differ, by 0.5, 0.2 and 0.05.
    #[test]
    fn verdicts_follow_the_idiff_rules() {
        let b = [0.0; 10];
        let mut a = [0.0; 10];
        a[1] = 0.5;
        a[4] = 0.2;
        a[7] = 0.05;
        let (fa, fb) = (field(&[10], &[("", &a)]), field(&[10], &[("", &b)]));
        let tol = |abs| Tolerance {
            abs,
            ..Default::default()
        };
        let crit = |abs| Criteria {
            tolerance: tol(abs),
            ..Default::default()
        };
        // no allowance: over abs 0.1 are two elements → fail
        let r = report(&fa, &fb, &crit(0.1));
        assert_eq!((r.verdict, r.all.over_tolerance_count), (Verdict::Fail, 2));
        assert!(!r.passed);
        // 20 % of 10 = 2 allowed → pass; 19 % → ⌊1.9⌋ = 1 allowed → fail
        let mut c = crit(0.1);
        c.fail_percent = Some(20.0);
        assert_eq!(report(&fa, &fb, &c).verdict, Verdict::Pass);
        assert_eq!(report(&fa, &fb, &c).criteria.allowed_failures, 2);
        c.fail_percent = Some(19.0);
        assert_eq!(report(&fa, &fb, &c).verdict, Verdict::Fail);
        // a count allowance: the larger of the two applies
        c.fail_count = Some(2);
        assert_eq!(report(&fa, &fb, &c).verdict, Verdict::Pass);
        // hard fail beats the allowance: 0.5 > 0.4
        c.hard_fail = Some(0.4);
        assert_eq!(report(&fa, &fb, &c).verdict, Verdict::Fail);
        c.hard_fail = Some(0.5);
        assert_eq!(report(&fa, &fb, &c).verdict, Verdict::Pass);
        // the warning tier: within abs 1 nothing fails; over warn 0.1 two elements warn
        let mut w = crit(1.0);
        w.warn_abs = Some(0.1);
        let r = report(&fa, &fb, &w);
        assert_eq!((r.verdict, r.warn_count), (Verdict::Warn, Some(2)));
        assert!(r.passed);
        assert_eq!(r.warn_fraction, Some(0.2));
        w.warn_percent = Some(20.0);
        assert_eq!(report(&fa, &fb, &w).verdict, Verdict::Pass);
        w.hard_warn = Some(0.3);
        assert_eq!(report(&fa, &fb, &w).verdict, Verdict::Warn);
        // relative warning threshold against |b| = 0: only the absolute part counts
        let mut wr = crit(1.0);
        wr.warn_rel = Some(10.0);
        assert_eq!(report(&fa, &fb, &wr).warn_count, Some(3));
        // without warning criteria the tier is off
        let r = report(&fa, &fb, &crit(1.0));
        assert_eq!((r.verdict, r.warn_count), (Verdict::Pass, None));
    }

    #[test]
    fn nan_mismatches_fail_under_a_hard_limit() {
        let a = field(&[2], &[("", &[f64::NAN, 1.0])]);
        let b = field(&[2], &[("", &[0.0, 1.0])]);
        let mut c = Criteria {
            fail_count: Some(1),
            ..Default::default()
        };
        assert_eq!(report(&a, &b, &c).verdict, Verdict::Pass);
        c.hard_fail = Some(1e9);
        assert_eq!(report(&a, &b, &c).verdict, Verdict::Fail);
    }

    #[test]
    fn invalid_criteria_and_budgets_are_named() {
        let a = field(&[2, 2], &[("", &[0.0; 4])]);
        let bad = Criteria {
            fail_percent: Some(101.0),
            ..Default::default()
        };
        let e = diff_report(
            &a,
            &a,
            None,
            &bad,
            InputNames::default(),
            Provenance::new::<&str>(&[]),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("fail_percent") && e.contains("101"), "{e}");
        let nan = Criteria {
            tolerance: Tolerance {
                abs: f64::NAN,
                ..Default::default()
            },
            ..Default::default()
        };
        assert!(nan.validate().unwrap_err().to_string().contains("`abs`"));
        let bud = field(&[2, 2], &[("", &[0.0, 0.0, 0.0, -1.0])]);
        let e = validate_budget(&bud, "budget m.npy")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("[1, 1]") && e.contains("-1") && e.contains("m.npy"),
            "{e}"
        );
        let bud = field(&[2, 2], &[("", &[0.0, f64::NAN, 0.0, 0.0])]);
        let e = validate_budget(&bud, "budget").unwrap_err().to_string();
        assert!(e.contains("[0, 1]") && e.contains("NaN"), "{e}");
    }

    #[test]
    fn differences_signed_and_absolute() {
        let a = field(&[2], &[("R", &[1.0, 2.0])]);
        let b = field(&[2], &[("R", &[1.5, 1.0])]);
        assert_eq!(differences(&a, &b, true)[0].1, vec![-0.5, 1.0]);
        assert_eq!(differences(&a, &b, false)[0].1, vec![0.5, 1.0]);
    }
}
