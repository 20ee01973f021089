//! The normalised CVT energy `F · N / A²` per iteration on a generated shape, for tuning the
//! optimiser: `cargo run --release -p meniscus-cvt --example convergence -- SHAPE N
//! [LLOYD] [LBFGS] [MEMORY] [SEED] [SAMPLING]` with SHAPE `sphere` (icosphere of frequency
//! 120, 288,000 triangles) or `torus` (minor radius 0.35, 289,432 triangles), defaults 5
//! Lloyd, 30 L-BFGS, memory 7, seed 1, SAMPLING `stratified` (or `random`).
#![allow(clippy::print_stdout)]

use glam::DVec3;
use meniscus_cvt::{
    CvtConfig, CvtDomain, optimise_on, random_surface_points, stratified_surface_points,
};
use meniscus_mesh::generators::{TorusParams, icosphere, torus};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |k: usize, default: usize| {
        args.get(k)
            .map_or(default, |s| s.parse().expect("a whole number"))
    };
    let mesh = match args.first().map_or("sphere", String::as_str) {
        "sphere" => icosphere(DVec3::ZERO, 1.0, 120),
        "torus" => torus(&TorusParams {
            minor_radius: 0.35,
            target_edge: 0.0105,
            ..TorusParams::default()
        })
        .expect("torus"),
        other => panic!("unknown shape {other}"),
    };
    let n = arg(1, 10_000);
    let config = CvtConfig {
        lloyd_iterations: arg(2, 5),
        lbfgs_iterations: arg(3, 30),
        lbfgs_memory: arg(4, 7),
        ..CvtConfig::default()
    };
    let seed = arg(5, 1) as u64;
    let seeds = match args.get(6).map_or("stratified", String::as_str) {
        "stratified" => stratified_surface_points(&mesh, n, seed),
        "random" => random_surface_points(&mesh, n, seed),
        other => panic!("unknown sampling {other}"),
    }
    .expect("seeds");
    let domain = CvtDomain::isotropic(&mesh).expect("domain");
    let (_, report) = optimise_on(&domain, &seeds, &config).expect("optimise");
    for r in &report.iterations {
        println!(
            "{:?} {:>3} {:.6} evals {:>3} t {:.2}",
            r.phase, r.iteration, r.normalised_energy, r.rvd_evaluations, r.seconds
        );
    }
    println!(
        "triangles {} seeds {n} final {:.6} evaluations {} seconds {:.2}",
        mesh.triangle_count(),
        report.final_normalised_energy.unwrap_or(f64::NAN),
        report.rvd_evaluations,
        report.seconds
    );
}
