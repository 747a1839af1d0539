//! Chapter 11 sun single scattering. References: an independent fine midpoint rule for the
//! exact form's outer integral (its own running optical depth, no Exact pieces), and closed
//! cases where the merged-cell formula is exact (Haar column, vertical sun, horizontal view).

use brume::camera::{CameraDesc, FovAxis};
use brume::fog::scene::{BasisDesc, FogDesc, SceneDesc, SunDesc};
use brume::fog::sun::{SunForm, SunRenderer};
use brume::fog::{Boundary, Ray, Scene};
use glam::DVec3;
use std::path::Path;

fn scene(basis: &str, gamma: f64, sun: [f64; 3]) -> Scene {
    let desc = SceneDesc {
        fog: FogDesc {
            fogmap: "fogmap16.npy".into(),
            basis: BasisDesc::Name(basis.into()),
            levels: 0,
            boundary: Boundary::Zero,
            origin: [0.0, 0.0],
            cell_size: 1.0,
            gamma,
            fog_y: 0.5,
            beta: 0.8,
            color: [1.0; 3],
            slab: None,
            margin: None,
        },
        camera: CameraDesc {
            position: [8.0, 3.0, 24.0],
            target: [8.0, 0.0, 8.0],
            up: [0.0, 1.0, 0.0],
            fov: 50.0,
            fov_axis: FovAxis::Y,
            resolution: [4, 4],
        },
        background: None,
        ground: None,
        boxes: vec![],
        gbuffer: None,
        sun: Some(SunDesc {
            direction: sun,
            color: [1.0, 0.9, 0.8],
        }),
    };
    Scene::from_desc(
        desc,
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/fog/x.toml"),
    )
    .unwrap()
}

#[test]
fn exact_sun_single_scattering_vs_fine_midpoint_rule() {
    let s = scene("linear", 0.6, [0.3, 1.0, 0.2]);
    let r = SunRenderer::new(&s, SunForm::Exact, 8).unwrap();
    let ray = Ray::new(
        DVec3::new(-1.0, 0.9, 3.0),
        DVec3::new(1.0, -0.05, 0.6),
        18.0,
        0,
    )
    .unwrap();
    let (l, _, _) = r.shade(&ray, DVec3::ZERO);
    // reference: midpoint rule, running optical depth by the same midpoint samples
    let n = 20000;
    let dt = ray.t_max / n as f64;
    let (mut tau, mut acc) = (0.0, 0.0);
    for k in 0..n {
        let p = ray.at((k as f64 + 0.5) * dt);
        let rho = s.fog.density(p);
        let t_mid = (-(tau + 0.5 * rho * dt)).exp();
        acc += t_mid * rho * r.sun_transmittance_exact(p) * dt;
        tau += rho * dt;
    }
    let want = s.beta * acc * 0.9;
    assert!((l.y - want).abs() <= 1e-4 * want, "{} vs {want}", l.y);
}

#[test]
fn merged_cell_formula_is_exact_for_haar_column_vertical_sun_horizontal_ray() {
    // Haar: ρ^XZ constant per cell; vertical sun: the sun ray stays in the cell's column;
    // horizontal view ray: T_sun constant along each cell. Then β·J·T_before·(1 − e^{−Δτ})·T_sun
    // is the exact in-scattering of the cell, so Fixed must equal Exact.
    let s = scene("haar", 0.5, [0.0, 1.0, 0.0]);
    let ex = SunRenderer::new(&s, SunForm::Exact, 8).unwrap();
    let fx = SunRenderer::new(&s, SunForm::Fixed, 8).unwrap();
    for (o, d) in [
        ([-1.0, 0.2, 3.3], [1.0, 0.0, 0.0]),
        ([4.4, 0.9, -1.0], [0.0, 0.0, 1.0]),
        ([-1.0, 0.7, -1.0], [1.0, 0.0, 1.0]),
    ] {
        let ray = Ray::new(DVec3::from_array(o), DVec3::from_array(d), 25.0, 0).unwrap();
        let (a, ta, _) = ex.shade(&ray, DVec3::ZERO);
        let (b, tb, _) = fx.shade(&ray, DVec3::ZERO);
        assert_eq!(ta, tb);
        assert!((a - b).length() <= 1e-12 * a.length(), "{a:?} vs {b:?}");
        assert!(a.length() > 1e-3);
    }
}

#[test]
fn stated_form_shows_the_sign_error_of_11_3() {
    // With γ < 1 and the sun above the fog, 11.3 divides a positive difference by ln γ < 0: the
    // "transmittance" exp(−κ·η·I_Y) exceeds 1, so the stated in-scattering exceeds the
    // β·J·(1 − T) a fully lit, unattenuated medium can scatter.
    let s = scene("haar", 0.5, [0.2, 1.0, 0.1]);
    let st = SunRenderer::new(&s, SunForm::Stated, 8).unwrap();
    let ray = Ray::new(
        DVec3::new(-1.0, 0.4, 3.3),
        DVec3::new(1.0, 0.0, 0.1),
        25.0,
        0,
    )
    .unwrap();
    let (l, _, t) = st.shade(&ray, DVec3::ZERO);
    let bound = s.beta * (1.0 - t) * 1.0;
    assert!(l.x > bound, "{} vs {bound}", l.x);
}
