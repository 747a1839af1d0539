#!/usr/bin/env bash
# A crate depending on brume with `default-features = false` gets the numerics only: it builds
# (cargo check), and none of the command line's dependencies is in its tree.
# Pinned to brume's own Cargo.lock, with its own target dir under target/; offline when the
# crates are already in the local registry (after `cargo test`), else through the registry.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
dir=target/lean-crate
rm -rf "$dir/src" && mkdir -p "$dir/src"
cat > "$dir/Cargo.toml" <<TOML
[package]
name = "lean-user"
version = "0.0.0"
edition = "2021"
publish = false

[dependencies]
brume = { path = "$root", default-features = false }

[workspace]
TOML
cat > "$dir/src/lib.rs" <<'RS'
//! Uses the numerics the way a GPU crate would.
pub fn julia_len() -> usize {
    let p = brume::fogmap::JuliaParams::default();
    brume::fogmap::julia(&p).map(|v| v.len()).unwrap_or(0)
}
RS
cp Cargo.lock "$dir/Cargo.lock"
cd "$dir"
net=--offline
cargo tree --offline --quiet >/dev/null 2>&1 || net=
tree=$(cargo tree $net --edges normal,build --prefix none)
bad=0
for dep in clap indicatif plotters anyhow ctrlc pyo3 numpy; do
  if grep -qE "^$dep v" <<<"$tree"; then
    echo "lean crate: $dep is in the dependency tree of brume with default-features = false" >&2
    bad=1
  fi
done
[ "$bad" = 0 ] || exit 1
CARGO_TARGET_DIR="$root/$dir/target" cargo check $net --quiet
echo "lean crate: builds without clap, indicatif, plotters, anyhow, ctrlc, pyo3, numpy"
