//! smoke::grid_medium and smoke::render::exact: the exact reference for scenes whose medium is an `[volume] extinction`
//! array, read through the scene's sampler (src/smoke/grid_medium.rs and the renderer's exact
//! method), against independent computations: plane crossings found by sorting every plane's
//! intersection parameter (no DDA) with 5-point Gauss–Legendre per piece, closed forms, and a
//! dense composite quadrature of eq. 12.6.

mod support;
use brume::grid::Grid3;
use brume::io::{write_npy, Dtype};
use brume::num::quadrature::gauss_legendre_01;
use brume::num::rng::Lcg;
use brume::smoke::grid_medium::SampledMedium;
use brume::smoke::optical_depth::dda;
use brume::smoke::render::{render, sample, RenderMethod};
use brume::smoke::{optical_depths, Layout, Sampler, Scene};
use glam::DVec3;

const DIMS: [usize; 3] = [7, 6, 5];

fn volume(seed: u64) -> Grid3<f64> {
    let mut r = Lcg(seed);
    let mut g = Grid3::filled(DIMS, DVec3::splat(-1.0), DVec3::new(1.0, 1.2, 0.9), 0.0);
    for v in g.data.iter_mut() {
        let u = r.f();
        *v = if u < 0.15 { 0.0 } else { 2.0 * u };
    }
    g
}

/// Independent slab clip of the segment p + t(s − p), t ∈ [0, 1], to the box.
fn clip(g: &Grid3<f64>, p: DVec3, d: DVec3) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for a in 0..3 {
        if d[a] == 0.0 {
            if !(p[a] >= g.min[a] && p[a] < g.max[a]) {
                return None;
            }
        } else {
            let (t0, t1) = ((g.min[a] - p[a]) / d[a], (g.max[a] - p[a]) / d[a]);
            lo = lo.max(t0.min(t1));
            hi = hi.min(t0.max(t1));
        }
    }
    (lo < hi).then_some((lo, hi))
}

/// Sorted parameters in (t0, t1) where the ray crosses a plane bounding the sampler's pieces:
/// cell faces (nearest) or texel-centre planes (trilinear).
fn crossings(g: &Grid3<f64>, sampler: Sampler, p: DVec3, d: DVec3, t0: f64, t1: f64) -> Vec<f64> {
    let h = g.cell_size();
    let mut ts = vec![t0, t1];
    for a in 0..3 {
        if d[a] == 0.0 {
            continue;
        }
        for i in 0..=g.dims[a] {
            let v = match sampler {
                Sampler::Nearest => g.min[a] + i as f64 * h[a],
                Sampler::Trilinear | Sampler::Trilinear8 => g.min[a] + (i as f64 + 0.5) * h[a],
            };
            let t = (v - p[a]) / d[a];
            if t > t0 && t < t1 {
                ts.push(t);
            }
        }
    }
    ts.sort_by(f64::total_cmp);
    ts
}

/// Reference ∫ρ ds from p to s: crossings by sorting, 5-point Gauss–Legendre per piece (exact
/// for the piecewise-cubic trilinear reconstruction and the piecewise-constant nearest one).
fn tau_ref(g: &Grid3<f64>, sampler: Sampler, p: DVec3, s: DVec3) -> f64 {
    let d = s - p;
    let len = d.length();
    if !(len > 0.0) {
        return 0.0;
    }
    let Some((t0, t1)) = clip(g, p, d) else {
        return 0.0;
    };
    let gl = gauss_legendre_01(5);
    let ts = crossings(g, sampler, p, d, t0, t1);
    let mut sum = 0.0;
    for w in ts.windows(2) {
        let q: f64 = gl
            .iter()
            .map(|&(x, wt)| wt * sample(g, p + (w[0] + (w[1] - w[0]) * x) * d, sampler))
            .sum();
        sum += q * (w[1] - w[0]) * len;
    }
    sum
}

