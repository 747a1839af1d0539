//! The exact renderer's indexed sums (`smoke::render::rbf_index::FanIndex`, used by
//! `ExactRenderer::new`) against plain sums over the same Gaussians: ρ by
//! `smoke::model::density`, τ by `smoke::optical_depth::exact_rbf` (one closed-form term per
//! Gaussian, no index, no dropped terms: independent of the bins and windows under test), and
//! whole renders against `ExactRenderer::naive` (the same cull, every culled Gaussian summed at
//! every point) within the bound the renderer documents.

use brume::smoke::model::{density, Rbf};
use brume::smoke::optical_depth::{clip_to_box, exact_rbf};
use brume::smoke::render::cull;
use brume::smoke::render::rbf_index::FanIndex;
use brume::smoke::render::{render, ExactRenderer, Renderer, Setup};
use brume::smoke::{Layout, Scene};
use glam::DVec3;
use std::path::Path;
mod support;
use support::{assert_same_radiance, in_pool};

/// Random Gaussians: narrow and wide (a from 0.3, where the line bound's prefactor √π/a
/// exceeds 1, to 40), densities over 8 decades (some above 1, some zero), centres inside,
/// across and outside the box [−1, 1]³.
fn random_rbfs(g: &mut brume::num::rng::Lcg, n: usize) -> Vec<Rbf> {
    (0..n)
        .map(|i| Rbf {
            center: DVec3::new(g.range(-1.3, 1.3), g.range(-1.3, 1.3), g.range(-1.3, 1.3)),
            density: if i % 11 == 5 {
                0.0
            } else {
                libm::pow(10.0, g.range(-5.0, 3.0))
            },
            inverse_width: libm::pow(10.0, g.range(-0.5, 1.6)),
        })
        .collect()
}

/// Reference: the plain sums over the same list at 41 points of each of 60 random view
/// segments (the view line clipped to the box) and lights (inside, outside, in a puff, on the
/// segment's line, at its start, beyond its end). Each indexed sum is within its budget (B_ρ =
/// B/100 for ρ, B for τ_cam and τ_L) of the plain one (plus a
/// 1e-12 relative allowance for the two summation orders' rounding), and terms are actually
/// dropped (the budget is used, not trivially met).
#[test]
fn indexed_sums_stay_within_the_budget_of_the_plain_sums() {
    let mut g = brume::num::rng::Lcg(4242);
    let (mn, mx) = (DVec3::splat(-1.0), DVec3::splat(1.0));
    let mut worst = [0.0f64; 3];
    let mut used = false;
    for case in 0..60 {
        let rbfs = random_rbfs(&mut g, 5 + 7 * case);
        let o = DVec3::new(g.range(-3.0, 3.0), g.range(-3.0, 3.0), 3.0);
        let target = DVec3::new(g.range(-0.5, 0.5), g.range(-0.5, 0.5), g.range(-0.5, 0.5));
        let d = (target - o).normalize();
        // the renderer's segment: the view line clipped to the box (τ_cam is along it)
        let Some((p0, p1)) = clip_to_box(mn, mx, o, o + 8.0 * d) else {
            continue;
        };
        let (t0, t1) = ((p0 - o).dot(d), (p1 - o).dot(d));
        let s = match case % 6 {
            0 => DVec3::new(g.range(-0.9, 0.9), g.range(-0.9, 0.9), g.range(-0.9, 0.9)),
            1 => DVec3::new(g.range(-3.0, 3.0), 2.5, g.range(-3.0, 3.0)),
            5 => o + t0 * d,              // at the segment's start
            2 => o + 0.5 * (t0 + t1) * d, // on the view line
            3 => rbfs[0].center,          // inside a puff
            _ => o + (t1 + 0.5) * d,      // on the line, beyond the segment
        };
        let budget = [1e-3, 1e-5, 1e-9][case % 3];
        let ix = FanIndex::new(
            &rbfs,
            (o, d),
            (t0, t1),
            s,
            (mn, mx),
            (0.01 * budget, budget),
        );
        let a = o + t0 * d;
        for k in 0..=40 {
            let t = t0 + (t1 - t0) * k as f64 / 40.0;
            let x = o + t * d;
            let want = [
                density(&rbfs, x),
                exact_rbf(&rbfs, mn, mx, a, x),
                exact_rbf(&rbfs, mn, mx, x, s),
            ];
            let got = [ix.density(t), ix.tau_cam(t), ix.tau_light(t)];
            for q in 0..3 {
                assert!(
                    got[q].is_finite(),
                    "case {case}, t {t}, sum {q}: {}",
                    got[q]
                );
                let err = (got[q] - want[q]).abs();
                let budget = if q == 0 { 0.01 * budget } else { budget };
                assert!(
                    err <= budget + 1e-12 * want[q].abs(),
                    "case {case}, t {t}, sum {q}: {} vs plain {} (budget {budget})",
                    got[q],
                    want[q]
                );
                worst[q] = worst[q].max(err / budget);
                used |= err > 1e-12 * want[q].abs() + 1e-300;
            }
        }
    }
    eprintln!("largest |indexed − plain| / budget (ρ, τ_cam, τ_L): {worst:?}");
    assert!(used, "no term was ever dropped");
}

