//! `FrontTracker`: owns the surface and runs the stages of a step in order: advect, sample,
//! remesh (CVT, ball-property repair, dual), compute the volume target from the field's flux,
//! optimise local volumes and meet the target, measure.

use std::borrow::Cow;
use std::fmt;
use std::time::Instant;

use glam::DVec3;
use meniscus_cvt::{Density, Dimension};
use meniscus_fields::{AdvectionError, VelocityField, advect};
use meniscus_mesh::collapse::CollapseReport;
use meniscus_mesh::filter::FilterError;
use meniscus_mesh::flip::FlipReport;
use meniscus_mesh::quality::{QualityReport, smallest_angle_deg};
use meniscus_mesh::refine::split_long_edges;
use meniscus_mesh::smooth::SmoothReport;
use meniscus_mesh::{MeshError, Openness, TriMesh};
use meniscus_rvd::{Diagram, VoronoiSeeds};
use meniscus_topology::{IntersectionReport, self_intersections, triangle_clearances};
use meniscus_volume::{VolumeConfig, VolumeError, VolumeProblem, VolumeReport};
use serde::{Deserialize, Serialize};

use crate::collision::hold_collisions;
use crate::config::{
    Acceptance, BelowGuardAngle, LastResort, RemeshRetry, RemeshingConfig, SelfIntersectionCheck,
};
use crate::flux::{
    FluxError, StepSurfaces, TimeRule, step_volume_change, step_volume_change_and_defects,
};
use crate::kept::{KeptRefinement, Refined, refine_kept};
use crate::remesh::{RemeshConfig, RemeshError, RemeshReport, remesh};
use crate::report::{AttemptFailure, StageVolumes};
use crate::sampling::{EdgeMetric, SamplingError, Sizing, adaptive_samples};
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
    /// A checkpoint handed to [`FrontTracker::resume`] is out of range.
    InvalidCheckpoint {
        /// The offending field.
        field: &'static str,
        /// What it must satisfy.
        expected: &'static str,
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
    /// The advected surface of step `step` still crossed itself with every vertex of its
    /// crossing components held at the step's start ([`crate::CollisionHold`]: the start
    /// surface crossed itself).
    CollisionHold {
        /// The step being taken.
        step: u64,
        /// Crossing triangle pairs left.
        pairs: usize,
        /// Degenerate triangles left.
        degenerate: usize,
    },
    /// The advected surface kept by [`crate::LastResort::KeepAdvected`] could not be
    /// refined by `filter` during step `step`.
    Refine {
        /// The step being taken.
        step: u64,
        /// The filter that failed.
        filter: KeptFilter,
        /// Why.
        error: FilterError,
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
    /// Every remeshing attempt of step `step` was refused by
    /// [`crate::config::Acceptance`]; this is why the last one was (the step's report would
    /// have listed the others).
    Refused {
        /// The step being taken.
        step: u64,
        /// Why the last attempt was refused.
        failure: AttemptFailure,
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
            TrackerError::InvalidCheckpoint { field, expected } => {
                write!(f, "invalid checkpoint: {field} must be {expected}")
            }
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
            TrackerError::CollisionHold {
                step,
                pairs,
                degenerate,
            } => write!(
                f,
                "step {step}: the advected surface still crosses itself after the collision \
                 hold ({pairs} crossing triangle pairs, {degenerate} degenerate triangles)"
            ),
            TrackerError::Refine {
                step,
                filter,
                error,
            } => write!(
                f,
                "step {step}: {filter} the kept advected surface: {error}"
            ),
            TrackerError::Refused { step, failure } => write!(
                f,
                "step {step}: every remeshing attempt refused; the last for {failure}"
            ),
            TrackerError::BrokenInvariant { step, error } => {
                write!(f, "after step {step}: {error}")
            }
        }
    }
}

/// The filters that refine a kept advected surface ([`TrackerError::Refine`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum KeptFilter {
    /// [`meniscus_mesh::refine::split_long_edges`].
    Split,
    /// [`meniscus_mesh::collapse::collapse_short_edges`].
    Collapse,
    /// [`meniscus_mesh::flip::flip_edges`].
    Flip,
    /// [`meniscus_mesh::smooth::smooth_tangentially`].
    Smooth,
}

impl fmt::Display for KeptFilter {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            KeptFilter::Split => "splitting the long edges of",
            KeptFilter::Collapse => "collapsing the short edges of",
            KeptFilter::Flip => "flipping the edges of",
            KeptFilter::Smooth => "smoothing",
        })
    }
}

impl std::error::Error for TrackerError {}

/// What a tracker carries from one step to the next besides its surface and configuration:
/// with those, enough to resume a run where it stopped ([`FrontTracker::checkpoint`],
/// [`FrontTracker::resume`]; serde, so a solver can store it beside its own restart files).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Checkpoint {
    /// The polyhedral volume of the run's initial surface: the reference of
    /// `volume_change_pct`.
    pub initial_volume: f64,
    /// The initial surface's mean edge length: the unit of the edge-length band.
    pub reference_edge: f64,
    /// Steps taken so far (the next step is numbered one more, and its retries draw their
    /// jitter from that number).
    pub steps_taken: u64,
    /// How many of the last steps in a row kept the advected surface
    /// ([`crate::LastResort::KeepAdvected`]; 0 when the last step remeshed), for
    /// [`crate::RemeshRetry::max_retries_after_kept`] and
    /// [`crate::RemeshRetry::attempt_backoff_after_kept`]. Absent in a file: 0.
    #[serde(default)]
    pub kept_in_a_row: u64,
}

