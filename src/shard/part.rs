//! One shard's part on disk: its data as a float64 `.npy` and a JSON sidecar beside it, both
//! named after the run's output so that parts of different runs never collide:
//! `OUT.shard-IIII-of-NNNN.npy` and `OUT.shard-IIII-of-NNNN.json` (zero-padded to four digits,
//! or to the digits of N when it has more), in OUT's folder.
//!
//! The `.npy` holds the shard's items, `[end − start, …item shape]`, C order, float64 (every
//! value of the single run's f16, f32 or f64 output is exact in it, and the preview of an image
//! is recomputed from the whole image at the merge). The sidecar ([`PART_SCHEMA_VERSION`]) holds
//! the keys of [`PartMeta`]: `schema_version`, `producer`, `brume_version`, `command`, `shard`
//! (`index`, `count`), `unit` (what an item is), `start`, `end`, `total`, `output` (the merged
//! output's path as given), `payload` (`file`, `shape`, `dtype`), `fingerprint` (the digest of
//! `keys`), `keys` (the inputs' hashes and the options, [`super::Fingerprint`]) and
//! `provenance`.

use super::fingerprint::Fingerprint;
use super::partition::Shard;
use crate::error::{Error, Result};
use crate::io::{read_npy, write_npy, Array, Dtype};
use std::path::{Path, PathBuf};

/// Version of the layout of a part's sidecar.
pub const PART_SCHEMA_VERSION: u32 = 1;

/// The producer named in every sidecar.
const PRODUCER: &str = "brume-shard";

/// Where a part's data lie and their shape.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Payload {
    /// The `.npy` file's name, in the sidecar's folder.
    pub file: String,
    /// `[end − start, …item shape]`.
    pub shape: Vec<usize>,
    /// Always `"f64"`.
    pub dtype: String,
}

/// A part's sidecar (the module documentation lists its keys).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PartMeta {
    pub schema_version: u32,
    pub producer: String,
    pub brume_version: String,
    /// The command that computed it, as `fog render`.
    pub command: String,
    pub shard: Shard,
    /// What one item is: `rows`, `rays`, `points`, `frames`, `sweep points`.
    pub unit: String,
    /// The shard's items `[start, end)` ([`Shard::range`] of `total`).
    pub start: usize,
    pub end: usize,
    pub total: usize,
    /// The merged output, as the command was given it (empty for parts held in memory).
    pub output: String,
    pub payload: Payload,
    /// [`Fingerprint::digest`] of `keys`.
    pub fingerprint: String,
    pub keys: std::collections::BTreeMap<String, String>,
    /// The provenance block of the run that wrote it (metadata; not compared by the merge).
    #[serde(default)]
    pub provenance: serde_json::Value,
}

impl PartMeta {
    /// The sidecar of `shard` of a run of `command` over `total` items of `unit`, writing
    /// `output`, with `keys`; the payload's shape is `[len, …item_shape]`.
    pub fn new(
        command: &str,
        shard: Shard,
        unit: &str,
        total: usize,
        output: &Path,
        item_shape: &[usize],
        keys: Fingerprint,
    ) -> PartMeta {
        let r = shard.range(total);
        let mut shape = vec![r.len()];
        shape.extend_from_slice(item_shape);
        let (_, npy) = part_paths(output, shard);
        PartMeta {
            schema_version: PART_SCHEMA_VERSION,
            producer: PRODUCER.into(),
            brume_version: env!("CARGO_PKG_VERSION").into(),
            command: command.into(),
            shard,
            unit: unit.into(),
            start: r.start,
            end: r.end,
            total,
            output: output.to_string_lossy().into_owned(),
            payload: Payload {
                file: file_name(&npy),
                shape,
                dtype: "f64".into(),
            },
            fingerprint: keys.digest(),
            keys: keys.keys,
            provenance: serde_json::Value::Null,
        }
    }

    /// The keys as a [`Fingerprint`].
    pub fn fingerprint_keys(&self) -> Fingerprint {
        Fingerprint {
            keys: self.keys.clone(),
        }
    }

