//! The minimisation of `Σ V_i²` by moving the vertices of `S_new` along their normals, the
//! optional global volume constraint, the configuration and the report.
//!
//! **Variables.** Vertex `k` moves to `x_k = x⁰_k + d_k n_k`, with `x⁰` the input position
//! and `n_k` the area-weighted unit normal of the input `S_new` ([`TriMesh::vertex_normals`]),
//! both fixed during the optimisation; the seeds, hence the Voronoi cells, stay fixed too.
//!
//! **Objective.** `E(d) = Σ_i V_i(d)² + μ Σ_{edges ab} ā_ab² (d_a − d_b)²`, where `μ` is
//! [`VolumeConfig::smoothing`] and `ā_ab` the mean of the two end points' area shares
//! (`a_k = ⅓ Σ` of the areas of the triangles at `k`, on the input `S_new`). The smoothing
//! term keeps the offset field smooth, so triangles keep their shape; its units match the
//! first term's (volume²), so `μ` is dimensionless. It biases the minimiser (the RMS local
//! volume left is about `μ` times the initial one) and keeps the problem well posed when
//! there are fewer cells than vertices or cells that see little of a vertex; on well-shaped
//! remeshed surfaces the triangle quality is the same at `μ = 0`, since the offsets (a
//! fraction of the sagitta) are set by the geometry.
//!
//! **Iteration** (Gauss–Newton). With `J` the exact Jacobian `∂V_i/∂d_k = n_k · ∫_{cell i on
//! S_new} φ_k N dA` (cells fixed; `φ_k` the hat function of vertex `k`, `N` the unit normal)
//! and `L` the weighted graph Laplacian of the smoothing term, solve
//! `(JᵀJ + μ L) Δ = −(Jᵀ V + μ L d)` by preconditioned conjugate gradients (Jacobi), scale `Δ`
//! down so that no `|Δ_k|` exceeds [`VolumeConfig::max_step`] times the vertex's mean edge
//! length `h_k`, then try `d + t Δ` for `t = 1, ½, ¼, …` ([`VolumeConfig::max_halvings`]),
//! each clamped to `|d_k| ≤` [`VolumeConfig::max_offset`]` · h_k`, until `E` decreases. Stop
//! when the RMS of the `V_i` is below [`VolumeConfig::relative_tolerance`] times its initial
//! value, when the step's predicted decrease of `E` is below
//! [`VolumeConfig::min_relative_decrease`] times `E`, after [`VolumeConfig::max_iterations`]
//! iterations, or when no step decreases `E`. Each iteration and each halving computes the
//! diagram of the seeds on the moved `S_new` (that of `S_adv` is computed once, and the
//! seeds are prepared for the kernel once: [`meniscus_rvd::VoronoiSeeds`]).
//! Vertices with a zero normal (no non-degenerate triangle) or no edge do not move.
//!
//! **Global constraint** (optional, [`VolumeConfig::target_volume`]): afterwards, one
//! uniform offset `c` along the normals (`x_k + c n_k`) brings `V(S_new)` to the target, by
//! Newton's method on the cubic `V(c)` with its exact derivative. Reported apart
//! ([`GlobalVolumeReport`]); the report's local figures are those before the offset (the
//! offset needs no diagram; [`crate::local_volumes`] measures the final mesh's, at the cost
//! of one more).

use std::time::Instant;

use glam::DVec3;
use meniscus_mesh::TriMesh;
use meniscus_rvd::{Diagram, VoronoiSeeds};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::VolumeError;
use crate::local::{Evaluation, Evaluator, Prepared, check_inputs, default_origin};
use crate::sparse::SparseRows;
use crate::walls::ClosingCounts;

/// Entries per parallel block of the conjugate gradient's vector operations.
const VECTOR_BLOCK: usize = 4096;

/// Newton iterations at most for the global offset.
const GLOBAL_NEWTON_ITERATIONS: u32 = 30;
/// The global offset stops once `|V − target|` is below this fraction of `|target|`.
const GLOBAL_RELATIVE_TOLERANCE: f64 = 1e-14;

