//! Distances between surfaces, for reports: how far a remeshed or tracked surface is from a
//! reference one.

use glam::DVec3;
use meniscus_cvt::{CvtError, SurfaceProjector};
use meniscus_mesh::TriMesh;
use rayon::prelude::*;

/// The symmetric Hausdorff distance between two surfaces, estimated on samples: from every
/// vertex, edge midpoint and triangle centroid of each surface to the nearest point of the
/// other (exact nearest points through a BVH). A lower bound of the true distance that is
/// tight when the samples are denser than the surfaces' curvature: both are meshes of
/// comparable resolution here. Fails on an empty mesh.
pub fn hausdorff_distance(a: &TriMesh, b: &TriMesh) -> Result<f64, CvtError> {
    let to_b = SurfaceProjector::new(b)?;
    let to_a = SurfaceProjector::new(a)?;
    Ok(one_sided(a, &to_b).max(one_sided(b, &to_a)))
}

/// Largest distance from the samples of `from` to the surface behind `to`.
fn one_sided(from: &TriMesh, to: &SurfaceProjector) -> f64 {
    samples(from)
        .par_iter()
        .map(|&q| {
            to.project(q)
                .map_or(f64::INFINITY, |p| p.distance_squared.sqrt())
        })
        .reduce(|| 0.0, f64::max)
}

/// Vertices, edge midpoints (each edge once per triangle side) and triangle centroids.
fn samples(mesh: &TriMesh) -> Vec<DVec3> {
    let mut out = mesh.positions().to_vec();
    out.reserve(4 * mesh.triangle_count());
    for t in 0..mesh.triangle_count() {
        let [a, b, c] = mesh.triangle_corners(t);
        out.extend([
            (a + b) * 0.5,
            (b + c) * 0.5,
            (c + a) * 0.5,
            (a + b + c) / 3.0,
        ]);
    }
    out
}
