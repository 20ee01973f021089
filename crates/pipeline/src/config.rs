//! The tracker's parameters, as read from a RON scenario or built in code.

use meniscus_fields::Integrator;
use meniscus_mesh::collapse::CollapseConfig;
use meniscus_mesh::flip::FlipConfig;
use meniscus_mesh::smooth::SmoothConfig;
use meniscus_volume::VolumeConfig;
use serde::{Deserialize, Serialize};

use crate::collision::CollisionHold;
use crate::flux::TimeRule;
use crate::remesh::{QualityGuard, RemeshConfig};
use crate::sampling::{EdgeBounds, Sizing};

/// The tracker's weight `μ` of the volume optimisation's smoothness term (dimensionless; see
/// [`VolumeConfig::smoothing`], whose own default is `1e-4`).
///
/// On the Enright sheet near `t = 1.5`, where the surface bends within one edge length, the
/// nearly unregularised minimiser asks about 1 % of the vertices for offsets of 0.2 edge
/// lengths and more; the step limit, applied to the whole Gauss–Newton step, then throttles
/// every vertex for their sake and about 14 % of the remeshing's volume loss is left over at
/// each step (−8 % of the volume after 300 steps without a global target). At `μ = 0.01`
/// about 3 % is left, the local volumes end at a lower RMS and the cost is the same. Larger
/// weights (0.1) cap the offsets further and lower the smallest angle less, but leave the
/// local volumes at a quarter of their RMS, and the Enright shape error at `t = 3` came out
/// several times larger.
pub const TRACKING_VOLUME_SMOOTHING: f64 = 0.01;

/// Every parameter of a tracking step, with documented units and defaults.
///
/// Deserialised with `deny_unknown_fields`: a misspelt key in a scenario file is an error that
/// names it, not a silently ignored setting. Every field has a default, so a file names only
/// what it changes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackerConfig {
    /// The explicit Runge–Kutta scheme that moves the vertices (default RK4).
    pub integrator: Integrator,
    /// Remeshing after each advection (default on, with the defaults of
    /// [`RemeshingConfig`]); `None` only advects.
    pub remeshing: Option<RemeshingConfig>,
    /// Pulls an advected surface that crosses itself back towards the surface of the step's
    /// start until it does not ([`crate::collision`]; default `None`: the advected surface
    /// is used as it is, and a crossing one is refused by the remeshing's checks or kept
    /// crossing).
    pub collision_hold: Option<CollisionHold>,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        Self {
            integrator: Integrator::Rk4,
            remeshing: Some(RemeshingConfig::default()),
            collision_hold: None,
        }
    }
}

