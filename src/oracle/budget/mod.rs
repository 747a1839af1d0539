//! Error budgets: the error a faithful GPU implementation should expect, measured by running an
//! as-stated kernel in emulated GPU arithmetic ([`crate::real::Gpu32`], f16 storage, hardware
//! filtering) against the same kernel in f64.
//!
//! The per-element tolerance map is
//! `map_i = safety × max(max over runs |emulated_i − f64_i|, rel_floor·|f64_i|)`, so `brume diff
//! --budget MAP` accepts a GPU output that errs no more than the worst emulated configuration
//! (times the safety factor) at every element. `rel_floor` is the largest relative L2 error
//! (‖emulated − f64‖₂/‖f64‖₂) among the runs: the per-element maximum alone is luck where
//! every run happens to round exactly (measured: an f32 configuration the smoke budget does not
//! run, no FMA with fast division, exceeded it at 2 of 32 768 OPV cells of fig. 12.4, by 1.2×
//! and 1.3×, both where the f16 runs rounded to the exact value); the floor gives every element
//! the typical relative error of the worst configuration.
//!
//! | file | holds |
//! | --- | --- |
//! | `map.rs` | [`measure`]: runs → [`Budget`] (the map, the floor, each run's metrics) |
//! | `fog.rs` | the fog runs ([`thesis_fog_runs`], [`THESIS_FOG_RUNS`]; a port's: [`FogPort`], [`fog_port_runs`]) |
//! | `smoke.rs` | the smoke runs: the OPV ([`opv_runs`]) and the stated render ([`render_runs`]) |

mod fog;
mod map;
mod smoke;

pub use fog::{
    apply_floor, fog_port_budget, fog_port_run_in, fog_port_runs, fog_walk_end_floor, thesis_fog,
    thesis_fog_run_as, thesis_fog_run_in, thesis_fog_runs, FogArith, FogPort, FogStorage,
    FOG_DEVICE_RUNS, FOG_RAYS_QUANTITY, THESIS_FOG_ARITHMETIC, THESIS_FOG_QUANTITY,
    THESIS_FOG_RUNS,
};
pub use map::{check_safety, measure, Budget, EmulatedRun};
pub(crate) use smoke::flat_rgb;
pub use smoke::{
    occlusion_volume_as, occlusion_volume_device, occlusion_volume_run, opv_run_list, opv_runs,
    opv_runs_for, render_emulations, render_reference, render_run_list, render_runs,
    render_runs_for, stored_optical_depths, OpvRun, RenderRun, SmokeDevice, OPV_ARITHMETIC,
    OPV_ARITHMETIC_RUNS, OPV_DEVICE_RUNS, OPV_EXP_BIAS_RUNS, OPV_POINTS_QUANTITY, OPV_QUANTITY,
    OPV_STORAGE_RUNS, RAY_ANGLE_BOUND, RAY_STRETCH_BOUND, RENDER_ARITHMETIC, RENDER_QUANTITY,
};
