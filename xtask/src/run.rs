//! `cargo xtask run`: one scenario from its initial surface to its last step, with a progress
//! bar, writing glTF frames and sequence, `metrics.csv`, volume plots and `summary.json`.
//!
//! With every frame the run also writes `metrics.csv` (the rows so far) and `checkpoint.ron`
//! (the scenario, the tracker's [`Checkpoint`], the surface and the rows, floats in RON's
//! round-trip form), each atomically. `--resume` goes on from that checkpoint: the sequence
//! is rebuilt from the frame files, and every output except the wall times is the one an
//! uninterrupted run writes, bit for bit. A finished run can be extended the same way, with a
//! larger `--steps`.

use std::fmt::{self, Write as _};
use std::io::IsTerminal as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use glam::DVec3;
use indicatif::{ProgressBar, ProgressStyle};
use meniscus_cvt::Dimension;
use meniscus_io::gltf::write_frame_glb;
use meniscus_io::{FrameInfo, GltfConfig, GltfSequenceWriter};
use meniscus_mesh::TriMesh;
use meniscus_mesh::quality::QualityReport;
use meniscus_pipeline::{Checkpoint, FrontTracker, PhaseTimings, StepReport};
use serde::{Deserialize, Serialize};

use crate::plot::{Panel, Series, write_figure};
use crate::scenario::{self, Scenario};
use crate::{Args, workspace_root};

/// The quality figures of a state that `metrics.csv` records (from a [`QualityReport`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RowQuality {
    /// Smallest triangle angle, in degrees.
    pub min_angle_deg: f64,
    /// Largest triangle angle, in degrees.
    pub max_angle_deg: f64,
    /// Mean over the triangles of their smallest angle, in degrees.
    pub mean_min_angle_deg: f64,
    /// Smallest radius ratio.
    pub min_radius_ratio: f64,
    /// Mean radius ratio.
    pub mean_radius_ratio: f64,
}

impl From<&QualityReport> for RowQuality {
    fn from(q: &QualityReport) -> Self {
        Self {
            min_angle_deg: q.min_angle_deg,
            max_angle_deg: q.max_angle_deg,
            mean_min_angle_deg: q.mean_min_angle_deg,
            min_radius_ratio: q.min_radius_ratio,
            mean_radius_ratio: q.mean_radius_ratio,
        }
    }
}

/// One row of `metrics.csv` (serde: the checkpoint keeps the rows at full precision).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MetricsRow {
    /// Step index (0 for the initial surface).
    pub step: u64,
    /// Simulation time.
    pub time: f64,
    /// Vertex count.
    pub vertices: usize,
    /// Triangle count.
    pub triangles: usize,
    /// Enclosed volume.
    pub volume: f64,
    /// Volume change against the initial polyhedral volume, in percent.
    pub volume_change_pct: f64,
    /// Surface area.
    pub area: f64,
    /// Triangle quality.
    pub quality: RowQuality,
    /// Wall time of the step, in seconds.
    pub step_seconds: f64,
    /// Wall time per phase.
    pub timings: PhaseTimings,
    /// Volume after advection and after the dual (before volume optimisation).
    pub volume_advected: f64,
    /// Volume of the dual, before volume optimisation.
    pub volume_remeshed: f64,
    /// RVD evaluations of the CVT.
    pub rvd_evaluations: usize,
    /// Seeds inserted by the ball-property repair.
    pub seeds_inserted: usize,
    /// The volume the volume stage aimed at (NaN without one).
    pub volume_target: f64,
    /// The field's flux integrated over the step (NaN when not computed).
    pub flux_change: f64,
    /// Smallest angle and mean radius ratio of the dual before volume optimisation (NaN
    /// when the step did not remesh).
    pub remeshed_min_angle_deg: f64,
    /// See [`MetricsRow::remeshed_min_angle_deg`].
    pub remeshed_mean_radius_ratio: f64,
    /// Extra CVT rounds the quality guard ran.
    pub guard_rounds: usize,
    /// The sampling's shortest target edge, relative to the reference length (NaN when the
    /// step did not remesh).
    pub min_size_factor: f64,
    /// Remeshing attempts the step refused or failed before the kept one
    /// ([`meniscus_pipeline::RemeshRetry`]).
    pub retries: usize,
    /// The anisotropy factor `s` of the kept remeshing (0 for an isotropic one, NaN when the
    /// step did not remesh): a retry of an anisotropic remeshing may weaken it.
    pub anisotropy_factor: f64,
    /// Whether every remeshing attempt failed and the step kept the advected surface
    /// ([`meniscus_pipeline::LastResort::KeepAdvected`]).
    #[serde(default)]
    pub kept_advected: bool,
    /// Vertices whose motion the collision hold cut ([`meniscus_pipeline::CollisionHold`];
    /// 0 without it).
    #[serde(default)]
    pub held_vertices: usize,
    /// Edges of the kept advected surface collapsed
    /// ([`meniscus_pipeline::RemeshRetry::kept_collapses`]; 0 otherwise).
    #[serde(default)]
    pub kept_collapses: usize,
    /// Edges of the kept advected surface flipped
    /// ([`meniscus_pipeline::RemeshRetry::kept_flips`]; 0 otherwise).
    #[serde(default)]
    pub kept_flips: usize,
    /// Smoothing moves of the kept advected surface
    /// ([`meniscus_pipeline::RemeshRetry::kept_smoothing`]; 0 otherwise).
    #[serde(default)]
    pub kept_smoothing_moves: usize,
}

