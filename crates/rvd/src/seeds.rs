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

/// Seeds prepared for restricted Voronoi diagrams: sorted into a BVH, with their nearest-first
/// neighbour lists (the "neighbour search" of a pass). Built once, it serves the diagrams of
/// the same seeds on any number of surfaces ([`crate::RestrictedVoronoi::with_seeds`]), for
/// instance a surface and its moved copies.
pub struct VoronoiSeeds<const D: usize> {
    pub(crate) index: SeedIndex<D>,
    /// The seeds in input order.
    input: Vec<Point<D>>,
}

impl<const D: usize> std::fmt::Debug for VoronoiSeeds<D> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("VoronoiSeeds")
            .field("seeds", &self.input.len())
            .finish_non_exhaustive()
    }
}

impl<const D: usize> VoronoiSeeds<D> {
    /// Prepares `seeds`. Fails on an empty seed set ([`RvdError::NoSeeds`]), a non-finite or
    /// out-of-range seed (naming it), or a bad configuration.
    pub fn new(seeds: &[Point<D>], config: &RvdConfig) -> Result<Self, RvdError> {
        Ok(Self {
            index: SeedIndex::build(seeds, config)?,
            input: seeds.to_vec(),
        })
    }

    /// The seeds of this set moved to `seeds` (same count, same input order), prepared:
    /// the same, bit for bit, as [`Self::new`]`(seeds, config)`, and cheaper when this set
    /// kept spare neighbours ([`RvdConfig::spare_neighbours`], same configuration) and the
    /// seeds moved little. A seed `i` whose displacement `δ_i`, plus `δ_near`, the largest
    /// displacement of a seed now within `ρ_i` of it, plus the `k`-th distance among its kept
    /// neighbours at the new positions, stays below the radius `ρ_i` they covered keeps them
    /// (any other seed `j` was at least `ρ_i` away and is now at least `ρ_i − δ_i − δ_j` away,
    /// so the `k` nearest are among them); the others are searched again. `δ_near` is read
    /// from a grid of the largest displacement per cell, so that a few seeds that jumped
    /// far only cost the lists around them. Fails like [`Self::new`].
    pub fn moved(&self, seeds: &[Point<D>], config: &RvdConfig) -> Result<Self, RvdError> {
        Ok(Self {
            index: self.index.moved(seeds, config)?,
            input: seeds.to_vec(),
        })
    }

    /// The seeds, in input order.
    pub fn points(&self) -> &[Point<D>] {
        &self.input
    }

    /// How many seeds kept their spare neighbours when this set was prepared by
    /// [`Self::moved`] (all others were searched again; 0 for [`Self::new`]).
    pub fn reused_lists(&self) -> usize {
        self.index.reused
    }

    /// Number of seeds (at least one).
    pub fn len(&self) -> usize {
        self.input.len()
    }

    /// Always false: a seed set is never empty.
    pub fn is_empty(&self) -> bool {
        self.input.is_empty()
    }
}

/// Seeds in internal order with their BVH and neighbour lists.
pub(crate) struct SeedIndex<const D: usize> {
    /// Coordinates, internal order.
    pub(crate) points: Vec<Point<D>>,
    /// Internal index → input index.
    pub(crate) original: Vec<u32>,
    bvh: Bvh2,
    /// Seeds per BVH primitive: bucket `b` holds internal seeds `b·bucket ..`.
    bucket: usize,
    /// `k` nearest neighbours of each seed (internal indices), nearest first, `k` per seed.
    lists: Vec<u32>,
    k: usize,
    /// Longer lists kept for [`SeedIndex::moved`] (none when `spare_neighbours` is 0).
    spare: SpareLists,
    /// Seeds whose lists [`SeedIndex::moved`] certified instead of searching.
    reused: usize,
}

/// Per internal seed, its `stride` nearest seeds (internal indices, nearest first, padded
/// with `u32::MAX`) and a radius `ρ`: every other seed is at least `ρ` away.
#[derive(Default)]
struct SpareLists {
    stride: usize,
    lists: Vec<u32>,
    radius: Vec<f64>,
}

/// The outputs of the list builder for one run of members.
struct ListChunk<'a> {
    /// Internal seeds, spatially coherent (increasing internal order).
    members: &'a [u32],
    /// `k` slots per member.
    lists: &'a mut [u32],
    /// `stride` slots per member (empty without spare lists).
    spare: &'a mut [u32],
    /// One per member (empty without spare lists).
    radius: &'a mut [f64],
}

/// Reusable buffers of one worker for BVH queries.
#[derive(Default)]
pub(crate) struct QueryScratch {
    pub(crate) stack: Vec<(f64, u32)>,
    pub(crate) best: Vec<(f64, u32, u32)>,
}

impl<const D: usize> SeedIndex<D> {
    pub(crate) fn build(seeds: &[Point<D>], config: &RvdConfig) -> Result<Self, RvdError> {
        let mut index = Self::sorted(seeds, config)?;
        let members: Vec<u32> = (0..index.points.len() as u32).collect();
        let (lists, spare) = index.compute_lists(&members);
        index.lists = lists;
        index.spare = spare;
        Ok(index)
    }

