//! `brume demo` (being written).

use super::Global;

#[derive(clap::Args, Debug)]
pub struct Args {}

pub fn run(_a: Args, _g: Global) -> anyhow::Result<u8> {
    anyhow::bail!("`brume demo` is not written yet")
}
