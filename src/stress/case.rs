//! The stress suite's table: one [`Case`] per row, its [`Outcome`], the [`Report`] of a run and
//! its text and Markdown forms, and the NaN-aware error figures the cases use.

use crate::error::Error;

/// The outcome of one stress case (the `verdict` column of the table): a pass, a refusal as
/// documented, or a failure.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// Accepted and within the bound.
    Pass,
    /// Refused with an error naming what the documentation says it names.
    Refused,
    /// Wrong: outside the bound, non-finite, accepted where it should be refused, or refused
    /// with the wrong message.
    Fail,
}

impl Outcome {
    /// `pass`, `refused-as-documented` or `FAIL`.
    pub fn name(&self) -> &'static str {
        match self {
            Outcome::Pass => "pass",
            Outcome::Refused => "refused-as-documented",
            Outcome::Fail => "FAIL",
        }
    }
}

/// One row of the table.
#[derive(Clone, Debug, PartialEq)]
pub struct Case {
    /// The algorithm family (`bspline`, `wavelet periodic`, `fog exact`, ...).
    pub family: &'static str,
    /// What was run (parameters included).
    pub name: String,
    /// The measured error (NaN when the result was not finite; `None` for a refusal).
    pub error: Option<f64>,
    /// The stated bound the error is held to (`None` for a refusal).
    pub bound: Option<f64>,
    /// Whether the case passed, was refused as documented, or failed.
    pub outcome: Outcome,
    /// The reference used, or the refusal's message.
    pub note: String,
}

impl Case {
    /// A measured case: passes when `error` is finite (not NaN, not ∞) and `≤ bound`.
    pub fn measured(
        family: &'static str,
        name: impl Into<String>,
        error: f64,
        bound: f64,
        reference: impl Into<String>,
    ) -> Case {
        let ok = error.is_finite() && bound.is_finite() && error <= bound;
        Case {
            family,
            name: name.into(),
            error: Some(error),
            bound: Some(bound),
            outcome: if ok { Outcome::Pass } else { Outcome::Fail },
            note: reference.into(),
        }
    }

    /// A case that must be refused: passes (as `Refused`) when `result` is an error whose
    /// message contains every one of `names`; fails when it was accepted or named something else.
    pub fn refusal<T>(
        family: &'static str,
        name: impl Into<String>,
        result: Result<T, Error>,
        names: &[&str],
    ) -> Case {
        let (outcome, note) = match result {
            Ok(_) => (Outcome::Fail, "accepted; expected a refusal".to_string()),
            Err(e) => {
                let msg = e.to_string();
                if names.iter().all(|n| msg.contains(n)) {
                    (Outcome::Refused, msg)
                } else {
                    (
                        Outcome::Fail,
                        format!("refused without naming {names:?}: {msg}"),
                    )
                }
            }
        };
        Case {
            family,
            name: name.into(),
            error: None,
            bound: None,
            outcome,
            note,
        }
    }

    /// A case whose computation itself failed where it should have succeeded.
    pub fn unexpected(family: &'static str, name: impl Into<String>, e: &Error) -> Case {
        Case {
            family,
            name: name.into(),
            error: None,
            bound: None,
            outcome: Outcome::Fail,
            note: format!("refused unexpectedly: {e}"),
        }
    }
}

/// `|a − b| / scale`, NaN if any input is NaN or infinite (an error figure never reads a
/// non-finite result as small).
pub fn rel_err(a: f64, b: f64, scale: f64) -> f64 {
    if !(a.is_finite() && b.is_finite() && scale.is_finite()) {
        return f64::NAN;
    }
    if scale == 0.0 {
        return if a == b { 0.0 } else { f64::INFINITY };
    }
    (a - b).abs() / scale
}

/// The largest of the errors, NaN if any is NaN (see [`crate::wavelet::nan_max`]).
pub fn max_err(errors: impl IntoIterator<Item = f64>) -> f64 {
    errors
        .into_iter()
        .fold(0.0, |acc, e| crate::wavelet::nan_max(acc, e))
}

/// Which subset to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Extent {
    /// A bounded subset (every family, fewer sizes and orders): seconds.
    Quick,
    /// Every case: what `notes/stability.md` is generated from.
    Full,
}

