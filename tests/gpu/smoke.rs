//! The smoke half of the GPU port (thesis 12.3): the extinction volume by point sampling
//! (Algorithm 10's result), Algorithm 11's ping-pong (flag-aware as stated, one dispatch per
//! pass, the OPV stored in 16 or 32 bits and re-read every pass) and Algorithm 13's march
//! reading the EV and OPV through the hardware sampler of 3D textures — in WGSL
//! (`smoke_*.wgsl`), diffed against brume's as-stated f64 output under `brume budget`'s map.
//!
//! What the port takes from brume as inputs rather than computing on the device: the scene
//! (`brume::smoke::Scene::load`), the voxelised meshes (brume's conservative voxelisation) and
//! each light's share of them after the self-occlusion offset (`light_extinction` on the
//! geometry alone), and the G-buffer of the camera rays (first hit, mesh, viewer-facing
//! normal: what a raster pass would give a real pipeline). Everything else — RBF sampling,
//! the propagation, camera rays, sampling, Phong, the march — runs on the device.
//!
//! Storage paths of the EV and OPV ([`Store`]): r32float textures; r16float storage
//! textures written by `textureStore` (the thesis' 16-bit volumes; lavapipe rounds these stores
//! toward zero); 16-bit halves of u32 storage buffers written by `pack2x16float` (round to
//! nearest even).

use super::harness::{groups, Bind, Gpu};
use super::probe::{Facts, Rounding};
use brume::io::Dtype;
use brume::oracle::budget::{self, SmokeDevice};
use brume::oracle::metrics::{compare, Tolerance};
use brume::real::Rounding as StoreRounding;
use brume::smoke::extinction::{extinction_volume, light_extinction, ExtinctionVolume};
use brume::smoke::store::Layout;
use brume::smoke::texture_sampler::FilterWeights;
use brume::smoke::{InjectMode, Sampler, Scene};
use std::time::{Duration, Instant};

/// How the port stores the EV and the OPV.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Store {
    /// r32float textures.
    F32,
    /// r16float storage textures, `textureStore`.
    Tex16,
    /// 16-bit halves of u32 buffers, `pack2x16float`.
    Pack16,
}

impl Store {
    fn name(self) -> &'static str {
        match self {
            Store::F32 => "f32-texture",
            Store::Tex16 => "r16float-texture",
            Store::Pack16 => "pack2x16float",
        }
    }

    fn format(self) -> wgpu::TextureFormat {
        match self {
            Store::F32 | Store::Pack16 => wgpu::TextureFormat::R32Float,
            Store::Tex16 => wgpu::TextureFormat::R16Float,
        }
    }

    fn wgsl_format(self) -> &'static str {
        match self {
            Store::Tex16 => "r16float",
            _ => "r32float",
        }
    }

    fn bytes(self) -> u32 {
        match self {
            Store::Tex16 => 2,
            _ => 4,
        }
    }

    /// The device parameters this path declares to `brume budget` (`--volumes`, `--store16`):
    /// the 16-bit rounding is the one the probe measured on this device for texture stores.
    fn declared(self, facts: &Facts) -> Option<(Dtype, Option<StoreRounding>)> {
        match self {
            Store::F32 => Some((Dtype::F32, None)),
            Store::Pack16 => Some((Dtype::F16, Some(StoreRounding::NearestEven))),
            Store::Tex16 => match facts.store16_texture {
                Rounding::TowardZero => Some((Dtype::F16, Some(StoreRounding::TowardZero))),
                Rounding::NearestEven => Some((Dtype::F16, Some(StoreRounding::NearestEven))),
                Rounding::Other => None,
            },
        }
    }
}

/// Seeded bugs, switched on one at a time (a uniform read by the shaders).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Bug {
    None = 0,
    PixelCorners = 1,
    LightCellCentre = 2,
    NoCellLength = 3,
    LiteralAlgorithm12 = 4,
}

impl Bug {
    fn name(self) -> &'static str {
        match self {
            Bug::None => "none",
            Bug::PixelCorners => "camera rays through pixel corners",
            Bug::LightCellCentre => "light direction from the light cell's centre",
            Bug::NoCellLength => "extinction without the cell length h",
            Bug::LiteralAlgorithm12 => "Algorithm 12 read literally",
        }
    }
}

fn fixture(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures/smoke")
        .join(name)
}

