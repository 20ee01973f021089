//! What a reader checks before it hands back a mesh, and the minimal checks a writer makes.

use glam::DVec3;
use meniscus_mesh::{MeshError, Openness, TriMesh};

/// Which surfaces a reader accepts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SurfaceKind {
    /// A closed, oriented, manifold surface ([`TriMesh::try_new`]).
    #[default]
    Closed,
    /// An oriented manifold surface that may have boundary edges
    /// ([`TriMesh::try_new_with`] with [`Openness::AllowBoundary`]).
    Open,
    /// A triangle soup ([`TriMesh::new_unchecked`]), checked only so that it is safe to use:
    /// every index in range, every coordinate finite, at most `u32::MAX` vertices. Degenerate,
    /// repeated, non-manifold or inconsistently oriented triangles are accepted.
    Soup,
}

/// Options of the mesh readers.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ReadOptions {
    /// Which surfaces are accepted (closed by default).
    pub surface: SurfaceKind,
}

impl ReadOptions {
    /// Options accepting the given kind of surface.
    pub fn new(surface: SurfaceKind) -> Self {
        Self { surface }
    }
}

/// Builds the mesh `kind` asks for, or the first reason it cannot be one.
pub(crate) fn build_mesh(
    positions: Vec<DVec3>,
    triangles: Vec<[u32; 3]>,
    kind: SurfaceKind,
) -> Result<TriMesh, MeshError> {
    match kind {
        SurfaceKind::Closed => TriMesh::try_new(positions, triangles),
        SurfaceKind::Open => TriMesh::try_new_with(positions, triangles, Openness::AllowBoundary),
        SurfaceKind::Soup => {
            check_soup(&positions, &triangles)?;
            Ok(TriMesh::new_unchecked(positions, triangles))
        }
    }
}

/// The checks that make a soup safe to index and to write: vertex count within `u32`, finite
/// coordinates, indices in range. Reports the first failure in vertex, then triangle order.
pub(crate) fn check_soup(positions: &[DVec3], triangles: &[[u32; 3]]) -> Result<(), MeshError> {
    if u32::try_from(positions.len()).is_err() {
        return Err(MeshError::TooManyVertices {
            count: positions.len(),
        });
    }
    if let Some(vertex) = positions.iter().position(|p| !p.is_finite()) {
        return Err(MeshError::NonFiniteCoordinate { vertex });
    }
    for (triangle, corners) in triangles.iter().enumerate() {
        if let Some(&vertex) = corners.iter().find(|&&v| v as usize >= positions.len()) {
            return Err(MeshError::IndexOutOfRange {
                triangle,
                vertex,
                vertex_count: positions.len(),
            });
        }
    }
    Ok(())
}
