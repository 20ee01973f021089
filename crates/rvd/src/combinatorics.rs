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
//! results are concatenated in seed order (the same for any number of threads).

use rayon::prelude::*;

use crate::Point;
use crate::piece::{EdgeSupport, VertexLabel};
use crate::stored::Diagram;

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

    fn find(&mut self, mut x: u32) -> u32 {
        while self.0[x as usize] != x {
            let up = self.0[self.0[x as usize] as usize];
            self.0[x as usize] = up;
            x = up;
        }
        x
    }

    fn union(&mut self, a: u32, b: u32) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            let (lo, hi) = (ra.min(rb), ra.max(rb));
            self.0[hi as usize] = lo;
        }
    }
}

/// A vertex key within one seed's cell, packed so that keys sort as integers: kind 0 =
/// corner `v`, 1 = edge point `(va, vb, j)` (mesh edge by sorted vertex indices), 2 = triple
/// point `(triangle, j, k)`, as `kind · 2⁹⁶ + a · 2⁶⁴ + b · 2³² + c`.
type VertexKey = u128;

/// The kind of a vertex key (see [`VertexKey`]).
fn key_kind(key: VertexKey) -> u32 {
    (key >> 96) as u32
}

fn pack(kind: u32, a: u32, b: u32, c: u32) -> VertexKey {
    (kind as u128) << 96 | (a as u128) << 64 | (b as u128) << 32 | c as u128
}

fn vertex_key(triangle: u32, tri: [u32; 3], label: VertexLabel) -> VertexKey {
    match label {
        VertexLabel::Corner { vertex, .. } => pack(0, vertex, 0, 0),
        VertexLabel::EdgeBisector { edge, neighbour } => {
            let (a, b) = mesh_edge(tri, edge);
            pack(1, a, b, neighbour)
        }
        VertexLabel::TriplePoint { neighbours: [j, k] } => pack(2, triangle, j, k),
    }
}

/// A link key: a stretch of mesh edge `(a, b)` as `a · 2³² + b`, or a corner `v` as
/// `v · 2³² + CORNER_LINK`.
type LinkKey = u64;

/// The second half of a corner's link key (no mesh vertex has this index).
const CORNER_LINK: u32 = u32::MAX;

fn link(a: u32, b: u32) -> LinkKey {
    (a as u64) << 32 | b as u64
}

fn mesh_edge(tri: [u32; 3], edge: u8) -> (u32, u32) {
    let a = tri[edge as usize];
    let b = tri[(edge as usize + 1) % 3];
    (a.min(b), a.max(b))
}

/// Seeds per parallel work item.
const SEED_CHUNK: usize = 256;

/// What one run of seeds contributes, in the run's order.
struct Part<const D: usize> {
    components: Vec<CellComponent<D>>,
    /// Components per seed of the run.
    counts: Vec<u32>,
    edges: Vec<VoronoiEdge>,
    /// Edges per seed of the run.
    edge_counts: Vec<u32>,
    dual_triangles: Vec<DualTriangle<D>>,
}

/// Per-worker buffers, reused from seed to seed.
#[derive(Default)]
struct Scratch {
    /// Connectivity keys of pieces (stretches of mesh edges and corners) with the local
    /// piece index.
    links: Vec<(LinkKey, u32)>,
    /// Mesh-edge stretches with their end points and local piece.
    stretches: Vec<(LinkKey, VertexKey, VertexKey, u32)>,
    /// Boundary edges of the cell (bisector edges and surface-boundary stretches).
    boundary: Vec<(VertexKey, VertexKey, u32)>,
    /// Distinct vertices with the local piece of their first occurrence.
    vertices: Vec<(VertexKey, u32)>,
    /// Bisector edges per local piece.
    bisector_edges: Vec<i64>,
    /// Voronoi segments towards larger seeds: `(j, start, end)`.
    segments: Vec<(u32, VertexKey, VertexKey)>,
    pieces: UnionFind,
    boundary_uf: UnionFind,
    on_boundary: Vec<bool>,
    /// Local piece → component of the seed.
    component: Vec<u32>,
    arc_ends: Vec<(VertexKey, u32)>,
    arc_uf: UnionFind,
    arc_open: Vec<bool>,
}

