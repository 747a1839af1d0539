//! The partition of `K` work items into `N` shards: shard `I` gets the contiguous range
//! `[⌊I·K/N⌋, ⌊(I+1)·K/N⌋)`. The ranges are disjoint, cover `0..K` in order, differ in length by
//! at most one, and depend on nothing but `(I, N, K)`; with `N > K` some shards are empty.

use crate::error::{Error, Result};
use std::ops::Range;

/// The largest shard count accepted. Nothing is allocated from the count (a shard computes its
/// own range in O(1)); the bound keeps part names short and a forged sidecar harmless.
pub const MAX_SHARDS: usize = 1_000_000;

/// Shard `index` of `count` (0-based, `index < count`, `1 ≤ count ≤` [`MAX_SHARDS`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    /// The one shard of a run that is not split.
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    /// Shard `index` of `count`.
    ///
    /// # Errors
    /// [`Error::Parameter`] (`shard`) when `count` is 0 or above [`MAX_SHARDS`], or `index ≥ count`.
    pub fn new(index: usize, count: usize) -> Result<Shard> {
        if count == 0 || count > MAX_SHARDS {
            return Err(Error::param(
                "shard",
                format!("a shard count N in 1..={MAX_SHARDS}"),
                format!("{index}/{count}"),
            ));
        }
        if index >= count {
            return Err(Error::param(
                "shard",
                format!("a 0-based shard index I < N = {count}"),
                format!("{index}/{count}"),
            ));
        }
        Ok(Shard { index, count })
    }

    /// The items `[⌊I·K/N⌋, ⌊(I+1)·K/N⌋)` of `total` = K that this shard computes (exact in
    /// 128-bit integers for every `usize` K).
    pub fn range(&self, total: usize) -> Range<usize> {
        let at = |i: usize| ((i as u128 * total as u128) / self.count as u128) as usize;
        at(self.index)..at(self.index + 1)
    }

    /// Whether this is the whole run (`0/1`).
    pub fn is_whole(&self) -> bool {
        self.count == 1
    }

    /// The shard as `I/N`.
    pub fn label(&self) -> String {
        format!("{}/{}", self.index, self.count)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_cover_the_items_in_order_and_differ_by_at_most_one() {
        for total in [0usize, 1, 2, 5, 7, 64, 1000] {
            for count in [1usize, 2, 3, 7, 8, 13, 2000] {
                let mut next = 0;
                let (mut lo, mut hi) = (usize::MAX, 0);
                for index in 0..count {
                    let r = Shard::new(index, count).unwrap().range(total);
                    assert_eq!(r.start, next, "K={total} N={count} I={index}");
                    next = r.end;
                    lo = lo.min(r.len());
                    hi = hi.max(r.len());
                }
                assert_eq!(next, total);
                assert!(hi - lo <= 1);
                // the closed form: the lengths are ⌈K/N⌉ or ⌊K/N⌋
                assert!(hi == total.div_ceil(count) || total % count == 0);
            }
        }
        // no overflow at the largest sizes
        let s = Shard::new(MAX_SHARDS - 1, MAX_SHARDS).unwrap();
        assert_eq!(s.range(usize::MAX).end, usize::MAX);
    }

    #[test]
    fn errors_name_the_item_of_the_whole() {
        let e = in_whole(
            Error::NonFinite {
                what: "x".into(),
                index: vec![2, 3],
                value: f64::NAN,
            },
            0,
            10,
        );
        assert!(matches!(e, Error::NonFinite { ref index, .. } if index == &[12, 3]));
        let e = in_whole(Error::param("points[4]", "inside", 1), 0, 7);
        assert!(e.to_string().starts_with("parameter `points[11]`"), "{e}");
        let e = in_whole(Error::param("light", "an index", 9), 0, 7);
        assert!(e.to_string().starts_with("parameter `light`"), "{e}");
    }

    #[test]
    fn invalid_shards_are_refused_naming_the_parameter() {
        for (i, n) in [(0, 0), (3, 2), (2, 2), (1, 0), (0, MAX_SHARDS + 1)] {
            let e = Shard::new(i, n).unwrap_err().to_string();
            assert!(e.starts_with("parameter `shard`"), "{e}");
            assert!(e.contains(&format!("{i}/{n}")), "{e}");
        }
    }
}

/// `e`, an error of a computation over a shard's slice of the items starting at item `start`,
/// with the item index it names moved from the slice to the whole (so that a shard's error
/// names the item as the single run names it): axis `axis` of a [`Error::NonFinite`] index, and
/// the `N` of a parameter named `NAME[N]`.
pub fn in_whole(e: Error, axis: usize, start: usize) -> Error {
    match e {
        Error::NonFinite {
            what,
            mut index,
            value,
        } => {
            if let Some(i) = index.get_mut(axis) {
                *i += start;
            }
            Error::NonFinite { what, index, value }
        }
        Error::Parameter {
            name,
            expected,
            got,
        } => {
            let moved = name
                .strip_suffix(']')
                .and_then(|s| s.rsplit_once('['))
                .and_then(|(n, i)| Some(format!("{n}[{}]", i.parse::<usize>().ok()? + start)));
            Error::Parameter {
                name: moved.unwrap_or(name),
                expected,
                got,
            }
        }
        e => e,
    }
}