    /// The seeds checked, in internal order, with their BVH; no lists yet.
    fn sorted(seeds: &[Point<D>], config: &RvdConfig) -> Result<Self, RvdError> {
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
        if config.spare_neighbours > 1024 {
            return Err(RvdError::BadConfig {
                field: "spare_neighbours",
            });
        }
        // Internal order: Morton order of the first three coordinates (ties by input index),
        // so that runs of internal indices are spatially compact. Buckets of consecutive
        // seeds are the primitives of the BVH.
        let original = morton_order(seeds);
        let points: Vec<Point<D>> = original.iter().map(|&o| seeds[o as usize]).collect();
        let bucket = config.seeds_per_leaf.clamp(1, 255);
        let boxes: Vec<Aabb> = points
            .chunks(bucket)
            .map(|members| {
                members
                    .iter()
                    .map(outward_box)
                    .reduce(|a, b| a.union(&b))
                    .expect("non-empty bucket")
            })
            .collect();
        let params = BvhBuildParams {
            pre_split: false,
            ploc_search_distance: PlocSearchDistance::Minimum,
            search_depth_threshold: 0,
            reinsertion_batch_ratio: 0.0,
            post_collapse_reinsertion_batch_ratio_multiplier: 0.0,
            sort_precision: SortPrecision::U64,
            max_prims_per_leaf: 1,
            collapse_traversal_cost: 1.0,
        };
        let bvh = build_bvh2(&boxes, params, &mut Duration::default());
        let k = config.neighbours.min(seeds.len() - 1);
        let stride = if config.spare_neighbours == 0 {
            0
        } else {
            (k + config.spare_neighbours).min(seeds.len() - 1)
        };
        Ok(Self {
            points,
            original,
            bvh,
            bucket,
            lists: Vec::new(),
            k,
            spare: SpareLists {
                stride,
                ..SpareLists::default()
            },
            reused: 0,
        })
    }