/// Parameters of [`optimise_volume`]. Lengths are relative to each vertex's mean incident edge
/// length on the input `S_new`, so the defaults hold at any scale. Reads from RON/JSON with
/// every field optional (defaults below) and unknown fields refused.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VolumeConfig {
    /// Gauss–Newton iterations at most (each computes the diagram on the moved `S_new` once,
    /// more when the step is halved). 0 measures without moving. Default 4.
    pub max_iterations: u32,
    /// Stop once the RMS of the local volumes is at most this fraction of its initial value;
    /// in `[0, 1)`. Default `1e-4`.
    pub relative_tolerance: f64,
    /// `μ`, the weight of the smoothness term (dimensionless, `≥ 0`). The minimiser is a
    /// compromise: its RMS local volume is roughly `μ` times the initial one (at `μ = 0` the
    /// local volumes are driven to zero). Default `1e-4`.
    pub smoothing: f64,
    /// Largest change of a vertex offset in one iteration, as a fraction of the vertex's mean
    /// edge length; in `(0, 1]`. Default `0.05`.
    pub max_step: f64,
    /// Largest total offset of a vertex, as a fraction of its mean edge length; in `(0, 1]`.
    /// Default `0.25`.
    pub max_offset: f64,
    /// Step halvings tried when a full step does not decrease the objective. Default 4.
    pub max_halvings: u32,
    /// Stop once a Gauss–Newton step would lower the objective (its quadratic model) by less
    /// than this fraction; in `[0, 1)`. Default `1e-4`.
    pub min_relative_decrease: f64,
    /// Stop once an accepted Gauss–Newton step lowered the objective by less than this
    /// fraction of its value before the step; in `[0, 1)`. Default 0: off. Where the model
    /// is poor (vertices held at their caps, sheared triangles) the predicted decrease stays
    /// large while each further step, after its halvings, buys a few per cent: on a kept
    /// curl-noise surface (step 381, 124,450 vertices, half of them capped) the first step
    /// took the objective from 7.01e-8 to 5.78e-8, the next two to 5.66e-8 and 5.65e-8, for
    /// 2 and 5 more evaluations, and the fourth found no decrease in 5.
    pub min_relative_progress: f64,
    /// Conjugate-gradient iterations per Gauss–Newton step at most (`≥ 1`). Default 200.
    pub linear_max_iterations: u32,
    /// Relative residual at which conjugate gradients stop; in `(0, 1)`. Default `1e-8`.
    pub linear_tolerance: f64,
    /// Global volume constraint, off (`None`) by default: after the local minimisation a
    /// uniform offset along the normals brings `V(S_new)` to this value (volume units of the
    /// mesh; positive, e.g. the initial volume of an incompressible flow).
    pub target_volume: Option<f64>,
}

impl Default for VolumeConfig {
    fn default() -> Self {
        Self {
            max_iterations: 4,
            relative_tolerance: 1e-4,
            smoothing: 1e-4,
            max_step: 0.05,
            max_offset: 0.25,
            max_halvings: 4,
            min_relative_decrease: 1e-4,
            min_relative_progress: 0.0,
            linear_max_iterations: 200,
            linear_tolerance: 1e-8,
            target_volume: None,
        }
    }
}

impl VolumeConfig {
    /// Checks every field against its documented range, naming the first one out of it.
    pub fn validate(&self) -> Result<(), VolumeError> {
        let bad = |field, expected| Err(VolumeError::BadConfig { field, expected });
        if !(0.0..1.0).contains(&self.relative_tolerance) {
            return bad("relative_tolerance", "in [0, 1)");
        }
        if !(0.0..1.0).contains(&self.min_relative_decrease) {
            return bad("min_relative_decrease", "in [0, 1)");
        }
        if !(0.0..1.0).contains(&self.min_relative_progress) {
            return bad("min_relative_progress", "in [0, 1)");
        }
        if !(self.smoothing >= 0.0 && self.smoothing.is_finite()) {
            return bad("smoothing", "finite and >= 0");
        }
        if !(self.max_step > 0.0 && self.max_step <= 1.0) {
            return bad("max_step", "in (0, 1]");
        }
        if !(self.max_offset > 0.0 && self.max_offset <= 1.0) {
            return bad("max_offset", "in (0, 1]");
        }
        if self.linear_max_iterations == 0 {
            return bad("linear_max_iterations", ">= 1");
        }
        if !(self.linear_tolerance > 0.0 && self.linear_tolerance < 1.0) {
            return bad("linear_tolerance", "in (0, 1)");
        }
        if let Some(v) = self.target_volume
            && !(v > 0.0 && v.is_finite())
        {
            return bad("target_volume", "finite and > 0");
        }
        Ok(())
    }
}

/// Why the minimisation stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum StopReason {
    /// The RMS of the local volumes reached the relative tolerance (or was zero).
    Converged,
    /// [`VolumeConfig::max_iterations`] iterations were made.
    IterationLimit,
    /// The Gauss–Newton step would lower the objective by less than
    /// [`VolumeConfig::min_relative_decrease`]: the minimum of the objective is reached.
    Stationary,
    /// No step along the Gauss–Newton direction decreased the objective.
    Stalled,
    /// The last step lowered the objective by less than
    /// [`VolumeConfig::min_relative_progress`] of its value.
    SlowProgress,
}

/// The local volumes at one state, as reported.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct VolumeFigures {
    /// `Σ_i V_i²`.
    pub sum_of_squares: f64,
    /// RMS of the `V_i`.
    pub rms: f64,
    /// `Σ_i V_i`.
    pub sum: f64,
    /// `V(S_new) − V(S_adv)` (mesh volumes).
    pub volume_difference: f64,
    /// `(V(S_new) − V(S_adv)) / V(S_adv)`.
    pub relative_volume_difference: f64,
    /// The closing paths of the walls.
    pub closings: ClosingCounts,
}