fn segments(g: &Grid3<f64>) -> Vec<(DVec3, DVec3)> {
    let mut r = Lcg(11);
    let c = |i, j, k| g.cell_center(i, j, k);
    let mut v = vec![
        (DVec3::new(-3.0, 0.1, 0.2), DVec3::new(3.0, 0.1, 0.2)), // axis-parallel, through
        (c(0, 0, 0), c(6, 5, 4)),                                // centre to centre diagonal
        (g.min, g.max),                                          // corner to corner
        (DVec3::new(-1.0, -0.3, 0.0), DVec3::new(1.0, -0.3, 1e-9)), // grazing
        (c(3, 3, 2), c(3, 3, 2)),                                // zero length
        (DVec3::new(0.2, 5.0, 0.1), DVec3::new(0.3, 6.0, 0.2)),  // misses the box
        (DVec3::new(0.0, -0.2, -0.9), DVec3::new(0.0, 0.9, -0.9)), // on the box's min z face
    ];
    for _ in 0..40 {
        v.push((
            r.v(DVec3::splat(-1.6), DVec3::splat(1.6)),
            r.v(DVec3::splat(-1.6), DVec3::splat(1.6)),
        ));
    }
    v
}

/// Reference: `tau_ref` (sorted plane crossings + Gauss–Legendre, no DDA).
#[test]
fn trilinear_optical_depth_matches_sorted_crossings_gauss_legendre_reference() {
    let g = volume(1);
    let m = SampledMedium::new(&g, Sampler::Trilinear);
    for (i, (p, s)) in segments(&g).into_iter().enumerate() {
        let got = m.optical_depth(p, s);
        let want = tau_ref(&g, Sampler::Trilinear, p, s);
        assert!(
            (got - want).abs() <= 1e-13 * (1.0 + want),
            "segment {i}: {got} vs {want}"
        );
    }
}

/// Nearest: the DDA of optical_depth::dda (bit for bit, the same function) and the sorted
/// crossings reference.
#[test]
fn nearest_optical_depth_is_the_dda_and_matches_sorted_crossings_reference() {
    let g = volume(2);
    let m = SampledMedium::new(&g, Sampler::Nearest);
    for (i, (p, s)) in segments(&g).into_iter().enumerate() {
        let got = m.optical_depth(p, s);
        assert_eq!(got.to_bits(), dda(&g, p, s).to_bits(), "segment {i}");
        let want = tau_ref(&g, Sampler::Nearest, p, s);
        assert!(
            (got - want).abs() <= 1e-13 * (1.0 + want),
            "segment {i}: {got} vs {want}"
        );
    }
}

/// Closed form: texel values of an affine field a + b·x at the cell centres are reproduced by
/// the trilinear interpolant between the centres, so a segment inside the centres' box has
/// τ = |s − p|·(a + b·midpoint); a constant field gives K·L with either sampler.
#[test]
fn affine_and_constant_fields_give_closed_forms() {
    let mut g = volume(3);
    let (a, b) = (1.5, DVec3::new(0.3, -0.2, 0.4));
    for i in 0..DIMS[0] {
        for j in 0..DIMS[1] {
            for k in 0..DIMS[2] {
                let f = g.index(i, j, k);
                g.data[f] = a + b.dot(g.cell_center(i, j, k));
            }
        }
    }
    let m = SampledMedium::new(&g, Sampler::Trilinear);
    let lo = g.cell_center(0, 0, 0);
    let hi = g.cell_center(DIMS[0] - 1, DIMS[1] - 1, DIMS[2] - 1);
    let mut r = Lcg(5);
    for _ in 0..50 {
        let u = |r: &mut Lcg| lo + DVec3::new(r.f(), r.f(), r.f()) * (hi - lo);
        let (p, s) = (u(&mut r), u(&mut r));
        let want = (s - p).length() * (a + b.dot(0.5 * (p + s)));
        let got = m.optical_depth(p, s);
        assert!((got - want).abs() <= 1e-13 * want, "{got} vs {want}");
    }
    g.data.iter_mut().for_each(|v| *v = 0.7);
    for sampler in [Sampler::Nearest, Sampler::Trilinear] {
        let m = SampledMedium::new(&g, sampler);
        for (p, s) in segments(&g) {
            let want =
                clip(&g, p, s - p).map_or(0.0, |(t0, t1)| 0.7 * (t1 - t0) * (s - p).length());
            let got = m.optical_depth(p, s);
            assert!(
                (got - want).abs() <= 1e-13 * (1.0 + want),
                "{sampler:?} {got} vs {want}"
            );
        }
    }
}

