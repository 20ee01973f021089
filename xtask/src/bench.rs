//! `cargo xtask bench <what>`: throughput figures written as JSON under `target/bench/`.
//!
//! - `advection`: RK4 vertex-steps per second in the Enright field;
//! - `rvd`: one RVD + centroid pass (neighbour search included) on the 327,680-triangle
//!   sphere with 10k to 200k seeds (`--seeds 10000,50000`), with its peak memory, and the
//!   stored diagram and its combinatorics (what the conformation check reads); on other
//!   icospheres with `--frequency 64,256` (`20 · f²` triangles; default 128), for the
//!   scaling with the triangle count;
//! - `remesh`: that sphere remeshed to 100k vertices, 5 Lloyd + 30 L-BFGS, by phase, with
//!   the quality reached;
//! - `step`: tracking steps of the Enright scenario by phase (`--steps N`, default 20).
//!
//! `advection` and `rvd` give the median of several timed repetitions after a warm-up;
//! `remesh` and `step` time one run (each takes seconds to minutes: repeat the command to see
//! the host's noise). Every requested thread count is measured in one run, so ratios between
//! thread counts are meaningful.

use std::path::PathBuf;
use std::time::Instant;

use glam::DVec3;
use meniscus_mesh::generators::icosphere;
use serde::Serialize;

use crate::{Args, workspace_root};

/// Entry point of `cargo xtask bench`.
pub fn command(args: &Args) -> Result<(), String> {
    args.only(&["out", "threads", "seeds", "steps", "frequency"])?;
    let what = args
        .positional
        .first()
        .map(String::as_str)
        .ok_or("bench needs a target: advection, rvd, remesh or step")?;
    let threads = list_option(args, "threads", &[1, 2])?;
    let default_out = workspace_root()
        .join("target/bench")
        .join(format!("{what}.json"));
    let out = args.value("out").map(PathBuf::from).unwrap_or(default_out);
    let json = match what {
        "advection" => serde_json::to_string_pretty(&advection(&threads)?),
        "rvd" => {
            let seeds = list_option(args, "seeds", &[10_000, 50_000, 100_000, 200_000])?;
            let frequencies = frequency_option(args)?;
            serde_json::to_string_pretty(&rvd(&threads, &seeds, &frequencies)?)
        }
        "rvd-peak" => {
            // One pass in this fresh process: what `rvd` spawns to measure memory.
            let seeds = list_option(args, "seeds", &[10_000])?[0];
            let frequency = frequency_option(args)?[0];
            println!("{}", rvd_peak(seeds, threads[0], frequency)?);
            return Ok(());
        }
        "remesh" => serde_json::to_string_pretty(&remesh(&threads)?),
        "step" => {
            let steps = list_option(args, "steps", &[20])?[0];
            serde_json::to_string_pretty(&step(&threads, steps)?)
        }
        other => {
            return Err(format!(
                "unknown benchmark {other:?} (known: advection, rvd, remesh, step)"
            ));
        }
    }
    .map_err(|e| e.to_string())?;
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    meniscus_io::write_atomic(&out, json.as_bytes()).map_err(|e| e.to_string())?;
    println!("{json}");
    println!("wrote {}", out.display());
    Ok(())
}

/// A comma-separated list of positive integers given as `--name`, or `default`.
fn list_option(args: &Args, name: &str, default: &[usize]) -> Result<Vec<usize>, String> {
    match args.value(name) {
        Some(list) => list
            .split(',')
            .map(|t| match t.trim().parse::<usize>() {
                Ok(v) if v > 0 => Ok(v),
                _ => Err(format!("--{name}: cannot read {t:?} (a positive integer)")),
            })
            .collect(),
        None => Ok(default.to_vec()),
    }
}

/// The largest icosphere frequency `bench rvd` accepts: 5,242,880 triangles.
const MAX_FREQUENCY: usize = 512;

/// The icosphere frequencies of `--frequency`, each in `1..=`[`MAX_FREQUENCY`]; default the
/// benchmark sphere's.
fn frequency_option(args: &Args) -> Result<Vec<u32>, String> {
    let default = meniscus_rvd::bench::BENCHMARK_FREQUENCY as usize;
    list_option(args, "frequency", &[default])?
        .into_iter()
        .map(|f| {
            u32::try_from(f)
                .ok()
                .filter(|_| f <= MAX_FREQUENCY)
                .ok_or_else(|| format!("--frequency: {f} is above {MAX_FREQUENCY}"))
        })
        .collect()
}