impl VolumeFigures {
    fn of(ev: &Evaluation) -> Self {
        let v = &ev.volumes;
        Self {
            sum_of_squares: v.sum_of_squares(),
            rms: v.rms(),
            sum: v.sum(),
            volume_difference: v.volume_difference(),
            relative_volume_difference: v.volume_difference() / v.volume_adv,
            closings: v.closings,
        }
    }
}

/// The global volume constraint's step, reported apart from the local minimisation.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GlobalVolumeReport {
    /// The target volume.
    pub target_volume: f64,
    /// The uniform offset along the normals (length units).
    pub offset: f64,
    /// `V(S_new)` before the offset (after the local minimisation).
    pub volume_before: f64,
    /// `V(S_new)` after it.
    pub volume_after: f64,
    /// Newton iterations.
    pub newton_iterations: u32,
}

/// What [`optimise_volume`] did.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct VolumeReport {
    /// Number of seeds (cells).
    pub cells: usize,
    /// Vertices of `S_new`.
    pub vertices: usize,
    /// Vertices held fixed (zero normal, no edge, or an offset cap of 0).
    pub fixed_vertices: usize,
    /// Gauss–Newton iterations accepted.
    pub iterations: u32,
    /// Diagrams of the seeds on `S_new` computed (one per trial step, plus the first).
    pub evaluations: u32,
    /// Conjugate-gradient iterations, summed over the Gauss–Newton steps.
    pub linear_iterations: u32,
    /// Why it stopped.
    pub stop: StopReason,
    /// `V(S_adv)`.
    pub volume_adv: f64,
    /// Before any motion.
    pub before: VolumeFigures,
    /// After the local minimisation (before the global constraint).
    pub after: VolumeFigures,
    /// `E` before and after (with the smoothing term).
    pub objective_before: f64,
    /// See [`VolumeReport::objective_before`].
    pub objective_after: f64,
    /// Largest `|d_k|` (length units).
    pub max_offset: f64,
    /// Largest `|d_k| / h_k`.
    pub max_relative_offset: f64,
    /// The global constraint's step, when configured.
    pub global: Option<GlobalVolumeReport>,
    /// Seconds spent on the diagram of `S_adv` (once per call).
    pub seconds_advected: f64,
    /// Seconds for the whole call.
    pub seconds: f64,
}

/// Moves the vertices of `s_new` along their normals to minimise the sum of squared local
/// volumes against `s_adv` in the Voronoi cells of `seeds` (see the module documentation),
/// then applies the global volume constraint when configured. Returns the moved mesh (the
/// same triangles; positions only changed) and the report.
///
/// Fails like [`crate::local_volumes`], and on a configuration value out of range.
pub fn optimise_volume(
    s_new: &TriMesh,
    s_adv: &TriMesh,
    seeds: &[DVec3],
    config: &VolumeConfig,
) -> Result<(TriMesh, VolumeReport), VolumeError> {
    optimise(s_new, s_adv, seeds, None, None, config)
}

/// [`optimise_volume`] towards local volumes given by sources: `sources[T]` is a volume
/// attached to triangle `T` of `s_adv` (for instance what the flow moved through it that the
/// advected vertices missed), and cell `i` receives `σ_i = Σ_T σ_T |T ∩ Ω_i| / |T|`. The
/// minimisation then drives `V_i − σ_i` to zero instead of `V_i`, and the figures of the
/// report ([`VolumeFigures`] before and after) are those of `V_i − σ_i`.
///
/// Fails like [`optimise_volume`], and when `sources` does not have one finite entry per
/// triangle of `s_adv`, naming the triangle.
pub fn optimise_volume_with_sources(
    s_new: &TriMesh,
    s_adv: &TriMesh,
    seeds: &[DVec3],
    sources: &[f64],
    config: &VolumeConfig,
) -> Result<(TriMesh, VolumeReport), VolumeError> {
    optimise(s_new, s_adv, seeds, Some(sources), None, config)
}

/// [`optimise_volume`], towards `sources` when given (as [`optimise_volume_with_sources`]),
/// with a bound per vertex of `s_new` on its offset: vertex `k` moves at most
/// `offset_caps[k]` (length units, `≥ 0`; `f64::INFINITY` for no bound beyond
/// [`VolumeConfig::max_offset`]). A vertex capped at 0 does not move at all and counts among
/// the report's fixed vertices; a vertex whose cap is below `max_offset` times its mean edge
/// length takes no global offset either, so it moves at most its cap; the others take the
/// uniform global offset beyond their local one. A caller whose result intersects itself
/// can, for instance, hold the offending triangles' vertices where they were and let the
/// others take up their volume, or cap every vertex by a fraction of its distance to the
/// rest of the surface.
///
/// Fails like [`optimise_volume_with_sources`], and when `offset_caps` does not have one
/// entry per vertex of `s_new` or an entry is NaN or negative, naming the vertex.
pub fn optimise_volume_capped(
    s_new: &TriMesh,
    s_adv: &TriMesh,
    seeds: &[DVec3],
    sources: Option<&[f64]>,
    offset_caps: &[f64],
    config: &VolumeConfig,
) -> Result<(TriMesh, VolumeReport), VolumeError> {
    optimise(s_new, s_adv, seeds, sources, Some(offset_caps), config)
}

