//! The merge: a set of parts checked to be exactly the `N` shards of one run, then their items
//! concatenated in shard order, which is the single run's data bit for bit (each item was
//! computed by the same code, and the partition is contiguous and in order).

use super::part::{part_paths, read_part, PartMeta};
use super::partition::Shard;
use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// The most missing parts a refusal lists by name.
const LISTED: usize = 8;

/// Parts reassembled: the run's metadata (shard 0's sidecar, range widened to every item), the
/// data's shape `[total, …item shape]` and the data (C order).
#[derive(Clone, Debug, PartialEq)]
pub struct Merged {
    pub meta: PartMeta,
    pub shape: Vec<usize>,
    pub data: Vec<f64>,
}

impl Merged {
    /// The value of key `key` of the run's fingerprint.
    ///
    /// # Errors
    /// [`Error::Key`] naming the key and shard 0's sidecar when the parts have no such key.
    pub fn key(&self, key: &str) -> Result<&str> {
        self.meta
            .keys
            .get(key)
            .map(String::as_str)
            .ok_or_else(|| Error::Key {
                path: PathBuf::from(self.meta.sidecar_name()),
                key: format!("keys.{key}"),
                expected: format!(
                    "a value (the parts of a {} run have one)",
                    self.meta.command
                ),
            })
    }
}

fn differs(name: &Path, key: &str, first: &Path, a: &str, b: &str) -> Error {
    Error::Key {
        path: name.to_path_buf(),
        key: key.into(),
        expected: format!(
            "the value of {} (`{a}`): the parts are not of one run, got `{b}`",
            first.display()
        ),
    }
}

/// Checks that `parts` (each with the name it is reported by: its file, or its position) are
/// exactly the shards `0..N` of one run: one command, brume version, shard count, total, unit,
/// output, item shape and fingerprint keys, each shard once. Returns the positions of `parts` in
/// shard order.
///
/// # Errors
/// [`Error::Unsupported`] for no part; [`Error::Key`] naming the part and the first key in
/// which it differs from the first part (`command`, `brume_version`, `shard.count`, `total`,
/// `unit`, `output`, `payload.shape`, `keys.NAME`), or a part whose range is not its shard's;
/// [`Error::Format`] naming both parts of a duplicate shard, or the missing shards by the names
/// of their sidecars (the first few).
pub fn check_set(parts: &[(PathBuf, &PartMeta)]) -> Result<Vec<usize>> {
    let Some((first_name, first)) = parts.first() else {
        return Err(Error::Unsupported("merge: no shard given".into()));
    };
    let fk = first.fingerprint_keys();
    for (name, m) in parts {
        let same = |key: &str, a: String, b: String| -> Result<()> {
            if a == b {
                Ok(())
            } else {
                Err(differs(name, key, first_name, &a, &b))
            }
        };
        same("command", first.command.clone(), m.command.clone())?;
        same(
            "brume_version",
            first.brume_version.clone(),
            m.brume_version.clone(),
        )?;
        same(
            "shard.count",
            first.shard.count.to_string(),
            m.shard.count.to_string(),
        )?;
        same("total", first.total.to_string(), m.total.to_string())?;
        same("unit", first.unit.clone(), m.unit.clone())?;
        same("output", first.output.clone(), m.output.clone())?;
        same(
            "payload.shape (item shape)",
            format!(
                "{:?}",
                &first.payload.shape[1.min(first.payload.shape.len())..]
            ),
            format!("{:?}", &m.payload.shape[1.min(m.payload.shape.len())..]),
        )?;
        if let Some((k, a, b)) = fk.first_difference(&m.fingerprint_keys()) {
            let show = |v: Option<String>| v.unwrap_or_else(|| "(absent)".into());
            return Err(differs(
                name,
                &format!("keys.{k}"),
                first_name,
                &show(a),
                &show(b),
            ));
        }
        let r = m.shard.range(m.total);
        if (m.start, m.end) != (r.start, r.end) || m.payload.shape.first() != Some(&r.len()) {
            return Err(Error::Key {
                path: name.clone(),
                key: "start".into(),
                expected: format!(
                    "the range {}..{} of shard {}, got {}..{}",
                    r.start,
                    r.end,
                    m.shard.label(),
                    m.start,
                    m.end
                ),
            });
        }
    }
    let mut order: Vec<usize> = (0..parts.len()).collect();
    order.sort_by_key(|&i| parts[i].1.shard.index);
    for w in order.windows(2) {
        let (a, b) = (&parts[w[0]], &parts[w[1]]);
        if a.1.shard.index == b.1.shard.index {
            return Err(Error::format(
                &b.0,
                format!(
                    "shard {} given twice (also {})",
                    b.1.shard.label(),
                    a.0.display()
                ),
            ));
        }
    }
    let count = first.shard.count;
    if parts.len() != count {
        // the indices are distinct and below count: list the first few absent ones
        let mut missing = Vec::new();
        let mut next = 0;
        for &i in &order {
            let idx = parts[i].1.shard.index;
            while next < idx && missing.len() < LISTED {
                missing.push(next);
                next += 1;
            }
            next = idx + 1;
        }
        while next < count && missing.len() < LISTED {
            missing.push(next);
            next += 1;
        }
        let names: Vec<String> = missing
            .iter()
            .map(|&i| {
                let s = Shard { index: i, count };
                if first.output.is_empty() {
                    format!("shard {}", s.label())
                } else {
                    part_paths(Path::new(&first.output), s)
                        .0
                        .display()
                        .to_string()
                }
            })
            .collect();
        return Err(Error::format(
            first_name,
            format!(
                "{} of the {count} shards of this run missing: {}{}",
                count - parts.len(),
                names.join(", "),
                if count - parts.len() > names.len() {
                    ", …"
                } else {
                    ""
                }
            ),
        ));
    }
    Ok(order)
}

