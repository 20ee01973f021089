//! What one surface contributes to every cell: the cone volume of its pieces, the arcs it
//! traces on each Voronoi wall (their area vector and end points), and for `S_new` the
//! Jacobian row of the cell (how the cell's volume changes when a vertex moves).
//!
//! Everything is gathered in one traversal of the restricted Voronoi diagram of the seeds on
//! the surface, into flat per-block lists (`RestrictedVoronoi::fold_blocks`: no allocation
//! per cell), then grouped by seed in block order (so the result does not depend on the
//! number of threads) and finished per cell in parallel, into lists shared by runs of
//! consecutive cells ([`CellSides`]: again no allocation per cell).

use std::ops::Range;
use std::sync::Mutex;

use glam::DVec3;
use meniscus_rvd::{EdgeSupport, Piece, PieceBlocks, VertexLabel};
use rayon::prelude::*;

/// One end of an arc of a seed pair `(i, j)` on one surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct ArcEnd {
    /// The third seed `k` of the triple point where the arc ends (the cells of `i`, `j` and
    /// `k` meet there, so the point lies on the Voronoi edge of `i, j, k`); `None` when the
    /// arc ends on a boundary edge of the surface.
    pub third: Option<u32>,
    /// The point.
    pub point: DVec3,
}

/// What one surface contributes to the wall of one seed pair `(i, j)`, `i < j`, with the
/// arcs oriented as the boundary of cell `i`'s pieces runs (counter-clockwise seen from
/// outside the surface).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct PairSide {
    /// The other seed `j`.
    pub neighbour: u32,
    /// `Σ (u − m) × (w − m)` over the pair's segments `u → w`, with `m` the midpoint of the
    /// two seeds: twice the area vector of the arcs as an open chain about `m`.
    pub twice_area: DVec3,
    /// Points where an arc starts (in segment order): a range of the cell's
    /// [`CellSide::arc_ends`].
    pub starts: Range<u32>,
    /// Points where an arc ends (in segment order), a range of the same list.
    pub ends: Range<u32>,
}

/// What one surface contributes to one cell (a view into [`CellSides`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct CellSide<'a> {
    /// `Σ (1/6) (a − o) · ((b − o) × (c − o))` over the fan triangles of the cell's pieces.
    pub cone: f64,
    /// The walls with every neighbour `j > i` whose bisector the cell's pieces touch, sorted
    /// by neighbour.
    pub pairs: &'a [PairSide],
    /// The arc ends of every pair, each pair's starts then its ends (one list per cell, not
    /// two per pair: most pairs hold one start and one end).
    pub arc_ends: &'a [ArcEnd],
    /// Every seed whose bisector the cell's pieces touch (smaller indices too), sorted.
    pub neighbours: &'a [u32],
    /// Jacobian row (only for `S_new`, when asked): `(vertex k, ∂V_i/∂d_k)` sorted by vertex,
    /// where `d_k` moves vertex `k` along its direction `n_k`.
    pub jacobian: &'a [(u32, f64)],
    /// `σ_i = Σ_T σ_T |T ∩ Ω_i| / |T|` for per-triangle sources `σ_T` (0 without them).
    pub source: f64,
}

/// What one surface contributes to every cell, [`CellSide`] by seed. The lists of a run of
/// [`CELLS_PER_RUN`] consecutive cells are stored end to end: a list per cell cost an
/// allocation and a free per cell and list, every evaluation.
#[derive(Debug, Default)]
pub(crate) struct CellSides {
    runs: Vec<CellRun>,
    len: usize,
}

/// Cells per run of [`CellSides`] (each run is finished by one parallel work item).
const CELLS_PER_RUN: usize = 256;

/// The lists of one run of cells, each cell's items consecutive, in cell order.
#[derive(Debug, Default)]
struct CellRun {
    cells: Vec<CellExtent>,
    pairs: Vec<PairSide>,
    arc_ends: Vec<ArcEnd>,
    neighbours: Vec<u32>,
    jacobian: Vec<(u32, f64)>,
}

/// One cell's sums, and where its items end in its run's lists (they start where the
/// previous cell's end).
#[derive(Clone, Copy, Debug)]
struct CellExtent {
    cone: f64,
    source: f64,
    pairs: u32,
    arc_ends: u32,
    neighbours: u32,
    jacobian: u32,
}

