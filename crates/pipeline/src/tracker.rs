//! `FrontTracker`: owns the surface and runs the stages of a step in order.

use std::fmt;
use std::time::Instant;

use meniscus_fields::{AdvectionError, VelocityField, advect};
use meniscus_mesh::quality::QualityReport;
use meniscus_mesh::{MeshError, Openness, TriMesh};

use crate::{PhaseTimings, StepReport, TrackerConfig};

/// Why a tracker could not be built or a step could not be taken.
#[derive(Clone, Debug, PartialEq)]
pub enum TrackerError {
    /// The initial surface is not closed, oriented and manifold.
    InvalidSurface(MeshError),
    /// The initial surface encloses no positive volume (empty or inside-out).
    NonPositiveVolume {
        /// The signed volume found.
        volume: f64,
    },
    /// The time step is not a finite positive number, or the time is not finite.
    InvalidTime {
        /// The time given.
        t: f64,
        /// The step given.
        dt: f64,
    },
    /// Any other advection failure during step `step`.
    Advection {
        /// The step being taken (the first is 1).
        step: u64,
        /// What failed.
        message: String,
    },
    /// The velocity field returned a non-finite value while advecting vertex `vertex`
    /// during step `step`.
    NonFiniteVelocity {
        /// The step being taken (the first is 1).
        step: u64,
        /// The vertex whose advection failed.
        vertex: usize,
    },
}

impl fmt::Display for TrackerError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TrackerError::InvalidSurface(e) => write!(f, "invalid initial surface: {e}"),
            TrackerError::NonPositiveVolume { volume } => {
                write!(
                    f,
                    "the initial surface encloses a non-positive volume ({volume:e}); is it inside out?"
                )
            }
            TrackerError::InvalidTime { t, dt } => {
                write!(
                    f,
                    "invalid time {t} or time step {dt} (need finite t and finite dt > 0)"
                )
            }
            TrackerError::Advection { step, message } => write!(f, "step {step}: {message}"),
            TrackerError::NonFiniteVelocity { step, vertex } => {
                write!(
                    f,
                    "non-finite velocity at vertex {vertex} during step {step}"
                )
            }
        }
    }
}

impl std::error::Error for TrackerError {}

/// Tracks one closed fluid surface through time. No global state: several trackers may run
/// side by side.
#[derive(Clone, Debug)]
pub struct FrontTracker {
    surface: TriMesh,
    config: TrackerConfig,
    initial_volume: f64,
    steps_taken: u64,
}

impl FrontTracker {
    /// A tracker for `surface`, which must be closed, oriented, manifold and enclose a
    /// positive volume (outward-facing triangles).
    pub fn new(surface: TriMesh, config: TrackerConfig) -> Result<Self, TrackerError> {
        surface
            .validate(Openness::Closed)
            .map_err(TrackerError::InvalidSurface)?;
        let initial_volume = surface.signed_volume();
        if initial_volume.is_nan() || initial_volume <= 0.0 {
            return Err(TrackerError::NonPositiveVolume {
                volume: initial_volume,
            });
        }
        Ok(Self {
            surface,
            config,
            initial_volume,
            steps_taken: 0,
        })
    }

    /// The current surface.
    pub fn surface(&self) -> &TriMesh {
        &self.surface
    }

    /// The configuration in force.
    pub fn config(&self) -> &TrackerConfig {
        &self.config
    }

    /// The polyhedral volume of the initial surface, the reference of `volume_change_pct`.
    pub fn initial_volume(&self) -> f64 {
        self.initial_volume
    }

    /// Number of steps taken so far.
    pub fn steps_taken(&self) -> u64 {
        self.steps_taken
    }

    /// Moves the surface from time `t` to `t + dt` through `field`.
    ///
    /// On error the surface is left as it was before the call.
    pub fn step(
        &mut self,
        field: &dyn VelocityField,
        t: f64,
        dt: f64,
    ) -> Result<StepReport, TrackerError> {
        if !t.is_finite() || !dt.is_finite() || dt <= 0.0 {
            return Err(TrackerError::InvalidTime { t, dt });
        }
        let step = self.steps_taken + 1;
        let volume_before = self.surface.signed_volume();

        let started = Instant::now();
        let mut positions = self.surface.positions().to_vec();
        advect(&mut positions, field, self.config.integrator, t, dt).map_err(|e| match e {
            AdvectionError::NonFinitePosition { index, .. } => TrackerError::NonFiniteVelocity {
                step,
                vertex: index,
            },
            // Times were checked above and the slices have equal lengths by construction.
            other => TrackerError::Advection {
                step,
                message: other.to_string(),
            },
        })?;
        self.surface.positions_mut().copy_from_slice(&positions);
        let advect_time = started.elapsed().as_secs_f64();

        let started = Instant::now();
        let volume = self.surface.signed_volume();
        let report = StepReport {
            step,
            time: t + dt,
            vertices: self.surface.vertex_count(),
            triangles: self.surface.triangle_count(),
            volume_before,
            volume,
            volume_change_pct: 100.0 * (volume - self.initial_volume) / self.initial_volume,
            area: self.surface.area(),
            quality: QualityReport::of(&self.surface),
            timings: PhaseTimings {
                advect: advect_time,
                measure: 0.0,
            },
        };
        let measure = started.elapsed().as_secs_f64();
        self.steps_taken = step;
        Ok(StepReport {
            timings: PhaseTimings {
                measure,
                ..report.timings
            },
            ..report
        })
    }
}
