//! Nearest points on a triangle mesh: [`SurfaceProjector`], a BVH (obvhs) over the triangles
//! with an exact-in-f64 nearest-point query.
//!
//! obvhs has no nearest-point query, so the projector walks its public node array itself.
//! Boxes are f32: each triangle's f64 box is padded by [`PAD_RELATIVE`] times the mesh scale
//! and then rounded outwards, so the distance from a query to a node's box is a strict lower
//! bound of the computed distance to every triangle inside it. A node is pruned only when
//! that bound exceeds the best distance found, so the answer is the triangle of least
//! computed distance (ties by triangle index), whatever the tree's shape or the search's
//! starting hint: the same query always gives the same bits.
//!
//! A query whose best distance so far (from its hint, or from the triangles listed in its
//! own cell) is small goes through a hashed grid of the same boxes instead
//! ([`crate::grid`]): the cells of the cube around the query list every triangle whose box
//! comes that near, pruned and ranked the same way, so it gets the same answer for a few
//! box tests instead of a walk down the tree.

use glam::{DVec3, Vec3A};
use meniscus_mesh::{TriMesh, closest_on_triangle};
use obvhs::{
    BvhBuildParams, aabb::Aabb, bvh2::Bvh2, bvh2::builder::build_bvh2, ploc::PlocSearchDistance,
    ploc::SortPrecision,
};
use rayon::prelude::*;
use std::time::Duration;

use crate::CvtError;
use crate::grid::{MAX_QUERY_CELLS, TriangleGrid};

/// Padding of every triangle box, relative to the mesh scale (bounding-box diagonal plus
/// largest coordinate magnitude). Far above the f64 rounding error of a point–triangle
/// distance (about 1e-15 of that scale), far below any distance that matters.
pub const PAD_RELATIVE: f64 = 1e-9;

/// [`SurfaceProjector`]'s slack on a query cube, as a fraction of the boxes' padding.
const CUBE_SLACK_OF_PAD: f64 = 1e-3;

/// Relative enlargement of a query cube's half side over `√d²`: above the rounding of the
/// square root and of the computed distances.
const CUBE_RELATIVE_SLACK: f64 = 1e-12;

/// Triangles per BVH leaf.
const TRIANGLES_PER_LEAF: u32 = 4;

/// The nearest point of a mesh to a query point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projection {
    /// The nearest point.
    pub point: DVec3,
    /// The triangle it lies on (mesh index; the smallest index among equally near ones).
    pub triangle: u32,
    /// Its barycentric coordinates with respect to the triangle's corners (sum 1, each in
    /// `[0, 1]`).
    pub barycentric: [f64; 3],
    /// Squared distance from the query to `point`.
    pub distance_squared: f64,
}

/// A BVH over a mesh's triangles answering nearest-point queries, with the mesh's
/// area-weighted vertex normals for interpolated normals at projected points.
///
/// It copies what it needs from the mesh, so it outlives it. Triangles may be degenerate;
/// the mesh need not be closed or manifold.
pub struct SurfaceProjector {
    /// Triangle corners in BVH slot order.
    corners: Vec<[DVec3; 3]>,
    /// Slot → mesh triangle index.
    original: Vec<u32>,
    /// Mesh triangle index → slot.
    slot_of: Vec<u32>,
    triangles: Vec<[u32; 3]>,
    normals: Vec<DVec3>,
    bvh: Bvh2,
    /// Each slot's padded box (the BVH's leaf boxes), for the grid's candidates.
    boxes: Vec<Aabb>,
    /// The grid of those boxes, when the mesh allows one of modest size.
    grid: Option<TriangleGrid>,
    /// Added to a query cube's half side: far above the rounding of `q ± r` at the mesh's
    /// scale, far below the boxes' padding.
    cube_slack: f64,
    diagonal: f64,
}