impl CellRun {
    /// `run` with its lists emptied (their room kept).
    fn emptied(mut run: CellRun) -> Self {
        run.cells.clear();
        run.pairs.clear();
        run.arc_ends.clear();
        run.neighbours.clear();
        run.jacobian.clear();
        run
    }

    /// The ends of the lists as they are now (where a cell started now would start).
    fn ends(&self) -> [usize; 4] {
        [
            self.pairs.len(),
            self.arc_ends.len(),
            self.neighbours.len(),
            self.jacobian.len(),
        ]
    }
}

impl CellSides {
    /// Cell `i` (`i < len`).
    pub fn cell(&self, i: usize) -> CellSide<'_> {
        let run = &self.runs[i / CELLS_PER_RUN];
        let k = i % CELLS_PER_RUN;
        let e = run.cells[k];
        let start = match k {
            0 => [0; 4],
            _ => {
                let p = run.cells[k - 1];
                [p.pairs, p.arc_ends, p.neighbours, p.jacobian].map(|x| x as usize)
            }
        };
        CellSide {
            cone: e.cone,
            pairs: &run.pairs[start[0]..e.pairs as usize],
            arc_ends: &run.arc_ends[start[1]..e.arc_ends as usize],
            neighbours: &run.neighbours[start[2]..e.neighbours as usize],
            jacobian: &run.jacobian[start[3]..e.jacobian as usize],
            source: e.source,
        }
    }

    /// Every cell, in seed order.
    pub fn iter(&self) -> impl Iterator<Item = CellSide<'_>> + '_ {
        (0..self.len).map(|i| self.cell(i))
    }
}

/// How the Jacobian is formed: per-vertex directions of motion and per-triangle area vectors
/// of `S_new`.
pub(crate) struct JacobianInput<'a> {
    /// The direction vertex `k` moves along.
    pub directions: &'a [DVec3],
    /// Per triangle, `(b − a) × (c − a) / 2`.
    pub area_vectors: &'a [DVec3],
}

/// The end of a bisector segment, before arcs are told apart from boundaries.
#[derive(Clone, Copy)]
enum SegmentEnd {
    /// A triple point; the third seed.
    Triple(u32),
    /// A point on mesh edge `(a, b)` (sorted vertex indices).
    Edge(u32, u32),
}

/// A piece edge on the bisector of the cell's seed and `neighbour`.
#[derive(Clone, Copy)]
struct Segment {
    neighbour: u32,
    from: DVec3,
    to: DVec3,
    start: SegmentEnd,
    end: SegmentEnd,
}

/// What the traversal gathers from one block of triangles, flat and in traversal order.
struct BlockSums {
    /// Per piece: its seed, six times its cone volume, its share of the sources (0 without).
    pieces: Vec<(u32, f64, f64)>,
    /// Every bisector edge of the block's pieces towards a larger seed, with the seed of its
    /// piece (the pair is kept by its smaller seed).
    segments: Vec<(u32, Segment)>,
    /// `(seed, neighbour)` of every bisector edge towards a smaller seed: the cell needs
    /// only the neighbour of these, and the segments' points and ends would be carried to
    /// the grouping by seed for nothing.
    smaller: Vec<(u32, u32)>,
    /// Jacobian terms `(seed, vertex, value)`, with repeats.
    jacobian: Vec<(u32, u32, f64)>,
}

/// Pieces per triangle, bisector edges per piece and Jacobian terms per piece a block's lists
/// are first sized for: a little above the mean, so that few blocks grow a list. A cell of
/// a remeshed surface covers a few triangles: the dual's triangles hold about three pieces
/// each (one per corner) of two bisector edges; three corners per piece.
const PIECES_PER_TRIANGLE: usize = 4;
const SEGMENTS_PER_PIECE: usize = 2;
const TERMS_PER_PIECE: usize = 3;

impl BlockSums {
    /// A reused block's lists emptied, or else new ones sized by [`Self::with_capacity`].
    fn reused_or_new(reused: Option<Self>, triangles: usize, jacobian: bool) -> Self {
        match reused {
            Some(mut sums) => {
                sums.pieces.clear();
                sums.segments.clear();
                sums.smaller.clear();
                sums.jacobian.clear();
                sums
            }
            None => Self::with_capacity(triangles, jacobian),
        }
    }

