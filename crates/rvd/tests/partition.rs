//! Partition identity: the cell masses sum to the surface area (1e-12 relative), on meshes
//! and seed sets of several sizes, up to 100k seeds on the 327,680-triangle sphere (about a
//! second in release mode).

mod common;

use common::*;
use glam::DVec3;
use meniscus_mesh::TriMesh;
use meniscus_mesh::rng::SplitMix64;
use meniscus_rvd::{Point, RestrictedVoronoi, RvdConfig, Surface};

fn check<const D: usize>(name: &str, surface: &Surface<D>, seeds: &[Point<D>]) {
    let rvd = RestrictedVoronoi::new(surface, seeds, &RvdConfig::default()).unwrap();
    let cvt = rvd.cvt();
    let total: f64 = cvt.cells.iter().map(|c| c.mass).sum();
    let area = surface.area();
    assert!(
        (total - area).abs() <= 1e-12 * area,
        "{name}: cells {total} vs surface {area}"
    );
    assert!(
        cvt.cells.iter().all(|c| c.mass >= 0.0),
        "{name}: negative mass"
    );
}

fn sphere_seeds(count: usize, seed: u64) -> Vec<Point<3>> {
    let mut rng = SplitMix64::new(seed);
    (0..count).map(|_| rng.unit_vector().to_array()).collect()
}

#[test]
fn partition_identity() {
    let mesh = meniscus_mesh::generators::icosphere(DVec3::ZERO, 1.0, 32);
    let surface = Surface::from_mesh(&mesh).unwrap();
    for count in [1, 2, 10, 1000, 5000] {
        check(
            &format!("sphere/{count}"),
            &surface,
            &sphere_seeds(count, count as u64),
        );
    }
    let torus = torus(0.1);
    let surface = Surface::from_mesh(&torus).unwrap();
    let (points, _) = surface_points(&torus, 2000, 0.05, 3);
    check("torus/2000", &surface, &to_points3(&points));
    let blob: TriMesh = bumpy(0.1, 9);
    let (lo, hi) = blob.bounding_box().unwrap();
    let s = 0.04 * (hi - lo).length();
    let lifted = Surface::lifted(&blob, s).unwrap();
    let (points, normals) = surface_points(&blob, 3000, 0.0, 4);
    check(
        "bumpy/6d/3000",
        &lifted,
        &meniscus_rvd::lift_seeds(&points, &normals, s).unwrap(),
    );
}

#[test]
fn partition_identity_benchmark_sphere() {
    let mesh = meniscus_mesh::generators::icosphere(DVec3::ZERO, 1.0, 128);
    let surface = Surface::from_mesh(&mesh).unwrap();
    check("sphere-327k/100k", &surface, &sphere_seeds(100_000, 7));
}