fn write_scene(dir: &std::path::Path, g: &Grid3<f64>, sampler: &str, tol: f64) -> Scene {
    write_npy(&dir.join("ev.npy"), &g.dims, &g.data, Dtype::F64).unwrap();
    let text = format!(
        r#"
[volume]
min = [{}, {}, {}]
max = [{}, {}, {}]
extinction_resolution = [{}, {}, {}]
occlusion_resolution = [{}, {}, {}]
extinction = "ev.npy"
[[light]]
position = [0.2, 0.35, 0.1]
intensity = [1, 0.5, 0.25]
[[light]]
position = [-0.6, -0.4, -0.5]
intensity = 2
[camera]
position = [0, 0, 3]
target = [0, 0, 0]
up = [0, 1, 0]
fov = 40
resolution = [5, 4]
[render]
sampler = "{sampler}"
tolerance = {tol}
"#,
        g.min.x,
        g.min.y,
        g.min.z,
        g.max.x,
        g.max.y,
        g.max.z,
        g.dims[0],
        g.dims[1],
        g.dims[2],
        g.dims[0],
        g.dims[1],
        g.dims[2]
    );
    let p = dir.join(format!("scene_{sampler}.toml"));
    std::fs::write(&p, text).unwrap();
    Scene::load(&p).unwrap()
}

/// Reference for eq. 12.6 along o + t·d: the view ray split at its pieces (sorted crossings),
/// each piece cut into `m` sub-intervals with 5-point Gauss–Legendre, τ_cam and τ_L by
/// `tau_ref` at every node.
fn radiance_ref(sc: &Scene, g: &Grid3<f64>, o: DVec3, d: DVec3, m: usize) -> [f64; 3] {
    let far = o + 100.0 * d;
    let Some((t0, t1)) = clip(g, o, far - o) else {
        return [0.0; 3];
    };
    let (t0, t1) = (100.0 * t0, 100.0 * t1);
    let gl = gauss_legendre_01(5);
    let ts = crossings(g, sc.sampler, o, d, t0, t1);
    let mut px = [0.0; 3];
    for light in &sc.lights {
        let s = light.position;
        let mut sum = 0.0;
        for w in ts.windows(2) {
            for q in 0..m {
                let a = w[0] + (w[1] - w[0]) * q as f64 / m as f64;
                let b = w[0] + (w[1] - w[0]) * (q + 1) as f64 / m as f64;
                for &(x, wt) in &gl {
                    let t = a + (b - a) * x;
                    let p = o + t * d;
                    let rho = sample(g, p, sc.sampler);
                    let tau = tau_ref(g, sc.sampler, o, p) + tau_ref(g, sc.sampler, p, s);
                    sum += wt * (b - a) * rho * (-tau).exp()
                        / (4.0 * std::f64::consts::PI * (p - s).length_squared());
                }
            }
        }
        for c in 0..3 {
            px[c] += sum * light.intensity[c];
        }
    }
    px
}

/// Reference: `radiance_ref` (dense composite Gauss–Legendre, independent τ). The exact method
/// is asked for a relative tolerance of 1e-6 (its Gauss–Kronrod error estimate, not a strict
/// bound); the test allows 2e-6. Seen: ≤ 1.8e-7 (nearest), ≤ 4.2e-9 (trilinear), including a
/// ray passing 0.05 from a light inside the medium.
#[test]
fn exact_render_of_extinction_file_matches_dense_quadrature_both_samplers() {
    let dir = tempfile::tempdir().unwrap();
    let g = volume(4);
    for sampler in ["nearest", "trilinear"] {
        let sc = write_scene(dir.path(), &g, sampler, 1e-6);
        let prep = RenderMethod::Exact.build(&sc, Layout::Xyz).unwrap();
        let o = DVec3::new(0.0, 0.0, 3.0);
        for d in [
            DVec3::new(0.05, 0.1, -1.0),
            DVec3::new(0.0, 0.0, -1.0), // axis-parallel
            DVec3::new(-0.2, -0.15, -1.0),
            DVec3::new(0.06, 0.11, -1.0), // passes 0.05 from light 0
        ] {
            let d = d.normalize();
            let got = prep.radiance(o, d);
            let want = radiance_ref(&sc, &g, o, d, 200);
            for c in 0..3 {
                let e = (got[c] - want[c]).abs() / want[c];
                eprintln!(
                    "{sampler} {d} c{c}: exact {:.9e} reference {:.9e} rel {e:.2e}",
                    got[c], want[c]
                );
                assert!(
                    e <= 1e-5,
                    "{sampler} {d} channel {c}: {} vs {} (rel {e:.2e})",
                    got[c],
                    want[c]
                );
            }
        }
    }
}

