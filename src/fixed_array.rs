//! Fixed-length arrays in scene files: serde's `[T; N]` reads the first `N` elements of a
//! TOML array and silently drops the rest; these readers refuse any other length, naming the
//! expected and the actual one (the TOML error names the key and its line).

use serde::de::{Deserialize, Deserializer, Error};

/// An array of exactly `N` elements (`#[serde(deserialize_with = "crate::fixed_array::exact")]`).
///
/// # Errors
/// The deserializer's `invalid_length` error ("invalid length 3, expected an array of exactly
/// 2 elements") for a shorter or longer array; its own errors for a non-array or a bad element.
pub fn exact<'de, D, T, const N: usize>(d: D) -> Result<[T; N], D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    let v: Vec<T> = Vec::deserialize(d)?;
    let n = v.len();
    v.try_into().map_err(|_| {
        D::Error::invalid_length(n, &format!("an array of exactly {N} elements").as_str())
    })
}

/// [`exact`] for an optional key (`Option<[T; N]>` with `#[serde(default)]`).
///
/// # Errors
/// As [`exact`].
pub fn exact_opt<'de, D, T, const N: usize>(d: D) -> Result<Option<[T; N]>, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    exact(d).map(Some)
}