const CSV_HEADER: &str = "step,time,vertices,triangles,volume,volume_change_pct,area,min_angle_deg,\
mean_radius_ratio,min_radius_ratio,max_angle_deg,mean_min_angle_deg,step_seconds,\
volume_advected,volume_remeshed,rvd_evaluations,seeds_inserted,t_advect,t_sampling,t_prepare,t_cvt,\
t_conformation,t_dual,t_volume,t_measure,volume_target,flux_change,t_flux,remeshed_min_angle_deg,\
remeshed_mean_radius_ratio,guard_rounds,min_size_factor,retries,anisotropy_factor,t_acceptance,t_retried,\
kept_advected,held_vertices,kept_collapses,kept_flips,kept_smoothing_moves,t_keep";

impl MetricsRow {
    fn initial(mesh: &TriMesh, time: f64) -> Self {
        Self {
            step: 0,
            time,
            vertices: mesh.vertex_count(),
            triangles: mesh.triangle_count(),
            volume: mesh.signed_volume(),
            volume_change_pct: 0.0,
            area: mesh.area(),
            quality: RowQuality::from(&QualityReport::of(mesh)),
            step_seconds: 0.0,
            timings: PhaseTimings::default(),
            volume_advected: mesh.signed_volume(),
            volume_remeshed: mesh.signed_volume(),
            rvd_evaluations: 0,
            seeds_inserted: 0,
            volume_target: f64::NAN,
            flux_change: f64::NAN,
            remeshed_min_angle_deg: f64::NAN,
            remeshed_mean_radius_ratio: f64::NAN,
            guard_rounds: 0,
            min_size_factor: f64::NAN,
            retries: 0,
            anisotropy_factor: f64::NAN,
            kept_advected: false,
            held_vertices: 0,
            kept_collapses: 0,
            kept_flips: 0,
            kept_smoothing_moves: 0,
        }
    }

    fn from_report(report: &StepReport) -> Self {
        Self {
            step: report.step,
            time: report.time,
            vertices: report.vertices,
            triangles: report.triangles,
            volume: report.volume,
            volume_change_pct: report.volume_change_pct,
            area: report.area,
            quality: RowQuality::from(&report.quality),
            step_seconds: report.timings.total(),
            timings: report.timings.clone(),
            volume_advected: report.volumes.advected,
            volume_remeshed: report.volumes.remeshed,
            rvd_evaluations: report.remesh.as_ref().map_or(0, |r| r.cvt.rvd_evaluations),
            seeds_inserted: report
                .remesh
                .as_ref()
                .map_or(0, |r| r.conformation.inserted.total()),
            volume_target: report.volumes.target.unwrap_or(f64::NAN),
            flux_change: report.volumes.flux.as_ref().map_or(f64::NAN, |f| f.change),
            remeshed_min_angle_deg: report
                .quality_remeshed
                .as_ref()
                .map_or(f64::NAN, |q| q.min_angle_deg),
            remeshed_mean_radius_ratio: report
                .quality_remeshed
                .as_ref()
                .map_or(f64::NAN, |q| q.mean_radius_ratio),
            guard_rounds: report.remesh.as_ref().map_or(0, |r| r.guard_rounds.len()),
            min_size_factor: report
                .sampling
                .as_ref()
                .map_or(f64::NAN, |s| s.min_size_factor),
            retries: report.retries.len(),
            anisotropy_factor: match report.dimension {
                None => f64::NAN,
                Some(Dimension::Isotropic) => 0.0,
                Some(Dimension::Anisotropic { factor, .. }) => factor,
            },
            kept_advected: report.kept_advected,
            held_vertices: report
                .collision_hold
                .as_ref()
                .map_or(0, |h| h.held_vertices),
            kept_collapses: report.kept_collapses.map_or(0, |c| c.collapses),
            kept_flips: report.kept_flips.map_or(0, |f| f.flips),
            kept_smoothing_moves: report.kept_smoothing.map_or(0, |s| s.moves),
        }
    }