/// The table of a run.
#[derive(Clone, Debug, Default)]
pub struct Report {
    pub cases: Vec<Case>,
}

impl Report {
    /// True when every case passed or was refused as documented.
    pub fn ok(&self) -> bool {
        self.cases.iter().all(|c| c.outcome != Outcome::Fail)
    }

    /// Counts of (pass, refused-as-documented, FAIL).
    pub fn counts(&self) -> (usize, usize, usize) {
        let n = |v: Outcome| self.cases.iter().filter(|c| c.outcome == v).count();
        (n(Outcome::Pass), n(Outcome::Refused), n(Outcome::Fail))
    }

    /// A plain-text table, one line per case.
    pub fn table(&self) -> String {
        let mut s = format!(
            "{:<18} {:<58} {:>10} {:>10}  {}\n",
            "family", "case", "error", "bound", "verdict"
        );
        for c in &self.cases {
            s += &format!(
                "{:<18} {:<58} {:>10} {:>10}  {}{}\n",
                c.family,
                c.name,
                fmt_opt(c.error),
                fmt_opt(c.bound),
                c.outcome.name(),
                if c.outcome == Outcome::Pass {
                    String::new()
                } else {
                    format!(" ({})", c.note)
                }
            );
        }
        let (p, r, f) = self.counts();
        s += &format!("{p} pass, {r} refused as documented, {f} FAIL\n");
        s
    }

    /// Per family: the number of cases, passes, refusals, failures, and the passing case with
    /// the largest error-to-bound ratio (how close the family comes to its bound), as Markdown.
    pub fn summary_markdown(&self) -> String {
        let mut s = String::from(
            "| family | cases | pass | refused as documented | FAIL | largest error / bound (case) |\n| --- | ---: | ---: | ---: | ---: | --- |\n",
        );
        let mut families: Vec<&'static str> = Vec::new();
        for c in &self.cases {
            if !families.contains(&c.family) {
                families.push(c.family);
            }
        }
        for f in families {
            let cs: Vec<&Case> = self.cases.iter().filter(|c| c.family == f).collect();
            let n = |v: Outcome| cs.iter().filter(|c| c.outcome == v).count();
            let worst = cs
                .iter()
                .filter(|c| c.outcome == Outcome::Pass)
                .filter_map(|c| match (c.error, c.bound) {
                    (Some(e), Some(b)) if b > 0.0 => Some((e / b, *c)),
                    _ => None,
                })
                .fold(None, |acc: Option<(f64, &Case)>, (r, c)| match acc {
                    Some((ra, _)) if ra >= r => acc,
                    _ => Some((r, c)),
                });
            let w = match worst {
                Some((r, c)) => format!(
                    "{r:.2} ({}: {} ≤ {})",
                    c.name.replace('|', "\\|"),
                    fmt_opt(c.error),
                    fmt_opt(c.bound)
                ),
                None => "-".into(),
            };
            s += &format!(
                "| {f} | {} | {} | {} | {} | {w} |\n",
                cs.len(),
                n(Outcome::Pass),
                n(Outcome::Refused),
                n(Outcome::Fail)
            );
        }
        s
    }

    /// The summary ([`Report::summary_markdown`]) and the whole table in Markdown, grouped by
    /// family, with the reference of each case.
    pub fn markdown(&self) -> String {
        let mut s = format!("## Summary\n\n{}\n## Cases\n", self.summary_markdown());
        let mut family = "";
        for c in &self.cases {
            if c.family != family {
                family = c.family;
                s += &format!(
                    "\n### {family}\n\n| case | error | bound | verdict | reference / message |\n| --- | ---: | ---: | --- | --- |\n"
                );
            }
            s += &format!(
                "| {} | {} | {} | {} | {} |\n",
                c.name.replace('|', "\\|"),
                fmt_opt(c.error),
                fmt_opt(c.bound),
                c.outcome.name(),
                c.note.replace('|', "\\|").replace('\n', " ")
            );
        }
        let (p, r, f) = self.counts();
        s += &format!("\n{p} pass, {r} refused as documented, {f} FAIL.\n");
        s
    }
}

fn fmt_opt(v: Option<f64>) -> String {
    match v {
        Some(x) => format!("{x:.2e}"),
        None => "-".into(),
    }
}
