//! `cargo xtask validate [--quick]`: the standard benchmarks (Enright isotropic with and
//! without volume optimisation, Enright anisotropic, both curl-noise flows, rigid rotation)
//! run against thresholds, with every frame checked for closedness, orientation,
//! manifoldness and self-intersections. Writes `out/validate/report.md` with a table per
//! scenario, plots of volume, vertex count and quality over time, and a render strip of the
//! Enright surface like Fig. 1 of Lopez & Lévy 2012. When the isotropic and the anisotropic
//! Enright cases both run in full, the anisotropic one is also judged on ending the stretch
//! (t = 1.5) with fewer vertices.
//!
//! `--quick` runs coarse, short versions (for CI): only the invariants and completion are
//! judged then, since the accuracy thresholds are stated for the full resolution.
//!
//! Each case writes `checkpoint.ron` into its directory at every frame of its scenario's
//! cadence and when it stops: the run's checkpoint (as `cargo xtask run` writes it) with what
//! the checks gathered so far (frame failures, wall time), floats in RON's round-trip form,
//! atomically; the render strip's frames go to `strip_<k>.ron` once each, as they are
//! reached. `--resume` goes on from each case's checkpoint where there is one (a finished case
//! is reported from it without stepping), so an interrupted run loses at most a frame's steps
//! and its report is the one an uninterrupted run writes, wall times aside. `--pause-after N`
//! stops each case after N more steps; the report then shows it paused, and `--resume` goes
//! on (to split the full suite, hours long, into parts).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use glam::DVec3;
use meniscus_cvt::Dimension;
use meniscus_fields::FieldSpec;
use meniscus_mesh::generators::icosphere_with_edge;
use meniscus_mesh::{Openness, TriMesh};
use meniscus_pipeline::Sizing;
use meniscus_pipeline::measure::hausdorff_distance;
use meniscus_topology::self_intersections;

use crate::plot::{Panel, Series, write_figure};
use crate::render::{Camera, Fit, RenderStyle, View, render_strip};
use serde::{Deserialize, Serialize};

use crate::run::{
    MetricsRow, Progress, Resume, RunCheckpoint, read_ron, simulate, stored_mesh, stored_positions,
    volume_panels, write_metrics, write_ron,
};
use crate::scenario::{Scenario, SurfaceSpec};
use crate::{Args, workspace_root};

/// Steps of the seed paper's Fig. 1, for the Enright render strip (at dt = 0.01).
const STRIP_STEPS: [u64; 9] = [0, 50, 75, 100, 150, 200, 225, 250, 300];

/// Acceptance thresholds of the full Enright run (issue 5; DESIGN.md section 7).
const ENRIGHT_MAX_VOLUME_CHANGE_PCT: f64 = 0.05;
const ENRIGHT_MAX_SHAPE_ERROR: f64 = 0.005;
const MIN_ANGLE_DEG: f64 = 30.0;
const MIN_MEAN_RADIUS_RATIO: f64 = 0.95;

/// The anisotropic variant's lifting: `s` over the bounding-box diagonal, and the cap on
/// `s·κ` ([`meniscus_cvt::capped_lift_scales`]).
const ANISOTROPIC_FACTOR: f64 = 0.03;
const ANISOTROPIC_MAX_SCALED_CURVATURE: f64 = 1.5;

/// How a case departs from its scenario file.
#[derive(Clone, Copy, PartialEq)]
enum Variant {
    /// The scenario as written (isotropic, volume optimisation on).
    AsWritten,
    /// Without local volume optimisation.
    NoVolumeOptimisation,
    /// Anisotropic CVT (6-D, s = [`ANISOTROPIC_FACTOR`] × the bounding-box diagonal, `s·κ`
    /// capped at [`ANISOTROPIC_MAX_SCALED_CURVATURE`]), without the quality guard: its
    /// smallest-angle target is an isotropic one (anisotropic triangles are meant to be long
    /// and thin along the low curvature), so it would spend all its rounds on every step
    /// from the first strongly curved one. Uniform sizing: the sampling measures edges in
    /// the lifted space (`EdgeMetric::Lifted`), which already shortens them across bends only;
    /// the curvature sizing would shorten them along the bends too and undo the anisotropy.
    /// Uncapped, the repairs ran away on the sheet's rims (42 of the steps from 107 to 191
    /// kept the isotropic fallback). Capped at 1 and resumed from an uncapped step 100:
    /// with `s = 0.04` most steps were kept at the retry's 0.02 while sampled for 0.04
    /// (29,460 vertices at step 142, rising by about 300 a step, against the isotropic run's
    /// 30,943 at t = 1.5); with 0.02 the sheet's tips were lost (shape error 10.6 % at t = 3).
    /// From step 0 with `s = 0.03`: cap 1 gave 19,665 vertices at t = 1.5 and a shape error
    /// of 4.85 %, cap 1.5 gave 19,300 and 3.80 % with fewer retries (19,250 and 3.52 % once the
    /// volume stage held self-intersecting vertices); `s = 0.035` with cap 1
    /// failed at step 144 (every attempt refused, the last with a non-manifold dual), so the
    /// margin is not wide.
    Anisotropic,
}