/// The bench scene of notes/benchmarks.md: 10 000 Gaussians a = 20, c = 0.5 in [−0.8, 0.8]³,
/// one light inside the cloud, tolerance 1e-4.
fn scene_10k() -> String {
    let mut t = String::from(
        "[volume]\nmin = [-1, -1, -1]\nmax = [1, 1, 1]\nextinction_resolution = [8, 8, 8]\n\
         occlusion_resolution = [8, 8, 8]\n[camera]\nposition = [0, 0, 3]\ntarget = [0, 0, 0]\n\
         up = [0, 1, 0]\nfov = 40\nresolution = [8, 8]\n[render]\ntolerance = 1e-4\n\
         [[light]]\nposition = [0.3, 0.5, 0.2]\nintensity = 1\n",
    );
    let mut g = brume::num::rng::Lcg(10_000);
    for _ in 0..10_000 {
        let (x, y, z) = (g.range(-0.8, 0.8), g.range(-0.8, 0.8), g.range(-0.8, 0.8));
        t += &format!("[[rbf]]\ncenter = [{x}, {y}, {z}]\ndensity = 0.5\ninverse_width = 20\n");
    }
    t
}

/// A random scene: `n` Gaussians with centres in ±`spread` (beyond the box [−1, 1]³ when
/// spread > 1), `lights` lights (the first at the first Gaussian's centre when `in_puff`),
/// tolerance `tol`, 7×5 pixels.
fn random_scene(
    seed: u64,
    n: usize,
    spread: f64,
    lights: usize,
    in_puff: bool,
    tol: f64,
) -> String {
    let mut g = brume::num::rng::Lcg(seed);
    let mut t = format!(
        "[volume]\nmin = [-1, -1, -1]\nmax = [1, 1, 1]\nextinction_resolution = [8, 8, 8]\n\
         occlusion_resolution = [8, 8, 8]\n[camera]\nposition = [0.1, 0.2, 3]\n\
         target = [0, 0, 0]\nup = [0, 1, 0]\nfov = 45\nresolution = [7, 5]\n[render]\n\
         tolerance = {tol:e}\n"
    );
    let mut first = DVec3::ZERO;
    for i in 0..n {
        let c = DVec3::new(
            g.range(-spread, spread),
            g.range(-spread, spread),
            g.range(-spread, spread),
        );
        if i == 0 {
            first = c;
        }
        t += &format!(
            "[[rbf]]\ncenter = [{}, {}, {}]\ndensity = {}\ninverse_width = {}\n",
            c.x,
            c.y,
            c.z,
            libm::pow(10.0, g.range(-2.0, 1.0)),
            g.range(3.0, 25.0)
        );
    }
    for l in 0..lights {
        let p = if l == 0 && in_puff {
            first
        } else {
            DVec3::new(g.range(-1.5, 1.5), g.range(-0.5, 1.5), g.range(-1.5, 1.5))
        };
        t += &format!(
            "[[light]]\nposition = [{}, {}, {}]\nintensity = [1, 0.5, 2]\n",
            p.x, p.y, p.z
        );
    }
    t
}

