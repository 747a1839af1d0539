//! The layered traversal (Algorithm 9) with exact patch integrals, `Exact::layers`, and a
//! synthetic multi-level pyramid with φ and ψ factors, offsets and coarse cells, against the
//! independent pointwise reference (`BSpline::phi`/`psi` evaluated by the two-scale sum and
//! Cox–de Boor recursion, brute-force breakpoints, Gauss–Legendre).

mod support;
use brume::bspline::BSpline;
use brume::fog::basis::AxisPieces;
use brume::fog::{
    Culling, Exact, FogModel, Layer, LayerExtension, Layered, PatchEval, RayIntegrator,
    VerticalForm,
};
use glam::DVec3;
use support::fog::*;

/// A synthetic 3-level pyramid (cell sizes 4h, 4h, 2h, h) with approx φφ and φψ/ψφ/ψψ details.
fn pyramid(m: usize, gamma: f64, boundary: LayerExtension) -> FogModel {
    let f = RefFog {
        map: fogmap(4, 4, 1),
        rows: 4,
        cols: 4,
        m,
        h: 1.0,
        origin: [0.5, -0.25],
        gamma,
        fog_y: 0.3,
        periodic: boundary == LayerExtension::Periodic,
    };
    let mut model = f.model();
    let phi = AxisPieces::phi(m).unwrap();
    let psi = AxisPieces::psi(m).unwrap();
    let mut layers = Vec::new();
    let n0 = 3;
    let mk = |name: &str,
              level: usize,
              h: f64,
              n: usize,
              fx: &AxisPieces,
              fz: &AxisPieces,
              seed: u64,
              off: i64| Layer {
        name: name.into(),
        level,
        h,
        rows: n,
        cols: n + 1,
        coefs: fogmap(n, n + 1, seed),
        off: if boundary == LayerExtension::Zero {
            [off, -off]
        } else {
            [0, 0]
        },
        fx: fx.clone(),
        fz: fz.clone(),
        boundary,
    };
    layers.push(mk("approx", 0, 4.0, n0, &phi, &phi, 11, -1));
    layers.push(mk("detail_0_phi_psi", 0, 4.0, n0, &phi, &psi, 12, -1));
    layers.push(mk("detail_0_psi_phi", 0, 4.0, n0, &psi, &phi, 13, 0));
    layers.push(mk("detail_0_psi_psi", 0, 4.0, n0, &psi, &psi, 14, -2));
    layers.push(mk("detail_1_psi_psi", 1, 2.0, 2 * n0, &psi, &psi, 15, -1));
    layers.push(mk("detail_2_phi_psi", 2, 1.0, 4 * n0, &phi, &psi, 16, 1));
    if boundary == LayerExtension::Periodic {
        // periodic layers all span the same period: cols·h equal
        for l in &mut layers {
            let n = (12.0 / l.h) as usize;
            l.rows = n;
            l.cols = n;
            l.coefs = fogmap(n, n, l.coefs.len() as u64);
        }
    }
    model.layers = layers;
    model.levels = 2;
    model
}

/// Pointwise reference density of the layers (no pieces, no shared code with Layer).
fn reference_density(model: &FogModel) -> impl Fn(DVec3) -> f64 + '_ {
    let b = BSpline::new(model.order).unwrap();
    move |p: DVec3| {
        let (x, z) = (p.x - model.origin[0], p.z - model.origin[1]);
        let mut s = 0.0;
        for l in &model.layers {
            let f = |psi: bool, u: f64| if psi { b.psi(u) } else { b.phi(u) };
            let (px, pz) = (l.fx.per_unit == 2, l.fz.per_unit == 2);
            let (u, v) = (x / l.h, z / l.h);
            match l.boundary {
                LayerExtension::Zero => {
                    for i in 0..l.rows {
                        for j in 0..l.cols {
                            s += l.coefs[i * l.cols + j]
                                * f(px, u - j as f64 - l.off[0] as f64)
                                * f(pz, v - i as f64 - l.off[1] as f64);
                        }
                    }
                }
                LayerExtension::Periodic => {
                    if !(u >= 0.0 && u < l.cols as f64 && v >= 0.0 && v < l.rows as f64) {
                        continue;
                    }
                    let span = 2 * model.order as i64 + 2;
                    for i in -span..l.rows as i64 + 1 {
                        for j in -span..l.cols as i64 + 1 {
                            let c = l.coefs[i.rem_euclid(l.rows as i64) as usize * l.cols
                                + j.rem_euclid(l.cols as i64) as usize];
                            s += c * f(px, u - j as f64) * f(pz, v - i as f64);
                        }
                    }
                }
            }
        }
        s * libm::pow(model.vertical.gamma, (model.vertical.fog_y - p.y).abs())
    }
}