/// What a case is judged on beyond the invariants.
#[derive(Clone, Copy, PartialEq)]
enum Judged {
    /// Invariants only (figures reported).
    InvariantsOnly,
    /// Enright's accuracy and quality thresholds.
    EnrightAccuracy,
}

struct Case {
    name: &'static str,
    scenario: &'static str,
    variant: Variant,
    judged: Judged,
    reference: Option<&'static str>,
}

const CASES: [Case; 6] = [
    Case {
        name: "enright",
        scenario: "enright",
        variant: Variant::AsWritten,
        judged: Judged::EnrightAccuracy,
        reference: Some("eltopo_enright.csv"),
    },
    Case {
        name: "enright-no-volume-opt",
        scenario: "enright",
        variant: Variant::NoVolumeOptimisation,
        judged: Judged::InvariantsOnly,
        reference: Some("eltopo_enright.csv"),
    },
    Case {
        name: "enright-anisotropic",
        scenario: "enright",
        variant: Variant::Anisotropic,
        judged: Judged::InvariantsOnly,
        reference: None,
    },
    Case {
        name: "curl-noise",
        scenario: "curl-noise",
        variant: Variant::AsWritten,
        judged: Judged::InvariantsOnly,
        reference: Some("eltopo_curlnoise.csv"),
    },
    Case {
        name: "curl-noise-3d",
        scenario: "curl-noise-3d",
        variant: Variant::AsWritten,
        judged: Judged::InvariantsOnly,
        reference: None,
    },
    Case {
        name: "rotation",
        scenario: "rotation",
        variant: Variant::AsWritten,
        judged: Judged::InvariantsOnly,
        reference: None,
    },
];

/// One pass/fail line of the report.
struct Check {
    what: String,
    passed: bool,
}

/// How the cases run.
#[derive(Clone, Copy)]
struct CaseOptions {
    /// The coarse, short versions.
    quick: bool,
    /// Go on from each case's checkpoint where there is one.
    resume: bool,
    /// Take at most this many steps per case, then stop (paused).
    pause_after: Option<u64>,
}

/// The checkpoint of a case, in its directory.
const CASE_CHECKPOINT_FILE: &str = "checkpoint.ron";

/// Steps between checkpoints of a scenario without frames.
const CHECKPOINT_EVERY_WITHOUT_FRAMES: u64 = 10;

/// `checkpoint.ron` of a case: the run's checkpoint and what its checks gathered so far.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct CaseCheckpoint {
    run: RunCheckpoint,
    /// The frame failures so far.
    invariant_failures: Vec<String>,
    /// The render strip's frames so far (in `strip_<k>.ron` beside it).
    strip_frames: usize,
    /// Wall time of the case so far, checks included, in seconds.
    wall_seconds: f64,
}

/// One frame of the render strip, as a checkpoint keeps it.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct StripFrame {
    label: String,
    positions: Vec<[f64; 3]>,
    triangles: Vec<[u32; 3]>,
}

impl StripFrame {
    /// The file of frame `k` in `case_dir`.
    fn file(case_dir: &Path, k: usize) -> PathBuf {
        case_dir.join(format!("strip_{k}.ron"))
    }

    fn write((label, mesh): &(String, TriMesh), file: &Path) -> Result<(), String> {
        let frame = Self {
            label: label.clone(),
            positions: stored_positions(mesh),
            triangles: mesh.triangles().to_vec(),
        };
        write_ron(file, &frame)
    }

    fn read(file: &Path) -> Result<(String, TriMesh), String> {
        let frame: Self = read_ron(file, "a strip frame")?;
        stored_mesh(&frame.positions, frame.triangles)
            .map(|mesh| (frame.label, mesh))
            .map_err(|e| format!("{}: {e}", file.display()))
    }
}

impl CaseCheckpoint {
    fn read(file: &Path) -> Result<Self, String> {
        read_ron(file, "the case's checkpoint")
    }

    fn write(&self, file: &Path) -> Result<(), String> {
        write_ron(file, self)
    }
}

/// The figures of one case.
struct Outcome {
    name: &'static str,
    scenario: Scenario,
    rows: Vec<MetricsRow>,
    checks: Vec<Check>,
    shape_error: Option<f64>,
    invariant_failures: Vec<String>,
    strip: Vec<(String, TriMesh)>,
    wall_seconds: f64,
    /// Stopped by `--pause-after` before its last step.
    paused: bool,
}

