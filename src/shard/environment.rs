//! A [`Shard`] from the index variables a batch engine sets in each task's environment, read
//! only when the caller asks for it (the command line's `auto`), never by default:
//!
//! | engine | index | count |
//! | --- | --- | --- |
//! | Slurm job array | `SLURM_ARRAY_TASK_ID` − `SLURM_ARRAY_TASK_MIN` (0 when unset), divided by `SLURM_ARRAY_TASK_STEP` when set | `SLURM_ARRAY_TASK_COUNT` |
//! | Kubernetes Indexed Job | `JOB_COMPLETION_INDEX` | [`SHARD_COUNT_VARIABLE`] (the Job's `completions`; Kubernetes sets no count variable) |
//! | any other | `BRUME_SHARD_INDEX` | [`SHARD_COUNT_VARIABLE`] |

use super::partition::Shard;
use crate::error::{Error, Result};

/// The variable holding the shard count where the engine sets none (a Kubernetes Indexed Job:
/// set it to the Job's `completions`).
pub const SHARD_COUNT_VARIABLE: &str = "BRUME_SHARD_COUNT";

/// The variable holding the shard index for an engine that is neither Slurm nor Kubernetes.
pub const SHARD_INDEX_VARIABLE: &str = "BRUME_SHARD_INDEX";

/// A non-negative integer from variable `name`, naming it when it is not one.
fn integer(get: &impl Fn(&str) -> Option<String>, name: &str) -> Result<Option<usize>> {
    match get(name) {
        None => Ok(None),
        Some(v) => v
            .trim()
            .parse::<usize>()
            .map(Some)
            .map_err(|_| Error::param(name, "a non-negative integer", format!("`{v}`"))),
    }
}

/// The required integer variable `name` (set by the engine beside `because`).
fn required(get: &impl Fn(&str) -> Option<String>, name: &str, because: &str) -> Result<usize> {
    integer(get, name)?.ok_or_else(|| {
        Error::param(
            name,
            format!("a shard count (set with {because})"),
            "nothing (the variable is not set)",
        )
    })
}

