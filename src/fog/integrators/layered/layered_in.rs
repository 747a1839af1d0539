//! A [`Layered`] traversal viewed in another arithmetic ([`LayeredIn`]) as a
//! [`RayIntegrator`].

use super::Layered;
use crate::fog::ray::Ray;
use crate::fog::ray_integrator::{RayIntegrator, TraceStep};
use crate::real::Real;

/// A [`Layered`] traversal run in arithmetic `R` ([`Layered::walk_in`]) as a
/// [`RayIntegrator`], e.g. for [`crate::fog::render::optical_depths`] over many rays.
pub struct LayeredIn<'l, 'a, R> {
    layered: &'l Layered<'a>,
    /// [`Layered::walk_device_in`] instead of [`Layered::walk_in`].
    device: bool,
    arithmetic: std::marker::PhantomData<fn() -> R>,
}

impl<'a> Layered<'a> {
    /// This traversal in arithmetic `R` ([`Layered::walk_in`]: the cells chosen in f64).
    pub fn in_arithmetic<R: Real>(&self) -> LayeredIn<'_, 'a, R> {
        LayeredIn {
            layered: self,
            device: false,
            arithmetic: std::marker::PhantomData,
        }
    }

    /// This traversal as a device computes it in arithmetic `R` ([`Layered::walk_device_in`]:
    /// the cells, the fog interval and the table snapping in `R` too).
    pub fn in_device_arithmetic<R: Real>(&self) -> LayeredIn<'_, 'a, R> {
        LayeredIn {
            layered: self,
            device: true,
            arithmetic: std::marker::PhantomData,
        }
    }
}

impl<R: Real> RayIntegrator for LayeredIn<'_, '_, R> {
    fn name(&self) -> &str {
        self.layered.name
    }
    fn optical_depth(&self, ray: &Ray) -> f64 {
        if self.device {
            self.layered.optical_depth_device_in::<R>(ray)
        } else {
            self.layered.optical_depth_in::<R>(ray)
        }
    }
    /// The cells of [`Layered::walk_in`] (or [`Layered::walk_device_in`]) in `R` (interval,
    /// integral, running sum; no terms).
    fn trace(&self, ray: &Ray) -> Vec<TraceStep> {
        let mut out = Vec::new();
        let mut running = 0.0;
        let step = |level, cell, ta, tb, val: f64| {
            running += val;
            out.push(TraceStep::new(
                "cell".into(),
                level,
                cell,
                (ta, tb),
                val,
                running,
            ));
        };
        if self.device {
            self.layered.walk_device_in::<R>(ray, step);
        } else {
            self.layered.walk_in::<R>(ray, step);
        }
        out
    }
}
