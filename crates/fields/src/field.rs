//! The [`VelocityField`] trait every field implements, and the [`FieldScale`] it reports so
//! that tolerances can be stated relative to the field instead of in absolute units.

use std::sync::Arc;

use glam::{DMat3, DVec3};

use crate::FieldConfigError;

/// A velocity field `u(x, t)` in three dimensions.
///
/// Implementations must be pure: the same `(x, t)` gives the same bits on every call and every
/// thread, which is what makes [`crate::advect`] independent of the thread count. They must not
/// panic on any input; a position outside the field's domain gets whatever extension the field
/// documents, and a NaN input may give a NaN output (advection reports it, see
/// [`crate::AdvectionError`]).
pub trait VelocityField: Send + Sync {
    /// The velocity at position `x` and time `t`.
    fn velocity(&self, x: DVec3, t: f64) -> DVec3;

    /// The velocities at `points`, all at time `t`, written to `out` (as many as both hold):
    /// each the same bits as [`Self::velocity`] gives. A field whose work at one time is
    /// partly shared by all points (a time modulation, say) overrides it to do that once.
    fn velocities(&self, points: &[DVec3], t: f64, out: &mut [DVec3]) {
        for (x, u) in points.iter().zip(out) {
            *u = self.velocity(*x, t);
        }
    }

    /// The analytic velocity gradient at `(x, t)`, if the field knows it.
    ///
    /// Convention: column `j` is `∂u/∂x_j`, so `J * dx` is the first-order change of the
    /// velocity over a displacement `dx` and the trace is the divergence. The default is `None`
    /// (callers then fall back to finite differences).
    fn jacobian(&self, x: DVec3, t: f64) -> Option<DMat3> {
        let _ = (x, t);
        None
    }

    /// The field's characteristic speed and length, the units of relative tolerances.
    fn scale(&self) -> FieldScale;
}

/// Forwards the trait through a pointer type, so `&F`, `Box<F>` and `Arc<F>` are fields too.
macro_rules! forward_velocity_field {
    ($($pointer:ty),*) => {$(
        impl<F: VelocityField + ?Sized> VelocityField for $pointer {
            fn velocity(&self, x: DVec3, t: f64) -> DVec3 {
                (**self).velocity(x, t)
            }
            fn velocities(&self, points: &[DVec3], t: f64, out: &mut [DVec3]) {
                (**self).velocities(points, t, out)
            }
            fn jacobian(&self, x: DVec3, t: f64) -> Option<DMat3> {
                (**self).jacobian(x, t)
            }
            fn scale(&self) -> FieldScale {
                (**self).scale()
            }
        }
    )*};
}

forward_velocity_field!(&F, Box<F>, Arc<F>);

/// A field's characteristic speed `U` and length `L`.
///
/// `U` is the amplitude of the velocity (not necessarily a strict bound); `L` is the length over
/// which the velocity changes by about `U` (a wavelength over 2π, a noise lattice spacing, or
/// the scenario unit 1 for linear fields, whose velocity grows without bound). Derived units:
/// velocity gradients and divergence are measured in `U / L` ([`FieldScale::rate`]), times in
/// `L / U`. A divergence "below 1e-8" in a test means below `1e-8 · U / L`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FieldScale {
    velocity: f64,
    length: f64,
}

impl FieldScale {
    /// A scale with speed `velocity` (finite, `>= 0`) and length `length` (finite, `> 0`).
    ///
    /// # Errors
    /// [`FieldConfigError::InvalidParameter`] naming the offending value otherwise.
    pub fn try_new(velocity: f64, length: f64) -> Result<Self, FieldConfigError> {
        if !(velocity.is_finite() && velocity >= 0.0) {
            return Err(FieldConfigError::invalid(
                "FieldScale",
                "velocity",
                velocity,
                "finite and >= 0",
            ));
        }
        if !(length.is_finite() && length > 0.0) {
            return Err(FieldConfigError::invalid(
                "FieldScale",
                "length",
                length,
                "finite and > 0",
            ));
        }
        Ok(Self { velocity, length })
    }

    /// Internal constructor for values already validated by a field's config.
    pub(crate) fn from_validated(velocity: f64, length: f64) -> Self {
        Self { velocity, length }
    }

    /// The characteristic speed `U`.
    pub fn velocity(&self) -> f64 {
        self.velocity
    }

    /// The characteristic length `L`.
    pub fn length(&self) -> f64 {
        self.length
    }

    /// `U / L`: the unit of velocity gradients and of divergence (an inverse time).
    pub fn rate(&self) -> f64 {
        self.velocity / self.length
    }
}
