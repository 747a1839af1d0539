//! smoke::propagate: "empty regions are not swept" — the occlusion sweep skips the cells
//! whose predecessor box (light's cell to cell) holds no medium. The skipped sweep must equal
//! the unskipped sweep and the ping-pong passes (an independent implementation, `Gather` in f64,
//! which never skips) bit for bit, and skip exactly the cells a brute-force box scan says it may.

mod support;
use brume::grid::Grid3;
use brume::num::rng::Lcg;
use brume::real::Arith;
use brume::smoke::propagate::{
    propagate_pingpong, OccupiedCells, Propagation, Propagator, SharedExtinction,
};
use glam::DVec3;

const METHODS: [Propagation; 3] = [
    Propagation::StatedLiteral,
    Propagation::Stated,
    Propagation::Corrected,
];

/// A 16×14×12 grid, non-cubic cells, medium only in cells [5, 9]×[4, 8]×[3, 6] (with a few
/// zero cells inside it) and −0.0 scattered in the empty space.
fn sparse_medium() -> Grid3<f64> {
    let mut r = Lcg(7);
    let mut g = Grid3::filled(
        [16, 14, 12],
        DVec3::new(-1.0, -0.5, -0.8),
        DVec3::new(1.0, 1.3, 0.7),
        0.0,
    );
    for i in 0..16 {
        for j in 0..14 {
            for k in 0..12 {
                let f = g.index(i, j, k);
                let inside = (5..=9).contains(&i) && (4..=8).contains(&j) && (3..=6).contains(&k);
                let u = r.f();
                g.data[f] = if inside && u > 0.1 {
                    0.5 + 2.0 * u
                } else if u < 0.2 {
                    -0.0
                } else {
                    0.0
                };
            }
        }
    }
    // the cells holding the "inside" lights are occupied
    for c in [[7, 6, 4], [6, 5, 5]] {
        let f = g.index(c[0], c[1], c[2]);
        g.data[f] = 1.5;
    }
    g
}

/// Lights inside the medium (at an occupied cell's centre and off centre), outside it in the
/// empty part of the box (several octants, a grid corner), on its edge (exactly on the face
/// between an occupied cell and an empty one: the half-open rule puts it in the empty cell),
/// and in a −0.0 cell.
fn lights(g: &Grid3<f64>) -> Vec<(&'static str, DVec3)> {
    let h = g.cell_size();
    let face = g.min.x + 10.0 * h.x; // between x-cells 9 (medium) and 10 (empty)
    let zero_cell = (0..g.data.len())
        .find(|&f| g.data[f] == 0.0 && g.data[f].is_sign_negative())
        .unwrap();
    let [zi, zj, zk] = [zero_cell / (14 * 12), (zero_cell / 12) % 14, zero_cell % 12];
    vec![
        ("inside, centre", g.cell_center(7, 6, 4)),
        (
            "inside, off centre",
            g.cell_center(6, 5, 5) + DVec3::new(0.3, -0.2, 0.45) * h,
        ),
        ("outside, +x+y+z", g.cell_center(13, 12, 10)),
        (
            "outside, -x-y-z off centre",
            g.cell_center(1, 2, 0) + DVec3::new(-0.4, 0.1, 0.3) * h,
        ),
        ("outside, mixed octant", g.cell_center(2, 11, 9)),
        ("outside, min corner", g.min),
        (
            "edge, on the +x face",
            DVec3::new(face, g.cell_center(0, 6, 0).y, g.cell_center(0, 0, 5).z),
        ),
        ("in a -0.0 cell", g.cell_center(zi, zj, zk)),
    ]
}

/// Brute force: cells X ≠ L whose box spanned with L holds only zero cells.
fn brute_skippable(g: &Grid3<f64>, l: [usize; 3]) -> u64 {
    let [nx, ny, nz] = g.dims;
    let mut n = 0;
    for i in 0..nx {
        for j in 0..ny {
            for k in 0..nz {
                if [i, j, k] == l {
                    continue;
                }
                let mut empty = true;
                'b: for a in i.min(l[0])..=i.max(l[0]) {
                    for b in j.min(l[1])..=j.max(l[1]) {
                        for c in k.min(l[2])..=k.max(l[2]) {
                            if g.data[g.index(a, b, c)] != 0.0 {
                                empty = false;
                                break 'b;
                            }
                        }
                    }
                }
                n += empty as u64;
            }
        }
    }
    n
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// Reference: `propagate_pingpong` (Algorithm 11's passes over every cell, f64 `Gather`, no
/// skipping) and the same sweep with `occupancy = None`; both compared bit for bit (signs of
/// zero included) with the skipping sweep.
#[test]
fn skipping_sweep_equals_unskipped_sweep_and_pingpong_bit_for_bit_lights_inside_outside_edge() {
    let g = sparse_medium();
    for (name, l) in lights(&g) {
        let lc = g.cell_of(l).unwrap();
        let expect_skipped = brute_skippable(&g, lc);
        for m in METHODS {
            let skip = Propagator::new(m).run_counted(&g, l).unwrap();
            let full = Propagator::new(m)
                .skip_empty(false)
                .run_counted(&g, l)
                .unwrap();
            let (pp, _) = propagate_pingpong(&g, l, m).unwrap();
            assert_eq!(bits(&skip.tau.data), bits(&full.tau.data), "{name} {m:?}");
            assert_eq!(
                bits(&skip.tau.data),
                bits(&pp.data),
                "{name} {m:?} vs ping-pong"
            );
            assert_eq!(full.skipped, 0);
            assert_eq!(skip.skipped, expect_skipped, "{name} {m:?}: skipped cells");
        }
        if name.starts_with("inside") {
            assert_eq!(expect_skipped, 0, "{name}: the light's cell holds medium");
        } else {
            assert!(
                expect_skipped > 100,
                "{name}: only {expect_skipped} skippable"
            );
        }
    }
}

