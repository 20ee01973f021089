//! The diagram's combinatorics, for conformation checks and the dual surface: connected
//! components of each restricted cell (with area, centroid, Euler characteristic and number
//! of boundary loops), restricted Voronoi edges (seed pairs and how many arcs they share),
//! and the points where three cells meet as oriented dual triangles.
//!
//! Everything is decided on symbolic labels (no float comparison): two pieces of a cell are
//! connected when they share a stretch of a triangle edge (same mesh edge, by vertex indices)
//! or a corner vertex; two Voronoi segments continue each other when they share an
//! edge–bisector point of the same mesh edge. A cell component is a topological disc exactly
//! when its Euler characteristic is 1 and it has one boundary loop; two cells meeting in a
//! single arc have one arc, not closed.
//!
//! Every fact is local to one seed: a cell's components, and the arcs of a pair `(i, j)`,
//! `i < j`, read only `i`'s pieces (each bisector segment is seen from both sides; the
//! smaller seed's side is used), and each dual triangle is reported by its smallest seed.
//! So seeds are processed independently, in parallel, with small per-seed sorts, and the
//! results are concatenated in seed order (the same for any number of threads). What a seed
//! reads of its pieces is first copied, in one pass over the pieces in storage order, into
//! contiguous records in seed order.

use std::sync::atomic::AtomicU64;
use std::sync::atomic::Ordering::Relaxed;

use rayon::prelude::*;

use crate::Point;
use crate::clip::is_edge;
use crate::piece::{VertexLabel, edge_of_code};
use crate::stored::{Diagram, StoredPiece, label_of};

/// One connected component of a restricted cell.
#[derive(Clone, Debug, PartialEq)]
pub struct CellComponent<const D: usize> {
    /// The seed (input index).
    pub seed: u32,
    /// Area in `R^D`.
    pub area: f64,
    /// Centroid in `R^D` (the seed itself for a zero-area component).
    pub centroid: Point<D>,
    /// Number of pieces (triangle–cell polygons) it is made of.
    pub pieces: u32,
    /// `V − E + F` of the component's polygons glued along shared triangle edges.
    pub euler_characteristic: i64,
    /// Number of closed curves bounding it (cell boundaries and surface boundaries).
    pub boundary_loops: u32,
}

/// The restricted Voronoi edge of a seed pair.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct VoronoiEdge {
    /// The two seeds, smaller index first.
    pub seeds: [u32; 2],
    /// Number of connected arcs the two cells share.
    pub arcs: u32,
    /// How many of these arcs are closed loops (no end point).
    pub closed_arcs: u32,
}

/// A point where three restricted cells meet: a triangle of the dual (restricted Delaunay)
/// surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DualTriangle<const D: usize> {
    /// The three seeds, counter-clockwise with the surface orientation, smallest first.
    pub seeds: [u32; 3],
    /// The surface triangle containing the point.
    pub triangle: u32,
    /// The point in `R^D`.
    pub point: Point<D>,
}

/// See the module documentation.
#[derive(Clone, Debug, PartialEq)]
pub struct Combinatorics<const D: usize> {
    /// All cell components, grouped by seed (seed order), each seed's in order of their
    /// first piece.
    pub components: Vec<CellComponent<D>>,
    component_offsets: Vec<u32>,
    /// Restricted Voronoi edges, sorted by seed pair.
    pub edges: Vec<VoronoiEdge>,
    /// Dual triangles, in surface triangle order.
    pub dual_triangles: Vec<DualTriangle<D>>,
}

impl<const D: usize> Combinatorics<D> {
    /// The components of seed `seed`'s cell (empty for an empty cell).
    pub fn components_of(&self, seed: usize) -> &[CellComponent<D>] {
        let a = self.component_offsets[seed] as usize;
        let b = self.component_offsets[seed + 1] as usize;
        &self.components[a..b]
    }
}

/// Union–find with path halving; the smaller index becomes the root (deterministic).
#[derive(Default)]
struct UnionFind(Vec<u32>);

impl UnionFind {
    /// `n` singletons.
    fn reset(&mut self, n: usize) {
        self.0.clear();
        self.0.extend(0..n as u32);
    }

