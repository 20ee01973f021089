//! Closed triangle surfaces in f64: the `TriMesh` type every other meniscus crate speaks.
//!
//! A [`TriMesh`] is a list of `glam::DVec3` positions and `[u32; 3]` triangles. Its validating
//! constructor ([`TriMesh::try_new`]) guarantees a closed, consistently oriented, edge-manifold
//! surface and names the first offending element otherwise ([`MeshError`]). The submodules
//! hold the connectivity ([`adjacency`]: edges, triangle neighbours, vertex one-rings), the
//! global measures ([`measures`]: components, Euler characteristic, genus, volume, area), the
//! quality metrics every report uses ([`quality`]), four mutating filters for advected
//! surfaces ([`refine`]: long edges split; [`collapse`]: short edges collapsed; [`flip`]:
//! edges flipped for larger angles; [`smooth`]: vertices moved along the surface; one error
//! type for all four, [`filter::FilterError`]), the shape
//! generators of tests and fixtures ([`generators`]) and a deterministic random generator
//! ([`rng`]).
//!
//! This crate knows nothing of files, velocity fields or Voronoi diagrams.

pub mod adjacency;
mod closest;
pub mod collapse;
mod error;
pub mod filter;
pub mod flip;
pub mod generators;
pub mod measures;
pub mod quality;
pub mod refine;
pub mod rng;
pub mod smooth;
mod trimesh;

pub use adjacency::Adjacency;
pub use closest::closest_on_triangle;
pub use error::MeshError;
pub use measures::{ComponentMeasures, Components, SurfaceMeasures};
pub use quality::QualityReport;
pub use trimesh::{Openness, TriMesh, repeated_triangle};