/// A volume on the device: a texture (world axes = texture axes) or a C-order u32 buffer of
/// 16-bit halves.
enum Vol {
    Tex(wgpu::Texture, wgpu::TextureView),
    Buf(wgpu::Buffer),
}

impl Vol {
    fn tex(t: wgpu::Texture) -> Vol {
        let v = t.create_view(&Default::default());
        Vol::Tex(t, v)
    }
    fn bind(&self) -> Bind<'_> {
        match self {
            Vol::Tex(_, v) => Bind::Texture(v),
            Vol::Buf(b) => Bind::Buffer(b),
        }
    }
}

/// Reads a volume back into brume's C-order [x][y][z] as f64; `half` picks the half of each
/// u32 for the packed layout (0: low).
fn read_vol(gpu: &Gpu, v: &Vol, dims: [usize; 3], store: Store, half: usize) -> Vec<f64> {
    let [nx, ny, nz] = dims;
    match v {
        Vol::Tex(t, _) => {
            let bytes = gpu.read_texture(t, store.bytes());
            let texel = |f: usize| -> f64 {
                match store {
                    Store::Tex16 => {
                        half::f16::from_bits(u16::from_le_bytes([bytes[2 * f], bytes[2 * f + 1]]))
                            .to_f64()
                    }
                    _ => f32::from_le_bytes(bytes[4 * f..4 * f + 4].try_into().unwrap()) as f64,
                }
            };
            let mut out = vec![0.0; nx * ny * nz];
            for x in 0..nx {
                for y in 0..ny {
                    for z in 0..nz {
                        out[(x * ny + y) * nz + z] = texel((z * ny + y) * nx + x);
                    }
                }
            }
            out
        }
        Vol::Buf(b) => gpu
            .read::<u32>(b)
            .iter()
            .take(nx * ny * nz)
            .map(|&w| half::f16::from_bits((w >> (16 * half)) as u16).to_f64())
            .collect(),
    }
}

fn tex3(gpu: &Gpu, label: &str, dims: [usize; 3], store: Store, storage: bool) -> wgpu::Texture {
    gpu.texture(
        label,
        wgpu::TextureDimension::D3,
        wgpu::Extent3d {
            width: dims[0] as u32,
            height: dims[1] as u32,
            depth_or_array_layers: dims[2] as u32,
        },
        store.format(),
        store.bytes(),
        storage,
        None,
    )
}

fn wg3(dims: [usize; 3]) -> [u32; 3] {
    [groups(dims[0], 4), groups(dims[1], 4), groups(dims[2], 4)]
}

fn v4(v: glam::DVec3, w: f32) -> [f32; 4] {
    [v.x as f32, v.y as f32, v.z as f32, w]
}

/// The scene prepared for the port: point injection (as a GPU pipeline injects), brume's
/// extinction volume (for its voxelised geometry and meshes only).
struct Prepared {
    scene: Scene,
    ev: ExtinctionVolume,
}

impl Prepared {
    fn load(name: &str) -> Prepared {
        let mut scene = Scene::load(&fixture(name)).expect("fixture scene");
        scene.inject_mode = InjectMode::Point;
        let ev = extinction_volume(&scene, Layout::Xyz).expect("extinction volume");
        assert_eq!(
            scene.volume.extinction_resolution, scene.volume.occlusion_resolution,
            "the port reads the EV at the OPV's cells: equal resolutions only"
        );
        Prepared { scene, ev }
    }

    fn dims(&self) -> [usize; 3] {
        self.scene.volume.occlusion_resolution
    }

    /// The cell lengths of the OPV (= EV) grid, (max − min)/dims in f64.
    fn cell_size(&self) -> glam::DVec3 {
        let v = &self.scene.volume;
        let d = self.dims();
        (v.max - v.min) / glam::DVec3::new(d[0] as f64, d[1] as f64, d[2] as f64)
    }

    /// Light `l`'s share of the voxelised geometry after the self-occlusion offset: brume's
    /// `light_extinction` of the geometry alone (medium zeroed), C-order.
    fn moved(&self, l: usize) -> Vec<f32> {
        let mut g = self.ev.clone();
        g.medium.data.iter_mut().for_each(|v| *v = 0.0);
        g.density.data.iter_mut().for_each(|v| *v = 0.0);
        light_extinction(&g, self.scene.lights[l].position)
            .data
            .iter()
            .map(|&v| v as f32)
            .collect()
    }
}