    /// Empty lists with room for the pieces of `triangles` triangles (Jacobian terms only
    /// when they are gathered).
    fn with_capacity(triangles: usize, jacobian: bool) -> Self {
        let pieces = PIECES_PER_TRIANGLE * triangles;
        Self {
            pieces: Vec::with_capacity(pieces),
            segments: Vec::with_capacity(SEGMENTS_PER_PIECE * pieces / 2),
            smaller: Vec::with_capacity(SEGMENTS_PER_PIECE * pieces / 2),
            jacobian: Vec::with_capacity(if jacobian {
                TERMS_PER_PIECE * pieces
            } else {
                0
            }),
        }
    }
}

/// What one surface's pieces contribute, gathered per block: cone volumes about `origin`,
/// the Jacobian when asked, the sources when given.
pub(crate) struct CellIntegrator<'a> {
    pub origin: DVec3,
    pub jacobian: Option<&'a JacobianInput<'a>>,
    /// Per-triangle sources, spread over the pieces by area.
    pub sources: Option<&'a [f64]>,
}

impl CellIntegrator<'_> {
    fn add_piece(&self, piece: &Piece<'_, 3>, sums: &mut BlockSums) {
        let n = piece.len();
        let tri = piece.corner_vertices();
        let seed = piece.seed() as u32;
        let point = |k: usize| DVec3::from_array(piece.point(k));
        // Fan from vertex 0, about the origin.
        let first = point(0) - self.origin;
        let mut previous = point(1) - self.origin;
        let mut six_cone = 0.0;
        for k in 2..n {
            let q = point(k) - self.origin;
            six_cone += first.dot(previous.cross(q));
            previous = q;
        }
        let mut source = 0.0;
        if let Some(sources) = self.sources {
            let whole = piece.triangle_area();
            if whole > 0.0 {
                source = sources[piece.triangle()] * (piece.area() / whole);
            }
        }
        sums.pieces.push((seed, six_cone, source));
        if let Some(input) = self.jacobian {
            push_jacobian(piece, tri, input, seed, &mut sums.jacobian);
        }
        if piece.is_whole_triangle() {
            return;
        }
        for k in 0..n {
            let EdgeSupport::Bisector(j) = piece.edge_support(k) else {
                continue;
            };
            if j < seed {
                sums.smaller.push((seed, j));
                continue;
            }
            let next = (k + 1) % n;
            sums.segments.push((
                seed,
                Segment {
                    neighbour: j,
                    from: point(k),
                    to: point(next),
                    start: segment_end(piece.label(k), tri, true),
                    end: segment_end(piece.label(next), tri, false),
                },
            ));
        }
    }
}

/// The large lists [`gather`] fills and empties again, kept from one gathering to the next
/// (an optimisation's every evaluation): allocated afresh each time, lists of megabytes went
/// back to the system when freed and cost a page fault per 4 KiB when written again. Which
/// buffer a block or a run of cells gets changes no result.
#[derive(Default)]
pub(crate) struct GatherScratch {
    blocks: Vec<BlockSums>,
    segments: Vec<(u32, Segment)>,
    smaller: Vec<(u32, u32)>,
    terms: Vec<(u32, u32, f64)>,
    /// Runs of cells handed back ([`Self::recycle`]) once their evaluation was done.
    runs: Vec<CellRun>,
}

impl GatherScratch {
    /// Keeps the lists of `cells`, done with, for the next gathering.
    pub(crate) fn recycle(&mut self, cells: CellSides) {
        self.runs.extend(cells.runs);
    }
}

