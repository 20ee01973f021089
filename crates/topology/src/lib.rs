//! Topology of restricted Voronoi remeshing: checks that what the RVD gives can be turned
//! into a manifold surface, the dual surface itself, and checks of the result.
//!
//! - [`intersection`]: exact self-intersection check of a triangle surface (BVH culled).
//!
//! This crate knows nothing of files, velocity fields or time.

pub mod intersection;

pub use intersection::{IntersectionReport, self_intersections};