    /// See [`VoronoiSeeds::moved`]. The new internal order, BVH and lists are those of a
    /// fresh [`SeedIndex::build`]; only the search for the lists is skipped where certified.
    fn moved(&self, seeds: &[Point<D>], config: &RvdConfig) -> Result<Self, RvdError> {
        let mut index = Self::sorted(seeds, config)?;
        let n = index.points.len();
        let (k, stride) = (index.k, index.spare.stride);
        if stride == 0
            || n != self.points.len()
            || stride != self.spare.stride
            || k != self.k
            || index.lists_complete()
        {
            let members: Vec<u32> = (0..n as u32).collect();
            let (lists, spare) = index.compute_lists(&members);
            index.lists = lists;
            index.spare = spare;
            return Ok(index);
        }
        // Old internal index of each input index, new internal index of each input index.
        let mut old_of = vec![0u32; n];
        for (i, &o) in self.original.iter().enumerate() {
            old_of[o as usize] = i as u32;
        }
        let mut new_of = vec![0u32; n];
        for (i, &o) in index.original.iter().enumerate() {
            new_of[o as usize] = i as u32;
        }
        // New internal index of each old internal index: the old lists' entries are old
        // internal indices, spatially coherent, so this table is read near where it was
        // read last (through the input index, each entry would be a cache miss).
        let new_of_old: Vec<u32> = self.original.iter().map(|&o| new_of[o as usize]).collect();
        // Displacements (new internal order), and an absolute slack covering the rounding of
        // distances between coordinates of this magnitude.
        let shift: Vec<f64> = (0..n)
            .map(|i| {
                let old = &self.points[old_of[index.original[i] as usize] as usize];
                squared_distance(&index.points[i], old).sqrt()
            })
            .collect();
        let shift_max = shift.iter().fold(0.0f64, |a, &b| a.max(b));
        let grid = DisplacementGrid::new(&index.points, &shift, &self.spare.radius);
        let magnitude = index
            .points
            .iter()
            .chain(&self.points)
            .flat_map(|p| p.iter())
            .fold(0.0f64, |a, &b| a.max(b.abs()));
        let slack = 64.0 * f64::EPSILON * magnitude;
        // Seed `i`'s old spare list in new indices, nearest first, in `near`, and the radius
        // it still covers when that certifies its first `k` entries.
        let certify = |i: usize, near: &mut Vec<(u64, u32, u32)>| -> Option<f64> {
            let old = old_of[index.original[i] as usize] as usize;
            near.clear();
            for &j in &self.spare.lists[old * stride..(old + 1) * stride] {
                if j == u32::MAX {
                    break;
                }
                let jn = new_of_old[j as usize];
                let o = index.original[jn as usize];
                let d = squared_distance(&index.points[i], &index.points[jn as usize]);
                near.push((d.to_bits(), o, jn));
            }
            // The old list's order, after a small move: nearly sorted already.
            insertion_sort(near);
            // ρ_i less what the seeds may have moved toward each other, less rounding.
            let nearby = grid.max_within(&index.points[i], self.spare.radius[old], shift_max);
            let covered =
                (self.spare.radius[old] - shift[i] - nearby - slack) * (1.0 - CERTIFICATE_SLACK);
            let certified =
                near.len() >= k && f64::from_bits(near[k - 1].0).sqrt() + slack < covered;
            certified.then_some(covered)
        };
        // Searching the lists of scattered seeds again costs more per seed than searching
        // every list (the builder's buckets of consecutive seeds stay compact): when a
        // sample says too few lists would be kept, search them all (the same lists).
        let mut near: Vec<(u64, u32, u32)> = Vec::with_capacity(stride);
        let sampled = (0..n).step_by(CERTIFICATE_SAMPLE_STRIDE);
        let kept = sampled
            .clone()
            .filter(|&i| certify(i, &mut near).is_some())
            .count();
        if (kept as f64) < MIN_KEPT_FRACTION * sampled.len() as f64 {
            let members: Vec<u32> = (0..n as u32).collect();
            let (lists, spare) = index.compute_lists(&members);
            index.lists = lists;
            index.spare = spare;
            return Ok(index);
        }
        let mut lists = vec![0u32; n * k];
        let mut spare = vec![u32::MAX; n * stride];
        let mut radius = vec![0.0f64; n];
        let failed: Vec<u32> = lists
            .par_chunks_mut(LIST_CHUNK * k)
            .zip(spare.par_chunks_mut(LIST_CHUNK * stride))
            .zip(radius.par_chunks_mut(LIST_CHUNK))
            .enumerate()
            .map(|(c, ((lists, spare), radius))| {
                let mut near: Vec<(u64, u32, u32)> = Vec::with_capacity(stride);
                let mut failed = Vec::new();
                for (m, r) in radius.iter_mut().enumerate() {
                    let i = c * LIST_CHUNK + m;
                    let Some(covered) = certify(i, &mut near) else {
                        failed.push(i as u32);
                        continue;
                    };
                    for (dst, e) in lists[m * k..(m + 1) * k].iter_mut().zip(&near) {
                        *dst = e.2;
                    }
                    for (dst, e) in spare[m * stride..(m + 1) * stride].iter_mut().zip(&near) {
                        *dst = e.2;
                    }
                    *r = covered;
                }
                failed
            })
            .reduce(Vec::new, |mut a, b| {
                a.extend(b);
                a
            });
        index.reused = n - failed.len();
        if !failed.is_empty() {
            let (found, found_spare) = index.compute_lists(&failed);
            for (f, &i) in failed.iter().enumerate() {
                let i = i as usize;
                lists[i * k..(i + 1) * k].copy_from_slice(&found[f * k..(f + 1) * k]);
                spare[i * stride..(i + 1) * stride]
                    .copy_from_slice(&found_spare.lists[f * stride..(f + 1) * stride]);
                radius[i] = found_spare.radius[f];
            }
        }
        index.lists = lists;
        index.spare = SpareLists {
            stride,
            lists: spare,
            radius,
        };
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

    /// The `k` nearest neighbours of each of `members` (and their spare lists when the
    /// index keeps them), `k` slots per member in `members` order, bucket by bucket: a
    /// run of members (spatially compact) shares one BVH traversal that gathers every seed
    /// within a radius `r` of the run's box; each member then keeps the candidates within
    /// `r` of itself, or within a tighter radius when that leaves enough (a branch-free
    /// distance scan over a contiguous copy), and selects its nearest among them. The
    /// selection is exact whenever enough candidates lie within `r` (any other seed is
    /// farther than `r`); otherwise that member falls back to a k-nearest query. `r` is
    /// carried from bucket to bucket.
    #[inline(never)]
    fn compute_lists(&self, members: &[u32]) -> (Vec<u32>, SpareLists) {
        let (k, stride) = (self.k, self.spare.stride);
        let m = members.len();
        let mut lists = vec![0u32; m * k];
        let mut spare = SpareLists {
            stride,
            lists: vec![u32::MAX; m * stride],
            radius: vec![0.0; if stride > 0 { m } else { 0 }],
        };
        if k == 0 {
            return (lists, spare);
        }
        // Split the outputs into one chunk per parallel work item.
        let mut chunks = Vec::with_capacity(m.div_ceil(LIST_CHUNK));
        let (mut rest_l, mut rest_s, mut rest_r) =
            (&mut lists[..], &mut spare.lists[..], &mut spare.radius[..]);
        for run in members.chunks(LIST_CHUNK) {
            let (l, tl) = std::mem::take(&mut rest_l).split_at_mut(run.len() * k);
            let (sp, ts) = std::mem::take(&mut rest_s).split_at_mut(run.len() * stride);
            let (r, tr) =
                std::mem::take(&mut rest_r).split_at_mut(if stride > 0 { run.len() } else { 0 });
            (rest_l, rest_s, rest_r) = (tl, ts, tr);
            chunks.push(ListChunk {
                members: run,
                lists: l,
                spare: sp,
                radius: r,
            });
        }
        chunks
            .into_par_iter()
            .for_each_init(ListScratch::<D>::default, |scratch, chunk| {
                self.chunk_lists(chunk, scratch)
            });
        (lists, spare)
    }

    /// The lists of one chunk of members (see [`Self::compute_lists`]).
    fn chunk_lists(&self, out: ListChunk<'_>, scratch: &mut ListScratch<D>) {
        let (k, stride) = (self.k, self.spare.stride);
        // Seeds selected per member: the list, or the longer spare list.
        let want = k.max(stride);
        let members = out.members;
        let mut radius: Option<f64> = None;
        let mut b0 = 0;
        while b0 < members.len() {
            if radius.is_none() {
                let first = members[b0];
                let p = &self.points[first as usize];
                self.knn(p, Some(first), k, f64::INFINITY, &mut scratch.query);
                let dk = scratch.query.best.last().map_or(0.0, |b| b.0).sqrt();
                radius = Some(dk * LIST_RADIUS_MARGIN);
            }
            let r = radius.expect("set above");
            let r2 = r * r;
            // Grow the bucket while its box stays small against the radius estimate (so the
            // gathered candidates stay few).
            let mut lo = [f64::INFINITY; 3];
            let mut hi = [f64::NEG_INFINITY; 3];
            let mut b1 = b0;
            while b1 < members.len() && b1 - b0 < LIST_BUCKET {
                let p = &self.points[members[b1] as usize];
                let mut nlo = lo;
                let mut nhi = hi;
                for a in 0..3 {
                    nlo[a] = nlo[a].min(p[a]);
                    nhi[a] = nhi[a].max(p[a]);
                }
                let diag2: f64 = (0..3).map(|a| (nhi[a] - nlo[a]).powi(2)).sum();
                if b1 > b0 && diag2 > 2.0 * r2 {
                    break;
                }
                lo = nlo;
                hi = nhi;
                b1 += 1;
            }
            self.gather(
                &lo,
                &hi,
                r2,
                &mut scratch.candidates,
                &mut scratch.query.stack,
            );
            scratch.points.clear();
            scratch
                .points
                .extend(scratch.candidates.iter().map(|&j| self.points[j as usize]));
            scratch.keys.clear();
            scratch.keys.extend(
                scratch
                    .candidates
                    .iter()
                    .map(|&j| neighbour_key(0.0, self.original[j as usize], j)),
            );
            let m = scratch.candidates.len();
            let mut widest = 0.0f64;
            // Each member first keeps the candidates within a tighter radius, its
            // predecessor's last selected distance with a margin (neighbours in the bucket have
            // similar spacings), so that fewer are selected from; when that leaves no more
            // than it selects, it keeps those within `r` instead, as without it. With more,
            // the nearest `want` within the tighter radius are the nearest `want` within `r`.
            let mut tight2 = r2;
            for slot in b0..b1 {
                let i = members[slot];
                let p = &self.points[i as usize];
                let buffer = &mut scratch.near;
                if buffer.len() < m {
                    buffer.resize(m, 0);
                }
                let mut within2 = tight2.min(r2);
                let mut count;
                loop {
                    // Every candidate is written and those in range kept by advancing the
                    // count: whether one is in range is as good as random.
                    count = 0;
                    for (q, &key) in scratch.points.iter().zip(&scratch.keys) {
                        let d = squared_distance(p, q);
                        buffer[count] = key | (d.to_bits() as u128) << 64;
                        count += usize::from(d <= within2 && key_seed(key) != i);
                    }
                    if within2 >= r2 || count > want {
                        break;
                    }
                    within2 = r2;
                }
                let near = &mut buffer[..count];
                // The selected neighbours, nearest first, and the radius they cover.
                let (kept, covered): (&[NeighbourKey], f64) = if near.len() >= k {
                    let take = want.min(near.len());
                    if near.len() > take {
                        near.select_nth_unstable(take - 1);
                    }
                    near[..take].sort_unstable();
                    // Every seed within the radius scanned is in `near`; past `take` the last
                    // one kept bounds the rest (with no more than `take`, the radius was `r`).
                    let covered = if near.len() > take {
                        key_distance(near[take - 1]).sqrt()
                    } else {
                        r
                    };
                    (&near[..take], covered)
                } else {
                    // Fewer than k within r: try twice the radius, then everything.
                    let mut bound = 4.0 * r2;
                    self.knn(p, Some(i), want, bound, &mut scratch.query);
                    if scratch.query.best.len() < k {
                        bound = f64::INFINITY;
                        self.knn(p, Some(i), want, bound, &mut scratch.query);
                    }
                    let found = scratch.query.best.len();
                    if buffer.len() < found {
                        buffer.resize(found, 0);
                    }
                    let near = &mut buffer[..found];
                    for (dst, &(d, o, j)) in near.iter_mut().zip(&scratch.query.best) {
                        *dst = neighbour_key(d, o, j);
                    }
                    let covered = if near.len() == want {
                        key_distance(near[want - 1]).sqrt()
                    } else {
                        bound.sqrt()
                    };
                    (&near[..], covered)
                };
                for (dst, &e) in out.lists[slot * k..(slot + 1) * k].iter_mut().zip(kept) {
                    *dst = key_seed(e);
                }
                widest = widest.max(key_distance(kept[k - 1]));
                tight2 =
                    key_distance(kept[kept.len() - 1]) * (LIST_RADIUS_MARGIN * LIST_RADIUS_MARGIN);
                if stride > 0 {
                    for (dst, &e) in out.spare[slot * stride..(slot + 1) * stride]
                        .iter_mut()
                        .zip(kept)
                    {
                        *dst = key_seed(e);
                    }
                    out.radius[slot] = covered;
                }
            }
            // Next bucket: a little more than this one needed.
            radius = Some(widest.sqrt() * LIST_RADIUS_MARGIN);
            b0 = b1;
        }
    }

    /// All seeds whose box lies within squared distance `r2` of the box `[lo, hi]`.
    #[inline(never)]
    fn gather(
        &self,
        lo: &[f64; 3],
        hi: &[f64; 3],
        r2: f64,
        out: &mut Vec<u32>,
        stack: &mut Vec<(f64, u32)>,
    ) {
        out.clear();
        stack.clear();
        if self.bvh.nodes.is_empty() {
            return;
        }
        let limit = r2 * (1.0 + BOX_SLACK);
        stack.push((0.0, 0));
        while let Some((_, node)) = stack.pop() {
            let nd = &self.bvh.nodes[node as usize];
            if box_box_distance(lo, hi, &nd.aabb) > limit {
                continue;
            }
            if nd.is_leaf() {
                // Keep only the seeds themselves within r of the box.
                for j in self.leaf_seeds(nd) {
                    let p = &self.points[j as usize];
                    let mut d2 = 0.0;
                    for a in 0..3 {
                        let d = gap(p[a], p[a], lo[a], hi[a]);
                        d2 += d * d;
                    }
                    if d2 <= limit {
                        out.push(j);
                    }
                }
            } else {
                stack.push((0.0, nd.first_index));
                stack.push((0.0, nd.first_index + 1));
            }
        }
    }

    /// The `k` nearest seeds of `q` (excluding internal seed `exclude`), in
    /// `scratch.best` as `(squared distance, original index, internal index)`, nearest
    /// first, ties by original index (`k = usize::MAX`: every seed within `bound`). `bound` is
    /// an upper bound of the k-th distance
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
        let unbounded = k == usize::MAX;
        let mut limit = bound;
        stack.push((0.0, 0));
        while let Some((d, node)) = stack.pop() {
            if d > limit * (1.0 + BOX_SLACK) {
                continue;
            }
            let n = &self.bvh.nodes[node as usize];
            if n.is_leaf() {
                for j in self.leaf_seeds(n) {
                    if Some(j) == exclude {
                        continue;
                    }
                    let dj = squared_distance(q, &self.points[j as usize]);
                    if dj > bound {
                        continue;
                    }
                    let oj = self.original[j as usize];
                    if unbounded {
                        // A range query: collect, sort once at the end.
                        best.push((dj, oj, j));
                        continue;
                    }
                    if best.len() == k {
                        let &(dl, ol, _) = best.last().expect("k > 0");
                        if !before(dj, oj, dl, ol) {
                            continue;
                        }
                        best.pop();
                    }
                    let at = best.partition_point(|&(de, oe, _)| before(de, oe, dj, oj));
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
        if unbounded {
            best.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        }
    }

    /// The internal seeds of a leaf (its buckets are consecutive in the internal order only
    /// when it holds one bucket, which the build parameters guarantee).
    #[inline]
    fn leaf_seeds(&self, leaf: &obvhs::bvh2::node::Bvh2Node) -> std::ops::Range<u32> {
        let b = self.bvh.primitive_indices[leaf.first_index as usize] as usize;
        let start = b * self.bucket;
        let end = (start + self.bucket * leaf.prim_count as usize).min(self.points.len());
        start as u32..end as u32
    }

    /// The internal index of the seed nearest to `q` (ties by original index).
    pub(crate) fn nearest(&self, q: &Point<D>, scratch: &mut QueryScratch) -> u32 {
        self.knn(q, None, 1, f64::INFINITY, scratch);
        scratch.best[0].2
    }
}

/// The largest displacement among the seeds whose new position lies in each cell of a
/// uniform grid over the first three coordinates: a bound, for a ball, on how far any seed
/// now inside it moved.
struct DisplacementGrid {
    lo: [f64; 3],
    cell: f64,
    dims: [usize; 3],
    max_shift: Vec<f64>,
}

impl DisplacementGrid {
    fn new<const D: usize>(points: &[Point<D>], shift: &[f64], radius: &[f64]) -> Self {
        let (lo, hi) = spatial_box(points);
        let mut sorted: Vec<f64> = radius.iter().copied().filter(|r| r.is_finite()).collect();
        let median = if sorted.is_empty() {
            0.0
        } else {
            let m = sorted.len() / 2;
            *sorted.select_nth_unstable_by(m, f64::total_cmp).1
        };
        let extent = (0..3).map(|a| hi[a] - lo[a]).fold(0.0f64, f64::max);
        // Cells of twice the median radius (a ball of that radius spans at most two per
        // axis), no more than about 4 per seed.
        let floor = extent / (4.0 * points.len() as f64).cbrt();
        let cell = (2.0 * median).max(floor).max(f64::MIN_POSITIVE);
        let dims: [usize; 3] =
            std::array::from_fn(|a| (((hi[a] - lo[a]) / cell) as usize).saturating_add(1));
        let mut max_shift = vec![0.0f64; dims[0] * dims[1] * dims[2]];
        let mut grid = Self {
            lo,
            cell,
            dims,
            max_shift: Vec::new(),
        };
        for (p, &s) in points.iter().zip(shift) {
            let c: [usize; 3] = std::array::from_fn(|a| grid.axis_cell(p[a], a));
            let c = (c[2] * dims[1] + c[1]) * dims[0] + c[0];
            max_shift[c] = max_shift[c].max(s);
        }
        grid.max_shift = max_shift;
        grid
    }

    /// The cell index of coordinate `x` along axis `a`, clamped to the grid: monotone in `x`
    /// (correctly rounded steps), so a range of coordinates maps into the range of its ends'
    /// indices.
    #[inline]
    fn axis_cell(&self, x: f64, a: usize) -> usize {
        let c = (x - self.lo[a]) / self.cell;
        if c <= 0.0 {
            0
        } else {
            (c as usize).min(self.dims[a] - 1)
        }
    }

    /// The largest displacement of a seed now within `r` of `p` (at most `fallback`, the
    /// largest of all, which a ball wider than a cell gets).
    fn max_within<const D: usize>(&self, p: &Point<D>, r: f64, fallback: f64) -> f64 {
        if r.is_nan() || r > self.cell {
            return fallback;
        }
        // Widened beyond the rounding of `p ± r`: every seed within `r` of `p` along an
        // axis has a cell index (the same correctly rounded, monotone formula) in range.
        let reach = |a: usize| r * (1.0 + 1e-9) + 1e-12 * (p[a].abs() + self.cell);
        let lo: [usize; 3] = std::array::from_fn(|a| self.axis_cell(p[a] - reach(a), a));
        let hi: [usize; 3] = std::array::from_fn(|a| self.axis_cell(p[a] + reach(a), a));
        let mut m = 0.0f64;
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                let row = (z * self.dims[1] + y) * self.dims[0];
                for x in lo[0]..=hi[0] {
                    m = m.max(self.max_shift[row + x]);
                }
            }
        }
        m
    }
}

/// Sorts `v` by insertion: linear in its length for a nearly sorted `v`. The keys the
/// lists sort are distinct, so the order is the one any sort gives.
fn insertion_sort<T: Ord + Copy>(v: &mut [T]) {
    for i in 1..v.len() {
        let x = v[i];
        let mut j = i;
        while j > 0 && v[j - 1] > x {
            v[j] = v[j - 1];
            j -= 1;
        }
        v[j] = x;
    }
}

/// The bounding box of the points' first three coordinates (empty: infinities).
fn spatial_box<const D: usize>(points: &[Point<D>]) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in points {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    (lo, hi)
}

/// Input indices sorted by the Morton code of the first three coordinates (quantised to 21
/// bits per axis in the bounding box), ties by index: an LSD radix sort, stable.
#[inline(never)]
fn morton_order<const D: usize>(seeds: &[Point<D>]) -> Vec<u32> {
    let (lo, hi) = spatial_box(seeds);
    let scale: [f64; 3] = std::array::from_fn(|a| {
        let w = hi[a] - lo[a];
        if w > 0.0 {
            ((1u64 << 21) - 1) as f64 / w
        } else {
            0.0
        }
    });
    let spread = |v: u64| -> u64 {
        let mut x = v & 0x1f_ffff;
        x = (x | x << 32) & 0x1f_0000_0000_ffff;
        x = (x | x << 16) & 0x1f_0000_ff00_00ff;
        x = (x | x << 8) & 0x100f_00f0_0f00_f00f;
        x = (x | x << 4) & 0x10c3_0c30_c30c_30c3;
        x = (x | x << 2) & 0x1249_2492_4924_9249;
        x
    };
    let mut keys: Vec<(u64, u32)> = seeds
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let q: [u64; 3] = std::array::from_fn(|a| ((p[a] - lo[a]) * scale[a]) as u64);
            (
                spread(q[0]) | spread(q[1]) << 1 | spread(q[2]) << 2,
                i as u32,
            )
        })
        .collect();
    let mut other = keys.clone();
    const BITS: u32 = 11;
    for pass in 0..6 {
        let shift = pass * BITS;
        let mut count = [0usize; 1 << BITS];
        for &(k, _) in &keys {
            count[((k >> shift) & ((1 << BITS) - 1)) as usize] += 1;
        }
        let mut sum = 0;
        for c in &mut count {
            let n = *c;
            *c = sum;
            sum += n;
        }
        for &e in &keys {
            let d = ((e.0 >> shift) & ((1 << BITS) - 1)) as usize;
            other[count[d]] = e;
            count[d] += 1;
        }
        std::mem::swap(&mut keys, &mut other);
    }
    keys.into_iter().map(|(_, i)| i).collect()
}