/// The per-cell contributions of one surface, for every seed (`sources`: one per triangle of
/// the surface, or none). Per-cell sums add each block's partial sum in block order; lists
/// keep the traversal order (both independent of the number of threads).
pub(crate) fn gather(
    rvd: &impl PieceBlocks<3>,
    seeds: &[DVec3],
    integrator: &CellIntegrator<'_>,
    scratch: &mut GatherScratch,
) -> CellSides {
    let jacobian = integrator.jacobian;
    // Sized for the block from the start: growing these lists by doubling copied each of
    // them about once more.
    let per_block = rvd.block_triangles();
    let spare = Mutex::new(std::mem::take(&mut scratch.blocks));
    let blocks = rvd.fold_blocks(
        || {
            let reused = spare
                .lock()
                .unwrap_or_else(|poisoned| poisoned.into_inner())
                .pop();
            BlockSums::reused_or_new(reused, per_block, jacobian.is_some())
        },
        |sums, piece| integrator.add_piece(piece, sums),
    );
    let n = seeds.len();
    // Cone volumes and sources: a partial sum per block and seed, added in block order.
    let mut six_cone = vec![0.0; n];
    let mut source = vec![0.0; n];
    let mut partial = vec![(0.0, 0.0); n];
    let mut touched = vec![false; n];
    let mut seen = vec![false; n];
    let mut order: Vec<u32> = Vec::new();
    for block in &blocks {
        order.clear();
        for &(seed, cone, share) in &block.pieces {
            let s = seed as usize;
            if !touched[s] {
                touched[s] = true;
                partial[s] = (0.0, 0.0);
                order.push(seed);
            }
            partial[s].0 += cone;
            partial[s].1 += share;
        }
        for &seed in &order {
            let s = seed as usize;
            touched[s] = false;
            if seen[s] {
                six_cone[s] += partial[s].0;
                source[s] += partial[s].1;
            } else {
                seen[s] = true;
                (six_cone[s], source[s]) = partial[s];
            }
        }
    }
    let segments = &mut scratch.segments;
    let smaller = &mut scratch.smaller;
    let terms = &mut scratch.terms;
    let segment_offsets = by_seed(
        n,
        blocks.iter().map(|b| b.segments.as_slice()),
        |e| e.0,
        segments,
    );
    let smaller_offsets = by_seed(
        n,
        blocks.iter().map(|b| b.smaller.as_slice()),
        |e| e.0,
        smaller,
    );
    let term_offsets = by_seed(
        n,
        blocks.iter().map(|b| b.jacobian.as_slice()),
        |e| e.0,
        terms,
    );
    scratch.blocks = blocks;
    let mut segment_runs = split_runs(segments, &segment_offsets);
    let mut smaller_runs = split_runs(smaller, &smaller_offsets);
    let mut term_runs = split_runs(terms, &term_offsets);
    let spare_runs = Mutex::new(std::mem::take(&mut scratch.runs));
    let runs = segment_runs
        .par_chunks_mut(CELLS_PER_RUN)
        .zip(smaller_runs.par_chunks_mut(CELLS_PER_RUN))
        .zip(term_runs.par_chunks_mut(CELLS_PER_RUN))
        .enumerate()
        .map_init(
            PairScratch::default,
            |pair_scratch, (r, ((segments, smaller), terms))| {
                let reused = spare_runs
                    .lock()
                    .unwrap_or_else(|poisoned| poisoned.into_inner())
                    .pop();
                let mut run = CellRun::emptied(reused.unwrap_or_default());
                let cells = segments
                    .iter_mut()
                    .zip(smaller.iter_mut())
                    .zip(terms.iter_mut());
                for (k, ((segments, smaller), terms)) in cells.enumerate() {
                    let i = r * CELLS_PER_RUN + k;
                    finish_cell(
                        i,
                        (six_cone[i], source[i]),
                        (&mut **segments, &mut **smaller, &mut **terms),
                        seeds,
                        jacobian.is_some(),
                        pair_scratch,
                        &mut run,
                    );
                }
                run
            },
        )
        .collect();
    CellSides { runs, len: n }
}

