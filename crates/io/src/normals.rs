//! Per-vertex normals for rendering.

use glam::DVec3;
use meniscus_mesh::TriMesh;

/// The mesh's area-weighted unit vertex normals ([`TriMesh::vertex_normals`]), with `+Z` where
/// the sum vanishes (an unused vertex, or triangles that cancel out), so that every normal is
/// a unit vector as glTF requires.
pub fn vertex_normals(mesh: &TriMesh) -> Vec<DVec3> {
    mesh.vertex_normals()
        .into_iter()
        .map(|n| if n == DVec3::ZERO { DVec3::Z } else { n })
        .collect()
}
