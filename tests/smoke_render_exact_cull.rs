//! The exact renderer's cull through its spatial index (`smoke::render::cull::CullIndex`, used
//! by every `ExactRenderer` constructor) against the unindexed cull: the same kept Gaussians in
//! the same order, bit for bit, against a verbatim copy of the cull before the index (every
//! Gaussian's bound computed, sorted, dropped smallest first); and whole renders with and
//! without the index (`ExactRenderer::without_cull_index`) bit-identical at 1, 2 and 8 threads.

use brume::geometry::closest_on_triangle;
use brume::num::rng::Lcg;
use brume::smoke::model::{Rbf, SQRT_PI};
use brume::smoke::render::cull::{cull, CullIndex};
use brume::smoke::render::{render, ExactRenderer, Renderer, Setup};
use brume::smoke::{Layout, Scene};
use glam::DVec3;
use std::path::Path;
mod support;
use support::{assert_same_radiance, in_pool};

/// The cull as it was before the index, verbatim: the reference.
fn reference_cull(rbfs: &[Rbf], a: DVec3, b: DVec3, s: DVec3, budget: f64) -> Vec<Rbf> {
    let mut bounds: Vec<(f64, usize)> = rbfs
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let q = closest_on_triangle(r.center, a, b, s);
            let d2 = (q - r.center).length_squared();
            let w = r.inverse_width;
            let bound = r.density * (SQRT_PI / w).max(1.0) * libm::exp(-(w * w) * d2);
            (bound, i)
        })
        .collect();
    bounds.retain(|b| !(b.0 > budget));
    bounds.sort_unstable_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
    let mut dropped = 0.0;
    let mut keep = vec![true; rbfs.len()];
    for &(bd, i) in &bounds {
        if dropped + bd > budget {
            break;
        }
        dropped += bd;
        keep[i] = false;
    }
    rbfs.iter()
        .zip(keep)
        .filter(|(_, k)| *k)
        .map(|(r, _)| *r)
        .collect()
}

fn bits(v: &[Rbf]) -> Vec<[u64; 5]> {
    v.iter()
        .map(|r| {
            [
                r.center.x.to_bits(),
                r.center.y.to_bits(),
                r.center.z.to_bits(),
                r.density.to_bits(),
                r.inverse_width.to_bits(),
            ]
        })
        .collect()
}

/// Puffs: `n` Gaussians in a few clusters (kind 0), uniform in ±2 (1), or far from the origin
/// with narrow widths (2, coordinates around 1e4); a from 0.3 to 60 (to 400 for kind 1),
/// densities over 8 decades, some zero.
fn rbfs(g: &mut Lcg, n: usize, kind: u32) -> Vec<Rbf> {
    let centres: Vec<DVec3> = (0..4)
        .map(|_| DVec3::new(g.range(-1.5, 1.5), g.range(-1.5, 1.5), g.range(-1.5, 1.5)))
        .collect();
    (0..n)
        .map(|i| {
            let c = match kind {
                0 => {
                    centres[i % 4]
                        + DVec3::new(g.range(-0.2, 0.2), g.range(-0.2, 0.2), g.range(-0.2, 0.2))
                }
                1 => DVec3::new(g.range(-2.0, 2.0), g.range(-2.0, 2.0), g.range(-2.0, 2.0)),
                _ => {
                    DVec3::splat(1e4)
                        + DVec3::new(g.range(-3.0, 3.0), g.range(-3.0, 3.0), g.range(-3.0, 3.0))
                }
            };
            Rbf {
                center: c,
                density: if i % 17 == 0 {
                    0.0
                } else {
                    libm::pow(10.0, g.range(-5.0, 3.0))
                },
                inverse_width: if i % 13 == 0 {
                    g.range(0.3, 2.0)
                } else if kind == 1 {
                    g.range(60.0, 400.0)
                } else {
                    g.range(5.0, 60.0)
                },
            }
        })
        .collect()
}