fn optimise(
    s_new: &TriMesh,
    s_adv: &TriMesh,
    seeds: &[DVec3],
    sources: Option<&[f64]>,
    offset_caps: Option<&[f64]>,
    config: &VolumeConfig,
) -> Result<(TriMesh, VolumeReport), VolumeError> {
    let start = Instant::now();
    config.validate()?;
    let problem = VolumeProblem::new(s_new, s_adv, seeds, sources)?;
    let (mesh, mut report) = problem.optimise(offset_caps, config)?;
    report.seconds = start.elapsed().as_secs_f64();
    Ok((mesh, report))
}

/// A volume optimisation prepared once and run under any number of offset caps: the checked
/// inputs, the diagram of the seeds on `S_adv` and the local volumes of the unmoved `S_new`,
/// which do not depend on the caps. A caller that holds more vertices after each run (the
/// tracker's collision hold) pays for these once.
pub struct VolumeProblem<'a> {
    s_new: &'a TriMesh,
    seeds_len: usize,
    evaluator: Evaluator<'a>,
    /// Area-weighted unit normals of `S_new`, before any vertex is held.
    normals: Vec<DVec3>,
    /// The local volumes of `S_new` as given, with the Jacobian along every normal.
    initial: Evaluation,
    seconds_advected: f64,
}

impl<'a> VolumeProblem<'a> {
    /// Checks the inputs and computes the diagrams of `seeds` on `s_adv` and on `s_new`; with
    /// `sources` (one per triangle of `s_adv`), each cell is aimed at its share of them as in
    /// [`optimise_volume_with_sources`].
    ///
    /// Fails like [`crate::local_volumes`], and when `sources` does not have one finite entry
    /// per triangle of `s_adv`, naming the triangle.
    pub fn new(
        s_new: &'a TriMesh,
        s_adv: &'a TriMesh,
        seeds: &[DVec3],
        sources: Option<&[f64]>,
    ) -> Result<Self, VolumeError> {
        Self::build(s_new, s_adv, seeds, None, sources)
    }

    /// [`Self::new`] with the seeds already prepared for the kernel (their points are the
    /// seeds), for instance by the conformation check of the remeshing that made `s_new`,
    /// and, when the caller has it, their stored diagram on `s_adv` (`stored_adv`: that
    /// check's last diagram, when it checked `s_adv`), read instead of computed. The same
    /// result, without preparing the seeds or computing that diagram again. Fails also with
    /// [`VolumeError::ForeignDiagram`] when `stored_adv` is not the diagram of these seeds on
    /// `s_adv`.
    pub fn with_prepared_seeds(
        s_new: &'a TriMesh,
        s_adv: &'a TriMesh,
        prepared: &'a VoronoiSeeds<3>,
        stored_adv: Option<&Diagram<'_, 3>>,
        sources: Option<&[f64]>,
    ) -> Result<Self, VolumeError> {
        let seeds: Vec<DVec3> = prepared
            .points()
            .iter()
            .map(|&p| DVec3::from_array(p))
            .collect();
        Self::build(s_new, s_adv, &seeds, Some((prepared, stored_adv)), sources)
    }

    fn build(
        s_new: &'a TriMesh,
        s_adv: &'a TriMesh,
        seeds: &[DVec3],
        prepared: Option<(&'a VoronoiSeeds<3>, Option<&Diagram<'_, 3>>)>,
        sources: Option<&[f64]>,
    ) -> Result<Self, VolumeError> {
        let start = Instant::now();
        check_inputs(s_new, s_adv, seeds)?;
        if let Some(sources) = sources {
            VolumeError::check_length(
                "volume sources (one per triangle of S_adv)",
                s_adv.triangle_count(),
                sources.len(),
            )?;
            if let Some(triangle) = sources.iter().position(|s| !s.is_finite()) {
                return Err(VolumeError::NonFiniteSource { triangle });
            }
        }
        let origin = default_origin(s_new, s_adv);
        let evaluator = match prepared {
            Some((prepared, stored_adv)) => Evaluator::with_prepared(
                s_adv,
                seeds,
                Prepared::Borrowed(prepared),
                stored_adv,
                origin,
                sources,
            )?,
            None => Evaluator::new(s_adv, seeds, origin, sources)?,
        };
        let seconds_advected = start.elapsed().as_secs_f64();
        let normals = s_new.vertex_normals();
        // The Jacobian's columns of the vertices a run holds are never read (their steps
        // are zero), so one evaluation along every normal serves every run.
        let initial = evaluator.evaluate(s_new, Some(&normals), &[])?;
        Ok(Self {
            s_new,
            seeds_len: seeds.len(),
            evaluator,
            normals,
            initial,
            seconds_advected,
        })
    }