/// A rayon pool of `threads` threads.
fn pool(threads: usize) -> Result<rayon::ThreadPool, String> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| e.to_string())
}

/// The median of `values` (sorted in place).
fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    values[values.len() / 2]
}

/// A field of `/proc/self/status` in bytes (Linux; `None` elsewhere).
fn status_bytes(field: &str) -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with(field))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// Peak resident bytes of one RVD + centroid pass above the resident bytes before it, in
/// this process (which must not have run a pass before: freed memory stays resident). Needs
/// Linux's `/proc/self/clear_refs` to reset the peak after building the surface.
fn rvd_peak(seeds: usize, threads: usize, frequency: u32) -> Result<u64, String> {
    use meniscus_rvd::bench::{icosphere_surface, sphere_seeds, time_cvt_pass};
    let surface = icosphere_surface(frequency);
    let points = sphere_seeds(seeds, 42);
    // Building the surface peaked higher than what stays resident (the generated mesh is
    // dropped): reset the peak to the current resident size, so that only the pass counts.
    std::fs::write("/proc/self/clear_refs", "5")
        .map_err(|e| format!("cannot reset the peak resident size: {e}"))?;
    let before = status_bytes("VmRSS:").ok_or("no /proc/self/status")?;
    pool(threads)?
        .install(|| time_cvt_pass(&surface, &points, &meniscus_rvd::RvdConfig::default()))
        .map_err(|e| e.to_string())?;
    let peak = status_bytes("VmHWM:").ok_or("no /proc/self/status")?;
    Ok(peak.saturating_sub(before))
}

/// [`rvd_peak`] in a child process (`cargo xtask bench rvd-peak`); `None` if it fails.
fn spawn_rvd_peak(seeds: usize, threads: usize, frequency: u32) -> Option<u64> {
    let exe = std::env::current_exe().ok()?;
    let output = std::process::Command::new(exe)
        .args(["bench", "rvd-peak", "--seeds", &seeds.to_string()])
        .args(["--threads", &threads.to_string()])
        .args(["--frequency", &frequency.to_string()])
        .output()
        .ok()?;
    if !output.status.success() {
        return None;
    }
    String::from_utf8(output.stdout).ok()?.trim().parse().ok()
}

/// One measured configuration of the RVD benchmark.
#[derive(Serialize)]
struct RvdFigure {
    seeds: usize,
    /// The icosphere's frequency (`triangles = 20 · frequency²`).
    frequency: u32,
    triangles: usize,
    threads: usize,
    repetitions: usize,
    /// RVD + centroid pass, neighbour search included.
    median_seconds: f64,
    fastest_seconds: f64,
    median_neighbour_search_seconds: f64,
    median_diagram_seconds: f64,
    /// Peak resident memory of one pass in a fresh process above the resident memory
    /// before it (the prepared surface and the seeds excluded), when the system reports it.
    peak_pass_bytes: Option<u64>,
    peak_pass_bytes_per_seed: Option<f64>,
    /// The prepared surface (points, triangles, areas), per triangle.
    surface_bytes_per_triangle: Option<f64>,
    /// `RestrictedVoronoi::diagram` (every piece stored) and `Diagram::combinatorics`.
    median_stored_diagram_seconds: f64,
    median_combinatorics_seconds: f64,
    pieces: usize,
}

/// RVD + centroid passes on icospheres of the given frequencies (the benchmark sphere's by
/// default), uniform random seeds (fixed RNG seed).
fn rvd(
    threads: &[usize],
    seed_counts: &[usize],
    frequencies: &[u32],
) -> Result<Vec<RvdFigure>, String> {
    // Every surface is built, and its resident memory measured, before any pass: memory a
    // pass frees stays resident and would hide the next surface's.
    let mut surfaces = Vec::new();
    for &frequency in frequencies {
        let before = status_bytes("VmRSS:");
        let surface = meniscus_rvd::bench::icosphere_surface(frequency);
        let bytes_per_triangle = status_bytes("VmRSS:").zip(before).map(|(after, before)| {
            after.saturating_sub(before) as f64 / surface.triangle_count() as f64
        });
        surfaces.push((frequency, surface, bytes_per_triangle));
    }
    let mut figures = Vec::new();
    for (frequency, surface, bytes_per_triangle) in &surfaces {
        figures.extend(rvd_on(
            threads,
            seed_counts,
            *frequency,
            surface,
            *bytes_per_triangle,
        )?);
    }
    Ok(figures)
}

