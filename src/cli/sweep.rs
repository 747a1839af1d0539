//! `brume sweep SCENE --knob NAME --values …` (being written).

use super::Global;

#[derive(clap::Args, Debug)]
pub struct Args {}

pub fn run(_a: Args, _g: Global) -> anyhow::Result<u8> {
    anyhow::bail!("`brume sweep` is not written yet")
}