/// Concatenates the data of parts already checked by [`check_set`] (`order` its result).
fn concatenate(parts: &[(PartMeta, Vec<f64>)], order: &[usize]) -> Result<Merged> {
    let first = &parts[order[0]].0;
    let mut shape = first.payload.shape.clone();
    shape[0] = first.total;
    let n = shape.iter().try_fold(1usize, |a, &b| a.checked_mul(b));
    crate::io::check_allocation("the merged data", n.and_then(|n| (n as u64).checked_mul(8)))?;
    let n = n.unwrap_or(0);
    let mut data = Vec::with_capacity(n);
    for &i in order {
        data.extend_from_slice(&parts[i].1);
    }
    let mut meta = first.clone();
    meta.shard = Shard::WHOLE;
    meta.start = 0;
    meta.end = meta.total;
    meta.payload.shape = shape.clone();
    Ok(Merged { meta, shape, data })
}

/// Reads the parts at `paths` (sidecars or their `.npy` files), checks them ([`check_set`]) and
/// reassembles them.
///
/// # Errors
/// Those of [`super::read_part`] and [`check_set`]; [`Error::Unsupported`] when the merged data
/// would exceed the memory budget.
pub fn merge_parts(paths: &[PathBuf]) -> Result<Merged> {
    let mut parts = Vec::with_capacity(paths.len());
    for p in paths {
        let (m, a) = read_part(p)?;
        parts.push((m, a.data));
    }
    merge_read(paths, parts)
}

/// [`merge_parts`] of parts already in memory, each with its name (a Python caller's parts).
///
/// # Errors
/// Those of [`check_set`]; [`Error::Shape`] naming a part whose data do not hold its payload's
/// shape.
pub fn merge_read(names: &[PathBuf], parts: Vec<(PartMeta, Vec<f64>)>) -> Result<Merged> {
    for (name, (m, d)) in names.iter().zip(&parts) {
        let n: usize = m.payload.shape.iter().product();
        if d.len() != n {
            return Err(Error::Shape {
                what: name.display().to_string(),
                got: vec![d.len()],
                expected: format!("{n} values (payload shape {:?})", m.payload.shape),
            });
        }
    }
    let list: Vec<(PathBuf, &PartMeta)> = names
        .iter()
        .cloned()
        .zip(parts.iter().map(|p| &p.0))
        .collect();
    let order = check_set(&list)?;
    concatenate(&parts, &order)
}

#[cfg(test)]
mod tests {
    use super::super::fingerprint::Fingerprint;
    use super::*;

    fn part(i: usize, n: usize, total: usize, key: &str) -> (PartMeta, Vec<f64>) {
        let s = Shard::new(i, n).unwrap();
        let m = PartMeta::new(
            "test",
            s,
            "items",
            total,
            Path::new("out.npy"),
            &[2],
            Fingerprint::new().with("k", key),
        );
        let r = s.range(total);
        // item j is (j, −j): the merge must put every item back at its index
        let d = r.flat_map(|j| [j as f64, -(j as f64)]).collect();
        (m, d)
    }

    fn names(n: usize) -> Vec<PathBuf> {
        (0..n).map(|i| PathBuf::from(format!("p{i}"))).collect()
    }

    #[test]
    fn parts_in_any_order_reassemble_every_item_at_its_index() {
        for (n, total) in [(1, 5), (3, 5), (5, 5), (8, 5), (4, 0)] {
            let mut parts: Vec<_> = (0..n).map(|i| part(i, n, total, "a")).collect();
            parts.reverse();
            let m = merge_read(&names(n), parts).unwrap();
            assert_eq!(m.shape, vec![total, 2]);
            let want: Vec<f64> = (0..total).flat_map(|j| [j as f64, -(j as f64)]).collect();
            assert_eq!(m.data, want);
        }
    }

    #[test]
    fn missing_duplicate_and_mismatched_parts_are_refused_by_name() {
        let e = merge_read(&names(2), vec![part(0, 3, 9, "a"), part(2, 3, 9, "a")])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("1 of the 3 shards") && e.contains("out.npy.shard-0001-of-0003.json"),
            "{e}"
        );
        let e = merge_read(&names(2), vec![part(1, 2, 9, "a"), part(1, 2, 9, "a")])
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("p1: shard 1/2 given twice (also p0)"), "{e}");
        let e = merge_read(&names(2), vec![part(0, 2, 9, "a"), part(1, 2, 9, "b")])
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("p1: key `keys.k`") && e.contains("`a`") && e.contains("`b`"),
            "{e}"
        );
        let e = merge_read(&names(2), vec![part(0, 2, 9, "a"), part(1, 2, 8, "a")])
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("p1: key `total`"), "{e}");
        let e = merge_read(&names(2), vec![part(0, 2, 9, "a"), part(1, 3, 9, "a")])
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("p1: key `shard.count`"), "{e}");
    }
}