/// The shard this task is, from the batch engine's variables read through `get` (for a
/// process, `|k| std::env::var(k).ok()`); the table in this module's documentation.
///
/// # Errors
/// [`Error::Parameter`] naming the variable: none of `SLURM_ARRAY_TASK_ID`,
/// `JOB_COMPLETION_INDEX`, `BRUME_SHARD_INDEX` set, or more than one of them; a value that is
/// not a non-negative integer; a missing count (`SLURM_ARRAY_TASK_COUNT`, or
/// [`SHARD_COUNT_VARIABLE`] beside the other two); an index outside `0..count` (then the
/// message names the variables it came from).
pub fn from_environment(get: impl Fn(&str) -> Option<String>) -> Result<Shard> {
    let slurm = integer(&get, "SLURM_ARRAY_TASK_ID")?;
    let k8s = integer(&get, "JOB_COMPLETION_INDEX")?;
    let own = integer(&get, SHARD_INDEX_VARIABLE)?;
    let set: Vec<&str> = [
        (slurm.is_some(), "SLURM_ARRAY_TASK_ID"),
        (k8s.is_some(), "JOB_COMPLETION_INDEX"),
        (own.is_some(), SHARD_INDEX_VARIABLE),
    ]
    .iter()
    .filter(|(s, _)| *s)
    .map(|(_, n)| *n)
    .collect();
    if set.len() > 1 {
        return Err(Error::param(
            set.join(", "),
            "the index variable of one batch engine only",
            "several set",
        ));
    }
    let (index, count, from) = if let Some(id) = slurm {
        let count = required(&get, "SLURM_ARRAY_TASK_COUNT", "SLURM_ARRAY_TASK_ID")?;
        let min = integer(&get, "SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
        let step = integer(&get, "SLURM_ARRAY_TASK_STEP")?.unwrap_or(1).max(1);
        if id < min || (id - min) % step != 0 {
            return Err(Error::param(
                "SLURM_ARRAY_TASK_ID",
                format!("SLURM_ARRAY_TASK_MIN ({min}) plus a multiple of SLURM_ARRAY_TASK_STEP ({step})"),
                id,
            ));
        }
        (
            (id - min) / step,
            count,
            "SLURM_ARRAY_TASK_ID, SLURM_ARRAY_TASK_MIN, SLURM_ARRAY_TASK_STEP and SLURM_ARRAY_TASK_COUNT",
        )
    } else if let Some(i) = k8s {
        let count = required(
            &get,
            SHARD_COUNT_VARIABLE,
            "JOB_COMPLETION_INDEX: the Job's completions",
        )?;
        (i, count, "JOB_COMPLETION_INDEX and BRUME_SHARD_COUNT")
    } else if let Some(i) = own {
        let count = required(&get, SHARD_COUNT_VARIABLE, SHARD_INDEX_VARIABLE)?;
        (i, count, "BRUME_SHARD_INDEX and BRUME_SHARD_COUNT")
    } else {
        return Err(Error::param(
            "SLURM_ARRAY_TASK_ID, JOB_COMPLETION_INDEX or BRUME_SHARD_INDEX",
            "one of them set by the batch engine (a Slurm job array, a Kubernetes Indexed Job \
             with BRUME_SHARD_COUNT, or BRUME_SHARD_INDEX with BRUME_SHARD_COUNT)",
            "none set",
        ));
    };
    Shard::new(index, count).map_err(|_| {
        Error::param(
            from,
            "an index below the count",
            format!("index {index} of count {count}"),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn env(pairs: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
        let m: HashMap<String, String> = pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        move |k| m.get(k).cloned()
    }

    #[test]
    fn slurm_kubernetes_and_own_variables() {
        let s = |p: &[(&str, &str)]| from_environment(env(p));
        assert_eq!(
            s(&[
                ("SLURM_ARRAY_TASK_ID", "3"),
                ("SLURM_ARRAY_TASK_COUNT", "8")
            ])
            .unwrap(),
            Shard { index: 3, count: 8 }
        );
        // --array=1-8: ids 1..=8, min 1
        assert_eq!(
            s(&[
                ("SLURM_ARRAY_TASK_ID", "8"),
                ("SLURM_ARRAY_TASK_MIN", "1"),
                ("SLURM_ARRAY_TASK_COUNT", "8")
            ])
            .unwrap(),
            Shard { index: 7, count: 8 }
        );
        // --array=10-16:2: ids 10, 12, 14, 16
        assert_eq!(
            s(&[
                ("SLURM_ARRAY_TASK_ID", "14"),
                ("SLURM_ARRAY_TASK_MIN", "10"),
                ("SLURM_ARRAY_TASK_STEP", "2"),
                ("SLURM_ARRAY_TASK_COUNT", "4")
            ])
            .unwrap(),
            Shard { index: 2, count: 4 }
        );
        assert_eq!(
            s(&[("JOB_COMPLETION_INDEX", "0"), ("BRUME_SHARD_COUNT", "2")]).unwrap(),
            Shard { index: 0, count: 2 }
        );
        assert_eq!(
            s(&[("BRUME_SHARD_INDEX", "4"), ("BRUME_SHARD_COUNT", "5")]).unwrap(),
            Shard { index: 4, count: 5 }
        );
    }

    #[test]
    fn refusals_name_the_variable() {
        let e = |p: &[(&str, &str)]| from_environment(env(p)).unwrap_err().to_string();
        assert!(e(&[]).contains("SLURM_ARRAY_TASK_ID, JOB_COMPLETION_INDEX"));
        assert!(e(&[("JOB_COMPLETION_INDEX", "1")]).contains("`BRUME_SHARD_COUNT`"));
        assert!(e(&[("SLURM_ARRAY_TASK_ID", "1")]).contains("`SLURM_ARRAY_TASK_COUNT`"));
        assert!(e(&[
            ("SLURM_ARRAY_TASK_ID", "x"),
            ("SLURM_ARRAY_TASK_COUNT", "2")
        ])
        .contains("`SLURM_ARRAY_TASK_ID`"));
        assert!(e(&[
            ("SLURM_ARRAY_TASK_ID", "2"),
            ("SLURM_ARRAY_TASK_COUNT", "2")
        ])
        .contains("index 2 of count 2"));
        assert!(
            e(&[("JOB_COMPLETION_INDEX", "0"), ("BRUME_SHARD_COUNT", "-1")])
                .contains("`BRUME_SHARD_COUNT`")
        );
        assert!(e(&[
            ("SLURM_ARRAY_TASK_ID", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "2"),
            ("JOB_COMPLETION_INDEX", "0")
        ])
        .contains("several set"));
    }
}
