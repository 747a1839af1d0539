//! The fog half of the GPU port: Algorithm 9 (the `thesis` integrator) in `fog.wgsl`, one
//! invocation per camera ray of `brume fog rays`, with the patch table of `brume patch table`
//! and the coefficient layers as textures (r32float, or r16float for a 16-bit port), diffed
//! against brume's f64 optical depths under the budget `brume budget` computes for the storage
//! the port declares (and under the undeclared default budget), through brume's own comparison
//! code. Then the same port with seeded bugs, one at a time, each of which must be over budget
//! on at least one ray.

use super::harness::{groups, Bind, Gpu};
use super::probe::Facts;
use brume::fog::{camera_rays, Culling, LayerExtension, LayeredOptions, Ray, Scene, VerticalForm};
use brume::io::Dtype;
use brume::oracle::budget::{fog_port_budget, FogPort, FogStorage};
use brume::oracle::metrics::{compare, Metrics, Tolerance};
use brume::patch::PatchTable;
use std::path::PathBuf;
use std::time::Instant;

const WGSL: &str = include_str!("fog.wgsl");
/// The budget's safety factor (`brume budget`'s default).
const SAFETY: f64 = 2.0;
/// f32 stand-in for +∞ in the uniform and ray buffers (the shader reads ≥ 3e38 as "none").
const INF32: f32 = 3.4e38;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct FogU {
    origin: [f32; 2],
    fog_y: f32,
    lambda: f32,
    bbox: [f32; 4],
    slab: f32,
    n: u32,
    s1: u32,
    level_count: u32,
    culling: u32,
    bug: u32,
    ray_count: u32,
    _pad: u32,
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct LevelU {
    h: f32,
    d_max: f32,
    min: [f32; 2],
    first: [i32; 2],
    dims: [i32; 2],
    layer_start: u32,
    layer_count: u32,
    level: u32,
    _pad: u32,
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct LayerU {
    rows: i32,
    cols: i32,
    off: [i32; 2],
    support: [i32; 2],
    psi: [u32; 2],
    periodic: u32,
    row0: u32,
    _pad: [u32; 2],
}

/// One faithful case.
struct Case {
    basis: &'static str,
    levels: i64,
    culling: Option<(f64, f64)>,
    storage: FogStorage,
}

impl Case {
    fn name(&self) -> String {
        let w = |d: Dtype| if d == Dtype::F16 { "f16" } else { "f32" };
        format!(
            "fog scene16{} {} L{}{} table {} coefs {}",
            if self.culling.is_some() {
                " (camera z 40)"
            } else {
                ""
            },
            self.basis,
            self.levels,
            match self.culling {
                Some((d, m)) => format!(" cull d_ref {d} μ {m}"),
                None => String::new(),
            },
            w(self.storage.table),
            w(self.storage.coefficients)
        )
    }
}

const F32S: FogStorage = FogStorage {
    table: Dtype::F32,
    coefficients: Dtype::F32,
};

fn cases() -> Vec<Case> {
    let c = |basis, levels, culling, storage| Case {
        basis,
        levels,
        culling,
        storage,
    };
    vec![
        c("linear", 0, None, F32S),
        c("quadratic", 0, None, F32S),
        c("linear", 2, None, F32S),
        c("quadratic", 2, None, F32S),
        c("linear", 2, Some((35.0, 0.8)), F32S),
        c("linear", 0, None, FogStorage::F16),
        c("quadratic", 2, Some((35.0, 0.8)), FogStorage::F16),
    ]
}

fn fixture() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures/fog/scene16.toml")
}

/// fixtures/fog/scene16.toml with another basis and number of levels (built in memory; the
/// fogmap path resolves against the fixture's folder as `Scene::load` resolves it); with
/// `far`, the camera moved from z = 24 to z = 40, outside the fog's box, so that the fog's entry
/// point is not the camera (the culling cases).
fn scene(basis: &str, levels: i64, far: bool) -> Scene {
    let path = fixture();
    let mut desc: brume::fog::scene::SceneDesc = brume::io::read_toml(&path).expect("scene16");
    desc.fog.basis = brume::fog::scene::BasisDesc::Name(basis.into());
    desc.fog.levels = levels;
    if far {
        desc.camera.as_mut().expect("camera").position[2] = 40.0;
    }
    Scene::from_desc(desc, &path).expect("scene16 variant")
}

fn port_of(case: &Case, storage: Option<FogStorage>) -> FogPort {
    let mut port = FogPort::thesis().expect("thesis defaults");
    port.options = LayeredOptions::new(
        VerticalForm::Corrected,
        case.culling
            .map(|(d, m)| Culling::new(d, m).expect("culling")),
        None,
        None,
    );
    port.storage = storage;
    port
}

/// The device inputs of one scene, built from brume's library data (the layers, the patch
/// table) as a GPU crate uploads them.
struct Inputs {
    fog: FogU,
    levels: Vec<LevelU>,
    layers: Vec<LayerU>,
    /// Coefficient atlas: width, height, values row-major.
    atlas: (u32, u32, Vec<f64>),
    table: PatchTable,
    rays: Vec<f32>,
}

fn inputs(sc: &Scene, port: &FogPort, rays: &[Ray]) -> Inputs {
    let m = &sc.fog;
    let bs = brume::bspline::BSpline::new(m.order).expect("basis");
    let table = PatchTable::build(&bs, port.patch_n).expect("patch table");
    // level grids: the union over the level's layers of the cells their functions touch
    let mut lv: Vec<(usize, f64, [i64; 2], [i64; 2], Vec<usize>)> = Vec::new();
    for (k, l) in m.layers.iter().enumerate() {
        let (lo, hi) = match l.boundary {
            LayerExtension::Periodic => ([0, 0], [l.cols as i64, l.rows as i64]),
            LayerExtension::Zero => (
                l.off,
                [
                    l.off[0] + (l.cols - 1 + l.fx.support()) as i64,
                    l.off[1] + (l.rows - 1 + l.fz.support()) as i64,
                ],
            ),
        };
        match lv.iter_mut().find(|g| g.0 == l.level) {
            Some(g) => {
                assert_eq!(g.1, l.h, "one cell size per level");
                g.2 = [g.2[0].min(lo[0]), g.2[1].min(lo[1])];
                g.3 = [g.3[0].max(hi[0]), g.3[1].max(hi[1])];
                g.4.push(k);
            }
            None => lv.push((l.level, l.h, lo, hi, vec![k])),
        }
    }
    lv.sort_by_key(|g| g.0);
    let width = m.layers.iter().map(|l| l.cols).max().unwrap_or(1) as u32;
    let mut layers = Vec::new();
    let mut levels = Vec::new();
    let mut atlas: Vec<f64> = Vec::new();
    let mut row0 = 0u32;
    for (level, h, lo, hi, ks) in &lv {
        let start = layers.len() as u32;
        for &k in ks {
            let l = &m.layers[k];
            layers.push(LayerU {
                rows: l.rows as i32,
                cols: l.cols as i32,
                off: [l.off[0] as i32, l.off[1] as i32],
                support: [l.fx.support() as i32, l.fz.support() as i32],
                psi: [(l.fx.per_unit == 2) as u32, (l.fz.per_unit == 2) as u32],
                periodic: (l.boundary == LayerExtension::Periodic) as u32,
                row0,
                _pad: [0; 2],
            });
            for i in 0..l.rows {
                for j in 0..width as usize {
                    atlas.push(if j < l.cols {
                        l.coefs[i * l.cols + j]
                    } else {
                        0.0
                    });
                }
            }
            row0 += l.rows as u32;
        }
        let d_max = port
            .options
            .culling
            .map_or(f64::INFINITY, |c| c.d_max(*level));
        levels.push(LevelU {
            h: *h as f32,
            d_max: if d_max.is_finite() {
                d_max as f32
            } else {
                INF32
            },
            min: [(lo[0] as f64 * h) as f32, (lo[1] as f64 * h) as f32],
            first: [lo[0] as i32, lo[1] as i32],
            dims: [(hi[0] - lo[0]) as i32, (hi[1] - lo[1]) as i32],
            layer_start: start,
            layer_count: ks.len() as u32,
            level: *level as u32,
            _pad: 0,
        });
    }
    let b = m.bbox_xz();
    let slab = port.options.slab_for(sc);
    let fog = FogU {
        origin: [m.origin[0] as f32, m.origin[1] as f32],
        fog_y: m.vertical.fog_y as f32,
        lambda: m.vertical.lambda as f32,
        bbox: [
            b[0][0] as f32,
            b[0][1] as f32,
            b[1][0] as f32,
            b[1][1] as f32,
        ],
        slab: if slab.is_finite() { slab as f32 } else { INF32 },
        n: port.patch_n as u32,
        s1: bs.phi_support() as u32,
        level_count: levels.len() as u32,
        culling: port.options.culling.is_some() as u32,
        bug: 0,
        ray_count: rays.len() as u32,
        _pad: 0,
    };
    let mut rv = Vec::with_capacity(rays.len() * 8);
    for r in rays {
        let t = if r.t_max.is_finite() {
            r.t_max as f32
        } else {
            INF32
        };
        rv.extend_from_slice(&[
            r.origin.x as f32,
            r.origin.y as f32,
            r.origin.z as f32,
            r.dir.x as f32,
            r.dir.y as f32,
            r.dir.z as f32,
            t,
            0.0,
        ]);
    }
    Inputs {
        fog,
        levels,
        layers,
        atlas: (width, row0, atlas),
        table,
        rays: rv,
    }
}

/// A 2D r32float or r16float texture of `values` (rounded to nearest on upload, as a GPU's
/// f32 → R16F conversion does).
fn texture2d(gpu: &Gpu, label: &str, w: u32, h: u32, values: &[f64], d: Dtype) -> wgpu::Texture {
    let size = wgpu::Extent3d {
        width: w,
        height: h,
        depth_or_array_layers: 1,
    };
    let dim = wgpu::TextureDimension::D2;
    if d == Dtype::F16 {
        let v: Vec<u16> = values
            .iter()
            .map(|&x| half::f16::from_f64(x).to_bits())
            .collect();
        let f = wgpu::TextureFormat::R16Float;
        gpu.texture(
            label,
            dim,
            size,
            f,
            2,
            false,
            Some(bytemuck::cast_slice(&v)),
        )
    } else {
        let v: Vec<f32> = values.iter().map(|&x| x as f32).collect();
        let f = wgpu::TextureFormat::R32Float;
        gpu.texture(
            label,
            dim,
            size,
            f,
            4,
            false,
            Some(bytemuck::cast_slice(&v)),
        )
    }
}

/// Runs the port once: the optical depth of every ray, and the dispatch's wall time.
fn run_port(gpu: &Gpu, inp: &Inputs, storage: FogStorage, bug: u32) -> (Vec<f64>, f64) {
    let mut fog = inp.fog;
    fog.bug = bug;
    let side = inp.table.side() as u32;
    let texels: Vec<f64> = inp.table.texels().iter().map(|&v| v as f64).collect();
    let table = texture2d(gpu, "patch table", side, side, &texels, storage.table);
    let (aw, ah, ref av) = inp.atlas;
    let coefs = texture2d(gpu, "coefficients", aw, ah, av, storage.coefficients);
    let pipe = gpu.pipeline("fog", WGSL, "main");
    let u = gpu.uniform("fog", &fog);
    let lv = gpu.storage("levels", &inp.levels);
    let ly = gpu.storage("layers", &inp.layers);
    let rays = gpu.storage("rays", &inp.rays);
    let k = inp.rays.len() / 8;
    let out = gpu.storage_zeroed::<f32>("tau", k);
    let tv = table.create_view(&Default::default());
    let cv = coefs.create_view(&Default::default());
    let group = gpu.bind(
        &pipe,
        &[
            Bind::Buffer(&u),
            Bind::Buffer(&lv),
            Bind::Buffer(&ly),
            Bind::Buffer(&rays),
            Bind::Texture(&tv),
            Bind::Texture(&cv),
            Bind::Buffer(&out),
        ],
    );
    let dt = gpu.dispatch(&pipe, &group, [groups(k, 64), 1, 1]);
    let tau: Vec<f32> = gpu.read(&out);
    (tau.iter().map(|&v| v as f64).collect(), dt.as_secs_f64())
}

/// Largest |gpu − ref|/budget and the fraction of elements above half the budget.
fn headroom(gpu: &[f64], reference: &[f64], map: &[f64]) -> (f64, f64) {
    let mut worst: f64 = 0.0;
    let mut half = 0usize;
    for ((g, r), m) in gpu.iter().zip(reference).zip(map) {
        let d = (g - r).abs();
        let q = if *m > 0.0 {
            d / m
        } else if d > 0.0 {
            f64::INFINITY
        } else {
            0.0
        };
        worst = worst.max(q);
        half += (q > 0.5) as usize;
    }
    (worst, half as f64 / gpu.len().max(1) as f64)
}

fn diff(gpu: &[f64], reference: &[f64], map: &[f64]) -> Metrics {
    compare(
        gpu,
        reference,
        &[gpu.len()],
        &Tolerance::default(),
        Some(map),
    )
}

/// Seeded bugs: (switch, name, the case it runs on (index into [`cases`]), the storage the
/// port really uses where it differs from the declared one).
const BUGS: [(u32, &str, usize, Option<FogStorage>); 5] = [
    (1, "DDA leaves the level one cell early", 0, None),
    (2, "patch table read transposed", 0, None),
    (3, "culling distance from the fog entry point", 4, None),
    (4, "eq. 8.11 as stated (∫ρ^XZ·∫ρ^Y)", 0, None),
    (
        0,
        "16-bit table texels, f32 declared",
        0,
        Some(FogStorage {
            table: Dtype::F16,
            coefficients: Dtype::F32,
        }),
    ),
];

/// Runs every fog case whose name contains `filter` and the seeded bugs; returns the number
/// of failures (a faithful case over budget, or a bug the budget does not catch).
pub fn run(gpu: &Gpu, _facts: &Facts, filter: Option<&str>) -> usize {
    let mut failed = 0;
    let cases = cases();
    // the budgets and references are computed once per case (the seeded bugs reuse them)
    let mut prepared: Vec<Option<(Scene, Vec<Ray>, FogPort)>> = Vec::new();
    for case in &cases {
        let wanted = filter.is_none_or(|f| case.name().contains(f) || "fog bugs".contains(f));
        if !wanted {
            prepared.push(None);
            continue;
        }
        let sc = scene(case.basis, case.levels, case.culling.is_some());
        let rays = camera_rays(&sc).expect("camera rays");
        let port = port_of(case, Some(case.storage));
        prepared.push(Some((sc, rays, port)));
    }
    let mut budgets = Vec::new();
    for (case, prep) in cases.iter().zip(&prepared) {
        let Some((sc, rays, port)) = prep else {
            budgets.push(None);
            continue;
        };
        let t = Instant::now();
        let (reference, declared) = fog_port_budget(sc, rays, port, SAFETY).expect("budget");
        let budget_s = t.elapsed().as_secs_f64();
        let (_, undeclared) =
            fog_port_budget(sc, rays, &port_of(case, None), SAFETY).expect("default budget");
        // brume's CPU time for the same as-stated work: the f64 run of the thesis integrator
        let t = Instant::now();
        let _ = brume::oracle::budget::fog_port_run_in::<f64>(
            sc,
            rays,
            port,
            &PatchTable::build(
                &brume::bspline::BSpline::new(sc.fog.order).unwrap(),
                port.patch_n,
            )
            .unwrap(),
            FogStorage::ORACLE,
            false,
        );
        let cpu_s = t.elapsed().as_secs_f64();
        let inp = inputs(sc, port, rays);
        let (gpu_tau, gpu_s) = run_port(gpu, &inp, case.storage, 0);
        let m = diff(&gpu_tau, &reference, &declared.map);
        let m_default = diff(&gpu_tau, &reference, &undeclared.map);
        let (worst, half) = headroom(&gpu_tau, &reference, &declared.map);
        let (worst_d, half_d) = headroom(&gpu_tau, &reference, &undeclared.map);
        // the device model of the same storage in unfused f32: how close the model is
        let table = PatchTable::build(
            &brume::bspline::BSpline::new(sc.fog.order).unwrap(),
            port.patch_n,
        )
        .unwrap();
        let model = brume::oracle::budget::fog_port_run_in::<brume::real::Gpu32<false, false>>(
            sc,
            rays,
            port,
            &table,
            case.storage,
            true,
        )
        .expect("device model");
        let same = model
            .iter()
            .zip(&gpu_tau)
            .filter(|(a, b)| **a as f32 == **b as f32)
            .count();
        if std::env::var("BRUME_GPU_FOG_DEBUG").is_ok() {
            let (_, runs) =
                brume::oracle::budget::fog_port_runs(sc, rays, port, &mut || {}).unwrap();
            for i in 0..rays.len() {
                let d = (gpu_tau[i] - reference[i]).abs();
                if d > 0.5 * declared.map[i] {
                    let mut line = format!(
                        "gpu_port: debug: ray {i} ref {:.9e} gpu-ref {:+.3e} map {:.3e} model-ref {:+.3e}",
                        reference[i],
                        gpu_tau[i] - reference[i],
                        declared.map[i],
                        model[i] - reference[i]
                    );
                    for r in &runs {
                        line += &format!(" | {:+.3e}", r.values[i] - reference[i]);
                    }
                    if d > declared.map[i] {
                        println!("{line}");
                    }
                }
            }
            println!("gpu_port: debug: rel_floor {:e}", declared.rel_floor);
        }
        let ok = m.within_tolerance && m_default.within_tolerance;
        if !ok {
            failed += 1;
        }
        println!(
            "gpu_port: {} … {} max |Δ|/budget {worst:.3}, {:.1} % > ½ budget (default budget: \
             {worst_d:.3}, {:.1} %), over {} / {} (default {}), max |Δ| {:.3e}, gpu {:.1} ms, \
             cpu {:.1} ms (budget {:.2} s); gpu = device model (unfused f32) on {same} rays",
            case.name(),
            if ok { "PASS" } else { "FAIL" },
            half * 100.0,
            half_d * 100.0,
            m.over_tolerance_count,
            m.count,
            m_default.over_tolerance_count,
            m.max_abs.unwrap_or(0.0),
            gpu_s * 1e3,
            cpu_s * 1e3,
            budget_s,
        );
        budgets.push(Some((reference, declared, inp)));
    }
    // a port variant: the vertical mean's closed form from c = −1/8 (a finding, not a failure)
    if let Some((reference, budget, inp)) = &budgets[0] {
        let (tau, _) = run_port(gpu, inp, cases[0].storage, 100);
        let m = diff(&tau, reference, &budget.map);
        let (worst, _) = headroom(&tau, reference, &budget.map);
        println!(
            "gpu_port: fog variant | vertical mean by the closed form below c = −1/8 | {} | {} of \
             {} rays over, max |Δ|/budget {worst:.3} (reported, not failed: its cancellation \
             costs up to ~7.5× exp's error)",
            cases[0].name(),
            m.over_tolerance_count,
            m.count
        );
    }
    // seeded bugs, each on its case under that case's declared budget
    if filter.is_none_or(|f| "fog bugs".contains(f)) {
        println!("gpu_port: fog seeded bugs (caught = over the declared budget on ≥ 1 ray)");
        for (bug, name, ci, real_storage) in BUGS {
            let Some((reference, budget, inp)) = &budgets[ci] else {
                continue;
            };
            let storage = real_storage.unwrap_or(cases[ci].storage);
            let (tau, _) = run_port(gpu, inp, storage, bug);
            let m = diff(&tau, reference, &budget.map);
            let caught = !m.within_tolerance;
            if std::env::var("BRUME_GPU_FOG_DEBUG").is_ok() {
                let (faithful, _) = run_port(gpu, inp, cases[ci].storage, 0);
                let dmax = tau
                    .iter()
                    .zip(&faithful)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                println!("gpu_port: debug: bug {bug}: max |bug − faithful| {dmax:e}");
            }
            println!(
                "gpu_port: fog bug | {name} | {} | {} of {} rays over | {}",
                cases[ci].name(),
                m.over_tolerance_count,
                m.count,
                if caught { "caught" } else { "NOT caught" }
            );
            if !caught {
                failed += 1;
            }
        }
    }
    failed
}
