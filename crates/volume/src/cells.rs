//! What one surface contributes to every cell: the cone volume of its pieces, the arcs it
//! traces on each Voronoi wall (their area vector and end points), and for `S_new` the
//! Jacobian row of the cell (how the cell's volume changes when a vertex moves).
//!
//! Everything is gathered in one traversal of the restricted Voronoi diagram of the seeds on
//! the surface, into flat per-block lists (`RestrictedVoronoi::fold_blocks`: no allocation
//! per cell), then grouped by seed in block order (so the result does not depend on the
//! number of threads) and finished per cell in parallel.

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

/// What one surface contributes to one cell.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct CellSide {
    /// `Σ (1/6) (a − o) · ((b − o) × (c − o))` over the fan triangles of the cell's pieces.
    pub cone: f64,
    /// The walls with every neighbour `j > i` whose bisector the cell's pieces touch, sorted
    /// by neighbour.
    pub pairs: Vec<PairSide>,
    /// The arc ends of every pair, each pair's starts then its ends (one list per cell, not
    /// two per pair: most pairs hold one start and one end).
    pub arc_ends: Vec<ArcEnd>,
    /// Every seed whose bisector the cell's pieces touch (smaller indices too), sorted.
    pub neighbours: Vec<u32>,
    /// Jacobian row (only for `S_new`, when asked): `(vertex k, ∂V_i/∂d_k)` sorted by vertex,
    /// where `d_k` moves vertex `k` along its direction `n_k`.
    pub jacobian: Vec<(u32, f64)>,
    /// `σ_i = Σ_T σ_T |T ∩ Ω_i| / |T|` for per-triangle sources `σ_T` (0 without them).
    pub source: f64,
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
    /// Every bisector edge of the block's pieces, with the seed of its piece.
    segments: Vec<(u32, Segment)>,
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
            segments: Vec::with_capacity(SEGMENTS_PER_PIECE * pieces),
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
/// buffer a block gets changes no result.
#[derive(Default)]
pub(crate) struct GatherScratch {
    blocks: Vec<BlockSums>,
    segments: Vec<(u32, Segment)>,
    terms: Vec<(u32, u32, f64)>,
}

/// The per-cell contributions of one surface, for every seed (`sources`: one per triangle of
/// the surface, or none). Per-cell sums add each block's partial sum in block order; lists
/// keep the traversal order (both independent of the number of threads).
pub(crate) fn gather(
    rvd: &impl PieceBlocks<3>,
    seeds: &[DVec3],
    integrator: &CellIntegrator<'_>,
    scratch: &mut GatherScratch,
) -> Vec<CellSide> {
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
    let terms = &mut scratch.terms;
    let segment_offsets = by_seed(
        n,
        blocks.iter().map(|b| b.segments.as_slice()),
        |e| e.0,
        segments,
    );
    let term_offsets = by_seed(
        n,
        blocks.iter().map(|b| b.jacobian.as_slice()),
        |e| e.0,
        terms,
    );
    scratch.blocks = blocks;
    let segment_runs = split_runs(segments, &segment_offsets);
    let term_runs = split_runs(terms, &term_offsets);
    segment_runs
        .into_par_iter()
        .zip(term_runs)
        .enumerate()
        .map_init(PairScratch::default, |pair_scratch, (i, runs)| {
            finish_cell(
                i,
                (six_cone[i], source[i]),
                runs,
                seeds,
                jacobian.is_some(),
                pair_scratch,
            )
        })
        .collect()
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

/// One seed's runs of bisector segments and of Jacobian terms, grouped by [`by_seed`].
type CellRuns<'a> = (&'a mut [(u32, Segment)], &'a mut [(u32, u32, f64)]);

/// Seed `seed`'s side from its sums (six times its cone volume, its share of the sources)
/// and its runs of bisector segments and Jacobian terms; `scratch` only lends buffers.
fn finish_cell(
    seed: usize,
    (six_cone, source): (f64, f64),
    (segments, terms): CellRuns<'_>,
    seeds: &[DVec3],
    jacobian: bool,
    scratch: &mut PairScratch,
) -> CellSide {
    // Grouped by neighbour, stable: within a pair, traversal order.
    segments.sort_by_key(|s| s.1.neighbour);
    let mut neighbours: Vec<u32> = segments.iter().map(|s| s.1.neighbour).collect();
    neighbours.dedup();
    // Each pair is kept by its smaller seed.
    let mut pairs = Vec::with_capacity(neighbours.len());
    let mut g = segments.partition_point(|s| s.1.neighbour as usize <= seed);
    let mut arc_ends = Vec::with_capacity(2 * (segments.len() - g));
    while g < segments.len() {
        let j = segments[g].1.neighbour;
        let mut h = g + 1;
        while h < segments.len() && segments[h].1.neighbour == j {
            h += 1;
        }
        let m = 0.5 * (seeds[seed] + seeds[j as usize]);
        pairs.push(pair_side(j, m, &segments[g..h], &mut arc_ends, scratch));
        g = h;
    }
    let mut row: Vec<(u32, f64)> = Vec::with_capacity(if jacobian { terms.len() } else { 0 });
    if jacobian {
        // Stable: repeats of a vertex add up in traversal order.
        terms.sort_by_key(|e| e.1);
        for &(_, vertex, value) in terms.iter() {
            match row.last_mut() {
                Some(last) if last.0 == vertex => last.1 += value,
                _ => row.push((vertex, value)),
            }
        }
    }
    CellSide {
        cone: six_cone / 6.0,
        pairs,
        arc_ends,
        neighbours,
        jacobian: row,
        source,
    }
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
/// then ends). A mesh-edge point where one segment ends and another starts is inside an arc;
/// a mesh-edge point left unpaired is on the surface boundary and ends an arc there.
fn pair_side(
    neighbour: u32,
    m: DVec3,
    segments: &[(u32, Segment)],
    arc_ends: &mut Vec<ArcEnd>,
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
    let first = arc_ends.len() as u32;
    arc_ends.extend_from_slice(starts);
    let middle = arc_ends.len() as u32;
    arc_ends.extend_from_slice(ends);
    PairSide {
        neighbour,
        twice_area,
        starts: first..middle,
        ends: middle..arc_ends.len() as u32,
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