fn rays(n: usize, seed: u64) -> Vec<brume::fog::Ray> {
    let mut r = Lcg(seed);
    let mut v = Vec::new();
    for k in 0..n {
        let o = [r.range(-6.0, 16.0), r.range(-1.5, 2.0), r.range(-8.0, 14.0)];
        let d = match k % 5 {
            0 => [1.0, -0.0, 0.0],
            1 => [0.0, 0.01, -1.0],
            2 => [1.0, 0.0, 1.0],
            _ => [r.range(-1.0, 1.0), r.range(-0.3, 0.3), r.range(-1.0, 1.0)],
        };
        v.push(ray(o, d, r.range(1.0, 30.0)));
    }
    v
}

#[test]
fn exact_layers_vs_pointwise_quadrature_on_synthetic_pyramid() {
    for m in 1..=3 {
        for boundary in [LayerExtension::Zero, LayerExtension::Periodic] {
            for &gamma in &[1.0, 0.6] {
                let model = pyramid(m, gamma, boundary);
                let rho = reference_density(&model);
                let e = Exact::layers(&model);
                let mut hits = 0;
                for r in rays(12, m as u64) {
                    let got = e.optical_depth(&r);
                    let (want, abs) = integrate_fn(
                        &rho,
                        0.5,
                        model.origin,
                        model.vertical.fog_y,
                        model.vertical.lambda,
                        &r,
                    );
                    hits += (abs > 1e-3) as usize;
                    assert!(
                        (got - want).abs() <= 1e-12 * abs + 1e-300,
                        "m={m} {boundary:?} γ={gamma} {r:?}: {got} vs {want} (abs {abs})"
                    );
                }
                assert!(hits >= 3, "only {hits} of 12 rays meet the fog");
            }
        }
    }
}

#[test]
fn exact_patch_with_exact_vertical_equals_exact_layers() {
    // Reference: Exact::layers (walks each layer's own piece grid; checked above against
    // quadrature). ExactPatch walks the levels' cells as Algorithm 9 does.
    for m in 1..=3 {
        for boundary in [LayerExtension::Zero, LayerExtension::Periodic] {
            for &gamma in &[1.0, 0.6, 1e-4] {
                let model = pyramid(m, gamma, boundary);
                let e = Exact::layers(&model);
                let p = Layered::new(
                    &model,
                    PatchEval::Exact,
                    VerticalForm::Exact,
                    None,
                    f64::INFINITY,
                    None,
                )
                .unwrap();
                let rho = reference_density(&model);
                for r in rays(15, 7 + m as u64) {
                    let (a, b) = (p.optical_depth(&r), e.optical_depth(&r));
                    let (_, abs) = integrate_fn(
                        &rho,
                        0.5,
                        model.origin,
                        model.vertical.fog_y,
                        model.vertical.lambda,
                        &r,
                    );
                    assert!(
                        (a - b).abs() <= 1e-12 * abs + 1e-300,
                        "m={m} {boundary:?} γ={gamma}: {a} vs {b}"
                    );
                }
            }
        }
    }
}

#[test]
fn exact_patch_vertical_forms_relations() {
    // γ = 1: ρ^Y ≡ 1 so the fixed form of 8.11 is exact and the stated form multiplies each
    // cell's integral by its length. Reference: Exact::layers and a per-cell trace.
    let model = pyramid(2, 1.0, LayerExtension::Zero);
    let e = Exact::layers(&model);
    let fixed = Layered::new(
        &model,
        PatchEval::Exact,
        VerticalForm::Corrected,
        None,
        f64::INFINITY,
        None,
    )
    .unwrap();
    let stated = Layered::new(
        &model,
        PatchEval::Exact,
        VerticalForm::Stated,
        None,
        f64::INFINITY,
        None,
    )
    .unwrap();
    for r in rays(10, 3) {
        let a = fixed.optical_depth(&r);
        let b = e.optical_depth(&r);
        assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0));
        let mut cells = Vec::new();
        fixed.walk(&r, |l, c, ta, tb, v| cells.push((l, c, ta, tb, v)));
        let mut k = 0;
        stated.walk(&r, |l, c, ta, tb, v| {
            let f = cells[k];
            assert_eq!((l, c, ta, tb), (f.0, f.1, f.2, f.3));
            assert!((v - f.4 * (tb - ta)).abs() <= 1e-13 * (v.abs() + 1e-300));
            k += 1;
        });
    }
}