    /// The sidecar's file name for this part (beside its output).
    pub fn sidecar_name(&self) -> String {
        file_name(&part_paths(Path::new(&self.output), self.shard).0)
    }
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// The sidecar and data paths of `shard`'s part of the output `output`:
/// `OUT.shard-IIII-of-NNNN.json` and `.npy`.
pub fn part_paths(output: &Path, shard: Shard) -> (PathBuf, PathBuf) {
    let width = shard.count.to_string().len().max(4);
    let base = format!(
        "{}.shard-{:0width$}-of-{:0width$}",
        output.to_string_lossy(),
        shard.index,
        shard.count
    );
    (
        PathBuf::from(format!("{base}.json")),
        PathBuf::from(format!("{base}.npy")),
    )
}

/// Writes a part: `data` (the shard's items, C order, `meta.payload.shape`) as the float64
/// `.npy`, then the sidecar with `provenance`, both atomically (the sidecar last, so a sidecar
/// never names data that are not complete). Returns the sidecar's path.
///
/// # Errors
/// [`Error::Shape`] when `data` does not match the payload's shape; those of the writers.
pub fn write_part(
    meta: &PartMeta,
    data: &[f64],
    provenance: &crate::io::provenance::Provenance,
) -> Result<PathBuf> {
    let (json, npy) = part_paths(Path::new(&meta.output), meta.shard);
    let n: usize = meta.payload.shape.iter().product();
    if n != data.len() {
        return Err(Error::Shape {
            what: format!("shard {} data", meta.shard.label()),
            got: vec![data.len()],
            expected: format!("{n} values, shape {:?}", meta.payload.shape),
        });
    }
    write_npy(&npy, &meta.payload.shape, data, Dtype::F64)?;
    let mut m = meta.clone();
    m.provenance = serde_json::to_value(provenance).unwrap_or_default();
    crate::io::write_json(&json, &m)?;
    Ok(json)
}

/// Reads the part whose sidecar (or `.npy`) is `path`: the sidecar, checked, and its data.
///
/// # Errors
/// [`Error::Io`] / [`Error::Format`] naming the file that cannot be read or is not a part's
/// sidecar (another producer, schema version, dtype); [`Error::Key`] naming the key whose value
/// is inconsistent (a range that is not the shard's, a payload whose shape is not the file's).
pub fn read_part(path: &Path) -> Result<(PartMeta, Array)> {
    let json = if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("npy"))
    {
        path.with_extension("json")
    } else {
        path.to_path_buf()
    };
    let v: serde_json::Value = crate::io::read_json(&json)?;
    if v.get("producer").and_then(|p| p.as_str()) != Some(PRODUCER) {
        return Err(Error::format(
            &json,
            format!("not a shard's sidecar (expected \"producer\": \"{PRODUCER}\")"),
        ));
    }
    let schema = v.get("schema_version").and_then(|s| s.as_u64());
    if schema != Some(u64::from(PART_SCHEMA_VERSION)) {
        return Err(Error::Key {
            path: json,
            key: "schema_version".into(),
            expected: format!("{PART_SCHEMA_VERSION}, got {schema:?}"),
        });
    }
    let meta: PartMeta = serde_json::from_value(v)
        .map_err(|e| Error::format(&json, format!("not a valid shard sidecar: {e}")))?;
    let key = |k: &str, expected: String| Error::Key {
        path: json.clone(),
        key: k.into(),
        expected,
    };
    Shard::new(meta.shard.index, meta.shard.count)
        .map_err(|e| key("shard", format!("a valid shard ({e})")))?;
    let r = meta.shard.range(meta.total);
    if (meta.start, meta.end) != (r.start, r.end) {
        return Err(key(
            "start",
            format!(
                "the range {}..{} of shard {} over {} items, got {}..{}",
                r.start,
                r.end,
                meta.shard.label(),
                meta.total,
                meta.start,
                meta.end
            ),
        ));
    }
    if meta.payload.dtype != "f64" || meta.payload.shape.first() != Some(&r.len()) {
        return Err(key(
            "payload",
            format!("f64 data of {} items, got {:?}", r.len(), meta.payload),
        ));
    }
    let file = meta.payload.file.as_str();
    if file.is_empty() || file == "." || file == ".." || file.contains(['/', '\\']) {
        return Err(key(
            "payload.file",
            format!(
                "the name of a file in the sidecar's folder (not empty, `.` or `..`, no \
                 separator), got {:?}",
                meta.payload.file
            ),
        ));
    }
    let digest = meta.fingerprint_keys().digest();
    if digest != meta.fingerprint {
        return Err(key(
            "fingerprint",
            format!(
                "{digest}, the digest of `keys` (the sidecar was edited), got {}",
                meta.fingerprint
            ),
        ));
    }
    let dir = match json.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let npy = dir.join(&meta.payload.file);
    let a = read_npy(&npy)?;
    if a.shape != meta.payload.shape || a.dtype != Dtype::F64 {
        return Err(Error::format(
            &npy,
            format!(
                "expected f64 data of shape {:?} (its sidecar's payload), got {:?} {:?}",
                meta.payload.shape, a.dtype, a.shape
            ),
        ));
    }
    Ok((meta, a))
}
