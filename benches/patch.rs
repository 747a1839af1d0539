//! Patch integrals (8.3.2.2): the exact per-cell segment integral for m = 1, 2, 3 against the
//! sampled-table lookup the thesis' shader performs, measured in the same run.
//!
//! `cargo bench --bench patch`; figures in notes/benchmarks.md ("Patch integrals").

use brume::bspline::BSpline;
use brume::patch::{
    cell_patch_integrals, exact_patch, segment_integral, Patch, PatchTable, Product,
};
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use glam::DVec2;

/// 64 segments crossing a cell from border to border (deterministic), cell-local.
fn crossings() -> Vec<(DVec2, DVec2)> {
    (0..64)
        .map(|k| {
            let a = k as f64 * 0.618_033_988_749_895 % 1.0;
            let b = k as f64 * 0.414_213_562_373_095 % 1.0;
            match k % 4 {
                0 => (DVec2::new(0.0, a), DVec2::new(1.0, b)),
                1 => (DVec2::new(a, 0.0), DVec2::new(b, 1.0)),
                2 => (DVec2::new(0.0, a), DVec2::new(b, 1.0)),
                _ => (DVec2::new(a, 1.0), DVec2::new(1.0, b)),
            }
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let segs = crossings();
    let mut g = c.benchmark_group("patch");
    for m in [1usize, 2, 3] {
        let bs = BSpline::new(m).unwrap();
        // cell (1, 1) of the support (the only cell, (0, 0), for Haar)
        let k = 1.min(m - 1);
        let off = DVec2::new(k as f64, k as f64);
        let cell = Some((k as i64, k as i64));
        for f in [Product::PhiPhi, Product::PsiPsi] {
            g.bench_function(format!("exact_cell_{}_m{m}_x64", f.name()), |b| {
                b.iter(|| {
                    let mut s = 0.0;
                    for &(p, q) in &segs {
                        s += segment_integral(&bs, f, off + p, off + q, cell).unwrap();
                    }
                    black_box(s)
                })
            });
        }
        let table = PatchTable::build(&bs, 16).unwrap();
        let patch = Patch::new(&bs, Product::PsiPsi, k, k).unwrap();
        g.bench_function(format!("table_lookup_psi_psi_m{m}_n16_x64"), |b| {
            b.iter(|| {
                let mut s = 0.0;
                for &(p, q) in &segs {
                    s += table.lookup(patch, p, q).unwrap();
                }
                black_box(s)
            })
        });
    }
    // eq. 8.18 with exact patches: all s_x·s_y patches of ψψ for one cell segment, batched
    // (one walk) vs. one exact_patch call per patch
    for m in [2usize, 3] {
        let bs = BSpline::new(m).unwrap();
        let f = Product::PsiPsi;
        let (sx, sy) = f.support(&bs);
        let mut out = vec![0.0; sx * sy];
        g.bench_function(format!("cell_all_patches_batched_psi_psi_m{m}_x64"), |b| {
            b.iter(|| {
                let mut s = 0.0;
                for &(p, q) in &segs {
                    cell_patch_integrals(&bs, f, p, q, &mut out).unwrap();
                    s += out.iter().sum::<f64>();
                }
                black_box(s)
            })
        });
        g.bench_function(format!("cell_all_patches_each_psi_psi_m{m}_x64"), |b| {
            b.iter(|| {
                let mut s = 0.0;
                for &(p, q) in &segs {
                    for r in 0..sx {
                        for t in 0..sy {
                            let patch = Patch {
                                product: f,
                                i: r,
                                j: t,
                            };
                            s += exact_patch(&bs, patch, p, q).unwrap();
                        }
                    }
                }
                black_box(s)
            })
        });
    }
    let bs = BSpline::new(2).unwrap();
    g.sample_size(10);
    g.bench_function("table_build_linear_n8", |b| {
        b.iter(|| black_box(PatchTable::build(&bs, 8).unwrap().side()))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
