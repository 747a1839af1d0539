//! `approx`'s traits on brume's results (`src/approx_eq.rs`): `assert_relative_eq!` and its
//! bool forms pass on equal data and on perturbations inside the tolerance, and fail on
//! perturbations outside it and on layout mismatches. The references are the perturbations
//! themselves: each is chosen with a known relative size (1e-9, 1e-3) or ulp count.

use approx::{abs_diff_eq, assert_relative_eq, relative_eq, ulps_eq};
use brume::grid::Grid3;
use brume::image::{Channel, Image, Preview};
use brume::io::{Array, Field};
use glam::DVec3;

fn image() -> Image {
    let radiance = (0..6)
        .map(|i| DVec3::new(i as f64 + 0.5, 1.0 / (i + 1) as f64, 2.0))
        .collect();
    let mut img = Image::new(3, 2, radiance, Preview::Clamp);
    img.channels.push(Channel {
        name: "optical_depth",
        data: (0..6).map(|i| 0.25 * i as f64).collect(),
    });
    img
}

fn fails(f: impl FnOnce() + std::panic::UnwindSafe) -> bool {
    std::panic::catch_unwind(f).is_err()
}

#[test]
fn image_equal_close_and_far() {
    let a = image();
    assert_relative_eq!(a, a.clone());
    let mut near = a.clone();
    near.radiance[4].y *= 1.0 + 1e-9;
    near.channels[0].data[5] *= 1.0 - 1e-9;
    assert_relative_eq!(a, near, max_relative = 1e-8);
    assert!(!relative_eq!(a, near, max_relative = 1e-10));
    let mut far = a.clone();
    far.channels[0].data[3] *= 1.0 + 1e-3;
    assert!(fails(|| assert_relative_eq!(
        image(),
        far,
        max_relative = 1e-4
    )));
    // absolute: |Δ| = 1e-3 · 0.75 on the perturbed element
    let mut far = a.clone();
    far.channels[0].data[3] += 7.5e-4;
    assert!(abs_diff_eq!(a, far, epsilon = 8e-4));
    assert!(!abs_diff_eq!(a, far, epsilon = 7e-4));
    // one ulp up on one element
    let mut ulp = a.clone();
    ulp.radiance[0].x = f64::from_bits(ulp.radiance[0].x.to_bits() + 1);
    assert!(ulps_eq!(a, ulp, max_ulps = 1));
    assert!(!ulps_eq!(a, ulp, epsilon = 0.0, max_ulps = 0));
}

#[test]
fn image_layouts_must_match() {
    let a = image();
    let mut renamed = a.clone();
    renamed.channels[0].name = "transmittance";
    assert!(!relative_eq!(a, renamed, max_relative = 1.0));
    let mut fewer = a.clone();
    fewer.channels.clear();
    assert!(!relative_eq!(a, fewer, max_relative = 1.0));
    let mut flipped = a.clone();
    (flipped.width, flipped.height) = (2, 3);
    assert!(!relative_eq!(a, flipped, max_relative = 1.0));
    let mut nan = a.clone();
    nan.radiance[2].z = f64::NAN;
    assert!(!relative_eq!(nan, nan.clone(), max_relative = 1.0));
}

#[test]
fn field_array_and_grid() {
    let f = Field {
        shape: vec![2],
        channels: vec![("R".into(), vec![1.0, 2.0]), ("G".into(), vec![3.0, 4.0])],
    };
    let mut g = f.clone();
    g.channels[1].1[1] = 4.0 * (1.0 + 1e-9);
    assert_relative_eq!(f, g, max_relative = 1e-8);
    assert!(!relative_eq!(f, g, max_relative = 1e-10));
    let mut h = f.clone();
    h.channels.swap(0, 1);
    assert!(!relative_eq!(f, h, max_relative = 10.0));

    let a = Array::new(vec![2, 2], vec![1.0, -2.0, 0.5, 8.0]).unwrap();
    let mut b = a.clone();
    b.data[3] = 8.0 * (1.0 - 1e-3);
    assert_relative_eq!(a, b, max_relative = 2e-3);
    assert!(fails(move || assert_relative_eq!(
        a,
        b,
        max_relative = 5e-4
    )));
    let a = Array::new(vec![2, 2], vec![1.0; 4]).unwrap();
    let b = Array::new(vec![4], vec![1.0; 4]).unwrap();
    assert!(!relative_eq!(a, b));

    let grid = Grid3 {
        dims: [2, 1, 1],
        min: DVec3::ZERO,
        max: DVec3::ONE,
        data: vec![0.5, 1.5],
    };
    let mut moved = grid.clone();
    moved.max.x += 1e-3;
    assert!(!relative_eq!(grid, moved, max_relative = 1e-4));
    assert!(relative_eq!(grid, moved, max_relative = 2e-3));
    let mut other = grid.clone();
    other.dims = [1, 2, 1];
    assert!(!relative_eq!(grid, other, max_relative = 1.0));
}