/// Entry point of `cargo xtask validate`.
pub fn command(args: &Args) -> Result<(), String> {
    args.only(&["quick", "out", "only", "resume", "pause-after"])?;
    let options = CaseOptions {
        quick: args.flag("quick"),
        resume: args.flag("resume"),
        pause_after: args.parsed::<u64>("pause-after")?,
    };
    let quick = options.quick;
    let out = args
        .value("out")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace_root().join("out/validate"));
    let only = args.value("only");
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let mut outcomes = Vec::new();
    for case in CASES
        .iter()
        .filter(|c| only.is_none_or(|o| o.split(',').any(|n| n == c.name)))
    {
        println!(
            "validate: {} ({})",
            case.name,
            if quick { "quick" } else { "full" }
        );
        let outcome = run_case(case, options, &out)?;
        for check in &outcome.checks {
            println!(
                "  [{}] {}",
                if check.passed { "pass" } else { "FAIL" },
                check.what
            );
        }
        outcomes.push(outcome);
    }
    let paused: Vec<&str> = outcomes
        .iter()
        .filter(|o| o.paused)
        .map(|o| o.name)
        .collect();
    if !quick && paused.is_empty() {
        if let Some((case, check)) = anisotropic_vertex_check(&outcomes) {
            println!(
                "  [{}] {} ({})",
                if check.passed { "pass" } else { "FAIL" },
                check.what,
                outcomes[case].name
            );
            outcomes[case].checks.push(check);
        }
    }
    let report = write_report(&out, &outcomes, quick)?;
    let failed: usize = outcomes
        .iter()
        .map(|o| o.checks.iter().filter(|c| !c.passed).count())
        .sum();
    println!("wrote {}", report.display());
    if !paused.is_empty() {
        // Each paused case fails its completion check, and only that one by being paused.
        let others = failed - paused.len();
        return Err(format!(
            "paused: {}; go on with --resume{}",
            paused.join(", "),
            if others > 0 {
                format!(
                    " ({others} other check(s) failed so far; see {})",
                    report.display()
                )
            } else {
                String::new()
            }
        ));
    }
    if failed > 0 {
        return Err(format!(
            "{failed} check(s) failed; see {}",
            report.display()
        ));
    }
    println!("validate: all checks passed");
    Ok(())
}

fn run_case(case: &Case, options: CaseOptions, out: &Path) -> Result<Outcome, String> {
    let path = workspace_root()
        .join("fixtures/scenarios")
        .join(format!("{}.ron", case.scenario));
    let mut scenario = Scenario::load(&path).map_err(|e| e.to_string())?;
    scenario.name = case.name.to_string();
    scenario.reference = case.reference.map(str::to_string);
    apply_variant(&mut scenario, case.variant)?;
    if options.quick {
        make_quick(&mut scenario);
    }
    run_scenario_case(case, scenario, &path, options, out)
}