/// Tracks one closed fluid surface through time. No global state: several trackers may run
/// side by side.
#[derive(Clone, Debug)]
pub struct FrontTracker {
    surface: TriMesh,
    config: TrackerConfig,
    initial_volume: f64,
    reference_edge: f64,
    steps_taken: u64,
    kept_in_a_row: u64,
}

impl FrontTracker {
    /// A tracker for `surface`, which must be closed, oriented, manifold and enclose a
    /// positive volume (outward-facing triangles). The edge-length band of the remeshing is
    /// fixed here, from `surface`'s mean edge length.
    pub fn new(surface: TriMesh, config: TrackerConfig) -> Result<Self, TrackerError> {
        let initial_volume = check_surface(&surface)?;
        check_config(&config)?;
        let reference_edge = surface.mean_edge_length();
        Ok(Self {
            surface,
            config,
            initial_volume,
            reference_edge,
            steps_taken: 0,
            kept_in_a_row: 0,
        })
    }

    /// Resumes a run from its current `surface` and the `checkpoint` its tracker gave
    /// ([`Self::checkpoint`]): the steps that follow are those the original tracker would
    /// have taken, bit for bit, given the same surface bits and configuration. The surface
    /// must satisfy what [`Self::new`] asks; the checkpoint's volume and edge length must be
    /// finite and positive ([`TrackerError::InvalidCheckpoint`]).
    pub fn resume(
        surface: TriMesh,
        config: TrackerConfig,
        checkpoint: Checkpoint,
    ) -> Result<Self, TrackerError> {
        check_surface(&surface)?;
        check_config(&config)?;
        let positive = |x: f64| x.is_finite() && x > 0.0;
        if !positive(checkpoint.initial_volume) {
            return Err(TrackerError::InvalidCheckpoint {
                field: "initial_volume",
                expected: "finite and > 0",
            });
        }
        if !positive(checkpoint.reference_edge) {
            return Err(TrackerError::InvalidCheckpoint {
                field: "reference_edge",
                expected: "finite and > 0",
            });
        }
        Ok(Self {
            surface,
            config,
            initial_volume: checkpoint.initial_volume,
            reference_edge: checkpoint.reference_edge,
            steps_taken: checkpoint.steps_taken,
            kept_in_a_row: checkpoint.kept_in_a_row,
        })
    }

