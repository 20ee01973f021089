//! Explicit Runge–Kutta time steps of `dx/dt = u(x, t)` and parallel advection of many points.
//!
//! Every point is advanced independently by the same sequence of floating-point operations, so
//! [`advect`] gives bit-identical results whatever the number of rayon threads.

use std::fmt;

use glam::DVec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::VelocityField;

/// An explicit one-step integrator.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Integrator {
    /// Forward Euler, first order: `x + dt u(x, t)`.
    ForwardEuler,
    /// The explicit midpoint rule, second order:
    /// `x + dt u(x + dt/2 · u(x, t), t + dt/2)`.
    Midpoint,
    /// The three-stage strong-stability-preserving scheme of Shu and Osher (1988), third order.
    SspRk3,
    /// The classical four-stage Runge–Kutta scheme, fourth order.
    Rk4,
}

impl Integrator {
    /// The order of accuracy: the global error falls as `dt^order`.
    pub fn order(self) -> u32 {
        match self {
            Integrator::ForwardEuler => 1,
            Integrator::Midpoint => 2,
            Integrator::SspRk3 => 3,
            Integrator::Rk4 => 4,
        }
    }

    /// Number of field evaluations per step.
    pub fn stages(self) -> u32 {
        self.order()
    }

    /// The position after one step of size `dt` from `x` at time `t`.
    ///
    /// A non-finite velocity at any stage gives a non-finite result (every stage enters the
    /// result with a non-zero weight); [`advect`] turns that into an error.
    #[inline]
    pub fn step<F: VelocityField + ?Sized>(self, field: &F, x: DVec3, t: f64, dt: f64) -> DVec3 {
        match self {
            Integrator::ForwardEuler => x + dt * field.velocity(x, t),
            Integrator::Midpoint => {
                let half = 0.5 * dt;
                let k1 = field.velocity(x, t);
                x + dt * field.velocity(x + half * k1, t + half)
            }
            Integrator::SspRk3 => {
                // Shu–Osher form: convex combinations of forward Euler steps.
                let u1 = x + dt * field.velocity(x, t);
                let u2 = 0.75 * x + 0.25 * (u1 + dt * field.velocity(u1, t + dt));
                (1.0 / 3.0) * x + (2.0 / 3.0) * (u2 + dt * field.velocity(u2, t + 0.5 * dt))
            }
            Integrator::Rk4 => {
                let half = 0.5 * dt;
                let k1 = field.velocity(x, t);
                let k2 = field.velocity(x + half * k1, t + half);
                let k3 = field.velocity(x + half * k2, t + half);
                let k4 = field.velocity(x + dt * k3, t + dt);
                x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            }
        }
    }
}

/// Why an advection step failed.
#[derive(Clone, Debug, PartialEq)]
pub enum AdvectionError {
    /// The time or time step is not finite.
    NonFiniteTime {
        /// Start time of the step.
        t: f64,
        /// Time step.
        dt: f64,
    },
    /// The step produced a non-finite position: the field returned NaN or infinity at some
    /// stage (or the input position was not finite, or the step overflowed).
    NonFinitePosition {
        /// Index of the first such point.
        index: usize,
        /// Its position at the start of the step.
        start: DVec3,
        /// How many points failed in total.
        failures: usize,
    },
    /// [`advect_into`] was given slices of different lengths.
    LengthMismatch {
        /// Length of the source slice.
        source_len: usize,
        /// Length of the destination slice.
        destination_len: usize,
    },
}

impl fmt::Display for AdvectionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NonFiniteTime { t, dt } => {
                write!(f, "time {t} or time step {dt} is not finite")
            }
            Self::NonFinitePosition {
                index,
                start,
                failures,
            } => write!(
                f,
                "point {index} (starting at {start}) got a non-finite position: the velocity \
                 field returned NaN or infinity during the step ({failures} point(s) failed)"
            ),
            Self::LengthMismatch {
                source_len,
                destination_len,
            } => write!(
                f,
                "source has {source_len} points but destination has {destination_len}"
            ),
        }
    }
}

impl std::error::Error for AdvectionError {}

/// Advances every point one step of `dt` from time `t`, in parallel on the current rayon pool
/// (run it inside `ThreadPool::install` to choose the pool).
///
/// On error `points` is left unchanged. The result is bit-identical for any thread count.
///
/// # Errors
/// [`AdvectionError::NonFiniteTime`] if `t` or `dt` is not finite;
/// [`AdvectionError::NonFinitePosition`] naming the lowest-index point whose new position is
/// not finite.
pub fn advect<F: VelocityField + ?Sized>(
    points: &mut [DVec3],
    field: &F,
    integrator: Integrator,
    t: f64,
    dt: f64,
) -> Result<(), AdvectionError> {
    let mut moved = vec![DVec3::ZERO; points.len()];
    advect_into(points, &mut moved, field, integrator, t, dt)?;
    points.copy_from_slice(&moved);
    Ok(())
}

/// Writes into `destination[i]` the position after one step from `source[i]`, without
/// allocating. Same parallelism and determinism as [`advect`].
///
/// # Errors
/// As [`advect`], plus [`AdvectionError::LengthMismatch`]. On a
/// [`AdvectionError::NonFinitePosition`] error `destination` holds every point's result,
/// non-finite ones included.
pub fn advect_into<F: VelocityField + ?Sized>(
    source: &[DVec3],
    destination: &mut [DVec3],
    field: &F,
    integrator: Integrator,
    t: f64,
    dt: f64,
) -> Result<(), AdvectionError> {
    if source.len() != destination.len() {
        return Err(AdvectionError::LengthMismatch {
            source_len: source.len(),
            destination_len: destination.len(),
        });
    }
    if !(t.is_finite() && dt.is_finite()) {
        return Err(AdvectionError::NonFiniteTime { t, dt });
    }
    destination
        .par_iter_mut()
        .zip(source.par_iter())
        .for_each(|(out, &x)| *out = integrator.step(field, x, t, dt));
    // Fixed-order search: the lowest failing index, whatever the scheduling.
    let first = destination.par_iter().position_first(|x| !x.is_finite());
    match first {
        None => Ok(()),
        Some(index) => {
            let failures = destination.par_iter().filter(|x| !x.is_finite()).count();
            Err(AdvectionError::NonFinitePosition {
                index,
                start: source[index],
                failures,
            })
        }
    }
}