/// The EV on the device: the medium and (on the texture paths) the density volume, and the
/// wall time. The packed path holds (medium, density) as the two halves of one u32.
fn ev_on_device(gpu: &Gpu, p: &Prepared, store: Store) -> ((Vol, Option<Vol>), Duration) {
    let sc = &p.scene;
    let dims = p.dims();
    let min = sc.volume.min;
    let h = p.cell_size();
    let tol = sc.inject_tolerance;
    let mut rbfs: Vec<[f32; 4]> = Vec::new();
    for r in &sc.rbfs {
        // Algorithm 10's bounding box: where c·exp(−a²r²) falls below the tolerance
        if !(r.density > tol) {
            continue;
        }
        let radius = if tol > 0.0 {
            (r.density / tol).ln().sqrt() / r.inverse_width
        } else {
            f64::INFINITY
        };
        rbfs.push(v4(r.center, r.density as f32));
        rbfs.push([r.inverse_width as f32, radius as f32, 0.0, 0.0]);
    }
    let n = (rbfs.len() / 2) as u32;
    #[repr(C)]
    #[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
    struct U {
        dims: [u32; 4],
        min: [f32; 4],
        h: [f32; 4],
    }
    let u = gpu.uniform(
        "ev uniforms",
        &U {
            dims: [dims[0] as u32, dims[1] as u32, dims[2] as u32, n],
            min: v4(min, 0.0),
            h: v4(h, 0.0),
        },
    );
    let geometry: Vec<f32> = p.ev.geometry.data.iter().map(|&v| v as f32).collect();
    let rb = gpu.storage("rbfs", &rbfs);
    let gb = gpu.storage("geometry", &geometry);
    let (snippet, vols) = match store {
        Store::Pack16 => {
            let b = gpu.storage_zeroed::<u32>("ev packed", dims.iter().product());
            (
                include_str!("smoke_ev_pack.wgsl").to_string(),
                (Vol::Buf(b), None),
            )
        }
        _ => (
            include_str!("smoke_ev_tex.wgsl").replace("FORMAT", store.wgsl_format()),
            (
                Vol::tex(tex3(gpu, "ev medium", dims, store, true)),
                Some(Vol::tex(tex3(gpu, "ev density", dims, store, true))),
            ),
        ),
    };
    let src = include_str!("smoke_ev.wgsl").replace("//STORE", &snippet);
    let pl = gpu.pipeline("smoke ev", &src, "main");
    let mut binds = vec![
        Bind::Buffer(&u),
        Bind::Buffer(&rb),
        Bind::Buffer(&gb),
        vols.0.bind(),
    ];
    if let Some(d) = &vols.1 {
        binds.push(d.bind());
    }
    let g = gpu.bind(&pl, &binds);
    let t = gpu.dispatch(&pl, &g, wg3(dims));
    drop(binds);
    (vols, t)
}

