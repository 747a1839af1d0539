//! A sweep value's domain: the value as given (its label) parsed as a number and checked
//! against its knob's range. Every refusal is an [`Error::Parameter`] naming `values`, the knob
//! and the value as given.

use crate::error::{Error, Result};

/// The refusal of value `s` of `knob`, which expects `expected`.
pub(super) fn refused(knob: &str, expected: &str, s: &str) -> Error {
    Error::param(
        "values",
        format!("{expected} (knob {knob})"),
        format!("`{s}`"),
    )
}

/// `s` as a number.
pub(super) fn number(knob: &str, s: &str) -> Result<f64> {
    s.trim()
        .parse::<f64>()
        .map_err(|_| refused(knob, "a number", s))
}

/// `s` as a number `expected` describes and `ok` accepts.
pub(super) fn number_where(
    knob: &str,
    s: &str,
    expected: &str,
    ok: impl Fn(f64) -> bool,
) -> Result<f64> {
    let v = number(knob, s)?;
    if !ok(v) {
        return Err(refused(knob, expected, s));
    }
    Ok(v)
}

/// `s` as a positive finite number.
pub(super) fn positive(knob: &str, s: &str) -> Result<f64> {
    number_where(knob, s, "positive finite numbers", |v| {
        v > 0.0 && v.is_finite()
    })
}

/// `s` as an integer in `lo..=hi`.
pub(super) fn integer(knob: &str, s: &str, lo: usize, hi: usize) -> Result<usize> {
    let expected = format!("integers in {lo}..={hi}");
    let v: usize = s.trim().parse().map_err(|_| refused(knob, &expected, s))?;
    if v < lo || v > hi {
        return Err(refused(knob, &expected, s));
    }
    Ok(v)
}

/// `s` as one of `names` (mapped to its number), `expected` listing them.
pub(super) fn one_of(knob: &str, s: &str, expected: &str, names: &[(&str, f64)]) -> Result<f64> {
    names
        .iter()
        .find(|(n, _)| *n == s.trim())
        .map(|&(_, v)| v)
        .ok_or_else(|| refused(knob, expected, s))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refusals_name_the_parameter_the_knob_and_the_value() {
        let e = positive("step", "-1").unwrap_err().to_string();
        assert_eq!(
            e,
            "parameter `values`: expected positive finite numbers (knob step), got `-1`"
        );
        let e = number("step", "abc").unwrap_err().to_string();
        assert!(e.contains("a number") && e.contains("`abc`"), "{e}");
        assert_eq!(integer("patch-n", " 4 ", 1, 256).unwrap(), 4);
        let e = integer("patch-n", "0", 1, 256).unwrap_err().to_string();
        assert!(e.contains("integers in 1..=256 (knob patch-n)"), "{e}");
        assert_eq!(
            one_of("storage", "f32", "f16, f32 or f64", &[("f32", 32.0)]).unwrap(),
            32.0
        );
    }
}
