//! `FrontTracker`: owns the surface and runs the stages of a step in order: advect, sample,
//! remesh (CVT, ball-property repair, dual), compute the volume target from the field's flux,
//! optimise local volumes and meet the target, measure.

use std::fmt;
use std::time::Instant;

use glam::DVec3;
use meniscus_cvt::Density;
use meniscus_fields::{AdvectionError, VelocityField, advect};
use meniscus_mesh::quality::QualityReport;
use meniscus_mesh::{MeshError, Openness, TriMesh};
use meniscus_volume::{VolumeError, optimise_volume, optimise_volume_with_sources};

use crate::flux::{FluxError, StepSurfaces, TimeRule, step_volume_change, triangle_volume_defects};
use crate::remesh::{RemeshError, remesh};
use crate::report::StageVolumes;
use crate::sampling::{SamplingError, adaptive_samples};
use crate::{PhaseTimings, StepReport, TrackerConfig, VolumeTarget};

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
    /// The configuration is out of range.
    InvalidConfig {
        /// The offending field.
        field: &'static str,
        /// What it must satisfy.
        expected: &'static str,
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
    /// The advected surface of step `step` could not be sampled (it is no longer a
    /// manifold: the field folded it).
    Sampling {
        /// The step being taken.
        step: u64,
        /// Why.
        error: SamplingError,
    },
    /// The adaptive sampling of step `step` asked for more seeds than
    /// [`crate::RemeshingConfig::max_seeds`] (the time step is too large for the mesh).
    TooManySeeds {
        /// The step being taken.
        step: u64,
        /// Seeds asked for.
        seeds: usize,
        /// The limit.
        limit: usize,
    },
    /// The flux of the field, for the volume target of step `step`, could not be computed.
    Flux {
        /// The step being taken.
        step: u64,
        /// Why.
        error: FluxError,
    },
    /// Remeshing failed during step `step`.
    Remesh {
        /// The step being taken.
        step: u64,
        /// Why.
        error: RemeshError,
    },
    /// The local volume optimisation failed during step `step`.
    Volume {
        /// The step being taken.
        step: u64,
        /// Why.
        error: VolumeError,
    },
    /// The surface after step `step` broke an invariant (checked per
    /// [`crate::config::InvariantChecks`]).
    BrokenInvariant {
        /// The step taken.
        step: u64,
        /// The violation.
        error: MeshError,
    },
}