    /// Minimises as [`optimise_volume_capped`] does with the same inputs, caps (`None`: no
    /// bound beyond [`VolumeConfig::max_offset`]) and configuration, with the same result.
    /// The report's [`VolumeReport::seconds_advected`] is the preparation's diagram of
    /// `S_adv`; its [`VolumeReport::seconds`] counts this call only.
    ///
    /// Fails on a configuration value out of range, and when `offset_caps` does not have one
    /// entry per vertex of `S_new` or an entry is NaN or negative, naming the vertex.
    pub fn optimise(
        &self,
        offset_caps: Option<&[f64]>,
        config: &VolumeConfig,
    ) -> Result<(TriMesh, VolumeReport), VolumeError> {
        let start = Instant::now();
        config.validate()?;
        if let Some(caps) = offset_caps {
            VolumeError::check_length(
                "offset caps (one per vertex of S_new)",
                self.s_new.vertex_count(),
                caps.len(),
            )?;
            if let Some(vertex) = caps.iter().position(|c| c.is_nan() || *c < 0.0) {
                return Err(VolumeError::BadOffsetCap {
                    vertex,
                    value: caps[vertex],
                });
            }
        }
        let (s_new, evaluator) = (self.s_new, &self.evaluator);
        let geometry = Geometry::of(s_new, &self.normals, offset_caps, config.max_offset);
        // The directions vertices move in: a fixed vertex's is zero, so that neither the
        // local nor the global offset moves it.
        let normals: Vec<DVec3> = self
            .normals
            .iter()
            .zip(&geometry.fixed)
            .map(|(&n, &fixed)| if fixed { DVec3::ZERO } else { n })
            .collect();
        let mu = config.smoothing;
        let n = s_new.vertex_count();
        let x0 = s_new.positions();

        let mut mesh = s_new.clone();
        let mut d = vec![0.0; n];
        let mut ev = self.initial.clone();
        let mut evaluations = 1;
        let before = VolumeFigures::of(&ev);
        let objective_before = before.sum_of_squares;
        let mut objective = objective_before;
        let mut iterations = 0;
        let mut linear_iterations = 0;
        let target_rms = config.relative_tolerance * before.rms;
        let mut stop = StopReason::IterationLimit;
        let mut trial = s_new.clone();
        let mut step = vec![0.0; n];
        let mut d_try = vec![0.0; n];
        for _ in 0..config.max_iterations {
            if ev.volumes.rms() <= target_rms {
                stop = StopReason::Converged;
                break;
            }
            let jacobian = &ev
                .jacobian
                .as_ref()
                .expect("evaluated with the Jacobian")
                .rows;
            linear_iterations += gauss_newton_step(
                jacobian,
                &ev.volumes.volumes,
                &d,
                &geometry,
                mu,
                config,
                &mut step,
            );
            let ratio = step
                .iter()
                .zip(&geometry.edge_length)
                .filter(|(_, h)| **h > 0.0)
                .map(|(s, h)| s.abs() / (config.max_step * h))
                .fold(0.0, f64::max);
            if ratio > 1.0 {
                step.iter_mut().for_each(|s| *s /= ratio);
            }
            let predicted = predicted_decrease(
                jacobian,
                &ev.volumes.volumes,
                &d,
                &step,
                &geometry,
                mu,
                objective,
            );
            if predicted <= config.min_relative_decrease * objective {
                stop = StopReason::Stationary;
                break;
            }
            let mut t = 1.0;
            let mut accepted = false;
            let mut progress = 0.0;
            for _ in 0..=config.max_halvings {
                for k in 0..n {
                    let limit = geometry.offset_limit[k];
                    d_try[k] = (d[k] + t * step[k]).clamp(-limit, limit);
                }
                place(&mut trial, x0, &normals, &d_try, 0.0);
                // Each vertex's nearest seed on the unmoved S_new starts its search.
                let ev_try =
                    evaluator.evaluate(&trial, Some(&normals), &self.initial.nearest_seeds)?;
                evaluations += 1;
                let objective_try = ev_try.volumes.sum_of_squares() + mu * geometry.energy(&d_try);
                if objective_try < objective {
                    progress = (objective - objective_try) / objective;
                    std::mem::swap(&mut d, &mut d_try);
                    std::mem::swap(&mut mesh, &mut trial);
                    ev = ev_try;
                    objective = objective_try;
                    accepted = true;
                    break;
                }
                t *= 0.5;
            }
            if !accepted {
                stop = StopReason::Stalled;
                break;
            }
            iterations += 1;
            if progress < config.min_relative_progress && ev.volumes.rms() > target_rms {
                stop = StopReason::SlowProgress;
                break;
            }
        }
        if stop == StopReason::IterationLimit && ev.volumes.rms() <= target_rms {
            stop = StopReason::Converged;
        }
        let after = VolumeFigures::of(&ev);
        let (max_offset, max_relative_offset) =
            d.iter()
                .zip(&geometry.edge_length)
                .fold((0.0f64, 0.0f64), |(a, r), (dk, h)| {
                    let rel = if *h > 0.0 { dk.abs() / h } else { 0.0 };
                    (a.max(dk.abs()), r.max(rel))
                });
        let global = match config.target_volume {
            Some(target) => {
                // A vertex whose cap binds takes no global offset: it moves no farther than
                // its cap.
                let global_normals: Vec<DVec3> = normals
                    .iter()
                    .zip(&geometry.capped)
                    .map(|(&n, &capped)| if capped { DVec3::ZERO } else { n })
                    .collect();
                let (offset, newton_iterations) =
                    global_offset(&mesh, &global_normals, target, evaluator.origin());
                let volume_before = mesh.signed_volume();
                for (k, p) in mesh.positions_mut().iter_mut().enumerate() {
                    let global = if geometry.capped[k] { 0.0 } else { offset };
                    *p = x0[k] + (d[k] + global) * normals[k];
                }
                Some(GlobalVolumeReport {
                    target_volume: target,
                    offset,
                    volume_before,
                    volume_after: mesh.signed_volume(),
                    newton_iterations,
                })
            }
            None => None,
        };
        let report = VolumeReport {
            cells: self.seeds_len,
            vertices: n,
            fixed_vertices: geometry.fixed.iter().filter(|f| **f).count(),
            iterations,
            evaluations,
            linear_iterations,
            stop,
            volume_adv: ev.volumes.volume_adv,
            before,
            after,
            objective_before,
            objective_after: objective,
            max_offset,
            max_relative_offset,
            global,
            seconds_advected: self.seconds_advected,
            seconds: start.elapsed().as_secs_f64(),
        };
        Ok((mesh, report))
    }
}

