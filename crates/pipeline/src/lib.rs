//! The front tracker: what a solver team embeds to move a closed fluid surface through its
//! velocity field, one time step at a time.
//!
//! [`FrontTracker::new`] takes a closed, oriented, manifold [`TriMesh`] and a [`TrackerConfig`];
//! each [`FrontTracker::step`] advects the surface through a [`VelocityField`], samples it
//! adaptively, remeshes it by restricted CVT (Lopez & Lévy 2012), restores its local volumes
//! and its total volume (the previous one plus the field's flux over the step, [`flux`])
//! and returns a [`StepReport`] (counts, volumes after each stage, quality, time per phase).
//! A remeshing that fails, or whose surface intersects itself, is retried from another draw
//! of the sampling ([`RemeshRetry`]) before the step gives up; an advected surface that crosses
//! itself can be pulled back first ([`CollisionHold`]). [`remesh`] is the remeshing alone, for a surface at rest. Only this crate knows the order of
//! the stages; it holds no global state, reads no files or environment and prints nothing.

pub mod collision;
pub mod config;
pub mod flux;
mod kept;
pub mod measure;
pub mod remesh;
mod report;
pub mod sampling;
mod tracker;

pub use collision::{CollisionHold, HoldReport, hold_collisions};
pub use config::{
    Acceptance, BelowGuardAngle, InvariantChecks, LastResort, RemeshRetry, RemeshingConfig,
    SelfIntersectionCheck, TrackerConfig, VolumeTarget,
};
pub use flux::{
    FluxError, FluxReport, StepSurfaces, TimeRule, step_volume_change,
    step_volume_change_and_defects, surface_flux, triangle_volume_defects,
};
pub use meniscus_fields::{Integrator, VelocityField};
pub use meniscus_mesh::TriMesh;
pub use remesh::{QualityGuard, RemeshConfig, RemeshError, RemeshReport, Remeshed, remesh};
pub use report::{AttemptFailure, PhaseTimings, StageVolumes, StepReport};
pub use sampling::{
    CurvatureSizing, EdgeBounds, EdgeMetric, Samples, SamplingError, SamplingReport, Sizing,
    SizingField, adaptive_samples,
};
pub use tracker::{Checkpoint, FrontTracker, KeptFilter, TrackerError};
