//! FixedStep against Exact (the reference: exact piecewise integration, itself checked against
//! quadrature in fog_exact.rs), bit-identity of images across thread counts, eq. 8.6, scene
//! validation.

mod support;
use brume::fog::{self, Exact, FixedStep, Integrator, IntegratorKind, RayIntegrator, Scene};
use std::path::Path;
use support::fog::*;

fn scene() -> Scene {
    Scene::load(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/fixtures/fog/scene16.toml"
    )))
    .unwrap()
}

#[test]
fn fixed_step_converges_to_exact_at_midpoint_rate() {
    // Reference: Exact. FixedStep's midpoint rule has an O(Δ) error from the kinks of the
    // linear spline and of ρ^Y at fog_y, so halving Δ must shrink the error by ≳ 1.5× and
    // a fine step must come close.
    let s = scene();
    let rays = fog::camera_rays(&s).unwrap();
    let rays: Vec<_> = rays.into_iter().step_by(7).collect();
    let exact = fog::render::optical_depths(&rays, &Exact::new(&s.fog));
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
    let mut prev = f64::INFINITY;
    for &step in &[0.4, 0.2, 0.1, 0.05] {
        let fs = FixedStep::new(&s.fog, step, Some(40.0)).unwrap();
        let got = fog::render::optical_depths(&rays, &fs);
        let err: Vec<f64> = got.iter().zip(&exact).map(|(a, b)| a - b).collect();
        let e = rms(&err) / rms(&exact);
        assert!(e < prev / 1.5, "step {step}: {e} vs previous {prev}");
        prev = e;
    }
    assert!(prev < 1e-3, "{prev}");
}

#[test]
fn fixed_step_matches_quadrature_on_a_smooth_segment() {
    // Reference: support::fog's quadrature; a ray inside one cell of a quadratic spline, γ = 1:
    // the integrand is a smooth polynomial, so the midpoint rule's error is Δ²/24·L·max|ρ''|.
    let f = RefFog {
        map: fogmap(4, 4, 9),
        rows: 4,
        cols: 4,
        m: 3,
        h: 1.0,
        origin: [0.0, 0.0],
        gamma: 1.0,
        fog_y: 0.0,
        periodic: false,
    };
    let model = f.model();
    let r = ray([2.1, 0.0, 2.2], [0.3, 0.0, 0.25], 1.0);
    let (want, _) = f.integrate(&r);
    let got = FixedStep::new(&model, 1e-3, None)
        .unwrap()
        .optical_depth(&r);
    assert!(
        (got - want).abs() < 1e-6 * want.abs().max(1e-3),
        "{got} {want}"
    );
}

#[test]
fn render_bit_identical_with_1_2_8_threads() {
    let s = scene();
    let mut imgs = Vec::new();
    for n in [1, 2, 8] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap();
        for integ in [Integrator::Exact, Integrator::FixedStep { step: 0.3 }] {
            imgs.push((
                n,
                integ.clone(),
                pool.install(|| fog::render_scene(&s, &integ, None).unwrap()),
            ));
        }
    }
    for (n, integ, img) in &imgs[2..] {
        let base = imgs.iter().find(|(m, i, _)| *m == 1 && i == integ).unwrap();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(
            bits(img.channel("optical_depth").unwrap()),
            bits(base.2.channel("optical_depth").unwrap()),
            "{n} threads, {integ:?}"
        );
        assert_eq!(img.radiance, base.2.radiance);
    }
}

#[test]
fn pixel_colour_is_eq_8_6() {
    // Reference: eq. 8.6 written out: L = T·L(P) + β·L_fog·(1 − T), T = e^{−τ}.
    let s = scene();
    let img = fog::render_scene(&s, &Integrator::Exact, None).unwrap();
    let exact = Exact::new(&s.fog);
    for &(x, y) in &[(0u32, 0u32), (20, 16), (47, 31), (24, 25)] {
        let (ray, surf) = s.pixel(x, y).unwrap();
        let tau = exact.optical_depth(&ray);
        let t = (-tau).exp();
        let want = surf * t + s.fog_color * s.beta * (1.0 - t);
        let i = (y * 48 + x) as usize;
        assert!(
            (img.radiance[i] - want).length() < 1e-14,
            "{:?} {want:?}",
            img.radiance[i]
        );
        assert!((img.channel("transmittance").unwrap()[i] - t).abs() < 1e-15);
    }
}

#[test]
fn given_rays_render_like_the_camera() {
    // `fog rays` then `fog render --rays` must reproduce the camera render exactly.
    let s = scene();
    let rays = fog::camera_rays(&s).unwrap();
    let a = fog::render_scene(&s, &Integrator::Exact, None).unwrap();
    let b = fog::render_given_rays(&s, &rays, &Integrator::Exact).unwrap();
    assert_eq!(a.channel("optical_depth"), b.channel("optical_depth"));
    assert_eq!(a.radiance, b.radiance);
}

#[test]
fn scene_errors_name_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let base = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/fixtures/fog/scene16.toml"
    ))
    .unwrap();
    std::fs::copy(
        concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/fog/fogmap16.npy"),
        dir.path().join("fogmap16.npy"),
    )
    .unwrap();
    let cases = [
        ("gamma = 0.5", "gamma = 1.5", "fog.gamma"),
        ("gamma = 0.5", "gamma = 0.0", "fog.gamma"),
        ("basis = \"linear\"", "basis = \"wobbly\"", "fog.basis"),
        ("boundary = \"zero\"", "boundary = \"mirror\"", "boundary"),
        ("cell_size = 1.0", "cell_size = -1.0", "fog.cell_size"),
        ("levels = 0", "levels = -2", "fog.levels"),
        ("fov = 50.0", "fov = 0.0", "camera.fov"),
        (
            "fogmap = \"fogmap16.npy\"",
            "fogmap = \"missing.npy\"",
            "missing.npy",
        ),
        ("fog_y = 0.5", "fog_y = 0.5\nwibble = 3", "wibble"),
        ("gamma = 0.5\n", "", "gamma"),
    ];
    for (from, to, needle) in cases {
        let p = dir.path().join("s.toml");
        std::fs::write(&p, base.replacen(from, to, 1)).unwrap();
        let e = Scene::load(&p).unwrap_err().to_string();
        assert!(e.contains(needle), "{to}: {e}");
    }
    assert!(Integrator::with_defaults(IntegratorKind::FixedStep)
        .unwrap_err()
        .to_string()
        .contains("step"));
}

#[test]
fn render_progress_reports_every_row_once_and_changes_nothing() {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let s = scene();
    let integ = Integrator::Exact;
    let rows = AtomicUsize::new(0);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(3)
        .build()
        .unwrap();
    let with = pool.install(|| {
        fog::render_scene(
            &s,
            &integ,
            Some(&|| {
                rows.fetch_add(1, Ordering::Relaxed);
            }),
        )
        .unwrap()
    });
    assert_eq!(
        rows.load(Ordering::Relaxed),
        s.camera().unwrap().height as usize
    );
    let without = fog::render_scene(&s, &integ, None).unwrap();
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(
        bits(with.channel("optical_depth").unwrap()),
        bits(without.channel("optical_depth").unwrap())
    );
    assert_eq!(with.radiance, without.radiance);
}