/// Sets `mesh`'s positions to `x⁰_k + (d_k + offset) n_k`.
fn place(mesh: &mut TriMesh, x0: &[DVec3], normals: &[DVec3], d: &[f64], offset: f64) {
    for (k, p) in mesh.positions_mut().iter_mut().enumerate() {
        *p = x0[k] + (d[k] + offset) * normals[k];
    }
}

/// What the optimiser needs of the input `S_new`: its edges with their smoothing weights, each
/// vertex's mean edge length, and which vertices are held fixed.
struct Geometry {
    /// Unique edges `(a, b)`, `a < b`, with weight `ā_ab²`.
    edges: Vec<(u32, u32, f64)>,
    /// Mean length of the edges at each vertex (0 without edges).
    edge_length: Vec<f64>,
    /// Per vertex: `Σ` of the weights of its edges (the Laplacian's diagonal).
    laplacian_diagonal: Vec<f64>,
    /// Per vertex, its edges in edge order (`incident[incident_offsets[k]..]`), each as its
    /// index in `edges` and whether the vertex is the edge's first end: what
    /// [`Self::add_laplacian`] adds at each vertex, in the order a pass over the edges adds it.
    incident: Vec<(u32, bool)>,
    incident_offsets: Vec<usize>,
    /// Vertices that do not move.
    fixed: Vec<bool>,
    /// Largest offset of each vertex: `max_offset` times its mean edge length, or its cap
    /// when smaller.
    offset_limit: Vec<f64>,
    /// Vertices whose cap is below `max_offset` times their mean edge length (and above 0):
    /// they take no global offset.
    capped: Vec<bool>,
}

