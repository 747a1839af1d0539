//! Integrators on real wavelet pyramids (`fog::layers::decompose` of the fogmap).
//! References: `Exact` on the fogmap's own spline (independent of the decomposition; checked
//! against quadrature in fog_exact.rs) and `Exact::layers` (checked against pointwise quadrature
//! on φ/ψ layers in fog_layered.rs).

mod support;
use brume::fog::layers::decompose;
use brume::fog::{
    Exact, FogModel, LayerExtension, Layered, PatchEval, RayIntegrator, Vertical, VerticalForm,
};
use std::sync::Arc;
use support::fog::*;

fn model(m: usize, boundary: LayerExtension, levels: usize, gamma: f64) -> FogModel {
    let map = fogmap(16, 16, 5 + m as u64);
    let mut f = FogModel::from_fogmap(
        &map,
        16,
        16,
        m,
        boundary,
        [-2.0, 1.0],
        0.75,
        Vertical::new(gamma, 0.2).unwrap(),
    )
    .unwrap();
    decompose(&mut f, levels).unwrap();
    f
}

fn rays(n: usize, seed: u64) -> Vec<brume::fog::Ray> {
    let mut r = Lcg(seed);
    (0..n)
        .map(|k| {
            let o = [r.range(-4.0, 12.0), r.range(-1.0, 1.5), r.range(-1.0, 15.0)];
            let d = match k % 4 {
                0 => [1.0, -0.0, 0.0],
                1 => [-0.0, 0.02, 1.0],
                _ => [r.range(-1.0, 1.0), r.range(-0.2, 0.2), r.range(-1.0, 1.0)],
            };
            ray(o, d, r.range(2.0, 25.0))
        })
        .collect()
}

#[test]
fn exact_layers_equal_exact_on_periodic_and_haar_pyramids() {
    // Periodic pyramids and Haar pyramids reconstruct the fogmap exactly (to rounding), so
    // integrating the layers must give the spline's optical depth.
    let cases = [
        (1, LayerExtension::Zero),
        (1, LayerExtension::Periodic),
        (2, LayerExtension::Periodic),
        (3, LayerExtension::Periodic),
    ];
    for (m, b) in cases {
        for levels in [1, 2] {
            let f = model(m, b, levels, 0.6);
            assert_eq!(f.layers.len(), 1 + 3 * levels);
            let (e, l) = (Exact::new(&f), Exact::layers(&f));
            let mut abs = 0.0;
            for r in rays(24, 1) {
                let (a, c) = (e.optical_depth(&r), l.optical_depth(&r));
                abs += a.abs();
                assert!(
                    (a - c).abs() <= 1e-11 * (1.0 + a.abs()),
                    "m={m} {b:?} L={levels}: {a} vs {c}"
                );
            }
            assert!(abs > 1.0);
        }
    }
}

#[test]
fn exact_patch_exact_vertical_equals_exact_layers_on_pyramids() {
    for m in 1..=3 {
        for b in [LayerExtension::Zero, LayerExtension::Periodic] {
            let f = model(m, b, 2, 0.5);
            let l = Exact::layers(&f);
            let p = Layered::new(
                &f,
                PatchEval::Exact,
                VerticalForm::Exact,
                None,
                f64::INFINITY,
                None,
            )
            .unwrap();
            assert_eq!(p.level_count(), 2); // levels 0 (approx, detail_0) and 1
            for r in rays(20, 2) {
                let (a, c) = (p.optical_depth(&r), l.optical_depth(&r));
                assert!(
                    (a - c).abs() <= 1e-12 * (1.0 + c.abs()),
                    "m={m} {b:?}: {a} vs {c}"
                );
            }
        }
    }
}