    /// What, with the surface and the configuration, resumes this run
    /// ([`Self::resume`]).
    pub fn checkpoint(&self) -> Checkpoint {
        Checkpoint {
            initial_volume: self.initial_volume,
            reference_edge: self.reference_edge,
            steps_taken: self.steps_taken,
            kept_in_a_row: self.kept_in_a_row,
        }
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
        let (advected, collision_hold) = match &self.config.collision_hold {
            None => (
                TriMesh::new_unchecked(positions, self.surface.triangles().to_vec()),
                None,
            ),
            Some(hold) => {
                let (mesh, report) =
                    hold_collisions(&self.surface, positions, hold).map_err(|found| {
                        TrackerError::CollisionHold {
                            step,
                            pairs: found.pairs.len(),
                            degenerate: found.degenerate.len(),
                        }
                    })?;
                (mesh, Some(report))
            }
        };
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
                    match config.volume_target {
                        VolumeTarget::LocalFlux { .. } => {
                            let (flux, defects) = step_volume_change_and_defects(field, &surfaces)
                                .map_err(flux_error)?;
                            (Some(flux), Some(defects))
                        }
                        _ => (
                            Some(step_volume_change(field, &surfaces).map_err(flux_error)?),
                            None,
                        ),
                    }
                }
            },
            _ => (None, None),
        };
        timings.flux = started.elapsed().as_secs_f64();
        let flux_target = flux.as_ref().map(|f| volume_before + f.change);

        let mut sampling = None;
        let mut retries = Vec::new();
        let mut dimension = None;
        let mut kept_advected = false;
        let mut kept_collapses = None;
        let mut kept_flips = None;
        let mut kept_smoothing = None;
        let (next, kept) = match &self.config.remeshing {
            None => (advected, None),
            Some(config) => 'remeshed: {
                let started = Instant::now();
                // After a step that kept the advected surface, fewer attempts when asked.
                let retry = match config.retry.max_retries_after_kept {
                    Some(after) if self.kept_in_a_row > 0 => RemeshRetry {
                        max_retries: config.retry.max_retries.min(after),
                        ..config.retry
                    },
                    _ => config.retry,
                };
                let unsampled = AttemptInputs {
                    advected: &advected,
                    remesh: &config.remesh,
                    volume: config.volume.as_ref(),
                    defects: defects.as_deref(),
                    flux_target,
                    accept: &retry.accept,
                    offset_clearance: None,
                    step,
                };
                if !attempt_due(&retry, self.kept_in_a_row) {
                    let kept = keep_advected(&unsampled, config, &retry, self.reference_edge)?;
                    (kept_collapses, kept_flips, kept_smoothing) = kept.refinement;
                    keep_timings(&mut timings, &kept.done);
                    timings.keep = kept.seconds;
                    kept_advected = true;
                    break 'remeshed (kept.mesh, Some(kept.done));
                }
                // An anisotropic remeshing's seeds are spaced in its lifted space.
                let metric = match config.remesh.cvt.dimension {
                    Dimension::Isotropic => EdgeMetric::Euclidean,
                    Dimension::Anisotropic {
                        factor,
                        max_scaled_curvature,
                    } => EdgeMetric::Lifted {
                        scale: advected
                            .bounding_box()
                            .map_or(0.0, |(lo, hi)| factor * (hi - lo).length()),
                        max_scaled_curvature,
                    },
                };
                let sample = |sizing: &Sizing, metric| {
                    let samples = adaptive_samples(
                        &advected,
                        self.reference_edge,
                        sizing,
                        config.edge_bounds,
                        metric,
                    )
                    .map_err(|error| TrackerError::Sampling { step, error })?;
                    if samples.seeds.len() > config.max_seeds {
                        return Err(TrackerError::TooManySeeds {
                            step,
                            seeds: samples.seeds.len(),
                            limit: config.max_seeds,
                        });
                    }
                    Ok(samples)
                };
                let samples = sample(&config.sizing, metric)?;
                sampling = Some(samples.report);
                let remesh_config = if samples.sizes.is_uniform() {
                    Cow::Borrowed(&config.remesh)
                } else {
                    let mut c = config.remesh.clone();
                    c.cvt.density = Density::PerVertex(samples.sizes.density());
                    Cow::Owned(c)
                };
                timings.sampling = started.elapsed().as_secs_f64();

                let inputs = AttemptInputs {
                    remesh: &remesh_config,
                    ..unsampled
                };
                let guard_angle = match retry.accept.below_guard_angle {
                    BelowGuardAngle::Keep => None,
                    BelowGuardAngle::RetryKeepingBest => {
                        config.remesh.quality_guard.map(|g| g.min_angle_deg)
                    }
                };
                // The attempt with the largest smallest angle of those below `guard_angle`.
                let mut best_short: Option<ShortAttempt> = None;
                let mut attempt = 0;
                let (mesh, done) = loop {
                    let started = Instant::now();
                    let mut attempt_config = retry_config(&remesh_config, &retry, attempt);
                    let seeds = if attempt == 0 {
                        Cow::Borrowed(&samples.seeds)
                    } else if let Some(sizing) = isotropic_fallback(&config.remesh, &retry, attempt)
                    {
                        let fresh = sample(sizing, EdgeMetric::Euclidean)?;
                        attempt_config.to_mut().cvt.density = if fresh.sizes.is_uniform() {
                            Density::Uniform
                        } else {
                            Density::PerVertex(fresh.sizes.density())
                        };
                        Cow::Owned(fresh.seeds)
                    } else {
                        Cow::Owned(
                            samples
                                .jittered(&advected, retry.jitter, retry_stream(step, attempt))
                                .map_err(|error| TrackerError::Sampling { step, error })?,
                        )
                    };
                    let inputs = AttemptInputs {
                        remesh: &attempt_config,
                        ..inputs
                    };
                    let error = match run_attempt(&inputs, &seeds)? {
                        Ok((mesh, mut done)) => {
                            // Counted with the acceptance check, which it extends.
                            let checked = Instant::now();
                            let short = guard_angle.and_then(|bound| {
                                let angle = smallest_angle_deg(&mesh);
                                falls_short(angle, bound).then_some(angle)
                            });
                            done.acceptance_seconds += checked.elapsed().as_secs_f64();
                            let Some(angle) = short else {
                                keep_timings(&mut timings, &done);
                                dimension = Some(attempt_config.cvt.dimension);
                                break (mesh, done);
                            };
                            let failure = AttemptFailure::BelowGuardAngle {
                                min_angle_deg: angle,
                            };
                            retries.push(failure.clone());
                            if best_short.as_ref().is_none_or(|b| angle > b.angle) {
                                best_short = Some(ShortAttempt {
                                    angle,
                                    mesh,
                                    done,
                                    dimension: attempt_config.cvt.dimension,
                                    report_index: retries.len() - 1,
                                    seconds: started.elapsed().as_secs_f64(),
                                });
                            }
                            TrackerError::Refused { step, failure }
                        }
                        Err((failure, error)) => {
                            retries.push(failure);
                            error
                        }
                    };
                    timings.retried += started.elapsed().as_secs_f64();
                    if attempt >= retry.max_retries {
                        let Some(best) = best_short else {
                            if retry.last_resort == LastResort::FailStep {
                                return Err(error);
                            }
                            let kept = keep_advected(&inputs, config, &retry, self.reference_edge)?;
                            (kept_collapses, kept_flips, kept_smoothing) = kept.refinement;
                            keep_timings(&mut timings, &kept.done);
                            timings.keep = kept.seconds;
                            kept_advected = true;
                            break (kept.mesh, kept.done);
                        };
                        retries.remove(best.report_index);
                        timings.retried -= best.seconds;
                        keep_timings(&mut timings, &best.done);
                        dimension = Some(best.dimension);
                        break (best.mesh, best.done);
                    }
                    attempt += 1;
                };
                (mesh, Some(done))
            }
        };
        let (volume_remeshed, quality_remeshed, remesh_report, volume_report, target) = match kept {
            None => (volume_advected, None, None, None, None),
            Some(done) => (
                done.volume_remeshed,
                done.quality_remeshed,
                done.remesh,
                done.volume_report,
                done.target,
            ),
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
            retries,
            dimension,
            kept_advected,
            kept_collapses,
            kept_flips,
            kept_smoothing,
            collision_hold,
            timings,
        };
        self.surface = next;
        self.steps_taken = step;
        self.kept_in_a_row = if kept_advected {
            self.kept_in_a_row + 1
        } else {
            0
        };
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