/// The remeshing stages of a step: adaptive sampling, RCVT, ball-property repair, dual,
/// local volume optimisation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RemeshingConfig {
    /// Edge-length band, relative to the local target length.
    pub edge_bounds: EdgeBounds,
    /// How the target length varies over the surface around the reference length (the
    /// initial surface's mean edge): default [`Sizing::Curvature`] with its defaults. Unless
    /// it is [`Sizing::Uniform`], each step also gives the CVT the density that matches it,
    /// so `remesh.cvt.density` must be left uniform.
    pub sizing: Sizing,
    /// CVT iterations, isotropic or anisotropic, repair budget. The default is lighter than
    /// a remeshing from scratch (2 Lloyd and 4 L-BFGS iterations), since the seeds start
    /// from the previous, already optimised, surface, with the default [`QualityGuard`]
    /// (up to four more such rounds when the dual has an angle below 30°). On the Enright
    /// test, 2 + 4 kept the mean radius ratio above 0.95 at every step (lowest 0.9525, 2 + 8
    /// gave 0.9532) with a quarter less CPU time; 1 + 4, 2 + 3 and 1 + 3 fell to 0.943–0.944.
    ///
    /// Read from RON, a `remesh: (...)` or `remesh: (cvt: (...))` that names only some fields
    /// fills the others from [`RemeshConfig`]'s and [`meniscus_cvt::CvtConfig`]'s own
    /// defaults, those of a remeshing from scratch (5 Lloyd and 30 L-BFGS iterations, a final
    /// evaluation, no guard), not from these: a scenario that changes the CVT's dimension
    /// names its iterations too.
    pub remesh: RemeshConfig,
    /// Local volume optimisation (default on, with the defaults of [`VolumeConfig`] except
    /// a smoothing weight of [`TRACKING_VOLUME_SMOOTHING`]); `None` skips it. Enright steps
    /// stop after one to three Gauss–Newton iterations; capped at one, the volume stage took
    /// a fifth less time but the shape error at `t = 3` came out at 6.8 % of the radius
    /// instead of 0.32 %.
    pub volume: Option<VolumeConfig>,
    /// The volume the optimisation brings the new surface to (default
    /// [`VolumeTarget::LocalFlux`] with Simpson's rule). Ignored when `volume` is `None`.
    pub volume_target: VolumeTarget,
    /// When to check the new surface's invariants (closed, oriented, manifold) beyond what
    /// the dual construction guarantees by itself (default: in debug builds).
    pub invariant_checks: InvariantChecks,
    /// What a step does when its remeshing fails or its result is refused: more attempts
    /// from other draws of the sampling (default: up to [`RemeshRetry::default`]'s three,
    /// accepting any result free of self-intersections).
    pub retry: RemeshRetry,
    /// A step whose sampling asks for more seeds than this fails with
    /// [`crate::TrackerError::TooManySeeds`] instead of exhausting memory (a time step far
    /// too large for the mesh doubles the sampling at every step). Default 4,000,000.
    pub max_seeds: usize,
}

impl Default for RemeshingConfig {
    fn default() -> Self {
        let mut remesh = RemeshConfig::default();
        remesh.cvt.lloyd_iterations = 2;
        remesh.cvt.lbfgs_iterations = 4;
        remesh.cvt.evaluate_final = false;
        remesh.quality_guard = Some(QualityGuard::default());
        Self {
            edge_bounds: EdgeBounds::default(),
            sizing: Sizing::default(),
            remesh,
            volume: Some(VolumeConfig {
                smoothing: TRACKING_VOLUME_SMOOTHING,
                ..VolumeConfig::default()
            }),
            volume_target: VolumeTarget::default(),
            invariant_checks: InvariantChecks::DebugBuilds,
            retry: RemeshRetry::default(),
            max_seeds: 4_000_000,
        }
    }
}

/// What enclosed volume the volume stage of a step aims at.
///
/// The local minimisation drives each cell's volume between the new surface and the advected
/// one `S_adv` to zero (to the cell's share of the advection defects under
/// [`VolumeTarget::LocalFlux`]); this chooses what the total must then be, met by a uniform
/// offset along the normals ([`VolumeConfig::target_volume`], which the tracker sets each step
/// under the flux targets and which must then be left unset).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum VolumeTarget {
    /// The volume of `S_adv` (no global offset, or the fixed
    /// [`VolumeConfig::target_volume`] when one is set). Advecting only the vertices loses or
    /// gains, at every step, the volume between the flow's curved image of each triangle and
    /// the flat triangle through the advected vertices; this target keeps that error (a
    /// tenth of a percent or more of the volume over the 300 steps of the Enright test).
    Advected,
    /// The volume before the step plus the flux of the field through the surface integrated
    /// over the step (module [`crate::flux`]): the flow's own volume change, right for
    /// divergence-free and compressible fields alike, without the vertex-advection error.
    /// Costs two or three flux quadratures (and, for Simpson, one advection by `dt/2`) per
    /// step.
    Flux {
        /// The time-integration rule (default Simpson).
        time_rule: TimeRule,
    },
    /// [`VolumeTarget::Flux`], with the vertex-advection error also put back where it arose
    /// (the default): each triangle of `S_adv` carries its defect (the flux through it over
    /// the step less the volume its flat triangle swept,
    /// [`crate::flux::triangle_volume_defects`]), each cell aims at its share of the defects
    /// instead of zero, and the uniform offset corrects only what is left. The defects form a
    /// smooth field of both signs, tens of times larger than their sum; under
    /// [`VolumeTarget::Flux`] only that sum is restored, spread evenly by the offset, and the
    /// rest shows after a few hundred steps as smooth bumps (Enright with the default sizing:
    /// a shape error of 0.76 % of the radius at t = 3 under [`VolumeTarget::Flux`], 0.32 %
    /// with this target). Costs a second flux quadrature of every triangle at each of the
    /// rule's instants (the tracker's flux phase went from 18 to 46 ms per Enright step, with
    /// 30 % more triangles).
    LocalFlux {
        /// The time-integration rule (default Simpson).
        time_rule: TimeRule,
    },
}

