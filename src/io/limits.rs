//! The memory budget: the one limit every size computed from user input is checked against
//! before anything is allocated (image dimensions from a header, volume resolutions, pyramid
//! growth, ...). `notes/limits.md` lists every limit and why.
//!
//! The budget is [`DEFAULT_MEMORY_LIMIT`] bytes unless the environment variable
//! [`MEMORY_LIMIT_ENV`] holds another number of bytes (a plain integer, or one with a `K`, `M`,
//! `G` or `T` suffix for powers of 1024), read once per process. A malformed value is ignored
//! in favour of the default, and [`memory_limit_source`] says so.

use crate::error::{Error, Result};
use std::sync::OnceLock;

/// The default memory budget: 4 GiB for one input-sized allocation. Commands hold a few arrays
/// of an input's size at once (the input, a working copy, the output), so a run stays within a
/// small multiple of it: what a 16 GiB workstation holds without swapping.
pub const DEFAULT_MEMORY_LIMIT: u64 = 4 << 30;

/// The environment variable that overrides [`DEFAULT_MEMORY_LIMIT`] (bytes; `K`/`M`/`G`/`T`
/// suffixes for powers of 1024).
pub const MEMORY_LIMIT_ENV: &str = "BRUME_MEMORY_LIMIT";

fn parse_bytes(s: &str) -> Option<u64> {
    let s = s.trim();
    let (num, shift) = match s.chars().last()? {
        'k' | 'K' => (&s[..s.len() - 1], 10),
        'm' | 'M' => (&s[..s.len() - 1], 20),
        'g' | 'G' => (&s[..s.len() - 1], 30),
        't' | 'T' => (&s[..s.len() - 1], 40),
        _ => (s, 0),
    };
    let n: u64 = num.trim().parse().ok()?;
    n.checked_mul(1u64 << shift)
}

fn limit() -> &'static (u64, String) {
    static LIMIT: OnceLock<(u64, String)> = OnceLock::new();
    LIMIT.get_or_init(|| match std::env::var(MEMORY_LIMIT_ENV) {
        Ok(v) => match parse_bytes(&v) {
            Some(n) => (n, format!("{MEMORY_LIMIT_ENV}={v}")),
            None => (
                DEFAULT_MEMORY_LIMIT,
                format!(
                    "the default; {MEMORY_LIMIT_ENV}={v:?} is not a byte count and was ignored"
                ),
            ),
        },
        Err(_) => (
            DEFAULT_MEMORY_LIMIT,
            format!("the default; set {MEMORY_LIMIT_ENV} to change it"),
        ),
    })
}

/// The memory budget in bytes.
pub fn memory_limit() -> u64 {
    limit().0
}

/// Where [`memory_limit`] came from, in words (the default, or the environment variable).
pub fn memory_limit_source() -> &'static str {
    &limit().1
}

/// `bytes` in the largest binary unit that keeps it ≥ 1 (`3.0 GiB`).
pub fn human_bytes(bytes: u64) -> String {
    const UNITS: [&str; 5] = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut v = bytes as f64;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < UNITS.len() {
        v /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{bytes} B")
    } else {
        format!("{v:.1} {}", UNITS[u])
    }
}

/// Bytes of `count` elements of `size` bytes each, `None` on overflow.
pub fn bytes_of(count: u64, size: u64) -> Option<u64> {
    count.checked_mul(size)
}

/// Refuses an allocation of `bytes` (or one whose size overflowed, `None`) beyond the memory
/// budget, before it is made. `what` names what would be allocated and from which input.
///
/// # Errors
/// [`Error::Unsupported`] naming `what`, the bytes it would need and the limit (with its
/// source).
pub fn check_allocation(what: &str, bytes: Option<u64>) -> Result<()> {
    let lim = memory_limit();
    match bytes {
        Some(b) if b <= lim => Ok(()),
        Some(b) => Err(Error::Unsupported(format!(
            "{what} would need {b} bytes ({}), more than the memory limit of {lim} bytes ({}; {})",
            human_bytes(b),
            human_bytes(lim),
            memory_limit_source()
        ))),
        None => Err(Error::Unsupported(format!(
            "{what} would need more than 2^64 bytes, more than the memory limit of {lim} bytes ({})",
            human_bytes(lim)
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn byte_counts_parse_with_binary_suffixes() {
        assert_eq!(parse_bytes("123"), Some(123));
        assert_eq!(parse_bytes("4K"), Some(4096));
        assert_eq!(parse_bytes("2g"), Some(2 * 1024 * 1024 * 1024));
        assert_eq!(parse_bytes(" 1 T "), Some(1 << 40));
        assert_eq!(parse_bytes("-1"), None);
        assert_eq!(parse_bytes("lots"), None);
        assert_eq!(parse_bytes("99999999999T"), None);
        assert_eq!(human_bytes(1536), "1.5 KiB");
        assert_eq!(human_bytes(12), "12 B");
    }

    #[test]
    fn allocation_beyond_the_limit_is_refused_with_the_need() {
        let lim = memory_limit();
        assert!(check_allocation("x", Some(lim)).is_ok());
        let e = check_allocation("a 9x9 grid", Some(lim + 1))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("a 9x9 grid") && e.contains(&(lim + 1).to_string()),
            "{e}"
        );
        assert!(check_allocation("x", None).is_err());
    }
}