/// Algorithm 11 on the device for light `l`: the OPV (C-order f64, as stored) and the wall
/// time of the passes.
fn opv_on_device(
    gpu: &Gpu,
    p: &Prepared,
    medium: &Vol,
    l: usize,
    store: Store,
    bug: Bug,
) -> (Vol, Vec<f64>, Duration) {
    let sc = &p.scene;
    let dims = p.dims();
    let min = sc.volume.min;
    let hv = p.cell_size();
    let s = sc.lights[l].position;
    // the light's cell, half-open: ⌊(S − min)/h⌋
    let lc: [i32; 3] =
        [0, 1, 2].map(|a| (((s[a] - min[a]) / hv[a]).floor() as i32).clamp(0, dims[a] as i32 - 1));
    let hl = if hv.x == hv.y && hv.y == hv.z {
        hv.x
    } else {
        (hv.x + hv.y + hv.z) / 3.0
    };
    #[repr(C)]
    #[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
    struct U {
        dims: [i32; 4],
        lc: [i32; 4],
        min: [f32; 4],
        h: [f32; 4],
        s: [f32; 4],
    }
    let u = gpu.uniform(
        "opv uniforms",
        &U {
            dims: [dims[0] as i32, dims[1] as i32, dims[2] as i32, bug as i32],
            lc: [lc[0], lc[1], lc[2], 0],
            min: v4(min, 0.0),
            h: v4(hv, hl as f32),
            s: v4(s, 0.0),
        },
    );
    let n: usize = dims.iter().product();
    let flags = [
        gpu.storage_zeroed::<u32>("flags a", n),
        gpu.storage_zeroed::<u32>("flags b", n),
    ];
    let moved = gpu.storage("moved geometry", &p.moved(l));
    let (snippet, tau) = match store {
        Store::Pack16 => (
            include_str!("smoke_opv_pack.wgsl").to_string(),
            [
                Vol::Buf(gpu.storage_zeroed::<u32>("tau a", n)),
                Vol::Buf(gpu.storage_zeroed::<u32>("tau b", n)),
            ],
        ),
        _ => (
            include_str!("smoke_opv_tex.wgsl").replace("FORMAT", store.wgsl_format()),
            [
                Vol::tex(tex3(gpu, "tau a", dims, store, true)),
                Vol::tex(tex3(gpu, "tau b", dims, store, true)),
            ],
        ),
    };
    let src = include_str!("smoke_opv.wgsl").replace("//STORE", &snippet);
    let pl = gpu.pipeline("smoke opv pass", &src, "main");
    let group = |r: usize| {
        gpu.bind(
            &pl,
            &[
                Bind::Buffer(&u),
                Bind::Buffer(&flags[r]),
                Bind::Buffer(&flags[1 - r]),
                tau[r].bind(),
                tau[1 - r].bind(),
                medium.bind(),
                Bind::Buffer(&moved),
            ],
        )
    };
    let gs = [group(0), group(1)];
    // every cell is reached at the pass after its Manhattan distance's; one more reaches none
    let far: usize = (0..3)
        .map(|a| (lc[a] as usize).max(dims[a] - 1 - lc[a] as usize))
        .sum();
    let passes = far + 2;
    let list: Vec<_> = (0..passes).map(|i| (&pl, &gs[i % 2], wg3(dims))).collect();
    let t = gpu.dispatches(&list);
    drop(list);
    drop(gs);
    let [a, b] = tau;
    let last = if passes % 2 == 1 { b } else { a };
    let values = read_vol(gpu, &last, dims, store, 0);
    (last, values, t)
}

/// The G-buffer of the camera's pixel-centre rays (brume's triangle grid, f64): per pixel
/// (depth, mesh + 1 or 0), (normal): the raster pass a real pipeline has.
fn gbuffer(setup: &brume::smoke::render::Setup) -> Vec<[f32; 4]> {
    let cam = &setup.camera;
    let sc = setup.scene;
    let bx = brume::geometry::Aabb::new(sc.volume.min, sc.volume.max);
    let mut out = Vec::with_capacity(2 * (cam.width * cam.height) as usize);
    for y in 0..cam.height {
        for x in 0..cam.width {
            let (o, d) = cam.pixel_ray(x, y);
            match setup.tris.first_hit(o, d, 0.0, f64::INFINITY) {
                Some((t, m, tri)) => {
                    out.push([t as f32, (m + 1) as f32, 0.0, 0.0]);
                    out.push(v4(setup.tris.normal(m, tri, d), 0.0));
                }
                None => {
                    let depth = bx.clip(o, d, 0.0, f64::INFINITY).map_or(0.0, |c| c.1);
                    out.push([depth as f32, 0.0, 0.0, 0.0]);
                    out.push([0.0; 4]);
                }
            }
        }
    }
    out
}