impl Geometry {
    fn of(mesh: &TriMesh, normals: &[DVec3], offset_caps: Option<&[f64]>, max_offset: f64) -> Self {
        let n = mesh.vertex_count();
        let mut area = vec![0.0; n];
        let mut keys: Vec<(u32, u32)> = Vec::with_capacity(3 * mesh.triangle_count());
        for (t, tri) in mesh.triangles().iter().enumerate() {
            let [p, q, r] = mesh.triangle_corners(t);
            let share = 0.5 * (q - p).cross(r - p).length() / 3.0;
            for k in 0..3 {
                area[tri[k] as usize] += share;
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                if a != b {
                    keys.push((a.min(b), a.max(b)));
                }
            }
        }
        keys.sort_unstable();
        keys.dedup();
        let positions = mesh.positions();
        let mut length_sum = vec![0.0; n];
        let mut degree = vec![0u32; n];
        let mut laplacian_diagonal = vec![0.0; n];
        let edges: Vec<(u32, u32, f64)> = keys
            .iter()
            .map(|&(a, b)| {
                let (ia, ib) = (a as usize, b as usize);
                let l = positions[ia].distance(positions[ib]);
                length_sum[ia] += l;
                length_sum[ib] += l;
                degree[ia] += 1;
                degree[ib] += 1;
                let mean = 0.5 * (area[ia] + area[ib]);
                let w = mean * mean;
                laplacian_diagonal[ia] += w;
                laplacian_diagonal[ib] += w;
                (a, b, w)
            })
            .collect();
        let mut incident_offsets = vec![0usize; n + 1];
        for &(a, b, _) in &edges {
            incident_offsets[a as usize + 1] += 1;
            incident_offsets[b as usize + 1] += 1;
        }
        for k in 0..n {
            incident_offsets[k + 1] += incident_offsets[k];
        }
        let mut fill = incident_offsets.clone();
        let mut incident = vec![(0u32, false); incident_offsets[n]];
        for (e, &(a, b, _)) in edges.iter().enumerate() {
            for (v, first) in [(a, true), (b, false)] {
                let slot = &mut fill[v as usize];
                incident[*slot] = (e as u32, first);
                *slot += 1;
            }
        }
        let edge_length: Vec<f64> = (0..n)
            .map(|k| {
                if degree[k] > 0 {
                    length_sum[k] / f64::from(degree[k])
                } else {
                    0.0
                }
            })
            .collect();
        let cap = |k: usize| offset_caps.map_or(f64::INFINITY, |caps| caps[k]);
        let fixed = (0..n)
            .map(|k| {
                normals[k] == DVec3::ZERO
                    || edge_length[k].is_nan()
                    || edge_length[k] <= 0.0
                    || cap(k) == 0.0
            })
            .collect();
        let offset_limit = (0..n)
            .map(|k| (max_offset * edge_length[k]).min(cap(k)))
            .collect();
        let capped = (0..n)
            .map(|k| cap(k) < max_offset * edge_length[k])
            .collect();
        Self {
            edges,
            edge_length,
            laplacian_diagonal,
            incident,
            incident_offsets,
            fixed,
            offset_limit,
            capped,
        }
    }

    /// `Σ_e w_e (d_a − d_b)²`.
    fn energy(&self, d: &[f64]) -> f64 {
        self.edges
            .iter()
            .map(|&(a, b, w)| {
                let g = d[a as usize] - d[b as usize];
                w * g * g
            })
            .sum()
    }

    /// `y += μ L x`: at each vertex, the terms of its edges in edge order (the sums a
    /// sequential pass over the edges makes), vertices in parallel.
    fn add_laplacian(&self, mu: f64, x: &[f64], y: &mut [f64]) {
        if mu == 0.0 {
            return;
        }
        y.par_chunks_mut(VECTOR_BLOCK)
            .enumerate()
            .for_each(|(block, ys)| {
                for (m, yk) in ys.iter_mut().enumerate() {
                    let k = block * VECTOR_BLOCK + m;
                    let range = self.incident_offsets[k]..self.incident_offsets[k + 1];
                    for &(e, first) in &self.incident[range] {
                        let (a, b, w) = self.edges[e as usize];
                        let g = mu * w * (x[a as usize] - x[b as usize]);
                        if first {
                            *yk += g;
                        } else {
                            *yk -= g;
                        }
                    }
                }
            });
    }
}

/// `E(d) − m(Δ)`, the decrease of the objective the Gauss–Newton model
/// `m(Δ) = |V + JΔ|² + μ (d + Δ)ᵀ L (d + Δ)` predicts for the step `Δ`.
fn predicted_decrease(
    jacobian: &SparseRows,
    volumes: &[f64],
    d: &[f64],
    step: &[f64],
    geometry: &Geometry,
    mu: f64,
    objective: f64,
) -> f64 {
    let mut change = vec![0.0; volumes.len()];
    jacobian.multiply(step, &mut change);
    let residual: f64 = volumes
        .iter()
        .zip(&change)
        .map(|(v, c)| (v + c) * (v + c))
        .sum();
    let moved: Vec<f64> = d.iter().zip(step).map(|(a, b)| a + b).collect();
    objective - (residual + mu * geometry.energy(&moved))
}