impl Default for VolumeTarget {
    fn default() -> Self {
        VolumeTarget::LocalFlux {
            time_rule: TimeRule::default(),
        }
    }
}

/// When the tracker re-validates its surface after a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum InvariantChecks {
    /// Never (the dual construction already refuses a non-manifold result).
    Never,
    /// In builds with debug assertions.
    DebugBuilds,
    /// After every step.
    Always,
}

impl InvariantChecks {
    /// Whether to check in this build.
    pub fn enabled(self) -> bool {
        match self {
            InvariantChecks::Never => false,
            InvariantChecks::DebugBuilds => cfg!(debug_assertions),
            InvariantChecks::Always => true,
        }
    }
}

/// More attempts at a step's remeshing, each from another draw of the same sampling
/// ([`crate::Samples::jittered`], its stream mixed from the step and the attempt, so a run
/// is the same at every thread count).
///
/// The RCVT, the ball-property repair and the dual of a strongly curved or anisotropic
/// surface can fail on one set of seeds and succeed on a nearby one: the repair can run away
/// (violations growing from tens to hundreds) or leave a fold that the dual turns into
/// intersecting triangles. An attempt fails when the dual is not a closed manifold
/// ([`crate::RemeshError::Dual`]) or when the final surface (after the volume stage) is
/// refused by [`RemeshRetry::accept`]; the step then remeshes the advected surface again,
/// and fails only when every attempt did ([`crate::TrackerError::Remesh`] for the last dual
/// failure, [`crate::TrackerError::Refused`] for the last refusal). A step whose first
/// attempt succeeds is the same, bit for bit, as without retries.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RemeshRetry {
    /// Attempts after the first (default 3; 0 makes a failed remeshing fail the step).
    pub max_retries: usize,
    /// How far each seed of a retry moves along the surface, as a fraction of an edge of the
    /// advected surface (default 0.25; in `[0, 0.5]`, so that a midpoint's seed stays on its edge).
    pub jitter: f64,
    /// For an anisotropic remeshing, the factor by which each retry scales the anisotropy
    /// factor `s` of the one before (default 0.5; 1 keeps it; finite and positive). The runaway repairs of the
    /// anisotropic Enright run happen where `s` times the curvature is several units: the
    /// lifted surface folds within a cell there.
    pub anisotropy_per_retry: f64,
    /// For an anisotropic remeshing, the sizing of an isotropic last retry (default
    /// `Some(Sizing::default())`, the curvature sizing; `None` keeps the last retry
    /// anisotropic): the advected surface is sampled anew with it, edges measured in space,
    /// and remeshed isotropically with its density, the step an isotropic run would take.
    /// An anisotropic sampling is sparse along the bends, where an isotropic RCVT of the same
    /// seeds cannot meet the ball property (the anisotropic Enright run at step 115).
    pub isotropic_fallback: Option<Sizing>,
    /// What a step does when every attempt failed (default [`LastResort::FailStep`]).
    pub last_resort: LastResort,
    /// Attempts after the first for a step that follows one which kept the advected surface
    /// (default `None`: `max_retries`; at most `max_retries`). Where the remeshing fails for
    /// good (the curl-noise sheets' rims from step 153), every kept step otherwise pays all
    /// its attempts again, most of its time.
    pub max_retries_after_kept: Option<usize>,
    /// With [`LastResort::KeepAdvected`], the longest run of steps without a remeshing
    /// attempt once steps keep the advected surface (default `None`: every step attempts;
    /// at least 1). After `n` steps in a row that kept it, a step attempts to remesh only when
    /// `n` is a power of two below this or a multiple of it (1, 2, 4, 8, 16, 32, 48, … for
    /// 16), and otherwise keeps the advected surface at once, with no attempt in its report.
    /// Where the remeshing fails for good (the curl-noise sheets' rims from step 152), the
    /// failing attempt is most of a kept step's time; the backoff still tries now and then,
    /// so a surface the flow unfolds again is remeshed again.
    pub attempt_backoff_after_kept: Option<u64>,
    /// With [`LastResort::KeepAdvected`], the collapses of the kept surface's edges shorter
    /// than the band's lower bound (`edge_bounds.min_factor` times the reference edge), made
    /// after its long edges are split (default `None`: none; see
    /// [`meniscus_mesh::collapse::collapse_short_edges`], given the band's upper bound too).
    /// Where the flow converges it crowds the kept vertices, step after step; without them
    /// the kept surface only grows. Refused like the flips below.
    pub kept_collapses: Option<CollapseConfig>,
    /// With [`LastResort::KeepAdvected`], the edge flips tried on the kept surface after its
    /// long edges are split and its short ones collapsed (default `None`: none; see
    /// [`meniscus_mesh::flip::flip_edges`]). A collapse or a flip moves the surface (by up
    /// to the height of the tetrahedron on a flipped edge) and can cross a sheet nearer than
    /// that: where the acceptance refuses crossings, the refinement is redone sparing the
    /// corners of the triangles that crossed (from the third try on, their neighbours too),
    /// up to eight times. The refined surface goes
    /// through the volume stage and the acceptance checks first; when it is refused, or still
    /// crossed itself, the split surface is tried as without them. The flow shears the kept
    /// triangles step after step; the flips let their edges follow the shear.
    pub kept_flips: Option<FlipConfig>,
    /// With [`LastResort::KeepAdvected`], the tangential smoothing of the kept surface after
    /// its flips (default `None`: none; see
    /// [`meniscus_mesh::smooth::smooth_tangentially`]: each vertex moves within its own
    /// triangles where that raises their smallest angle). The flow skews triangles within
    /// the edge band, where no split, collapse or flip helps. Checked and refused like the
    /// flips.
    pub kept_smoothing: Option<SmoothConfig>,
    /// With [`LastResort::KeepAdvected`], the fraction of its clearance by which the volume
    /// stage may move a vertex of the kept surface (default `None`: only
    /// [`crate::VolumeConfig::max_offset`] bounds it; in `(0, 0.5)`). A vertex's clearance is
    /// the least, over its triangles, of the distance to the nearest triangle sharing no
    /// vertex with it ([`meniscus_topology::triangle_clearances`]): below one half, no two
    /// such triangles can be made to cross (up to the stage's uniform global offset), so the
    /// stage does not push the sides of a thin sheet through each other and need not be
    /// redone with the crossing vertices held ([`Acceptance::volume_hold_rounds`], which
    /// still catch the rest).
    pub kept_offset_clearance: Option<f64>,
    /// What a final surface must satisfy to be kept.
    pub accept: Acceptance,
}