#[test]
fn thesis_table_error_shrinks_with_n_against_exact_patch() {
    // Reference: ExactPatch with the same vertical form and traversal, so the difference is the
    // sampled table's error alone.
    let f = model(2, LayerExtension::Zero, 1, 0.5);
    let bs = brume::bspline::BSpline::new(2).unwrap();
    let reference = Layered::new(
        &f,
        PatchEval::Exact,
        VerticalForm::Corrected,
        None,
        20.0,
        None,
    )
    .unwrap();
    let rs = rays(40, 3);
    let want: Vec<f64> = rs.iter().map(|r| reference.optical_depth(r)).collect();
    let mut errs = Vec::new();
    for n in [3, 5, 9] {
        let t = brume::patch::PatchTable::build(&bs, n).unwrap();
        let th = Layered::new(
            &f,
            PatchEval::Table(Arc::new(t)),
            VerticalForm::Corrected,
            None,
            20.0,
            None,
        )
        .unwrap();
        let num: f64 = rs
            .iter()
            .zip(&want)
            .map(|(r, w)| (th.optical_depth(r) - w).powi(2))
            .sum();
        let den: f64 = want.iter().map(|w| w * w).sum();
        errs.push((num / den).sqrt());
    }
    assert!(errs[1] < errs[0] && errs[2] < errs[1], "{errs:?}");
    assert!(errs[2] < 0.2, "{errs:?}");
    // the table cannot carry the exact vertical factor
    let t = brume::patch::PatchTable::build(&bs, 3).unwrap();
    assert!(Layered::new(
        &f,
        PatchEval::Table(Arc::new(t)),
        VerticalForm::Exact,
        None,
        20.0,
        None
    )
    .is_err());
}

#[test]
fn trace_terms_from_crate_patch_sum_to_each_cells_integral() {
    // Reference: crate::patch::segment_integral (patch's own exact segment integrals, split at
    // knot lines independently of fog's polynomial cells). With γ = 1 each cell's integral must
    // be Σ C·patch·Δt/|exit − entry| (arc length in cell units → ray parameter).
    for m in 1..=3 {
        let f = model(m, LayerExtension::Zero, 1, 1.0);
        let l = Layered::new(
            &f,
            PatchEval::Exact,
            VerticalForm::Corrected,
            None,
            f64::INFINITY,
            None,
        )
        .unwrap();
        for r in rays(6, 4) {
            let cells = l.trace(&r);
            let total = l.optical_depth(&r);
            if let Some(c) = cells.last() {
                assert!((c.running_sum - total).abs() <= 1e-14 * (1.0 + total.abs()));
            }
            for c in &cells {
                let (entry, exit) = (c.entry.unwrap(), c.exit.unwrap());
                let lu = ((exit[0] - entry[0]).powi(2) + (exit[1] - entry[1]).powi(2)).sqrt();
                let s: f64 = c
                    .terms
                    .iter()
                    .map(|t| t.coefficient * t.patch_integral)
                    .sum();
                let want = s * (c.t_exit - c.t_enter) / lu;
                let mag: f64 = c.terms.iter().map(|t| t.coefficient.abs()).sum::<f64>()
                    * (c.t_exit - c.t_enter);
                assert!(
                    (c.integral - want).abs() <= 1e-11 * (mag + 1e-300),
                    "m={m}: {} vs {want}",
                    c.integral
                );
            }
        }
    }
}

