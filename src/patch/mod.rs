//! Integral patches (thesis 8.3.2.2): exact arc-length integrals of the 2D basis functions
//! φφ, φψ, ψφ, ψψ along segments, and the thesis' sampled patch tables.
//!
//! - [`exact`]: [`segment_pieces`] (the basis function along a segment as polynomial pieces in
//!   the segment's parameter — the primitive the exact fog integrators build on) and
//!   [`segment_integral`] (the exact integral, optionally restricted to one unit cell).

pub mod exact;

pub use exact::{
    check_segment, integral_of_pieces, pieces_into, segment_integral, segment_integral_bound,
    segment_pieces, Factor, Piece, Product,
};