/// [`rvd`] on `surface`, the icosphere of `frequency`, whose resident size per triangle was
/// measured as `surface_bytes_per_triangle`.
fn rvd_on(
    threads: &[usize],
    seed_counts: &[usize],
    frequency: u32,
    surface: &meniscus_rvd::Surface<3>,
    surface_bytes_per_triangle: Option<f64>,
) -> Result<Vec<RvdFigure>, String> {
    use meniscus_rvd::bench::{sphere_seeds, time_cvt_pass};
    use meniscus_rvd::{RestrictedVoronoi, RvdConfig};
    const REPETITIONS: usize = 7;
    const STORED_REPETITIONS: usize = 3;
    let config = RvdConfig::default();
    let mut figures = Vec::new();
    for &n in seed_counts {
        let seeds = sphere_seeds(n, 42);
        for &t in threads {
            let pool = pool(t)?;
            let peak = spawn_rvd_peak(n, t, frequency);
            let figure = pool.install(|| -> Result<RvdFigure, String> {
                time_cvt_pass(surface, &seeds, &config).map_err(|e| e.to_string())?;
                let mut total = Vec::new();
                let mut search = Vec::new();
                let mut diagram = Vec::new();
                for _ in 0..REPETITIONS {
                    let (_, timing) =
                        time_cvt_pass(surface, &seeds, &config).map_err(|e| e.to_string())?;
                    total.push(timing.total().as_secs_f64());
                    search.push(timing.neighbour_search.as_secs_f64());
                    diagram.push(timing.diagram.as_secs_f64());
                }
                let mut stored = Vec::new();
                let mut combinatorics = Vec::new();
                let mut pieces = 0;
                for _ in 0..STORED_REPETITIONS {
                    let started = Instant::now();
                    let rvd = RestrictedVoronoi::new(surface, &seeds, &config)
                        .map_err(|e| e.to_string())?;
                    let d = rvd.diagram();
                    let built = Instant::now();
                    let c = d.combinatorics();
                    combinatorics.push(built.elapsed().as_secs_f64());
                    stored.push((built - started).as_secs_f64());
                    pieces = d.piece_count();
                    drop(c);
                }
                let fastest = total.iter().copied().fold(f64::INFINITY, f64::min);
                Ok(RvdFigure {
                    seeds: n,
                    frequency,
                    triangles: surface.triangle_count(),
                    threads: t,
                    repetitions: REPETITIONS,
                    median_seconds: median(&mut total),
                    fastest_seconds: fastest,
                    median_neighbour_search_seconds: median(&mut search),
                    median_diagram_seconds: median(&mut diagram),
                    peak_pass_bytes: peak,
                    peak_pass_bytes_per_seed: peak.map(|p| p as f64 / n as f64),
                    surface_bytes_per_triangle,
                    median_stored_diagram_seconds: median(&mut stored),
                    median_combinatorics_seconds: median(&mut combinatorics),
                    pieces,
                })
            })?;
            println!(
                "rvd: {n} seeds, {} triangles, {t} thread(s): median {:.1} ms (search {:.1}, diagram {:.1}), stored {:.1} ms, combinatorics {:.1} ms",
                figure.triangles,
                figure.median_seconds * 1e3,
                figure.median_neighbour_search_seconds * 1e3,
                figure.median_diagram_seconds * 1e3,
                figure.median_stored_diagram_seconds * 1e3,
                figure.median_combinatorics_seconds * 1e3
            );
            figures.push(figure);
        }
    }
    Ok(figures)
}

