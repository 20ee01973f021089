//! The figures of the Enright sphere: `S_adv` the icosphere of radius 0.15 at frequency 72,
//! `S_new` the frequency-18 icosphere (its vertices are vertices of `S_adv`, mean edge about
//! 0.010), the seeds its vertices. Prints the volume error before and after
//! [`optimise_volume`], the triangle quality before and after, and the time per call (wall
//! clock, and the process's CPU time from `/proc/self/stat` on Linux, which a loaded machine
//! disturbs less): `cargo run --release -p meniscus-volume --example enright [REPEATS]`
//! (`RAYON_NUM_THREADS` sets the threads).
#![allow(clippy::print_stdout)]

use std::time::Instant;

use glam::DVec3;
use meniscus_mesh::QualityReport;
use meniscus_mesh::generators::icosphere;
use meniscus_volume::{VolumeConfig, local_volumes, optimise_volume};

/// CPU seconds used by this process so far (user + system; 0 where `/proc` is missing).
fn cpu_seconds() -> f64 {
    const TICKS_PER_SECOND: f64 = 100.0;
    std::fs::read_to_string("/proc/self/stat")
        .ok()
        .and_then(|s| {
            // Fields after the parenthesised command name; utime and stime are 14th and 15th.
            let rest = s.rsplit_once(')')?.1;
            let fields: Vec<&str> = rest.split_whitespace().collect();
            let utime: f64 = fields.get(11)?.parse().ok()?;
            let stime: f64 = fields.get(12)?.parse().ok()?;
            Some((utime + stime) / TICKS_PER_SECOND)
        })
        .unwrap_or(0.0)
}

fn main() {
    let repeats: usize = std::env::args()
        .nth(1)
        .map_or(5, |s| s.parse().expect("REPEATS is a number"));
    let centre = DVec3::splat(0.35);
    let radius = 0.15;
    let s_adv = icosphere(centre, radius, 72);
    let s_new = icosphere(centre, radius, 18);
    let seeds = s_new.positions().to_vec();
    println!(
        "S_adv: {} vertices, {} triangles; S_new: {} vertices, mean edge {:.5}",
        s_adv.vertex_count(),
        s_adv.triangle_count(),
        s_new.vertex_count(),
        s_new.mean_edge_length()
    );
    let t = Instant::now();
    let local = local_volumes(&s_new, &s_adv, &seeds).expect("local volumes");
    println!(
        "local_volumes: {:.1} ms; walls {}, closings {:?}",
        1e3 * t.elapsed().as_secs_f64(),
        local.walls,
        local.closings
    );
    for (name, config) in [
        ("default", VolumeConfig::default()),
        (
            "global (target V(S_adv))",
            VolumeConfig {
                target_volume: Some(s_adv.signed_volume()),
                ..VolumeConfig::default()
            },
        ),
    ] {
        let mut times = Vec::new();
        let mut last = None;
        let cpu = cpu_seconds();
        for _ in 0..repeats.max(1) {
            let t = Instant::now();
            let out = optimise_volume(&s_new, &s_adv, &seeds, &config).expect("optimise");
            times.push(t.elapsed().as_secs_f64());
            last = Some(out);
        }
        let cpu_per_call = (cpu_seconds() - cpu) / times.len() as f64;
        times.sort_by(f64::total_cmp);
        let (mesh, report) = last.expect("one run");
        let q0 = QualityReport::of(&s_new);
        let q1 = QualityReport::of(&mesh);
        println!(
            "\n[{name}] median {:.1} ms wall per call, {:.1} ms CPU per call ({} runs, {} threads)",
            1e3 * times[times.len() / 2],
            1e3 * cpu_per_call,
            times.len(),
            rayon::current_num_threads()
        );
        println!(
            "  volume error (V(S_new) - V(S_adv)) / V(S_adv): before {:+.5} %, after {:+.3e} %",
            100.0 * report.before.relative_volume_difference,
            100.0 * report.after.relative_volume_difference
        );
        println!(
            "  RMS V_i: before {:.4e}, after {:.4e} (ratio {:.2e}); sum V_i^2 {:.4e} -> {:.4e}",
            report.before.rms,
            report.after.rms,
            report.after.rms / report.before.rms,
            report.before.sum_of_squares,
            report.after.sum_of_squares
        );
        println!(
            "  iterations {}, evaluations {}, CG {}, stop {:?}, max |d| {:.3e} ({:.4} h)",
            report.iterations,
            report.evaluations,
            report.linear_iterations,
            report.stop,
            report.max_offset,
            report.max_relative_offset
        );
        if let Some(g) = &report.global {
            println!(
                "  global: offset {:.3e}, V error {:+.3e} % -> {:+.3e} %",
                g.offset,
                100.0 * (g.volume_before / g.target_volume - 1.0),
                100.0 * (g.volume_after / g.target_volume - 1.0),
            );
        }
        let radial = mesh
            .positions()
            .iter()
            .map(|p| (p.distance(centre) - radius).abs())
            .fold(0.0, f64::max);
        println!("  max distance to the sphere: {radial:.3e}");
        println!(
            "  quality: min angle {:.4} -> {:.4} deg, mean radius ratio {:.6} -> {:.6}, min radius ratio {:.5} -> {:.5}",
            q0.min_angle_deg,
            q1.min_angle_deg,
            q0.mean_radius_ratio,
            q1.mean_radius_ratio,
            q0.min_radius_ratio,
            q1.min_radius_ratio
        );
        println!(
            "  adv diagram {:.1} ms of {:.1} ms",
            1e3 * report.seconds_advected,
            1e3 * report.seconds
        );
    }
}
