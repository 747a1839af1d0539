//! Smoke (ch. 12): voxelisation and rendering against independent references.

mod support;
use brume::grid::Grid3;
use brume::grid::TriGrid;
use brume::num::rng::Lcg;
use brume::smoke::mesh::{self, check_mesh, Mesh};
use brume::smoke::optical_depth::exact_rbf;
use brume::smoke::propagate::{Propagation, Propagator};
use brume::smoke::render::{render, RenderMethod, Setup};
use brume::smoke::scene::Material;
use brume::smoke::voxelise::{voxelise, Mode};
use brume::smoke::{Layout, Scene};
use glam::DVec3;
use std::path::Path;
use support::in_pool;

fn mesh_of(positions: Vec<DVec3>, mut triangles: Vec<[u32; 3]>, extinction: f64) -> Mesh {
    let check = check_mesh(&positions, &mut triangles);
    Mesh {
        path: "test".into(),
        positions,
        triangles,
        check,
        extinction,
        material: Material {
            diffuse: [0.8; 3],
            specular: [0.0; 3],
            shininess: 1.0,
            ambient: [0.0; 3],
        },
    }
}

fn teapot_mesh() -> Mesh {
    let (mut p, t) = mesh::teapot(6);
    for v in p.iter_mut() {
        *v = *v * 0.25 + DVec3::new(0.0, -0.9, 0.0);
    }
    mesh_of(p, t, 50.0)
}

/// Reference: every voxel marked by the thesis' slice rasterisation contains a point of the
/// surface, so it must be in the exact conservative set.
#[test]
fn slice_voxelisation_is_a_subset_of_conservative_on_the_teapot() {
    let m = teapot_mesh();
    let (min, max) = (DVec3::splat(-1.0), DVec3::splat(1.0));
    let c = voxelise(
        std::slice::from_ref(&m),
        [24, 24, 24],
        min,
        max,
        Mode::Conservative,
    );
    let s = voxelise(
        std::slice::from_ref(&m),
        [24, 24, 24],
        min,
        max,
        Mode::Slices,
    );
    let (mut nc, mut ns, mut full) = (0, 0, 0);
    for (a, b) in c.density.data.iter().zip(&s.density.data) {
        if *b > 0.0 {
            ns += 1;
            assert!(*a > 0.0, "slice voxel outside the conservative set");
            if *b == 50.0 {
                full += 1;
            }
        }
        if *a > 0.0 {
            nc += 1;
        }
    }
    assert!(ns > 0 && ns < nc);
    eprintln!("teapot 24³: conservative {nc} voxels, slices {ns} ({full} seen by all three)");
    // normals are unit length where set
    for n in &c.normal.data {
        let l = DVec3::from_array(*n).length();
        assert!(l == 0.0 || (l - 1.0).abs() < 1e-12);
    }
}

/// A wall thinner than a cell: the conservative voxelisation marks the cells it crosses, so
/// light is blocked behind it (exact: the wall's extinction × the cell length at least).
#[test]
fn thin_wall_blocks_light_in_conservative_mode() {
    let x = 0.52; // inside cell 4 of 8 (0.5 .. 0.625)
    let p = vec![
        DVec3::new(x, -1.0, -1.0),
        DVec3::new(x, 2.0, -1.0),
        DVec3::new(x, 2.0, 2.0),
        DVec3::new(x, -1.0, 2.0),
    ];
    let wall = mesh_of(p, vec![[0, 1, 2], [0, 2, 3]], 40.0);
    let (min, max) = (DVec3::ZERO, DVec3::ONE);
    let v = voxelise(&[wall], [8, 8, 8], min, max, Mode::Conservative);
    for i in 0..8 {
        for j in 0..8 {
            for k in 0..8 {
                let d = v.density.data[v.density.index(i, j, k)];
                assert_eq!(d > 0.0, i == 4, "cell {i},{j},{k}");
            }
        }
    }
    let light = DVec3::new(0.1875, 0.5625, 0.5625);
    let t = Propagator::new(Propagation::Corrected)
        .run(&v.density, light)
        .unwrap();
    let front = t.data[t.index(3, 4, 4)];
    let behind = t.data[t.index(6, 4, 4)];
    assert!(
        front == 0.0 && behind >= 40.0 * 0.125 * 0.99,
        "{front} {behind}"
    );
}

