//! `approx`'s [`AbsDiffEq`], [`RelativeEq`] and [`UlpsEq`] on brume's comparable results, so a
//! crate testing a GPU port writes `approx::assert_relative_eq!(gpu, reference, max_relative =
//! 1e-6)` against brume's outputs.
//!
//! Two values are approximately equal when their layouts are identical (shape, image size,
//! channel names in order, grid dims and box) and every element pair is approximately equal
//! as `f64`s under the same epsilon / max_relative / max_ulps (`approx`'s own `f64`
//! comparisons: NaN is never equal, infinities only to themselves). A layout mismatch is never
//! equal. What is compared:
//!
//! | type | layout (exact) | elements |
//! | --- | --- | --- |
//! | [`Image`] | width, height, channel names | radiance R, G, B and every named channel |
//! | [`Field`] | shape, channel names | every channel's values |
//! | [`Array`] | shape | values (the file's dtype is not compared: an f32 file's values are f64s) |
//! | [`Grid3<f64>`] | dims | values; the box corners `min`, `max` under the same tolerance |
//!
//! The preview mode of an [`Image`] is a display choice, not a result, and is not compared.
//! For per-element budgets, NaN/inf accounting and a report, use [`crate::oracle::compare`].

use crate::grid::Grid3;
use crate::image::Image;
use crate::io::{Array, Field};
use approx::{AbsDiffEq, RelativeEq, UlpsEq};

/// Every pair of `a` and `b` satisfies `eq` (lengths equal).
fn all_pairs(a: &[f64], b: &[f64], eq: impl Fn(&f64, &f64) -> bool) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| eq(x, y))
}

/// The elements of an image in a fixed order: radiance R, G, B per pixel, then each channel.
fn image_values(img: &Image) -> impl Iterator<Item = f64> + '_ {
    img.radiance
        .iter()
        .flat_map(|v| v.to_array())
        .chain(img.channels.iter().flat_map(|c| c.data.iter().copied()))
}

fn image_layout_eq(a: &Image, b: &Image) -> bool {
    a.width == b.width
        && a.height == b.height
        && a.radiance.len() == b.radiance.len()
        && a.channels.len() == b.channels.len()
        && a.channels
            .iter()
            .zip(&b.channels)
            .all(|(x, y)| x.name == y.name && x.data.len() == y.data.len())
}

fn field_layout_eq(a: &Field, b: &Field) -> bool {
    a.shape == b.shape
        && a.channels.len() == b.channels.len()
        && a.channels.iter().zip(&b.channels).all(|(x, y)| x.0 == y.0)
}

/// Implements the three traits for a type from a layout check and an element-slice view.
macro_rules! approx_by_elements {
    ($ty:ty, $layout:expr, $pairs:expr) => {
        impl AbsDiffEq for $ty {
            type Epsilon = f64;
            fn default_epsilon() -> f64 {
                f64::default_epsilon()
            }
            fn abs_diff_eq(&self, other: &Self, epsilon: f64) -> bool {
                $layout(self, other)
                    && $pairs(self, other, &|x: &f64, y: &f64| x.abs_diff_eq(y, epsilon))
            }
        }

        impl RelativeEq for $ty {
            fn default_max_relative() -> f64 {
                f64::default_max_relative()
            }
            fn relative_eq(&self, other: &Self, epsilon: f64, max_relative: f64) -> bool {
                $layout(self, other)
                    && $pairs(self, other, &|x: &f64, y: &f64| {
                        x.relative_eq(y, epsilon, max_relative)
                    })
            }
        }

        impl UlpsEq for $ty {
            fn default_max_ulps() -> u32 {
                f64::default_max_ulps()
            }
            fn ulps_eq(&self, other: &Self, epsilon: f64, max_ulps: u32) -> bool {
                $layout(self, other)
                    && $pairs(self, other, &|x: &f64, y: &f64| {
                        x.ulps_eq(y, epsilon, max_ulps)
                    })
            }
        }
    };
}

type Eq<'a> = &'a dyn Fn(&f64, &f64) -> bool;

approx_by_elements!(Image, image_layout_eq, |a: &Image, b: &Image, eq: Eq| {
    image_values(a)
        .zip(image_values(b))
        .all(|(x, y)| eq(&x, &y))
});

approx_by_elements!(Field, field_layout_eq, |a: &Field, b: &Field, eq: Eq| {
    a.channels
        .iter()
        .zip(&b.channels)
        .all(|(x, y)| all_pairs(&x.1, &y.1, eq))
});

approx_by_elements!(
    Array,
    |a: &Array, b: &Array| a.shape == b.shape,
    |a: &Array, b: &Array, eq: Eq| all_pairs(&a.data, &b.data, eq)
);

approx_by_elements!(
    Grid3<f64>,
    |a: &Grid3<f64>, b: &Grid3<f64>| a.dims == b.dims,
    |a: &Grid3<f64>, b: &Grid3<f64>, eq: Eq| {
        all_pairs(&a.min.to_array(), &b.min.to_array(), eq)
            && all_pairs(&a.max.to_array(), &b.max.to_array(), eq)
            && all_pairs(&a.data, &b.data, eq)
    }
);