/// The bound of the renderer's documentation on |new − naive| for one pixel's ray: per light,
/// J·(B_ρ·e^{2B}·Γ + (e^{2B} − 1)·I) with B_ρ = tolerance/1000, B = tolerance/10, Γ = ∫dt/(4πr²) ≤ 1/(4·dist) (dist
/// the light's distance to the view line, recomputed here) and I the light's share (bounded by
/// the whole naive pixel / J), plus both quadratures' stated relative tolerance.
fn bound(scene: &Scene, o: DVec3, d: DVec3, naive: [f64; 3], fast: [f64; 3], c: usize) -> f64 {
    let tol = scene.render_tolerance;
    let (b_rho, b) = (1e-3 * tol, 0.1 * tol);
    let diag = (scene.volume.max - scene.volume.min).length();
    let mut total = 0.0;
    for l in &scene.lights {
        let w = l.position - o;
        let dist = (w - w.dot(d) * d).length().max(1e-9 * diag);
        let gamma = 1.0 / (4.0 * dist);
        total += l.intensity[c] * b_rho * libm::exp(2.0 * b) * gamma;
    }
    total + libm::expm1(2.0 * b) * naive[c] + tol * (naive[c].abs() + fast[c].abs())
}

/// Reference: `ExactRenderer::naive` (plain sums over every culled Gaussian). On the 10 000-RBF
/// bench scene at four pixels and on random scenes at their edges (tolerance 1e-9, Gaussians
/// straddling the box faces, a light at the centre of a dense puff, four lights), every pixel
/// and channel is within the documented bound; on the bench scene also within the relative
/// tolerance itself (|new − naive| ≤ tolerance·naive). (The bound's absolute part, the dropped
/// density, can exceed tolerance·naive on faint pixels, as the cull's share already could.)
#[test]
fn indexed_render_matches_the_naive_reference_within_the_stated_bound() {
    let mut scenes: Vec<(String, String, Vec<(u32, u32)>)> = vec![(
        "10k".into(),
        scene_10k(),
        vec![(1, 1), (3, 4), (4, 4), (6, 2)],
    )];
    let all: Vec<(u32, u32)> = (0..5).flat_map(|y| (0..7).map(move |x| (x, y))).collect();
    scenes.push((
        "tiny tolerance".into(),
        random_scene(5, 60, 0.9, 1, false, 1e-9),
        all.clone(),
    ));
    scenes.push((
        "straddling".into(),
        random_scene(6, 120, 1.3, 2, false, 1e-4),
        all.clone(),
    ));
    scenes.push((
        "light in a puff".into(),
        random_scene(7, 80, 0.8, 1, true, 1e-6),
        all.clone(),
    ));
    scenes.push((
        "four lights".into(),
        random_scene(8, 200, 1.0, 4, true, 1e-5),
        all,
    ));
    for (k, (name, text, pixels)) in scenes.iter().enumerate() {
        let relative = k == 0;
        let scene = Scene::parse(text, Path::new("scene.toml")).unwrap();
        let fast = ExactRenderer::new(Setup::new(&scene, Layout::Xyz).unwrap());
        let naive = ExactRenderer::naive(Setup::new(&scene, Layout::Xyz).unwrap());
        let cam = &fast.setup.camera;
        let mut worst: (f64, f64, f64) = (0.0, 0.0, 0.0);
        let mut lit = 0;
        for &(x, y) in pixels {
            let (o, d) = (cam.position, cam.direction(x, y, 0.5, 0.5));
            let (a, b) = (fast.radiance(o, d), naive.radiance(o, d));
            for c in 0..3 {
                let diff = (a[c] - b[c]).abs();
                assert!(
                    diff <= bound(&scene, o, d, b, a, c),
                    "{name}, pixel ({x}, {y}), channel {c}: {} vs naive {}",
                    a[c],
                    b[c]
                );
                if b[c] > 0.0 {
                    lit += 1;
                    if diff / b[c] > worst.0 {
                        worst = (diff / b[c], a[c], b[c]);
                    }
                    assert!(
                        !relative || diff <= scene.render_tolerance * b[c],
                        "{name}, pixel ({x}, {y}), channel {c}: {} vs naive {} (relative {})",
                        a[c],
                        b[c],
                        diff / b[c]
                    );
                }
            }
        }
        assert!(lit > 0, "{name}: every pixel is black");
        eprintln!(
            "{name}: largest |new − naive|/naive = {:e} ({:e} vs {:e})",
            worst.0, worst.1, worst.2
        );
    }
}

/// The indexed render's bits do not depend on the number of threads (1, 2 and 8), on a scene
/// with Gaussians across the box and two lights.
#[test]
fn indexed_render_is_bit_identical_across_threads() {
    let text = random_scene(9, 150, 1.2, 2, true, 1e-4);
    let scene = Scene::parse(&text, Path::new("scene.toml")).unwrap();
    let fast = ExactRenderer::new(Setup::new(&scene, Layout::Xyz).unwrap());
    let run = |threads: usize| in_pool(threads, || render(&fast as &dyn Renderer, 1, None));
    let want = run(1);
    assert!(want.radiance.iter().any(|p| p[0] > 0.0));
    for threads in [2, 8] {
        let got = run(threads);
        assert_same_radiance(&got, &want, &format!("{threads} threads"));
    }
}

