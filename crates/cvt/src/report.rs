//! What an optimisation did: [`CvtReport`], per iteration and per phase.

use serde::Serialize;

/// The two phases of an optimisation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Phase {
    /// Lloyd iterations.
    Lloyd,
    /// Quasi-Newton L-BFGS iterations.
    Lbfgs,
}

/// The state at one iterate.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct IterationRecord {
    /// Which phase.
    pub phase: Phase,
    /// Iterate number within the phase: 0 is the phase's starting point (for Lloyd, record
    /// `k` is the state before its `k`-th step).
    pub iteration: usize,
    /// CVT energy `F`.
    pub energy: f64,
    /// `‖∇F‖` over all seed coordinates.
    pub gradient_norm: f64,
    /// `F · N / A²` (N seeds, A the surface area in the optimisation's space): 0.1604 for
    /// regular planar hexagons, about 0.318 for random seeds (geogram: 0.1668 after 20 Lloyd
    /// iterations, 0.1624 after 5 Lloyd and 30 Newton iterations).
    pub normalised_energy: f64,
    /// RVD evaluations so far, all phases.
    pub rvd_evaluations: usize,
    /// Seconds since the optimisation started.
    pub seconds: f64,
}

/// Time and work of one phase.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct PhaseReport {
    /// Iterations done.
    pub iterations: usize,
    /// RVD evaluations (one energy-and-gradient pass each).
    pub rvd_evaluations: usize,
    /// Wall time of the phase.
    pub seconds: f64,
    /// Of which in the RVD (neighbour search and integration pass).
    pub rvd_seconds: f64,
    /// Of which projecting seeds onto the surface (for Lloyd, the initial placement of the
    /// input seeds included, and the last step's placement left out when L-BFGS follows,
    /// which starts from that step's centroids; for L-BFGS, the final projection). The rest
    /// of an L-BFGS phase is argmin's vector algebra and line search bookkeeping.
    pub projection_seconds: f64,
}

/// The report of [`crate::optimise`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CvtReport {
    /// Number of seeds.
    pub seeds: usize,
    /// 3 or 6.
    pub dimension: usize,
    /// Surface area in the optimisation's space (the `A` of the normalised energy).
    pub area: f64,
    /// Every iterate, in order.
    pub iterations: Vec<IterationRecord>,
    /// The Lloyd phase.
    pub lloyd: PhaseReport,
    /// The L-BFGS phase.
    pub lbfgs: PhaseReport,
    /// Why L-BFGS stopped (argmin's termination reason), if it ran.
    pub lbfgs_termination: Option<String>,
    /// Energy of the output seeds (after the final projection), if evaluated.
    pub final_energy: Option<f64>,
    /// Its normalised value `F · N / A²`.
    pub final_normalised_energy: Option<f64>,
    /// Total RVD evaluations, the final one included.
    pub rvd_evaluations: usize,
    /// Total wall time.
    pub seconds: f64,
}
