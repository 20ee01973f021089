//! What an optimisation does: [`CvtConfig`] (serde, unknown fields refused), with the
//! dimension of the space, the density and the stop rules.

use serde::{Deserialize, Serialize};

use crate::CvtError;

/// The space the CVT lives in.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Dimension {
    /// 3-D: cells adapt to the surface's area only.
    Isotropic,
    /// 6-D (Lévy & Bonneel 2012): points are lifted to `(x, s·n(x))` with `s = factor ×`
    /// the bounding-box diagonal, so cells stretch along directions of low curvature.
    /// geogram's `s` is `0.02 ×` its `anisotropy` option (whose documented example gives
    /// `0.04`); a factor of 0 is the isotropic diagram computed in 6-D.
    Anisotropic {
        /// `s` divided by the bounding-box diagonal (finite, at least 0).
        factor: f64,
        /// A cap on `s·κ` per vertex ([`crate::capped_lift_scales`]; positive and finite):
        /// where the surface bends sharply the lifting is weakened to `cap / κ`. Default
        /// `None`, geogram's uniform lifting.
        #[serde(default)]
        max_scaled_curvature: Option<f64>,
    },
}

/// An optional density `ρ` in the energy `F = Σ_i ∫_{Ω_i} ρ ‖x − p_i‖² dA`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Density {
    /// `ρ = 1`.
    #[default]
    Uniform,
    /// One value per mesh vertex (finite, at least 0), interpolated linearly over each
    /// triangle; seeds gather where it is large (cell sizes scale like `ρ^(-1/4)`).
    PerVertex(Vec<f64>),
}

/// When a phase stops before its iteration budget. Both thresholds are relative to the
/// phase's first iterate; 0 disables a rule.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StopRules {
    /// Stop once `‖∇F‖ ≤ this × ‖∇F₀‖`. Default `1e-9`.
    pub relative_gradient: f64,
    /// Stop once an iteration lowers `F` by at most `this × F₀`. Default `1e-12`.
    pub relative_energy_change: f64,
}

impl Default for StopRules {
    fn default() -> Self {
        Self {
            relative_gradient: 1e-9,
            relative_energy_change: 1e-12,
        }
    }
}

/// The configuration of [`crate::optimise`]. Every field has a default (the values below),
/// so a config file need only name what it changes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CvtConfig {
    /// Lloyd iterations, run first. Default 5.
    pub lloyd_iterations: usize,
    /// Over-relaxation `ω` of the Lloyd steps after the first: each seed moves to
    /// `p + ω (c − p)`, `c` its cell's centroid, then onto the surface; 1 is plain Lloyd,
    /// the first step is always plain (its seeds are random). In (0, 2). Default 1.8:
    /// measured on 288,000-triangle spheres and tori at 100k seeds (5 Lloyd + 30 L-BFGS,
    /// stratified seeds), 0.2 points more vertices of valence 6 than plain Lloyd and
    /// `F·N/A²` 0.8e-5 to 1.5e-5 lower, at no extra cost.
    pub lloyd_over_relaxation: f64,
    /// L-BFGS iterations after Lloyd's. Default 30.
    pub lbfgs_iterations: usize,
    /// Correction pairs L-BFGS remembers (`m`, at least 1). Default 7 (geogram's).
    pub lbfgs_memory: usize,
    /// Early stops of both phases.
    pub stop: StopRules,
    /// 3-D or the 6-D lifted space. Default [`Dimension::Isotropic`].
    pub dimension: Dimension,
    /// Default [`Density::Uniform`].
    pub density: Density,
    /// Whether to compute the energy of the output seeds (one more RVD pass) for the report.
    /// Default true.
    pub evaluate_final: bool,
}

impl Default for CvtConfig {
    fn default() -> Self {
        Self {
            lloyd_iterations: 5,
            lloyd_over_relaxation: 1.8,
            lbfgs_iterations: 30,
            lbfgs_memory: 7,
            stop: StopRules::default(),
            dimension: Dimension::Isotropic,
            density: Density::Uniform,
            evaluate_final: true,
        }
    }
}

impl CvtConfig {
    /// Checks every range documented on the fields (the density's length is checked
    /// against the mesh by [`crate::optimise`]).
    pub fn validate(&self) -> Result<(), CvtError> {
        if self.lbfgs_memory == 0 {
            return Err(CvtError::BadConfig {
                field: "lbfgs_memory",
            });
        }
        let omega = self.lloyd_over_relaxation;
        if !(omega > 0.0 && omega < 2.0) {
            return Err(CvtError::BadConfig {
                field: "lloyd_over_relaxation",
            });
        }
        let nonneg = |x: f64| x.is_finite() && x >= 0.0;
        if !nonneg(self.stop.relative_gradient) {
            return Err(CvtError::BadConfig {
                field: "stop.relative_gradient",
            });
        }
        if !nonneg(self.stop.relative_energy_change) {
            return Err(CvtError::BadConfig {
                field: "stop.relative_energy_change",
            });
        }
        if let Dimension::Anisotropic {
            factor,
            max_scaled_curvature,
        } = self.dimension
        {
            if !nonneg(factor) {
                return Err(CvtError::BadConfig {
                    field: "dimension.factor",
                });
            }
            if max_scaled_curvature.is_some_and(|c| !(c.is_finite() && c > 0.0)) {
                return Err(CvtError::BadConfig {
                    field: "dimension.max_scaled_curvature",
                });
            }
        }
        if let Density::PerVertex(values) = &self.density {
            if values.iter().any(|&r| !nonneg(r)) {
                return Err(CvtError::BadConfig { field: "density" });
            }
        }
        Ok(())
    }
}
