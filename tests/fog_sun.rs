//! Chapter 11 sun single scattering. References: an independent fine midpoint rule for the
//! exact form's outer integral (its own running optical depth, no Exact pieces), and closed
//! cases where the merged-cell formula is exact (Haar column, vertical sun, horizontal view).

use brume::camera::{CameraDesc, FovAxis};
use brume::fog::scene::{BasisDesc, FogDesc, SceneDesc, SunDesc};
use brume::fog::sun::{SunForm, SunRenderer};
use brume::fog::{LayerExtension, Ray, Scene};
use glam::DVec3;
use std::path::Path;

fn scene(basis: &str, gamma: f64, sun: [f64; 3]) -> Scene {
    scene_levels(basis, gamma, sun, 0, LayerExtension::Zero)
}

fn scene_levels(
    basis: &str,
    gamma: f64,
    sun: [f64; 3],
    levels: i64,
    boundary: LayerExtension,
) -> Scene {
    let desc = SceneDesc {
        fog: FogDesc {
            fogmap: "fogmap16.npy".into(),
            basis: BasisDesc::Name(basis.into()),
            levels,
            boundary,
            origin: [0.0, 0.0],
            cell_size: 1.0,
            gamma,
            fog_y: 0.5,
            beta: 0.8,
            color: [1.0; 3],
            slab: None,
            margin: None,
        },
        camera: Some(CameraDesc {
            position: [8.0, 3.0, 24.0],
            target: [8.0, 0.0, 8.0],
            up: [0.0, 1.0, 0.0],
            fov: 50.0,
            fov_axis: FovAxis::Y,
            resolution: [4, 4],
        }),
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
    let fx = SunRenderer::new(&s, SunForm::Corrected, 8).unwrap();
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

fn view_rays() -> Vec<Ray> {
    [
        ([-1.0, 0.9, 3.0], [1.0, -0.05, 0.6], 18.0),
        ([-1.0, 0.2, 3.3], [1.0, 0.0, 0.0], 25.0),
        ([4.4, 0.9, -1.0], [0.1, -0.02, 1.0], 20.0),
        ([8.0, 3.0, 24.0], [0.0, -0.2, -1.0], 30.0),
    ]
    .iter()
    .map(|&(o, d, t)| Ray::new(DVec3::from_array(o), DVec3::from_array(d), t, 0).unwrap())
    .collect()
}

/// The as-stated forms run on the stored layers, merged across levels. Reference: the same
/// forms on the levels = 0 scene (a single layer, the fogmap's spline, a traversal with nothing
/// to merge). Haar and periodic pyramids reconstruct the fogmap exactly, and their knot lines
/// are all on the finest grid, so the merged cells are the spline's cells and both must agree
/// to rounding; the exact form ignores the layers, bit for bit.
#[test]
fn stated_fixed_on_layers_vs_levels0_spline_for_exact_pyramids() {
    for (basis, b) in [
        ("haar", LayerExtension::Zero),
        ("linear", LayerExtension::Periodic),
        ("quadratic", LayerExtension::Periodic),
    ] {
        let s0 = scene_levels(basis, 0.6, [0.3, 1.0, 0.2], 0, b);
        let s2 = scene_levels(basis, 0.6, [0.3, 1.0, 0.2], 2, b);
        assert_eq!(s2.fog.layers.len(), 7);
        for form in [SunForm::Stated, SunForm::Corrected] {
            let (r0, r2) = (
                SunRenderer::new(&s0, form, 8).unwrap(),
                SunRenderer::new(&s2, form, 8).unwrap(),
            );
            for ray in view_rays() {
                let c = DVec3::new(0.5, 0.4, 0.3);
                let ((a, ta, _), (l, tl, _)) = (r0.shade(&ray, c), r2.shade(&ray, c));
                assert!(
                    (ta - tl).abs() <= 1e-12 * (1.0 + ta.abs()),
                    "{basis} {form:?}: τ {ta} vs {tl}"
                );
                assert!(
                    (a - l).length() <= 1e-11 * (1.0 + a.length()),
                    "{basis} {form:?}: {a:?} vs {l:?}"
                );
            }
        }
        let ray = view_rays()[0];
        let (e0, e2) = (
            SunRenderer::new(&s0, SunForm::Exact, 4).unwrap(),
            SunRenderer::new(&s2, SunForm::Exact, 4).unwrap(),
        );
        assert_eq!(e0.shade(&ray, DVec3::ONE), e2.shade(&ray, DVec3::ONE));
    }
}

/// Culling (eq. 8.19) in the as-stated sun forms: with d_max = 1e-9 every level ≥ 1 is dropped
/// (from the view ray and from the projected fogmap at the surface), which must equal a scene
/// whose detail layers were removed by hand (reference: the same traversal without culling over
/// the level-0 layers only). With a d_ref beyond the ray nothing is culled.
#[test]
fn sun_culling_vs_layers_removed_by_hand() {
    use brume::fog::Culling;
    let s = scene_levels("linear", 0.5, [0.3, 1.0, 0.2], 2, LayerExtension::Zero);
    let mut coarse = s.clone();
    coarse.fog.layers.retain(|l| l.level == 0);
    assert!(coarse.fog.layers.len() < s.fog.layers.len());
    let full = SunRenderer::new(&s, SunForm::Corrected, 8).unwrap();
    let culled = SunRenderer::new(&s, SunForm::Corrected, 8)
        .unwrap()
        .with_culling(Some(Culling::new(1e-9, 1.0).unwrap()));
    let far = SunRenderer::new(&s, SunForm::Corrected, 8)
        .unwrap()
        .with_culling(Some(Culling::new(1e6, 1.0).unwrap()));
    let by_hand = SunRenderer::new(&coarse, SunForm::Corrected, 8).unwrap();
    let mut differs = false;
    for ray in view_rays() {
        let c = DVec3::splat(0.4);
        let (a, b) = (culled.shade(&ray, c), by_hand.shade(&ray, c));
        // the details still act over [0, 1e-9] (rays starting inside the fog), and the extra
        // cut at 1e-9 moves a cell midpoint by 5e-10: differences of that order
        assert!((a.1 - b.1).abs() <= 1e-8 * (1.0 + b.1), "{a:?} vs {b:?}");
        assert!(
            (a.0 - b.0).length() <= 1e-8 * (1.0 + b.0.length()),
            "{a:?} vs {b:?}"
        );
        assert_eq!(far.shade(&ray, c), full.shade(&ray, c));
        differs |= (full.shade(&ray, c).1 - b.1).abs() > 1e-6;
    }
    assert!(differs, "culling removed nothing measurable");
}

/// G-buffer points (a GPU pipeline's own colour + depth; all pixels at depth 12, colour
/// (0.5, 0.25, 0.125)): the surface term of the exact form is
/// colour·T(O,P)·V(P)·T_sun(P), with V the shadow test against the scene's built-in geometry and
/// T_sun the exact transmittance to the sun. Reference: T_sun by an independent fine midpoint
/// rule along the sun ray, V by hand (a box placed on the sun ray from P, or not). The surface
/// term is isolated as shade(ray, colour) − shade(ray, 0).
#[test]
fn gbuffer_point_sun_shadow_by_builtin_box_and_medium_vs_midpoint_rule() {
    let d = tempfile::tempdir().unwrap();
    let (w, h) = (4usize, 4usize);
    // G-buffer: every pixel at depth 12 along its ray, colour (0.5, 0.4, 0.3)
    let depth = vec![12.0f32; w * h];
    let (r, g, b) = (
        vec![0.5f32; w * h],
        vec![0.25f32; w * h],
        vec![0.125f32; w * h],
    );
    brume::io::write_exr(
        &d.path().join("c.exr"),
        w,
        h,
        &[("R", &r), ("G", &g), ("B", &b)],
    )
    .unwrap();
    brume::io::write_exr(&d.path().join("z.exr"), w, h, &[("Y", &depth)]).unwrap();
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/fog/fogmap16.npy"),
        d.path().join("fogmap16.npy"),
    )
    .unwrap();
    let text = |boxes: &str| {
        format!(
            "[fog]\nfogmap = \"fogmap16.npy\"\nbasis = \"linear\"\nlevels = 0\nboundary = \
             \"zero\"\norigin = [0.0, 0.0]\ncell_size = 1.0\ngamma = 0.6\nfog_y = 0.5\n\
             [camera]\nposition = [8.0, 3.0, 24.0]\ntarget = [8.0, 0.0, 8.0]\n\
             up = [0.0, 1.0, 0.0]\nfov = 50.0\nresolution = [4, 4]\n\
             [gbuffer]\ncolor = \"c.exr\"\ndepth = \"z.exr\"\n\
             [sun]\ndirection = [0.3, 1.0, 0.2]\ncolor = [1.0, 1.0, 1.0]\n{boxes}"
        )
    };
    let p = d.path().join("s.toml");
    std::fs::write(&p, text("")).unwrap();
    let open = Scene::load(&p).unwrap();
    let (ray, col) = open.pixel(1, 2).unwrap();
    assert_eq!(ray.t_max, 12.0);
    assert_eq!(col, DVec3::new(0.5, 0.25, 0.125));
    let pt = ray.at(ray.t_max);
    let l = DVec3::new(0.3, 1.0, 0.2).normalize();
    // a box on the sun ray from P, 3 units above it
    let c = pt + 3.0 * l;
    std::fs::write(
        &p,
        text(&format!(
            "[[boxes]]\nmin = [{}, {}, {}]\nmax = [{}, {}, {}]\n",
            c.x - 0.5,
            c.y - 0.5,
            c.z - 0.5,
            c.x + 0.5,
            c.y + 0.5,
            c.z + 0.5
        )),
    )
    .unwrap();
    let shadowed = Scene::load(&p).unwrap();
    // the box must not cut the view ray itself for this check
    assert!(shadowed.hit(ray.origin, ray.dir, ray.t_max).is_none());
    // reference T_sun(P): midpoint rule along the sun ray through the spline, 40 units
    let n = 40000;
    let ds = 40.0 / n as f64;
    let tau_sun: f64 = (0..n)
        .map(|k| open.fog.density(pt + ((k as f64 + 0.5) * ds) * l) * ds)
        .sum();
    for (sc, vis) in [(&open, 1.0), (&shadowed, 0.0)] {
        let r = SunRenderer::new(sc, SunForm::Exact, 8).unwrap();
        let (with, tau, t) = r.shade(&ray, col);
        let (without, tau0, _) = r.shade(&ray, DVec3::ZERO);
        assert_eq!(tau, tau0);
        let want = col * t * vis * (-tau_sun).exp();
        let got = with - without;
        assert!(
            (got - want).length() <= 1e-6 * col.length(),
            "V={vis}: {got:?} vs {want:?}"
        );
        if vis == 1.0 {
            assert!(tau_sun > 0.05 && want.length() > 1e-3, "τ_sun {tau_sun}");
        }
    }
}