/// The order of neighbours: `(distance, input index)` lexicographically.
#[inline(always)]
fn before(d: f64, o: u32, e: f64, p: u32) -> bool {
    d < e || (d == e && o < p)
}

/// Relative slack of the certificate of [`SeedIndex::moved`], far above the rounding of
/// the distances it compares.
const CERTIFICATE_SLACK: f64 = 1e-9;
/// Every this many seeds (in internal order) [`SeedIndex::moved`] first tries the
/// certificate on, to estimate how many lists it would keep.
const CERTIFICATE_SAMPLE_STRIDE: usize = 16;
/// Below this fraction of the sample certified, [`SeedIndex::moved`] searches every list
/// afresh: at 100k seeds a fresh search costs about 1.0 µs per seed, checking a
/// certificate 0.3 µs and searching a scattered seed again 1.6 µs, so the two break even
/// with about 55 % of the lists kept.
const MIN_KEPT_FRACTION: f64 = 0.55;

/// Seeds per bucket of the list builder (one BVH gather each).
const LIST_BUCKET: usize = 16;
/// Seeds per parallel work item of the list builder.
const LIST_CHUNK: usize = 512;
/// A bucket gathers within this factor of the previous bucket's widest k-th distance.
const LIST_RADIUS_MARGIN: f64 = 1.15;

