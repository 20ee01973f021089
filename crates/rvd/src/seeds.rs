//! Seeds, their bounding-volume hierarchy (obvhs, f32) and their nearest-first neighbour
//! lists (f64).
//!
//! obvhs builds a binary BVH over one box per seed; the kernel then walks its public node
//! array itself for k-nearest and nearest queries. Boxes are f32 but every box is rounded
//! outwards from the f64 coordinates, so each box contains its seed exactly and pruning a
//! node by its box distance never loses a seed; the distances that rank candidates are f64.
//! The BVH is over the first three coordinates only: for `D = 6` the 3-D distance to a box
//! is a lower bound of the 6-D distance to any seed inside it, so pruning stays sound.
//!
//! Seeds are stored internally in BVH leaf order (spatially coherent, so neighbour lists and
//! the coordinates they point to stay close in memory). Ties between equal distances are
//! broken by the original seed index, everywhere.

use std::time::Duration;

use glam::Vec3A;
use obvhs::{
    BvhBuildParams, aabb::Aabb, bvh2::Bvh2, bvh2::builder::build_bvh2, ploc::PlocSearchDistance,
    ploc::SortPrecision,
};
use rayon::prelude::*;

use crate::surface::squared_distance;
use crate::{MAX_COORDINATE, Point, RvdConfig, RvdError};

/// Relative slack on box distances, far above their f64 rounding error, so that a node is
/// pruned only when its true distance exceeds the bound.
const BOX_SLACK: f64 = 1e-12;

/// Seeds in internal order with their BVH and neighbour lists.
pub(crate) struct SeedIndex<const D: usize> {
    /// Coordinates, internal order.
    pub(crate) points: Vec<Point<D>>,
    /// Internal index → input index.
    pub(crate) original: Vec<u32>,
    bvh: Bvh2,
    /// `k` nearest neighbours of each seed (internal indices), nearest first, `k` per seed.
    lists: Vec<u32>,
    k: usize,
}

/// Reusable buffers of one worker for BVH queries.
#[derive(Default)]
pub(crate) struct QueryScratch {
    stack: Vec<(f64, u32)>,
    pub(crate) best: Vec<(f64, u32, u32)>,
}

impl<const D: usize> SeedIndex<D> {
    pub(crate) fn build(seeds: &[Point<D>], config: &RvdConfig) -> Result<Self, RvdError> {
        if seeds.is_empty() {
            return Err(RvdError::NoSeeds);
        }
        if seeds.len() >= crate::clip::FIRST_EDGE_CODE as usize {
            return Err(RvdError::TooManySeeds { count: seeds.len() });
        }
        for (seed, p) in seeds.iter().enumerate() {
            if p.iter().any(|c| !c.is_finite()) {
                return Err(RvdError::NonFiniteSeed { seed });
            }
            if p.iter().any(|c| c.abs() > MAX_COORDINATE) {
                return Err(RvdError::SeedOutOfRange { seed });
            }
        }
        if config.neighbours == 0 || config.neighbours > 1024 {
            return Err(RvdError::BadConfig {
                field: "neighbours",
            });
        }
        let boxes: Vec<Aabb> = seeds.iter().map(outward_box).collect();
        let params = BvhBuildParams {
            pre_split: false,
            ploc_search_distance: PlocSearchDistance::Minimum,
            search_depth_threshold: 0,
            reinsertion_batch_ratio: 0.0,
            post_collapse_reinsertion_batch_ratio_multiplier: 0.0,
            sort_precision: SortPrecision::U64,
            max_prims_per_leaf: config.seeds_per_leaf.clamp(1, 255) as u32,
            collapse_traversal_cost: 1.0,
        };
        let mut bvh = build_bvh2(&boxes, params, &mut Duration::default());
        let original = std::mem::take(&mut bvh.primitive_indices);
        let points: Vec<Point<D>> = original.iter().map(|&o| seeds[o as usize]).collect();
        // Leaves now index the internal order directly.
        bvh.primitive_indices = (0..original.len() as u32).collect();
        let k = config.neighbours.min(seeds.len() - 1);
        let mut index = Self {
            points,
            original,
            bvh,
            lists: Vec::new(),
            k,
        };
        index.lists = index.build_lists();
        Ok(index)
    }

    pub(crate) fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether every list holds every other seed (so no list ever needs extending).
    pub(crate) fn lists_complete(&self) -> bool {
        self.k + 1 >= self.points.len()
    }

    /// The precomputed neighbours of internal seed `i`, nearest first.
    #[inline]
    pub(crate) fn list(&self, i: u32) -> &[u32] {
        let s = i as usize * self.k;
        &self.lists[s..s + self.k]
    }

    pub(crate) fn list_len(&self) -> usize {
        self.k
    }