impl fmt::Display for TrackerError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TrackerError::InvalidSurface(e) => write!(f, "invalid initial surface: {e}"),
            TrackerError::NonPositiveVolume { volume } => write!(
                f,
                "the initial surface encloses a non-positive volume ({volume:e}); is it inside out?"
            ),
            TrackerError::InvalidConfig { field, expected } => {
                write!(f, "configuration: {field} must be {expected}")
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
            TrackerError::Sampling { step, error } => {
                write!(f, "step {step}: sampling the advected surface: {error}")
            }
            TrackerError::TooManySeeds { step, seeds, limit } => write!(
                f,
                "step {step}: the sampling asks for {seeds} seeds, more than the limit of {limit} \
                 (is the time step too large for the mesh?)"
            ),
            TrackerError::Flux { step, error } => {
                write!(f, "step {step}: flux for the volume target: {error}")
            }
            TrackerError::Remesh { step, error } => write!(f, "step {step}: remeshing: {error}"),
            TrackerError::Volume { step, error } => {
                write!(f, "step {step}: volume optimisation: {error}")
            }
            TrackerError::BrokenInvariant { step, error } => {
                write!(f, "after step {step}: {error}")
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
    reference_edge: f64,
    steps_taken: u64,
}

impl FrontTracker {
    /// A tracker for `surface`, which must be closed, oriented, manifold and enclose a
    /// positive volume (outward-facing triangles). The edge-length band of the remeshing is
    /// fixed here, from `surface`'s mean edge length.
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
        if let Some(remeshing) = &config.remeshing {
            let b = remeshing.edge_bounds;
            if !(b.min_factor >= 0.0 && b.min_factor < b.max_factor && b.max_factor.is_finite()) {
                return Err(TrackerError::InvalidConfig {
                    field: "remeshing.edge_bounds",
                    expected: "0 <= min_factor < max_factor, both finite",
                });
            }
            if let Some(field) = remeshing.sizing.invalid_field() {
                let (field, expected) = match field {
                    "angle_per_edge" => ("remeshing.sizing.angle_per_edge", "finite and > 0"),
                    "min_factor" => ("remeshing.sizing.min_factor", "in (0, 1]"),
                    _ => ("remeshing.sizing.gradation", "finite and > 0"),
                };
                return Err(TrackerError::InvalidConfig { field, expected });
            }
            if remeshing.remesh.cvt.density != Density::Uniform {
                return Err(TrackerError::InvalidConfig {
                    field: "remeshing.remesh.cvt.density",
                    expected: "Uniform (each step's density comes from remeshing.sizing)",
                });
            }
            if matches!(
                remeshing.volume_target,
                VolumeTarget::Flux { .. } | VolumeTarget::LocalFlux { .. }
            ) && remeshing
                .volume
                .as_ref()
                .is_some_and(|v| v.target_volume.is_some())
            {
                return Err(TrackerError::InvalidConfig {
                    field: "remeshing.volume.target_volume",
                    expected: "unset when remeshing.volume_target is Flux (the tracker sets it \
                               at every step)",
                });
            }
        }
        let reference_edge = surface.mean_edge_length();
        Ok(Self {
            surface,
            config,
            initial_volume,
            reference_edge,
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

    /// The initial surface's mean edge length, the unit of the edge-length band.
    pub fn reference_edge(&self) -> f64 {
        self.reference_edge
    }

    /// Number of steps taken so far.
    pub fn steps_taken(&self) -> u64 {
        self.steps_taken
    }

    /// Moves the surface from time `t` to `t + dt` through `field`, then remeshes it (when
    /// configured).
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
        let mut timings = PhaseTimings::default();
        let volume_before = self.surface.signed_volume();

        let started = Instant::now();
        let positions = self.advected_positions(field, t, dt, step)?;
        let advected = TriMesh::new_unchecked(positions, self.surface.triangles().to_vec());
        timings.advect = started.elapsed().as_secs_f64();
        let volume_advected = advected.signed_volume();

        let started = Instant::now();
        let (flux, defects) = match &self.config.remeshing {
            Some(config) if config.volume.is_some() => match config.volume_target {
                VolumeTarget::Advected => (None, None),
                VolumeTarget::Flux { time_rule } | VolumeTarget::LocalFlux { time_rule } => {
                    let mid = match time_rule {
                        TimeRule::Trapezoid => None,
                        TimeRule::Simpson => Some(TriMesh::new_unchecked(
                            self.advected_positions(field, t, 0.5 * dt, step)?,
                            self.surface.triangles().to_vec(),
                        )),
                    };
                    let flux_error = |error| TrackerError::Flux { step, error };
                    let surfaces = StepSurfaces {
                        start: &self.surface,
                        mid: mid.as_ref(),
                        end: &advected,
                        t,
                        dt,
                        rule: time_rule,
                    };
                    let flux = step_volume_change(field, &surfaces).map_err(flux_error)?;
                    let defects = match config.volume_target {
                        VolumeTarget::LocalFlux { .. } => {
                            Some(triangle_volume_defects(field, &surfaces).map_err(flux_error)?)
                        }
                        _ => None,
                    };
                    (Some(flux), defects)
                }
            },
            _ => (None, None),
        };
        timings.flux = started.elapsed().as_secs_f64();
        let flux_target = flux.as_ref().map(|f| volume_before + f.change);

        let mut sampling = None;
        let mut remesh_report = None;
        let mut volume_report = None;
        let mut volume_remeshed = volume_advected;
        let mut quality_remeshed = None;
        let mut target = None;
        let next = match &self.config.remeshing {
            None => advected,
            Some(config) => {
                let started = Instant::now();
                let samples = adaptive_samples(
                    &advected,
                    self.reference_edge,
                    &config.sizing,
                    config.edge_bounds,
                )
                .map_err(|error| TrackerError::Sampling { step, error })?;
                if samples.seeds.len() > config.max_seeds {
                    return Err(TrackerError::TooManySeeds {
                        step,
                        seeds: samples.seeds.len(),
                        limit: config.max_seeds,
                    });
                }
                sampling = Some(samples.report);
                let remesh_config = if samples.sizes.is_uniform() {
                    std::borrow::Cow::Borrowed(&config.remesh)
                } else {
                    let mut c = config.remesh.clone();
                    c.cvt.density = Density::PerVertex(samples.sizes.density());
                    std::borrow::Cow::Owned(c)
                };
                timings.sampling = started.elapsed().as_secs_f64();

                let remeshed = remesh(&advected, &samples.seeds, &remesh_config)
                    .map_err(|error| TrackerError::Remesh { step, error })?;
                timings.prepare = remeshed.report.timings.prepare;
                timings.cvt = remeshed.report.timings.cvt;
                timings.conformation = remeshed.report.timings.conformation;
                timings.dual = remeshed.report.timings.dual;
                let started = Instant::now();
                volume_remeshed = remeshed.mesh.signed_volume();
                quality_remeshed = Some(QualityReport::of(&remeshed.mesh));
                remesh_report = Some(remeshed.report);
                timings.measure += started.elapsed().as_secs_f64();

                match &config.volume {
                    None => remeshed.mesh,
                    Some(volume_config) => {
                        let started = Instant::now();
                        let mut volume_config = volume_config.clone();
                        if flux_target.is_some() {
                            volume_config.target_volume = flux_target;
                        }
                        target = volume_config.target_volume;
                        let (optimised, report) = match &defects {
                            None => optimise_volume(
                                &remeshed.mesh,
                                &advected,
                                &remeshed.seeds,
                                &volume_config,
                            ),
                            Some(defects) => optimise_volume_with_sources(
                                &remeshed.mesh,
                                &advected,
                                &remeshed.seeds,
                                defects,
                                &volume_config,
                            ),
                        }
                        .map_err(|error| TrackerError::Volume { step, error })?;
                        timings.volume = started.elapsed().as_secs_f64();
                        volume_report = Some(report);
                        optimised
                    }
                }
            }
        };

        let started_measure = Instant::now();
        let check = self
            .config
            .remeshing
            .as_ref()
            .is_some_and(|c| c.invariant_checks.enabled());
        if check {
            next.validate(Openness::Closed)
                .map_err(|error| TrackerError::BrokenInvariant { step, error })?;
        }
        let volume = next.signed_volume();
        let quality = QualityReport::of(&next);
        let area = next.area();
        timings.measure += started_measure.elapsed().as_secs_f64();

        let report = StepReport {
            step,
            time: t + dt,
            vertices: next.vertex_count(),
            triangles: next.triangle_count(),
            volume,
            volume_change_pct: 100.0 * (volume - self.initial_volume) / self.initial_volume,
            volumes: StageVolumes {
                before: volume_before,
                advected: volume_advected,
                remeshed: volume_remeshed,
                after: volume,
                target,
                flux,
            },
            area,
            quality,
            quality_remeshed,
            sampling,
            remesh: remesh_report,
            volume_optimisation: volume_report,
            timings,
        };
        self.surface = next;
        self.steps_taken = step;
        Ok(report)
    }

    /// The positions of the current surface's vertices moved from `t` by `dt`.
    fn advected_positions(
        &self,
        field: &dyn VelocityField,
        t: f64,
        dt: f64,
        step: u64,
    ) -> Result<Vec<DVec3>, TrackerError> {
        let mut positions = self.surface.positions().to_vec();
        advect(&mut positions, field, self.config.integrator, t, dt).map_err(|e| match e {
            AdvectionError::NonFinitePosition { index, .. } => TrackerError::NonFiniteVelocity {
                step,
                vertex: index,
            },
            other => TrackerError::Advection {
                step,
                message: other.to_string(),
            },
        })?;
        Ok(positions)
    }
}
