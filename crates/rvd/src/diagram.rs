//! The restricted Voronoi diagram of a seed set on a surface, and its traversals.
//!
//! Triangles are processed in fixed blocks (parallel over blocks with rayon). In each
//! triangle the kernel finds the seed nearest to its first corner (a walk over the neighbour
//! lists from the previous triangle's seed, certified by the security radius, with a BVH
//! query as fallback), clips the triangle to that seed's cell, and propagates to the seeds
//! across the polygon's bisector edges until every cell meeting the triangle is done. Per-seed
//! sums are accumulated per block, then merged in block order: the results do not depend on
//! the number of threads.

use std::sync::atomic::{AtomicU32, Ordering};

use rayon::prelude::*;

use crate::clip::{Clipper, Tri, is_edge};
use crate::integrate::{CvtIntegrator, CvtMoments, DensityCvtIntegrator, PolygonIntegrator};
use crate::piece::Piece;
use crate::seeds::{QueryScratch, SeedIndex, VoronoiSeeds};
use crate::surface::squared_distance;
use crate::{Point, RvdConfig, RvdError, Surface};

/// Triangles per block: the unit of parallel work and of the fixed-order reduction.
pub(crate) const BLOCK_TRIANGLES: usize = 512;
/// Walk steps before the nearest-seed search falls back to a BVH query.
const MAX_WALK_STEPS: usize = 16;

/// The restricted Voronoi diagram of seeds on a surface.
///
/// Building it with [`Self::new`] sorts the seeds into a BVH and computes their neighbour
/// lists (the "neighbour search"); [`Self::with_seeds`] borrows seeds already prepared
/// ([`VoronoiSeeds`]), so the diagrams of one seed set on several surfaces share that work.
/// The polygons are computed on demand by each traversal, so a pass costs no memory per
/// triangle.
pub struct RestrictedVoronoi<'s, const D: usize> {
    surface: &'s Surface<D>,
    seeds: SeedsRef<'s, D>,
    /// Per surface vertex: the internal seed whose cell holds it, or [`UNKNOWN_CELL`] until a
    /// traversal has needed it.
    corner_cell: Vec<AtomicU32>,
    /// Per surface vertex: the internal seed its cell search starts from, or
    /// [`UNKNOWN_CELL`]; empty when no guesses were given ([`Self::with_nearest_hints`]).
    start_hint: Vec<u32>,
}

/// A vertex whose cell is not yet known.
const UNKNOWN_CELL: u32 = u32::MAX;

impl<'s, const D: usize> RestrictedVoronoi<'s, D> {
    /// Prepares the diagram of `seeds` on `surface`. Fails on an empty seed set
    /// ([`RvdError::NoSeeds`]), a non-finite or out-of-range seed (naming it), or a bad
    /// configuration.
    pub fn new(
        surface: &'s Surface<D>,
        seeds: &[Point<D>],
        config: &RvdConfig,
    ) -> Result<Self, RvdError> {
        Ok(Self::from_ref(
            surface,
            SeedsRef::Owned(Box::new(VoronoiSeeds::new(seeds, config)?)),
        ))
    }

    /// The diagram of prepared `seeds` on `surface` (no neighbour search: the seeds' BVH and
    /// lists are shared). The result is the same as [`Self::new`] with the same seeds and
    /// configuration, bit for bit.
    pub fn with_seeds(surface: &'s Surface<D>, seeds: &'s VoronoiSeeds<D>) -> Self {
        Self::from_ref(surface, SeedsRef::Borrowed(seeds))
    }

    fn from_ref(surface: &'s Surface<D>, seeds: SeedsRef<'s, D>) -> Self {
        Self {
            surface,
            seeds,
            corner_cell: (0..surface.points().len())
                .map(|_| AtomicU32::new(UNKNOWN_CELL))
                .collect(),
            start_hint: Vec::new(),
        }
    }

    /// Starts the search for the cell of each surface vertex from a guess: `hints[v]` is the
    /// input index of a seed thought nearest to vertex `v`, for instance what
    /// [`Self::nearest_seeds`] found for nearby seeds on the same surface (an optimiser's
    /// previous iterate). Any value is allowed, and a missing entry, an out-of-range index or
    /// [`u32::MAX`] means no guess: each cell is certified by the same test whatever the
    /// start, so guesses change the speed, never the result.
    pub fn with_nearest_hints(mut self, hints: &[u32]) -> Self {
        if hints.is_empty() {
            self.start_hint.clear();
            return self;
        }
        let original = &self.seeds.original;
        let mut internal = vec![UNKNOWN_CELL; original.len()];
        for (k, &o) in original.iter().enumerate() {
            internal[o as usize] = k as u32;
        }
        self.start_hint = (0..self.surface.points().len())
            .map(|v| {
                hints
                    .get(v)
                    .and_then(|&h| internal.get(h as usize))
                    .copied()
                    .unwrap_or(UNKNOWN_CELL)
            })
            .collect();
        self
    }