fn gpu_case(a: Arith, g: &Grid3<f64>) {
    for (name, l) in lights(g) {
        for m in METHODS {
            let skip = Propagator::new(m).arith(a).run_counted(g, l).unwrap();
            let full = Propagator::new(m)
                .arith(a)
                .skip_empty(false)
                .run_counted(g, l)
                .unwrap();
            assert_eq!(
                bits(&skip.tau.data),
                bits(&full.tau.data),
                "{} {name} {m:?}",
                a.name()
            );
            if !name.starts_with("inside") {
                assert!(skip.skipped > 0, "{} {name} {m:?}", a.name());
            }
        }
    }
}

/// Reference: the same emulated-f32 sweep without skipping (every gather computed).
#[test]
fn skipping_sweep_equals_unskipped_in_emulated_gpu_arithmetic() {
    let g = sparse_medium();
    gpu_case(Arith::F32, &g);
    gpu_case(Arith::F32Fma, &g);
    gpu_case(Arith::F32FmaApprox, &g);
}

/// Where the arithmetic cannot keep an all-zero gather at +0 (a box so small that f32 cell
/// lengths are subnormal, so an approximate reciprocal of a weight overflows; a box so large
/// that f64 lengths overflow), skipping switches itself off: still bit-identical (NaNs
/// included) to the unskipped sweep.
#[test]
fn skipping_switches_off_where_zero_gathers_would_not_be_zero() {
    for (scale, f64_run) in [(1e-39, false), (1e300, true)] {
        let mut g = sparse_medium();
        g.min *= scale;
        g.max *= scale;
        assert!(OccupiedCells::of(&g).is_some());
        let l = g.cell_center(13, 12, 10);
        for m in METHODS {
            let (a, b) = if f64_run {
                (
                    Propagator::new(m).run_counted(&g, l).unwrap(),
                    Propagator::new(m)
                        .skip_empty(false)
                        .run_counted(&g, l)
                        .unwrap(),
                )
            } else {
                (
                    Propagator::new(m)
                        .arith(Arith::F32FmaApprox)
                        .run_counted(&g, l)
                        .unwrap(),
                    Propagator::new(m)
                        .arith(Arith::F32FmaApprox)
                        .skip_empty(false)
                        .run_counted(&g, l)
                        .unwrap(),
                )
            };
            assert_eq!(bits(&a.tau.data), bits(&b.tau.data), "scale {scale} {m:?}");
            assert_eq!(a.skipped, 0, "scale {scale} {m:?}: skipping must be off");
        }
    }
}

/// Reference: direct counting of the non-zero cells in random boxes.
#[test]
fn occupancy_box_counts_match_brute_force() {
    let g = sparse_medium();
    let occ = OccupiedCells::of(&g).unwrap();
    let mut r = Lcg(3);
    for _ in 0..500 {
        let p = |r: &mut Lcg| [0, 1, 2].map(|a| (r.f() * g.dims[a] as f64) as usize);
        let (a, b) = (p(&mut r), p(&mut r));
        let lo = [0, 1, 2].map(|i| a[i].min(b[i]));
        let hi = [0, 1, 2].map(|i| a[i].max(b[i]));
        let mut n = 0;
        for i in lo[0]..=hi[0] {
            for j in lo[1]..=hi[1] {
                for k in lo[2]..=hi[2] {
                    n += (g.data[g.index(i, j, k)] != 0.0) as u32;
                }
            }
        }
        assert_eq!(occ.count(lo, hi), n, "{lo:?}..={hi:?}");
        assert_eq!(occ.box_empty(a, b), n == 0);
    }
    // the whole grid, and a single cell
    let total = g.data.iter().filter(|v| **v != 0.0).count() as u32;
    assert_eq!(occ.count([0; 3], [15, 13, 11]), total);
    assert_eq!(occ.count([7, 6, 4], [7, 6, 4]), 1);
}

#[test]
fn skipping_propagation_is_bit_identical_with_1_2_8_threads() {
    let g = sparse_medium();
    let ls: Vec<DVec3> = lights(&g).into_iter().map(|x| x.1).collect();
    let run = || {
        let mut v = Vec::new();
        for t in Propagator::new(Propagation::Stated)
            .volumes(&SharedExtinction::new(&g, &ls).unwrap(), None)
            .unwrap()
        {
            v.extend(bits(&t.data));
        }
        v
    };
    let pool = |n: usize| support::in_pool(n, run);
    let a = pool(1);
    assert_eq!(a, pool(2));
    assert_eq!(a, pool(8));
}