impl<const D: usize> Diagram<'_, D> {
    /// Computes the combinatorics (see the module documentation).
    pub fn combinatorics(&self) -> Combinatorics<D> {
        let n = self.seeds().len();
        // Seeds are worked on in the order their first piece comes in triangle order, so
        // that the seeds of a run read pieces, vertices and corners near each other (in
        // input order a seed's pieces lie anywhere in the arrays, and reading them is what
        // costs); each seed's results depend on its pieces only and are gathered back in
        // seed order.
        let order = self.seeds_in_piece_order();
        let parts: Vec<Part<D>> = order
            .par_chunks(SEED_CHUNK)
            .map_init(Scratch::default, |scratch, run| {
                let mut part = Part {
                    components: Vec::new(),
                    counts: Vec::with_capacity(run.len()),
                    edges: Vec::new(),
                    edge_counts: Vec::with_capacity(run.len()),
                    dual_triangles: Vec::new(),
                };
                for &seed in run {
                    let (components, edges) = (part.components.len(), part.edges.len());
                    self.seed_combinatorics(seed, scratch, &mut part);
                    part.counts
                        .push((part.components.len() - components) as u32);
                    part.edge_counts.push((part.edges.len() - edges) as u32);
                }
                part
            })
            .collect();
        // Where each seed's components and edges are: (part, place in its run, first
        // component, first edge).
        let mut found = vec![(0u32, 0u32, 0u32, 0u32); n];
        for (p, (part, run)) in parts.iter().zip(order.chunks(SEED_CHUNK)).enumerate() {
            let (mut c, mut e) = (0u32, 0u32);
            for (k, &seed) in run.iter().enumerate() {
                found[seed as usize] = (p as u32, k as u32, c, e);
                c += part.counts[k];
                e += part.edge_counts[k];
            }
        }
        let total_components = parts.iter().map(|p| p.components.len()).sum();
        let total_edges = parts.iter().map(|p| p.edges.len()).sum();
        let mut components = Vec::with_capacity(total_components);
        let mut component_offsets = Vec::with_capacity(n + 1);
        component_offsets.push(0u32);
        let mut edges = Vec::with_capacity(total_edges);
        for &(p, k, c, e) in &found {
            let part = &parts[p as usize];
            let (k, c, e) = (k as usize, c as usize, e as usize);
            components.extend_from_slice(&part.components[c..c + part.counts[k] as usize]);
            component_offsets.push(components.len() as u32);
            edges.extend_from_slice(&part.edges[e..e + part.edge_counts[k] as usize]);
        }
        let mut dual_triangles: Vec<DualTriangle<D>> =
            parts.into_iter().flat_map(|p| p.dual_triangles).collect();
        // In surface triangle order; within a triangle by seeds (unique per triangle, so the
        // order does not depend on the order the seeds were worked on).
        dual_triangles.sort_unstable_by_key(|t| (t.triangle, t.seeds));
        Combinatorics {
            components,
            component_offsets,
            edges,
            dual_triangles,
        }
    }

    /// Every seed once: those with pieces in the order their first piece comes (triangle
    /// order), then the others in input order.
    fn seeds_in_piece_order(&self) -> Vec<u32> {
        let n = self.seeds().len();
        let mut seen = vec![false; n];
        let mut order = Vec::with_capacity(n);
        for piece in &self.pieces {
            let s = piece.seed as usize;
            if !seen[s] {
                seen[s] = true;
                order.push(piece.seed);
            }
        }
        order.extend((0..n as u32).filter(|&s| !seen[s as usize]));
        order
    }

    /// The components, the arcs towards larger seeds and the dual triangles of one seed.
    fn seed_combinatorics(&self, seed: u32, s: &mut Scratch, part: &mut Part<D>) {
        let surface = self.surface();
        let triangles = surface.triangles();
        s.links.clear();
        s.stretches.clear();
        s.boundary.clear();
        s.vertices.clear();
        s.bisector_edges.clear();
        s.segments.clear();
        let mut count = 0u32;
        for (local, piece) in self.pieces_of_seed(seed as usize).enumerate() {
            let local = local as u32;
            count += 1;
            let t = piece.triangle() as u32;
            let tri = triangles[t as usize];
            let n = piece.len();
            let mut bisectors = 0i64;
            let mut key = vertex_key(t, tri, piece.label(0));
            for v in 0..n {
                let label = piece.label(v);
                s.vertices.push((key, local));
                match label {
                    VertexLabel::Corner { vertex, .. } => {
                        s.links.push((link(vertex, CORNER_LINK), local))
                    }
                    VertexLabel::TriplePoint { neighbours: [j, l] } if seed < j && seed < l => {
                        part.dual_triangles.push(DualTriangle {
                            seeds: [seed, j, l],
                            triangle: t,
                            point: piece.point(v),
                        });
                    }
                    _ => {}
                }
                let next = vertex_key(t, tri, piece.label((v + 1) % n));
                match piece.edge_support(v) {
                    EdgeSupport::TriangleEdge(e) => {
                        let (a, b) = mesh_edge(tri, e);
                        s.links.push((link(a, b), local));
                        s.stretches.push((link(a, b), key, next, local));
                    }
                    EdgeSupport::Bisector(j) => {
                        bisectors += 1;
                        s.boundary.push((key, next, local));
                        if seed < j {
                            s.segments.push((j, key, next));
                        }
                    }
                }
                key = next;
            }
            s.bisector_edges.push(bisectors);
        }
        if count == 0 {
            return;
        }
        // Pieces sharing a mesh-edge stretch or a corner belong to one component.
        s.pieces.reset(count as usize);
        s.links.sort_unstable();
        for w in s.links.windows(2) {
            if w[0].0 == w[1].0 {
                s.pieces.union(w[0].1, w[1].1);
            }
        }
        // Mesh-edge stretches held by a single piece are surface boundary: part of the
        // cell's boundary too.
        s.stretches.sort_unstable_by_key(|e| e.0);
        let mut g = 0;
        while g < s.stretches.len() {
            let mut h = g + 1;
            while h < s.stretches.len() && s.stretches[h].0 == s.stretches[g].0 {
                h += 1;
            }
            if h == g + 1 {
                let (_, a, b, k) = s.stretches[g];
                s.boundary.push((a, b, k));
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
        // Faces and bisector edges, area and centroid.
        for (local, piece) in self.pieces_of_seed(seed as usize).enumerate() {
            let c = &mut components[s.component[local] as usize];
            c.pieces += 1;
            c.euler_characteristic += 1 - s.bisector_edges[local];
            let p0 = piece.point(0);
            let mut p1 = piece.point(1);
            for v in 1..piece.len().saturating_sub(1) {
                let p2 = piece.point(v + 1);
                let area = crate::piece::chart_cross(
                    piece.barycentric(0),
                    piece.barycentric(v),
                    piece.barycentric(v + 1),
                ) * surface.triangle_area(piece.triangle());
                c.area += area;
                for d in 0..D {
                    c.centroid[d] += area * (p0[d] + p1[d] + p2[d]) / 3.0;
                }
                p1 = p2;
            }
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
        while g < s.links.len() {
            let key = s.links[g].0;
            let mut h = g + 1;
            while h < s.links.len() && s.links[h].0 == key {
                h += 1;
            }
            if key as u32 != CORNER_LINK {
                components[s.component[s.links[g].1 as usize] as usize].euler_characteristic -= 1;
            }
            g = h;
        }
        s.vertices.sort_unstable();
        s.vertices.dedup_by(|a, b| a.0 == b.0);
        for &(_, k) in &s.vertices {
            components[s.component[k as usize] as usize].euler_characteristic += 1;
        }
        // Boundary loops: connected components of the boundary graph, per cell component.
        let vertices = &s.vertices;
        let id = |key: &VertexKey| -> Option<u32> {
            vertices
                .binary_search_by(|probe| probe.0.cmp(key))
                .ok()
                .map(|i| i as u32)
        };
        s.boundary_uf.reset(vertices.len());
        s.on_boundary.clear();
        s.on_boundary.resize(vertices.len(), false);
        for (a, b, _) in &s.boundary {
            if let (Some(a), Some(b)) = (id(a), id(b)) {
                s.boundary_uf.union(a, b);
                s.on_boundary[a as usize] = true;
                s.on_boundary[b as usize] = true;
            }
        }
        for v in 0..vertices.len() as u32 {
            if s.on_boundary[v as usize] && s.boundary_uf.find(v) == v {
                let k = vertices[v as usize].1;
                components[s.component[k as usize] as usize].boundary_loops += 1;
            }
        }
        // Voronoi arcs towards larger seeds: segments of a pair continue through shared
        // edge–bisector points.
        s.segments.sort_unstable_by_key(|e| e.0);
        let mut g = 0;
        while g < s.segments.len() {
            let j = s.segments[g].0;
            let mut h = g + 1;
            while h < s.segments.len() && s.segments[h].0 == j {
                h += 1;
            }
            part.edges.push(arcs_of(
                [seed, j],
                &s.segments[g..h],
                &mut s.arc_ends,
                &mut s.arc_uf,
                &mut s.arc_open,
            ));
            g = h;
        }
    }
}

/// Arcs of one seed pair from its segments `(j, start, end)`.
fn arcs_of(
    pair: [u32; 2],
    segments: &[(u32, VertexKey, VertexKey)],
    ends: &mut Vec<(VertexKey, u32)>,
    uf: &mut UnionFind,
    open: &mut Vec<bool>,
) -> VoronoiEdge {
    ends.clear();
    for (k, e) in segments.iter().enumerate() {
        ends.push((e.1, k as u32));
        ends.push((e.2, k as u32));
    }
    ends.sort_unstable();
    uf.reset(segments.len());
    open.clear();
    open.resize(segments.len(), false);
    let mut g = 0;
    while g < ends.len() {
        let mut h = g + 1;
        while h < ends.len() && ends[h].0 == ends[g].0 {
            h += 1;
        }
        // A triple point, or an edge point seen once (surface boundary), ends an arc.
        if key_kind(ends[g].0) == 2 || h == g + 1 {
            for e in &ends[g..h] {
                open[e.1 as usize] = true;
            }
        }
        for w in g + 1..h {
            uf.union(ends[g].1, ends[w].1);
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
