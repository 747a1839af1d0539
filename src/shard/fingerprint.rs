//! What a shard ran with: a sorted map of named keys (the command's input files by a hash of
//! their bytes, its options by their values, the output's form) and one digest of them all.
//! Two parts belong to one run only when every key agrees; the merge names the first key that
//! differs.
//!
//! The hash is FNV-1a with 128-bit state (the FNV reference's offset basis and prime): not
//! cryptographic, it detects accidental mismatches (a scene edited between two shards, a
//! different integrator), not forgery; the chance that two different files collide by accident
//! is about 2⁻¹²⁸ per pair.

use crate::error::{Error, Result};
use std::collections::BTreeMap;
use std::io::Read;
use std::path::Path;

const FNV128_OFFSET: u128 = 0x6c62_272e_07bb_0142_62b8_2175_6295_c58d;
const FNV128_PRIME: u128 = (1 << 88) + (1 << 8) + 0x3b;

/// One FNV-1a 128 step over `bytes` from `state`.
fn fnv_update(mut state: u128, bytes: &[u8]) -> u128 {
    for &b in bytes {
        state ^= u128::from(b);
        state = state.wrapping_mul(FNV128_PRIME);
    }
    state
}

/// The FNV-1a 128 hash of `bytes` as 32 lowercase hex digits.
pub fn fnv1a_128(bytes: &[u8]) -> String {
    format!("{:032x}", fnv_update(FNV128_OFFSET, bytes))
}

/// The FNV-1a 128 hash of a file's bytes (read in blocks), as 32 hex digits.
///
/// # Errors
/// [`Error::Io`] naming the file when it cannot be read.
pub fn hash_file(path: &Path) -> Result<String> {
    let mut f = crate::io::open_regular(path)?;
    let mut state = FNV128_OFFSET;
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let n = f.read(&mut buf).map_err(|e| Error::io(path, e))?;
        if n == 0 {
            break;
        }
        state = fnv_update(state, &buf[..n]);
    }
    Ok(format!("{state:032x}"))
}

/// The keys a shard ran with, sorted by name.
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Fingerprint {
    pub keys: BTreeMap<String, String>,
}

impl Fingerprint {
    /// An empty fingerprint.
    pub fn new() -> Fingerprint {
        Fingerprint::default()
    }

    /// The fingerprint with `key` = `value` (an option's value, written as the run takes it).
    pub fn with(mut self, key: impl Into<String>, value: impl ToString) -> Fingerprint {
        self.keys.insert(key.into(), value.to_string());
        self
    }

    /// The fingerprint with `key` = `Debug` of `value` (an option that is absent or a
    /// structure: `None`, `Some(0.5)`).
    pub fn with_debug(self, key: impl Into<String>, value: &impl std::fmt::Debug) -> Fingerprint {
        self.with(key, format!("{value:?}"))
    }

    /// The fingerprint with `key` = the FNV-1a 128 hash of the bytes of the file at `path`.
    ///
    /// # Errors
    /// [`Error::Io`] naming the file when it cannot be read.
    pub fn with_file(self, key: impl Into<String>, path: &Path) -> Result<Fingerprint> {
        let h = hash_file(path)?;
        Ok(self.with(key, format!("fnv1a128:{h}")))
    }

    /// The fingerprint with `key` = one hash over the bytes of all `paths` (each file's hash,
    /// sorted, so the order the files were read in does not matter).
    ///
    /// # Errors
    /// [`Error::Io`] naming a file that cannot be read.
    pub fn with_files(
        self,
        key: impl Into<String>,
        paths: &[impl AsRef<Path>],
    ) -> Result<Fingerprint> {
        let mut hashes = paths
            .iter()
            .map(|p| hash_file(p.as_ref()))
            .collect::<Result<Vec<_>>>()?;
        hashes.sort();
        hashes.dedup();
        let value = format!(
            "{} files, fnv1a128:{}",
            hashes.len(),
            fnv1a_128(hashes.join(",").as_bytes())
        );
        Ok(self.with(key, value))
    }

    /// One digest of every key and value (each length-prefixed, so no two maps share it by
    /// concatenation), 32 hex digits.
    pub fn digest(&self) -> String {
        let mut state = FNV128_OFFSET;
        for (k, v) in &self.keys {
            for s in [k, v] {
                state = fnv_update(state, &(s.len() as u64).to_le_bytes());
                state = fnv_update(state, s.as_bytes());
            }
        }
        format!("{state:032x}")
    }

    /// The first key (in name order) whose value differs between `self` and `other`, or that
    /// only one of them has, with both values (`None` where absent).
    pub fn first_difference(
        &self,
        other: &Fingerprint,
    ) -> Option<(String, Option<String>, Option<String>)> {
        let mut names: Vec<&String> = self.keys.keys().chain(other.keys.keys()).collect();
        names.sort();
        names.dedup();
        names.into_iter().find_map(|k| {
            let (a, b) = (self.keys.get(k), other.keys.get(k));
            (a != b).then(|| (k.clone(), a.cloned(), b.cloned()))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a_128_matches_the_reference_vectors() {
        // the FNV reference's 128-bit FNV-1a of "" (the offset basis) and of "a"; "foobar"
        // computed with Python's arbitrary-precision integers
        assert_eq!(fnv1a_128(b""), "6c62272e07bb014262b821756295c58d");
        assert_eq!(fnv1a_128(b"a"), "d228cb696f1a8caf78912b704e4a8964");
        assert_eq!(fnv1a_128(b"foobar"), "343e1662793c64bf6f0d3597ba446f18");
    }

    #[test]
    fn digest_and_differences() {
        let a = Fingerprint::new().with("x", 1).with("y", "b");
        let b = Fingerprint::new().with("y", "b").with("x", 1);
        assert_eq!(a.digest(), b.digest());
        assert_eq!(a.first_difference(&b), None);
        // concatenation ambiguity: ("ab", "c") vs ("a", "bc")
        let c = Fingerprint::new().with("ab", "c");
        let d = Fingerprint::new().with("a", "bc");
        assert_ne!(c.digest(), d.digest());
        let e = a.clone().with("x", 2);
        assert_eq!(
            a.first_difference(&e),
            Some(("x".into(), Some("1".into()), Some("2".into())))
        );
        let f = a.clone().with("z", 0);
        assert_eq!(
            a.first_difference(&f),
            Some(("z".into(), None, Some("0".into())))
        );
    }
}