    fn csv_line(&self, out: &mut String) {
        let q = &self.quality;
        let _ = writeln!(
            out,
            "{},{:.6},{},{},{:.12e},{:.6},{:.12e},{:.4},{:.6},{:.6},{:.4},{:.4},{:.6},{:.12e},{:.12e},{},{},\
             {:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.12e},{:.6e},{:.6},{:.4},{:.6},{},{:.4},{},{:.6},{:.6},{:.6},{},{},{},{},{},{:.6}",
            self.step,
            self.time,
            self.vertices,
            self.triangles,
            self.volume,
            self.volume_change_pct,
            self.area,
            q.min_angle_deg,
            q.mean_radius_ratio,
            q.min_radius_ratio,
            q.max_angle_deg,
            q.mean_min_angle_deg,
            self.step_seconds,
            self.volume_advected,
            self.volume_remeshed,
            self.rvd_evaluations,
            self.seeds_inserted,
            self.timings.advect,
            self.timings.sampling,
            self.timings.prepare,
            self.timings.cvt,
            self.timings.conformation,
            self.timings.dual,
            self.timings.volume,
            self.timings.measure,
            self.volume_target,
            self.flux_change,
            self.timings.flux,
            self.remeshed_min_angle_deg,
            self.remeshed_mean_radius_ratio,
            self.guard_rounds,
            self.min_size_factor,
            self.retries,
            self.anisotropy_factor,
            self.timings.acceptance,
            self.timings.retried,
            u8::from(self.kept_advected),
            self.held_vertices,
            self.kept_collapses,
            self.kept_flips,
            self.kept_smoothing_moves,
            self.timings.keep,
        );
    }
}

/// `summary.json`.
#[derive(Clone, Debug, Serialize)]
pub struct RunSummary {
    /// Scenario name.
    pub scenario: String,
    /// Steps taken.
    pub steps: u64,
    /// Simulation time at the end.
    pub final_time: f64,
    /// Polyhedral volume of the initial surface.
    pub initial_volume: f64,
    /// Volume change at the end, in percent.
    pub final_volume_change_pct: f64,
    /// Most negative volume change over the run, in percent.
    pub min_volume_change_pct: f64,
    /// Most positive volume change over the run, in percent.
    pub max_volume_change_pct: f64,
    /// Vertex count at the start.
    pub initial_vertices: usize,
    /// Vertex count at the end.
    pub final_vertices: usize,
    /// Smallest triangle angle over every step, in degrees.
    pub min_angle_deg_over_run: f64,
    /// Smallest mean radius ratio over every step.
    pub min_mean_radius_ratio_over_run: f64,
    /// Wall time of this invocation (stepping and writing; a resumed run counts from where it
    /// resumed), in seconds.
    pub wall_seconds: f64,
    /// Wall time spent inside tracker steps over the whole run (the steps before a resumption
    /// included), in seconds.
    pub step_seconds: f64,
    /// Rayon worker threads.
    pub threads: usize,
    /// Frames in `sequence.glb`.
    pub frames: usize,
}

/// Entry point of `cargo xtask run`.
pub fn command(args: &Args) -> Result<(), String> {
    let name = args
        .positional
        .first()
        .ok_or("run needs a scenario name or a .ron file")?;
    let path = scenario::resolve(name, &workspace_root().join("fixtures/scenarios"));
    let mut scenario = Scenario::load(&path).map_err(|e| e.to_string())?;
    if let Some(steps) = args.parsed::<u64>("steps")? {
        scenario.steps = steps.max(1);
    }
    let out = args
        .value("out")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace_root().join("out").join(&scenario.name));
    let threads = args.parsed::<usize>("threads")?.unwrap_or(0);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| e.to_string())?;
    let progress = if args.flag("quiet") {
        Progress::Silent
    } else if std::io::stderr().is_terminal() {
        Progress::Bar
    } else {
        Progress::Lines
    };
    let start = if args.flag("resume") {
        let file = out.join(CHECKPOINT_FILE);
        let resume = RunCheckpoint::read(&file, &scenario)?;
        if progress != Progress::Silent {
            eprintln!(
                "{}: resuming at step {} of {} from {}",
                scenario.name,
                resume.tracker.checkpoint().steps_taken,
                scenario.steps,
                file.display()
            );
        }
        Some(resume)
    } else {
        None
    };
    let summary = pool.install(|| run_scenario(&scenario, &path, &out, progress, start))?;
    println!(
        "{}: {} steps, volume change {:+.4} % (range {:+.4} .. {:+.4} %), {} -> {} vertices, \
         min angle {:.2} deg, {:.2} s on {} threads; wrote {}",
        summary.scenario,
        summary.steps,
        summary.final_volume_change_pct,
        summary.min_volume_change_pct,
        summary.max_volume_change_pct,
        summary.initial_vertices,
        summary.final_vertices,
        summary.min_angle_deg_over_run,
        summary.wall_seconds,
        summary.threads,
        out.display()
    );
    Ok(())
}