/// One run of the remeshing benchmark.
#[derive(Serialize)]
struct RemeshFigure {
    input_triangles: usize,
    vertices: usize,
    threads: usize,
    lloyd_seconds: f64,
    lbfgs_seconds: f64,
    rvd_evaluations: usize,
    /// Of the CVT, in the RVD passes.
    rvd_seconds: f64,
    /// Each phase, its RVD passes and its projections apart (for Lloyd, the initial
    /// placement of the seeds included; for L-BFGS, the final projection).
    lloyd: meniscus_cvt::PhaseReport,
    lbfgs: meniscus_cvt::PhaseReport,
    remesh_timings: meniscus_pipeline::remesh::RemeshTimings,
    normalised_energy: Option<f64>,
    min_angle_deg: f64,
    mean_radius_ratio: f64,
    min_radius_ratio: f64,
    percent_valence_6: f64,
}

/// The 327,680-triangle sphere remeshed to 100k vertices from stratified random seeds (the
/// default of `cargo xtask remesh`), 5 Lloyd + 30 L-BFGS, once per
/// thread count (each run takes seconds; host noise is reported by repeating the command).
fn remesh(threads: &[usize]) -> Result<Vec<RemeshFigure>, String> {
    use meniscus_cvt::{CvtConfig, stratified_surface_points};
    use meniscus_mesh::quality::QualityReport;
    use meniscus_pipeline::{RemeshConfig, remesh};
    const VERTICES: usize = 100_000;
    let mesh = icosphere(DVec3::ZERO, 1.0, 128);
    let seeds = stratified_surface_points(&mesh, VERTICES, 1).map_err(|e| e.to_string())?;
    let config = RemeshConfig {
        cvt: CvtConfig {
            lloyd_iterations: 5,
            lbfgs_iterations: 30,
            ..CvtConfig::default()
        },
        ..RemeshConfig::default()
    };
    let mut figures = Vec::new();
    for &t in threads {
        let done = pool(t)?
            .install(|| remesh(&mesh, &seeds, &config))
            .map_err(|e| e.to_string())?;
        let q = QualityReport::of(&done.mesh);
        let cvt = &done.report.cvt;
        let figure = RemeshFigure {
            input_triangles: mesh.triangle_count(),
            vertices: done.mesh.vertex_count(),
            threads: t,
            lloyd_seconds: cvt.lloyd.seconds,
            lbfgs_seconds: cvt.lbfgs.seconds,
            rvd_evaluations: cvt.rvd_evaluations,
            rvd_seconds: cvt.lloyd.rvd_seconds + cvt.lbfgs.rvd_seconds,
            lloyd: cvt.lloyd,
            lbfgs: cvt.lbfgs,
            remesh_timings: done.report.timings.clone(),
            normalised_energy: cvt.final_normalised_energy,
            min_angle_deg: q.min_angle_deg,
            mean_radius_ratio: q.mean_radius_ratio,
            min_radius_ratio: q.min_radius_ratio,
            percent_valence_6: q.percent_valence_6,
        };
        println!(
            "remesh: {t} thread(s): Lloyd {:.2} s, L-BFGS {:.2} s ({} RVD evaluations), conformation {:.2} s, dual {:.2} s",
            figure.lloyd_seconds,
            figure.lbfgs_seconds,
            figure.rvd_evaluations,
            figure.remesh_timings.conformation,
            figure.remesh_timings.dual
        );
        figures.push(figure);
    }
    Ok(figures)
}

/// One run of the step benchmark.
#[derive(Serialize)]
struct StepFigure {
    scenario: String,
    steps: u64,
    threads: usize,
    vertices_first: usize,
    vertices_last: usize,
    /// Wall time of all steps, and per phase summed over the steps (seconds).
    seconds: f64,
    phases: serde_json::Map<String, serde_json::Value>,
    /// Process CPU time (user + system) over the steps, when the system reports it.
    cpu_seconds: Option<f64>,
}

/// The process's CPU time so far (user + system, Linux `/proc/self/stat`).
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the parenthesised command name; utime and stime are the 14th and 15th.
    let rest = stat.rsplit_once(')')?.1;
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = fields.get(11)?.parse::<f64>().ok()? + fields.get(12)?.parse::<f64>().ok()?;
    // The kernel's USER_HZ is 100 on every Linux ABI.
    Some(ticks / 100.0)
}

