//! Optimises random seeds on a sphere or a torus and prints the report:
//! `cargo run --release --example optimise -p meniscus-cvt -- SHAPE SEEDS LLOYD LBFGS [THREADS] [FACTOR]`
//! (SHAPE: sphere, sphere128 (the benchmark mesh) or torus; FACTOR > 0 runs in 6-D).
#![allow(clippy::print_stdout)]

use glam::DVec3;
use meniscus_cvt::{CvtConfig, Dimension, optimise, random_surface_points};
use meniscus_mesh::generators::{TorusParams, icosphere, torus};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let arg = |i: usize, d: &str| args.get(i).cloned().unwrap_or_else(|| d.to_string());
    let shape = arg(1, "sphere");
    let n: usize = arg(2, "10000").parse().expect("SEEDS");
    let lloyd: usize = arg(3, "5").parse().expect("LLOYD");
    let lbfgs: usize = arg(4, "30").parse().expect("LBFGS");
    let threads: usize = arg(5, "1").parse().expect("THREADS");
    let factor: f64 = arg(6, "0").parse().expect("FACTOR");
    let mesh = match shape.as_str() {
        "sphere" => icosphere(DVec3::ZERO, 1.0, 64),
        "sphere128" => icosphere(DVec3::ZERO, 1.0, 128),
        "torus" => torus(&TorusParams::default()).expect("torus"),
        other => panic!("unknown shape {other}"),
    };
    let seeds = random_surface_points(&mesh, n, 7).expect("seeds");
    let config = CvtConfig {
        lloyd_iterations: lloyd,
        lbfgs_iterations: lbfgs,
        dimension: if factor > 0.0 {
            Dimension::Anisotropic {
                factor,
                max_scaled_curvature: None,
            }
        } else {
            Dimension::Isotropic
        },
        lbfgs_memory: std::env::var("MEMORY").map_or(7, |m| m.parse().expect("MEMORY")),
        ..CvtConfig::default()
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool");
    let (_, report) = pool
        .install(|| optimise(&mesh, seeds, &config))
        .expect("optimise");
    println!("triangles {}", mesh.triangle_count());
    for r in &report.iterations {
        println!(
            "{:?} {:3} F {:.6e} |g| {:.3e} F*N/A^2 {:.5} evals {:3} t {:.2}s",
            r.phase,
            r.iteration,
            r.energy,
            r.gradient_norm,
            r.normalised_energy,
            r.rvd_evaluations,
            r.seconds
        );
    }
    println!(
        "final F*N/A^2 {:?}, evals {}, total {:.2}s",
        report.final_normalised_energy, report.rvd_evaluations, report.seconds
    );
    println!("lloyd {:?}", report.lloyd);
    println!("lbfgs {:?} ({:?})", report.lbfgs, report.lbfgs_termination);
}