    #[inline]
    fn find(&mut self, mut x: u32) -> u32 {
        while self.0[x as usize] != x {
            let up = self.0[self.0[x as usize] as usize];
            self.0[x as usize] = up;
            x = up;
        }
        x
    }

    #[inline]
    fn union(&mut self, a: u32, b: u32) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            let (lo, hi) = (ra.min(rb), ra.max(rb));
            self.0[hi as usize] = lo;
        }
    }
}

/// Four 32-bit fields packed so that they sort as one integer: `a · 2⁹⁶ + b · 2⁶⁴ + c · 2³²
/// + d`. A cell's vertices are told apart by kind (corners by mesh vertex, edge points by
/// mesh edge `(va, vb)` (sorted vertex indices) and neighbour `j`, triple points by
/// `(triangle, j, k)`), then by key, with the occurrence's number last.
#[inline]
fn pack(a: u32, b: u32, c: u32, d: u32) -> u128 {
    u128::from(a) << 96 | u128::from(b) << 64 | u128::from(c) << 32 | u128::from(d)
}

#[inline]
fn mesh_edge(tri: [u32; 3], edge: u8) -> (u32, u32) {
    let a = tri[edge as usize];
    let b = tri[(edge as usize + 1) % 3];
    (a.min(b), a.max(b))
}

/// Seeds per parallel work item.
const SEED_CHUNK: usize = 256;

/// Pieces per parallel work item of the gather.
const PIECE_CHUNK: usize = 4096;

/// Words of a piece's gathered record with `n` vertices: its triangle and vertex count, the
/// triangle's corners, each vertex's `lin` and `lout`, then per fan triangle its area and
/// area-weighted centroid terms (f64 bits).
fn record_len<const D: usize>(n: usize) -> usize {
    3 + n + n.saturating_sub(2) * (1 + D)
}

/// What one run of seeds contributes, in seed order.
struct Part<const D: usize> {
    components: Vec<CellComponent<D>>,
    /// Components per seed of the run.
    counts: Vec<u32>,
    edges: Vec<VoronoiEdge>,
}

/// Per-worker buffers, reused from seed to seed. Vertex occurrences are numbered in the
/// order the seed's pieces list them.
#[derive(Default)]
struct Scratch {
    /// Corner occurrences: `vertex · 2³² + occurrence`.
    corners: Vec<u64>,
    /// Edge-point occurrences: `(va, vb, j, occurrence)` packed.
    edge_points: Vec<u128>,
    /// Triple-point occurrences: `(triangle, j, k, occurrence)` packed.
    triples: Vec<u128>,
    /// Local piece of each occurrence.
    occurrence_piece: Vec<u32>,
    /// Distinct vertex of each occurrence.
    vertex_of: Vec<u32>,
    /// Piece of each distinct vertex's first occurrence.
    vertex_piece: Vec<u32>,
    /// Mesh-edge stretches: `(va, vb, local piece, index into stretch_ends)` packed.
    stretches: Vec<u128>,
    /// End occurrences of each stretch.
    stretch_ends: Vec<(u32, u32)>,
    /// Boundary edges of the cell (bisector edges and surface-boundary stretches), by
    /// occurrence.
    boundary: Vec<(u32, u32)>,
    /// Bisector edges per local piece.
    bisector_edges: Vec<i64>,
    /// Voronoi segments towards larger seeds: `(0, j, start, end)` packed, by occurrence.
    segments: Vec<u128>,
    pieces: UnionFind,
    boundary_uf: UnionFind,
    on_boundary: Vec<bool>,
    /// Local piece → component of the seed.
    component: Vec<u32>,
    arc_ends: Vec<u64>,
    arc_uf: UnionFind,
    arc_open: Vec<bool>,
}

