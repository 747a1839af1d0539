//! Criterion benches of the wavelet transform (figures in notes/benchmarks.md).
//!
//! - `periodic_4096/{haar,linear,quadratic}`: 4096×4096 f64, all 12 levels, decompose then
//!   reconstruct, alternating ordering, recursive-filter implementation (the default).
//!   `benches/pywt_peer.py` times PyWavelets' wavedec2 + waverec2('haar', 'periodization') on
//!   the same size for the ratio.
//! - `periodic_1024_quadratic/{recursive,fir}`: 1024×1024, 10 levels, the two periodic
//!   implementations side by side (the FIR form is O(n·taps), ~178 taps for quadratic).
//! - `small_80/quadratic_{zero,periodic}`: the thesis' 80×80 map, quadratic, decompose only
//!   (zero mode: 3 levels as stated; periodic: 4 levels).

use brume::bspline::BSpline;
use brume::wavelet::{decompose_2d, Extension, Filtering, Transform};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use std::time::Duration;

fn map(n0: usize, n1: usize) -> Vec<f64> {
    let mut g = brume::num::rng::Lcg(1);
    (0..n0 * n1).map(|_| g.f()).collect()
}

fn big(c: &mut Criterion) {
    let n = 4096;
    let x = map(n, n);
    let mut g = c.benchmark_group("periodic_4096");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    for (name, m) in [("haar", 1), ("linear", 2), ("quadratic", 3)] {
        let t = Transform::new(BSpline::new(m).unwrap(), 12, Extension::Periodic);
        g.bench_function(BenchmarkId::from_parameter(name), |b| {
            b.iter(|| {
                let p = decompose_2d(&t, &x, [n, n]).unwrap();
                std::hint::black_box(p.reconstruct())
            })
        });
    }
    g.finish();
    // the FIR form is O(n·taps): compare it with the recursive form on 1024² (same run)
    let n = 1024;
    let x = map(n, n);
    let mut g = c.benchmark_group("periodic_1024_quadratic");
    g.sample_size(10).measurement_time(Duration::from_secs(10));
    for (name, method) in [("recursive", Filtering::Recursive), ("fir", Filtering::Fir)] {
        let t = Transform::new(BSpline::new(3).unwrap(), 10, Extension::Periodic)
            .with_filtering(method);
        g.bench_function(name, |b| {
            b.iter(|| {
                let p = decompose_2d(&t, &x, [n, n]).unwrap();
                std::hint::black_box(p.reconstruct())
            })
        });
    }
    g.finish();
}

fn small(c: &mut Criterion) {
    let x = map(80, 80);
    let mut g = c.benchmark_group("small_80");
    let tz = Transform::new(BSpline::new(3).unwrap(), 3, Extension::Zero);
    g.bench_function("quadratic_zero", |b| {
        b.iter(|| decompose_2d(&tz, &x, [80, 80]).unwrap())
    });
    let tp = Transform::new(BSpline::new(3).unwrap(), 4, Extension::Periodic);
    g.bench_function("quadratic_periodic", |b| {
        b.iter(|| decompose_2d(&tp, &x, [80, 80]).unwrap())
    });
    g.finish();
}

criterion_group!(benches, small, big);
criterion_main!(benches);