/// Runs `case` with its `scenario` (read from `path`, prepared), into `out/<case name>`.
fn run_scenario_case(
    case: &Case,
    scenario: Scenario,
    path: &Path,
    options: CaseOptions,
    out: &Path,
) -> Result<Outcome, String> {
    let quick = options.quick;
    let strip_times: Vec<f64> = STRIP_STEPS.iter().map(|&s| s as f64 * 0.01).collect();
    let want_strip = case.scenario == "enright" && case.variant != Variant::NoVolumeOptimisation;
    let case_dir = out.join(case.name);
    std::fs::create_dir_all(&case_dir).map_err(|e| format!("{}: {e}", case_dir.display()))?;
    let checkpoint_file = case_dir.join(CASE_CHECKPOINT_FILE);

    let started = Instant::now();
    let mut invariant_failures = Vec::new();
    let mut strip = Vec::new();
    let mut wall_before = 0.0;
    let mut start = None;
    let mut finished = None;
    if options.resume && checkpoint_file.exists() {
        let checkpoint = CaseCheckpoint::read(&checkpoint_file)?;
        invariant_failures = checkpoint.invariant_failures;
        strip = (0..checkpoint.strip_frames)
            .map(|k| StripFrame::read(&StripFrame::file(&case_dir, k)))
            .collect::<Result<_, _>>()?;
        wall_before = checkpoint.wall_seconds;
        if checkpoint.run.steps_taken() == scenario.steps {
            // Finished: reported from the checkpoint.
            checkpoint.run.check_settings(&checkpoint_file, &scenario)?;
            let surface = checkpoint.run.surface(&checkpoint_file)?;
            finished = Some((checkpoint.run.rows().to_vec(), surface));
        } else {
            start = Some(checkpoint.run.resume(&checkpoint_file, &scenario)?);
        }
    }
    let (rows, initial, final_mesh, error) = match finished {
        Some((rows, surface)) => (rows, None, Some(surface), None),
        None => {
            // This session's part of the run: to the end, or `pause_after` more steps.
            let mut session = scenario.clone();
            if let Some(more) = options.pause_after {
                let taken = start.as_ref().map_or(0, Resume::steps_taken);
                session.steps = scenario.steps.min(taken + more.max(1));
            }
            let every = match scenario.output.frame_every {
                0 => CHECKPOINT_EVERY_WITHOUT_FRAMES,
                n => n,
            };
            let mut final_mesh = None;
            // Kept apart from the simulation's own rows so that a run that fails still
            // reports the steps it took.
            let mut rows_so_far: Vec<MetricsRow> =
                start.as_ref().map_or_else(Vec::new, |s| s.rows().to_vec());
            let simulation = simulate(&session, path, Progress::Lines, start, |state| {
                let (mesh, row) = (state.surface(), state.row());
                rows_so_far.push(row.clone());
                if row.step == scenario.steps {
                    final_mesh = Some(mesh.clone());
                }
                if let Err(e) = mesh.validate(Openness::Closed) {
                    invariant_failures.push(format!("step {}: {e}", row.step));
                }
                let intersections = self_intersections(mesh);
                if !intersections.is_clean() {
                    invariant_failures.push(format!(
                        "step {}: {} intersecting triangle pair(s), {} degenerate triangle(s)",
                        row.step,
                        intersections.pairs.len(),
                        intersections.degenerate.len()
                    ));
                }
                if want_strip
                    && strip_times
                        .iter()
                        .any(|&t| (t - row.time).abs() < 0.5 * scenario.dt)
                {
                    let frame = (
                        format!("step {}, t = {:.2}", row.step, row.time),
                        mesh.clone(),
                    );
                    StripFrame::write(&frame, &StripFrame::file(&case_dir, strip.len()))?;
                    strip.push(frame);
                }
                if row.step % every == 0 || state.last {
                    write_metrics(&case_dir, state.rows)?;
                    CaseCheckpoint {
                        run: RunCheckpoint::of(
                            &scenario,
                            state.tracker,
                            state.rows,
                            state.step_seconds,
                        ),
                        invariant_failures: invariant_failures.clone(),
                        strip_frames: strip.len(),
                        wall_seconds: wall_before + started.elapsed().as_secs_f64(),
                    }
                    .write(&checkpoint_file)?;
                }
                Ok(())
            });
            match simulation {
                Ok(s) => (s.rows, Some(s.initial_surface), final_mesh, None),
                Err(e) => (rows_so_far, None, final_mesh, Some(e)),
            }
        }
    };
    let wall_seconds = wall_before + started.elapsed().as_secs_f64();
    write_metrics(&case_dir, &rows)?;
    write_case_plots(&case_dir, &scenario, &rows)?;
    let steps_taken = rows.len().saturating_sub(1) as u64;
    let paused = error.is_none() && steps_taken < scenario.steps;
    let strip = if want_strip { strip } else { Vec::new() };
    if error.is_some() || paused {
        let completes = match &error {
            Some(e) => format!("the run completes ({e})"),
            None => format!(
                "the run completes (paused at step {steps_taken} of {}; go on with --resume)",
                scenario.steps
            ),
        };
        return Ok(Outcome {
            name: case.name,
            scenario,
            rows,
            checks: vec![
                Check {
                    what: completes,
                    passed: false,
                },
                Check {
                    what: format!(
                        "every frame of the {} steps taken closed, oriented, manifold and \
                         free of self-intersections ({} failure(s))",
                        steps_taken,
                        invariant_failures.len()
                    ),
                    passed: invariant_failures.is_empty(),
                },
            ],
            shape_error: None,
            invariant_failures,
            strip,
            wall_seconds,
            paused,
        });
    }

    // The flows return every point at the end of the full run only.
    let shape_error = if quick {
        None
    } else {
        let initial = match initial {
            Some(surface) => surface,
            None => scenario.initial_surface(path).map_err(|e| e.to_string())?,
        };
        shape_error(&scenario, &initial, final_mesh.as_ref())
    };
    let mut checks = vec![
        Check {
            what: format!("the run completes ({} steps)", scenario.steps),
            passed: true,
        },
        Check {
            what: format!(
                "every frame closed, oriented, manifold and free of self-intersections ({} failure(s))",
                invariant_failures.len()
            ),
            passed: invariant_failures.is_empty(),
        },
    ];
    if case.judged == Judged::EnrightAccuracy && !quick {
        let half = change_near(&rows, 1.5).abs();
        let end = change_near(&rows, 3.0).abs();
        checks.push(Check {
            what: format!(
                "|dV|/V0 at t = 1.5 is {half:.4} % (below {ENRIGHT_MAX_VOLUME_CHANGE_PCT} %)"
            ),
            passed: half < ENRIGHT_MAX_VOLUME_CHANGE_PCT,
        });
        checks.push(Check {
            what: format!(
                "|dV|/V0 at t = 3 is {end:.4} % (below {ENRIGHT_MAX_VOLUME_CHANGE_PCT} %)"
            ),
            passed: end < ENRIGHT_MAX_VOLUME_CHANGE_PCT,
        });
        if let Some(e) = shape_error {
            checks.push(Check {
                what: format!(
                    "shape error at t = 3 is {:.3} % of r (below {} %)",
                    100.0 * e,
                    100.0 * ENRIGHT_MAX_SHAPE_ERROR
                ),
                passed: e < ENRIGHT_MAX_SHAPE_ERROR,
            });
        }
        let min_angle = fold(&rows, |r| r.quality.min_angle_deg, f64::min);
        let min_mean_rr = fold(&rows, |r| r.quality.mean_radius_ratio, f64::min);
        checks.push(Check {
            what: format!(
                "minimum angle over all steps {min_angle:.2} deg (at least {MIN_ANGLE_DEG})"
            ),
            passed: min_angle >= MIN_ANGLE_DEG,
        });
        checks.push(Check {
            what: format!("mean radius ratio over all steps at least {min_mean_rr:.4} (at least {MIN_MEAN_RADIUS_RATIO})"),
            passed: min_mean_rr >= MIN_MEAN_RADIUS_RATIO,
        });
    }
    Ok(Outcome {
        name: case.name,
        scenario,
        rows,
        checks,
        shape_error,
        invariant_failures,
        strip,
        wall_seconds,
        paused: false,
    })
}