/// The items of every part, grouped by seed into `out` (a stable counting sort: within a
/// seed, in the order of the parts and of each part; `out`'s old items are dropped, its
/// capacity kept); returns the offset of each seed's run (`n + 1`).
///
/// The scatter, whose writes land anywhere, is the costly part: with several threads each
/// takes a range of seeds holding about as many items as the others, scans every part and
/// writes the items of its range, each where the one-thread scatter puts it.
fn by_seed<'a, T: Copy + Send + Sync + 'a>(
    n: usize,
    parts: impl Iterator<Item = &'a [T]> + Clone,
    seed_of: impl Fn(&T) -> u32 + Sync,
    out: &mut Vec<T>,
) -> Vec<usize> {
    out.clear();
    let parts: Vec<&[T]> = parts.collect();
    let mut offsets = vec![0usize; n + 1];
    let mut total = 0;
    for part in &parts {
        total += part.len();
        for item in *part {
            offsets[seed_of(item) as usize + 1] += 1;
        }
    }
    for s in 0..n {
        offsets[s + 1] += offsets[s];
    }
    // Every slot is written once below; any item fills them first (no `Option` per slot,
    // no second pass to unwrap it).
    let Some(&filler) = parts.iter().find_map(|part| part.first()) else {
        return offsets;
    };
    out.resize(total, filler);
    let ranges = rayon::current_num_threads()
        .min(total / MIN_ITEMS_PER_RANGE)
        .max(1);
    let mut bounds = vec![0usize];
    for k in 1..ranges {
        let target = k * total / ranges;
        let b = offsets[..n].partition_point(|&o| o < target);
        bounds.push(b.max(*bounds.last().expect("starts with 0")));
    }
    bounds.push(n);
    let mut slices = Vec::with_capacity(ranges);
    let mut rest = &mut out[..];
    for w in bounds.windows(2) {
        let (slice, tail) = std::mem::take(&mut rest).split_at_mut(offsets[w[1]] - offsets[w[0]]);
        slices.push((w[0], w[1], slice));
        rest = tail;
    }
    slices.into_par_iter().for_each(|(lo, hi, slice)| {
        let base = offsets[lo];
        let mut next: Vec<usize> = offsets[lo..hi].iter().map(|o| o - base).collect();
        for part in &parts {
            for item in *part {
                let s = seed_of(item) as usize;
                if (lo..hi).contains(&s) {
                    slice[next[s - lo]] = *item;
                    next[s - lo] += 1;
                }
            }
        }
    });
    offsets
}

/// Items per seed range at least in [`by_seed`]'s parallel scatter.
const MIN_ITEMS_PER_RANGE: usize = 16_384;

/// `items` cut into one mutable run per seed at `offsets`.
fn split_runs<'a, T>(mut items: &'a mut [T], offsets: &[usize]) -> Vec<&'a mut [T]> {
    let mut runs = Vec::with_capacity(offsets.len().saturating_sub(1));
    for w in offsets.windows(2) {
        let (run, rest) = std::mem::take(&mut items).split_at_mut(w[1] - w[0]);
        runs.push(run);
        items = rest;
    }
    runs
}

/// One seed's runs of bisector segments towards larger seeds, of its smaller neighbours and of
/// Jacobian terms, grouped by [`by_seed`].
type CellRuns<'a> = (
    &'a mut [(u32, Segment)],
    &'a mut [(u32, u32)],
    &'a mut [(u32, u32, f64)],
);

/// Seed `seed`'s side from its sums (six times its cone volume, its share of the sources)
/// and its runs (bisector segments towards larger seeds, smaller neighbours, Jacobian terms),
/// appended to `run` as its next cell; `scratch` only lends buffers.
fn finish_cell(
    seed: usize,
    (six_cone, source): (f64, f64),
    (segments, smaller, terms): CellRuns<'_>,
    seeds: &[DVec3],
    jacobian: bool,
    scratch: &mut PairScratch,
    run: &mut CellRun,
) {
    let start = run.ends();
    // Grouped by neighbour, stable: within a pair, traversal order. The smaller neighbours
    // come first in the sorted list, then the larger ones.
    smaller.sort_unstable_by_key(|e| e.1);
    segments.sort_by_key(|s| s.1.neighbour);
    let neighbours = smaller.iter().map(|e| e.1);
    for j in neighbours.chain(segments.iter().map(|s| s.1.neighbour)) {
        if run.neighbours.len() == start[2] || run.neighbours.last() != Some(&j) {
            run.neighbours.push(j);
        }
    }
    // Each pair is kept by its smaller seed: these are this cell's.
    let mut g = 0;
    while g < segments.len() {
        let j = segments[g].1.neighbour;
        let mut h = g + 1;
        while h < segments.len() && segments[h].1.neighbour == j {
            h += 1;
        }
        let m = 0.5 * (seeds[seed] + seeds[j as usize]);
        let pair = pair_side(j, m, &segments[g..h], &mut run.arc_ends, start[1], scratch);
        run.pairs.push(pair);
        g = h;
    }
    if jacobian {
        // Stable: repeats of a vertex add up in traversal order.
        terms.sort_by_key(|e| e.1);
        for &(_, vertex, value) in terms.iter() {
            let row_started = run.jacobian.len() > start[3];
            match run.jacobian.last_mut() {
                Some(last) if row_started && last.0 == vertex => last.1 += value,
                _ => run.jacobian.push((vertex, value)),
            }
        }
    }
    let [pairs, arc_ends, neighbours, jacobian] = run.ends().map(|e| e as u32);
    run.cells.push(CellExtent {
        cone: six_cone / 6.0,
        source,
        pairs,
        arc_ends,
        neighbours,
        jacobian,
    });
}

