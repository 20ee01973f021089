//! `cargo xtask bench <what>`: throughput figures written as JSON under `target/bench/`.
//!
//! Each figure is the median of several timed repetitions after a warm-up, measured for every
//! requested thread count in one run, so ratios between thread counts are meaningful.

use std::path::PathBuf;
use std::time::Instant;

use glam::DVec3;
use meniscus_mesh::generators::icosphere;
use serde::Serialize;

use crate::{Args, workspace_root};

/// Entry point of `cargo xtask bench`.
pub fn command(args: &Args) -> Result<(), String> {
    args.only(&["out", "threads"])?;
    let what = args
        .positional
        .first()
        .map(String::as_str)
        .ok_or("bench needs a target: advection")?;
    let threads: Vec<usize> = match args.value("threads") {
        Some(list) => list
            .split(',')
            .map(|t| {
                t.trim()
                    .parse::<usize>()
                    .map_err(|_| format!("--threads: cannot read {t:?}"))
            })
            .collect::<Result<_, _>>()?,
        None => vec![1, 2],
    };
    let default_out = workspace_root()
        .join("target/bench")
        .join(format!("{what}.json"));
    let out = args.value("out").map(PathBuf::from).unwrap_or(default_out);
    let json = match what {
        "advection" => serde_json::to_string_pretty(&advection(&threads)?),
        other => return Err(format!("unknown benchmark {other:?} (known: advection)")),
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
