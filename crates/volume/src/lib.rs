//! Local volume control for the remeshing step of meniscus: the signed volume between the
//! remeshed surface `S_new` and the advected surface `S_adv` inside each seed's Voronoi cell
//! (the seed paper's Fig. 4), and its minimisation by moving the vertices of `S_new` along
//! their normals.
//!
//! # What is computed
//!
//! Seeds `p_i` define Voronoi cells `Ω_i` of 3-D space, held fixed. For closed, outward
//! oriented surfaces the local volume of seed `i` is
//!
//! ```text
//! V_i = vol(In(S_new) ∩ Ω_i) − vol(In(S_adv) ∩ Ω_i),
//! ```
//!
//! the signed volume of the region between `S_new ∩ Ω_i` and `S_adv ∩ Ω_i`, closed by pieces
//! of the Voronoi walls (positive where `S_new` encloses more). It is evaluated by the
//! divergence theorem about one common origin `o` (by default the centre of the bounding box
//! of both surfaces), as the cone volume of the region's closed boundary:
//!
//! ```text
//! V_i = Σ_{pieces of S_new in Ω_i} cone_o − Σ_{pieces of S_adv in Ω_i} cone_o + Σ_j W_ij,
//! cone_o(polygon) = Σ_{fan triangles abc} (1/6) (a − o) · ((b − o) × (c − o)),
//! ```
//!
//! where the pieces are the polygons of the restricted Voronoi diagram of the seeds on each
//! surface (`meniscus-rvd`), and `W_ij` is the cone volume of the **wall** between cells `i`
//! and `j`: the planar region of their bisector plane bounded by the arcs the two surfaces
//! trace on it (the restricted Voronoi arcs of the pair: `S_new`'s reversed, `S_adv`'s
//! forward) and by closing paths joining their end points. The wall lies in the plane
//! through `m_ij = (p_i + p_j)/2`, so
//!
//! ```text
//! W_ij = (1/3) A_ij · (m_ij − o),   A_ij = ½ Σ_{loop segments u → w} (u − m_ij) × (w − m_ij),
//! ```
//!
//! with `A_ij` pointing from cell `i` into cell `j`. Each wall is computed **once** per pair,
//! from cell `i`'s pieces (`i < j`), and enters `V_i` with `+` and `V_j` with `−`: walls cancel
//! exactly in the sum, and `Σ_i V_i = V(S_new) − V(S_adv)` up to rounding whatever the
//! combinatorics (the pieces of each surface tile it, so their cones add up to its volume;
//! for closed surfaces, whose cone volume does not depend on `o`).
//!
//! **Closing the walls** (module [`walls`]). Seen from cell `i`, the boundary of
//! `In(S) ∩ F_ij` (`F_ij` the Voronoi face of the pair) is the surface's arcs reversed plus
//! the parts of `∂F_ij` inside `In(S)`, which run counter-clockwise from each arc start to
//! the next arc end (arc ends are triple points, on the sides of `F_ij` carried by the
//! Voronoi edges of `(i, j, k)`, `k` the third seed). So the wall is
//! `(In(S_new) − In(S_adv)) ∩ F_ij`, bounded by `−arcs(S_new) + arcs(S_adv)` and closing
//! paths along `∂F_ij`:
//!
//! 1. when the two surfaces' arc ends match one to one by third seed (the common case), the
//!    closing paths are the segments joining matching ends along their Voronoi edge;
//! 2. otherwise `F_ij` is computed locally (the bisector plane clipped by the neighbours'
//!    bisectors) and the boundary walked through its Voronoi vertices wherever
//!    `χ_new − χ_adv ≠ 0`; a surface with no arc end on the face is wholly inside or outside
//!    it there, which is read from an adjacent face of the cell, or from the surface's
//!    winding number; a Voronoi face that no surface crosses but which lies between the
//!    surfaces (found from those walks) is added as a whole wall;
//! 3. failing that (an arc on a surface boundary, a face that does not close in its local
//!    window), straight segments join nearest ends: approximate, counted in
//!    [`ClosingCounts::direct`], and such cells are listed in
//!    [`LocalVolumes::inexact_cells`] (their `V_i` depends slightly on `o`; the identity above
//!    still holds).
//!
//! With rules 1 and 2 the boundary of each cell's region is closed and `V_i` is the volume
//! defined above, independent of `o`, for any seeds, on or off the surfaces (the tests check
//! it against a brute-force polytope clipping). Not seen: a Voronoi face lying between the
//! surfaces whose sides no walk reaches.
//!
//! # Minimisation
//!
//! [`optimise_volume`] moves vertex `k` of `S_new` to `x_k + d_k n_k` (unit area-weighted
//! normals) and minimises `Σ_i V_i² + μ Σ_edges ā² (d_a − d_b)²` by Gauss–Newton with the
//! exact Jacobian `∂V_i/∂d_k = n_k · ∫_{S_new ∩ Ω_i} φ_k N dA` (module [`optimise`] has the
//! details), with an optional global volume constraint. The cells stay those of the seeds.
//!
//! [`optimise_volume_with_sources`] aims each cell at a given volume instead of zero: the
//! caller attaches a volume to each triangle of `S_adv` (the tracker: what the flow moved
//! through it that advecting its corners missed), cell `i` gets the area-weighted share
//! `σ_i` of the triangles its pieces cover, and the minimisation drives `V_i − σ_i` to zero.
//! [`optimise_volume_capped`] also bounds each vertex's offset (0 holds a vertex still).
//!
//! Results are the same bits for any number of threads: per-seed sums run in a fixed order
//! and walls are added in seed-pair order.

mod cells;
mod error;
mod local;
pub mod optimise;
mod sparse;
pub mod walls;

pub use error::{SurfaceRole, VolumeError};
pub use local::{
    LocalVolumes, VolumeJacobian, local_volumes, local_volumes_about, local_volumes_with_jacobian,
};
pub use optimise::{
    GlobalVolumeReport, StopReason, VolumeConfig, VolumeFigures, VolumeProblem, VolumeReport,
    optimise_volume, optimise_volume_capped, optimise_volume_with_sources,
};
pub use walls::ClosingCounts;