/// 12.3.5.2's offset: a closed box lit from above; its top face lies inside voxels that face
/// the light, whose extinction is moved one cell down, so the top is lit; the bottom face
/// (facing away) keeps its voxels and stays shadowed.
#[test]
fn self_occlusion_offset_lights_faces_towards_the_light_only() {
    let scene = Scene::parse(
        r#"
[volume]
min = [0, 0, 0]
max = [1, 1, 1]
extinction_resolution = [16, 16, 16]
occlusion_resolution = [16, 16, 16]
[[light]]
position = [0.53125, 0.96875, 0.53125]
intensity = 1
"#,
        Path::new("mem.toml"),
    )
    .unwrap();
    // cube [0.3, 0.7]³ with outward normals
    let (lo, hi) = (0.3, 0.7);
    let p: Vec<DVec3> = (0..8)
        .map(|i| {
            DVec3::new(
                if i & 1 == 1 { hi } else { lo },
                if i & 2 == 2 { hi } else { lo },
                if i & 4 == 4 { hi } else { lo },
            )
        })
        .collect();
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    let mut t = Vec::new();
    for q in quads {
        t.push([q[0], q[1], q[2]]);
        t.push([q[0], q[2], q[3]]);
    }
    let cube = mesh_of(p, t, 100.0);
    assert!(cube.check.well_formed());
    let vox = voxelise(
        &[cube],
        [16; 3],
        scene.volume.min,
        scene.volume.max,
        Mode::Conservative,
    );
    let medium = Grid3::filled([16; 3], scene.volume.min, scene.volume.max, 0.0);
    let mut density = medium.clone();
    density.data = vox.density.data.clone();
    let ev = brume::smoke::ExtinctionVolume {
        medium,
        geometry: vox.density,
        normal: vox.normal,
        density,
        cutoff_bound: 0.0,
        meshes: Vec::new(),
    };
    let s = scene.lights[0].position;
    let k = brume::smoke::light_extinction(&ev, s);
    let tau = Propagator::new(Propagation::Corrected).run(&k, s).unwrap();
    let top = tau.data[tau.index(8, 11, 8)]; // the cell holding y = 0.7 (0.6875 .. 0.75)
    let bottom = tau.data[tau.index(8, 4, 8)]; // y = 0.3 (0.25 .. 0.3125)
    let raw = Propagator::new(Propagation::Corrected)
        .run(&ev.density, s)
        .unwrap();
    assert!(top < 1e-9, "top face optical depth {top}");
    assert!(raw.data[raw.index(8, 11, 8)] > 1.0);
    // on the axis through the light, the corrected volume equals the exact DDA through the
    // light's extinction: the moved top layer (one full cell, 100·h) plus half the bottom voxel
    let e = brume::smoke::optical_depth::dda(&k, tau.cell_center(8, 4, 8), s);
    assert!((bottom - e).abs() < 1e-12 * e, "{bottom} vs {e}");
    assert!(
        (bottom - 1.5 * 100.0 / 16.0).abs() < 1e-12,
        "bottom face optical depth {bottom}"
    );
}

#[test]
fn triangle_grid_equals_brute_force_hits() {
    let m = teapot_mesh();
    let grid = TriGrid::new(std::slice::from_ref(&m));
    let mut lcg = Lcg(17);
    let mut r = || lcg.f() * 2.0 - 1.0;
    for _ in 0..300 {
        let o = DVec3::new(r(), r(), r()) * 1.5;
        let target = DVec3::new(r() * 0.8, -0.9 + 0.4 * (r() + 1.0), r() * 0.5);
        let d = (target - o).normalize();
        let brute = mesh::first_hit(std::slice::from_ref(&m), o, d, f64::INFINITY).map(|h| h.0);
        let fast = grid.first_hit(o, d, 0.0, f64::INFINITY).map(|h| h.0);
        assert_eq!(brute, fast);
        let b1 = brume::smoke::mesh::segment_blocked(std::slice::from_ref(&m), o, target);
        assert_eq!(b1, grid.blocked(o, target));
    }
}

