//! The one ray-integration interface every fog integrator implements, and its trace format.

use super::ray::Ray;

/// Integrates the fog density along rays. Each implementation documents its error model.
pub trait RayIntegrator: Sync {
    /// Short name (`exact`, `fixed-step`, ...).
    fn name(&self) -> &str;
    /// Optical depth `∫_0^{t_max} ρ(origin + t·dir) dt` as this integrator computes it.
    fn optical_depth(&self, ray: &Ray) -> f64;
    /// The same integral step by step (what `brume fog trace` prints): each step's interval,
    /// contribution and the running sum, in summation order. The last running sum is
    /// [`RayIntegrator::optical_depth`], bit for bit where the integrator sums in that order
    /// (each implementation says), else to a few ε of `∫|ρ| ds`. No steps if the ray misses.
    fn trace(&self, ray: &Ray) -> Vec<TraceStep>;
}

/// One step of an integrator's work along a ray ([`RayIntegrator::trace`]): a polynomial cell
/// of a layer (exact, exact-layers), a march sample (fixed-step), a level's cell with its
/// basis-function terms (layered), a coefficient's support (sparse) or a larger cell
/// (non-regular).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct TraceStep {
    /// The layer (`spline`, `approx`, `detail_1_psi_phi`, `p_app_1`, an item `layer[i,j]`),
    /// `sample` (fixed-step) or `cell` (a level's cell of the layered traversal).
    pub what: String,
    /// Pyramid level (0 for the spline and for samples).
    pub level: usize,
    /// Cell index `[x, z]`: a layer's piece cell (its piece grid), a sparse item's support origin
    /// in level cells, a non-regular larger cell in its level's cells from the fog's origin, or
    /// `[k, 0]` for march sample k, a layered level's cell in level cells from the fog's origin.
    pub cell: [i64; 2],
    pub t_enter: f64,
    pub t_exit: f64,
    /// Layered: entry and exit points in the cell's unit coordinates.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub entry: Option<[f64; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub exit: Option<[f64; 2]>,
    /// Layered: each overlapping basis function's share of the cell (eq. 8.18).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub terms: Vec<TraceTerm>,
    /// Sparse: the item's coefficient.
    pub coefficient: Option<f64>,
    /// Fixed-step: ρ at the sample (the midpoint of `[t_enter, t_exit]`).
    pub density: Option<f64>,
    /// The step's contribution to the optical depth.
    pub integral: f64,
    /// Optical depth accumulated so far.
    pub running_sum: f64,
}

impl TraceStep {
    /// A step with only the fields every integrator fills: what was crossed, where, over which
    /// ray interval, its contribution and the running sum; the integrator-specific fields
    /// (`entry`, `exit`, `terms`, `coefficient`, `density`) empty, to be set with struct-update
    /// syntax.
    pub fn new(
        what: String,
        level: usize,
        cell: [i64; 2],
        (t_enter, t_exit): (f64, f64),
        integral: f64,
        running_sum: f64,
    ) -> TraceStep {
        TraceStep {
            what,
            level,
            cell,
            t_enter,
            t_exit,
            entry: None,
            exit: None,
            terms: Vec::new(),
            coefficient: None,
            density: None,
            integral,
            running_sum,
        }
    }
}

/// One basis function's share of a traced cell (eq. 8.18's `d_{p−r,q−s}·∫φψ_{p−r,q−s}`).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct TraceTerm {
    /// Layer name (`approx`, `detail_1_psi_phi`, `spline`, ...).
    pub layer: String,
    /// Coefficient indices `[i, j]` (row along z, column along x).
    pub index: [usize; 2],
    pub coefficient: f64,
    /// Patch `(r, s)` of the function's support this cell is.
    pub patch: [usize; 2],
    /// Patch integral in cell units of arc length (exact, via `crate::patch`, or the table's
    /// entry), for a unit coefficient and without ρ^Y.
    pub patch_integral: f64,
}
