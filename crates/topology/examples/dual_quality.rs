//! Quality and timing of the dual surface after 5 Lloyd steps from random seeds, on the
//! icosphere and the torus at 10k seeds (the figures of the remeshing issue's report):
//! `cargo run --release -p meniscus-topology --example dual_quality [SEEDS]`.
//!
//! Times are single runs (the criterion bench `conform_dual` measures them properly).

#![allow(clippy::print_stdout)]

#[path = "../tests/common/mod.rs"]
mod common;

use std::time::Instant;

use common::*;
use meniscus_mesh::QualityReport;
use meniscus_rvd::{RestrictedVoronoi, RvdConfig, Surface};
use meniscus_topology::{ConformationConfig, check_conformation, conform, dual_surface};

fn main() {
    let count: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(10_000);
    println!(
        "| shape | seeds | triangles in | violations after Lloyd | inserted | RVD + check ms | conform ms | dual ms | min angle ° | mean radius ratio | min radius ratio | valence 6 % |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    for (name, mesh, _) in shapes(true).into_iter().take(2) {
        let seeds = to_points(&lloyd(&mesh, random_points_on(&mesh, count, 11), 5));
        let surface = Surface::from_mesh(&mesh).expect("surface");
        let t0 = Instant::now();
        let rvd = RestrictedVoronoi::new(&surface, &seeds, &RvdConfig::default()).expect("rvd");
        let ta = t0.elapsed().as_secs_f64() * 1e3;
        let diagram = rvd.diagram();
        let tb = t0.elapsed().as_secs_f64() * 1e3;
        let combinatorics = diagram.combinatorics();
        let tc = t0.elapsed().as_secs_f64() * 1e3;
        let check = check_conformation(&combinatorics, seeds.len());
        let check_ms = t0.elapsed().as_secs_f64() * 1e3;
        let tcvt = Instant::now();
        let _ = rvd.cvt();
        let cvt_ms = tcvt.elapsed().as_secs_f64() * 1e3;
        println!(
            "<!-- {name}: new {ta:.1} ms, diagram {:.1} ms, combinatorics {:.1} ms, check {:.1} ms; one cvt pass {cvt_ms:.1} ms -->",
            tb - ta,
            tc - tb,
            check_ms - tc
        );
        let t1 = Instant::now();
        let fixed = conform(
            &surface,
            &seeds,
            &RvdConfig::default(),
            &ConformationConfig::default(),
        )
        .expect("conform");
        let conform_ms = t1.elapsed().as_secs_f64() * 1e3;
        let t2 = Instant::now();
        let dual = dual_surface(&fixed.combinatorics, &fixed.seeds, &|p| p).expect("dual");
        let dual_ms = t2.elapsed().as_secs_f64() * 1e3;
        let q = QualityReport::of(dual.mesh());
        println!(
            "| {name} | {count} | {} | {} | {} | {check_ms:.1} | {conform_ms:.1} | {dual_ms:.1} | {:.2} | {:.4} | {:.3} | {:.1} |",
            mesh.triangle_count(),
            check.counts.total(),
            fixed.report.inserted.total(),
            q.min_angle_deg,
            q.mean_radius_ratio,
            q.min_radius_ratio,
            q.percent_valence_6
        );
    }
}
