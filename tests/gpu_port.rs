//! The GPU port: brume's as-stated algorithms written again as WGSL compute shaders, run through
//! wgpu on a Vulkan device (a real GPU or Mesa's lavapipe), and diffed against brume's f64
//! output under `brume budget`'s tolerance map with brume's own comparison code. The port is a
//! client of brume, as a GPU crate would be: it loads scenes, rays and tables through brume's
//! library and contracts, then computes on the device.
//!
//! This is a test binary without libtest (`harness = false`): it prints one line per case and a
//! table per case, and exits non-zero if a case fails. On a machine without a Vulkan driver it
//! prints one line saying the port was skipped and how to enable it, and passes; with
//! `BRUME_GPU_REQUIRED=1` a missing adapter fails instead. A first argument that is not a flag
//! runs only the cases whose name contains it.

#[path = "gpu/fog.rs"]
mod fog;
#[path = "gpu/harness.rs"]
mod harness;
#[path = "gpu/probe.rs"]
mod probe;
#[path = "gpu/smoke.rs"]
mod smoke;

use std::process::ExitCode;

fn main() -> ExitCode {
    let filter = std::env::args().skip(1).find(|a| !a.starts_with('-'));
    let required = std::env::var(harness::REQUIRED_VAR).is_ok_and(|v| v == "1");
    let gpu = match harness::acquire() {
        harness::Acquired::Ready(g) => g,
        harness::Acquired::Skipped(reason) => {
            if required {
                println!(
                    "gpu_port: FAILED — {reason}, and {}=1 requires the GPU port to run",
                    harness::REQUIRED_VAR
                );
                return ExitCode::FAILURE;
            }
            println!(
                "gpu_port: SKIPPED — the GPU port did not run: {reason}. Install a Vulkan driver \
                 (Debian: apt-get install mesa-vulkan-drivers libvulkan1) or use a machine with a \
                 GPU; set {}=1 to make a missing adapter a failure.",
                harness::REQUIRED_VAR
            );
            return ExitCode::SUCCESS;
        }
    };
    println!("gpu_port: device {}", gpu.describe());
    #[allow(unused_mut)]
    let mut failed = 0;
    let wanted = |name: &str| filter.as_deref().is_none_or(|f| name.contains(f));
    let facts = probe::facts(&gpu);
    if wanted("probe") {
        println!("gpu_port: probe {facts:?}");
    }
    failed += fog::run(&gpu, &facts, filter.as_deref());
    failed += smoke::run(&gpu, &facts, &wanted);
    if failed > 0 {
        println!("gpu_port: {failed} case(s) FAILED");
        return ExitCode::FAILURE;
    }
    println!("gpu_port: ok");
    ExitCode::SUCCESS
}