/// The zero-extension margin K (`FogModel::margin`, the scene's `fog.margin`): reference `Exact`
/// on the fogmap's own spline, which never sees the decomposition. With K = 0 (the thesis'
/// growth) the truncated pyramid misses part of the spline; its reconstruction residual r falls
/// geometrically with K (slower for quadratic: K = 16 leaves r ≈ 4e-7 on this map), so at a
/// large K (16 linear, 32 quadratic) the layers integrate to the spline's optical depth. The
/// same margin reaches the deconstruction: NonRegular at d_ε = 0 then equals Exact too.
#[test]
fn margin_large_k_exact_layers_and_nonregular_match_exact_where_k0_does_not() {
    use brume::fog::NonRegular;
    for (m, big) in [(2, 16usize), (3, 32)] {
        let mut errs = Vec::new();
        for k in [0usize, big] {
            let map = fogmap(16, 16, 5 + m as u64);
            let mut f = FogModel::from_fogmap(
                &map,
                16,
                16,
                m,
                LayerExtension::Zero,
                [-2.0, 1.0],
                0.75,
                Vertical::new(0.6, 0.2).unwrap(),
            )
            .unwrap();
            f.margin = k;
            let r = decompose(&mut f, 2).unwrap().unwrap();
            let (e, l) = (Exact::new(&f), Exact::layers(&f));
            let nr = NonRegular::new(&f, 2, 0.0, VerticalForm::Exact, f64::INFINITY).unwrap();
            let (mut worst, mut worst_nr, mut scale) = (0.0f64, 0.0f64, 0.0f64);
            for ray in rays(24, 7) {
                let a = e.optical_depth(&ray);
                worst = worst.max((l.optical_depth(&ray) - a).abs());
                worst_nr = worst_nr.max((nr.optical_depth(&ray) - a).abs());
                scale = scale.max(a.abs());
            }
            assert!(scale > 0.5);
            errs.push((r, worst / scale, worst_nr / scale));
        }
        let ((r0, e0, _), (r16, e16, n16)) = (errs[0], errs[1]);
        assert!(r0 > 1e-3 && e0 > 1e-4, "m={m}: K=0 r={r0} err={e0}");
        assert!(r16 < 1e-9, "m={m}: K={big} r={r16}");
        assert!(e16 < 1e-9 && n16 < 1e-9, "m={m}: K={big} {e16} {n16}");
    }
}

/// `fog.margin` in a scene file: absent = 0 (today's layers, bit for bit), a value reaches the
/// decomposition, and bad values are refused naming the key.
#[test]
fn scene_margin_key_default_value_and_errors() {
    use brume::fog::Scene;
    let d = tempfile::tempdir().unwrap();
    let map = fogmap(8, 8, 3);
    brume::io::write_npy(
        &d.path().join("m.npy"),
        &[8, 8],
        &map,
        brume::io::Dtype::F64,
    )
    .unwrap();
    let write = |extra: &str, boundary: &str| {
        let p = d.path().join("s.toml");
        std::fs::write(
            &p,
            format!(
                "[fog]\nfogmap = \"m.npy\"\nbasis = \"linear\"\nlevels = 2\nboundary = \
                 \"{boundary}\"\norigin = [0.0, 0.0]\ncell_size = 1.0\ngamma = 0.5\nfog_y = 0.0\n\
                 {extra}\n[camera]\nposition = [4.0, 2.0, 12.0]\ntarget = [4.0, 0.0, 4.0]\n\
                 up = [0.0, 1.0, 0.0]\nfov = 50.0\nresolution = [4, 4]\n"
            ),
        )
        .unwrap();
        Scene::load(&p)
    };
    let plain = write("", "zero").unwrap();
    let zero = write("margin = 0", "zero").unwrap();
    let four = write("margin = 4", "zero").unwrap();
    assert_eq!(plain.fog.margin, 0);
    assert_eq!(four.fog.margin, 4);
    for (a, b) in plain.fog.layers.iter().zip(&zero.fog.layers) {
        assert_eq!(
            (a.rows, a.cols, a.off, &a.coefs),
            (b.rows, b.cols, b.off, &b.coefs)
        );
    }
    // K = 4 widens every layer by 4 translations per side
    for (a, b) in plain.fog.layers.iter().zip(&four.fog.layers) {
        assert_eq!((b.rows, b.cols), (a.rows + 8, a.cols + 8), "{}", a.name);
        assert_eq!(b.off, [a.off[0] - 4, a.off[1] - 4]);
    }
    for (extra, boundary, want) in [
        ("margin = -1", "zero", "0..="),
        ("margin = 5000", "zero", "0..="),
        ("margin = 2", "periodic", "periodic"),
        ("margin = 1.5", "zero", "margin"),
    ] {
        let e = format!("{:#}", write(extra, boundary).unwrap_err());
        assert!(e.contains("margin") && e.contains(want), "{extra}: {e}");
    }
}
