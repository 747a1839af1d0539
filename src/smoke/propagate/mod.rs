//! Occlusion propagation (12.3.4, eq. 12.8–12.9, Algorithms 11–12): the optical depth τ(X, S)
//! from a light S to every cell X of the occlusion propagation volume (OPV).
//!
//! Every method gathers, at cell X with centre x, from the six face neighbours N = X − dᵢ, with
//! weights Wᵢ = max(⟨x − S, dᵢ⟩, 0) (eq. 12.9 without its factor (1 − K_t(X)), which cancels in
//! the normalised ratio of 12.8). Directions are taken in the fixed order +x, −x, +y, −y, +z,
//! −z, so every implementation performs the same floating-point operations in the same order.
//!
//! Methods ([`Propagation`]):
//! - **as stated, literal** ([`Propagation::StatedLiteral`]): Algorithm 12 as written. A cell is computed once, when first reached
//!   (some positive-weight neighbour already visited), from *all* positive-weight neighbours;
//!   an unreached neighbour reads 0 but keeps its weight (a neighbour outside the grid is read
//!   through clamp-to-edge, i.e. the unvisited cell itself: 0, weight kept);
//! - **as stated, flag-aware** ([`Propagation::Stated`]): only neighbours visited at an earlier wavefront step contribute
//!   (value and weight);
//!   both: τ(X) = K(X)·h + Σ Wᵢ τ(Nᵢ)/Σ Wᵢ, the light's cell starting at K(L)·h. Algorithm 12
//!   reads the neighbours' *densities* and adds K(X) without a length; brume reads their optical
//!   depths and multiplies by the cell length, the evident intent (notes/errata.md). In a
//!   homogeneous medium this gives (Manhattan distance + 1)·K·h;
//! - **corrected** ([`Propagation::Corrected`], beyond the thesis, same cost): flag-aware gathering, the step length taken
//!   as |x − S| − Σ Wᵢ|nᵢ − S|/Σ Wᵢ, the extinction over the step the trapezoid mean
//!   ½(K(X) + Σ Wᵢ K(Nᵢ)/Σ Wᵢ), and the light's cell starting at K(L)·|c_L − S|: exact (to
//!   rounding) in a homogeneous medium, and equal to the exact DDA along the axes through a
//!   light at its cell's centre in any piecewise-constant medium (each axis step crosses half of
//!   each cell).
//!
//! Cell length h: for cubic cells the common length; for non-cubic cells the mean of the axis
//! lengths weighted by the gather weights (Σ Wᵢ h_{axis(i)}/Σ Wᵢ; the light's cell takes the
//! mean of the three).
//!
//! Every cell is first reached at the step equal to its Manhattan distance from the light's
//! cell (a positive-weight neighbour one step closer always exists), so the ping-pong passes of
//! Algorithm 11 ([`propagate_pingpong`]) and a single pass in wavefront order (cells by
//! Manhattan distance, [`Schedule::Wavefront`]) compute the same values, bit for bit (tests).
//!
//! The recipe: [`Propagator`] names the method, the schedule ([`Schedule`]), the arithmetic
//! ([`crate::real::Arith`]), the storage ([`Storage`]) and empty-region skipping
//! ([`OccupiedCells`]); [`Propagator::run`] propagates one light, [`Propagator::volumes`] and
//! [`Propagator::volumes_each`] many, over the extinction each light sees ([`Lights`]:
//! [`SharedExtinction`] here, a scene's lights in [`crate::smoke::occlusion`]).
//!
//! | file | what |
//! | --- | --- |
//! | method.rs | [`Propagation`], the methods and their CLI names |
//! | recipe.rs | [`Propagator`], [`Schedule`], [`Storage`], [`Propagated`]: the recipe and its runs for one light |
//! | lights.rs | [`Lights`], [`SharedExtinction`]: the multi-light driver |
//! | wavefront.rs | the wavefront pass in any arithmetic (the kernel) |
//! | gather.rs | the gathers of eq. 12.8: `Gather` (f64 reference), `GatherIn<R>` (the pass's) |
//! | occupied_cells.rs | [`OccupiedCells`], the summed-area table behind empty-region skipping |
//! | pingpong.rs, manhattan.rs | the independent references [`propagate_pingpong`], [`propagate_manhattan`] |
//! | cells.rs | cell access: [`extinction_at`], [`light_cell`], [`read_cell`] |

mod cells;
mod gather;
mod lights;
mod manhattan;
mod method;
mod occupied_cells;
mod pingpong;
mod recipe;
mod wavefront;

pub(crate) use cells::extinction_at_into;
pub use cells::{extinction_at, light_cell, read_cell};
pub use lights::{Lights, SharedExtinction};
pub use manhattan::propagate_manhattan;
pub use method::Propagation;
pub use occupied_cells::OccupiedCells;
pub use pingpong::propagate_pingpong;
pub use recipe::{Propagated, Propagator, Schedule, Storage};