fn write_const_ev(dir: &Path, n: usize, k: f64) -> std::path::PathBuf {
    let p = dir.join("ev.npy");
    brume::io::write_npy(&p, &[n, n, n], &vec![k; n * n * n], brume::io::Dtype::F64).unwrap();
    p
}

/// Reference: Algorithm 13 re-derived by hand for a homogeneous EV, a light at a cell centre
/// and an axis-aligned view ray, using the closed-form as-stated OPV (M + 1)·K·h and explicit
/// sample positions — no sampler, no propagation code.
#[test]
fn stated_render_matches_hand_computed_algorithm13_sum() {
    let dir = tempfile::tempdir().unwrap();
    let (n, kk, j, dt): (usize, f64, f64, f64) = (8, 0.7, 2.0, 0.1);
    write_const_ev(dir.path(), n, kk);
    let text = format!(
        r#"
[volume]
min = [0, 0, 0]
max = [1, 1, 1]
extinction_resolution = [{n}, {n}, {n}]
occlusion_resolution = [{n}, {n}, {n}]
extinction = "ev.npy"
[[light]]
position = [0.5625, 0.5625, 0.5625]
intensity = {j}
[camera]
position = [0.5625, 0.5625, 2.0]
target = [0.5625, 0.5625, 0.0]
up = [0, 1, 0]
fov = 30
resolution = [1, 1]
[render]
step = {dt}
"#
    );
    let sp = dir.path().join("s.toml");
    std::fs::write(&sp, text).unwrap();
    let scene = Scene::load(&sp).unwrap();
    let prep = RenderMethod::Stated.build(&scene, Layout::Xyz).unwrap();
    let img = render(prep.as_ref(), 1, None);
    let h = 1.0 / n as f64;
    let depth = 2.0; // box exit at z = 0
    let nb = (depth / dt).floor() as usize;
    let (mut dens, mut rad) = (0.0, 0.0);
    for k in 0..=nb {
        let z: f64 = 2.0 - k as f64 * dt;
        if !(0.0..1.0).contains(&z) {
            continue;
        }
        let iz = (z / h).floor() as usize;
        dens += kk;
        let occ = (iz.abs_diff(4) + 1) as f64 * kk * h;
        let att = 1.0 / (z - 0.5625).powi(2);
        rad += kk * j * att * (-dens - occ).exp();
    }
    let got = img.radiance[0][0];
    assert!((got - rad).abs() <= 1e-12 * rad, "{got} vs {rad}");
}

const GLOW: &str = r#"
[volume]
min = [-1, -1, -1]
max = [1, 1, 1]
extinction_resolution = [16, 16, 16]
occlusion_resolution = [16, 16, 16]
[[rbf]]
center = [0, 0, 0]
density = 0.4
inverse_width = 0.4
[[rbf]]
center = [0.3, 0.05, -0.2]
density = 2.0
inverse_width = 5.0
[[light]]
position = [0.02, 0.03, 0.1]
intensity = 1.0
[camera]
position = [0, 0, 3]
target = [0, 0, 0]
up = [0, 1, 0]
fov = 40
resolution = [8, 8]
[render]
tolerance = 1e-7
"#;

/// Reference: a brute-force midpoint sum in t (not θ) with 400 000 samples of eq. 12.6, the
/// optical depths in closed form. The light passes 0.036 from the ray (fig. 12.6's glow).
#[test]
fn exact_render_matches_brute_force_quadrature_near_a_light() {
    let scene = Scene::parse(GLOW, Path::new("glow.toml")).unwrap();
    let prep = RenderMethod::Exact.build(&scene, Layout::Xyz).unwrap();
    let o = DVec3::new(0.0, 0.0, 3.0);
    let d = DVec3::new(0.0, 0.0, -1.0);
    let got = prep.radiance(o, d)[0];
    let (t0, t1) = (2.0, 4.0);
    let n = 400_000;
    let dt = (t1 - t0) / n as f64;
    let (mn, mx) = (scene.volume.min, scene.volume.max);
    let s = scene.lights[0].position;
    let mut sum = 0.0;
    for i in 0..n {
        let t = t0 + (i as f64 + 0.5) * dt;
        let x = o + t * d;
        let rho = brume::smoke::model::density(&scene.rbfs, x);
        let tau = exact_rbf(&scene.rbfs, mn, mx, o, x) + exact_rbf(&scene.rbfs, mn, mx, x, s);
        sum += rho / (4.0 * std::f64::consts::PI * (x - s).length_squared()) * (-tau).exp() * dt;
    }
    assert!(
        ((got - sum) / sum).abs() < 1e-5,
        "exact {got} vs brute {sum}"
    );
}