fn apply_variant(scenario: &mut Scenario, variant: Variant) -> Result<(), String> {
    let remeshing = scenario.tracker.remeshing.as_mut();
    match (variant, remeshing) {
        (Variant::AsWritten, _) => {}
        (Variant::NoVolumeOptimisation, Some(r)) => r.volume = None,
        (Variant::Anisotropic, Some(r)) => {
            r.remesh.cvt.dimension = Dimension::Anisotropic {
                factor: ANISOTROPIC_FACTOR,
                max_scaled_curvature: Some(ANISOTROPIC_MAX_SCALED_CURVATURE),
            };
            r.remesh.quality_guard = None;
            r.sizing = Sizing::Uniform;
        }
        (_, None) => return Err(format!("{}: the variant needs remeshing on", scenario.name)),
    }
    Ok(())
}

/// Coarser and shorter: twice the edge length, the same time step, the first steps only.
fn make_quick(scenario: &mut Scenario) {
    const QUICK_STEPS: u64 = 40;
    match &mut scenario.surface {
        SurfaceSpec::Sphere { mean_edge, .. } => *mean_edge *= 2.0,
        SurfaceSpec::Torus(params) => params.target_edge *= 2.0,
        _ => {}
    }
    scenario.steps = scenario.steps.min(QUICK_STEPS);
}

/// Symmetric Hausdorff distance at the last step to the exact initial shape, relative to its
/// radius, for the flows that return every point to where it started by then (Enright's
/// after whole periods, the rotation after whole turns); `None` for the others, where the
/// distance would measure how far the flow went, not an error.
fn shape_error(scenario: &Scenario, initial: &TriMesh, last: Option<&TriMesh>) -> Option<f64> {
    let last = last?;
    if !returns_to_start(scenario) {
        return None;
    }
    let (reference, scale) = match &scenario.surface {
        // The exact sphere, approximated by a geodesic sphere far finer than the mesh.
        SurfaceSpec::Sphere {
            center,
            radius,
            mean_edge,
        } => {
            let c = DVec3::new(center.0, center.1, center.2);
            (icosphere_with_edge(c, *radius, mean_edge / 8.0), *radius)
        }
        SurfaceSpec::Torus(params) => (initial.clone(), params.minor_radius),
        _ => return None,
    };
    hausdorff_distance(last, &reference).ok().map(|d| d / scale)
}

/// Whether the scenario's flow has returned every point to its start at the end of the run:
/// a whole number of Enright periods, or of turns of a rigid rotation (to a relative
/// [`WHOLE_CYCLES_TOLERANCE`]).
fn returns_to_start(scenario: &Scenario) -> bool {
    let duration = scenario.dt * scenario.steps as f64;
    let cycles = match &scenario.field {
        FieldSpec::Enright(config) => duration / config.period,
        FieldSpec::RigidRotation(config) => {
            duration * config.angular_velocity.abs() / std::f64::consts::TAU
        }
        _ => return false,
    };
    cycles >= 1.0 - WHOLE_CYCLES_TOLERANCE
        && (cycles - cycles.round()).abs() <= WHOLE_CYCLES_TOLERANCE * cycles
}