    fn build_lists(&self) -> Vec<u32> {
        let n = self.points.len();
        let k = self.k;
        let mut lists = vec![0u32; n * k];
        if k == 0 {
            return lists;
        }
        const CHUNK: usize = 1024;
        lists.par_chunks_mut(CHUNK * k).enumerate().for_each_init(
            QueryScratch::default,
            |scratch, (c, out)| {
                let first = c * CHUNK;
                let mut previous: Option<(u32, f64)> = None;
                for (r, slot) in out.chunks_mut(k).enumerate() {
                    let i = (first + r) as u32;
                    let p = &self.points[i as usize];
                    // Warm start: the k-th neighbour of the previous seed bounds ours.
                    let bound = previous.map_or(f64::INFINITY, |(q, dk)| {
                        let step = squared_distance(p, &self.points[q as usize]).sqrt();
                        let r = dk.sqrt() + step;
                        r * r * (1.0 + 1e-9)
                    });
                    self.knn(p, Some(i), k, bound, scratch);
                    for (dst, &(_, _, j)) in slot.iter_mut().zip(&scratch.best) {
                        *dst = j;
                    }
                    previous = scratch.best.last().map(|&(d, _, _)| (i, d));
                }
            },
        );
        lists
    }

    /// The `k` nearest seeds of `q` (excluding internal seed `exclude`), in
    /// `scratch.best` as `(squared distance, original index, internal index)`, nearest
    /// first, ties by original index. `bound` is an upper bound of the k-th distance
    /// (infinity if unknown); with fewer than `k` seeds within it the result is short.
    pub(crate) fn knn(
        &self,
        q: &Point<D>,
        exclude: Option<u32>,
        k: usize,
        bound: f64,
        scratch: &mut QueryScratch,
    ) {
        let best = &mut scratch.best;
        best.clear();
        if k == 0 || self.bvh.nodes.is_empty() {
            return;
        }
        let stack = &mut scratch.stack;
        stack.clear();
        let mut limit = bound;
        stack.push((0.0, 0));
        while let Some((d, node)) = stack.pop() {
            if d > limit * (1.0 + BOX_SLACK) {
                continue;
            }
            let n = &self.bvh.nodes[node as usize];
            if n.is_leaf() {
                for j in n.first_index..n.first_index + n.prim_count {
                    if Some(j) == exclude {
                        continue;
                    }
                    let dj = squared_distance(q, &self.points[j as usize]);
                    let oj = self.original[j as usize];
                    if best.len() == k {
                        let &(dl, ol, _) = best.last().expect("k > 0");
                        if (dj, oj) >= (dl, ol) {
                            continue;
                        }
                        best.pop();
                    }
                    let at = best.partition_point(|&(de, oe, _)| (de, oe) < (dj, oj));
                    best.insert(at, (dj, oj, j));
                    if best.len() == k {
                        limit = limit.min(best[k - 1].0);
                    }
                }
            } else {
                let a = n.first_index;
                let da = box_distance(q, &self.bvh.nodes[a as usize].aabb);
                let db = box_distance(q, &self.bvh.nodes[a as usize + 1].aabb);
                let lim = limit * (1.0 + BOX_SLACK);
                // Push the farther child first so the nearer one is explored first.
                let (near, dn, far, df) = if da <= db {
                    (a, da, a + 1, db)
                } else {
                    (a + 1, db, a, da)
                };
                if df <= lim {
                    stack.push((df, far));
                }
                if dn <= lim {
                    stack.push((dn, near));
                }
            }
        }
    }

    /// The internal index of the seed nearest to `q` (ties by original index).
    pub(crate) fn nearest(&self, q: &Point<D>, scratch: &mut QueryScratch) -> u32 {
        self.knn(q, None, 1, f64::INFINITY, scratch);
        scratch.best[0].2
    }
}

/// The f32 box of a seed's first three coordinates, rounded outwards so it contains the
/// f64 point.
fn outward_box<const D: usize>(p: &Point<D>) -> Aabb {
    let mut lo = [0f32; 3];
    let mut hi = [0f32; 3];
    for k in 0..3 {
        let x = p[k];
        let r = x as f32;
        lo[k] = if (r as f64) > x { r.next_down() } else { r };
        hi[k] = if (r as f64) < x { r.next_up() } else { r };
    }
    Aabb::new(Vec3A::from_array(lo), Vec3A::from_array(hi))
}

/// Squared distance from the first three coordinates of `q` to a box (0 inside), in f64.
#[inline]
fn box_distance<const D: usize>(q: &Point<D>, b: &Aabb) -> f64 {
    let lo = b.min.to_array();
    let hi = b.max.to_array();
    let mut s = 0.0;
    for k in 0..3 {
        let x = q[k];
        let d = if x < lo[k] as f64 {
            lo[k] as f64 - x
        } else if x > hi[k] as f64 {
            x - hi[k] as f64
        } else {
            0.0
        };
        s += d * d;
    }
    s
}