/// The cull and the index together on one segment: the culled list is what the renderer
/// indexes, and on it the indexed τ_L stays within budget of the unculled plain sum plus the
/// cull's own budget (the two shares of the documented bound add).
#[test]
fn cull_and_index_budgets_add() {
    let mut g = brume::num::rng::Lcg(77);
    let (mn, mx) = (DVec3::splat(-1.0), DVec3::splat(1.0));
    let rbfs: Vec<Rbf> = (0..400)
        .map(|_| Rbf {
            center: DVec3::new(g.range(-0.9, 0.9), g.range(-0.9, 0.9), g.range(-0.9, 0.9)),
            density: 0.5,
            inverse_width: 15.0,
        })
        .collect();
    let (o, d) = (
        DVec3::new(0.0, 0.0, 3.0),
        DVec3::new(0.05, -0.02, -1.0).normalize(),
    );
    let (t0, t1) = (2.0, 4.0);
    let s = DVec3::new(0.3, 0.5, 0.2);
    let tol = 1e-4;
    let kept = cull(&rbfs, o + t0 * d, o + t1 * d, s, 0.1 * tol);
    assert!(kept.len() < rbfs.len());
    let ix = FanIndex::new(
        &kept,
        (o, d),
        (t0, t1),
        s,
        (mn, mx),
        (1e-3 * tol, 0.1 * tol),
    );
    for k in 0..=50 {
        let t = t0 + (t1 - t0) * k as f64 / 50.0;
        let x = o + t * d;
        let want = exact_rbf(&rbfs, mn, mx, x, s);
        assert!((ix.tau_light(t) - want).abs() <= 0.2 * tol, "t {t}");
        let rho = density(&rbfs, x);
        assert!((ix.density(t) - rho).abs() <= 0.2 * tol, "t {t}");
    }
}

/// Reference: `ExactRenderer::naive`. The fixture scenes (particles of fig. 12.4 with four
/// lights, the glow of fig. 12.6, the tetrahedron and the teapot box with mesh shadows and
/// surface terms): every pixel of a sampled subset within the documented bound, and within the
/// relative tolerance wherever the naive pixel is at least 1e-3 of the image's brightest.
#[test]
fn indexed_render_matches_the_naive_reference_on_the_fixture_scenes() {
    for (file, every) in [
        ("fig12_4_particles.toml", 5),
        ("fig12_6_glow.toml", 5),
        ("mesh_tetra.toml", 1),
        ("teapot_box.toml", 7),
    ] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("fixtures/smoke")
            .join(file);
        let scene = Scene::load(&path).unwrap();
        let fast = ExactRenderer::new(Setup::new(&scene, Layout::Xyz).unwrap());
        let naive = ExactRenderer::naive(Setup::new(&scene, Layout::Xyz).unwrap());
        let cam = &fast.setup.camera;
        let (w, h) = (cam.width, cam.height);
        let mut rows = Vec::new();
        for k in (0..w * h).step_by(every) {
            let (x, y) = (k % w, k / w);
            let (o, d) = (cam.position, cam.direction(x, y, 0.5, 0.5));
            rows.push((x, y, o, d, fast.radiance(o, d), naive.radiance(o, d)));
        }
        let top = rows.iter().map(|r| r.5[0]).fold(0.0, f64::max);
        assert!(top > 0.0, "{file}: black");
        let mut worst: f64 = 0.0;
        for (x, y, o, d, a, b) in rows {
            for c in 0..3 {
                let diff = (a[c] - b[c]).abs();
                assert!(
                    diff <= bound(&scene, o, d, b, a, c),
                    "{file}, pixel ({x}, {y}), channel {c}: {} vs naive {}",
                    a[c],
                    b[c]
                );
                if b[c] >= 1e-3 * top {
                    worst = worst.max(diff / b[c]);
                    assert!(
                        diff <= scene.render_tolerance * b[c],
                        "{file}, pixel ({x}, {y}), channel {c}: {} vs naive {}",
                        a[c],
                        b[c]
                    );
                }
            }
        }
        eprintln!("{file}: largest |new − naive|/naive on lit pixels = {worst:e}");
    }
}