/// Relative tolerance of [`returns_to_start`] on the number of cycles (far above the rounding
/// of `dt · steps`, far below one step of any scenario).
const WHOLE_CYCLES_TOLERANCE: f64 = 1e-9;

/// The row whose time is nearest to `time` (the first of equally near ones).
fn row_near(rows: &[MetricsRow], time: f64) -> Option<&MetricsRow> {
    rows.iter()
        .min_by(|a, b| (a.time - time).abs().total_cmp(&(b.time - time).abs()))
}

fn change_near(rows: &[MetricsRow], time: f64) -> f64 {
    row_near(rows, time).map_or(f64::NAN, |r| r.volume_change_pct)
}

/// The anisotropic Enright variant must end the stretch (t = 1.5) with fewer vertices than
/// the isotropic run (issue 5): judged when both ran in full in this invocation, as a check
/// added to the anisotropic case.
fn anisotropic_vertex_check(outcomes: &[Outcome]) -> Option<(usize, Check)> {
    let find = |name: &str| outcomes.iter().position(|o| o.name == name);
    let (iso, aniso) = (find("enright")?, find("enright-anisotropic")?);
    let count = |o: &Outcome| row_near(&o.rows, 1.5).map(|r| r.vertices);
    let (i, a) = (count(&outcomes[iso])?, count(&outcomes[aniso])?);
    Some((
        aniso,
        Check {
            what: format!("{a} vertices at t = 1.5, fewer than the isotropic run's {i}"),
            passed: a < i,
        },
    ))
}

fn fold(rows: &[MetricsRow], value: impl Fn(&MetricsRow) -> f64, pick: fn(f64, f64) -> f64) -> f64 {
    rows.iter().map(value).reduce(pick).unwrap_or(f64::NAN)
}

fn write_case_plots(dir: &Path, scenario: &Scenario, rows: &[MetricsRow]) -> Result<(), String> {
    let series = |label: &str, f: &dyn Fn(&MetricsRow) -> f64| Series {
        label: label.into(),
        points: rows.iter().map(|r| (r.time, f(r))).collect(),
    };
    let [volume, vertices] = volume_panels(scenario, rows);
    let quality = Panel {
        title: format!("{}: quality", scenario.name),
        x_label: "time".into(),
        y_label: "degrees, or ratio x 100".into(),
        series: vec![
            series("min angle (deg)", &|r| r.quality.min_angle_deg),
            series("mean min angle (deg)", &|r| r.quality.mean_min_angle_deg),
            series("mean radius ratio x 100", &|r| {
                100.0 * r.quality.mean_radius_ratio
            }),
        ],
    };
    write_figure(dir, "plots", &[volume, vertices, quality])
}

