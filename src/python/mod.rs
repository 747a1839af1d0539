//! The Python extension module `brume._brume` (feature `python`, built by maturin from
//! `pyproject.toml`; the package `src/python/brume/` re-exports it as `brume` and types it in
//! `__init__.pyi`): numpy arrays in and out, the GIL released while brume computes, brume's
//! errors raised as `brume.BrumeError` (a `ValueError`) with brume's message.
//!
//! Each function mirrors a command of the CLI with the same defaults, and returns what that
//! command writes (arrays for `.npy` files, dicts for JSON files and images), bit for bit in
//! float64 (the CLI's EXR and f32 `.npy` files hold the same values rounded to float32).
//! Wherever a function takes a scene it accepts the path of the scene TOML or a scene object
//! (`FogScene`, `SmokeScene`); rays are K×7 arrays (origin xyz, direction xyz, t_max).
//!
//! | file | holds |
//! | --- | --- |
//! | `errors.rs` | `BrumeError` and the mapping of [`crate::Error`] onto it |
//! | `convert.rs` | numpy in (zero-copy for C-contiguous float64) and out (no copy), paths, JSON, images |
//! | `wavelet.rs` | `wavelet_decompose`, `wavelet_reconstruct`, `fogmap_julia` |
//! | `fog.rs` | `FogScene`, `fog_rays`, `fog_optical_depth`, `fog_render` |
//! | `smoke.rs` | `SmokeScene`, `optical_depths`, `occlusion_volume`, `render` |
//! | `oracle.rs` | `compare`, `budget`, `read_field` |
//! | `shard.rs` | the parts of `shard=(i, n)` calls and `merge` |

mod convert;
mod errors;
mod fog;
mod oracle;
mod shard;
mod smoke;
mod wavelet;

use pyo3::prelude::*;

/// brume: the pure-CPU reference implementation and numerical oracle of Giroud (2012), from
/// Python.
#[pymodule]
#[pyo3(name = "_brume")]
fn brume_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("BrumeError", py.get_type::<errors::BrumeError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<fog::FogScene>()?;
    m.add_class::<smoke::SmokeScene>()?;
    m.add_function(wrap_pyfunction!(wavelet::wavelet_decompose, m)?)?;
    m.add_function(wrap_pyfunction!(wavelet::wavelet_reconstruct, m)?)?;
    m.add_function(wrap_pyfunction!(wavelet::fogmap_julia, m)?)?;
    m.add_function(wrap_pyfunction!(fog::fog_rays, m)?)?;
    m.add_function(wrap_pyfunction!(fog::fog_optical_depth, m)?)?;
    m.add_function(wrap_pyfunction!(fog::fog_render, m)?)?;
    m.add_function(wrap_pyfunction!(smoke::optical_depths, m)?)?;
    m.add_function(wrap_pyfunction!(smoke::occlusion_volume, m)?)?;
    m.add_function(wrap_pyfunction!(smoke::render, m)?)?;
    m.add_function(wrap_pyfunction!(oracle::compare, m)?)?;
    m.add_function(wrap_pyfunction!(oracle::budget, m)?)?;
    m.add_function(wrap_pyfunction!(oracle::read_field, m)?)?;
    m.add_function(wrap_pyfunction!(shard::merge, m)?)?;
    Ok(())
}
