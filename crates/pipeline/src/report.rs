//! What one step reports: counts, volumes, quality and the time of each phase.

use meniscus_mesh::quality::QualityReport;
use serde::Serialize;

/// Wall time of each phase of a step, in seconds.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct PhaseTimings {
    /// Moving the vertices through the field.
    pub advect: f64,
    /// Measuring the result (volume, area, quality).
    pub measure: f64,
}

impl PhaseTimings {
    /// Sum of all phases.
    pub fn total(&self) -> f64 {
        self.advect + self.measure
    }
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
    /// Enclosed volume before the step.
    pub volume_before: f64,
    /// Enclosed volume after the step.
    pub volume: f64,
    /// `100 (V - V0) / V0`, V0 the polyhedral volume of the initial surface.
    pub volume_change_pct: f64,
    /// Surface area after the step.
    pub area: f64,
    /// Triangle quality of the new surface.
    pub quality: QualityReport,
    /// Wall time per phase.
    pub timings: PhaseTimings,
}
