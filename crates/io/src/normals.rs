//! Per-vertex normals for rendering.

use glam::DVec3;
use meniscus_mesh::TriMesh;

/// Area-weighted unit vertex normals: each vertex gets the normalised sum of `(b − a) × (c − a)`
/// over its triangles (twice the area times the unit normal), summed in triangle order so the
/// result is deterministic.
///
/// A vertex whose sum vanishes (no triangle uses it, or its triangles cancel out) gets `+Z`, so
/// that every normal is a unit vector as glTF requires. Triangles with an index out of range
/// are skipped.
pub fn vertex_normals(mesh: &TriMesh) -> Vec<DVec3> {
    let positions = mesh.positions();
    let mut sums = vec![DVec3::ZERO; positions.len()];
    for &[a, b, c] in mesh.triangles() {
        let (a, b, c) = (a as usize, b as usize, c as usize);
        if a >= positions.len() || b >= positions.len() || c >= positions.len() {
            continue;
        }
        let weighted = (positions[b] - positions[a]).cross(positions[c] - positions[a]);
        sums[a] += weighted;
        sums[b] += weighted;
        sums[c] += weighted;
    }
    sums.into_iter()
        .map(|sum| sum.try_normalize().unwrap_or(DVec3::Z))
        .collect()
}