/// The consistent variant converges towards the exact reference as the volumes refine; the
/// as-stated one does not (no Δ, no 1/4π).
#[test]
fn corrected_render_converges_to_exact_stated_does_not() {
    let exact_scene = Scene::parse(GLOW, Path::new("glow.toml")).unwrap();
    let exact = render(
        RenderMethod::Exact
            .build(&exact_scene, Layout::Xyz)
            .unwrap()
            .as_ref(),
        1,
        None,
    );
    let mut errs = Vec::new();
    for n in [8, 32] {
        let text = GLOW.replace("[16, 16, 16]", &format!("[{n}, {n}, {n}]"));
        let sc = Scene::parse(&text, Path::new("glow.toml")).unwrap();
        let img = render(
            RenderMethod::Corrected
                .build(&sc, Layout::Xyz)
                .unwrap()
                .as_ref(),
            1,
            None,
        );
        let st = render(
            RenderMethod::Stated
                .build(&sc, Layout::Xyz)
                .unwrap()
                .as_ref(),
            1,
            None,
        );
        let rel = |a: &[glam::DVec3]| {
            let num: f64 = a
                .iter()
                .zip(&exact.radiance)
                .map(|(x, y)| (x[0] - y[0]).abs())
                .sum();
            let den: f64 = exact.radiance.iter().map(|y| y[0]).sum();
            num / den
        };
        errs.push((n, rel(&img.radiance), rel(&st.radiance)));
    }
    eprintln!("relative L1 error vs exact (n, corrected, stated): {errs:?}");
    assert!(errs[1].1 < errs[0].1, "{errs:?}");
    assert!(errs[1].1 < 0.1, "{errs:?}");
    assert!(errs[1].2 > 1.0, "{errs:?}");
}

#[test]
fn rendering_is_bit_identical_with_1_2_8_threads() {
    let text = GLOW.replace("[8, 8]", "[6, 5]");
    let scene = Scene::parse(&text, Path::new("glow.toml")).unwrap();
    for m in [
        RenderMethod::Stated,
        RenderMethod::Corrected,
        RenderMethod::Exact,
    ] {
        let run = || {
            let p = m.build(&scene, Layout::Xyz).unwrap();
            let mut v = render(p.as_ref(), 2, None).radiance;
            for o in p.occlusion() {
                v.extend(o.data.iter().map(|x| glam::DVec3::splat(*x)));
            }
            v
        };
        let a = in_pool(1, run);
        assert_eq!(a, in_pool(2, run), "{m:?}");
        assert_eq!(a, in_pool(8, run), "{m:?}");
    }
}

#[test]
fn render_progress_reports_every_row_once_and_changes_nothing() {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let text = GLOW.replace("[8, 8]", "[6, 5]");
    let scene = Scene::parse(&text, Path::new("glow.toml")).unwrap();
    let p = RenderMethod::Corrected.build(&scene, Layout::Xyz).unwrap();
    let rows = AtomicUsize::new(0);
    let with = in_pool(3, || {
        render(
            p.as_ref(),
            2,
            Some(&|| {
                rows.fetch_add(1, Ordering::Relaxed);
            }),
        )
    });
    assert_eq!(
        rows.load(Ordering::Relaxed),
        p.setup().camera.height as usize
    );
    assert_eq!(with.radiance, render(p.as_ref(), 2, None).radiance);
}

