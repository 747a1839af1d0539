//! `--shard I/N | auto`, shared by every batch command: the flag, its parsing, the fingerprint
//! keys every part carries and the writing of a part. The partition, the parts and the merge are
//! the library's ([`brume::shard`]).

use super::global::Global;
use anyhow::{bail, Context};
use brume::shard::{self, Fingerprint, PartMeta, Shard};
use std::path::Path;

/// The `--shard` flag.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct ShardArg {
    /// Compute shard I of N only (0-based, 0 ≤ I < N; items [⌊I·K/N⌋, ⌊(I+1)·K/N⌋) of the K
    /// rows, rays, points, frames or sweep points) and write it as a part beside the output,
    /// OUT.shard-IIII-of-NNNN.npy and .json, for `brume merge`. `auto` reads the batch engine's
    /// variables: SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT (less SLURM_ARRAY_TASK_MIN),
    /// JOB_COMPLETION_INDEX with BRUME_SHARD_COUNT (a Kubernetes Indexed Job), or
    /// BRUME_SHARD_INDEX with BRUME_SHARD_COUNT.
    #[arg(long, value_name = "I/N|auto", allow_hyphen_values = true)]
    pub shard: Option<String>,
}

impl ShardArg {
    /// The shard asked for, if any.
    pub fn get(&self) -> anyhow::Result<Option<Shard>> {
        self.shard.as_deref().map(parse).transpose()
    }
}

/// `I/N` or `auto`.
pub fn parse(s: &str) -> anyhow::Result<Shard> {
    let s = s.trim();
    if s == "auto" {
        return shard::from_environment(|k| std::env::var(k).ok())
            .context("--shard auto: reading the batch engine's variables");
    }
    let Some((i, n)) = s.split_once('/') else {
        bail!("--shard: expected I/N (0-based index I < count N) or auto, got `{s}`");
    };
    let num = |v: &str, what: &str| -> anyhow::Result<usize> {
        v.trim().parse::<usize>().map_err(|_| {
            anyhow::anyhow!(
                "--shard: expected I/N with {what} a non-negative integer (at most {}), got `{s}`",
                shard::MAX_SHARDS
            )
        })
    };
    let (i, n) = (num(i, "I")?, num(n, "N")?);
    Shard::new(i, n).context("--shard")
}

/// The keys every part has: the named inputs' hashes, and one hash over every file the run has
/// read (the scene's own files too: its fogmap, meshes, extinction volume).
pub fn input_keys(inputs: &[(&str, &Path)]) -> anyhow::Result<Fingerprint> {
    let mut k = Fingerprint::new();
    for (name, p) in inputs {
        k = k.with_file(format!("input.{name}"), p)?;
    }
    let read = brume::io::guard::inputs_read();
    Ok(k.with_files("inputs.read", &read)?)
}

/// Writes `meta`'s part with `data` and reports it.
pub fn write(g: Global, meta: &PartMeta, data: &[f64], inputs: &[&Path]) -> anyhow::Result<u8> {
    let json = shard::write_part(meta, data, &brume::io::provenance::Provenance::new(inputs))?;
    if !g.quiet {
        eprintln!(
            "shard {}: {} {}..{} of {} written to {}",
            meta.shard.label(),
            meta.unit,
            meta.start,
            meta.end,
            meta.total,
            json.display()
        );
    }
    Ok(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shard_values_are_parsed_or_refused_naming_the_flag() {
        assert_eq!(parse("3/8").unwrap(), Shard { index: 3, count: 8 });
        assert_eq!(parse(" 0/1 ").unwrap(), Shard::WHOLE);
        for bad in [
            "0/0",
            "3/2",
            "-1/2",
            "1/0",
            "a/b",
            "3",
            "1/99999999999999999999999",
            "2/2000000",
        ] {
            let e = format!("{:#}", parse(bad).unwrap_err());
            assert!(e.starts_with("--shard"), "{bad}: {e}");
        }
    }
}