#[test]
fn culling_drops_exactly_the_levels_beyond_d_max() {
    // Reference: ExactPatch over the level-0 layers alone (μ = 0: d_max_l = 0 for l ≥ 1), and
    // the uncut traversal (μ = 1, d_ref beyond every ray).
    let model = pyramid(2, 0.7, LayerExtension::Zero);
    let mut level0 = model.clone();
    level0.layers.retain(|l| l.level == 0);
    let full = Layered::new(
        &model,
        PatchEval::Exact,
        VerticalForm::Exact,
        None,
        f64::INFINITY,
        None,
    )
    .unwrap();
    let mu0 = Layered::new(
        &model,
        PatchEval::Exact,
        VerticalForm::Exact,
        Some(Culling::new(5.0, 0.0).unwrap()),
        f64::INFINITY,
        None,
    )
    .unwrap();
    let mu1 = Layered::new(
        &model,
        PatchEval::Exact,
        VerticalForm::Exact,
        Some(Culling::new(1e9, 1.0).unwrap()),
        f64::INFINITY,
        None,
    )
    .unwrap();
    let only0 = Layered::new(
        &level0,
        PatchEval::Exact,
        VerticalForm::Exact,
        None,
        f64::INFINITY,
        None,
    )
    .unwrap();
    for r in rays(10, 5) {
        assert_eq!(mu0.optical_depth(&r), only0.optical_depth(&r));
        assert_eq!(mu1.optical_depth(&r), full.optical_depth(&r));
    }
    // partial culling: level l ≥ 1 integrated up to d_ref·μ^l exactly
    let c = Layered::new(
        &model,
        PatchEval::Exact,
        VerticalForm::Exact,
        Some(Culling::new(8.0, 0.5).unwrap()),
        f64::INFINITY,
        None,
    )
    .unwrap();
    for r in rays(10, 6) {
        let mut want = 0.0;
        for l in &model.layers {
            let t = if l.level == 0 {
                r.t_max
            } else {
                r.t_max.min(8.0 * 0.5f64.powi(l.level as i32))
            };
            want += brume::fog::kernel::LayerKernel::of(&model, l)
                .optical_depth(&brume::fog::Ray { t_max: t, ..r });
        }
        let got = c.optical_depth(&r);
        assert!(
            (got - want).abs() <= 1e-12 * want.abs().max(1.0),
            "{got} vs {want}"
        );
    }
}

#[test]
fn early_termination_only_for_non_negative_integrands() {
    let model = pyramid(2, 0.7, LayerExtension::Zero);
    let e = Layered::new(
        &model,
        PatchEval::Exact,
        VerticalForm::Exact,
        None,
        f64::INFINITY,
        Some(0.5),
    );
    assert!(e.err().unwrap().to_string().contains("non-negative"));
    // a non-negative φφ fog: the result reaches −ln(T_stop) and never exceeds the full value
    let f = RefFog {
        map: fogmap(6, 6, 2).iter().map(|v| v.abs() * 3.0).collect(),
        rows: 6,
        cols: 6,
        m: 2,
        h: 1.0,
        origin: [0.0, 0.0],
        gamma: 0.8,
        fog_y: 0.0,
        periodic: false,
    };
    let model = f.model();
    let full = Layered::new(
        &model,
        PatchEval::Exact,
        VerticalForm::Exact,
        None,
        f64::INFINITY,
        None,
    )
    .unwrap();
    let stop = Layered::new(
        &model,
        PatchEval::Exact,
        VerticalForm::Exact,
        None,
        f64::INFINITY,
        Some(0.1),
    )
    .unwrap();
    let ts = -(0.1f64).ln();
    let mut stopped = 0;
    for r in rays(30, 9) {
        let (a, b) = (stop.optical_depth(&r), full.optical_depth(&r));
        assert!(a <= b + 1e-15 * b);
        if b >= ts {
            assert!(a >= ts - 1e-12);
            stopped += (a < b) as usize;
        } else {
            assert_eq!(a, b);
        }
    }
    assert!(stopped > 0);
}
