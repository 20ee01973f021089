//! Times the projector (development aid): `cargo run --release --example projbench -p meniscus-cvt`.
#![allow(clippy::print_stdout)]
use std::time::Instant;

use glam::DVec3;
use meniscus_cvt::{SurfaceProjector, random_surface_points};
use meniscus_mesh::generators::icosphere;

fn main() {
    let mesh = icosphere(DVec3::ZERO, 1.0, 128);
    let t0 = Instant::now();
    let projector = SurfaceProjector::new(&mesh).expect("projector");
    println!("build {:?}", t0.elapsed());
    let pts = random_surface_points(&mesh, 100_000, 3).expect("points");
    let queries: Vec<DVec3> = pts.iter().map(|p| *p * 0.999).collect();
    let t0 = Instant::now();
    let proj: Vec<_> = queries
        .iter()
        .map(|&q| projector.project(q).expect("finite"))
        .collect();
    println!("no hint {:?}", t0.elapsed());
    let moved: Vec<DVec3> = queries
        .iter()
        .map(|&q| (q + DVec3::splat(0.005)) * 0.999)
        .collect();
    let t0 = Instant::now();
    let mut s = 0.0;
    for (q, p) in moved.iter().zip(&proj) {
        s += projector
            .project_from(*q, p.triangle)
            .expect("finite")
            .distance_squared;
    }
    println!("hint {:?} {s}", t0.elapsed());
    let mut order: Vec<usize> = (0..moved.len()).collect();
    order.sort_by_key(|&i| proj[i].triangle);
    let t0 = Instant::now();
    let mut s = 0.0;
    for &i in &order {
        s += projector
            .project_from(moved[i], proj[i].triangle)
            .expect("finite")
            .distance_squared;
    }
    println!("hint sorted by triangle {:?} {s}", t0.elapsed());
    let hints: Vec<u32> = proj.iter().map(|p| p.triangle).collect();
    let t0 = Instant::now();
    let all = projector.project_all_from(&moved, &hints);
    println!("project_all_from {:?} {}", t0.elapsed(), all.len());
}
