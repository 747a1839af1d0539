//! # brume
//!
//! A pure-CPU, multithreaded reference implementation and numerical oracle for the algorithms of
//! Anthony Giroud's 2012 thesis *Modeling and real-time rendering of participating media using
//! the GPU*. Every algorithm exists in two forms: **as stated** (what the thesis computes, its
//! approximations included, so a faithful GPU port can be diffed against it) and **exact** (the
//! same quantity to f64 rounding), and the distance between the two is measured.
//!
//! The module tree follows the thesis' data flow:
//!
//! | module | thesis | holds |
//! | --- | --- | --- |
//! | [`bspline`] | 4.2–4.4 | cardinal B-splines N_m, p_k, q_k, ψ_m, a_k/b_k, polynomial pieces |
//! | [`wavelet`] | 4.4–4.5, 9.1.2 | Mallat's transform (1D/2D, boundary modes, orderings), deconstruction |
//! | [`fogmap`] | 10 | Julia-set fogmaps |
//! | [`num`] | — | numerical utilities: polynomials, quadrature, exponential moments, erf differences, compensated sums, the deterministic RNGs |
//! | [`patch`] | 8.3.2.2 | exact segment integrals of φφ/φψ/ψφ/ψψ and the sampled patch tables |
//! | [`grid`] | 8.3.3, 12.3 | dense grids with world placement; 2D and 3D DDA; the triangle grid |
//! | [`geometry`] | 12.3.3, 12.3.5 | ray–box clipping, triangles |
//! | [`fog`] | 8, 9, 11 | the fog model, scenes, ray integrators, sun single scattering |
//! | [`smoke`] | 12 | RBFs, injection, voxelisation, occlusion propagation, smoke renderer |
//! | [`shard`] | — | scale-out on batch engines: the partition into shards, their parts, the merge |
//! | [`oracle`] | — | metrics, diff, error budgets, sweeps |
//! | [`stress`] | — | the stress suite: every algorithm at its extremes against independent references, and the mutation fuzzing of every parser and entry point |
//! | [`real`] | — | GPU emulation: the f64 oracle, emulated f32 (FMA, fast exp/rcp), storage rounding, the [`real::Arith`] enum and its dispatch |
//! | [`camera`] | — | the pinhole camera shared by fog and smoke scenes |
//! | [`image`] | — | the rendered image of both halves, its pixel loop, EXR and sRGB PNG writers |
//! | [`io`] | — | `.npy`, EXR, PNG, JSON manifests, atomic writes, validation |
//! | [`fixed_array`] | — | fixed-length arrays in scene files: readers that refuse any other length |
//! | [`error`] | — | the library's one error type |
//!
//! Transcendental functions go through the `libm` crate so results are bit-identical across
//! platforms, and every parallel loop writes disjoint outputs in a fixed order so results are
//! bit-identical whatever the number of rayon threads. `notes/architecture.md` follows the data
//! flow through these modules by function name and gives the design's reasons.
//!
//! # Features
//! - `cli` (default): the `brume` binary and what only it needs (clap, indicatif, anyhow,
//!   ctrlc) and `plot`. A crate depending on brume with `default-features = false` builds the
//!   numerics alone.
//! - `plot`: `oracle::sweep::plot_png` (plotters).
//! - `python`: the Python extension module `brume` (PyO3, numpy), built by maturin from
//!   `pyproject.toml`; it adds no Rust API.
//!
//! brume's comparable results ([`image::Image`], [`io::Field`], [`io::Array`],
//! [`grid::Grid3`]) implement `approx`'s `AbsDiffEq`, `RelativeEq` and `UlpsEq`.

pub mod bspline;
pub mod camera;
pub mod error;
pub mod fixed_array;
pub mod fog;
pub mod fogmap;
pub mod geometry;
pub mod grid;
pub mod image;
pub mod io;
pub mod num;
pub mod oracle;
pub mod patch;
pub mod real;
pub mod shard;
pub mod smoke;
pub mod stress;
pub mod wavelet;

/// The Python extension module (feature `python`; no public Rust API).
#[cfg(feature = "python")]
mod python;

mod approx_eq;

pub use error::{Error, Result};

/// The vector types of brume's public API (`DVec3` positions and directions, ...), re-exported so
/// a crate depending on brume uses the same glam version.
pub use glam;

/// The README's examples, compiled and run as doc tests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