/// Scratch of the list builder.
#[derive(Default)]
struct ListScratch<const D: usize> {
    query: QueryScratch,
    candidates: Vec<u32>,
    /// The candidates' coordinates, contiguous (parallel to `candidates`).
    points: Vec<Point<D>>,
    /// The candidates as [`NeighbourKey`]s without their distance (parallel to
    /// `candidates`).
    keys: Vec<NeighbourKey>,
    /// The candidates in range, as [`NeighbourKey`]s, in a prefix (never shorter than
    /// `candidates`).
    near: Vec<NeighbourKey>,
}

/// A candidate neighbour as one integer that sorts in the neighbour order: the bits of its
/// squared distance (non-negative floats order like their bits), then its input index, then
/// its internal index, as `d · 2⁶⁴ + o · 2³² + j`. One integer comparison per step of a sort
/// instead of a tuple's chain of them.
type NeighbourKey = u128;

#[inline(always)]
fn neighbour_key(d: f64, original: u32, internal: u32) -> NeighbourKey {
    (d.to_bits() as u128) << 64 | (original as u128) << 32 | internal as u128
}

/// The squared distance of a key.
#[inline(always)]
fn key_distance(key: NeighbourKey) -> f64 {
    f64::from_bits((key >> 64) as u64)
}

/// The internal index of a key.
#[inline(always)]
fn key_seed(key: NeighbourKey) -> u32 {
    key as u32
}

