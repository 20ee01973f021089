//! The restricted Voronoi diagram (RVD) kernel of meniscus: the Voronoi cells of a set of
//! seeds restricted to a triangle surface, exact, BVH-culled, parallel, in dimension 3
//! (isotropic) or 6 (the lifted anisotropic space `(x, s·n)`), one implementation generic over
//! the dimension `D`.
//!
//! - [`Surface`]: a triangle soup in `R^D`, prepared once ([`Surface::from_mesh`],
//!   [`Surface::lifted`] with [`lift_seeds`]).
//! - [`RestrictedVoronoi`]: seeds plus their BVH (obvhs) and nearest-first neighbour lists;
//!   its traversals compute every piece (the convex polygon where one cell meets one
//!   triangle) on the fly: [`RestrictedVoronoi::cvt`] (mass, centroid, energy, gradient in
//!   one pass), [`RestrictedVoronoi::integrate`] with any [`PolygonIntegrator`],
//!   [`RestrictedVoronoi::for_each_piece`], and [`RestrictedVoronoi::diagram`] which stores
//!   every piece with its labels, per seed ([`Diagram`]), and derives the combinatorics
//!   ([`Diagram::combinatorics`]: cell components, Voronoi edges, dual triangles).
//!
//! **The model.** Inside a triangle, `‖x − p_j‖² − ‖x − p_i‖²` is affine, so it is fixed by its
//! values at the three corners. The kernel computes `ĝ_s(v) = ‖v − p_s‖²` at corners in f64 by
//! one formula and takes every combinatorial decision exactly (floating-point filter, exact
//! expansion arithmetic when uncertain) on the diagram these values define, with ties broken
//! by symbolic perturbation in favour of the smaller seed index. That diagram differs from the
//! real one by rounding only, and it is globally consistent: the pieces tile every triangle,
//! shared edges and vertices are decided identically by the triangles and cells that share
//! them, and symbolic labels (not float comparisons) identify vertices.
//!
//! **Culling.** Per piece, the triangle is clipped by the bisectors of the seed's neighbours
//! nearest first, until the security radius (no seed farther than twice the distance from
//! the seed to the polygon's farthest vertex can cut); a half-plane filter skips neighbours
//! whose bisector clearly misses the polygon. Lists hold [`RvdConfig::neighbours`] seeds and
//! are extended by a range query when a piece needs more. Optimisers move their seeds a
//! little per iteration: [`VoronoiSeeds::moved`] keeps the longer lists of the last set
//! ([`RvdConfig::spare_neighbours`]) where a distance certificate shows them still exact,
//! and searches only the rest. Every slack in these tests is
//! relative to the squared distances involved and covers the rounding of the model, so
//! culling never changes the result.
//!
//! **Determinism.** Results are the same bits for any number of threads: per-seed sums are
//! accumulated per fixed block of triangles and merged in block order.
//!
//! **For the other stages.** An optimiser (Lloyd, L-BFGS) builds the [`Surface`] once per
//! optimisation, then per iteration `RestrictedVoronoi::with_seeds(&surface, &prepared).cvt()`
//! (`prepared` a [`VoronoiSeeds`], from `VoronoiSeeds::new` or the last one's `moved`) for
//! mass, centroids, energy and gradient together (or `.cvt_with_density(..)`), each
//! surface vertex's cell search starting from the seed the last diagram found for it
//! ([`RestrictedVoronoi::nearest_seeds`] into the next one's
//! [`RestrictedVoronoi::with_nearest_hints`]; a guess, never a result); its own
//! objective implements [`PolygonIntegrator`]. The conformation checks and the dual surface
//! read [`Diagram::combinatorics`] (a cell is a disc when it has one component with Euler
//! characteristic 1 and one boundary loop; two cells should share at most one open arc;
//! [`DualTriangle`]s are oriented like the surface). The volume stage integrates its cone
//! volumes and walls over every piece with its labelled vertices (a [`PolygonIntegrator`]);
//! its seeds stay put while the surface moves, so it prepares them once ([`VoronoiSeeds`])
//! and builds each diagram with [`RestrictedVoronoi::with_seeds`] (the moved surface's
//! vertices hinted with the unmoved one's cells), or reads the pieces of a
//! diagram stored earlier ([`Diagram`], [`Diagram::into_owned`]) through [`PieceBlocks`],
//! which both implement with the same blocks, order and bits.

// Fixed-size coordinate arrays are indexed by dimension throughout: index loops read best.
#![allow(clippy::needless_range_loop)]

pub mod bench;
mod clip;
mod combinatorics;
mod diagram;
mod error;
mod exact;
mod integrate;
mod piece;
mod seeds;
mod stored;
mod surface;

pub use combinatorics::{CellComponent, Combinatorics, DualTriangle, VoronoiEdge};
pub use diagram::{PieceBlocks, RestrictedVoronoi};
pub use error::RvdError;
pub use integrate::{
    CellMoments, CvtIntegrator, CvtMoments, DensityCvtIntegrator, PolygonIntegrator,
};
pub use piece::{EdgeSupport, Piece, VertexLabel};
pub use seeds::VoronoiSeeds;
pub use stored::{Diagram, PieceView};
pub use surface::{Surface, lift_point, lift_seeds, spatial_part};

/// A point of `R^D`.
pub type Point<const D: usize> = [f64; D];

/// Largest coordinate magnitude accepted for seeds and surface vertices (seeds are boxed in
/// f32 for the BVH; squared distances must stay finite).
pub const MAX_COORDINATE: f64 = 1e30;

/// Tuning of the kernel. The defaults suit surfaces sampled by CVT seeds; no value changes
/// the result, only the speed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RvdConfig {
    /// Neighbours precomputed per seed (1 to 1024); lists are extended on demand when a
    /// security radius is not reached.
    pub neighbours: usize,
    /// Seeds per BVH primitive: runs of this many consecutive seeds in Morton order share
    /// one box (1 to 255).
    pub seeds_per_leaf: usize,
    /// Neighbours kept per seed beyond [`Self::neighbours`] (0 to 1024), with the radius they
    /// cover, so that [`VoronoiSeeds::moved`] can certify the lists of seeds that moved
    /// little instead of searching again; 0 keeps none (and `moved` searches every list).
    pub spare_neighbours: usize,
}

impl Default for RvdConfig {
    fn default() -> Self {
        Self {
            neighbours: 20,
            seeds_per_leaf: 8,
            spare_neighbours: 0,
        }
    }
}