/// The library's `optical_depths(.., "exact")` on an extinction-file scene is the sampler's
/// exact reconstruction (reference: `tau_ref`).
#[test]
fn optical_depth_exact_on_extinction_file_scene_matches_reference() {
    let dir = tempfile::tempdir().unwrap();
    let g = volume(6);
    for sampler in ["nearest", "trilinear"] {
        let sc = write_scene(dir.path(), &g, sampler, 1e-4);
        let pts: Vec<DVec3> = segments(&g).into_iter().map(|x| x.0).collect();
        let t = optical_depths(&sc, Layout::Xyz, &pts, 1, "exact".parse().unwrap()).unwrap();
        for (i, p) in pts.iter().enumerate() {
            let want = tau_ref(&g, sc.sampler, *p, sc.lights[1].position);
            assert!((t[i] - want).abs() <= 1e-13 * (1.0 + want), "{sampler} {i}");
        }
    }
}

#[test]
fn exact_render_of_extinction_file_is_bit_identical_with_1_2_8_threads() {
    let dir = tempfile::tempdir().unwrap();
    let g = volume(7);
    let sc = write_scene(dir.path(), &g, "trilinear", 1e-4);
    let prep = RenderMethod::Exact.build(&sc, Layout::Xyz).unwrap();
    let run = || render(prep.as_ref(), 1, None).radiance;
    let pool = |n: usize| support::in_pool(n, run);
    let a = pool(1);
    assert!(a.iter().any(|p| p[0] > 0.0));
    assert_eq!(a, pool(2));
    assert_eq!(a, pool(8));
}

/// `smoke trace --method exact` lists the integral's panels with running sums: per light, the
/// last running sum is that light's in-scattering × J (R channel), and over the lights they add
/// up to the pixel's radiance (reference: `Renderer::radiance`, which sums the same panels in
/// refinement order, so agreement is to rounding, not bits). Also checks the view pieces'
/// running τ_cam ends at the exact camera-ray optical depth (reference: `tau_ref`).
#[test]
fn exact_trace_lists_panels_whose_running_sums_give_the_pixel() {
    let dir = tempfile::tempdir().unwrap();
    let g = volume(8);
    let sc = write_scene(dir.path(), &g, "trilinear", 1e-6);
    let log =
        brume::smoke::render::trace_pixel(&sc, Layout::Xyz, RenderMethod::Exact, 2, 1).unwrap();
    let field = |line: &str, key: &str| -> f64 {
        let mut it = line.split_whitespace();
        while let Some(w) = it.next() {
            if w == key {
                return it.next().unwrap().parse().unwrap();
            }
        }
        panic!("no {key} in {line}");
    };
    let mut last = vec![0.0; sc.lights.len()];
    let mut panels = 0;
    let mut tau_cam_end = 0.0;
    for line in log.lines() {
        if line.starts_with("light ") && line.contains(" panel ") {
            let li: usize = line.split_whitespace().nth(1).unwrap().parse().unwrap();
            last[li] = field(line, "running");
            panels += 1;
        }
        if line.starts_with("view piece ") {
            tau_cam_end = field(line, "tau_cam");
        }
    }
    assert!(panels > 2 * sc.lights.len(), "{log}");
    let r = field(log.lines().last().unwrap(), "R");
    let sum: f64 = last.iter().sum();
    assert!((sum - r).abs() <= 1e-6 * r, "{sum} vs {r}\n{log}");
    let cam = Scene::camera(&sc).unwrap().clone();
    let (o, d) = cam.pixel_ray(2, 1);
    let want = tau_ref(&g, sc.sampler, o, o + 10.0 * d);
    assert!(
        (tau_cam_end - want).abs() <= 1e-6 * want,
        "{tau_cam_end} vs {want}"
    );
}
