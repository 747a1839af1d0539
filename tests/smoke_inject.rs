//! Smoke injection (Algorithm 10, `smoke::inject`) against independent references: the dense
//! no-cut-off evaluation, the closed-form mass, the thread-count bit identity.

mod support;
use brume::smoke::inject::{inject, inject_dense, inject_stated};
use brume::smoke::model::{Rbf, SQRT_PI};
use brume::smoke::InjectMode;
use glam::DVec3;
use support::{in_pool, mixed_particles};

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

// ---------------------------------------------------------------- injection (Algorithm 10)

/// Reference: `inject_dense` evaluates every particle at every cell with `Rbf::eval` /
/// `Rbf::box_average` (no sweep, no cut-off, no separable factorisation).
#[test]
fn sweep_injection_matches_dense_reference_within_cutoff_bound_both_modes() {
    let rbfs = mixed_particles(40, 7);
    let (min, max) = (DVec3::splat(-1.0), DVec3::new(1.0, 1.5, 1.0));
    let dims = [17, 20, 19];
    for mode in [InjectMode::Point, InjectMode::Average] {
        let dense = inject_dense(&rbfs, dims, min, max, mode);
        let full = inject(&rbfs, dims, min, max, mode, 0.0);
        let peak = dense.data.iter().fold(0.0f64, |a, &b| a.max(b));
        assert!(
            max_abs_diff(&full.ev.data, &dense.data) <= 1e-13 * peak,
            "{mode:?} tol 0"
        );
        for tol in [1e-8, 1e-4, 1e-2] {
            let cut = inject(&rbfs, dims, min, max, mode, tol);
            let err = max_abs_diff(&cut.ev.data, &dense.data);
            assert!(
                err <= cut.cutoff_bound + 1e-13 * peak,
                "{mode:?} tol {tol}: error {err} > bound {}",
                cut.cutoff_bound
            );
            assert!(cut.evaluations < full.evaluations);
        }
    }
}

/// Algorithm 10 as printed sorts on centres but tests extents and lags its bounds by a slice:
/// a wide particle sorted behind a narrow one is missed. The fixed sweep is checked against the
/// dense reference on the same scene.
#[test]
fn alg10_as_stated_misses_wide_particle_behind_narrow_one_fixed_sweep_does_not() {
    let (min, max) = (DVec3::splat(-1.0), DVec3::splat(1.0));
    let dims = [16, 16, 16];
    let rbfs = vec![
        // narrow, centre z = 0.1
        Rbf {
            center: DVec3::new(0.0, 0.0, 0.1),
            density: 1.0,
            inverse_width: 20.0,
        },
        // wide, centre z = 0.2: sorted behind the narrow one, reaches down to the first slice
        Rbf {
            center: DVec3::new(0.0, 0.0, 0.2),
            density: 1.0,
            inverse_width: 1.5,
        },
    ];
    let tol = 1e-6;
    let dense = inject_dense(&rbfs, dims, min, max, InjectMode::Point);
    let fixed = inject(&rbfs, dims, min, max, InjectMode::Point, tol);
    let stated = inject_stated(&rbfs, dims, min, max, tol);
    let ef = max_abs_diff(&fixed.ev.data, &dense.data);
    let es = max_abs_diff(&stated.data, &dense.data);
    assert!(ef <= fixed.cutoff_bound, "fixed sweep error {ef}");
    // the wide particle's density at z ≈ −0.5 is ~e^{-1.5²·0.49} ≈ 0.33: missed entirely
    assert!(es > 0.2, "as-stated error only {es}");
    // slice 0 (z centre −0.9375): the wide particle reaches it; the stated sweep draws nothing
    let c = dense.index(8, 8, 0);
    assert!(dense.data[c] > 0.01 && stated.data[c] == 0.0);
}

/// Independent closed form: the cell averages of a particle well inside the box integrate to
/// its total mass c·(√π/a)³.
#[test]
fn average_injection_conserves_mass_closed_form() {
    let g = Rbf {
        center: DVec3::new(0.05, -0.1, 0.13),
        density: 2.0,
        inverse_width: 7.0,
    };
    let (min, max) = (DVec3::splat(-1.0), DVec3::splat(1.0));
    let inj = inject(&[g], [9, 13, 11], min, max, InjectMode::Average, 0.0);
    let h = inj.ev.cell_size();
    let mass: f64 = inj.ev.data.iter().sum::<f64>() * h.x * h.y * h.z;
    let exact = 2.0 * (SQRT_PI / 7.0).powi(3);
    assert!(((mass - exact) / exact).abs() < 1e-12, "{mass} vs {exact}");
}

#[test]
fn injection_is_bit_identical_with_1_2_8_threads() {
    let rbfs = mixed_particles(30, 11);
    let run = || {
        inject(
            &rbfs,
            [12, 14, 16],
            DVec3::splat(-1.0),
            DVec3::splat(1.0),
            InjectMode::Average,
            1e-6,
        )
        .ev
        .data
    };
    let a = in_pool(1, run);
    assert_eq!(a, in_pool(2, run));
    assert_eq!(a, in_pool(8, run));
}