impl<const D: usize> Diagram<'_, D> {
    /// Computes the combinatorics (see the module documentation).
    pub fn combinatorics(&self) -> Combinatorics<D> {
        let n = self.seeds().len();
        // A seed's pieces lie anywhere in the arrays, and waiting on them is what cost: each
        // piece is first copied, in storage order, into a record in seed order (each seed's
        // pieces in triangle order), so that the per-seed pass reads contiguous words.
        let mut starts = vec![0usize; n + 1];
        for p in &self.pieces {
            starts[p.seed as usize + 1] += record_len::<D>(p.count as usize);
        }
        for s in 0..n {
            starts[s + 1] += starts[s];
        }
        let mut fill = starts[..n].to_vec();
        let slots: Vec<usize> = self
            .pieces
            .iter()
            .map(|p| {
                let slot = fill[p.seed as usize];
                fill[p.seed as usize] += record_len::<D>(p.count as usize);
                slot
            })
            .collect();
        drop(fill);
        // Relaxed atomics: each word is written once, by one piece, before the join.
        let words: Vec<AtomicU64> = std::iter::repeat_with(|| AtomicU64::new(0))
            .take(starts[n])
            .collect();
        let mut dual_triangles: Vec<DualTriangle<D>> = self
            .pieces
            .par_chunks(PIECE_CHUNK)
            .zip(slots.par_chunks(PIECE_CHUNK))
            .flat_map_iter(|(pieces, slots)| {
                let mut duals = Vec::new();
                for (piece, &slot) in pieces.iter().zip(slots) {
                    self.gather_piece(piece, &words[slot..], &mut duals);
                }
                duals
            })
            .collect();
        // In surface triangle order; within a triangle by seeds (unique per triangle).
        dual_triangles.sort_unstable_by_key(|t| (t.triangle, t.seeds));
        drop(slots);
        let parts: Vec<Part<D>> = (0..n.div_ceil(SEED_CHUNK))
            .into_par_iter()
            .map_init(Scratch::default, |scratch, c| {
                let run = c * SEED_CHUNK..((c + 1) * SEED_CHUNK).min(n);
                let mut part = Part {
                    components: Vec::new(),
                    counts: Vec::with_capacity(run.len()),
                    edges: Vec::new(),
                };
                for seed in run {
                    let components = part.components.len();
                    let records = &words[starts[seed]..starts[seed + 1]];
                    self.seed_combinatorics(seed as u32, records, scratch, &mut part);
                    part.counts
                        .push((part.components.len() - components) as u32);
                }
                part
            })
            .collect();
        let total_components = parts.iter().map(|p| p.components.len()).sum();
        let total_edges = parts.iter().map(|p| p.edges.len()).sum();
        let mut components = Vec::with_capacity(total_components);
        let mut component_offsets = Vec::with_capacity(n + 1);
        component_offsets.push(0u32);
        let mut edges = Vec::with_capacity(total_edges);
        let mut offset = 0u32;
        for part in parts {
            for &c in &part.counts {
                offset += c;
                component_offsets.push(offset);
            }
            components.extend(part.components);
            edges.extend(part.edges);
        }
        Combinatorics {
            components,
            component_offsets,
            edges,
            dual_triangles,
        }
    }

    /// Writes `piece`'s record (see [`record_len`]) at the start of `out`, and pushes the
    /// dual triangles its seed reports (its triple points with two larger seeds).
    fn gather_piece(
        &self,
        piece: &StoredPiece,
        out: &[AtomicU64],
        duals: &mut Vec<DualTriangle<D>>,
    ) {
        let surface = self.surface();
        let t = piece.triangle;
        let tri = surface.triangles()[t as usize];
        let n = piece.count as usize;
        let verts = self.vertices_of(piece);
        out[0].store(u64::from(t) | (n as u64) << 32, Relaxed);
        out[1].store(u64::from(tri[0]) | u64::from(tri[1]) << 32, Relaxed);
        out[2].store(u64::from(tri[2]), Relaxed);
        let corners = tri.map(|v| &surface.points()[v as usize]);
        // As `PieceView::point` has it (the same bits).
        let point = |lam: [f64; 3]| -> Point<D> {
            std::array::from_fn(|d| {
                lam[0] * corners[0][d] + lam[1] * corners[1][d] + lam[2] * corners[2][d]
            })
        };
        for (w, v) in out[3..3 + n].iter().zip(verts) {
            w.store(u64::from(v.lin) | u64::from(v.lout) << 32, Relaxed);
            if !is_edge(v.lin) && !is_edge(v.lout) && piece.seed < v.lin && piece.seed < v.lout {
                duals.push(DualTriangle {
                    seeds: [piece.seed, v.lin, v.lout],
                    triangle: t,
                    point: point(v.lam),
                });
            }
        }
        // The fan from vertex 0, as the per-seed pass adds it up.
        let area_t = surface.triangle_area(t as usize);
        let mut fan = out[3 + n..].chunks_exact(1 + D);
        let p0 = point(verts[0].lam);
        let mut p1 = point(verts[1].lam);
        for v in 1..n.saturating_sub(1) {
            let p2 = point(verts[v + 1].lam);
            let area =
                crate::piece::chart_cross(verts[0].lam, verts[v].lam, verts[v + 1].lam) * area_t;
            let w = fan
                .next()
                .expect("record_len leaves a term per fan triangle");
            w[0].store(area.to_bits(), Relaxed);
            for d in 0..D {
                w[1 + d].store((area * (p0[d] + p1[d] + p2[d]) / 3.0).to_bits(), Relaxed);
            }
            p1 = p2;
        }
    }

    /// The components and the arcs towards larger seeds of one seed, from its pieces'
    /// records.
    fn seed_combinatorics(
        &self,
        seed: u32,
        records: &[AtomicU64],
        s: &mut Scratch,
        part: &mut Part<D>,
    ) {
        s.corners.clear();
        s.edge_points.clear();
        s.triples.clear();
        s.occurrence_piece.clear();
        s.stretches.clear();
        s.stretch_ends.clear();
        s.boundary.clear();
        s.bisector_edges.clear();
        s.segments.clear();
        let mut count = 0u32;
        let mut w = 0;
        while w < records.len() {
            let local = count;
            count += 1;
            let h = records[w].load(Relaxed);
            let (t, n) = (h as u32, (h >> 32) as usize);
            let h1 = records[w + 1].load(Relaxed);
            let tri = [
                h1 as u32,
                (h1 >> 32) as u32,
                records[w + 2].load(Relaxed) as u32,
            ];
            let base = s.occurrence_piece.len() as u32;
            let mut bisectors = 0i64;
            for (v, word) in records[w + 3..w + 3 + n].iter().enumerate() {
                let x = word.load(Relaxed);
                let (lin, lout) = (x as u32, (x >> 32) as u32);
                let (a, b) = (base + v as u32, base + ((v + 1) % n) as u32);
                match label_of(lin, lout, tri) {
                    VertexLabel::Corner { vertex, .. } => {
                        s.corners.push(u64::from(vertex) << 32 | u64::from(a));
                    }
                    VertexLabel::EdgeBisector { edge, neighbour } => {
                        let (ea, eb) = mesh_edge(tri, edge);
                        s.edge_points.push(pack(ea, eb, neighbour, a));
                    }
                    VertexLabel::TriplePoint { neighbours: [j, k] } => {
                        s.triples.push(pack(t, j, k, a));
                    }
                }
                s.occurrence_piece.push(local);
                if is_edge(lout) {
                    let (ea, eb) = mesh_edge(tri, edge_of_code(lout));
                    let index = s.stretch_ends.len() as u32;
                    s.stretches.push(pack(ea, eb, local, index));
                    s.stretch_ends.push((a, b));
                } else {
                    bisectors += 1;
                    s.boundary.push((a, b));
                    if seed < lout {
                        s.segments.push(pack(0, lout, a, b));
                    }
                }
            }
            s.bisector_edges.push(bisectors);
            w += record_len::<D>(n);
        }
        if count == 0 {
            return;
        }
        // Distinct vertices, numbered corners first, then edge points, then triple points,
        // each kind in key order; each has the piece of its first occurrence (occurrences
        // follow the pieces' order). Pieces sharing a corner belong to one component.
        s.pieces.reset(count as usize);
        s.vertex_of.clear();
        s.vertex_of.resize(s.occurrence_piece.len(), 0);
        s.vertex_piece.clear();
        s.corners.sort_unstable();
        let mut g = 0;
        while g < s.corners.len() {
            let key = s.corners[g] >> 32;
            let first = s.corners[g] as u32 as usize;
            let id = s.vertex_piece.len() as u32;
            let piece = s.occurrence_piece[first];
            s.vertex_piece.push(piece);
            s.vertex_of[first] = id;
            let mut h = g + 1;
            while h < s.corners.len() && s.corners[h] >> 32 == key {
                let occurrence = s.corners[h] as u32 as usize;
                s.vertex_of[occurrence] = id;
                s.pieces.union(piece, s.occurrence_piece[occurrence]);
                h += 1;
            }
            g = h;
        }
        s.edge_points.sort_unstable();
        number_vertices(
            &s.edge_points,
            &s.occurrence_piece,
            &mut s.vertex_of,
            &mut s.vertex_piece,
        );
        let first_triple = s.vertex_piece.len() as u32;
        s.triples.sort_unstable();
        number_vertices(
            &s.triples,
            &s.occurrence_piece,
            &mut s.vertex_of,
            &mut s.vertex_piece,
        );
        // Pieces sharing a mesh-edge stretch belong to one component; stretches held by a
        // single piece are surface boundary: part of the cell's boundary too.
        s.stretches.sort_unstable();
        let mut g = 0;
        while g < s.stretches.len() {
            let key = s.stretches[g] >> 64;
            let piece = (s.stretches[g] >> 32) as u32;
            let mut h = g + 1;
            while h < s.stretches.len() && s.stretches[h] >> 64 == key {
                s.pieces.union(piece, (s.stretches[h] >> 32) as u32);
                h += 1;
            }
            if h == g + 1 {
                s.boundary
                    .push(s.stretch_ends[s.stretches[g] as u32 as usize]);
            }
            g = h;
        }
        // Components in order of their first piece (roots are the smallest local index).
        let first = part.components.len();
        s.component.clear();
        s.component.resize(count as usize, u32::MAX);
        for k in 0..count {
            let r = s.pieces.find(k);
            if s.component[r as usize] == u32::MAX {
                s.component[r as usize] = (part.components.len() - first) as u32;
                part.components.push(CellComponent {
                    seed,
                    area: 0.0,
                    centroid: [0.0; D],
                    pieces: 0,
                    euler_characteristic: 0,
                    boundary_loops: 0,
                });
            }
            s.component[k as usize] = s.component[r as usize];
        }
        let components = &mut part.components[first..];
        // Faces and bisector edges, area and centroid (the fans' terms in piece order).
        let mut w = 0;
        for local in 0..count as usize {
            let n = (records[w].load(Relaxed) >> 32) as usize;
            let c = &mut components[s.component[local] as usize];
            c.pieces += 1;
            c.euler_characteristic += 1 - s.bisector_edges[local];
            for term in records[w + 3 + n..w + record_len::<D>(n)].chunks_exact(1 + D) {
                c.area += f64::from_bits(term[0].load(Relaxed));
                for d in 0..D {
                    c.centroid[d] += f64::from_bits(term[1 + d].load(Relaxed));
                }
            }
            w += record_len::<D>(n);
        }
        for c in components.iter_mut() {
            if c.area > 0.0 {
                for d in 0..D {
                    c.centroid[d] /= c.area;
                }
            } else {
                c.centroid = self.seeds()[seed as usize];
            }
        }
        // Distinct mesh-edge stretches are edges, distinct vertices are vertices.
        let mut g = 0;
        while g < s.stretches.len() {
            let key = s.stretches[g] >> 64;
            let piece = (s.stretches[g] >> 32) as u32;
            let mut h = g + 1;
            while h < s.stretches.len() && s.stretches[h] >> 64 == key {
                h += 1;
            }
            components[s.component[piece as usize] as usize].euler_characteristic -= 1;
            g = h;
        }
        for &k in &s.vertex_piece {
            components[s.component[k as usize] as usize].euler_characteristic += 1;
        }
        // Boundary loops: connected components of the boundary graph, per cell component.
        let vertices = s.vertex_piece.len();
        s.boundary_uf.reset(vertices);
        s.on_boundary.clear();
        s.on_boundary.resize(vertices, false);
        for &(a, b) in &s.boundary {
            let (a, b) = (s.vertex_of[a as usize], s.vertex_of[b as usize]);
            s.boundary_uf.union(a, b);
            s.on_boundary[a as usize] = true;
            s.on_boundary[b as usize] = true;
        }
        for v in 0..vertices as u32 {
            if s.on_boundary[v as usize] && s.boundary_uf.find(v) == v {
                let k = s.vertex_piece[v as usize];
                components[s.component[k as usize] as usize].boundary_loops += 1;
            }
        }
        // Voronoi arcs towards larger seeds: segments of a pair continue through shared
        // edge–bisector points.
        s.segments.sort_unstable();
        let mut g = 0;
        while g < s.segments.len() {
            let j = (s.segments[g] >> 64) as u32;
            let mut h = g + 1;
            while h < s.segments.len() && (s.segments[h] >> 64) as u32 == j {
                h += 1;
            }
            part.edges.push(arcs_of(
                [seed, j],
                &s.segments[g..h],
                &s.vertex_of,
                first_triple,
                &mut s.arc_ends,
                &mut s.arc_uf,
                &mut s.arc_open,
            ));
            g = h;
        }
    }
}

