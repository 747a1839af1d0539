//! Scale-out on existing batch engines: one batch job cut into `N` shards that run anywhere (a
//! Slurm job array, a Kubernetes Indexed Job, a Dask or Ray cluster), each writing its own part,
//! and the parts merged back into exactly the output of one run.
//!
//! | file | holds |
//! | --- | --- |
//! | `partition.rs` | [`Shard`] (index `I` of `N`) and the one partition of `K` work items into `N` contiguous ranges |
//! | `environment.rs` | [`Shard`] from a batch engine's index variables (Slurm, Kubernetes, [`SHARD_COUNT_VARIABLE`]) |
//! | `fingerprint.rs` | [`Fingerprint`]: the inputs and options a shard ran with (FNV-1a 128 of file bytes, option values) |
//! | `part.rs` | [`PartMeta`], a part's JSON sidecar, and the part files' names beside the output |
//! | `merge.rs` | [`merge_parts`] / [`check_set`]: refuse missing, duplicate or mismatched parts, then reassemble |
//!
//! The work of every sharded command is a list of `K` independent items (image rows, rays,
//! points, animation frames, sweep points), each computed by the same code whatever the other
//! items are; a shard computes the items of its range ([`Shard::range`]) and writes them, in
//! f64 (lossless: every f16, f32 and f64 value is exact in f64), with a sidecar recording the
//! shard, the range, the total and the fingerprint. The merge concatenates the ranges in index
//! order, so the merged data are the single run's bit for bit, and the output is then written by
//! the same writer as a single run.

pub mod environment;
pub mod fingerprint;
pub mod image;
pub mod merge;
pub mod part;
pub mod partition;

pub use environment::{from_environment, SHARD_COUNT_VARIABLE};
pub use fingerprint::{fnv1a_128, Fingerprint};
pub use image::{image_item_shape, image_keys, merged_image};
pub use merge::{check_set, merge_parts, merge_read, Merged};
pub use part::{part_paths, read_part, write_part, PartMeta, PART_SCHEMA_VERSION};
pub use partition::{in_whole, Shard, MAX_SHARDS};