/// What a step does when every remeshing attempt failed or was refused (and none fell only
/// short of the quality guard's angle, which [`BelowGuardAngle::RetryKeepingBest`] keeps).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum LastResort {
    /// Fail the step with the last attempt's error; the tracker keeps the surface it had.
    FailStep,
    /// Keep the advected surface itself (the step before's triangles, their corners moved by
    /// the flow), its edges longer than the band's upper bound (`edge_bounds.max_factor`
    /// times the reference edge) split at their midpoints
    /// ([`meniscus_mesh::refine::split_long_edges`], which moves no point of the surface),
    /// and, when [`RemeshRetry::kept_collapses`], [`RemeshRetry::kept_flips`] and
    /// [`RemeshRetry::kept_smoothing`] ask, its short edges collapsed, its nearly flat edges
    /// flipped and its vertices moved along it where that raises the smallest angle (the
    /// split-only surface is tried when that one is refused), after the same volume stage (its own vertices as the seeds) and the same
    /// acceptance checks. When the stage's offsets make it cross itself even with the crossing
    /// vertices held, it is kept without the stage (its report then has no
    /// `volume_optimisation`); the step fails only if that surface is refused too (it is
    /// not when the collision hold ran: splitting moves no point), and its report says the
    /// remeshing was skipped ([`crate::StepReport::kept_advected`]). For flows that fold the
    /// surface finer than any remeshing can follow for a while (the curl-noise sheets'
    /// rims): the surface stays the advected one, closed, oriented and manifold by
    /// construction, refined where the flow stretched it so that the next advections keep
    /// its resolution, and the next step remeshes again. Its triangles' shapes are only as
    /// good as the flow leaves them.
    KeepAdvected,
}