/// The checkpoint a run writes beside its frames.
const CHECKPOINT_FILE: &str = "checkpoint.ron";

/// `checkpoint.ron`: everything a run needs to go on from a step (see the module doc).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunCheckpoint {
    /// The scenario as run; a resumed run must have the same one, `steps` aside.
    scenario: Scenario,
    /// The tracker's state besides its surface and configuration.
    tracker: Checkpoint,
    /// The surface's vertices.
    positions: Vec<[f64; 3]>,
    /// The surface's triangles.
    triangles: Vec<[u32; 3]>,
    /// One row per state so far, the initial one first.
    rows: Vec<MetricsRow>,
    /// Wall time inside tracker steps so far, in seconds.
    step_seconds: f64,
}

impl RunCheckpoint {
    pub(crate) fn of(
        scenario: &Scenario,
        tracker: &FrontTracker,
        rows: &[MetricsRow],
        step_seconds: f64,
    ) -> Self {
        let surface = tracker.surface();
        Self {
            scenario: scenario.clone(),
            tracker: tracker.checkpoint(),
            positions: stored_positions(surface),
            triangles: surface.triangles().to_vec(),
            rows: rows.to_vec(),
            step_seconds,
        }
    }

    pub(crate) fn write(&self, file: &Path) -> Result<(), String> {
        write_ron(file, self)
    }

    /// Reads `file` and checks it against `scenario` (the one about to run): the same
    /// settings, fewer steps taken than it asks for, and a consistent state.
    fn read(file: &Path, scenario: &Scenario) -> Result<Resume, String> {
        let checkpoint: RunCheckpoint = read_ron(file, "the checkpoint to resume from")?;
        checkpoint.resume(file, scenario)
    }

    /// Checks that the run it was written by had `scenario`'s settings, `steps` aside (read
    /// from `file`, which the error names).
    pub(crate) fn check_settings(&self, file: &Path, scenario: &Scenario) -> Result<(), String> {
        let at = |e: &dyn fmt::Display| format!("{}: {e}", file.display());
        let settings = |s: &Scenario| {
            let mut s = s.clone();
            s.steps = 0;
            ron::ser::to_string(&s).map_err(|e| at(&e))
        };
        if settings(&self.scenario)? != settings(scenario)? {
            return Err(at(&format_args!(
                "written by a run of other settings than scenario {:?}'s now; run without \
                 --resume, or into another --out",
                scenario.name
            )));
        }
        Ok(())
    }

    /// Steps taken by the run it was written by.
    pub(crate) fn steps_taken(&self) -> u64 {
        self.tracker.steps_taken
    }

    /// The rows so far, the initial state's first.
    pub(crate) fn rows(&self) -> &[MetricsRow] {
        &self.rows
    }

    /// The surface it holds (read from `file`, which errors name).
    pub(crate) fn surface(&self, file: &Path) -> Result<TriMesh, String> {
        stored_mesh(&self.positions, self.triangles.clone())
            .map_err(|e| format!("{}: surface: {e}", file.display()))
    }

    /// The run to go on with, after checking this checkpoint (read from `file`, which errors
    /// name) against `scenario`: the same settings, fewer steps taken than it asks for, and a
    /// consistent state.
    pub(crate) fn resume(self, file: &Path, scenario: &Scenario) -> Result<Resume, String> {
        let at = |e: &dyn fmt::Display| format!("{}: {e}", file.display());
        let checkpoint = self;
        checkpoint.check_settings(file, scenario)?;
        let taken = checkpoint.tracker.steps_taken;
        if taken >= scenario.steps {
            return Err(at(&format_args!(
                "the run is at step {taken} already; ask for more with --steps"
            )));
        }
        let consistent = checkpoint.rows.len() as u64 == taken + 1
            && checkpoint
                .rows
                .iter()
                .zip(0..)
                .all(|(row, k)| row.step == k);
        if !consistent {
            return Err(at(&format_args!(
                "{} rows of metrics for {taken} steps taken",
                checkpoint.rows.len()
            )));
        }
        let surface = checkpoint.surface(file)?;
        let tracker = FrontTracker::resume(surface, scenario.tracker.clone(), checkpoint.tracker)
            .map_err(|e| at(&e))?;
        Ok(Resume {
            tracker,
            rows: checkpoint.rows,
            step_seconds: checkpoint.step_seconds,
        })
    }
}