/// The stream of the sampling draw of retry `attempt` (1, 2, ...) of step `step`: the two
/// mixed so that no two (step, attempt) pairs of a run share a stream.
fn retry_stream(step: u64, attempt: usize) -> u64 {
    step.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (attempt as u64)
}

/// The sizing of attempt `attempt` when it is the isotropic fallback of an anisotropic
/// remeshing ([`RemeshRetry::isotropic_fallback`]).
fn isotropic_fallback<'a>(
    base: &RemeshConfig,
    retry: &'a RemeshRetry,
    attempt: usize,
) -> Option<&'a Sizing> {
    let anisotropic = matches!(base.cvt.dimension, Dimension::Anisotropic { .. });
    if anisotropic && attempt > 0 && attempt == retry.max_retries {
        retry.isotropic_fallback.as_ref()
    } else {
        None
    }
}

/// The remeshing configuration of attempt `attempt` (0 the first): `base` itself, or for a
/// retry of an anisotropic remeshing its factor scaled per [`RemeshRetry`], isotropic for
/// its fallback (whose density the caller sets from the fallback's sampling).
fn retry_config<'a>(
    base: &'a RemeshConfig,
    retry: &RemeshRetry,
    attempt: usize,
) -> Cow<'a, RemeshConfig> {
    let Dimension::Anisotropic {
        factor,
        max_scaled_curvature,
    } = base.cvt.dimension
    else {
        return Cow::Borrowed(base);
    };
    if attempt == 0 {
        return Cow::Borrowed(base);
    }
    let mut config = base.clone();
    config.cvt.dimension = if isotropic_fallback(base, retry, attempt).is_some() {
        Dimension::Isotropic
    } else {
        let exponent = i32::try_from(attempt).unwrap_or(i32::MAX);
        Dimension::Anisotropic {
            factor: factor * retry.anisotropy_per_retry.powi(exponent),
            max_scaled_curvature,
        }
    };
    Cow::Owned(config)
}

/// What every remeshing attempt of one step shares.
#[derive(Clone, Copy)]
struct AttemptInputs<'a> {
    advected: &'a TriMesh,
    remesh: &'a RemeshConfig,
    volume: Option<&'a VolumeConfig>,
    defects: Option<&'a [f64]>,
    flux_target: Option<f64>,
    accept: &'a Acceptance,
    /// The fraction of its clearance a vertex may move in the volume stage
    /// ([`RemeshRetry::kept_offset_clearance`]; `None` for no such bound).
    offset_clearance: Option<f64>,
    step: u64,
}

/// What a kept attempt leaves for the step's report (the mesh apart).
struct KeptAttempt {
    /// `None` for the advected surface kept as the last resort.
    remesh: Option<RemeshReport>,
    volume_remeshed: f64,
    /// `None` for the advected surface kept as the last resort.
    quality_remeshed: Option<QualityReport>,
    volume_report: Option<VolumeReport>,
    target: Option<f64>,
    volume_seconds: f64,
    measure_seconds: f64,
    acceptance_seconds: f64,
}

/// An attempt whose final surface fell short of the quality guard's angle, kept in case no
/// later one reaches it.
struct ShortAttempt {
    angle: f64,
    mesh: TriMesh,
    done: KeptAttempt,
    dimension: Dimension,
    /// Its failure's index in the step's list of retries.
    report_index: usize,
    /// Its wall time (counted as retried until it is kept).
    seconds: f64,
}

/// The advected surface a step keeps as its last resort ([`LastResort::KeepAdvected`]), with
/// what its refinement did (all `None` when the split-only surface was kept).
struct KeptSurface {
    mesh: TriMesh,
    /// Wall time before the kept candidate's own volume stage and checks: the split, the
    /// refinement and the refused candidates.
    seconds: f64,
    done: KeptAttempt,
    refinement: (
        Option<CollapseReport>,
        Option<FlipReport>,
        Option<SmoothReport>,
    ),
}

