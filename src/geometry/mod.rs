//! Geometry shared by the smoke half: ray–box clipping ([`aabb`]), triangles (ray–triangle,
//! triangle–box overlap, closest point: [`triangle`]) and the uniform grid over a triangle set
//! that accelerates first hits and shadow tests ([`tri_grid`]). Each function states its
//! rounding behaviour; unit tests beside each compare against an independent reference.

pub mod aabb;
pub mod tri_grid;
pub mod triangle;

pub use aabb::Aabb;
pub use tri_grid::{TriGrid, Triangles};
pub use triangle::{closest_on_triangle, ray_triangle, tri_box_overlap};