/// A surface's vertices as a checkpoint stores them.
pub(crate) fn stored_positions(mesh: &TriMesh) -> Vec<[f64; 3]> {
    mesh.positions().iter().map(|p| p.to_array()).collect()
}

/// The closed surface of stored vertices and triangles, checked ([`TriMesh::try_new`]).
pub(crate) fn stored_mesh(
    positions: &[[f64; 3]],
    triangles: Vec<[u32; 3]>,
) -> Result<TriMesh, meniscus_mesh::MeshError> {
    TriMesh::try_new(
        positions.iter().map(|&p| DVec3::from_array(p)).collect(),
        triangles,
    )
}

/// Writes `value` to `file` as RON (floats in their round-trip form), atomically.
pub(crate) fn write_ron(file: &Path, value: &impl Serialize) -> Result<(), String> {
    let text = ron::ser::to_string(value).map_err(|e| format!("{}: {e}", file.display()))?;
    meniscus_io::write_atomic(file, text.as_bytes()).map_err(|e| e.to_string())
}

/// Reads `file`, `what` it holds (for the error when it cannot be read), as RON; errors name
/// the file (and the line and column where it breaks off).
pub(crate) fn read_ron<T: serde::de::DeserializeOwned>(
    file: &Path,
    what: &str,
) -> Result<T, String> {
    let text = std::fs::read_to_string(file)
        .map_err(|e| format!("{}: cannot read {what} ({e})", file.display()))?;
    ron::from_str(&text).map_err(|e| format!("{}: {e}", file.display()))
}

/// A run to go on with: its tracker and what it measured so far.
pub struct Resume {
    tracker: FrontTracker,
    rows: Vec<MetricsRow>,
    step_seconds: f64,
}

impl Resume {
    /// The rows so far, the initial state's first.
    pub(crate) fn rows(&self) -> &[MetricsRow] {
        &self.rows
    }

    /// Steps taken so far.
    pub(crate) fn steps_taken(&self) -> u64 {
        self.rows.len() as u64 - 1
    }
}

/// The outcome of [`simulate`].
pub struct Simulation {
    /// One row per state, the initial one first.
    pub rows: Vec<MetricsRow>,
    /// The initial surface.
    pub initial_surface: TriMesh,
    /// Polyhedral volume of the initial surface.
    pub initial_volume: f64,
    /// Wall time inside tracker steps, in seconds.
    pub step_seconds: f64,
}

/// How [`simulate`] shows its progress, on stderr.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Progress {
    /// Not at all.
    Silent,
    /// A progress bar (for a terminal).
    Bar,
    /// A plain line every twentieth of the steps (for a log: long runs redirected to a file
    /// show how far they are).
    Lines,
}

/// What [`simulate`] shows its observer after each state.
pub struct Observed<'a> {
    /// The tracker, holding the state just reached.
    pub tracker: &'a FrontTracker,
    /// The rows so far, the current state's last.
    pub rows: &'a [MetricsRow],
    /// Wall time inside tracker steps so far, in seconds.
    pub step_seconds: f64,
    /// Whether this is the run's last state.
    pub last: bool,
}

impl Observed<'_> {
    /// The current surface.
    pub fn surface(&self) -> &TriMesh {
        self.tracker.surface()
    }

    /// The current state's row.
    pub fn row(&self) -> &MetricsRow {
        self.rows
            .last()
            .expect("simulate observes after pushing a row")
    }
}