/// Solves `(JᵀJ + μL) Δ = −(JᵀV + μ L d)` over the moving vertices by Jacobi-preconditioned
/// conjugate gradients (fixed vertices keep `Δ = 0`); returns the iterations used.
fn gauss_newton_step(
    jacobian: &SparseRows,
    volumes: &[f64],
    d: &[f64],
    geometry: &Geometry,
    mu: f64,
    config: &VolumeConfig,
    step: &mut [f64],
) -> u32 {
    let n = step.len();
    let transpose = jacobian.transpose();
    let rows = jacobian.row_count();
    let mut diagonal = vec![0.0; n];
    for (k, dk) in diagonal.iter_mut().enumerate() {
        *dk =
            transpose.row(k).map(|(_, v)| v * v).sum::<f64>() + mu * geometry.laplacian_diagonal[k];
    }
    let active: Vec<bool> = (0..n)
        .map(|k| !geometry.fixed[k] && diagonal[k] > 0.0)
        .collect();
    let mut scratch = vec![0.0; rows];
    // y = A x, masked.
    let apply = |x: &[f64], y: &mut [f64], scratch: &mut [f64]| {
        jacobian.multiply(x, scratch);
        transpose.multiply(scratch, y);
        geometry.add_laplacian(mu, x, y);
        y.par_chunks_mut(VECTOR_BLOCK)
            .zip(active.par_chunks(VECTOR_BLOCK))
            .for_each(|(ys, act)| {
                for (yk, &on) in ys.iter_mut().zip(act) {
                    if !on {
                        *yk = 0.0;
                    }
                }
            });
    };
    let mut b = vec![0.0; n];
    transpose.multiply(volumes, &mut b);
    geometry.add_laplacian(mu, d, &mut b);
    for k in 0..n {
        b[k] = if active[k] { -b[k] } else { 0.0 };
    }
    step.iter_mut().for_each(|s| *s = 0.0);
    let dot = |u: &[f64], v: &[f64]| u.iter().zip(v).map(|(a, b)| a * b).sum::<f64>();
    let b_norm = dot(&b, &b).sqrt();
    if b_norm == 0.0 {
        return 0;
    }
    // Element by element (in parallel blocks); the dot products stay sequential sums in
    // vertex order, so the bits do not depend on the number of threads.
    let precondition = |r: &[f64], z: &mut [f64]| {
        z.par_chunks_mut(VECTOR_BLOCK)
            .enumerate()
            .for_each(|(block, zs)| {
                let first = block * VECTOR_BLOCK;
                for (m, zk) in zs.iter_mut().enumerate() {
                    let k = first + m;
                    *zk = if active[k] { r[k] / diagonal[k] } else { 0.0 };
                }
            });
    };
    let mut r = b.clone();
    let mut z = vec![0.0; n];
    precondition(&r, &mut z);
    let mut p = z.clone();
    let mut rz = dot(&r, &z);
    let mut ap = vec![0.0; n];
    let mut iterations = 0;
    while iterations < config.linear_max_iterations {
        apply(&p, &mut ap, &mut scratch);
        let pap = dot(&p, &ap);
        if pap.is_nan() || pap <= 0.0 {
            break;
        }
        let alpha = rz / pap;
        step.par_chunks_mut(VECTOR_BLOCK)
            .zip(r.par_chunks_mut(VECTOR_BLOCK))
            .zip(p.par_chunks(VECTOR_BLOCK).zip(ap.par_chunks(VECTOR_BLOCK)))
            .for_each(|((steps, rs), (ps, aps))| {
                for k in 0..steps.len() {
                    steps[k] += alpha * ps[k];
                    rs[k] -= alpha * aps[k];
                }
            });
        iterations += 1;
        if dot(&r, &r).sqrt() <= config.linear_tolerance * b_norm {
            break;
        }
        precondition(&r, &mut z);
        let rz_next = dot(&r, &z);
        let beta = rz_next / rz;
        rz = rz_next;
        p.par_chunks_mut(VECTOR_BLOCK)
            .zip(z.par_chunks(VECTOR_BLOCK))
            .for_each(|(ps, zs)| {
                for (pk, &zk) in ps.iter_mut().zip(zs) {
                    *pk = zk + beta * *pk;
                }
            });
    }
    iterations
}

/// The uniform offset `c` with `V(x + c n) = target` (Newton, exact derivative), and the
/// iterations used. Volumes are taken about `origin` for conditioning.
fn global_offset(mesh: &TriMesh, normals: &[DVec3], target: f64, origin: DVec3) -> (f64, u32) {
    let base: Vec<DVec3> = mesh.positions().iter().map(|&p| p - origin).collect();
    let triangles = mesh.triangles();
    let mut c = 0.0;
    let mut iterations = 0;
    while iterations < GLOBAL_NEWTON_ITERATIONS {
        let at = |k: u32| base[k as usize] + c * normals[k as usize];
        let mut volume = 0.0;
        let mut slope = 0.0;
        for &[a, b, cc] in triangles {
            let (pa, pb, pc) = (at(a), at(b), at(cc));
            volume += pa.dot(pb.cross(pc));
            slope += normals[a as usize].dot(pb.cross(pc))
                + normals[b as usize].dot(pc.cross(pa))
                + normals[cc as usize].dot(pa.cross(pb));
        }
        volume /= 6.0;
        slope /= 6.0;
        let residual = volume - target;
        if residual.abs() <= GLOBAL_RELATIVE_TOLERANCE * target.abs()
            || slope.is_nan()
            || slope <= 0.0
        {
            break;
        }
        c -= residual / slope;
        iterations += 1;
    }
    (c, iterations)
}
