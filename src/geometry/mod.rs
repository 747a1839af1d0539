//! Geometry shared by the smoke half: ray–box clipping ([`aabb`]) and triangles (ray–triangle,
//! triangle–box overlap, closest point: [`triangle`]). Each function states its rounding
//! behaviour; unit tests beside each compare against an independent reference. The uniform
//! grid over a triangle set is a grid: [`crate::grid::tri_grid`].

pub mod aabb;
pub mod triangle;

pub use aabb::Aabb;
pub use triangle::{closest_on_triangle, ray_triangle, tri_box_overlap};