/// Algorithm 13 on the device over `opvs` (one per light) and the EV density: linear RGB,
/// row-major pixels, the error of the device's camera-ray directions, and the wall time.
fn render_on_device(
    gpu: &Gpu,
    p: &Prepared,
    setup: &brume::smoke::render::Setup,
    density: &Vol,
    opvs: &[Vol],
    bug: Bug,
) -> (Vec<f64>, RayError, Duration) {
    let sc = &p.scene;
    let cam = &setup.camera;
    assert!(sc.lights.len() <= 4, "the port binds at most 4 OPVs");
    #[repr(C)]
    #[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
    struct U {
        cam: [f32; 4],
        fwd: [f32; 4],
        right: [f32; 4],
        up: [f32; 4],
        view: [f32; 4],
        min: [f32; 4],
        max: [f32; 4],
        misc: [f32; 4],
        lpos: [[f32; 4]; 4],
        lint: [[f32; 4]; 4],
    }
    let mut lpos = [[0.0; 4]; 4];
    let mut lint = [[0.0; 4]; 4];
    for (i, l) in sc.lights.iter().enumerate() {
        lpos[i] = v4(l.position, 0.0);
        lint[i] = [
            l.intensity[0] as f32,
            l.intensity[1] as f32,
            l.intensity[2] as f32,
            0.0,
        ];
    }
    let u = gpu.uniform(
        "render uniforms",
        &U {
            cam: v4(cam.position, 0.0),
            fwd: v4(cam.forward, 0.0),
            right: v4(cam.right, 0.0),
            up: v4(cam.up, 0.0),
            view: [
                cam.tan_half[0] as f32,
                cam.tan_half[1] as f32,
                cam.width as f32,
                cam.height as f32,
            ],
            min: v4(sc.volume.min, 0.0),
            max: v4(sc.volume.max, 0.0),
            misc: [
                sc.step as f32,
                sc.lights.len() as f32,
                bug as i32 as f32,
                0.0,
            ],
            lpos,
            lint,
        },
    );
    let filter = match sc.sampler {
        Sampler::Nearest => wgpu::FilterMode::Nearest,
        _ => wgpu::FilterMode::Linear,
    };
    let samp = gpu.device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some("volume sampler"),
        address_mode_u: wgpu::AddressMode::ClampToEdge,
        address_mode_v: wgpu::AddressMode::ClampToEdge,
        address_mode_w: wgpu::AddressMode::ClampToEdge,
        mag_filter: filter,
        min_filter: filter,
        ..Default::default()
    });
    let mats: Vec<[f32; 4]> = setup
        .ev
        .meshes
        .iter()
        .flat_map(|m| {
            let t = &m.material;
            let f = |a: [f64; 3], w: f64| [a[0] as f32, a[1] as f32, a[2] as f32, w as f32];
            [
                f(t.diffuse, t.shininess),
                f(t.specular, 0.0),
                f(t.ambient, 0.0),
            ]
        })
        .collect();
    // wgpu refuses a binding smaller than its element type: a scene without meshes binds one
    // unused material
    let mats = if mats.is_empty() {
        vec![[0.0f32; 4]; 3]
    } else {
        mats
    };
    let gb = gpu.storage("gbuffer", &gbuffer(setup));
    let mb = gpu.storage("materials", &mats);
    let npix = (cam.width * cam.height) as usize;
    let out = gpu.storage_zeroed::<[f32; 4]>("radiance", npix);
    let dirs = gpu.storage_zeroed::<[f32; 4]>("ray directions", npix);
    let pl = gpu.pipeline("smoke render", include_str!("smoke_render.wgsl"), "main");
    let opv = |i: usize| opvs[i.min(opvs.len() - 1)].bind();
    let g = gpu.bind(
        &pl,
        &[
            Bind::Buffer(&u),
            density.bind(),
            Bind::Sampler(&samp),
            opv(0),
            opv(1),
            opv(2),
            opv(3),
            Bind::Buffer(&gb),
            Bind::Buffer(&mb),
            Bind::Buffer(&out),
            Bind::Buffer(&dirs),
        ],
    );
    let t = gpu.dispatch(
        &pl,
        &g,
        [
            groups(cam.width as usize, 8),
            groups(cam.height as usize, 8),
            1,
        ],
    );
    let px: Vec<[f32; 4]> = gpu.read(&out);
    let dv: Vec<[f32; 4]> = gpu.read(&dirs);
    let mut ray = RayError::default();
    for y in 0..cam.height {
        for x in 0..cam.width {
            let q = dv[(y * cam.width + x) as usize];
            let g = glam::DVec3::new(q[0] as f64, q[1] as f64, q[2] as f64);
            let (_, d) = cam.pixel_ray(x, y);
            ray.stretch = ray.stretch.max((g.length() - 1.0).abs());
            ray.angle = ray.angle.max(g.normalize().cross(d).length().asin());
        }
    }
    let rgb = px
        .iter()
        .take(npix)
        .flat_map(|p| [p[0] as f64, p[1] as f64, p[2] as f64])
        .collect();
    (rgb, ray, t)
}

/// How far the device's camera-ray directions are from brume's pixel-centre directions: the
/// largest angle (radians) and the largest |‖d‖ − 1|, over the pixels.
#[derive(Clone, Copy, Debug, Default)]
struct RayError {
    angle: f64,
    stretch: f64,
}