/// Runs `scenario` (read from `path`) step by step, from its initial surface or from `start`,
/// showing `progress`, calling `observe` with the initial surface (not when resuming) and
/// after every step.
pub fn simulate(
    scenario: &Scenario,
    path: &Path,
    progress: Progress,
    start: Option<Resume>,
    mut observe: impl FnMut(&Observed<'_>) -> Result<(), String>,
) -> Result<Simulation, String> {
    let surface = scenario.initial_surface(path).map_err(|e| e.to_string())?;
    let field = scenario
        .field
        .build()
        .map_err(|e| format!("{}: field: {e}", path.display()))?;
    let (mut tracker, mut rows, mut step_seconds) = match start {
        Some(Resume {
            tracker,
            rows,
            step_seconds,
        }) => (tracker, rows, step_seconds),
        None => {
            let tracker = FrontTracker::new(surface.clone(), scenario.tracker.clone())
                .map_err(|e| e.to_string())?;
            let rows = vec![MetricsRow::initial(tracker.surface(), scenario.start_time)];
            observe(&Observed {
                tracker: &tracker,
                rows: &rows,
                step_seconds: 0.0,
                last: false,
            })?;
            (tracker, rows, 0.0)
        }
    };
    let first = tracker.checkpoint().steps_taken;

    let bar = if progress == Progress::Bar {
        ProgressBar::new(scenario.steps)
    } else {
        ProgressBar::hidden()
    };
    bar.set_position(first);
    let started = Instant::now();
    let line_every = (scenario.steps / 20).max(1);
    bar.set_style(
        ProgressStyle::with_template(
            "{prefix} [{bar:40}] step {pos}/{len} {msg} elapsed {elapsed} ETA {eta}",
        )
        .map_err(|e| e.to_string())?
        .progress_chars("=> "),
    );
    bar.set_prefix(scenario.name.clone());
    for k in first..scenario.steps {
        // Times from the step index, not by accumulation, so t = T lands exactly.
        let t = scenario.start_time + k as f64 * scenario.dt;
        let report = tracker
            .step(field.as_ref(), t, scenario.dt)
            .map_err(|e| e.to_string())?;
        step_seconds += report.timings.total();
        rows.push(MetricsRow::from_report(&report));
        observe(&Observed {
            tracker: &tracker,
            rows: &rows,
            step_seconds,
            last: k + 1 == scenario.steps,
        })?;
        let row = rows.last().expect("pushed above");
        bar.set_message(format!(
            "t={:.3} V{:+.4}% {} vertices",
            row.time, row.volume_change_pct, row.vertices
        ));
        bar.inc(1);
        if progress == Progress::Lines && ((k + 1) % line_every == 0 || k + 1 == scenario.steps) {
            eprintln!(
                "  {}: step {}/{}, t = {:.3}, volume change {:+.4} %, {} vertices, {:.0} s",
                scenario.name,
                k + 1,
                scenario.steps,
                row.time,
                row.volume_change_pct,
                row.vertices,
                started.elapsed().as_secs_f64()
            );
        }
    }
    bar.finish_and_clear();
    Ok(Simulation {
        rows,
        initial_surface: surface,
        initial_volume: tracker.initial_volume(),
        step_seconds,
    })
}

/// The file of the frame of step `step`.
fn frame_file(frames_dir: &Path, step: u64) -> PathBuf {
    frames_dir.join(format!("frame_{step:04}.glb"))
}

/// Runs `scenario` (read from `path`), from its initial surface or from `start`, and writes
/// every output into `out`.
pub fn run_scenario(
    scenario: &Scenario,
    path: &Path,
    out: &Path,
    progress: Progress,
    start: Option<Resume>,
) -> Result<RunSummary, String> {
    let started = Instant::now();
    let frames_dir = out.join("frames");
    std::fs::create_dir_all(&frames_dir).map_err(|e| format!("{}: {e}", frames_dir.display()))?;
    let gltf_config = GltfConfig {
        name: scenario.name.clone(),
        ..GltfConfig::default()
    };
    let mut sequence = GltfSequenceWriter::new(gltf_config.clone()).map_err(|e| e.to_string())?;
    let every = scenario.output.frame_every;
    if let Some(resume) = &start {
        // The frames an uninterrupted run would have pushed so far: every `every`-th step's
        // (a shorter run's last frame, off that cadence, is not one of them).
        for row in resume
            .rows
            .iter()
            .filter(|r| every > 0 && r.step % every == 0)
        {
            let file = frame_file(&frames_dir, row.step);
            let bytes = std::fs::read(&file).map_err(|e| format!("{}: {e}", file.display()))?;
            sequence
                .push_frame_glb(&bytes)
                .map_err(|e| format!("{}: {e}", file.display()))?;
        }
    }
    let checkpoint_file = out.join(CHECKPOINT_FILE);
    let simulation = simulate(scenario, path, progress, start, |state| {
        let (mesh, row) = (state.surface(), state.row());
        if every == 0 || (row.step % every != 0 && !state.last) {
            return Ok(());
        }
        let info = FrameInfo::new(row.step, row.time)
            .with_extra("volume_change_pct", row.volume_change_pct)
            .with_extra("vertices", row.vertices as u64);
        let file = frame_file(&frames_dir, row.step);
        write_frame_glb(&file, mesh, &info, &gltf_config).map_err(|e| e.to_string())?;
        sequence.push_frame(mesh, info).map_err(|e| e.to_string())?;
        write_metrics(out, state.rows)?;
        RunCheckpoint::of(scenario, state.tracker, state.rows, state.step_seconds)
            .write(&checkpoint_file)
    })?;
    let sequence_frames = sequence.frame_count();
    if every > 0 {
        sequence
            .finish(out.join("sequence.glb"))
            .map_err(|e| e.to_string())?;
    }
    let rows = &simulation.rows;
    write_metrics(out, rows)?;
    write_volume_plot(out, scenario, rows)?;

    let summary = RunSummary {
        scenario: scenario.name.clone(),
        steps: scenario.steps,
        final_time: rows.last().map_or(scenario.start_time, |r| r.time),
        initial_volume: simulation.initial_volume,
        final_volume_change_pct: rows.last().map_or(0.0, |r| r.volume_change_pct),
        min_volume_change_pct: rows
            .iter()
            .map(|r| r.volume_change_pct)
            .fold(f64::INFINITY, f64::min),
        max_volume_change_pct: rows
            .iter()
            .map(|r| r.volume_change_pct)
            .fold(f64::NEG_INFINITY, f64::max),
        initial_vertices: rows[0].vertices,
        final_vertices: rows.last().map_or(0, |r| r.vertices),
        min_angle_deg_over_run: rows
            .iter()
            .map(|r| r.quality.min_angle_deg)
            .fold(f64::INFINITY, f64::min),
        min_mean_radius_ratio_over_run: rows
            .iter()
            .map(|r| r.quality.mean_radius_ratio)
            .fold(f64::INFINITY, f64::min),
        wall_seconds: started.elapsed().as_secs_f64(),
        step_seconds: simulation.step_seconds,
        threads: rayon::current_num_threads(),
        frames: sequence_frames,
    };
    let json = serde_json::to_string_pretty(&summary).map_err(|e| e.to_string())?;
    meniscus_io::write_atomic(out.join("summary.json"), json.as_bytes())
        .map_err(|e| e.to_string())?;
    Ok(summary)
}

pub fn write_metrics(out: &Path, rows: &[MetricsRow]) -> Result<(), String> {
    let mut csv = String::with_capacity(128 * (rows.len() + 1));
    csv.push_str(CSV_HEADER);
    csv.push('\n');
    for row in rows {
        row.csv_line(&mut csv);
    }
    meniscus_io::write_atomic(out.join("metrics.csv"), csv.as_bytes()).map_err(|e| e.to_string())
}

/// `volume.svg` and `volume.png`: [`volume_panels`].
fn write_volume_plot(out: &Path, scenario: &Scenario, rows: &[MetricsRow]) -> Result<(), String> {
    write_figure(out, "volume", &volume_panels(scenario, rows))
}

/// Volume change and vertex count over time, with El Topo's curve beside ours when the
/// reference folder holds one for this scenario.
pub fn volume_panels(scenario: &Scenario, rows: &[MetricsRow]) -> [Panel; 2] {
    let mut volume = vec![Series {
        label: "meniscus".into(),
        points: rows.iter().map(|r| (r.time, r.volume_change_pct)).collect(),
    }];
    let mut vertices = vec![Series {
        label: "meniscus".into(),
        points: rows.iter().map(|r| (r.time, r.vertices as f64)).collect(),
    }];
    if let Some(reference) = scenario.reference.as_deref().and_then(load_reference) {
        volume.push(Series {
            label: "El Topo".into(),
            points: reference.volume_change_pct,
        });
        vertices.push(Series {
            label: "El Topo".into(),
            points: reference.vertices,
        });
    }
    [
        Panel {
            title: format!("{}: volume change", scenario.name),
            x_label: "time".into(),
            y_label: "volume change (%)".into(),
            series: volume,
        },
        Panel {
            title: format!("{}: vertex count", scenario.name),
            x_label: "time".into(),
            y_label: "vertices".into(),
            series: vertices,
        },
    ]
}

/// El Topo's per-step figures: (time, volume change %) and (time, vertices).
pub struct ReferenceCurves {
    /// Volume change in percent over time.
    pub volume_change_pct: Vec<(f64, f64)>,
    /// Vertex count over time.
    pub vertices: Vec<(f64, f64)>,
}

/// Reads `../shared/reference/<file>` beside the workspace; `None` when it is absent or
/// unreadable (a user's clone has no `../shared`).
pub fn load_reference(file: &str) -> Option<ReferenceCurves> {
    let path = workspace_root().join("../shared/reference").join(file);
    let text = std::fs::read_to_string(path).ok()?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next()?.split(',').collect();
    let column = |name: &str| header.iter().position(|h| *h == name);
    let (time, vertices, change) = (
        column("time")?,
        column("vertices")?,
        column("volume_change_pct")?,
    );
    let mut curves = ReferenceCurves {
        volume_change_pct: Vec::new(),
        vertices: Vec::new(),
    };
    for line in lines {
        let cells: Vec<&str> = line.split(',').collect();
        let get = |i: usize| cells.get(i).and_then(|c| c.trim().parse::<f64>().ok());
        if let (Some(t), Some(v), Some(dv)) = (get(time), get(vertices), get(change)) {
            curves.volume_change_pct.push((t, dv));
            curves.vertices.push((t, v));
        }
    }
    Some(curves)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A coarse sphere in the Enright field: a few hundred vertices, remeshed every step.
    const SCENARIO: &str = "(
        name: \"resume-check\",
        surface: Sphere(center: (0.35, 0.35, 0.35), radius: 0.15, mean_edge: 0.03),
        field: Enright((period: 3.0, modulation: ElTopoSine)),
        dt: 0.05,
        steps: 6,
        tracker: (integrator: Rk4),
        output: (frame_every: 2),
    )";

    fn scenario(steps: u64) -> Scenario {
        let mut scenario = Scenario::parse(SCENARIO, Path::new("resume-check.ron")).unwrap();
        scenario.steps = steps;
        scenario
    }

    /// Runs `steps` steps into `out`, from its checkpoint when `resume`.
    fn run(out: &Path, steps: u64, resume: bool) -> Result<RunSummary, String> {
        let scenario = scenario(steps);
        let start = if resume {
            Some(RunCheckpoint::read(&out.join(CHECKPOINT_FILE), &scenario)?)
        } else {
            None
        };
        run_scenario(
            &scenario,
            Path::new("resume-check.ron"),
            out,
            Progress::Silent,
            start,
        )
    }

    /// `metrics.csv` without its wall-time columns.
    fn untimed_metrics(out: &Path) -> Vec<Vec<String>> {
        let text = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let timed = |c: &str| c == "step_seconds" || c.starts_with("t_");
        std::iter::once(header.join(","))
            .chain(lines.map(str::to_owned))
            .map(|line| {
                line.split(',')
                    .zip(&header)
                    .filter(|(_, h)| !timed(h))
                    .map(|(v, _)| v.to_owned())
                    .collect()
            })
            .collect()
    }

    /// The checkpoint with its wall times zeroed.
    fn untimed_checkpoint(out: &Path) -> String {
        let text = std::fs::read_to_string(out.join(CHECKPOINT_FILE)).unwrap();
        let mut checkpoint: RunCheckpoint = ron::from_str(&text).unwrap();
        checkpoint.step_seconds = 0.0;
        for row in &mut checkpoint.rows {
            row.step_seconds = 0.0;
            row.timings = PhaseTimings::default();
        }
        ron::ser::to_string(&checkpoint).unwrap()
    }

    #[test]
    fn a_resumed_run_writes_what_an_uninterrupted_one_writes() {
        let (straight, resumed) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
        let (a, b) = (straight.path(), resumed.path());
        run(a, 6, false).unwrap();
        // Stopped at step 3, off the frame cadence (its last frame is not a sequence frame of
        // the longer run), then extended to 6.
        run(b, 3, false).unwrap();
        assert!(b.join("frames/frame_0003.glb").exists());
        let summary = run(b, 6, true).unwrap();
        assert_eq!((summary.steps, summary.frames), (6, 4));
        for file in [
            "sequence.glb",
            "frames/frame_0004.glb",
            "frames/frame_0006.glb",
        ] {
            let read = |dir: &Path| std::fs::read(dir.join(file)).unwrap();
            assert!(read(a) == read(b), "{file} differs");
        }
        assert_eq!(untimed_metrics(a), untimed_metrics(b));
        assert_eq!(untimed_metrics(a).len(), 8);
        assert_eq!(untimed_checkpoint(a), untimed_checkpoint(b));
    }

    #[test]
    fn resuming_refuses_what_it_cannot_go_on_from() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path();
        let file = out.join(CHECKPOINT_FILE);
        let refusal = |steps: u64| match RunCheckpoint::read(&file, &scenario(steps)) {
            Ok(_) => panic!("resumed"),
            Err(e) => e,
        };
        assert!(
            refusal(6).contains("cannot read the checkpoint"),
            "{}",
            refusal(6)
        );
        run(out, 2, false).unwrap();
        assert!(RunCheckpoint::read(&file, &scenario(6)).is_ok());
        assert!(refusal(2).contains("at step 2 already"), "{}", refusal(2));
        // Other settings than the checkpoint's.
        let mut other = scenario(6);
        other.dt = 0.04;
        let message = match RunCheckpoint::read(&file, &other) {
            Ok(_) => panic!("resumed with another dt"),
            Err(e) => e,
        };
        assert!(message.contains("other settings"), "{message}");
        // A checkpoint cut short names its file and where it breaks off.
        let text = std::fs::read_to_string(&file).unwrap();
        std::fs::write(&file, &text[..text.len() / 2]).unwrap();
        let message = refusal(6);
        assert!(
            message.starts_with(&file.display().to_string()),
            "{message}"
        );
        assert!(message.contains(": 1:"), "{message}");
        // A surface that is no longer closed.
        let mut checkpoint: RunCheckpoint = ron::from_str(&text).unwrap();
        checkpoint.triangles.pop();
        checkpoint.write(&file).unwrap();
        assert!(refusal(6).contains("surface"), "{}", refusal(6));
    }
}