fn write_report(out: &Path, outcomes: &[Outcome], quick: bool) -> Result<PathBuf, String> {
    let mut md = String::new();
    let _ = writeln!(md, "# meniscus validation report\n");
    let _ = writeln!(
        md,
        "Mode: {}. Threads: {}. Produced by `cargo xtask validate{}`. Volume changes are relative to the \
         polyhedral volume of each initial mesh; the shape error is the symmetric Hausdorff distance at the \
         last step to the exact initial shape, relative to its radius (sphere radius; torus tube radius).\n",
        if quick {
            "quick (coarse, short: invariants only)"
        } else {
            "full"
        },
        rayon::current_num_threads(),
        if quick { " --quick" } else { "" }
    );
    if let Some(enright) = outcomes.iter().find(|o| !o.strip.is_empty()) {
        let frames: Vec<(String, &TriMesh)> =
            enright.strip.iter().map(|(l, m)| (l.clone(), m)).collect();
        let meshes: Vec<&TriMesh> = frames.iter().map(|(_, m)| *m).collect();
        let camera =
            Camera::fit(&meshes, &View::default(), &Fit::default()).map_err(|e| e.to_string())?;
        let png = render_strip(&frames, &camera, (300, 300), 5, &RenderStyle::default())?;
        meniscus_io::write_atomic(out.join("enright_strip.png"), &png)
            .map_err(|e| e.to_string())?;
        let _ = writeln!(
            md,
            "## Enright surface\n\n![Enright render strip](enright_strip.png)\n"
        );
    }
    for o in outcomes {
        let _ = writeln!(md, "## {}\n", o.name);
        let _ = writeln!(md, "{}\n", o.scenario.description);
        for c in &o.checks {
            let _ = writeln!(
                md,
                "- **{}** {}",
                if c.passed { "pass" } else { "FAIL" },
                c.what
            );
        }
        for f in o.invariant_failures.iter().take(5) {
            let _ = writeln!(md, "  - {f}");
        }
        if o.rows.is_empty() {
            let _ = writeln!(md);
            continue;
        }
        let end_time = o.rows.last().map_or(0.0, |r| r.time);
        let start_time = o.rows[0].time;
        let half = 0.5 * (start_time + end_time);
        let near = |t: f64| row_near(&o.rows, t);
        let steps = (o.rows.len() - 1).max(1) as f64;
        let mean = |f: &dyn Fn(&MetricsRow) -> f64| o.rows[1..].iter().map(f).sum::<f64>() / steps;
        let _ = writeln!(md, "\n| figure | value |\n|---|---|");
        if let (Some(h), Some(e)) = (near(half), o.rows.last()) {
            let _ = writeln!(
                md,
                "| volume change at t = {:.2} | {:+.4} % |",
                h.time, h.volume_change_pct
            );
            let _ = writeln!(
                md,
                "| volume change at t = {:.2} | {:+.4} % |",
                e.time, e.volume_change_pct
            );
            let _ = writeln!(
                md,
                "| vertices at t = {:.2} / {:.2} / {:.2} | {} / {} / {} |",
                start_time, h.time, e.time, o.rows[0].vertices, h.vertices, e.vertices
            );
        }
        if let Some(e) = o.shape_error {
            let _ = writeln!(
                md,
                "| shape error at the end | {:.4} % of the radius |",
                100.0 * e
            );
        }
        let _ = writeln!(
            md,
            "| min angle over all steps | {:.2} deg |",
            fold(&o.rows, |r| r.quality.min_angle_deg, f64::min)
        );
        let _ = writeln!(
            md,
            "| lowest mean radius ratio over all steps | {:.4} |",
            fold(&o.rows, |r| r.quality.mean_radius_ratio, f64::min)
        );
        let _ = writeln!(
            md,
            "| most negative / positive volume change | {:+.4} % / {:+.4} % |",
            fold(&o.rows, |r| r.volume_change_pct, f64::min),
            fold(&o.rows, |r| r.volume_change_pct, f64::max)
        );
        let _ = writeln!(
            md,
            "| time per step (ms): advect, flux, sampling, prepare, CVT, conformation, dual, volume, measure, acceptance, retried attempts, keeping the advected surface | {:.2}, {:.2}, {:.2}, {:.2}, {:.2}, {:.2}, {:.2}, {:.2}, {:.2}, {:.2}, {:.2}, {:.2} |",
            1e3 * mean(&|r| r.timings.advect),
            1e3 * mean(&|r| r.timings.flux),
            1e3 * mean(&|r| r.timings.sampling),
            1e3 * mean(&|r| r.timings.prepare),
            1e3 * mean(&|r| r.timings.cvt),
            1e3 * mean(&|r| r.timings.conformation),
            1e3 * mean(&|r| r.timings.dual),
            1e3 * mean(&|r| r.timings.volume),
            1e3 * mean(&|r| r.timings.measure),
            1e3 * mean(&|r| r.timings.acceptance),
            1e3 * mean(&|r| r.timings.retried),
            1e3 * mean(&|r| r.timings.keep),
        );
        let retried_steps = o.rows.iter().filter(|r| r.retries > 0).count();
        let weakened = o
            .rows
            .iter()
            .filter(|r| r.anisotropy_factor.is_finite())
            .map(|r| r.anisotropy_factor)
            .reduce(f64::min);
        let _ = writeln!(
            md,
            "| remeshing retries: steps that retried, attempts refused, steps that kept the advected surface, lowest anisotropy factor kept (0: isotropic) | {retried_steps}, {}, {}, {} |",
            o.rows.iter().map(|r| r.retries).sum::<usize>(),
            o.rows.iter().filter(|r| r.kept_advected).count(),
            weakened.map_or("-".to_string(), |f| format!("{f}"))
        );
        let _ = writeln!(
            md,
            "| wall time of the case (checks included) | {:.1} s |",
            o.wall_seconds
        );
        let _ = writeln!(md, "\n![{0} plots]({0}/plots.png)\n", o.name);
    }
    let path = out.join("report.md");
    meniscus_io::write_atomic(&path, md.as_bytes()).map_err(|e| e.to_string())?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;
    use meniscus_pipeline::PhaseTimings;

    /// A coarse Enright case of 8 steps whose states at t = 0, 0.5, 0.75 and 1 are frames of
    /// the render strip.
    const SCENARIO: &str = "(
        name: \"enright\",
        description: \"coarse Enright steps\",
        surface: Sphere(center: (0.35, 0.35, 0.35), radius: 0.15, mean_edge: 0.04),
        field: Enright((period: 3.0, modulation: ElTopoSine)),
        dt: 0.125,
        steps: 8,
        tracker: (integrator: Rk4),
        output: (frame_every: 2),
    )";

    fn run(out: &Path, resume: bool, pause_after: Option<u64>) -> Result<Outcome, String> {
        let path = Path::new("validate-resume-check.ron");
        let scenario = Scenario::parse(SCENARIO, path).unwrap();
        let options = CaseOptions {
            quick: false,
            resume,
            pause_after,
        };
        run_scenario_case(&CASES[0], scenario, path, options, out)
    }

    /// What an outcome reports, wall times aside.
    fn untimed(outcome: &Outcome) -> String {
        let rows: Vec<MetricsRow> = outcome
            .rows
            .iter()
            .map(|r| MetricsRow {
                step_seconds: 0.0,
                timings: PhaseTimings::default(),
                ..r.clone()
            })
            .collect();
        let checks: Vec<(&str, bool)> = outcome
            .checks
            .iter()
            .map(|c| (c.what.as_str(), c.passed))
            .collect();
        format!(
            "{}\n{checks:?}\n{:?}\n{:?}\n{:?}\n{:?}",
            ron::ser::to_string(&rows).unwrap(),
            outcome.invariant_failures,
            outcome.shape_error,
            outcome.strip,
            outcome.paused
        )
    }

    #[test]
    fn a_paused_and_resumed_case_reports_what_an_uninterrupted_one_reports() {
        let (straight, parted) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
        let whole = run(straight.path(), false, None).unwrap();
        assert!(!whole.paused);
        assert_eq!(whole.rows.len(), 9);
        assert_eq!(whole.strip.len(), 4, "frames at t = 0, 0.5, 0.75 and 1");
        // Paused after 3 steps (off the checkpoint cadence), then after 3 more, then to the
        // end: each part goes on from the checkpoint the last one left.
        let first = run(parted.path(), false, Some(3)).unwrap();
        assert!(first.paused && first.rows.len() == 4);
        assert!(!first.checks[0].passed && first.checks[0].what.contains("paused at step 3"));
        assert!(run(parted.path(), true, Some(3)).unwrap().paused);
        let resumed = run(parted.path(), true, None).unwrap();
        assert_eq!(untimed(&whole), untimed(&resumed));
        // A finished case is reported from its checkpoint, without stepping: the checkpoint
        // (with its wall times) is not written again.
        let checkpoint = parted.path().join("enright").join(CASE_CHECKPOINT_FILE);
        let written = std::fs::read_to_string(&checkpoint).unwrap();
        let again = run(parted.path(), true, None).unwrap();
        assert_eq!(untimed(&whole), untimed(&again));
        assert_eq!(std::fs::read_to_string(&checkpoint).unwrap(), written);
        let csv = |dir: &Path| {
            let text = std::fs::read_to_string(dir.join("enright/metrics.csv")).unwrap();
            text.lines().count()
        };
        assert_eq!(csv(straight.path()), csv(parted.path()));
        // Without --resume the case starts again.
        assert!(run(parted.path(), false, Some(1)).unwrap().rows.len() == 2);
    }

    #[test]
    fn resuming_a_case_refuses_a_checkpoint_of_other_settings() {
        let dir = tempfile::tempdir().unwrap();
        run(dir.path(), false, Some(1)).unwrap();
        let path = Path::new("validate-resume-check.ron");
        let mut other = Scenario::parse(SCENARIO, path).unwrap();
        other.dt = 0.1;
        let options = CaseOptions {
            quick: false,
            resume: true,
            pause_after: None,
        };
        let message = match run_scenario_case(&CASES[0], other, path, options, dir.path()) {
            Ok(_) => panic!("resumed with another dt"),
            Err(e) => e,
        };
        let file = dir.path().join("enright").join(CASE_CHECKPOINT_FILE);
        assert!(
            message.starts_with(&file.display().to_string()),
            "{message}"
        );
        assert!(message.contains("other settings"), "{message}");
    }

    /// The shape error is measured where the flow brings the surface back: Enright's whole
    /// period and the rotation's whole turn, not the curl-noise flows, nor half a period.
    #[test]
    fn only_returning_flows_have_a_shape_error() {
        let dir = workspace_root().join("fixtures/scenarios");
        let load = |name: &str| {
            Scenario::load(&dir.join(format!("{name}.ron"))).unwrap_or_else(|e| panic!("{e}"))
        };
        for (name, returns) in [
            ("enright", true),
            ("rotation", true),
            ("curl-noise", false),
            ("curl-noise-3d", false),
            ("merge", false),
        ] {
            assert_eq!(returns_to_start(&load(name)), returns, "{name}");
        }
        let mut half = load("enright");
        half.steps /= 2;
        assert!(!returns_to_start(&half));
    }
}