/// Numbers the distinct vertices of sorted packed occurrences `(key, occurrence)` after
/// those numbered already, each with the piece of its first occurrence.
fn number_vertices(
    sorted: &[u128],
    occurrence_piece: &[u32],
    vertex_of: &mut [u32],
    vertex_piece: &mut Vec<u32>,
) {
    let mut g = 0;
    while g < sorted.len() {
        let key = sorted[g] >> 32;
        let id = vertex_piece.len() as u32;
        vertex_piece.push(occurrence_piece[sorted[g] as u32 as usize]);
        while g < sorted.len() && sorted[g] >> 32 == key {
            vertex_of[sorted[g] as u32 as usize] = id;
            g += 1;
        }
    }
}

/// Arcs of one seed pair from its segments `(j, start, end)` (packed, by occurrence;
/// `vertex_of` gives their distinct vertices, from `first_triple` on triple points).
fn arcs_of(
    pair: [u32; 2],
    segments: &[u128],
    vertex_of: &[u32],
    first_triple: u32,
    ends: &mut Vec<u64>,
    uf: &mut UnionFind,
    open: &mut Vec<bool>,
) -> VoronoiEdge {
    ends.clear();
    for (k, &e) in segments.iter().enumerate() {
        for occurrence in [(e >> 32) as u32, e as u32] {
            ends.push(u64::from(vertex_of[occurrence as usize]) << 32 | k as u64);
        }
    }
    ends.sort_unstable();
    uf.reset(segments.len());
    open.clear();
    open.resize(segments.len(), false);
    let mut g = 0;
    while g < ends.len() {
        let vertex = (ends[g] >> 32) as u32;
        let mut h = g + 1;
        while h < ends.len() && (ends[h] >> 32) as u32 == vertex {
            h += 1;
        }
        // A triple point, or an edge point seen once (surface boundary), ends an arc.
        if vertex >= first_triple || h == g + 1 {
            for &e in &ends[g..h] {
                open[e as u32 as usize] = true;
            }
        }
        for w in g + 1..h {
            uf.union(ends[g] as u32, ends[w] as u32);
        }
        g = h;
    }
    // An arc is open when any of its segments is.
    for k in 0..segments.len() as u32 {
        let r = uf.find(k);
        if open[k as usize] {
            open[r as usize] = true;
        }
    }
    let mut arcs = 0;
    let mut closed = 0;
    for k in 0..segments.len() as u32 {
        if uf.find(k) == k {
            arcs += 1;
            if !open[k as usize] {
                closed += 1;
            }
        }
    }
    VoronoiEdge {
        seeds: pair,
        arcs,
        closed_arcs: closed,
    }
}
