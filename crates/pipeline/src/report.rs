//! What one step reports: counts, volumes after each stage, the remeshing's figures, quality
//! and the time of each phase.

use meniscus_cvt::Dimension;
use meniscus_mesh::collapse::CollapseReport;
use meniscus_mesh::flip::FlipReport;
use meniscus_mesh::quality::QualityReport;
use meniscus_mesh::smooth::SmoothReport;
use meniscus_volume::VolumeReport;
use serde::{Deserialize, Serialize};

use crate::collision::HoldReport;
use crate::flux::FluxReport;
use crate::remesh::RemeshReport;
use crate::sampling::SamplingReport;

/// Wall time of each phase of a step, in seconds (0 for a phase that did not run). Also
/// deserialised: a runner's checkpoint keeps the timings of the steps taken.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhaseTimings {
    /// Moving the vertices through the field (and the collision hold, when configured).
    pub advect: f64,
    /// Adaptive sampling of the seeds.
    pub sampling: f64,
    /// Preparing the remeshing (RVD surface, projection BVH).
    pub prepare: f64,
    /// Lloyd and L-BFGS.
    pub cvt: f64,
    /// Ball-property check and repair.
    pub conformation: f64,
    /// Building the dual surface.
    pub dual: f64,
    /// The flux of the field over the step, for the volume target (the midpoint advection
    /// included).
    pub flux: f64,
    /// Local volume optimisation.
    pub volume: f64,
    /// Invariant checks and measuring the result (volume, area, quality).
    pub measure: f64,
    /// The acceptance checks of the kept attempt ([`crate::config::Acceptance`]: the
    /// self-intersection test, the smallest angle).
    pub acceptance: f64,
    /// Every phase of the failed remeshing attempts (sampling draw, remeshing, volume stage,
    /// acceptance checks), which the other phases leave out.
    pub retried: f64,
    /// Keeping the advected surface ([`crate::config::LastResort::KeepAdvected`]): splitting
    /// and refining it, and every phase of the kept candidates refused before the one kept
    /// (whose volume stage and checks are counted as `volume` and `acceptance`). Absent in a
    /// file: 0.
    #[serde(default)]
    pub keep: f64,
}

impl PhaseTimings {
    /// Sum of all phases.
    pub fn total(&self) -> f64 {
        self.advect
            + self.sampling
            + self.prepare
            + self.cvt
            + self.conformation
            + self.dual
            + self.flux
            + self.volume
            + self.measure
            + self.acceptance
            + self.retried
            + self.keep
    }
}

/// The enclosed volume after each stage of a step.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct StageVolumes {
    /// Before the step.
    pub before: f64,
    /// After advection.
    pub advected: f64,
    /// After remeshing (the dual), before volume optimisation; the advected volume when the
    /// step does not remesh.
    pub remeshed: f64,
    /// At the end of the step.
    pub after: f64,
    /// The volume the volume stage aimed at, when it had one: under
    /// [`crate::VolumeTarget::Flux`], `before` plus the flux's volume change; under
    /// [`crate::VolumeTarget::Advected`], the fixed `target_volume` of the volume
    /// configuration if set. `None` means the local minimisation alone (the volume ends near
    /// `advected`).
    pub target: Option<f64>,
    /// The field's flux through the surface over the step, under
    /// [`crate::VolumeTarget::Flux`].
    pub flux: Option<FluxReport>,
}

