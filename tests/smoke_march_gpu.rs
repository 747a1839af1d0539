//! The stated render's march generic over `brume::real::Real` (issue 5, error budgets): the f64
//! instantiation against the pre-change march, the emulated f32 march against an independent
//! plain-f32 re-implementation, and the render budget's coverage.

use brume::io::{read_npy, write_npy, Dtype};
use brume::smoke::render::{render_emulated, render_scene, GpuEmulation, RenderMethod, SweepArith};
use brume::smoke::{InjectMode, Layout, Sampler, Scene};
use std::path::{Path, PathBuf};

fn fixture(name: &str, w: u32, h: u32) -> Scene {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/smoke");
    let mut sc = Scene::load(&root.join(name)).unwrap();
    sc.camera = sc.camera.clone().map(|mut c| {
        c.width = w;
        c.height = h;
        c
    });
    sc
}

fn flat(i: &brume::smoke::render::Image) -> Vec<f64> {
    i.rgb.iter().flatten().copied().collect()
}

/// The renders recorded in tests/data/smoke_march_prechange.npy: the particles (trilinear and
/// nearest) and the teapot box, 16×12 pixels, Stated and Corrected, and the stated render
/// under three f64-march emulations (f16 storage, f32 + FMA sweep, 8-bit weights).
fn prechange_renders() -> Vec<f64> {
    let mut out = Vec::new();
    let mut near = fixture("fig12_4_particles.toml", 16, 12);
    near.sampler = Sampler::Nearest;
    let scenes = [
        fixture("fig12_4_particles.toml", 16, 12),
        near,
        fixture("teapot_box.toml", 16, 12),
    ];
    for sc in &scenes {
        for m in [RenderMethod::Stated, RenderMethod::Corrected] {
            out.extend(flat(&render_scene(sc, Layout::Xyz, m, 1).unwrap()));
        }
        let mut pt = sc.clone();
        pt.inject_mode = InjectMode::Point;
        for em in [
            GpuEmulation {
                storage: Dtype::F16,
                ..GpuEmulation::ORACLE
            },
            GpuEmulation {
                sweep: SweepArith::F32Fma,
                ..GpuEmulation::ORACLE
            },
            GpuEmulation {
                filter8: true,
                ..GpuEmulation::ORACLE
            },
        ] {
            out.extend(flat(&render_emulated(&pt, em).unwrap()));
        }
    }
    out
}

fn prechange_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/smoke_march_prechange.npy")
}

/// Writes tests/data/smoke_march_prechange.npy. Run once, on the code *before* the march became
/// generic (commit 2028272): `cargo test --release --test smoke_march_gpu -- --ignored record`.
#[test]
#[ignore]
fn record_prechange_renders() {
    let v = prechange_renders();
    write_npy(&prechange_path(), &[v.len()], &v, Dtype::F64).unwrap();
}

/// Reference: the renders of the march as it was before it became generic over `Real` (the
/// plain-f64 `Prepared::march` of commit 2028272), recorded by that code. The f64 instantiation
/// must reproduce every value bit for bit, for both marchers and every f64-march emulation.
#[test]
fn march_f64_instantiation_equals_prechange_f64_march() {
    let before = read_npy(&prechange_path()).unwrap();
    let now = prechange_renders();
    assert_eq!(before.shape, vec![now.len()]);
    assert!(before.data.iter().filter(|v| **v != 0.0).count() > 2000);
    for (k, (a, b)) in now.iter().zip(&before.data).enumerate() {
        assert_eq!(a.to_bits(), b.to_bits(), "value {k}: {a} vs {b}");
    }
}
