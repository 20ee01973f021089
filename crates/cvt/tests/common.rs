//! Shared fixtures of the integration tests: shapes, seeds, the slow-test switch.
#![allow(dead_code)]

use glam::DVec3;
use meniscus_mesh::TriMesh;
use meniscus_mesh::generators::{
    BumpyBlobParams, EllipsoidParams, TorusParams, bumpy_blob, ellipsoid, icosphere, torus,
};

/// Whether the heavy variants run (`MENISCUS_SLOW_TESTS=1`).
pub fn slow() -> bool {
    std::env::var("MENISCUS_SLOW_TESTS").is_ok_and(|v| v == "1")
}

/// The named test shapes: a unit sphere off the origin, a torus, a bumpy blob, an ellipsoid.
pub fn shape(name: &str) -> TriMesh {
    match name {
        "sphere" => icosphere(DVec3::new(0.1, -0.2, 0.3), 1.0, 16),
        "sphere64" => icosphere(DVec3::ZERO, 1.0, 64),
        "torus" => torus(&TorusParams {
            minor_radius: 0.35,
            target_edge: 0.08,
            ..TorusParams::default()
        })
        .expect("torus"),
        "torus_fine" => torus(&TorusParams {
            minor_radius: 0.35,
            target_edge: 0.03,
            ..TorusParams::default()
        })
        .expect("torus"),
        "blob" => bumpy_blob(&BumpyBlobParams {
            target_edge: 0.1,
            radial_noise: 0.2,
            ..BumpyBlobParams::default()
        })
        .expect("blob"),
        "ellipsoid" => ellipsoid(&EllipsoidParams::default()).expect("ellipsoid"),
        other => panic!("unknown shape {other}"),
    }
}

/// Bounding-box diagonal.
pub fn diagonal(mesh: &TriMesh) -> f64 {
    let (lo, hi) = mesh.bounding_box().expect("non-empty");
    (hi - lo).length()
}