/// The outcome of one [`crate::FrontTracker::step`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StepReport {
    /// Index of the step just taken (the first step is 1).
    pub step: u64,
    /// Simulation time at the end of the step.
    pub time: f64,
    /// Vertices of the new surface.
    pub vertices: usize,
    /// Triangles of the new surface.
    pub triangles: usize,
    /// Enclosed volume at the end of the step.
    pub volume: f64,
    /// `100 (V - V0) / V0`, V0 the polyhedral volume of the initial surface.
    pub volume_change_pct: f64,
    /// Volumes after each stage.
    pub volumes: StageVolumes,
    /// Surface area after the step.
    pub area: f64,
    /// Triangle quality of the new surface.
    pub quality: QualityReport,
    /// Triangle quality of the dual, before the volume optimisation moved its vertices, when
    /// the step remeshed.
    pub quality_remeshed: Option<QualityReport>,
    /// The adaptive sampling, when the step remeshed.
    pub sampling: Option<SamplingReport>,
    /// CVT, repair and dual, when the step remeshed.
    pub remesh: Option<RemeshReport>,
    /// The local volume optimisation, when it ran.
    pub volume_optimisation: Option<VolumeReport>,
    /// Why each remeshing attempt of the step that was not kept failed, in order (empty when
    /// the first attempt was kept; see [`crate::config::RemeshRetry`]).
    pub retries: Vec<AttemptFailure>,
    /// The CVT dimension of the kept remeshing attempt (a retry of an anisotropic one may
    /// weaken it, [`crate::config::RemeshRetry`]), when the step remeshed.
    pub dimension: Option<Dimension>,
    /// Whether every remeshing attempt failed and the step kept the advected surface
    /// ([`crate::config::LastResort::KeepAdvected`]; `remesh`, `quality_remeshed` and
    /// `dimension` are then `None`, `retries` lists every attempt).
    pub kept_advected: bool,
    /// The edge collapses of the kept advected surface, when it was kept collapsed
    /// ([`crate::config::RemeshRetry::kept_collapses`]).
    pub kept_collapses: Option<CollapseReport>,
    /// The edge flips of the kept advected surface, when it was kept flipped
    /// ([`crate::config::RemeshRetry::kept_flips`]).
    pub kept_flips: Option<FlipReport>,
    /// The smoothing of the kept advected surface, when it was kept smoothed
    /// ([`crate::config::RemeshRetry::kept_smoothing`]).
    pub kept_smoothing: Option<SmoothReport>,
    /// What the collision hold did to the advected surface, when configured
    /// ([`crate::TrackerConfig::collision_hold`]).
    pub collision_hold: Option<HoldReport>,
    /// Wall time per phase.
    pub timings: PhaseTimings,
}

/// Why one remeshing attempt of a step was not kept.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum AttemptFailure {
    /// The dual is not a closed manifold (the ball-property repair ran out of budget).
    NonManifoldDual {
        /// Violations the repair left.
        remaining_violations: usize,
        /// Repair rounds run.
        repair_rounds: usize,
    },
    /// The final surface has self-intersections.
    SelfIntersections {
        /// Intersecting triangle pairs.
        pairs: usize,
        /// Degenerate triangles.
        degenerate: usize,
    },
    /// The final surface has an angle below [`crate::config::Acceptance::min_angle_deg`].
    SmallAngle {
        /// Its smallest angle, in degrees.
        min_angle_deg: f64,
    },
    /// The final surface has an angle below the quality guard's
    /// ([`crate::config::BelowGuardAngle::RetryKeepingBest`]) and another attempt was kept.
    BelowGuardAngle {
        /// Its smallest angle, in degrees.
        min_angle_deg: f64,
    },
}

impl std::fmt::Display for AttemptFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AttemptFailure::NonManifoldDual {
                remaining_violations,
                repair_rounds,
            } => write!(
                f,
                "non-manifold dual ({remaining_violations} ball-property violation(s) left after \
                 {repair_rounds} repair round(s))"
            ),
            AttemptFailure::SelfIntersections { pairs, degenerate } => write!(
                f,
                "{pairs} intersecting triangle pair(s) and {degenerate} degenerate triangle(s)"
            ),
            AttemptFailure::SmallAngle { min_angle_deg } => {
                write!(f, "smallest angle {min_angle_deg:.3} deg")
            }
            AttemptFailure::BelowGuardAngle { min_angle_deg } => {
                write!(
                    f,
                    "smallest angle {min_angle_deg:.3} deg, below the quality guard's"
                )
            }
        }
    }
}
