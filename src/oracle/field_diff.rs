//! Comparing two fields (images or arrays) channel by channel and as a whole, and the JSON report
//! of the comparison (`brume diff --json` and Python's `brume.compare` write the same one).

use super::metrics::{compare, Metrics, Tolerance};
use crate::error::{Error, Result};
use crate::io::Field;
use serde::Serialize;
use std::path::Path;

/// Version of the report's layout ([`DiffReport`]).
pub const DIFF_SCHEMA_VERSION: u32 = 1;

/// The comparison of an output `a` against a reference `b`.
#[derive(Clone, Debug, PartialEq)]
pub struct FieldDiff {
    /// All elements of all channels together (channel the last, fastest axis).
    pub all: Metrics,
    /// Channel the overall `max_abs` occurs in (several channels only).
    pub max_abs_channel: Option<String>,
    /// Each channel on its own, in file order (several channels only).
    pub channels: Option<Vec<(String, Metrics)>>,
}

/// Compares `a` against the reference `b` under `tol`, with an optional per-element `budget`
/// map (one channel for all, or one channel per channel name) added to `abs + rel·|b|`.
///
/// `names` are how the messages call `a`, `b` and the budget (file paths for files).
///
/// # Errors
/// [`Error::Unsupported`] when the fields cannot be compared: shapes or channel names differ, the
/// budget's shape differs, or a multi-channel budget lacks one of the inputs' channels.
pub fn diff_fields(
    a: &Field,
    b: &Field,
    tol: &Tolerance,
    budget: Option<&Field>,
    names: [&str; 3],
) -> Result<FieldDiff> {
    let [a_name, b_name, budget_name] = names;
    if a.shape != b.shape {
        return Err(Error::Unsupported(format!(
            "{a_name} has shape {:?} but {b_name} has shape {:?}",
            a.shape, b.shape
        )));
    }
    if a.names() != b.names() {
        return Err(Error::Unsupported(format!(
            "{a_name} has channels {:?} but {b_name} has channels {:?}",
            a.names(),
            b.names()
        )));
    }
    if let Some(f) = budget {
        if f.shape != a.shape {
            return Err(Error::Unsupported(format!(
                "budget {budget_name} has shape {:?}, the inputs {:?}",
                f.shape, a.shape
            )));
        }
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
    if let Some(f) = budget {
        if f.channels.len() > 1 {
            if let Some(n) = a.names().into_iter().find(|n| budget_for(n).is_none()) {
                return Err(Error::Unsupported(format!(
                    "budget map has no channel `{n}`"
                )));
            }
        }
    }
    let nc = a.channels.len();
    let n: usize = a.shape.iter().product();
    let interleave = |f: &Field| -> Vec<f64> {
        let mut v = Vec::with_capacity(n * nc);
        for i in 0..n {
            for c in &f.channels {
                v.push(c.1[i]);
            }
        }
        v
    };
    if nc == 1 {
        let all = compare(
            &a.channels[0].1,
            &b.channels[0].1,
            &a.shape,
            tol,
            budget_for(&a.channels[0].0),
        );
        return Ok(FieldDiff {
            all,
            max_abs_channel: None,
            channels: None,
        });
    }
    let mut shape_c = a.shape.clone();
    shape_c.push(nc);
    let bud = budget.map(|_| {
        let mut v = Vec::with_capacity(n * nc);
        for i in 0..n {
            for c in &a.channels {
                v.push(budget_for(&c.0).expect("checked above")[i]);
            }
        }
        v
    });
    let mut all = compare(
        &interleave(a),
        &interleave(b),
        &shape_c,
        tol,
        bud.as_deref(),
    );
    let ch = all.max_abs_index.pop().map(|c| a.channels[c].0.clone());
    let per: Vec<(String, Metrics)> = a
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
    Ok(FieldDiff {
        all,
        max_abs_channel: ch,
        channels: Some(per),
    })
}

/// The JSON report of a comparison: `schema_version`, the inputs (`a`, `b`, `budget`: file paths,
/// `null` for in-memory data), `shape`, `tolerance`, the overall [`Metrics`] flattened,
/// `max_abs_channel` and the per-channel metrics `channels` (several channels only).
#[derive(Serialize)]
pub struct DiffReport<'a> {
    pub schema_version: u32,
    pub a: Option<&'a Path>,
    pub b: Option<&'a Path>,
    pub shape: &'a [usize],
    pub tolerance: &'a Tolerance,
    pub budget: Option<&'a Path>,
    #[serde(flatten)]
    pub all: &'a Metrics,
    pub max_abs_channel: Option<&'a str>,
    pub channels: Option<serde_json::Map<String, serde_json::Value>>,
}

impl FieldDiff {
    /// The report of this comparison of fields of `shape` under `tol`.
    pub fn report<'a>(
        &'a self,
        paths: [Option<&'a Path>; 3],
        shape: &'a [usize],
        tol: &'a Tolerance,
    ) -> DiffReport<'a> {
        let channels = self.channels.as_ref().map(|per| {
            per.iter()
                .map(|(n, m)| {
                    (
                        n.clone(),
                        serde_json::to_value(m).expect("metrics serialise"),
                    )
                })
                .collect()
        });
        DiffReport {
            schema_version: DIFF_SCHEMA_VERSION,
            a: paths[0],
            b: paths[1],
            shape,
            tolerance: tol,
            budget: paths[2],
            all: &self.all,
            max_abs_channel: self.max_abs_channel.as_deref(),
            channels,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field(shape: Vec<usize>, ch: &[(&str, Vec<f64>)]) -> Field {
        Field {
            shape,
            channels: ch.iter().map(|(n, v)| (n.to_string(), v.clone())).collect(),
        }
    }

    /// Reference: max |Δ| and its channel read off by hand.
    #[test]
    fn two_channels_locate_the_max_and_refuse_mismatches() {
        let a = field(vec![2], &[("R", vec![1.0, 2.0]), ("G", vec![0.0, 5.0])]);
        let b = field(vec![2], &[("R", vec![1.0, 2.5]), ("G", vec![0.0, 4.0])]);
        let tol = Tolerance {
            abs: 0.0,
            rel: 0.0,
            ulps: None,
            peak: None,
        };
        let d = diff_fields(&a, &b, &tol, None, ["a", "b", ""]).unwrap();
        assert_eq!(d.all.max_abs, Some(1.0));
        assert_eq!(d.max_abs_channel.as_deref(), Some("G"));
        let per = d.channels.unwrap();
        assert_eq!(per[0].1.max_abs, Some(0.5));
        let c = field(vec![3], &[("R", vec![0.0; 3]), ("G", vec![0.0; 3])]);
        let e = diff_fields(&a, &c, &tol, None, ["x.exr", "y.exr", ""]).unwrap_err();
        assert_eq!(e.to_string(), "x.exr has shape [2] but y.exr has shape [3]");
        let bud = field(vec![2], &[("R", vec![1.0; 2]), ("B", vec![1.0; 2])]);
        let e = diff_fields(&a, &b, &tol, Some(&bud), ["a", "b", "m"]).unwrap_err();
        assert_eq!(e.to_string(), "budget map has no channel `G`");
    }
}
