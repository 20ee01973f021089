//! Random seeds on a mesh, uniform by area, from a [`SplitMix64`] seed: for tests,
//! benchmarks and remeshing from scratch.

use glam::DVec3;
use meniscus_mesh::TriMesh;
use meniscus_mesh::rng::SplitMix64;

use crate::CvtError;

/// `count` points drawn uniformly by area on `mesh` (a triangle with probability
/// proportional to its area, then a uniform point in it), the same for the same `seed`.
/// Fails on a mesh with no triangle, a bad index or a zero or non-finite area.
pub fn random_surface_points(
    mesh: &TriMesh,
    count: usize,
    seed: u64,
) -> Result<Vec<DVec3>, CvtError> {
    let positions = mesh.positions();
    let triangles = mesh.triangles();
    if triangles.is_empty() {
        return Err(CvtError::EmptyMesh);
    }
    for (triangle, tri) in triangles.iter().enumerate() {
        if let Some(&vertex) = tri.iter().find(|&&v| v as usize >= positions.len()) {
            return Err(CvtError::BadTriangle { triangle, vertex });
        }
    }
    // Cumulative areas, in triangle order.
    let mut cumulative = Vec::with_capacity(triangles.len());
    let mut total = 0.0;
    for t in 0..triangles.len() {
        let [a, b, c] = mesh.triangle_corners(t);
        total += 0.5 * (b - a).cross(c - a).length();
        cumulative.push(total);
    }
    if !(total > 0.0 && total.is_finite()) {
        return Err(CvtError::DegenerateMesh { area: total });
    }
    let mut rng = SplitMix64::new(seed);
    let last = triangles.len() - 1;
    Ok((0..count)
        .map(|_| {
            let r = rng.next_f64() * total;
            // First triangle whose cumulative area exceeds r (zero-area ones never do).
            let t = cumulative.partition_point(|&c| c <= r).min(last);
            let [a, b, c] = mesh.triangle_corners(t);
            // Uniform in the triangle: sqrt of one uniform picks the distance from a.
            let s = rng.next_f64().sqrt();
            let u = rng.next_f64();
            a * (1.0 - s) + b * (s * (1.0 - u)) + c * (s * u)
        })
        .collect())
}