/// The end of a bisector segment from its vertex label. `at_start` tells whether the vertex
/// starts the segment (a triple point's third seed is then the arriving bisector) or ends it
/// (the leaving one).
fn segment_end(label: VertexLabel, tri: [u32; 3], at_start: bool) -> SegmentEnd {
    match label {
        VertexLabel::TriplePoint {
            neighbours: [n0, n1],
        } => SegmentEnd::Triple(if at_start { n0 } else { n1 }),
        VertexLabel::EdgeBisector { edge, .. } => {
            let a = tri[edge as usize];
            let b = tri[(edge as usize + 1) % 3];
            SegmentEnd::Edge(a.min(b), a.max(b))
        }
        // A bisector segment never ends at a triangle corner (both lines of a corner are
        // triangle edges); keep a key that cannot match anything, so it becomes a boundary end.
        VertexLabel::Corner { vertex, .. } => SegmentEnd::Edge(vertex, u32::MAX),
    }
}

/// Lists [`pair_side`] fills and empties again, kept from pair to pair and from cell to cell
/// of one worker.
#[derive(Default)]
struct PairScratch {
    starts: Vec<ArcEnd>,
    ends: Vec<ArcEnd>,
    /// (edge key, is an end, segment order, point)
    edge_points: Vec<((u32, u32), bool, usize, DVec3)>,
}

/// Area vector and arc ends of one pair's segments, the ends appended to `arc_ends` (starts,
/// then ends; the pair's ranges count from `cell_start`, where the cell's arc ends begin).
/// A mesh-edge point where one segment ends and another starts is inside an arc; a
/// mesh-edge point left unpaired is on the surface boundary and ends an arc there.
fn pair_side(
    neighbour: u32,
    m: DVec3,
    segments: &[(u32, Segment)],
    arc_ends: &mut Vec<ArcEnd>,
    cell_start: usize,
    scratch: &mut PairScratch,
) -> PairSide {
    let mut twice_area = DVec3::ZERO;
    let PairScratch {
        starts,
        ends,
        edge_points,
    } = scratch;
    starts.clear();
    ends.clear();
    edge_points.clear();
    for (k, (_, s)) in segments.iter().enumerate() {
        twice_area += (s.from - m).cross(s.to - m);
        match s.start {
            SegmentEnd::Triple(third) => starts.push(ArcEnd {
                third: Some(third),
                point: s.from,
            }),
            SegmentEnd::Edge(a, b) => edge_points.push(((a, b), false, k, s.from)),
        }
        match s.end {
            SegmentEnd::Triple(third) => ends.push(ArcEnd {
                third: Some(third),
                point: s.to,
            }),
            SegmentEnd::Edge(a, b) => edge_points.push(((a, b), true, k, s.to)),
        }
    }
    if !edge_points.is_empty() {
        edge_points.sort_by_key(|e| (e.0, e.1, e.2));
        let mut g = 0;
        while g < edge_points.len() {
            let key = edge_points[g].0;
            let mut h = g + 1;
            while h < edge_points.len() && edge_points[h].0 == key {
                h += 1;
            }
            // Within a key, starts sort before ends: pair them off, the surplus is boundary.
            let group = &edge_points[g..h];
            let n_starts = group.iter().filter(|e| !e.1).count();
            let n_ends = group.len() - n_starts;
            let paired = n_starts.min(n_ends);
            for e in &group[paired..n_starts] {
                starts.push(ArcEnd {
                    third: None,
                    point: e.3,
                });
            }
            for e in &group[n_starts + paired..] {
                ends.push(ArcEnd {
                    third: None,
                    point: e.3,
                });
            }
            g = h;
        }
    }
    let at = |list: &Vec<ArcEnd>| (list.len() - cell_start) as u32;
    let first = at(arc_ends);
    arc_ends.extend_from_slice(starts);
    let middle = at(arc_ends);
    arc_ends.extend_from_slice(ends);
    PairSide {
        neighbour,
        twice_area,
        starts: first..middle,
        ends: middle..at(arc_ends),
    }
}