impl SurfaceProjector {
    /// Builds the BVH of `mesh`. Fails on a mesh with no triangle ([`CvtError::EmptyMesh`]),
    /// a non-finite vertex or an index out of range.
    pub fn new(mesh: &TriMesh) -> Result<Self, CvtError> {
        let positions = mesh.positions();
        let triangles = mesh.triangles();
        if triangles.is_empty() {
            return Err(CvtError::EmptyMesh);
        }
        if let Some(vertex) = positions.iter().position(|p| !p.is_finite()) {
            return Err(CvtError::NonFiniteVertex { vertex });
        }
        for (triangle, tri) in triangles.iter().enumerate() {
            if let Some(&vertex) = tri.iter().find(|&&v| v as usize >= positions.len()) {
                return Err(CvtError::BadTriangle { triangle, vertex });
            }
        }
        let (lo, hi) = mesh.bounding_box().ok_or(CvtError::EmptyMesh)?;
        let diagonal = (hi - lo).length();
        let magnitude = lo.abs().max(hi.abs()).max_element();
        let pad = PAD_RELATIVE * (diagonal + magnitude);
        let boxes: Vec<Aabb> = triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|v| positions[v as usize]);
                outward_box(a.min(b).min(c) - pad, a.max(b).max(c) + pad)
            })
            .collect();
        let params = BvhBuildParams {
            pre_split: false,
            ploc_search_distance: PlocSearchDistance::Minimum,
            search_depth_threshold: 0,
            reinsertion_batch_ratio: 0.0,
            post_collapse_reinsertion_batch_ratio_multiplier: 0.0,
            sort_precision: SortPrecision::U64,
            max_prims_per_leaf: TRIANGLES_PER_LEAF,
            collapse_traversal_cost: 1.0,
        };
        let mut bvh = build_bvh2(&boxes, params, &mut Duration::default());
        let original = std::mem::take(&mut bvh.primitive_indices);
        let mut slot_of = vec![0u32; triangles.len()];
        for (slot, &t) in original.iter().enumerate() {
            slot_of[t as usize] = slot as u32;
        }
        let corners = original
            .iter()
            .map(|&t| triangles[t as usize].map(|v| positions[v as usize]))
            .collect();
        let boxes: Vec<Aabb> = original.iter().map(|&t| boxes[t as usize]).collect();
        let grid = TriangleGrid::new(&boxes, lo);
        Ok(Self {
            corners,
            original,
            slot_of,
            triangles: triangles.to_vec(),
            normals: mesh.vertex_normals(),
            bvh,
            boxes,
            grid,
            cube_slack: CUBE_SLACK_OF_PAD * pad,
            diagonal,
        })
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// The mesh's bounding-box diagonal (the scale of its tolerances).
    pub fn diagonal(&self) -> f64 {
        self.diagonal
    }

    /// The nearest point of the mesh to `q`; `None` if `q` is not finite.
    pub fn project(&self, q: DVec3) -> Option<Projection> {
        self.search(q, None)
    }

    /// Like [`Self::project`], starting the search from triangle `hint` (for instance the
    /// triangle the same seed projected to last time). The result does not depend on the
    /// hint, only the speed does; an out-of-range hint is ignored.
    pub fn project_from(&self, q: DVec3, hint: u32) -> Option<Projection> {
        self.search(q, Some(hint))
    }

    /// Projects every point (in parallel); `None` for non-finite points.
    pub fn project_all(&self, points: &[DVec3]) -> Vec<Option<Projection>> {
        points.par_iter().map(|&q| self.project(q)).collect()
    }

    /// Projects every point, point `i` starting from triangle `hints[i]` (any value;
    /// out-of-range ones are ignored), in parallel. Points are processed in the BVH order of
    /// their hints, so that consecutive queries touch the same nodes (random query order
    /// costs a cache miss per node); the results, in input order, do not depend on it.
    /// Missing hints count as out of range.
    pub fn project_all_from(&self, points: &[DVec3], hints: &[u32]) -> Vec<Option<Projection>> {
        // Hinted queries in BVH slot order, the others after them in Morton order.
        let key = |i: usize| -> (u64, u32) {
            match hints.get(i).and_then(|&h| self.slot_of.get(h as usize)) {
                Some(&slot) => (slot as u64, slot),
                None => ((1 << 63) | self.morton(points[i]), u32::MAX),
            }
        };
        let mut order: Vec<(u64, u32, u32)> = (0..points.len())
            .map(|i| {
                let (k, slot) = key(i);
                (k, i as u32, slot)
            })
            .collect();
        order.par_sort_unstable();
        let found: Vec<Option<Projection>> = order
            .par_iter()
            .map(|&(_, i, slot)| {
                let q = points[i as usize];
                if slot == u32::MAX {
                    self.project(q)
                } else {
                    self.search(q, Some(self.original[slot as usize]))
                }
            })
            .collect();
        let mut out = vec![None; points.len()];
        for (&(_, i, _), p) in order.iter().zip(found) {
            out[i as usize] = p;
        }
        out
    }

    /// The barycentric blend at a projection of per-vertex `values` (one per mesh vertex; a
    /// missing entry counts as 0).
    pub fn interpolate(&self, p: &Projection, values: &[f64]) -> f64 {
        let Some(tri) = self.triangles.get(p.triangle as usize) else {
            return 0.0;
        };
        let value = |v: u32| values.get(v as usize).copied().unwrap_or(0.0);
        let [u, v, w] = p.barycentric;
        value(tri[0]) * u + value(tri[1]) * v + value(tri[2]) * w
    }

    /// The interpolated unit normal at a projection: the barycentric blend of the
    /// area-weighted vertex normals ([`meniscus_mesh::TriMesh::vertex_normals`], the normals
    /// of the lifted surface), normalised; the triangle's own normal where the blend
    /// vanishes, zero if that does too.
    pub fn normal(&self, p: &Projection) -> DVec3 {
        let Some(tri) = self.triangles.get(p.triangle as usize) else {
            return DVec3::ZERO;
        };
        let [a, b, c] = tri.map(|v| self.normals[v as usize]);
        let [u, v, w] = p.barycentric;
        let n = a * u + b * v + c * w;
        let n = n.normalize_or_zero();
        if n != DVec3::ZERO {
            return n;
        }
        let [a, b, c] = self.corners[self.slot_of[p.triangle as usize] as usize];
        (b - a).cross(c - a).normalize_or_zero()
    }

    /// A 60-bit Morton code of `q` in the mesh's bounding box (clamped; NaN goes to 0).
    fn morton(&self, q: DVec3) -> u64 {
        let root = &self.bvh.nodes[0].aabb;
        let lo = DVec3::from(root.min.to_array().map(f64::from));
        let hi = DVec3::from(root.max.to_array().map(f64::from));
        let t = ((q - lo) / (hi - lo).max(DVec3::splat(f64::MIN_POSITIVE)))
            .clamp(DVec3::ZERO, DVec3::ONE);
        let spread = |x: f64| -> u64 {
            let mut v = (x * 1_048_575.0) as u64;
            v &= 0xF_FFFF;
            v = (v | (v << 32)) & 0x001F_0000_0000_FFFF;
            v = (v | (v << 16)) & 0x001F_0000_FF00_00FF;
            v = (v | (v << 8)) & 0x100F_00F0_0F00_F00F;
            v = (v | (v << 4)) & 0x10C3_0C30_C30C_30C3;
            (v | (v << 2)) & 0x1249_2492_4924_9249
        };
        spread(t.x) | (spread(t.y) << 1) | (spread(t.z) << 2)
    }

    fn search(&self, q: DVec3, hint: Option<u32>) -> Option<Projection> {
        if !q.is_finite() {
            return None;
        }
        let mut best = Best {
            d2: f64::INFINITY,
            triangle: u32::MAX,
            point: DVec3::ZERO,
            barycentric: [1.0, 0.0, 0.0],
        };
        if let Some(h) = hint.filter(|&h| (h as usize) < self.triangles.len()) {
            self.consider(q, self.slot_of[h as usize] as usize, &mut best);
        }
        if self.search_grid(q, &mut best) {
            return Some(best.into_projection());
        }
        self.search_tree(q, best)
    }

    /// Answers the query from the grid when the cube of half side `√best.d2` around `q`
    /// spans at most [`MAX_QUERY_CELLS`] cells (first visiting the cell of `q` itself, whose
    /// nearest box seeds `best` when nothing did): every triangle as near as `best` then lies
    /// in those cells. Returns whether it did; `best` holds what was found either way.
    fn search_grid(&self, q: DVec3, best: &mut Best) -> bool {
        let Some(grid) = &self.grid else {
            return false;
        };
        let Some(own) = grid.cell_of(q) else {
            return false;
        };
        let listed = grid.cell(own);
        if best.triangle == u32::MAX {
            // No hint: start from the triangle of least box distance in q's cell.
            let nearest = listed
                .iter()
                .map(|&slot| (box_distance(q, &self.boxes[slot as usize]), slot))
                .min_by(|a, b| a.0.total_cmp(&b.0));
            match nearest {
                Some((_, slot)) => self.consider(q, slot as usize, best),
                None => return false,
            }
        }
        for &slot in listed {
            if box_distance(q, &self.boxes[slot as usize]) <= best.d2 {
                self.consider(q, slot as usize, best);
            }
        }
        let r = best.d2.sqrt() * (1.0 + CUBE_RELATIVE_SLACK) + self.cube_slack;
        let (Some(lo), Some(hi)) = (
            grid.cell_of(q - DVec3::splat(r)),
            grid.cell_of(q + DVec3::splat(r)),
        ) else {
            return false;
        };
        let cells: usize = (0..3).map(|a| (hi[a] - lo[a] + 1) as usize).product();
        if cells > MAX_QUERY_CELLS {
            return false;
        }
        for x in lo[0]..=hi[0] {
            for y in lo[1]..=hi[1] {
                for z in lo[2]..=hi[2] {
                    if [x, y, z] == own {
                        continue;
                    }
                    for &slot in grid.cell([x, y, z]) {
                        if box_distance(q, &self.boxes[slot as usize]) <= best.d2 {
                            self.consider(q, slot as usize, best);
                        }
                    }
                }
            }
        }
        true
    }

    /// The BVH search from `best` (what the hint or the grid found).
    fn search_tree(&self, q: DVec3, mut best: Best) -> Option<Projection> {
        // Depth-first, nearer child first; the stack holds (box distance, node).
        let mut stack = Stack::new();
        stack.push((0.0, 0));
        while let Some((d, node)) = stack.pop() {
            if d > best.d2 {
                continue;
            }
            let n = &self.bvh.nodes[node as usize];
            if n.is_leaf() {
                for slot in n.first_index..n.first_index + n.prim_count {
                    self.consider(q, slot as usize, &mut best);
                }
            } else {
                let a = n.first_index;
                let da = box_distance(q, &self.bvh.nodes[a as usize].aabb);
                let db = box_distance(q, &self.bvh.nodes[a as usize + 1].aabb);
                let (near, dn, far, df) = if da <= db {
                    (a, da, a + 1, db)
                } else {
                    (a + 1, db, a, da)
                };
                if df <= best.d2 {
                    stack.push((df, far));
                }
                if dn <= best.d2 {
                    stack.push((dn, near));
                }
            }
        }
        // Some triangle always wins: the root covers them all and distances are finite.
        (best.triangle != u32::MAX).then(|| best.into_projection())
    }

    #[inline]
    fn consider(&self, q: DVec3, slot: usize, best: &mut Best) {
        let t = self.original[slot];
        let [a, b, c] = self.corners[slot];
        let lam = closest_on_triangle(q, a, b, c);
        let x = a * lam[0] + b * lam[1] + c * lam[2];
        let d2 = q.distance_squared(x);
        if d2 < best.d2 || (d2 == best.d2 && t < best.triangle) {
            *best = Best {
                d2,
                triangle: t,
                point: x,
                barycentric: lam,
            };
        }
    }
}

