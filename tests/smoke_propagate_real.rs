//! Smoke (ch. 12): the propagation's wavefront pass in emulated GPU arithmetic (`Propagator::arith`, `wavefront_in::<R>`).
//!
//! References: the f64 instantiation is compared with the ping-pong passes and the
//! Manhattan-order sweep, which keep their own f64 `DVec3` gather (written separately, not
//! generic), so bit equality proves that making the sweep generic changed no f64 bit; the f32
//! runs are compared with the closed form (M + 1)·K·h of a homogeneous medium, computed here in
//! f64, and with the f64 run.

mod support;
use brume::grid::Grid3;
use brume::num::rng::Lcg;
use brume::real::Arith;
use brume::smoke::propagate::{propagate_manhattan, propagate_pingpong, Propagation, Propagator};
use glam::DVec3;

const EPS32: f64 = 1.0 / (1u64 << 24) as f64; // 2⁻²⁴, f32 unit roundoff

/// Non-cubic cells, values spanning zero, tiny and large extinctions, an empty slab.
fn heterogeneous(dims: [usize; 3], seed: u64) -> Grid3<f64> {
    let mut r = Lcg(seed);
    let mut g = Grid3::filled(
        dims,
        DVec3::new(-1.3, 0.2, -0.7),
        DVec3::new(1.1, 2.9, 0.8),
        0.0,
    );
    for (f, v) in g.data.iter_mut().enumerate() {
        let u = r.f();
        *v = match f % 5 {
            0 => 0.0,
            1 => 1e-6 * u,
            2 => 40.0 * u,
            _ => 3.0 * u,
        };
        if f / (dims[1] * dims[2]) == 2 {
            *v = 0.0; // an empty x-slab
        }
    }
    g
}

#[test]
fn generic_f64_sweep_equals_f64_pingpong_and_manhattan_bit_for_bit() {
    let k = heterogeneous([8, 10, 7], 11);
    let h = k.cell_size();
    let lights = [
        k.cell_center(3, 4, 2),
        k.cell_center(6, 1, 5) + DVec3::new(-0.37, 0.12, 0.45) * h,
        k.max - DVec3::splat(1e-9),
    ];
    for &l in &lights {
        for m in [
            Propagation::StatedLiteral,
            Propagation::Stated,
            Propagation::Corrected,
        ] {
            let g = Propagator::new(m).run(&k, l).unwrap();
            let (p, _) = propagate_pingpong(&k, l, m).unwrap();
            assert_eq!(g.data, p.data, "{m:?} light {l}: generic f64 vs ping-pong");
            let mh = propagate_manhattan(&k, l, m).unwrap();
            assert_eq!(g.data, mh.data, "{m:?} light {l}: generic f64 vs Manhattan");
            assert_eq!(g.data, Propagator::new(m).run(&k, l).unwrap().data);
            assert!(g.data.iter().all(|v| v.is_finite() && *v >= 0.0));
        }
    }
}

/// The arithmetic of emulated f32 with (`F`) or without fused multiply-add and with (`A`) or
/// without the fast `exp`/`rcp`/division.
fn arith_of<const F: bool, const A: bool>() -> Arith {
    match (F, A) {
        (false, false) => Arith::F32,
        (true, false) => Arith::F32Fma,
        (false, true) => Arith::F32Approx,
        (true, true) => Arith::F32FmaApprox,
    }
}

fn homogeneous_error<const F: bool, const A: bool>(m: Propagation) -> (f64, f64) {
    let kk = 1.7;
    let n = 20;
    let k = Grid3::filled(
        [n, n, n],
        DVec3::new(-0.3, 0.1, 0.0),
        DVec3::new(2.7, 3.1, 3.0),
        kk,
    );
    let h = 3.0 / n as f64;
    let l = [7usize, 3, 12];
    let s = k.cell_center(l[0], l[1], l[2]);
    let t = Propagator::new(m)
        .arith(arith_of::<F, A>())
        .run(&k, s)
        .unwrap();
    let t64 = Propagator::new(m).run(&k, s).unwrap();
    let (mut worst_ratio, mut worst_rel) = (0.0f64, 0.0f64);
    for f in 0..t.data.len() {
        let c = brume::io::unravel(f, &k.dims);
        let md = (0..3).map(|a| c[a].abs_diff(l[a])).sum::<usize>();
        let want = (md + 1) as f64 * kk * h;
        let rel = (t.data[f] - want).abs() / want;
        let bound = (md + 2) as f64 * 8.0 * EPS32;
        assert!(
            rel <= bound,
            "{m:?} f32(fma={F},approx={A}) cell {c:?} M={md}: {} vs {want}, rel {rel:e} > {bound:e}",
            t.data[f]
        );
        // the f64 run is within 1e-13 of the closed form (smoke_propagate), so the same bound holds
        assert!((t.data[f] - t64.data[f]).abs() <= bound * want + 1e-13 * want);
        worst_ratio = worst_ratio.max(rel / ((md + 2) as f64 * EPS32));
        worst_rel = worst_rel.max(rel);
    }
    (worst_rel, worst_ratio)
}