    /// Per surface vertex, the input index of the seed whose cell holds it (the nearest seed,
    /// ties to the smaller index), as the traversals so far found it; [`u32::MAX`] for a
    /// vertex they have not needed (after a whole traversal, only vertices of no triangle).
    /// Read-only: what [`Self::with_nearest_hints`] takes for the next diagram.
    pub fn nearest_seeds(&self) -> Vec<u32> {
        self.corner_cell
            .iter()
            .map(|c| match c.load(Ordering::Relaxed) {
                UNKNOWN_CELL => u32::MAX,
                cell => self.seeds.original[cell as usize],
            })
            .collect()
    }

    /// The surface.
    pub fn surface(&self) -> &'s Surface<D> {
        self.surface
    }

    /// The seeds, in input order.
    pub fn seeds(&self) -> &[Point<D>] {
        self.seeds.prepared().points()
    }

    /// Integrates `integrator` over every piece; one value per seed (input order).
    pub fn integrate<I: PolygonIntegrator<D>>(&self, integrator: &I) -> Vec<I::Value> {
        let n = self.seeds.len();
        let blocks = self.block_count();
        let partials: Vec<Vec<(u32, I::Value)>> = (0..blocks)
            .into_par_iter()
            .map_init(Clipper::<D>::new, |clipper, b| {
                let mut acc = SparseAccumulator::new();
                let mut values: Vec<I::Value> = Vec::new();
                self.visit_block(b, clipper, |piece| {
                    let slot = acc.slot(piece.seed);
                    if slot == values.len() {
                        values.push(integrator.zero());
                    }
                    integrator.integrate(piece, &mut values[slot]);
                });
                acc.keys.iter().copied().zip(values).collect()
            })
            .collect();
        // A seed's first partial moves in (most cells lie in one block: no copy, no merge);
        // later ones merge in block order.
        let mut total: Vec<Option<I::Value>> = vec![None; n];
        for part in partials {
            for (seed, value) in part {
                match &mut total[seed as usize] {
                    Some(sum) => integrator.merge(sum, &value),
                    empty => *empty = Some(value),
                }
            }
        }
        total
            .into_iter()
            .map(|v| v.unwrap_or_else(|| integrator.zero()))
            .collect()
    }

    /// Folds the pieces of each block of triangles into an accumulator of its own (`init`
    /// makes one per block; blocks run in parallel) and returns the accumulators in block
    /// order; within a block the pieces come in the order of [`Self::for_each_piece`], so
    /// the pieces of the whole result, read block after block, are in that order too. For
    /// what is not a per-seed sum (lists of edges, sparse rows) and for callers that want
    /// their own reduction: one reduced in the order of the result does not depend on the
    /// number of threads.
    pub fn fold_blocks<A, F, V>(&self, init: F, fold: V) -> Vec<A>
    where
        A: Send,
        F: Fn() -> A + Sync + Send,
        V: Fn(&mut A, &Piece<'_, D>) + Sync + Send,
    {
        (0..self.block_count())
            .into_par_iter()
            .map_init(Clipper::<D>::new, |clipper, b| {
                let mut acc = init();
                self.visit_block(b, clipper, |piece| fold(&mut acc, piece));
                acc
            })
            .collect()
    }

    /// The most triangles one block of [`Self::fold_blocks`] visits: a size hint for its
    /// accumulators (a block's pieces are a small multiple of its triangles).
    pub fn block_triangles(&self) -> usize {
        BLOCK_TRIANGLES.min(self.surface.triangle_count())
    }

    /// Mass, centroid, energy and gradient of every cell in one pass (no density).
    pub fn cvt(&self) -> CvtMoments<D> {
        CvtMoments::from_cells(self.seeds(), self.integrate(&CvtIntegrator))
    }

    /// Like [`Self::cvt`] with a density per surface vertex (see [`DensityCvtIntegrator`],
    /// built for this diagram's surface).
    pub fn cvt_with_density(&self, density: &DensityCvtIntegrator<'_>) -> CvtMoments<D> {
        CvtMoments::from_cells(self.seeds(), self.integrate(density))
    }

    /// Calls `visit` on every piece, sequentially, triangle by triangle in triangle order
    /// (within a triangle, in the order the propagation reaches the cells).
    pub fn for_each_piece(&self, mut visit: impl FnMut(&Piece<'_, D>)) {
        let blocks = self.block_count();
        let mut clipper = Clipper::<D>::new();
        for b in 0..blocks {
            self.visit_block(b, &mut clipper, &mut visit);
        }
    }

    /// Number of triangle blocks.
    pub(crate) fn block_count(&self) -> usize {
        self.surface.triangle_count().div_ceil(BLOCK_TRIANGLES)
    }

    pub(crate) fn visit_block(
        &self,
        b: usize,
        clipper: &mut Clipper<D>,
        mut visit: impl FnMut(&Piece<'_, D>),
    ) {
        let first = b * BLOCK_TRIANGLES;
        let last = (first + BLOCK_TRIANGLES).min(self.surface.triangle_count());
        let mut previous: Option<u32> = None;
        for t in first..last {
            let tri = Tri::new(self.surface, t);
            let cells = self.corner_cells(&tri, previous, &mut clipper.query);
            previous = Some(cells[0]);
            if cells[0] == cells[1] && cells[1] == cells[2] {
                // All three corners in one cell: the cell holds the whole triangle.
                clipper.whole_triangle(cells[0]);
                visit(&Piece {
                    tri: &tri,
                    seed: self.seeds.original[cells[0] as usize],
                    seed_point: &self.seeds.points[cells[0] as usize],
                    verts: clipper.polygon(),
                    lines: &clipper.lines,
                    original: &self.seeds.original,
                });
                continue;
            }
            // Propagate from the corners' cells across the bisector edges of each piece.
            clipper.start_triangle(cells[0]);
            for &c in &cells[1..] {
                if !clipper.has_reached(c) {
                    clipper.reach(c);
                }
            }
            let mut k = 0;
            while k < clipper.reached.len() {
                let i = clipper.reached[k];
                clipper.clip(&tri, i, &self.seeds);
                k += 1;
                if clipper.polygon().len() < 3 {
                    continue;
                }
                {
                    let piece = Piece {
                        tri: &tri,
                        seed: self.seeds.original[i as usize],
                        seed_point: &self.seeds.points[i as usize],
                        verts: clipper.polygon(),
                        lines: &clipper.lines,
                        original: &self.seeds.original,
                    };
                    visit(&piece);
                }
                for v in 0..clipper.polygon().len() {
                    let code = clipper.lines[clipper.polygon()[v].lout as usize].code;
                    // One branch, not two: edges and bisectors alternate unpredictably.
                    if !is_edge(code) & !clipper.has_reached(code) {
                        clipper.reach(code);
                    }
                }
            }
        }
    }

    /// The internal seeds whose cells hold the three corners of `tri` (nearest seed in the
    /// kernel's model, ties by input index), from the per-vertex cache or by a walk that
    /// starts at the vertex's hint, else at a known corner of the triangle or at
    /// `previous`.
    #[inline]
    fn corner_cells(
        &self,
        tri: &Tri<'_, D>,
        previous: Option<u32>,
        query: &mut QueryScratch,
    ) -> [u32; 3] {
        let mut cells = [UNKNOWN_CELL; 3];
        for m in 0..3 {
            cells[m] = self.corner_cell[tri.vertices[m] as usize].load(Ordering::Relaxed);
        }
        for m in 0..3 {
            if cells[m] != UNKNOWN_CELL {
                continue;
            }
            let start = self
                .start_hint
                .get(tri.vertices[m] as usize)
                .copied()
                .filter(|&h| h != UNKNOWN_CELL)
                .or_else(|| cells.iter().copied().find(|&c| c != UNKNOWN_CELL))
                .or(previous);
            let c = tri.corners[m];
            let cell = match start {
                Some(s) => self.walk_nearest(c, s, query),
                None => self.seeds.nearest(c, query),
            };
            // Every worker that computes a vertex's cell finds the same seed: the cache only
            // saves work and cannot change a result.
            self.corner_cell[tri.vertices[m] as usize].store(cell, Ordering::Relaxed);
            cells[m] = cell;
        }
        cells
    }

    /// The internal seed nearest to `a` in the kernel's model (smallest `ĝ`, ties by input
    /// index), walking from `start`: at each seed, every seed that could be nearer lies
    /// within twice its distance, which its nearest-first list certifies.
    fn walk_nearest(&self, a: &Point<D>, start: u32, query: &mut QueryScratch) -> u32 {
        let seeds = &self.seeds;
        let mut i = start;
        let mut gi = squared_distance(a, &seeds.points[i as usize]);
        for _ in 0..MAX_WALK_STEPS {
            let pi = &seeds.points[i as usize];
            let limit = 4.0 * gi * (1.0 + 1e-9);
            let mut best = i;
            let mut gb = gi;
            let mut covered = seeds.lists_complete();
            for &j in seeds.list(i) {
                let pj = &seeds.points[j as usize];
                if squared_distance(pi, pj) > limit {
                    covered = true;
                    break;
                }
                let gj = squared_distance(a, pj);
                if gj < gb
                    || (gj == gb && seeds.original[j as usize] < seeds.original[best as usize])
                {
                    best = j;
                    gb = gj;
                }
            }
            if best == i {
                if covered {
                    return i;
                }
                break;
            }
            i = best;
            gi = gb;
        }
        seeds.nearest(a, query)
    }
}

/// What hands out a diagram's pieces block by block: the kernel computing them
/// ([`RestrictedVoronoi`]) or a stored diagram replaying them ([`crate::Diagram`]). Both give
/// the same pieces (the same bits) in the same blocks and order for the same seeds on the same
/// surface, so an integrator folded over either gives the same result.
pub trait PieceBlocks<const D: usize>: Sync {
    /// The most triangles one block visits (a size hint for the accumulators).
    fn block_triangles(&self) -> usize;

    /// Folds the pieces of each block into an accumulator of its own (see
    /// [`RestrictedVoronoi::fold_blocks`]); the accumulators come in block order.
    fn fold_blocks<A, F, V>(&self, init: F, fold: V) -> Vec<A>
    where
        A: Send,
        F: Fn() -> A + Sync + Send,
        V: Fn(&mut A, &Piece<'_, D>) + Sync + Send;
}

impl<const D: usize> PieceBlocks<D> for RestrictedVoronoi<'_, D> {
    fn block_triangles(&self) -> usize {
        RestrictedVoronoi::block_triangles(self)
    }

    fn fold_blocks<A, F, V>(&self, init: F, fold: V) -> Vec<A>
    where
        A: Send,
        F: Fn() -> A + Sync + Send,
        V: Fn(&mut A, &Piece<'_, D>) + Sync + Send,
    {
        RestrictedVoronoi::fold_blocks(self, init, fold)
    }
}

/// The seeds of a diagram: its own, or shared with other diagrams.
enum SeedsRef<'s, const D: usize> {
    Owned(Box<VoronoiSeeds<D>>),
    Borrowed(&'s VoronoiSeeds<D>),
}

impl<const D: usize> SeedsRef<'_, D> {
    #[inline]
    fn prepared(&self) -> &VoronoiSeeds<D> {
        match self {
            SeedsRef::Owned(seeds) => seeds,
            SeedsRef::Borrowed(seeds) => seeds,
        }
    }
}

impl<const D: usize> std::ops::Deref for SeedsRef<'_, D> {
    type Target = SeedIndex<D>;

    #[inline]
    fn deref(&self) -> &SeedIndex<D> {
        &self.prepared().index
    }
}

/// Seed → slot map of one block (open addressing), slots in first-touch order.
struct SparseAccumulator {
    table: Vec<u32>,
    keys: Vec<u32>,
    mask: usize,
}

impl SparseAccumulator {
    fn new() -> Self {
        Self {
            table: vec![u32::MAX; 1024],
            keys: Vec::new(),
            mask: 1023,
        }
    }

    #[inline]
    fn slot(&mut self, seed: u32) -> usize {
        if 2 * (self.keys.len() + 1) > self.table.len() {
            self.grow();
        }
        let mut h = (seed.wrapping_mul(0x9E37_79B1) as usize) & self.mask;
        loop {
            let s = self.table[h];
            if s == u32::MAX {
                self.table[h] = self.keys.len() as u32;
                self.keys.push(seed);
                return self.keys.len() - 1;
            }
            if self.keys[s as usize] == seed {
                return s as usize;
            }
            h = (h + 1) & self.mask;
        }
    }

    fn grow(&mut self) {
        let size = self.table.len() * 2;
        self.table = vec![u32::MAX; size];
        self.mask = size - 1;
        for (slot, &seed) in self.keys.iter().enumerate() {
            let mut h = (seed.wrapping_mul(0x9E37_79B1) as usize) & self.mask;
            while self.table[h] != u32::MAX {
                h = (h + 1) & self.mask;
            }
            self.table[h] = slot as u32;
        }
    }
}