/// The advected surface of `inputs` kept: its edges beyond the band halved (the flow
/// stretched them; the next step advects the midpoints), refined as `retry` asks, its
/// vertices its own seeds, through the volume stage and the acceptance checks.
fn keep_advected(
    inputs: &AttemptInputs<'_>,
    config: &RemeshingConfig,
    retry: &RemeshRetry,
    reference_edge: f64,
) -> Result<KeptSurface, TrackerError> {
    let step = inputs.step;
    let started = Instant::now();
    let inputs = &AttemptInputs {
        offset_clearance: retry.kept_offset_clearance,
        ..*inputs
    };
    let max_length = config.edge_bounds.max_factor * reference_edge;
    let (split, _) =
        split_long_edges(inputs.advected, max_length).map_err(|error| TrackerError::Refine {
            step,
            filter: KeptFilter::Split,
            error,
        })?;
    // The split surface coarsened where the flow crowded its vertices, flipped where it
    // sheared its triangles and smoothed, when asked, without crossings of its own.
    let refined = refine_kept(
        &split,
        &KeptRefinement {
            min_length: config.edge_bounds.min_factor * reference_edge,
            max_length,
            collapses: retry.kept_collapses.as_ref(),
            flips: retry.kept_flips.as_ref(),
            smoothing: retry.kept_smoothing.as_ref(),
            crossings: retry.accept.self_intersections,
            step,
        },
    )?;
    // In order: refined (when asked), with the volume stage; split only, with it (a
    // collapse or a flip can cut through a thin sheet); split only, without it, when its
    // offsets crossed a sheet even with the crossing vertices held (the surface as the flow
    // left it).
    let mut candidates = Vec::with_capacity(2);
    if let Some(Refined {
        mesh,
        collapses,
        flips,
        smoothing,
    }) = refined
    {
        candidates.push((mesh, (collapses, flips, smoothing)));
    }
    if inputs.volume.is_some() {
        candidates.push((split.clone(), (None, None, None)));
    }
    for (mesh, refinement) in candidates {
        // A collapsed surface has fewer vertices: they are its seeds.
        let seeds = mesh.positions().to_vec();
        let finishing = Instant::now();
        if let Ok((mesh, done)) = finish_attempt(inputs, None, mesh, &seeds, None)? {
            return Ok(KeptSurface {
                mesh,
                seconds: (finishing - started).as_secs_f64(),
                done,
                refinement,
            });
        }
    }
    let finishing = Instant::now();
    let bare = AttemptInputs {
        volume: None,
        ..*inputs
    };
    let seeds = split.positions().to_vec();
    let (mesh, done) =
        finish_attempt(&bare, None, split, &seeds, None)?.map_err(|(_, error)| error)?;
    Ok(KeptSurface {
        mesh,
        seconds: (finishing - started).as_secs_f64(),
        done,
        refinement: (None, None, None),
    })
}

/// Whether a step after `kept_in_a_row` steps in a row that kept the advected surface tries
/// to remesh under `retry` (see [`RemeshRetry::attempt_backoff_after_kept`]).
fn attempt_due(retry: &RemeshRetry, kept_in_a_row: u64) -> bool {
    match retry.attempt_backoff_after_kept {
        Some(longest) if retry.last_resort == LastResort::KeepAdvected && kept_in_a_row > 0 => {
            (kept_in_a_row.is_power_of_two() && kept_in_a_row < longest)
                || kept_in_a_row.is_multiple_of(longest)
        }
        _ => true,
    }
}

/// The phase times of the kept attempt `done`, into the step's `timings`.
fn keep_timings(timings: &mut PhaseTimings, done: &KeptAttempt) {
    if let Some(remesh) = &done.remesh {
        timings.prepare = remesh.timings.prepare;
        timings.cvt = remesh.timings.cvt;
        timings.conformation = remesh.timings.conformation;
        timings.dual = remesh.timings.dual;
    }
    timings.volume = done.volume_seconds;
    timings.measure += done.measure_seconds;
    timings.acceptance = done.acceptance_seconds;
}

/// An attempt that failed in a way another draw of the seeds may avoid: why (for the
/// report), and the step's error should it be the last attempt.
type Retryable = (AttemptFailure, TrackerError);

/// One remeshing attempt from `seeds`: remesh, volume stage, acceptance checks. The outer
/// error fails the step at once; the inner one allows a retry.
fn run_attempt(
    inputs: &AttemptInputs<'_>,
    seeds: &[DVec3],
) -> Result<Result<(TriMesh, KeptAttempt), Retryable>, TrackerError> {
    let step = inputs.step;
    let remeshed = match remesh(inputs.advected, seeds, inputs.remesh) {
        Ok(r) => r,
        Err(RemeshError::Dual {
            error,
            conformation,
        }) => {
            let failure = AttemptFailure::NonManifoldDual {
                remaining_violations: conformation.remaining.total(),
                repair_rounds: conformation.rounds.len(),
            };
            let error = RemeshError::Dual {
                error,
                conformation,
            };
            return Ok(Err((failure, TrackerError::Remesh { step, error })));
        }
        Err(error) => return Err(TrackerError::Remesh { step, error }),
    };
    finish_attempt(
        inputs,
        Some(remeshed.report),
        remeshed.mesh,
        &remeshed.seeds,
        remeshed
            .prepared_seeds
            .as_deref()
            .map(|p| (p, remeshed.seeds_diagram.as_deref())),
    )
}