/// Adds every phase of `timings` into `sums` (by field name, so new phases appear).
fn add_phases(
    sums: &mut serde_json::Map<String, serde_json::Value>,
    timings: &meniscus_pipeline::PhaseTimings,
) -> Result<(), String> {
    let value = serde_json::to_value(timings).map_err(|e| e.to_string())?;
    for (phase, seconds) in value.as_object().into_iter().flatten() {
        let add = seconds.as_f64().unwrap_or(0.0);
        let sum = sums
            .get(phase)
            .and_then(serde_json::Value::as_f64)
            .unwrap_or(0.0);
        sums.insert(phase.clone(), serde_json::json!(sum + add));
    }
    Ok(())
}

/// The first `steps` steps of the Enright scenario, per thread count.
fn step(threads: &[usize], steps: usize) -> Result<Vec<StepFigure>, String> {
    use meniscus_pipeline::FrontTracker;
    let path = crate::scenario::resolve("enright", &workspace_root().join("fixtures/scenarios"));
    let scenario = crate::scenario::Scenario::load(&path).map_err(|e| e.to_string())?;
    let surface = scenario.initial_surface(&path).map_err(|e| e.to_string())?;
    let field = scenario.field.build().map_err(|e| e.to_string())?;
    let mut figures = Vec::new();
    for &t in threads {
        let figure = pool(t)?.install(|| -> Result<StepFigure, String> {
            let mut tracker = FrontTracker::new(surface.clone(), scenario.tracker.clone())
                .map_err(|e| e.to_string())?;
            let mut phases = serde_json::Map::new();
            let cpu_before = cpu_seconds();
            let started = Instant::now();
            for k in 0..steps {
                let time = scenario.start_time + k as f64 * scenario.dt;
                let report = tracker
                    .step(field.as_ref(), time, scenario.dt)
                    .map_err(|e| e.to_string())?;
                add_phases(&mut phases, &report.timings)?;
            }
            let seconds = started.elapsed().as_secs_f64();
            Ok(StepFigure {
                scenario: scenario.name.clone(),
                steps: steps as u64,
                threads: t,
                vertices_first: surface.vertex_count(),
                vertices_last: tracker.surface().vertex_count(),
                seconds,
                phases,
                cpu_seconds: cpu_seconds().zip(cpu_before).map(|(a, b)| a - b),
            })
        })?;
        println!(
            "step: {} steps, {t} thread(s): {:.2} s wall, {:.2} s CPU",
            figure.steps,
            figure.seconds,
            figure.cpu_seconds.unwrap_or(f64::NAN)
        );
        figures.push(figure);
    }
    Ok(figures)
}

/// One measured configuration of the advection benchmark.
#[derive(Serialize)]
struct AdvectionFigure {
    points: usize,
    threads: usize,
    steps_per_repetition: usize,
    median_seconds: f64,
    vertex_steps_per_second: f64,
}

/// RK4 in the Enright field: the vertices of geodesic spheres (10,242 and 100,002), several
/// steps per repetition.
fn advection(threads: &[usize]) -> Result<Vec<AdvectionFigure>, String> {
    use meniscus_fields::{EnrightConfig, EnrightField, Integrator, advect};
    const STEPS: usize = 10;
    const REPETITIONS: usize = 7;
    let field = EnrightField::try_new(EnrightConfig::default()).map_err(|e| e.to_string())?;
    let mut figures = Vec::new();
    // Frequencies 32 and 100: 10,242 and 100,002 vertices.
    for &frequency in &[32, 100] {
        let sphere = icosphere(DVec3::splat(0.35), 0.15, frequency);
        for &n in threads {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| e.to_string())?;
            let mut times = Vec::with_capacity(REPETITIONS);
            for repetition in 0..=REPETITIONS {
                let mut points = sphere.positions().to_vec();
                let started = Instant::now();
                pool.install(|| {
                    for s in 0..STEPS {
                        advect(&mut points, &field, Integrator::Rk4, s as f64 * 0.01, 0.01)
                            .map_err(|e| format!("{e:?}"))?;
                    }
                    Ok::<(), String>(())
                })?;
                if repetition > 0 {
                    times.push(started.elapsed().as_secs_f64());
                }
            }
            times.sort_by(f64::total_cmp);
            let median = times[times.len() / 2];
            figures.push(AdvectionFigure {
                points: sphere.vertex_count(),
                threads: n,
                steps_per_repetition: STEPS,
                median_seconds: median,
                vertex_steps_per_second: (sphere.vertex_count() * STEPS) as f64 / median,
            });
        }
    }
    Ok(figures)
}