/// The gap between the intervals `[lo, hi]` and `[blo, bhi]` (each with its ends in order):
/// `blo − hi` or `lo − bhi`, whichever is positive, or 0 where they overlap. Branch-free, as
/// the side a query falls on is as good as random in a traversal; the same value the
/// three-way test picks.
#[inline(always)]
fn gap(lo: f64, hi: f64, blo: f64, bhi: f64) -> f64 {
    (blo - hi).max(lo - bhi).max(0.0)
}

/// Squared distance between an f64 box and an f32 node box (0 if they overlap).
#[inline]
fn box_box_distance(lo: &[f64; 3], hi: &[f64; 3], b: &Aabb) -> f64 {
    let blo = b.min.to_array();
    let bhi = b.max.to_array();
    let mut s = 0.0;
    for k in 0..3 {
        let d = gap(lo[k], hi[k], blo[k] as f64, bhi[k] as f64);
        s += d * d;
    }
    s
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
        let d = gap(q[k], q[k], lo[k] as f64, hi[k] as f64);
        s += d * d;
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use meniscus_mesh::rng::SplitMix64;

    /// Every list is the exact k-nearest prefix (distance, then input index) of a brute-force
    /// sort, in 3-D and 6-D, with clustered and duplicated seeds.
    fn check<const D: usize>(seeds: &[Point<D>], config: &RvdConfig) {
        check_index(&SeedIndex::build(seeds, config).unwrap(), seeds);
    }

    fn check_index<const D: usize>(index: &SeedIndex<D>, seeds: &[Point<D>]) {
        let internal_of: Vec<u32> = {
            let mut v = vec![0u32; seeds.len()];
            for (k, &o) in index.original.iter().enumerate() {
                v[o as usize] = k as u32;
            }
            v
        };
        for i in 0..seeds.len() {
            let mut all: Vec<(f64, u32)> = (0..seeds.len())
                .filter(|&j| j != i)
                .map(|j| (squared_distance(&seeds[i], &seeds[j]), j as u32))
                .collect();
            all.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            let list: Vec<u32> = index
                .list(internal_of[i])
                .iter()
                .map(|&j| index.original[j as usize])
                .collect();
            let want: Vec<u32> = all.iter().take(index.k).map(|e| e.1).collect();
            assert_eq!(list, want, "seed {i}");
        }
    }

    #[test]
    fn lists_are_exact_nearest_prefixes() {
        let mut rng = SplitMix64::new(3);
        let mut seeds: Vec<Point<3>> = (0..3000).map(|_| rng.unit_vector().to_array()).collect();
        // A tight cluster and duplicates.
        for k in 0..200 {
            let p = seeds[k];
            seeds.push([p[0] + 1e-7 * rng.next_f64(), p[1], p[2]]);
        }
        seeds.extend_from_within(0..50);
        check(&seeds, &RvdConfig::default());
        check(
            &seeds,
            &RvdConfig {
                neighbours: 5,
                seeds_per_leaf: 1,
                spare_neighbours: 0,
            },
        );
        check(
            &seeds,
            &RvdConfig {
                spare_neighbours: 7,
                ..RvdConfig::default()
            },
        );
        let lifted: Vec<Point<6>> = seeds
            .iter()
            .map(|p| [p[0], p[1], p[2], 0.3 * p[0], -0.2 * p[2], 0.1 * p[1]])
            .collect();
        check(&lifted, &RvdConfig::default());
    }

    /// Moved seeds: the lists are those of a fresh build (exact k-nearest prefixes), whether
    /// they were certified or searched again, and the internal order is the fresh one; small
    /// moves certify most lists, a few far jumps force searches.
    #[test]
    fn moved_lists_are_the_fresh_lists() {
        // Near the origin, and far from it (where the displacement grid's cell indices and
        // the certificate's slack meet coordinates 10⁴ times the spacing's scale).
        for offset in [0.0, 1e4] {
            check_moved(offset);
        }
    }

    fn check_moved(offset: f64) {
        let mut rng = SplitMix64::new(11);
        let seeds: Vec<Point<3>> = (0..4000)
            .map(|_| rng.unit_vector().to_array().map(|c| c + offset))
            .collect();
        let config = RvdConfig {
            spare_neighbours: 12,
            ..RvdConfig::default()
        };
        let mut index = SeedIndex::build(&seeds, &config).unwrap();
        let spacing = (4.0 * std::f64::consts::PI / seeds.len() as f64).sqrt();
        let mut current = seeds.clone();
        for round in 0..4 {
            for (s, p) in current.iter_mut().enumerate() {
                // Small jitter everywhere, and a few seeds thrown far in the second round.
                let step = if round == 1 && s % 500 == 0 {
                    0.3
                } else {
                    0.02 * spacing
                };
                for c in p.iter_mut() {
                    *c += step * (2.0 * rng.next_f64() - 1.0);
                }
            }
            let moved = index.moved(&current, &config).unwrap();
            check_index(&moved, &current);
            let fresh = SeedIndex::build(&current, &config).unwrap();
            assert_eq!(
                moved.original, fresh.original,
                "round {round}: internal order"
            );
            assert_eq!(moved.lists, fresh.lists, "round {round}: lists");
            let n = current.len();
            // A few far jumps force searches around them, not everywhere.
            if round == 1 {
                assert!(moved.reused < n, "a far jump must force searches");
            }
            assert!(
                moved.reused > n / 2,
                "round {round}: reused only {}",
                moved.reused
            );
            index = moved;
        }
        // Every seed moved about two spacings: the sample certifies too few lists, and every
        // list is searched afresh.
        for p in current.iter_mut() {
            for c in p.iter_mut() {
                *c += 2.0 * spacing * (2.0 * rng.next_f64() - 1.0);
            }
        }
        let moved = index.moved(&current, &config).unwrap();
        check_index(&moved, &current);
        let fresh = SeedIndex::build(&current, &config).unwrap();
        assert_eq!(moved.lists, fresh.lists, "after a large move: lists");
        assert_eq!(
            moved.spare.lists, fresh.spare.lists,
            "after a large move: spare lists"
        );
        assert_eq!(moved.reused, 0);
        // Without spare neighbours, moving searches every list.
        let plain = SeedIndex::build(&seeds, &RvdConfig::default()).unwrap();
        let moved = plain.moved(&current, &RvdConfig::default()).unwrap();
        check_index(&moved, &current);
        assert_eq!(moved.reused, 0);
    }
}