/// The filter weights of the device's texture unit for `format` (r32float or r16float),
/// measured: the largest deviation of a linear fetch between two texels holding 0 and 1 from
/// the exact weight f and from f rounded to 8 fractional bits, over 4001 fractions.
fn filter_probe(gpu: &Gpu, store: Store) -> (f64, f64) {
    let fr: Vec<f32> = (0..=4000).map(|i| i as f32 / 4000.0).collect();
    let bytes: Vec<u8> = match store {
        Store::Tex16 => [half::f16::from_f32(0.0), half::f16::from_f32(1.0)]
            .iter()
            .flat_map(|h| h.to_bits().to_le_bytes())
            .collect(),
        _ => [0.0f32, 1.0].iter().flat_map(|v| v.to_le_bytes()).collect(),
    };
    let t = gpu.texture(
        "filter probe",
        wgpu::TextureDimension::D3,
        wgpu::Extent3d {
            width: 2,
            height: 1,
            depth_or_array_layers: 1,
        },
        store.format(),
        store.bytes(),
        false,
        Some(&bytes),
    );
    let view = t.create_view(&Default::default());
    let samp = gpu.device.create_sampler(&wgpu::SamplerDescriptor {
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        ..Default::default()
    });
    let inp = gpu.storage("fractions", &fr);
    let out = gpu.storage_zeroed::<f32>("filtered", fr.len());
    let pl = gpu.pipeline("filter probe", include_str!("smoke_filter.wgsl"), "main");
    let g = gpu.bind(
        &pl,
        &[
            Bind::Texture(&view),
            Bind::Sampler(&samp),
            Bind::Buffer(&inp),
            Bind::Buffer(&out),
        ],
    );
    gpu.dispatch(&pl, &g, [groups(fr.len(), 64), 1, 1]);
    let r: Vec<f32> = gpu.read(&out);
    let (mut exact, mut eight) = (0.0f64, 0.0f64);
    for (f, v) in fr.iter().zip(&r) {
        let (f, v) = (*f as f64, *v as f64);
        exact = exact.max((v - f).abs());
        eight = eight.max((v - (f * 256.0).round() / 256.0).abs());
    }
    (exact, eight)
}

/// Headroom of `gpu` against `reference` under `map`: brume's comparison (within tolerance,
/// elements over), the largest |Δ|/budget and the fraction of elements above half the budget.
struct Verdict {
    pass: bool,
    over: usize,
    worst: f64,
    half: f64,
    /// Where the ratio is largest: (index, gpu, reference, budget).
    at: (usize, f64, f64, f64),
}

