//! The tracker's parameters, as read from a RON scenario or built in code.

use meniscus_fields::Integrator;
use serde::{Deserialize, Serialize};

/// Every parameter of a tracking step, with documented units and defaults.
///
/// Deserialised with `deny_unknown_fields`: a misspelt key in a scenario file is an error that
/// names it, not a silently ignored setting.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackerConfig {
    /// The explicit Runge–Kutta scheme that moves the vertices (default RK4).
    pub integrator: Integrator,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        Self {
            integrator: Integrator::Rk4,
        }
    }
}