/// The traversal stack: inline up to the depth of any reasonable tree, spilling beyond.
struct Stack {
    inline: [(f64, u32); 48],
    len: usize,
    spill: Vec<(f64, u32)>,
}

impl Stack {
    fn new() -> Self {
        Self {
            inline: [(0.0, 0); 48],
            len: 0,
            spill: Vec::new(),
        }
    }

    #[inline]
    fn push(&mut self, e: (f64, u32)) {
        if self.len < self.inline.len() && self.spill.is_empty() {
            self.inline[self.len] = e;
            self.len += 1;
        } else {
            self.spill.push(e);
        }
    }

    #[inline]
    fn pop(&mut self) -> Option<(f64, u32)> {
        if let Some(e) = self.spill.pop() {
            return Some(e);
        }
        if self.len == 0 {
            return None;
        }
        self.len -= 1;
        Some(self.inline[self.len])
    }
}

struct Best {
    d2: f64,
    triangle: u32,
    point: DVec3,
    barycentric: [f64; 3],
}

impl Best {
    fn into_projection(self) -> Projection {
        Projection {
            point: self.point,
            triangle: self.triangle,
            barycentric: self.barycentric,
            distance_squared: self.d2,
        }
    }
}

/// The f32 box containing the f64 box `[lo, hi]` (rounded outwards).
fn outward_box(lo: DVec3, hi: DVec3) -> Aabb {
    let down = |x: f64| {
        let r = x as f32;
        if (r as f64) > x { r.next_down() } else { r }
    };
    let up = |x: f64| {
        let r = x as f32;
        if (r as f64) < x { r.next_up() } else { r }
    };
    Aabb::new(
        Vec3A::new(down(lo.x), down(lo.y), down(lo.z)),
        Vec3A::new(up(hi.x), up(hi.y), up(hi.z)),
    )
}

/// Squared distance from `q` to a box (0 inside), in f64. Branch-free: whether a query lies
/// below, within or above a box along an axis is as good as random in a traversal, and each
/// axis's term is the same value the three-way test would pick (`lo − q` or `q − hi`, the
/// one that is positive, or 0).
#[inline]
fn box_distance(q: DVec3, b: &Aabb) -> f64 {
    let lo = b.min.to_array();
    let hi = b.max.to_array();
    let q = q.to_array();
    let mut s = 0.0;
    for k in 0..3 {
        let d = (lo[k] as f64 - q[k]).max(q[k] - hi[k] as f64).max(0.0);
        s += d * d;
    }
    s
}