impl Default for RemeshRetry {
    fn default() -> Self {
        Self {
            max_retries: 3,
            jitter: 0.25,
            anisotropy_per_retry: 0.5,
            isotropic_fallback: Some(Sizing::default()),
            last_resort: LastResort::FailStep,
            max_retries_after_kept: None,
            attempt_backoff_after_kept: None,
            kept_collapses: None,
            kept_flips: None,
            kept_smoothing: None,
            kept_offset_clearance: None,
            accept: Acceptance::default(),
        }
    }
}

/// The checks of a step's final surface that a remeshing attempt must pass (see
/// [`RemeshRetry`]); a refused attempt is retried.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Acceptance {
    /// Refuse a surface with intersecting or degenerate triangles
    /// (`meniscus_topology::self_intersections`, exact predicates). Default on: the dual of
    /// a conforming diagram is a manifold but may still fold through itself where the surface
    /// bends within a cell, and the next step's sampling cannot undo that. Costs one BVH
    /// query per triangle (see [`crate::PhaseTimings::acceptance`]).
    pub self_intersections: SelfIntersectionCheck,
    /// When the check above finds the volume stage's surface intersecting itself, redo the
    /// stage up to this many times, each time holding the corners of the intersecting
    /// triangles and their neighbours where the remeshing put them (default 3; 0 refuses at
    /// once). On a sheet thinner than an edge the stage's offsets, up to a quarter of an edge,
    /// can push one side through the other (curl-noise from step 119, where the sheet is a
    /// few thousandths thick), while the dual itself is clean; the other vertices take up the
    /// held ones' volume.
    pub volume_hold_rounds: usize,
    /// Refuse a surface with an angle below this, in degrees (default `None`: no bound); a
    /// step whose every attempt is refused fails.
    pub min_angle_deg: Option<f64>,
    /// What a step does with a final surface whose smallest angle is below the quality
    /// guard's [`QualityGuard::min_angle_deg`] (default
    /// [`BelowGuardAngle::RetryKeepingBest`]; no effect without a guard).
    pub below_guard_angle: BelowGuardAngle,
}

impl Default for Acceptance {
    fn default() -> Self {
        Self {
            self_intersections: SelfIntersectionCheck::Refuse,
            volume_hold_rounds: 3,
            min_angle_deg: None,
            below_guard_angle: BelowGuardAngle::RetryKeepingBest,
        }
    }
}

/// What a step does with a final surface below its quality guard's smallest angle.
///
/// The guard's rounds resume the CVT from its dual, and can settle in the same local minimum
/// round after round (the Enright run at step 218, about 25° four times); or the volume stage
/// can move a vertex of a triangle just above the angle to just below it. Another draw of the
/// sampling starts from elsewhere.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum BelowGuardAngle {
    /// Keep it.
    Keep,
    /// Remesh from the retries' draws ([`RemeshRetry`]) and keep the first final surface that
    /// reaches the angle, or else, when every attempt falls short or fails, the one with the
    /// largest smallest angle: a shortfall alone never fails the step. The attempts are
    /// reported ([`crate::AttemptFailure::BelowGuardAngle`]), all but the kept one.
    RetryKeepingBest,
}

/// Whether a step checks its final surface for self-intersections.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum SelfIntersectionCheck {
    /// No check.
    Skip,
    /// Check, and refuse (retry) a surface that has any.
    Refuse,
}
