//! Topology of restricted Voronoi remeshing: checks that what the RVD gives can be turned
//! into a manifold surface, the dual surface itself, and checks of the result.
//!
//! - [`conformation`]: the topological ball property of a restricted Voronoi diagram
//!   ([`check_conformation`]) and its repair by seed insertion ([`conform`]), in `R^3` and in
//!   the lifted `R^6`.
//! - [`dual`]: the restricted Delaunay triangulation of a diagram as a closed, oriented,
//!   manifold mesh, or a typed error naming the seeds where it is not one ([`dual_surface`]).
//! - [`intersection`]: exact self-intersection check of a triangle surface (BVH culled).
//! - [`clearance`]: how far each triangle is from the triangles that share no vertex with it
//!   ([`triangle_clearances`]), to bound moves that must not make a surface cross itself.
//!
//! The usual sequence after a CVT: `conform` the seeds, then take the `dual_surface` of the
//! combinatorics it returns. This crate knows nothing of files, velocity fields or time.

pub mod clearance;
pub mod conformation;
pub mod dual;
pub mod intersection;

pub use clearance::triangle_clearances;
pub use conformation::{
    ConformationConfig, ConformationReport, Conformed, ConformedDiagram, FixReport,
    InsertionCounts, InsertionRule, RoundReport, Violation, ViolationCounts, check_conformation,
    conform, conform_prepared,
};
pub use dual::{DualError, DualSurface, dual_surface};
pub use intersection::{
    IntersectionReport, self_intersections, self_intersections_after_moves,
    self_intersections_since,
};
