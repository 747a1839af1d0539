//! Smoke optical depths (eq. 12.4, `smoke::optical_depth`) and the grid DDA they walk, against
//! independent references (sorted plane crossings, closed forms, fine quadrature).

mod support;
use brume::grid::dda3::{Dda3, GridGeom};
use brume::grid::Grid3;
use brume::num::rng::Lcg;
use brume::smoke::model::Rbf;
use brume::smoke::optical_depth::{dda, exact_rbf};
use glam::DVec3;
use support::mixed_particles;

// ---------------------------------------------------------------- exact optical depth

/// An independent DDA reference: all plane crossings collected and sorted, each piece's cell
/// found from its midpoint by `Grid3::cell_of`.
fn sorted_crossings(ev: &Grid3<f64>, p0: DVec3, p1: DVec3) -> f64 {
    let d = p1 - p0;
    let len = d.length();
    let h = ev.cell_size();
    let mut ts = vec![0.0, 1.0];
    for a in 0..3 {
        if d[a] != 0.0 {
            for i in 0..=ev.dims[a] {
                let x = ev.min[a] + i as f64 * h[a];
                let t = (x - p0[a]) / d[a];
                if t > 0.0 && t < 1.0 {
                    ts.push(t);
                }
            }
        }
    }
    ts.sort_by(f64::total_cmp);
    let mut s = 0.0;
    for w in ts.windows(2) {
        if w[1] > w[0] {
            let m = p0 + 0.5 * (w[0] + w[1]) * d;
            if let Some([i, j, k]) = ev.cell_of(m) {
                s += ev.data[ev.index(i, j, k)] * (w[1] - w[0]) * len;
            }
        }
    }
    s
}

#[test]
fn dda_optical_depth_matches_sorted_crossings_reference_including_edge_cases() {
    let mut r = Lcg(3);
    let (min, max) = (DVec3::new(-1.0, -0.5, 0.0), DVec3::new(1.0, 1.5, 1.0));
    let mut ev = Grid3::filled([8, 10, 6], min, max, 0.0);
    for v in ev.data.iter_mut() {
        *v = 5.0 * r.f();
    }
    let mut segs = Vec::new();
    for _ in 0..400 {
        segs.push((r.v(min - 0.3, max + 0.3), r.v(min - 0.3, max + 0.3)));
    }
    // axis-parallel with −0.0, along a face plane, along an edge, through corners, zero length
    let h = ev.cell_size();
    segs.push((DVec3::new(-2.0, 0.1, 0.3), DVec3::new(2.0, 0.1, 0.3)));
    segs.push((
        DVec3::new(0.3, -0.0, 0.5),
        DVec3::new(0.3, -0.0 - 0.0, 0.5) + DVec3::new(-0.0, 0.0, 0.4),
    ));
    segs.push((
        DVec3::new(-2.0, min.y + 2.0 * h.y, 0.5),
        DVec3::new(2.0, min.y + 2.0 * h.y, 0.5),
    ));
    segs.push((
        DVec3::new(-2.0, min.y + 3.0 * h.y, min.z + h.z),
        DVec3::new(2.0, min.y + 3.0 * h.y, min.z + h.z),
    ));
    segs.push((min, min + 6.0 * h));
    segs.push((DVec3::new(0.1, 0.2, 0.3), DVec3::new(0.1, 0.2, 0.3)));
    for (p0, p1) in segs {
        let a = dda(&ev, p0, p1);
        let b = sorted_crossings(&ev, p0, p1);
        assert!(
            (a - b).abs() <= 1e-13 * (1.0 + b),
            "{p0} → {p1}: dda {a} vs reference {b}"
        );
        // reversed segment: same integral
        assert!((dda(&ev, p1, p0) - a).abs() <= 1e-13 * (1.0 + a));
    }
}

#[test]
fn constant_medium_gives_k_times_length_on_dda_and_closed_form() {
    let (min, max) = (DVec3::splat(-1.0), DVec3::splat(1.0));
    let k = 2.75;
    let ev = Grid3::filled([7, 9, 8], min, max, k);
    // a Gaussian of inverse width 1e-9 is constant to rounding over the box
    let flat = [Rbf {
        center: DVec3::ZERO,
        density: k,
        inverse_width: 1e-9,
    }];
    let mut r = Lcg(5);
    for i in 0..200 {
        let p = r.v(min, max);
        let s = if i % 4 == 0 {
            // on-axis and diagonal directions, grazing lengths
            p + DVec3::new(0.0, 0.0, 1e-9)
        } else {
            r.v(min, max)
        };
        let want = k * (s - p).length();
        let a = dda(&ev, p, s);
        let b = exact_rbf(&flat, min, max, p, s);
        assert!(
            (a - want).abs() <= 1e-14 * want.max(1e-300) * 8.0,
            "dda {a} vs {want}"
        );
        assert!(
            (b - want).abs() <= 1e-14 * want.max(1e-300) * 8.0,
            "erf {b} vs {want}"
        );
    }
    // truncated to the box: a segment from outside counts only its inside part
    let p = DVec3::new(-3.0, 0.0, 0.0);
    let s = DVec3::new(0.5, 0.0, 0.0);
    assert!((dda(&ev, p, s) - k * 1.5).abs() < 1e-14);
    assert!((exact_rbf(&flat, min, max, p, s) - k * 1.5).abs() < 1e-14);
}

/// Reference: composite Simpson on the clipped segment with 20 000 panels, evaluating ρ point
/// by point (no erf at all).
#[test]
fn closed_form_rbf_optical_depth_matches_fine_quadrature() {
    let rbfs = mixed_particles(12, 21);
    let (min, max) = (DVec3::splat(-1.0), DVec3::splat(1.0));
    let mut r = Lcg(9);
    for _ in 0..20 {
        let p = r.v(DVec3::splat(-0.9), DVec3::splat(0.9));
        let s = r.v(DVec3::splat(-2.0), DVec3::splat(2.0));
        let Some((a, b)) = brume::smoke::optical_depth::clip_to_box(min, max, p, s) else {
            continue;
        };
        let n = 20000;
        let len = (b - a).length();
        let mut q = 0.0;
        for i in 0..=n {
            let w = if i == 0 || i == n {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            q += w * brume::smoke::model::density(&rbfs, a + (i as f64 / n as f64) * (b - a));
        }
        q *= len / n as f64 / 3.0;
        let e = exact_rbf(&rbfs, min, max, p, s);
        assert!((e - q).abs() <= 1e-9 * (1.0 + q), "{e} vs {q}");
    }
}

#[test]
fn dda_iterator_handles_huge_and_tiny_magnitudes() {
    let g = GridGeom {
        dims: [4, 4, 4],
        min: DVec3::splat(-1e12),
        max: DVec3::splat(1e12),
    };
    let v: Vec<_> = Dda3::segment(g, DVec3::splat(-2e12), DVec3::splat(2e12)).collect();
    assert_eq!(v.len(), 4);
    let g = GridGeom {
        dims: [3, 3, 3],
        min: DVec3::ZERO,
        max: DVec3::splat(3e-200),
    };
    let v: Vec<_> = Dda3::segment(
        g,
        DVec3::new(0.5e-200, 0.5e-200, 0.0),
        DVec3::new(0.5e-200, 0.5e-200, 3e-200),
    )
    .collect();
    assert_eq!(v.len(), 3);
    let total: f64 = v.iter().map(|c| c.2 - c.1).sum();
    assert!((total - 1.0).abs() < 1e-15);
}