#[test]
fn propagation_progress_reports_every_light_once_and_changes_nothing() {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/smoke");
    let mut scene = Scene::load(&root.join("fig12_6_glow.toml")).unwrap();
    // three lights (the scene has one): two more at other places in the box
    for k in [0.25, 0.75] {
        let mut l = scene.lights[0].clone();
        l.position = scene.volume.min + k * (scene.volume.max - scene.volume.min);
        scene.lights.push(l);
    }
    let ev = brume::smoke::extinction_volume(&scene, Layout::Xyz).unwrap();
    let lights = AtomicUsize::new(0);
    let with = in_pool(3, || {
        let tick = || {
            lights.fetch_add(1, Ordering::Relaxed);
        };
        Propagator::new(Propagation::Stated)
            .volumes(
                &brume::smoke::SceneLights::new(&scene, &ev).unwrap(),
                Some(&tick),
            )
            .unwrap()
    });
    assert_eq!(lights.load(Ordering::Relaxed), 3);
    let without = Propagator::new(Propagation::Stated)
        .volumes(&brume::smoke::SceneLights::new(&scene, &ev).unwrap(), None)
        .unwrap();
    assert_eq!(with.len(), without.len());
    for (a, b) in with.iter().zip(&without) {
        assert_eq!(a.data, b.data);
    }
}

#[test]
fn reference_scenes_load_and_render() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/smoke");
    for f in [
        "fig12_4_particles.toml",
        "fig12_6_glow.toml",
        "teapot_box.toml",
    ] {
        let mut s = Scene::load(&root.join(f)).unwrap();
        let mut cam = s.camera.clone().unwrap();
        cam.width = 8;
        cam.height = 6;
        s.camera = Some(cam);
        let p = RenderMethod::Corrected.build(&s, Layout::Xyz).unwrap();
        let img = render(p.as_ref(), 1, None);
        assert!(img
            .radiance
            .iter()
            .all(|p| p.to_array().iter().all(|v| v.is_finite() && *v >= 0.0)));
        assert!(img.radiance.iter().any(|p| p[0] > 0.0), "{f} is black");
    }
}

/// The incremental pipeline against fresh computations: moving one light re-propagates only
/// that light, changing the medium re-injects and re-propagates all, and every result equals
/// `extinction_volume` + `Propagator::volumes` computed from scratch, bit for bit.
#[test]
fn pipeline_recomputes_only_what_changed_and_matches_fresh_results() {
    use brume::smoke::pipeline::Pipeline;
    let mut scene = Scene::parse(GLOW, Path::new("glow.toml")).unwrap();
    scene.lights.push(brume::smoke::Light {
        position: DVec3::new(-0.5, 0.2, 0.3),
        intensity: [1.0; 3],
    });
    let mut p = Pipeline::new(Propagation::Stated, Mode::Conservative);
    let u = p.update(&scene, Layout::Xyz).unwrap();
    assert!(u.injected && u.voxelised && u.propagated == vec![0, 1]);
    let u = p.update(&scene, Layout::Xyz).unwrap();
    assert!(!u.injected && !u.voxelised && u.propagated.is_empty());
    scene.lights[1].position.x += 0.1;
    let u = p.update(&scene, Layout::Xyz).unwrap();
    assert!(!u.injected && u.propagated == vec![1]);
    let fresh = |s: &Scene| {
        let ev = brume::smoke::extinction_volume(s, Layout::Xyz).unwrap();
        Propagator::new(Propagation::Stated)
            .volumes(&brume::smoke::SceneLights::new(s, &ev).unwrap(), None)
            .unwrap()
    };
    let f = fresh(&scene);
    for (a, b) in p.occlusion().iter().zip(&f) {
        assert_eq!(a.data, b.data);
    }
    scene.rbfs[1].density = 3.0;
    let u = p.update(&scene, Layout::Xyz).unwrap();
    assert!(u.injected && !u.voxelised && u.propagated == vec![0, 1]);
    let f = fresh(&scene);
    for (a, b) in p.occlusion().iter().zip(&f) {
        assert_eq!(a.data, b.data);
    }
    // an empty medium is not swept; its optical depths are 0
    scene.rbfs.clear();
    p.update(&scene, Layout::Xyz).unwrap();
    assert!(p
        .occlusion()
        .iter()
        .all(|g| g.data.iter().all(|&v| v == 0.0)));
}