#[test]
fn indexed_cull_keeps_exactly_the_unindexed_list() {
    let mut g = Lcg(2027);
    let (mut pruned, mut kept_some, mut queries, mut fallbacks) = (0, 0, 0, 0);
    for case in 0..60 {
        let kind = (case % 3) as u32;
        let n = [1, 7, 60, 400][case % 4];
        let rs = rbfs(&mut g, n, kind);
        let index = CullIndex::new(&rs);
        let shift = if kind == 2 {
            DVec3::splat(1e4)
        } else {
            DVec3::ZERO
        };
        for q in 0..60 {
            let p = |g: &mut Lcg, r: f64| {
                shift + DVec3::new(g.range(-r, r), g.range(-r, r), g.range(-r, r))
            };
            let a = p(&mut g, 2.5);
            let mut b = p(&mut g, 2.5);
            let mut s = p(&mut g, 4.0);
            match q % 6 {
                // a light on (or within rounding of) the view line: a degenerate triangle
                0 => s = a + (b - a) * g.range(-1.0, 2.0),
                1 => s = a + (b - a) * 0.5 + DVec3::new(1e-7, 0.0, 0.0),
                // a short view segment
                2 => b = a + DVec3::new(1e-6, 2e-6, 0.0),
                // a light far away
                3 => s = shift + DVec3::new(30.0, 80.0, -5.0),
                // a light inside a puff
                4 if !rs.is_empty() => s = rs[q % rs.len()].center,
                _ => {}
            }
            let budget = libm::pow(10.0, g.range(-8.0, -1.0));
            let want = reference_cull(&rs, a, b, s, budget);
            let got = index.cull(&rs, a, b, s, budget);
            assert_eq!(bits(&got), bits(&want), "case {case} query {q}");
            assert_eq!(
                bits(&cull(&rs, a, b, s, budget)),
                bits(&want),
                "case {case} query {q}: cull"
            );
            let mut near = Vec::new();
            if index.candidates(a, b, s, &mut near) {
                pruned += usize::from(near.len() < rs.len());
            } else {
                fallbacks += 1;
            }
            kept_some += usize::from(!want.is_empty());
            queries += 1;
        }
    }
    // not vacuous: the index leaves Gaussians out on many queries (half the queries are thin
    // triangles by design, which fall back), and kept lists are often non-empty
    assert!(
        pruned > queries / 20 && kept_some > queries / 3 && fallbacks > 0,
        "{pruned} {kept_some} {fallbacks} of {queries}"
    );
}

/// A random scene: `n` Gaussians in puffs around a few centres, `lights` lights, 9×7 pixels.
fn random_scene(seed: u64, n: usize, lights: usize) -> String {
    let mut g = Lcg(seed);
    let mut t = String::from(
        "[volume]\nmin = [-1, -1, -1]\nmax = [1, 1, 1]\nextinction_resolution = [8, 8, 8]\n\
         occlusion_resolution = [8, 8, 8]\n[camera]\nposition = [0.1, 0.2, 3]\n\
         target = [0, 0, 0]\nup = [0, 1, 0]\nfov = 50\nresolution = [9, 7]\n[render]\n\
         tolerance = 1e-4\n",
    );
    for r in rbfs(&mut g, n, 0) {
        let c = r.center * 0.6;
        t += &format!(
            "[[rbf]]\ncenter = [{}, {}, {}]\ndensity = {}\ninverse_width = {}\n",
            c.x,
            c.y,
            c.z,
            r.density.min(5.0),
            r.inverse_width.max(3.0)
        );
    }
    for _ in 0..lights {
        let p = DVec3::new(g.range(-1.5, 1.5), g.range(-0.5, 1.5), g.range(-1.5, 1.5));
        t += &format!(
            "[[light]]\nposition = [{}, {}, {}]\nintensity = [1, 0.5, 2]\n",
            p.x, p.y, p.z
        );
    }
    t
}

#[test]
fn indexed_cull_renders_the_unindexed_bits_at_every_thread_count() {
    for (seed, n, lights) in [(3, 120, 2), (4, 40, 1)] {
        let scene = Scene::parse(&random_scene(seed, n, lights), Path::new("scene.toml")).unwrap();
        let run = |r: &ExactRenderer, threads: usize| {
            in_pool(threads, || render(r as &dyn Renderer, 1, None))
        };
        let plain =
            ExactRenderer::new(Setup::new(&scene, Layout::Xyz).unwrap()).without_cull_index();
        let want = run(&plain, 1);
        assert!(
            want.radiance.iter().any(|p| p[0] > 0.0),
            "seed {seed}: black"
        );
        for make in [ExactRenderer::new, ExactRenderer::naive] {
            let indexed = make(Setup::new(&scene, Layout::Xyz).unwrap());
            let reference = make(Setup::new(&scene, Layout::Xyz).unwrap()).without_cull_index();
            let want = run(&reference, 1);
            for threads in [1, 2, 8] {
                let got = run(&indexed, threads);
                assert_same_radiance(&got, &want, &format!("seed {seed}, {threads} threads"));
            }
        }
    }
}

/// The fixture scene of fig. 12.4 (particles, four lights): a sample of pixels with and
/// without the index, bit for bit.
#[test]
fn indexed_cull_renders_the_unindexed_bits_on_the_particles_fixture() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/smoke/fig12_4_particles.toml");
    let scene = Scene::load(&path).unwrap();
    let a = ExactRenderer::new(Setup::new(&scene, Layout::Xyz).unwrap());
    let b = ExactRenderer::new(Setup::new(&scene, Layout::Xyz).unwrap()).without_cull_index();
    let cam = &a.setup.camera;
    let (w, h) = (cam.width, cam.height);
    let mut lit = 0;
    for k in (0..w * h).step_by(11) {
        let (o, d) = (cam.position, cam.direction(k % w, k / w, 0.5, 0.5));
        let (x, y) = (a.radiance(o, d), b.radiance(o, d));
        lit += usize::from(y[0] > 0.0);
        for c in 0..3 {
            assert_eq!(x[c].to_bits(), y[c].to_bits(), "pixel {k}");
        }
    }
    assert!(lit > 0);
}
