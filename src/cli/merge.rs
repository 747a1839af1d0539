//! `brume merge PART... [--out OUT]`: the parts of a `--shard I/N` run reassembled into the
//! output the single run writes, by the same writer. The checks (every shard once, one run) and
//! the reassembly are the library's ([`brume::shard::merge_parts`]); this file writes and
//! prints.

use super::global::Global;
use anyhow::{bail, Context};
use brume::io::{write_npy, Dtype};
use brume::shard::Merged;
use std::path::{Path, PathBuf};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The parts: the sidecars OUT.shard-IIII-of-NNNN.json (or their .npy files) of every shard
    /// of one run, in any order.
    #[arg(required = true, num_args = 1..)]
    pub parts: Vec<PathBuf>,
    /// The merged output (default: the run's own --out, recorded in the parts). A render's PNG
    /// preview goes beside it (OUT with .png) unless the run named one with --png.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub fn run(a: Args, g: Global) -> anyhow::Result<u8> {
    let m = brume::shard::merge_parts(&a.parts)?;
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(&m.meta.output));
    let provenance = brume::io::provenance::Provenance::new(&a.parts);
    match m.meta.command.as_str() {
        "fog render" | "smoke render" => {
            let png = match m.key("output.png")? {
                "(default)" => out.with_extension("png"),
                p => PathBuf::from(p),
            };
            brume::io::guard::precheck_outputs(&[&out, &png])?;
            let dtype = Dtype::parse(m.key("output.dtype")?).context("output.dtype")?;
            let img = brume::shard::merged_image(&m)?;
            img.write_as(&out, Some(&png), dtype, &provenance)?;
        }
        "fog optical-depth" | "smoke optical-depth" => {
            write_npy(&out, &[m.meta.total], &m.data, Dtype::F64)?;
        }
        "fog rays" => write_npy(&out, &m.shape, &m.data, Dtype::F64)?,
        "fogmap julia" => julia(&m, &out)?,
        "sweep" => super::sweep::write_merged(&m, &out, g)?,
        other => bail!(
            "{}: parts of `{other}`, which brume merge does not know",
            a.parts[0].display()
        ),
    }
    if !g.quiet {
        eprintln!(
            "{} shard(s) of `{}` ({} {}) merged into {}",
            a.parts.len(),
            m.meta.command,
            m.meta.total,
            m.meta.unit,
            out.display()
        );
    }
    Ok(0)
}

fn julia(m: &Merged, out: &Path) -> anyhow::Result<()> {
    let &[_, h, w] = m.shape.as_slice() else {
        bail!(
            "{}: julia frames of shape [F, H, W] expected, got {:?}",
            m.meta.sidecar_name(),
            m.shape
        );
    };
    let n = (h * w).max(1);
    super::fogmap::write_frames(out, w, h, m.data.chunks(n).take(m.meta.total))
}