#[test]
fn voxelisation_is_bit_identical_with_1_2_8_threads() {
    let m = teapot_mesh();
    for mode in [Mode::Conservative, Mode::Slices] {
        let run = || {
            let v = voxelise(
                std::slice::from_ref(&m),
                [20, 18, 22],
                DVec3::splat(-1.0),
                DVec3::splat(1.0),
                mode,
            );
            (v.density.data, v.normal.data)
        };
        let a = in_pool(1, run);
        assert_eq!(a, in_pool(2, run));
        assert_eq!(a, in_pool(8, run));
    }
}

// ------------------------------------------------- empty-space skipping

fn bits(img: &brume::smoke::render::Image) -> Vec<[u64; 3]> {
    img.radiance
        .iter()
        .map(|p| [p[0].to_bits(), p[1].to_bits(), p[2].to_bits()])
        .collect()
}

/// Renders with no skipping (reference: every sample evaluated), with per-cell skipping only,
/// and with bricks; returns (all three images the same bits, samples skipped with bricks).
fn skip_vs_full(scene: &Scene, m: RenderMethod) -> (bool, u64) {
    let mut setup = Setup::new(scene, Layout::Xyz).unwrap();
    setup.skip_empty = false;
    let full = m.build_from(setup).unwrap();
    let a = render(full.as_ref(), 1, None);
    assert_eq!(
        full.setup()
            .skipped
            .load(std::sync::atomic::Ordering::Relaxed),
        0,
        "skip_empty = false skips nothing"
    );
    let mut setup = Setup::new(scene, Layout::Xyz).unwrap();
    setup.skip_bricks = false;
    let cells = m.build_from(setup).unwrap();
    let c = render(cells.as_ref(), 1, None);
    assert_eq!(
        cells
            .setup()
            .brick_jumps
            .load(std::sync::atomic::Ordering::Relaxed),
        0,
        "skip_bricks = false jumps no brick"
    );
    let skip = m.build(scene, Layout::Xyz).unwrap();
    let b = render(skip.as_ref(), 1, None);
    let jumps = skip
        .setup()
        .brick_jumps
        .load(std::sync::atomic::Ordering::Relaxed);
    eprintln!(
        "{m:?}: per-cell skipping skipped {}, with bricks {} in {jumps} jumps",
        cells
            .setup()
            .skipped
            .load(std::sync::atomic::Ordering::Relaxed),
        skip.setup()
            .skipped
            .load(std::sync::atomic::Ordering::Relaxed)
    );
    (
        bits(&a) == bits(&b) && bits(&a) == bits(&c),
        skip.setup()
            .skipped
            .load(std::sync::atomic::Ordering::Relaxed),
    )
}

/// Every skipping test's cases: both samplers × both view marchers, as (the scene with that
/// sampler, the sampler, the marcher).
fn sampler_marcher_cases(scene: &Scene) -> Vec<(Scene, brume::smoke::Sampler, RenderMethod)> {
    let mut cases = Vec::new();
    for sampler in [
        brume::smoke::Sampler::Nearest,
        brume::smoke::Sampler::Trilinear,
    ] {
        let mut sc = scene.clone();
        sc.sampler = sampler;
        for m in [RenderMethod::Stated, RenderMethod::Corrected] {
            cases.push((sc.clone(), sampler, m));
        }
    }
    cases
}

/// A scene in the box [−2, 2]³ (32³ volumes), seen by a 33×25 camera from (0, 0, 5), march
/// step 1/32; `items` holds its `[[rbf]]` and `[[light]]` tables.
fn box_scene(items: &str) -> Scene {
    let text = format!(
        r#"
[volume]
min = [-2.0, -2.0, -2.0]
max = [2.0, 2.0, 2.0]
extinction_resolution = [32, 32, 32]
occlusion_resolution = [32, 32, 32]
{items}
[camera]
position = [0.0, 0.0, 5.0]
target = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
fov = 50.0
resolution = [33, 25]
[render]
step = 0.03125
"#
    );
    Scene::parse(&text, Path::new("box.toml")).unwrap()
}

