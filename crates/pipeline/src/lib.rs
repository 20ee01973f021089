//! The front tracker: what a solver team embeds to move a closed fluid surface through its
//! velocity field, one time step at a time.
//!
//! [`FrontTracker::new`] takes a closed, oriented, manifold [`TriMesh`] and a [`TrackerConfig`];
//! each [`FrontTracker::step`] advects the surface through a [`VelocityField`] and returns a
//! [`StepReport`] (counts, volumes, quality, time per phase). Only this crate knows the order of
//! the stages; it holds no global state, reads no files or environment and prints nothing.

mod config;
pub mod measure;
pub mod remesh;
mod report;
mod tracker;

pub use config::TrackerConfig;
pub use meniscus_fields::{Integrator, VelocityField};
pub use meniscus_mesh::TriMesh;
pub use remesh::{RemeshConfig, RemeshError, RemeshReport, Remeshed, remesh};
pub use report::{PhaseTimings, StepReport};
pub use tracker::{FrontTracker, TrackerError};
