//! Typed errors of mesh validation, each naming the offending element.

use std::fmt;

/// Why a list of positions and triangles is not an acceptable surface.
///
/// Every variant names the first offending element (vertex index, triangle index, or the edge
/// as its two vertex indices) so that a caller can point at it.
#[derive(Clone, Debug, PartialEq)]
pub enum MeshError {
    /// The mesh has no triangles.
    Empty,
    /// Triangle `triangle` refers to vertex `vertex`, but there are only `vertex_count`.
    IndexOutOfRange {
        /// Index of the triangle.
        triangle: usize,
        /// The out-of-range vertex index it holds.
        vertex: u32,
        /// Number of vertices in the mesh.
        vertex_count: usize,
    },
    /// Vertex `vertex` has a NaN or infinite coordinate.
    NonFiniteCoordinate {
        /// Index of the vertex.
        vertex: usize,
    },
    /// Triangle `triangle` repeats a vertex index, or its three corners are collinear
    /// (zero area relative to its longest edge, see [`crate::TriMesh::DEGENERACY_TOLERANCE`]).
    DegenerateTriangle {
        /// Index of the triangle.
        triangle: usize,
    },
    /// Triangle `triangle` uses the same three vertices as the earlier triangle `first`.
    RepeatedTriangle {
        /// Index of the earlier triangle.
        first: usize,
        /// Index of the repeating triangle.
        triangle: usize,
    },
    /// The edge `(a, b)` is shared by more than two triangles (`triangles` lists three of them).
    NonManifoldEdge {
        /// Smaller vertex index of the edge.
        a: u32,
        /// Larger vertex index of the edge.
        b: u32,
        /// Three triangles that share the edge.
        triangles: [usize; 3],
    },
    /// Triangles `first` and `second` traverse their shared edge `(a, b)` in the same
    /// direction: their orientations disagree.
    InconsistentOrientation {
        /// Start vertex of the directed edge both triangles hold.
        a: u32,
        /// End vertex of the directed edge both triangles hold.
        b: u32,
        /// First triangle holding the directed edge.
        first: usize,
        /// Second triangle holding the directed edge.
        second: usize,
    },
    /// The edge `(a, b)` of triangle `triangle` has no neighbour: the surface is open.
    OpenBoundary {
        /// Start vertex of the boundary edge (as the triangle traverses it).
        a: u32,
        /// End vertex of the boundary edge.
        b: u32,
        /// The one triangle holding the edge.
        triangle: usize,
    },
    /// Vertex `vertex` is not used by any triangle.
    UnreferencedVertex {
        /// Index of the vertex.
        vertex: usize,
    },
    /// The triangles around vertex `vertex` form more than one fan (a pinch point).
    NonManifoldVertex {
        /// Index of the vertex.
        vertex: usize,
    },
    /// There are more vertices than a `u32` index can address.
    TooManyVertices {
        /// Number of vertices given.
        count: usize,
    },
    /// There are more triangles than the `u32` corner numbering of
    /// [`crate::adjacency::Adjacency`] can address (see
    /// [`crate::adjacency::Adjacency::MAX_TRIANGLES`]).
    TooManyTriangles {
        /// Number of triangles given.
        count: usize,
    },
}

impl fmt::Display for MeshError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MeshError::Empty => write!(f, "the mesh has no triangles"),
            MeshError::IndexOutOfRange {
                triangle,
                vertex,
                vertex_count,
            } => write!(
                f,
                "triangle {triangle} refers to vertex {vertex}, but the mesh has {vertex_count} vertices"
            ),
            MeshError::NonFiniteCoordinate { vertex } => {
                write!(f, "vertex {vertex} has a non-finite coordinate")
            }
            MeshError::DegenerateTriangle { triangle } => {
                write!(
                    f,
                    "triangle {triangle} is degenerate (repeated or collinear corners)"
                )
            }
            MeshError::RepeatedTriangle { first, triangle } => {
                write!(
                    f,
                    "triangle {triangle} repeats the vertices of triangle {first}"
                )
            }
            MeshError::NonManifoldEdge { a, b, triangles } => write!(
                f,
                "edge ({a}, {b}) is shared by more than two triangles (at least {}, {}, {})",
                triangles[0], triangles[1], triangles[2]
            ),
            MeshError::InconsistentOrientation {
                a,
                b,
                first,
                second,
            } => write!(
                f,
                "triangles {first} and {second} both traverse edge {a} -> {b}: inconsistent orientation"
            ),
            MeshError::OpenBoundary { a, b, triangle } => write!(
                f,
                "edge ({a}, {b}) of triangle {triangle} has no neighbour: the surface is open"
            ),
            MeshError::UnreferencedVertex { vertex } => {
                write!(f, "vertex {vertex} is not used by any triangle")
            }
            MeshError::NonManifoldVertex { vertex } => {
                write!(
                    f,
                    "the triangles around vertex {vertex} form more than one fan"
                )
            }
            MeshError::TooManyVertices { count } => {
                write!(f, "{count} vertices exceed the u32 index range")
            }
            MeshError::TooManyTriangles { count } => {
                write!(f, "{count} triangles exceed the u32 corner numbering")
            }
        }
    }
}

impl std::error::Error for MeshError {}
