//! The exact renderer's absorbed-term sums (`ExactRenderer::absorbed`) against its naive sibling (every culled Gaussian
//! summed), bit for bit, on random RBF media.

use brume::smoke::render::{render, ExactRenderer, Renderer, Setup};
use brume::smoke::{Layout, Scene};
use std::path::Path;
mod support;
use support::{assert_same_radiance, in_pool};

fn random_scene(seed: u64, n: usize, lights: usize) -> String {
    let mut g = brume::num::rng::Lcg(seed);
    let mut t = String::from(
        "[volume]\nmin = [-1, -1, -1]\nmax = [1, 1, 1]\nextinction_resolution = [8, 8, 8]\n\
         occlusion_resolution = [8, 8, 8]\n[camera]\nposition = [0.1, 0.2, 3]\n\
         target = [0, 0, 0]\nup = [0, 1, 0]\nfov = 45\nresolution = [7, 5]\n[render]\n\
         tolerance = 1e-4\n",
    );
    for _ in 0..n {
        t += &format!(
            "[[rbf]]\ncenter = [{}, {}, {}]\ndensity = {}\ninverse_width = {}\n",
            g.range(-0.9, 0.9),
            g.range(-0.9, 0.9),
            g.range(-0.9, 0.9),
            libm::pow(10.0, g.range(-2.0, 1.0)),
            g.range(3.0, 25.0)
        );
    }
    for _ in 0..lights {
        t += &format!(
            "[[light]]\nposition = [{}, {}, {}]\nintensity = [1, 0.5, 2]\n",
            g.range(-1.5, 1.5),
            g.range(-0.5, 1.5),
            g.range(-1.5, 1.5)
        );
    }
    t
}

/// Reference: [`ExactRenderer::naive`], which sums every culled Gaussian's density and line
/// integral (the renderer before absorbed terms were skipped). Every pixel's three channels
/// agree to the bit, at 1 and 2 threads.
#[test]
fn absorbed_sums_render_the_naive_bits() {
    for (seed, n, lights) in [(1, 40, 1), (2, 150, 2), (3, 300, 1)] {
        let text = random_scene(seed, n, lights);
        let scene = Scene::parse(&text, Path::new("random.toml")).unwrap();
        let fast = ExactRenderer::absorbed(Setup::new(&scene, Layout::Xyz).unwrap());
        let naive = ExactRenderer::naive(Setup::new(&scene, Layout::Xyz).unwrap());
        let want = render(&naive as &dyn Renderer, 1, None);
        for threads in [1, 2] {
            let got = in_pool(threads, || render(&fast as &dyn Renderer, 1, None));
            let nonzero = assert_same_radiance(&got, &want, &format!("seed {seed}"));
            assert!(nonzero > 0, "seed {seed}: the scene renders black");
        }
    }
}
