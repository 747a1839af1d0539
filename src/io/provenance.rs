//! Provenance of an output file: which brume, which command line and which input files produced
//! it. Every JSON report brume writes carries it under the key `provenance`, and every EXR it
//! writes carries it as string attributes of the header ([`Provenance::exr_attribute`]); this
//! file is the one place that builds it.
//!
//! The command line is the process' own (`std::env::args_os`, lossily converted to UTF-8): the
//! CLI's arguments under `brume`, the interpreter's under Python. It is metadata only: two runs
//! that differ in it (in `--threads`, or an output folder) write the same data, and the golden
//! fixtures' bit-identity checks compare data, not these attributes.

use serde::Serialize;
use std::path::Path;

/// Version of the layout of [`Provenance`] as serialised (its keys).
pub const PROVENANCE_SCHEMA_VERSION: u32 = 1;

/// Which brume, command line and inputs produced an output.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Provenance {
    /// Version of this block's keys ([`PROVENANCE_SCHEMA_VERSION`]).
    pub schema_version: u32,
    /// `"brume"`.
    pub producer: &'static str,
    /// The crate version, `CARGO_PKG_VERSION`.
    pub brume_version: &'static str,
    /// The process' arguments, the program first.
    pub command_line: Vec<String>,
    /// The input files, as given (not canonicalised).
    pub inputs: Vec<String>,
}

impl Provenance {
    /// The provenance of an output of this process read from `inputs`.
    pub fn new<P: AsRef<Path>>(inputs: &[P]) -> Provenance {
        Provenance {
            schema_version: PROVENANCE_SCHEMA_VERSION,
            producer: "brume",
            brume_version: env!("CARGO_PKG_VERSION"),
            command_line: std::env::args_os()
                .map(|a| a.to_string_lossy().into_owned())
                .collect(),
            inputs: inputs
                .iter()
                .map(|p| p.as_ref().to_string_lossy().into_owned())
                .collect(),
        }
    }

    /// The block as one EXR header string attribute: name [`EXR_ATTRIBUTE`], value this block
    /// as JSON (the same keys as in a JSON report), with every non-ASCII character written as a
    /// JSON `\\uXXXX` escape (EXR text attributes are 8-bit), so any JSON parser reads it back.
    pub fn exr_attribute(&self) -> (&'static str, String) {
        let json = serde_json::to_string(self).unwrap_or_else(|_| "{}".into());
        let mut ascii = String::with_capacity(json.len());
        for c in json.chars() {
            if c.is_ascii() {
                ascii.push(c);
            } else {
                let mut units = [0u16; 2];
                for u in c.encode_utf16(&mut units) {
                    ascii.push_str(&format!("\\u{u:04x}"));
                }
            }
        }
        (EXR_ATTRIBUTE, ascii)
    }
}

impl Provenance {
    /// `value` serialised as JSON with this block added under the key `provenance` (a value
    /// that is not a JSON object is returned as it is: a top-level array has no key to hold it).
    ///
    /// # Errors
    /// [`crate::Error::Unsupported`] when `value` cannot be serialised.
    pub fn attach<T: Serialize>(&self, value: &T) -> crate::Result<serde_json::Value> {
        let mut v = serde_json::to_value(value)
            .map_err(|e| crate::Error::Unsupported(format!("cannot serialise JSON: {e}")))?;
        if let Some(m) = v.as_object_mut() {
            m.insert(
                "provenance".into(),
                serde_json::to_value(self).unwrap_or_default(),
            );
        }
        Ok(v)
    }
}

/// Name of the EXR header attribute that holds the provenance block.
pub const EXR_ATTRIBUTE: &str = "brume:provenance";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn provenance_names_the_version_arguments_and_inputs() {
        let p = Provenance::new(&["a b.npy", "c.exr"]);
        assert_eq!(p.brume_version, env!("CARGO_PKG_VERSION"));
        // the test harness' own arguments: the first is this test binary
        assert_eq!(p.command_line.len(), std::env::args().count());
        let v = serde_json::to_value(&p).unwrap();
        // the EXR attribute is ASCII and parses back to the same JSON
        let q = Provenance::new(&["é/ß.npy"]);
        let (name, text) = q.exr_attribute();
        assert_eq!(name, "brume:provenance");
        assert!(text.is_ascii() && text.contains(r"\u00e9"), "{text}");
        let back: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(back["inputs"][0], "é/ß.npy");
        assert_eq!(back, serde_json::to_value(&q).unwrap());
        // attached to an object under its key; arrays are left alone
        let o = p.attach(&serde_json::json!({"a": 1})).unwrap();
        assert_eq!(
            (o["a"].clone(), o["provenance"]["inputs"][1].clone()),
            (1.into(), "c.exr".into())
        );
        let a = p.attach(&[1, 2]).unwrap();
        assert_eq!(a, serde_json::json!([1, 2]));
        assert_eq!(v["inputs"][0], "a b.npy");
        assert_eq!(v["schema_version"], 1);
    }
}