/// The f32 sweep's error against the closed form (M + 1)·K·h stays within (M + 2)·8·2⁻²⁴
/// relative, with and without FMA and with fast division.
#[test]
fn f32_sweep_error_within_manhattan_bound_of_closed_form_homogeneous() {
    for m in [Propagation::StatedLiteral, Propagation::Stated] {
        let r = [
            homogeneous_error::<false, false>(m),
            homogeneous_error::<true, false>(m),
            homogeneous_error::<true, true>(m),
        ];
        eprintln!(
            "{m:?}: worst relative error vs (M+1)·K·h (in units of (M+2)·2⁻²⁴): \
             f32 {:.3e} ({:.2}), f32+fma {:.3e} ({:.2}), f32+fma+approx {:.3e} ({:.2})",
            r[0].0, r[0].1, r[1].0, r[1].1, r[2].0, r[2].1
        );
        assert!(r[0].0 > 0.0, "f32 rounding shows");
    }
}

/// The corrected variant in f32 against K·|x − S| (exact in a homogeneous medium): the step
/// |x − S| − mean |n − S| cancels, so its error is larger than the as-stated one; stated and
/// checked as (M + 2)·64·2⁻²⁴ relative (measured worst printed).
#[test]
fn f32_corrected_sweep_error_within_bound_homogeneous() {
    let kk = 0.9;
    let n = 16;
    let k = Grid3::filled([n, n, n], DVec3::ZERO, DVec3::splat(2.0), kk);
    let s = k.cell_center(5, 9, 4) + DVec3::new(0.013, -0.021, 0.007);
    let l = [5usize, 9, 4];
    let t = Propagator::new(Propagation::Corrected)
        .arith(Arith::F32Fma)
        .run(&k, s)
        .unwrap();
    let mut worst = 0.0f64;
    for f in 0..t.data.len() {
        let c = brume::io::unravel(f, &k.dims);
        let md = (0..3).map(|a| c[a].abs_diff(l[a])).sum::<usize>();
        let want = kk * (k.cell_center(c[0], c[1], c[2]) - s).length();
        let rel = (t.data[f] - want).abs() / want;
        assert!(
            rel <= (md + 2) as f64 * 64.0 * EPS32,
            "cell {c:?}: rel {rel:e}"
        );
        worst = worst.max(rel / ((md + 2) as f64 * EPS32));
    }
    eprintln!("corrected f32+fma: worst relative error {worst:.2}·(M+2)·2⁻²⁴");
}

/// FMA changes bits somewhere, and every f32 run differs from f64 somewhere but stays close.
#[test]
fn fma_and_non_fma_f32_sweeps_differ_on_heterogeneous_volume() {
    let k = heterogeneous([12, 9, 10], 3);
    let s = k.cell_center(4, 4, 6) + DVec3::new(0.01, 0.02, -0.03);
    for m in [
        Propagation::StatedLiteral,
        Propagation::Stated,
        Propagation::Corrected,
    ] {
        let a = Propagator::new(m).arith(Arith::F32).run(&k, s).unwrap();
        let b = Propagator::new(m).arith(Arith::F32Fma).run(&k, s).unwrap();
        let c = Propagator::new(m)
            .arith(Arith::F32FmaApprox)
            .run(&k, s)
            .unwrap();
        let r = Propagator::new(m).run(&k, s).unwrap();
        let differ = a.data.iter().zip(&b.data).filter(|(x, y)| x != y).count();
        assert!(differ > 0, "{m:?}: FMA changes some cell");
        assert!(b.data != c.data, "{m:?}: fast division changes some cell");
        let mut worst = 0.0f64;
        for (g, want) in a.data.iter().zip(&r.data) {
            assert!(g.is_finite());
            if *want > 0.0 {
                worst = worst.max((g - want).abs() / want);
            }
        }
        assert!(worst > 0.0 && worst < 1e-4, "{m:?}: worst {worst:e}");
        eprintln!(
            "{m:?}: FMA vs no FMA differ in {differ}/{} cells; f32 vs f64 worst relative {worst:.3e}",
            a.data.len()
        );
    }
}
