//! The tracker's parameters, as read from a RON scenario or built in code.

use meniscus_fields::Integrator;
use meniscus_volume::VolumeConfig;
use serde::{Deserialize, Serialize};

use crate::remesh::RemeshConfig;
use crate::sampling::EdgeBounds;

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
}

impl Default for TrackerConfig {
    fn default() -> Self {
        Self {
            integrator: Integrator::Rk4,
            remeshing: Some(RemeshingConfig::default()),
        }
    }
}

/// The remeshing stages of a step: adaptive sampling, RCVT, ball-property repair, dual,
/// local volume optimisation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RemeshingConfig {
    /// Edge-length band, relative to the initial surface's mean edge length.
    pub edge_bounds: EdgeBounds,
    /// CVT iterations, isotropic or anisotropic, repair budget. The default is lighter than
    /// a remeshing from scratch (2 Lloyd and 8 L-BFGS iterations), since the seeds start
    /// from the previous, already optimised, surface.
    pub remesh: RemeshConfig,
    /// Local volume optimisation (default on, with its defaults); `None` skips it.
    pub volume: Option<VolumeConfig>,
    /// When to check the new surface's invariants (closed, oriented, manifold) beyond what
    /// the dual construction guarantees by itself (default: in debug builds).
    pub invariant_checks: InvariantChecks,
    /// A step whose sampling asks for more seeds than this fails with
    /// [`crate::TrackerError::TooManySeeds`] instead of exhausting memory (a time step far
    /// too large for the mesh doubles the sampling at every step). Default 4,000,000.
    pub max_seeds: usize,
}

impl Default for RemeshingConfig {
    fn default() -> Self {
        let mut remesh = RemeshConfig::default();
        remesh.cvt.lloyd_iterations = 2;
        remesh.cvt.lbfgs_iterations = 8;
        remesh.cvt.evaluate_final = false;
        Self {
            edge_bounds: EdgeBounds::default(),
            remesh,
            volume: Some(VolumeConfig::default()),
            invariant_checks: InvariantChecks::DebugBuilds,
            max_seeds: 4_000_000,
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