/// Adds the piece's terms of the Jacobian row: moving vertex `k` by `d_k n_k` moves the
/// surface by `d_k φ_k n_k` (`φ_k` its hat function), which changes the volume inside the
/// cell by `d_k n_k · ∫_piece φ_k N dA` (`N` the unit normal).
fn push_jacobian(
    piece: &Piece<'_, 3>,
    tri: [u32; 3],
    input: &JacobianInput<'_>,
    seed: u32,
    row: &mut Vec<(u32, u32, f64)>,
) {
    let n = piece.len();
    let l0 = piece.barycentric(0);
    // ∫_piece φ_c dA / A_triangle for the three corners c.
    let mut hat = [0.0; 3];
    for k in 1..n.saturating_sub(1) {
        let l1 = piece.barycentric(k);
        let l2 = piece.barycentric(k + 1);
        let fraction = chart_cross(l0, l1, l2);
        for c in 0..3 {
            hat[c] += fraction * (l0[c] + l1[c] + l2[c]) / 3.0;
        }
    }
    let area_vector = input.area_vectors[piece.triangle()];
    for c in 0..3 {
        let v = tri[c];
        let value = hat[c] * input.directions[v as usize].dot(area_vector);
        row.push((seed, v, value));
    }
}

/// Twice the signed area of the barycentric triangle `(a, b, c)` as a fraction of the
/// triangle's (in the chart `(λ1, λ2)`).
fn chart_cross(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> f64 {
    (b[1] - a[1]) * (c[2] - a[2]) - (b[2] - a[2]) * (c[1] - a[1])
}

#[cfg(test)]
mod tests {
    use super::*;
    use meniscus_mesh::rng::SplitMix64;

    /// The grouping is a stable sort by seed (parts in order, items in order within a part),
    /// on any number of threads, with runs of every size, empty parts and unused seeds.
    #[test]
    fn by_seed_is_a_stable_sort_on_any_thread_count() {
        let n = 5_000;
        let mut rng = SplitMix64::new(17);
        let parts: Vec<Vec<(u32, u32)>> = (0..40)
            .map(|p| {
                let len = if p % 7 == 3 {
                    0
                } else {
                    (rng.next_u64() % 3_000) as usize
                };
                (0..len)
                    .map(|k| {
                        // Skewed: a few seeds hold many items, most seeds a few or none.
                        let r = rng.next_u64() % 100;
                        let seed = if r < 20 {
                            r as u32
                        } else {
                            (rng.next_u64() % n) as u32
                        };
                        (seed, (p * 10_000 + k) as u32)
                    })
                    .collect()
            })
            .collect();
        let mut expected: Vec<(u32, u32)> = parts.iter().flatten().copied().collect();
        expected.sort_by_key(|e| e.0);
        for threads in [1, 2, 3] {
            let (out, offsets) = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("pool")
                .install(|| {
                    // A reused list's old items must go.
                    let mut out = vec![(7, 7); 9];
                    let offsets = by_seed(
                        n as usize,
                        parts.iter().map(Vec::as_slice),
                        |e| e.0,
                        &mut out,
                    );
                    (out, offsets)
                });
            assert_eq!(out, expected, "{threads} threads");
            for s in 0..n as usize {
                assert!(
                    out[offsets[s]..offsets[s + 1]]
                        .iter()
                        .all(|e| e.0 == s as u32)
                );
            }
            assert_eq!(offsets[n as usize], expected.len());
        }
    }
}
