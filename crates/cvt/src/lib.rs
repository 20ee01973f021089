//! The centroidal Voronoi tessellation (CVT) optimiser of meniscus: seeds on a triangle
//! surface move to minimise `F(P) = Σ_i ∫_{Ω_i ∩ S} ρ(x) ‖x − p_i‖² dA`, the restricted
//! Voronoi diagram (RVD) of [`meniscus_rvd`] giving `F`, the cell centroids and the gradient
//! `∂F/∂p_i = 2 m_i (p_i − c_i)` in one pass.
//!
//! - [`optimise`]: Lloyd steps, then quasi-Newton L-BFGS (argmin, More–Thuente line
//!   search), in 3-D ([`Dimension::Isotropic`]) or in the 6-D space `(x, s·n)`
//!   ([`Dimension::Anisotropic`]), configured by [`CvtConfig`], reported by [`CvtReport`].
//! - [`CvtDomain`]: the lower level (one RVD evaluation, one Lloyd step, one L-BFGS run,
//!   placing seeds on the surface), for callers that drive the phases themselves.
//! - [`SurfaceProjector`]: nearest points on a mesh through a BVH, reusable by other crates.
//! - [`random_surface_points`], [`stratified_surface_points`]: seeds drawn uniformly by
//!   area, independently or in equal-area strata along a Hilbert curve (the better start).
//!
//! Everything is a value passed in and out: no global state. Results are the same bits for
//! any number of threads (the RVD reduces in a fixed order, projections are per seed, the
//! L-BFGS vector algebra is sequential).

mod config;
mod domain;
mod error;
mod grid;
mod lbfgs;
mod lifting;
mod optimise;
mod projector;
mod report;
mod sampling;

pub use config::{CvtConfig, Density, Dimension, StopRules};
pub use domain::{CvtDomain, LloydStep};
pub use error::CvtError;
pub use lbfgs::{CACHE_ENTRIES, EnergyProblem, LbfgsOutcome, LbfgsSettings};
pub use lifting::capped_lift_scales;
pub use meniscus_mesh::closest_on_triangle;
pub use optimise::{optimise, optimise_on};
pub use projector::{PAD_RELATIVE, Projection, SurfaceProjector};
pub use report::{CvtReport, IterationRecord, Phase, PhaseReport};
pub use sampling::{random_surface_points, stratified_surface_points};
