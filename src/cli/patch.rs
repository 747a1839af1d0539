//! `brume patch` (being written).

use super::Global;

#[derive(clap::Subcommand, Debug)]
pub enum Command {}

pub fn run(c: Command, _g: Global) -> anyhow::Result<u8> {
    match c {}
}
