//! `cargo xtask run`: one scenario from its initial surface to its last step, with a progress
//! bar, writing glTF frames and sequence, `metrics.csv`, volume plots and `summary.json`.

use std::fmt::Write as _;
use std::io::IsTerminal as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use meniscus_cvt::Dimension;
use meniscus_io::gltf::write_frame_glb;
use meniscus_io::{FrameInfo, GltfConfig, GltfSequenceWriter};
use meniscus_mesh::TriMesh;
use meniscus_mesh::quality::QualityReport;
use meniscus_pipeline::{FrontTracker, PhaseTimings, StepReport};
use serde::Serialize;

use crate::plot::{Panel, Series, write_figure};
use crate::scenario::{self, Scenario};
use crate::{Args, workspace_root};

/// One row of `metrics.csv`.
#[derive(Clone, Debug)]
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
    pub quality: QualityReport,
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
}

const CSV_HEADER: &str = "step,time,vertices,triangles,volume,volume_change_pct,area,min_angle_deg,\
mean_radius_ratio,min_radius_ratio,max_angle_deg,mean_min_angle_deg,step_seconds,\
volume_advected,volume_remeshed,rvd_evaluations,seeds_inserted,t_advect,t_sampling,t_prepare,t_cvt,\
t_conformation,t_dual,t_volume,t_measure,volume_target,flux_change,t_flux,remeshed_min_angle_deg,\
remeshed_mean_radius_ratio,guard_rounds,min_size_factor,retries,anisotropy_factor,t_acceptance,t_retried";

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
            quality: QualityReport::of(mesh),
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
            quality: report.quality.clone(),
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
        }
    }

    fn csv_line(&self, out: &mut String) {
        let q = &self.quality;
        let _ = writeln!(
            out,
            "{},{:.6},{},{},{:.12e},{:.6},{:.12e},{:.4},{:.6},{:.6},{:.4},{:.4},{:.6},{:.12e},{:.12e},{},{},\
             {:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.12e},{:.6e},{:.6},{:.4},{:.6},{},{:.4},{},{:.6},{:.6},{:.6}",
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
    /// Wall time of the whole run (stepping and writing), in seconds.
    pub wall_seconds: f64,
    /// Wall time spent inside tracker steps, in seconds.
    pub step_seconds: f64,
    /// Rayon worker threads.
    pub threads: usize,
    /// Frames written.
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
    let summary = pool.install(|| run_scenario(&scenario, &path, &out, progress))?;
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

/// Runs `scenario` (read from `path`) step by step, showing `progress`, calling `observe`
/// with the initial surface and after every step.
pub fn simulate(
    scenario: &Scenario,
    path: &Path,
    progress: Progress,
    mut observe: impl FnMut(&TriMesh, &MetricsRow, bool) -> Result<(), String>,
) -> Result<Simulation, String> {
    let surface = scenario.initial_surface(path).map_err(|e| e.to_string())?;
    let field = scenario
        .field
        .build()
        .map_err(|e| format!("{}: field: {e}", path.display()))?;
    let mut tracker =
        FrontTracker::new(surface.clone(), scenario.tracker.clone()).map_err(|e| e.to_string())?;
    let mut rows = vec![MetricsRow::initial(tracker.surface(), scenario.start_time)];
    observe(tracker.surface(), &rows[0], false)?;

    let bar = if progress == Progress::Bar {
        ProgressBar::new(scenario.steps)
    } else {
        ProgressBar::hidden()
    };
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
    let mut step_seconds = 0.0;
    for k in 0..scenario.steps {
        // Times from the step index, not by accumulation, so t = T lands exactly.
        let t = scenario.start_time + k as f64 * scenario.dt;
        let report = tracker
            .step(field.as_ref(), t, scenario.dt)
            .map_err(|e| e.to_string())?;
        step_seconds += report.timings.total();
        let row = MetricsRow::from_report(&report);
        observe(tracker.surface(), &row, k + 1 == scenario.steps)?;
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
        rows.push(row);
    }
    bar.finish_and_clear();
    Ok(Simulation {
        rows,
        initial_surface: surface,
        initial_volume: tracker.initial_volume(),
        step_seconds,
    })
}

/// Runs `scenario` (read from `path`) and writes every output into `out`.
pub fn run_scenario(
    scenario: &Scenario,
    path: &Path,
    out: &Path,
    progress: Progress,
) -> Result<RunSummary, String> {
    let started = Instant::now();
    let frames_dir = out.join("frames");
    std::fs::create_dir_all(&frames_dir).map_err(|e| format!("{}: {e}", frames_dir.display()))?;
    let gltf_config = GltfConfig {
        name: scenario.name.clone(),
        ..GltfConfig::default()
    };
    let mut sequence = GltfSequenceWriter::new(gltf_config.clone()).map_err(|e| e.to_string())?;
    let mut frames = 0;
    let every = scenario.output.frame_every;
    let simulation = simulate(scenario, path, progress, |mesh, row, last| {
        if every == 0 || (row.step % every != 0 && !last) {
            return Ok(());
        }
        let info = FrameInfo::new(row.step, row.time)
            .with_extra("volume_change_pct", row.volume_change_pct)
            .with_extra("vertices", row.vertices as u64);
        let file = frames_dir.join(format!("frame_{:04}.glb", row.step));
        write_frame_glb(&file, mesh, &info, &gltf_config).map_err(|e| e.to_string())?;
        sequence.push_frame(mesh, info).map_err(|e| e.to_string())?;
        frames += 1;
        Ok(())
    })?;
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
        frames,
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