fn judge(gpu: &[f64], reference: &[f64], shape: &[usize], map: &[f64]) -> Verdict {
    let m = compare(gpu, reference, shape, &Tolerance::default(), Some(map));
    let (mut worst, mut half) = (0.0f64, 0usize);
    let mut at = (0, 0.0, 0.0, 0.0);
    for i in 0..gpu.len() {
        let d = (gpu[i] - reference[i]).abs();
        let r = if map[i] > 0.0 {
            d / map[i]
        } else if d == 0.0 {
            0.0
        } else {
            f64::INFINITY
        };
        let r = if r.is_nan() { f64::INFINITY } else { r };
        if r > worst {
            worst = r;
            at = (i, gpu[i], reference[i], map[i]);
        }
        half += (r > 0.5) as usize;
    }
    Verdict {
        pass: m.within_tolerance,
        over: m.over_tolerance_count,
        worst,
        half: half as f64 / gpu.len().max(1) as f64,
        at,
    }
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// One line of the bug table.
struct BugRow {
    case: String,
    bug: Bug,
    over: usize,
    of: usize,
}

/// Runs the smoke cases whose name `wanted` accepts; returns the number of failures (a
/// faithful case over budget, or a seeded bug the budget does not catch).
pub fn run(gpu: &Gpu, facts: &Facts, wanted: &dyn Fn(&str) -> bool) -> usize {
    let mut failed = 0;
    let mut bugs: Vec<BugRow> = Vec::new();
    if wanted("smoke filter") {
        for store in [Store::F32, Store::Tex16] {
            let (exact, eight) = filter_probe(gpu, store);
            println!(
                "gpu_port: smoke filter {} linear weights: max |fetch − f| {exact:.2e}, max |fetch − round(256 f)/256| {eight:.2e}",
                store.name()
            );
        }
    }
    let stores = [Store::Tex16, Store::Pack16, Store::F32];
    for (short, file) in [
        ("fig12_4", "fig12_4_particles.toml"),
        ("teapot_box", "teapot_box.toml"),
    ] {
        let prefix = format!("smoke {short}");
        let p = Prepared::load(file);
        let mut names = vec![format!("{prefix} render"), format!("{prefix} opv bugs")];
        for l in 0..p.scene.lights.len() {
            for s in &stores {
                names.push(format!("{prefix} opv L{l} {}", s.name()));
            }
        }
        if !names.iter().any(|n| wanted(n)) {
            continue;
        }
        let dims = p.dims();
        let shape = dims.to_vec();
        let mut per_store_opvs: Vec<(Store, Vol, Vec<Vol>)> = Vec::new();
        let mut default_maps: Vec<Option<Vec<f64>>> = vec![None; p.scene.lights.len()];
        for &store in &stores {
            let ((medium, density), t_ev) = ev_on_device(gpu, &p, store);
            let mut opvs = Vec::new();
            for l in 0..p.scene.lights.len() {
                let name = format!("{prefix} opv L{l} {}", store.name());
                let (vol, values, t) = opv_on_device(gpu, &p, &medium, l, store, Bug::None);
                opvs.push(vol);
                if !wanted(&name) {
                    continue;
                }
                let t_cpu = Instant::now();
                let reference = brume::smoke::occlusion_volume(
                    &p.scene,
                    l,
                    brume::smoke::Propagator::new(brume::smoke::Propagation::Stated),
                    brume::smoke::EvDevice::ORACLE,
                )
                .expect("reference OPV")
                .data;
                let t_cpu = t_cpu.elapsed();
                let budget_map = |device: &SmokeDevice| -> Vec<f64> {
                    let (b_shape, b_ref, runs) =
                        budget::opv_runs_for(&p.scene, l, device, None, &mut || {})
                            .expect("OPV budget runs");
                    assert_eq!(b_shape, shape);
                    assert_eq!(
                        b_ref, reference,
                        "the budget's reference is brume's f64 OPV"
                    );
                    budget::measure(&b_ref, &b_shape, &runs, 2.0)
                        .expect("budget")
                        .map
                };
                // the default budget of a light is the same for every store path: measured once
                if default_maps[l].is_none() {
                    default_maps[l] = Some(budget_map(&SmokeDevice::default()));
                }
                let declared_map = budget_map(&declared(store, facts));
                for (label, map) in [
                    (
                        "default budget",
                        default_maps[l].as_ref().expect("measured above"),
                    ),
                    ("declared budget", &declared_map),
                ] {
                    let v = judge(&values, &reference, &shape, map);
                    println!(
                        "gpu_port: {name} ({label}) {} max |Δ|/budget {:.3}, {:.2} % > ½ budget, \
                         gpu {:.1} ms (EV {:.1} ms), cpu {:.1} ms",
                        if v.pass { "PASS" } else { "FAIL" },
                        v.worst,
                        100.0 * v.half,
                        ms(t),
                        ms(t_ev),
                        ms(t_cpu)
                    );
                    if !v.pass {
                        println!(
                            "gpu_port:   {} of {} cells over budget; worst at {:?}",
                            v.over,
                            values.len(),
                            v.at
                        );
                        failed += 1;
                    }
                }
            }
            if let Some(density) = density {
                per_store_opvs.push((store, density, opvs));
            }
        }
        // the render, on each texture path (the sampler filters textures, not buffers)
        let render_name = format!("{prefix} render");
        if wanted(&render_name) {
            let setup = brume::smoke::render::Setup::new(&p.scene, Layout::Xyz).expect("setup");
            let t_cpu = Instant::now();
            let reference = budget_render_reference(&p.scene);
            let t_cpu = t_cpu.elapsed();
            let cam = &setup.camera;
            let rshape = vec![cam.height as usize, cam.width as usize, 3];
            let default_b = render_budget(&p.scene, &SmokeDevice::default(), &reference);
            for (store, density, opvs) in &per_store_opvs {
                let (rgb, ray, t) = render_on_device(gpu, &p, &setup, density, opvs, Bug::None);
                // the render budget's ray runs assume the device's directions this close
                let u = 2f64.powi(-24);
                let ok = ray.angle <= budget::RAY_ANGLE_BOUND
                    && ray.stretch <= budget::RAY_STRETCH_BOUND;
                println!(
                    "gpu_port: {render_name} {} ray directions {}: max angle {:.2}·2⁻²⁴ rad, max \
                     |‖d‖ − 1| {:.2}·2⁻²⁴ (the budget assumes ≤ {}·2⁻²⁴ and {}·2⁻²⁴)",
                    store.name(),
                    if ok { "PASS" } else { "FAIL" },
                    ray.angle / u,
                    ray.stretch / u,
                    budget::RAY_ANGLE_BOUND / u,
                    budget::RAY_STRETCH_BOUND / u
                );
                failed += !ok as usize;
                let declared_b = render_budget(&p.scene, &declared(*store, facts), &reference);
                for (label, map) in [
                    ("default budget", &default_b),
                    ("declared budget", &declared_b),
                ] {
                    let v = judge(&rgb, &reference, &rshape, map);
                    println!(
                        "gpu_port: {render_name} {} ({label}) {} max |Δ|/budget {:.3}, {:.2} % > ½ \
                         budget, gpu {:.1} ms, cpu {:.1} ms",
                        store.name(),
                        if v.pass { "PASS" } else { "FAIL" },
                        v.worst,
                        100.0 * v.half,
                        ms(t),
                        ms(t_cpu)
                    );
                    if !v.pass {
                        println!(
                            "gpu_port:   {} of {} values over budget; worst at {:?}",
                            v.over,
                            rgb.len(),
                            v.at
                        );
                        failed += 1;
                    }
                }
                if *store == Store::Tex16 {
                    let (rgb, _, _) =
                        render_on_device(gpu, &p, &setup, density, opvs, Bug::PixelCorners);
                    let v = judge(&rgb, &reference, &rshape, &default_b);
                    bugs.push(BugRow {
                        case: format!("{render_name} {}", store.name()),
                        bug: Bug::PixelCorners,
                        over: v.over,
                        of: rgb.len(),
                    });
                }
            }
        }
        // the OPV's seeded bugs, light 0, the thesis' texture path, against the default budget
        let bug_name = format!("{prefix} opv bugs");
        if wanted(&bug_name) {
            let store = Store::Tex16;
            let ((medium, _), _) = ev_on_device(gpu, &p, store);
            let reference = brume::smoke::occlusion_volume(
                &p.scene,
                0,
                brume::smoke::Propagator::new(brume::smoke::Propagation::Stated),
                brume::smoke::EvDevice::ORACLE,
            )
            .expect("reference OPV")
            .data;
            let (_, _, runs) =
                budget::opv_runs_for(&p.scene, 0, &SmokeDevice::default(), None, &mut || {})
                    .expect("runs");
            let b = budget::measure(&reference, &shape, &runs, 2.0).expect("budget");
            for bug in [
                Bug::LightCellCentre,
                Bug::NoCellLength,
                Bug::LiteralAlgorithm12,
            ] {
                let (_, values, _) = opv_on_device(gpu, &p, &medium, 0, store, bug);
                let v = judge(&values, &reference, &shape, &b.map);
                bugs.push(BugRow {
                    case: format!("{prefix} opv L0 {}", store.name()),
                    bug,
                    over: v.over,
                    of: values.len(),
                });
            }
        }
    }
    if !bugs.is_empty() {
        println!("gpu_port: smoke seeded bugs (default budget)");
        for b in &bugs {
            let caught = b.over > 0;
            println!(
                "gpu_port:   {:<48} {:<44} {:>6} of {:<6} over  {}",
                b.bug.name(),
                b.case,
                b.over,
                b.of,
                if caught { "caught" } else { "NOT CAUGHT" }
            );
            if !caught {
                failed += 1;
            }
        }
    }
    failed
}

/// The budget parameters a port on this device declares for `store`.
fn declared(store: Store, facts: &Facts) -> SmokeDevice {
    match store.declared(facts) {
        Some((volumes, store16)) => SmokeDevice {
            volumes: Some(volumes),
            store16,
            filter: Some(FilterWeights::Exact),
        },
        None => SmokeDevice::default(),
    }
}

/// brume's as-stated f64 render of the point-injected scene (the render budget's reference).
fn budget_render_reference(scene: &Scene) -> Vec<f64> {
    budget::render_reference(scene).expect("reference render")
}

fn render_budget(scene: &Scene, device: &SmokeDevice, reference: &[f64]) -> Vec<f64> {
    let (shape, b_ref, runs) =
        budget::render_runs_for(scene, device, &mut || {}).expect("render runs");
    assert_eq!(
        b_ref, reference,
        "the budget's reference is brume's f64 render"
    );
    budget::measure(&b_ref, &shape, &runs, 2.0)
        .expect("render budget")
        .map
}