/// Reference: the same marcher with skipping switched off (every sample evaluated). Skipping
/// must change no bit on the reference scenes, for both marchers and both samplers.
#[test]
fn empty_space_skipping_is_bit_identical_to_full_march_on_reference_scenes() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/smoke");
    for name in [
        "fig12_4_particles.toml",
        "fig12_6_glow.toml",
        "teapot_box.toml",
    ] {
        let scene = Scene::load(&root.join(name)).unwrap();
        for (sc, sampler, m) in sampler_marcher_cases(&scene) {
            let (same, skipped) = skip_vs_full(&sc, m);
            assert!(same, "{name} {sampler:?} {m:?}: skipping changed bits");
            if name == "fig12_4_particles.toml" {
                // the particles' cut-off Gaussians leave the box's corners empty
                assert!(skipped > 0, "{name} {sampler:?} {m:?}: nothing skipped");
            }
            eprintln!("{name} {sampler:?} {m:?}: {skipped} samples skipped");
        }
    }
}

/// A puff in one corner of a large empty box, a light far from it in empty space placed
/// exactly on a camera ray's sample (where 0·(1/r²) = 0·∞ forbids skipping), and one beside
/// the puff: the skip is large, and bit-identical.
#[test]
fn empty_space_skipping_skips_large_empty_region_bit_identically() {
    let scene = box_scene(
        r#"
[[rbf]]
center = [1.2, 1.0, 0.8]
density = 5.0
inverse_width = 6.0
[[light]]
position = [0.0, 0.0, 0.0]
intensity = 1.0
[[light]]
position = [1.2, 1.4, 0.8]
intensity = [0.5, 0.2, 0.1]
"#,
    );
    for (sc, sampler, m) in sampler_marcher_cases(&scene) {
        let (same, skipped) = skip_vs_full(&sc, m);
        assert!(same, "{sampler:?} {m:?}: skipping changed bits");
        // samples per ray ≈ 4/Δ' inside the box; most rays miss the puff entirely
        assert!(
            skipped > 33 * 25 * 64,
            "{sampler:?} {m:?}: only {skipped} samples skipped"
        );
        eprintln!("large empty region, {sampler:?} {m:?}: {skipped} samples skipped");
    }
}

/// Two puffs in opposite corners of a large box (their bounding box is the whole box, so the
/// bbox clip skips nothing), lights beside each and one in the empty middle exactly on a
/// camera ray's sample: the brick jumps skip the empty middle; the image is the same bits as
/// the full march (reference) and the per-cell-only skip.
#[test]
fn brick_skipping_jumps_the_empty_middle_between_two_puffs_bit_identically() {
    let scene = box_scene(
        r#"
[[rbf]]
center = [1.5, 1.5, 1.5]
density = 5.0
inverse_width = 8.0
[[rbf]]
center = [-1.5, -1.5, -1.5]
density = 5.0
inverse_width = 8.0
[[light]]
position = [1.5, 1.0, 1.5]
intensity = 1.0
[[light]]
position = [-1.5, -1.0, -1.5]
intensity = 1.0
[[light]]
position = [0.0, 0.0, 0.0]
intensity = [0.5, 0.2, 0.1]
"#,
    );
    for (sc, sampler, m) in sampler_marcher_cases(&scene) {
        let (same, skipped) = skip_vs_full(&sc, m);
        assert!(same, "{sampler:?} {m:?}: skipping changed bits");
        let p = m.build(&sc, Layout::Xyz).unwrap();
        let _ = render(p.as_ref(), 1, None);
        let jumps = p
            .setup()
            .brick_jumps
            .load(std::sync::atomic::Ordering::Relaxed);
        assert!(
            jumps > 33 * 25,
            "{sampler:?} {m:?}: only {jumps} brick jumps"
        );
        assert!(skipped > 33 * 25 * 32, "{sampler:?} {m:?}: {skipped}");
    }
}