/// The rest of an attempt once `mesh` is built from `seeds` (by the remeshing that
/// `remesh` reports, or `None` for the advected surface itself): volume stage, acceptance
/// checks. Errors as [`run_attempt`]'s.
fn finish_attempt(
    inputs: &AttemptInputs<'_>,
    remesh: Option<RemeshReport>,
    mesh: TriMesh,
    seeds: &[DVec3],
    prepared: Option<(&VoronoiSeeds<3>, Option<&Diagram<'static, 3>>)>,
) -> Result<Result<(TriMesh, KeptAttempt), Retryable>, TrackerError> {
    let step = inputs.step;
    let started = Instant::now();
    let volume_remeshed = mesh.signed_volume();
    let quality_remeshed = remesh.is_some().then(|| QualityReport::of(&mesh));
    let measure_seconds = started.elapsed().as_secs_f64();

    let started = Instant::now();
    // The final surface's self-intersection check when the volume stage already made it,
    // and the time of the stage's checks (acceptance time, not volume time).
    let mut checked = None;
    let mut check_seconds = 0.0;
    let (mesh, volume_report, target) = match inputs.volume {
        None => (mesh, None, None),
        Some(volume_config) => {
            let mut volume_config = volume_config.clone();
            if inputs.flux_target.is_some() {
                volume_config.target_volume = inputs.flux_target;
            }
            // Prepared once for every hold round: the rounds differ only in their caps.
            let problem = match prepared {
                Some((prepared, diagram)) => VolumeProblem::with_prepared_seeds(
                    &mesh,
                    inputs.advected,
                    prepared,
                    diagram,
                    inputs.defects,
                ),
                None => VolumeProblem::new(&mesh, inputs.advected, seeds, inputs.defects),
            }
            .map_err(|error| TrackerError::Volume { step, error })?;
            let optimise = |caps: &[f64]| {
                problem
                    .optimise(Some(caps), &volume_config)
                    .map_err(|error| TrackerError::Volume { step, error })
            };
            let mut caps = match inputs.offset_clearance {
                None => vec![f64::INFINITY; mesh.vertex_count()],
                Some(fraction) => clearance_caps(&mesh, fraction, volume_config.max_offset),
            };
            let (mut optimised, mut report) = optimise(&caps)?;
            if inputs.accept.self_intersections == SelfIntersectionCheck::Refuse {
                for round in 0..=inputs.accept.volume_hold_rounds {
                    let checking = Instant::now();
                    let found = self_intersections(&optimised);
                    check_seconds += checking.elapsed().as_secs_f64();
                    if found.pairs.is_empty() || round == inputs.accept.volume_hold_rounds {
                        checked = Some(found);
                        break;
                    }
                    hold_intersecting(&optimised, &found, &mut caps);
                    (optimised, report) = optimise(&caps)?;
                }
            }
            (optimised, Some(report), volume_config.target_volume)
        }
    };
    let volume_seconds = started.elapsed().as_secs_f64() - check_seconds;

    let started = Instant::now();
    let refusal = refusal(&mesh, inputs.accept, checked);
    let acceptance_seconds = started.elapsed().as_secs_f64() + check_seconds;
    if let Some(failure) = refusal {
        let error = TrackerError::Refused {
            step,
            failure: failure.clone(),
        };
        return Ok(Err((failure, error)));
    }
    Ok(Ok((
        mesh,
        KeptAttempt {
            remesh,
            volume_remeshed,
            quality_remeshed,
            volume_report,
            target,
            volume_seconds,
            measure_seconds,
            acceptance_seconds,
        },
    )))
}

/// Per vertex of `mesh`, `fraction` of its clearance: the least distance from one of its
/// triangles to a triangle sharing no vertex with that one. The search stops where the cap
/// would exceed what `max_offset` (a fraction of a vertex's mean edge, at most the longest
/// edge) allows anyway.
fn clearance_caps(mesh: &TriMesh, fraction: f64, max_offset: f64) -> Vec<f64> {
    let positions = mesh.positions();
    let longest = mesh
        .triangles()
        .iter()
        .flat_map(|t| (0..3).map(move |k| (t[k], t[(k + 1) % 3])))
        .map(|(a, b)| positions[a as usize].distance(positions[b as usize]))
        .fold(0.0, f64::max);
    let radius = max_offset * longest / fraction;
    let clearances = triangle_clearances(mesh, radius);
    let mut caps = vec![f64::INFINITY; mesh.vertex_count()];
    for (t, &c) in mesh.triangles().iter().zip(&clearances) {
        for &v in t {
            caps[v as usize] = caps[v as usize].min(fraction * c);
        }
    }
    caps
}

/// Holds still (offset cap 0) the corners of the triangles of `mesh` that `found` names and
/// every vertex sharing a triangle with one of them.
fn hold_intersecting(mesh: &TriMesh, found: &IntersectionReport, caps: &mut [f64]) {
    let mut corner = vec![false; mesh.vertex_count()];
    let triangles = mesh.triangles();
    for &(a, b) in &found.pairs {
        for t in [a, b] {
            for v in triangles[t as usize] {
                corner[v as usize] = true;
            }
        }
    }
    for triangle in triangles {
        if triangle.iter().any(|&v| corner[v as usize]) {
            for &v in triangle {
                caps[v as usize] = 0.0;
            }
        }
    }
}

/// Why `accept` refuses `mesh`, if it does (self-intersections first; `checked`, the check
/// of `mesh` when already made).
fn refusal(
    mesh: &TriMesh,
    accept: &Acceptance,
    checked: Option<IntersectionReport>,
) -> Option<AttemptFailure> {
    if accept.self_intersections == SelfIntersectionCheck::Refuse {
        let found = checked.unwrap_or_else(|| self_intersections(mesh));
        if !found.is_clean() {
            return Some(AttemptFailure::SelfIntersections {
                pairs: found.pairs.len(),
                degenerate: found.degenerate.len(),
            });
        }
    }
    if let Some(bound) = accept.min_angle_deg {
        let min_angle_deg = smallest_angle_deg(mesh);
        if falls_short(min_angle_deg, bound) {
            return Some(AttemptFailure::SmallAngle { min_angle_deg });
        }
    }
    None
}

/// Whether a surface's smallest angle falls short of a bound: a NaN angle (non-finite
/// positions) always does.
fn falls_short(angle_deg: f64, bound_deg: f64) -> bool {
    angle_deg.is_nan() || angle_deg < bound_deg
}

/// The surface a tracker starts or resumes from: closed, oriented, manifold, enclosing a
/// positive volume (returned).
fn check_surface(surface: &TriMesh) -> Result<f64, TrackerError> {
    surface
        .validate(Openness::Closed)
        .map_err(TrackerError::InvalidSurface)?;
    let volume = surface.signed_volume();
    if volume.is_nan() || volume <= 0.0 {
        return Err(TrackerError::NonPositiveVolume { volume });
    }
    Ok(volume)
}

/// The configuration's ranges and the combinations it must not hold.
fn check_config(config: &TrackerConfig) -> Result<(), TrackerError> {
    if let Some(remeshing) = &config.remeshing {
        let b = remeshing.edge_bounds;
        if !(b.min_factor >= 0.0 && b.min_factor < b.max_factor && b.max_factor.is_finite()) {
            return Err(TrackerError::InvalidConfig {
                field: "remeshing.edge_bounds",
                expected: "0 <= min_factor < max_factor, both finite",
            });
        }
        if !(b.lifted_spatial_min_factor >= 0.0 && b.lifted_spatial_min_factor.is_finite()) {
            return Err(TrackerError::InvalidConfig {
                field: "remeshing.edge_bounds.lifted_spatial_min_factor",
                expected: "finite and >= 0",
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
        let retry = remeshing.retry;
        if !(retry.jitter >= 0.0 && retry.jitter <= 0.5) {
            return Err(TrackerError::InvalidConfig {
                field: "remeshing.retry.jitter",
                expected: "in [0, 0.5]",
            });
        }
        let normal_bounds = [
            (
                "remeshing.retry.kept_collapses.max_normal_angle_deg",
                retry.kept_collapses.map(|c| c.max_normal_angle_deg),
            ),
            (
                "remeshing.retry.kept_flips.max_normal_angle_deg",
                retry.kept_flips.map(|f| f.max_normal_angle_deg),
            ),
            (
                "remeshing.retry.kept_smoothing.max_normal_angle_deg",
                retry.kept_smoothing.map(|s| s.max_normal_angle_deg),
            ),
        ];
        if retry
            .kept_smoothing
            .is_some_and(|s| !(s.step > 0.0 && s.step <= 1.0))
        {
            return Err(TrackerError::InvalidConfig {
                field: "remeshing.retry.kept_smoothing.step",
                expected: "in (0, 1]",
            });
        }
        for (field, bound) in normal_bounds {
            if bound.is_some_and(|b| !(0.0..90.0).contains(&b)) {
                return Err(TrackerError::InvalidConfig {
                    field,
                    expected: "in [0, 90) degrees",
                });
            }
        }
        if retry
            .kept_offset_clearance
            .is_some_and(|f| !(f > 0.0 && f < 0.5))
        {
            return Err(TrackerError::InvalidConfig {
                field: "remeshing.retry.kept_offset_clearance",
                expected: "in (0, 0.5)",
            });
        }
        if retry.attempt_backoff_after_kept == Some(0) {
            return Err(TrackerError::InvalidConfig {
                field: "remeshing.retry.attempt_backoff_after_kept",
                expected: "at least 1",
            });
        }
        if !(retry.anisotropy_per_retry > 0.0 && retry.anisotropy_per_retry.is_finite()) {
            return Err(TrackerError::InvalidConfig {
                field: "remeshing.retry.anisotropy_per_retry",
                expected: "finite and > 0",
            });
        }
        // No triangle's smallest angle exceeds 60 degrees: a larger bound (or NaN) would
        // send every step through all its guard rounds and retries.
        if let Some(guard) = &remeshing.remesh.quality_guard {
            if !(guard.min_angle_deg >= 0.0 && guard.min_angle_deg <= 60.0) {
                return Err(TrackerError::InvalidConfig {
                    field: "remeshing.remesh.quality_guard.min_angle_deg",
                    expected: "in [0, 60] degrees",
                });
            }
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
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use meniscus_mesh::generators::icosphere;

    /// Retries of an anisotropic remeshing halve the factor, the last one is isotropic (and
    /// resamples); an isotropic remeshing is retried as it is.
    #[test]
    fn retries_weaken_the_anisotropy_then_drop_it() {
        let mut base = RemeshConfig::default();
        let retry = RemeshRetry::default();
        let dimensions = |base: &RemeshConfig| -> Vec<Dimension> {
            (0..=retry.max_retries)
                .map(|attempt| retry_config(base, &retry, attempt).cvt.dimension)
                .collect()
        };
        assert_eq!(dimensions(&base), vec![Dimension::Isotropic; 4]);
        let cap = Some(1.0);
        base.cvt.dimension = Dimension::Anisotropic {
            factor: 0.04,
            max_scaled_curvature: cap,
        };
        // The cap stays as the factor weakens.
        let factor = |f| Dimension::Anisotropic {
            factor: f,
            max_scaled_curvature: cap,
        };
        assert_eq!(
            dimensions(&base),
            vec![
                factor(0.04),
                factor(0.02),
                factor(0.01),
                Dimension::Isotropic
            ]
        );
        let keep = RemeshRetry {
            anisotropy_per_retry: 1.0,
            isotropic_fallback: None,
            ..retry
        };
        assert!((0..4).all(|a| retry_config(&base, &keep, a).cvt.dimension == factor(0.04)));
        // Only the last retry of an anisotropic remeshing resamples, with the curvature sizing.
        let fallbacks = |base: &RemeshConfig, retry: &RemeshRetry| -> Vec<Option<Sizing>> {
            (0..=retry.max_retries)
                .map(|attempt| isotropic_fallback(base, retry, attempt).copied())
                .collect()
        };
        assert_eq!(
            fallbacks(&base, &retry),
            vec![None, None, None, Some(Sizing::default())]
        );
        assert_eq!(fallbacks(&base, &keep), vec![None; 4]);
        assert_eq!(fallbacks(&RemeshConfig::default(), &retry), vec![None; 4]);
        let no_retry = RemeshRetry {
            max_retries: 0,
            ..retry
        };
        assert_eq!(fallbacks(&base, &no_retry), vec![None]);
    }

    /// Two unit icospheres of frequency `frequency`, centres `distance` apart along x, as one
    /// soup (the second's vertices after the first's).
    fn two_spheres(distance: f64, frequency: u32) -> TriMesh {
        let a = icosphere(DVec3::ZERO, 1.0, frequency);
        let b = icosphere(DVec3::new(distance, 0.0, 0.0), 1.0, frequency);
        let mut positions = a.positions().to_vec();
        let offset = positions.len() as u32;
        positions.extend_from_slice(b.positions());
        let mut triangles = a.triangles().to_vec();
        triangles.extend(b.triangles().iter().map(|t| t.map(|v| v + offset)));
        TriMesh::new_unchecked(positions, triangles)
    }

    /// Two overlapping spheres as one soup intersect: refused under the check with as many
    /// pairs as the check finds, accepted without it; one sphere is accepted.
    #[test]
    fn intersecting_surfaces_are_refused() {
        let a = icosphere(DVec3::ZERO, 1.0, 4);
        let soup = two_spheres(0.5, 4);
        let check = Acceptance::default();
        let pairs = self_intersections(&soup).pairs.len();
        assert!(pairs > 0);
        assert_eq!(
            refusal(&soup, &check, None),
            Some(AttemptFailure::SelfIntersections {
                pairs,
                degenerate: 0
            })
        );
        let skip = Acceptance {
            self_intersections: SelfIntersectionCheck::Skip,
            ..check
        };
        assert_eq!(refusal(&soup, &skip, None), None);
        assert_eq!(refusal(&a, &check, None), None);
    }

    /// Holding for intersections: the corners of every intersecting triangle and the
    /// vertices sharing a triangle with one of them are capped at 0, no other; a clean
    /// report holds nothing.
    #[test]
    fn holding_covers_the_intersecting_triangles_and_their_neighbours() {
        let a = icosphere(DVec3::ZERO, 1.0, 8);
        let offset = a.vertex_count();
        let soup = two_spheres(1.8, 8);
        let found = self_intersections(&soup);
        assert!(!found.pairs.is_empty());
        let mut caps = vec![f64::INFINITY; soup.vertex_count()];
        hold_intersecting(&soup, &found, &mut caps);
        let mut corner = vec![false; soup.vertex_count()];
        for &(s, t) in &found.pairs {
            for v in soup.triangles()[s as usize]
                .iter()
                .chain(&soup.triangles()[t as usize])
            {
                corner[*v as usize] = true;
            }
        }
        for (v, cap) in caps.iter().enumerate() {
            let expected = soup
                .triangles()
                .iter()
                .any(|t| t.contains(&(v as u32)) && t.iter().any(|&u| corner[u as usize]));
            assert_eq!(*cap == 0.0, expected, "vertex {v}");
            assert!(*cap == 0.0 || *cap == f64::INFINITY);
        }
        // Only the lens where the spheres overlap, on both spheres.
        let held = caps.iter().filter(|c| **c == 0.0).count();
        assert!(held > 0 && held < soup.vertex_count() / 4, "{held}");
        assert!(caps[..offset].contains(&0.0) && caps[offset..].contains(&0.0));
        let mut untouched = vec![f64::INFINITY; a.vertex_count()];
        hold_intersecting(&a, &self_intersections(&a), &mut untouched);
        assert!(untouched.iter().all(|c| *c == f64::INFINITY));
    }
}
