//! Edge and vertex adjacency of a triangle mesh, stored in flat compressed (CSR) arrays.
//!
//! [`Adjacency::try_new`] builds, in one linear pass over the triangles plus a small sort per
//! vertex, everything the remeshing stages ask of a surface's connectivity:
//!
//! - the undirected edges, numbered in lexicographic order of their `(smaller, larger)` vertex
//!   pair, with the triangle on each side;
//! - for each triangle, its three edges and the triangle across each of them;
//! - for each vertex, its incident triangles and neighbouring vertices in fan order
//!   (counter-clockwise seen from outside), with the edge to each neighbour.
//!
//! The construction uses no hashing: the output depends only on the triangle list, bit for
//! bit. It accepts surfaces with boundary and unreferenced vertices, and rejects what would
//! make the connectivity ambiguous (see [`Adjacency::try_new`]). It does not look at the
//! positions.
//!
//! Conventions: triangle `t = [v0, v1, v2]` has local edge `k` from `v_k` to `v_{k+1 mod 3}`;
//! edge `e = [a, b]` has `a < b`, and its first triangle traverses it from `a` to `b`, its second
//! from `b` to `a`.

use crate::{MeshError, TriMesh};

/// The connectivity of a triangle mesh: edges, triangle neighbours and vertex one-rings.
///
/// Built by [`Adjacency::try_new`]. Triangle and vertex indices are `u32`, as in
/// [`TriMesh::triangles`]; a missing neighbour (across a boundary edge) is [`Adjacency::NONE`]
/// in the raw slices and `None` in the per-item accessors.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Adjacency {
    /// `[a, b]` with `a < b`, sorted.
    edges: Vec<[u32; 2]>,
    /// The triangle traversing edge `e` from `a` to `b`, and the one traversing it back.
    edge_triangles: Vec<[u32; 2]>,
    /// Edge index of local edge `k` of each triangle.
    triangle_edges: Vec<[u32; 3]>,
    /// Triangle across local edge `k` of each triangle.
    triangle_neighbors: Vec<[u32; 3]>,
    /// CSR offsets into `fan_triangles` (one entry per corner).
    fan_offsets: Vec<u32>,
    /// Incident triangles of each vertex, in fan order.
    fan_triangles: Vec<u32>,
    /// CSR offsets into `ring_vertices` and `ring_edges`.
    ring_offsets: Vec<u32>,
    /// Neighbouring vertices of each vertex, in fan order.
    ring_vertices: Vec<u32>,
    /// Edge from each vertex to the matching entry of `ring_vertices`.
    ring_edges: Vec<u32>,
    boundary_edge_count: usize,
}

impl Adjacency {
    /// Marks a missing triangle across a boundary edge in the raw slices
    /// ([`Adjacency::triangle_neighbors`], [`Adjacency::edge_triangles_raw`]).
    pub const NONE: u32 = u32::MAX;

    /// The largest triangle count the `u32` corner numbering can address (`3 t` must fit).
    pub const MAX_TRIANGLES: usize = (u32::MAX / 3) as usize;

    /// The connectivity of `mesh`, or the first reason it is ambiguous.
    ///
    /// Requires, and reports as [`MeshError`] otherwise: at most `u32::MAX` vertices
    /// ([`MeshError::TooManyVertices`]) and [`Adjacency::MAX_TRIANGLES`] triangles
    /// ([`MeshError::TooManyTriangles`]); indices in range ([`MeshError::IndexOutOfRange`]);
    /// three distinct indices per triangle ([`MeshError::DegenerateTriangle`]); at most two
    /// triangles per edge ([`MeshError::NonManifoldEdge`]), traversing it in opposite directions
    /// ([`MeshError::InconsistentOrientation`]); one fan of triangles around each vertex
    /// ([`MeshError::NonManifoldVertex`]). Vertices are visited in index order, so the error
    /// names the offending element with the smallest vertex index.
    ///
    /// Accepts boundary edges, unreferenced vertices (empty one-ring), an empty mesh, and
    /// everything geometric (collinear or coincident positions, repeated triangles of opposite
    /// orientation): [`TriMesh::validate`] is the full check.
    pub fn try_new(mesh: &TriMesh) -> Result<Self, MeshError> {
        let mut adjacency = Self::default();
        adjacency.rebuild(mesh)?;
        Ok(adjacency)
    }

    /// Rebuilds this adjacency for `mesh` (typically the next time step's surface), reusing
    /// its allocations; fails as [`Adjacency::try_new`] does, leaving the adjacency of an
    /// empty mesh (no vertex, no triangle) behind.
    pub fn rebuild(&mut self, mesh: &TriMesh) -> Result<(), MeshError> {
        let result = self.fill(mesh);
        if result.is_err() {
            self.clear();
        }
        result
    }

    fn clear(&mut self) {
        self.edges.clear();
        self.edge_triangles.clear();
        self.triangle_edges.clear();
        self.triangle_neighbors.clear();
        self.fan_offsets.clear();
        self.fan_offsets.push(0);
        self.fan_triangles.clear();
        self.ring_offsets.clear();
        self.ring_offsets.push(0);
        self.ring_vertices.clear();
        self.ring_edges.clear();
        self.boundary_edge_count = 0;
    }

    fn fill(&mut self, mesh: &TriMesh) -> Result<(), MeshError> {
        self.fill_parts(mesh.vertex_count(), mesh.triangles())
    }

    /// Builds the adjacency of `triangles` over `vertex_count` vertices into `self` (left
    /// partly filled on error: callers clear or discard it).
    pub(crate) fn fill_parts(
        &mut self,
        vertex_count: usize,
        triangles: &[[u32; 3]],
    ) -> Result<(), MeshError> {
        if vertex_count > u32::MAX as usize {
            return Err(MeshError::TooManyVertices {
                count: vertex_count,
            });
        }
        if triangles.len() > Self::MAX_TRIANGLES {
            return Err(MeshError::TooManyTriangles {
                count: triangles.len(),
            });
        }
        count_corners(triangles, vertex_count, &mut self.fan_offsets)?;
        // The fan slots first hold each vertex's corners (3 t + k) in triangle order; the fan
        // walk then overwrites them with the triangles in fan order.
        scatter_corners(triangles, &self.fan_offsets, &mut self.fan_triangles);
        build_edges(triangles, self)?;
        neighbors_across_edges(
            &self.triangle_edges,
            &self.edge_triangles,
            &mut self.triangle_neighbors,
        );
        build_fans(triangles, self)?;
        self.boundary_edge_count = self
            .edge_triangles
            .iter()
            .filter(|pair| pair.contains(&Self::NONE))
            .count();
        Ok(())
    }

    /// Number of vertices (including unreferenced ones).
    pub fn vertex_count(&self) -> usize {
        self.ring_offsets.len() - 1
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.triangle_edges.len()
    }

    /// Number of undirected edges.
    pub fn edge_count(&self) -> usize {
        self.edges.len()
    }

    /// Number of edges with a single triangle.
    pub fn boundary_edge_count(&self) -> usize {
        self.boundary_edge_count
    }

    /// True when every edge has two triangles.
    pub fn is_closed(&self) -> bool {
        self.boundary_edge_count == 0
    }

    /// The undirected edges `[a, b]`, `a < b`, in lexicographic order.
    pub fn edges(&self) -> &[[u32; 2]] {
        &self.edges
    }

    /// The triangles on each side of edge `e = [a, b]`: the one traversing it from `a` to `b`,
    /// then the one traversing it from `b` to `a`; `None` on a boundary side.
    pub fn edge_triangles(&self, e: usize) -> [Option<u32>; 2] {
        self.edge_triangles[e].map(some_unless_none)
    }

    /// All edges' triangle pairs as in [`Adjacency::edge_triangles`], with
    /// [`Adjacency::NONE`] for a missing side.
    pub fn edge_triangles_raw(&self) -> &[[u32; 2]] {
        &self.edge_triangles
    }

    /// True when edge `e` has a single triangle.
    pub fn is_boundary_edge(&self, e: usize) -> bool {
        self.edge_triangles[e].contains(&Self::NONE)
    }

    /// For each triangle, the edge index of its local edges `0, 1, 2`.
    pub fn triangle_edges(&self) -> &[[u32; 3]] {
        &self.triangle_edges
    }

    /// For each triangle, the triangle across its local edges `0, 1, 2`
    /// ([`Adjacency::NONE`] across a boundary edge).
    pub fn triangle_neighbors(&self) -> &[[u32; 3]] {
        &self.triangle_neighbors
    }

    /// The triangle across local edge `k` (from corner `k` to corner `k + 1`) of triangle `t`.
    pub fn opposite_triangle(&self, t: usize, k: usize) -> Option<u32> {
        some_unless_none(self.triangle_neighbors[t][k])
    }

    /// The triangles incident to vertex `v`, in fan order: each one follows the previous
    /// counter-clockwise around `v` seen from outside. A boundary vertex's fan starts at the
    /// triangle whose edge leaving `v` (counter-clockwise) is a boundary edge.
    pub fn vertex_triangles(&self, v: usize) -> &[u32] {
        &self.fan_triangles[self.fan_offsets[v] as usize..self.fan_offsets[v + 1] as usize]
    }

    /// The neighbouring vertices of `v` in fan order: entry `i` is the vertex after `v` in
    /// triangle `vertex_triangles(v)[i]`, and the vertex before `v` in triangle `i - 1`. A
    /// boundary vertex has one more neighbour than triangles (its last neighbour closes the
    /// open fan); an interior vertex has as many.
    pub fn vertex_neighbors(&self, v: usize) -> &[u32] {
        &self.ring_vertices[self.ring_offsets[v] as usize..self.ring_offsets[v + 1] as usize]
    }

    /// The edge from `v` to each of its [`Adjacency::vertex_neighbors`], in the same order.
    pub fn vertex_edges(&self, v: usize) -> &[u32] {
        &self.ring_edges[self.ring_offsets[v] as usize..self.ring_offsets[v + 1] as usize]
    }

    /// Number of neighbouring vertices of `v`.
    pub fn valence(&self, v: usize) -> usize {
        (self.ring_offsets[v + 1] - self.ring_offsets[v]) as usize
    }

    /// True when `v` lies on a boundary edge.
    pub fn is_boundary_vertex(&self, v: usize) -> bool {
        self.valence(v) > (self.fan_offsets[v + 1] - self.fan_offsets[v]) as usize
    }

    /// The index of the edge between vertices `a` and `b`, if there is one (a scan of `a`'s
    /// one-ring).
    pub fn edge_between(&self, a: u32, b: u32) -> Option<u32> {
        let a = a as usize;
        if a >= self.vertex_count() {
            return None;
        }
        self.vertex_neighbors(a)
            .iter()
            .position(|&w| w == b)
            .map(|i| self.vertex_edges(a)[i])
    }

    /// CSR offsets of the vertex fans: `vertex_triangles(v)` is
    /// `fan_triangles()[fan_offsets()[v]..fan_offsets()[v + 1]]`.
    pub fn fan_offsets(&self) -> &[u32] {
        &self.fan_offsets
    }

    /// All vertex fans, concatenated in vertex order (see [`Adjacency::fan_offsets`]).
    pub fn fan_triangles(&self) -> &[u32] {
        &self.fan_triangles
    }

    /// CSR offsets of the one-rings: `vertex_neighbors(v)` is
    /// `ring_vertices()[ring_offsets()[v]..ring_offsets()[v + 1]]`, and likewise for
    /// `ring_edges()`.
    pub fn ring_offsets(&self) -> &[u32] {
        &self.ring_offsets
    }

    /// All one-rings, concatenated in vertex order (see [`Adjacency::ring_offsets`]).
    pub fn ring_vertices(&self) -> &[u32] {
        &self.ring_vertices
    }

    /// The edges matching [`Adjacency::ring_vertices`] entry by entry.
    pub fn ring_edges(&self) -> &[u32] {
        &self.ring_edges
    }
}

impl Default for Adjacency {
    /// The adjacency of an empty mesh: a buffer for [`Adjacency::rebuild`].
    fn default() -> Self {
        Self {
            edges: Vec::new(),
            edge_triangles: Vec::new(),
            triangle_edges: Vec::new(),
            triangle_neighbors: Vec::new(),
            fan_offsets: vec![0],
            fan_triangles: Vec::new(),
            ring_offsets: vec![0],
            ring_vertices: Vec::new(),
            ring_edges: Vec::new(),
            boundary_edge_count: 0,
        }
    }
}

fn some_unless_none(index: u32) -> Option<u32> {
    (index != Adjacency::NONE).then_some(index)
}

/// CSR offsets of the corners of each vertex, after checking indices and repeated corners.
fn count_corners(
    triangles: &[[u32; 3]],
    vertex_count: usize,
    offsets: &mut Vec<u32>,
) -> Result<(), MeshError> {
    offsets.clear();
    offsets.resize(vertex_count + 1, 0);
    for (t, tri) in triangles.iter().enumerate() {
        if let Some(&vertex) = tri.iter().find(|&&v| v as usize >= vertex_count) {
            return Err(MeshError::IndexOutOfRange {
                triangle: t,
                vertex,
                vertex_count,
            });
        }
        let [a, b, c] = *tri;
        if a == b || b == c || c == a {
            return Err(MeshError::DegenerateTriangle { triangle: t });
        }
        for &v in tri {
            offsets[v as usize + 1] += 1;
        }
    }
    for v in 0..vertex_count {
        offsets[v + 1] += offsets[v];
    }
    Ok(())
}

/// The corners (`3 t + k`) of each vertex, in increasing triangle order.
fn scatter_corners(triangles: &[[u32; 3]], offsets: &[u32], corners: &mut Vec<u32>) {
    let mut fill: Vec<u32> = offsets[..offsets.len() - 1].to_vec();
    corners.clear();
    corners.resize(3 * triangles.len(), 0);
    for (t, tri) in triangles.iter().enumerate() {
        for (k, &v) in tri.iter().enumerate() {
            let slot = &mut fill[v as usize];
            corners[*slot as usize] = (3 * t + k) as u32;
            *slot += 1;
        }
    }
}

/// One triangle seen from a vertex `a`: the other end `b` of one of its two edges at `a`.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
struct EdgeSide {
    other: u32,
    corner: u32,
    /// The triangle traverses the edge from `a` to `other`.
    leaving: bool,
}

/// Numbers the edges in lexicographic order and checks each is shared by at most two
/// triangles of opposite directions; fills the edge tables of `out` from its corners.
fn build_edges(triangles: &[[u32; 3]], out: &mut Adjacency) -> Result<(), MeshError> {
    let none = Adjacency::NONE;
    let offsets = &out.fan_offsets;
    let corners = &out.fan_triangles;
    let edges = &mut out.edges;
    let edge_triangles = &mut out.edge_triangles;
    edges.clear();
    edge_triangles.clear();
    // A closed surface has 3/2 edges per triangle; a boundary adds a few.
    edges.reserve(3 * triangles.len() / 2 + 16);
    edge_triangles.reserve(3 * triangles.len() / 2 + 16);
    let triangle_edges = &mut out.triangle_edges;
    triangle_edges.clear();
    triangle_edges.resize(triangles.len(), [none; 3]);
    let mut sides: Vec<EdgeSide> = Vec::with_capacity(32);
    for a in 0..offsets.len() - 1 {
        sides.clear();
        for &corner in &corners[offsets[a] as usize..offsets[a + 1] as usize] {
            let (t, k) = ((corner / 3) as usize, (corner % 3) as usize);
            let tri = triangles[t];
            sides.push(EdgeSide {
                other: tri[(k + 1) % 3],
                corner,
                leaving: true,
            });
            sides.push(EdgeSide {
                other: tri[(k + 2) % 3],
                corner,
                leaving: false,
            });
        }
        sides.sort_unstable();
        let a = a as u32;
        for group in sides.chunk_by(|x, y| x.other == y.other) {
            let b = group[0].other;
            if b < a {
                // Already numbered (and checked) from vertex b.
                continue;
            }
            if group.len() > 2 {
                return Err(MeshError::NonManifoldEdge {
                    a,
                    b,
                    triangles: [0, 1, 2].map(|i| (group[i].corner / 3) as usize),
                });
            }
            let mut forward = none;
            let mut backward = none;
            for side in group {
                let t = side.corner / 3;
                let slot = if side.leaving {
                    &mut forward
                } else {
                    &mut backward
                };
                if *slot != none {
                    let (from, to) = if side.leaving { (a, b) } else { (b, a) };
                    return Err(MeshError::InconsistentOrientation {
                        a: from,
                        b: to,
                        first: *slot as usize,
                        second: t as usize,
                    });
                }
                *slot = t;
                let k = (side.corner % 3) as usize;
                // Leaving a: local edge k; arriving at a: the edge before corner k.
                let local_edge = if side.leaving { k } else { (k + 2) % 3 };
                triangle_edges[t as usize][local_edge] = edges.len() as u32;
            }
            edges.push([a, b]);
            edge_triangles.push([forward, backward]);
        }
    }
    Ok(())
}

fn neighbors_across_edges(
    triangle_edges: &[[u32; 3]],
    edge_triangles: &[[u32; 2]],
    neighbors: &mut Vec<[u32; 3]>,
) {
    neighbors.clear();
    neighbors.extend(triangle_edges.iter().enumerate().map(|(t, local)| {
        local.map(|e| {
            let [first, second] = edge_triangles[e as usize];
            if first == t as u32 { second } else { first }
        })
    }));
}

/// Orders each vertex's triangles into one fan by walking across the edges at the vertex,
/// overwriting the corners in `out.fan_triangles` with the fan's triangles, and fills the
/// one-rings.
fn build_fans(triangles: &[[u32; 3]], out: &mut Adjacency) -> Result<(), MeshError> {
    let none = Adjacency::NONE;
    let vertex_count = out.fan_offsets.len() - 1;
    let triangle_edges = &out.triangle_edges;
    let triangle_neighbors = &out.triangle_neighbors;
    let fan_slots = &mut out.fan_triangles;
    let ring_offsets = &mut out.ring_offsets;
    let ring_vertices = &mut out.ring_vertices;
    let ring_edges = &mut out.ring_edges;
    ring_offsets.clear();
    ring_offsets.reserve(vertex_count + 1);
    ring_offsets.push(0);
    ring_vertices.clear();
    ring_vertices.reserve(fan_slots.len());
    ring_edges.clear();
    ring_edges.reserve(fan_slots.len());
    let mut own: Vec<u32> = Vec::with_capacity(32);
    for v in 0..vertex_count {
        let range = out.fan_offsets[v] as usize..out.fan_offsets[v + 1] as usize;
        own.clear();
        own.extend_from_slice(&fan_slots[range.clone()]);
        let fan = &mut fan_slots[range];
        if let Some(&first) = own.first() {
            // An open fan starts where the edge leaving v has no triangle before it.
            let start = own
                .iter()
                .copied()
                .find(|&c| triangle_neighbors[(c / 3) as usize][(c % 3) as usize] == none)
                .unwrap_or(first);
            let start_triangle = start / 3;
            let (mut t, mut k) = (start_triangle as usize, (start % 3) as usize);
            let mut visited = 0;
            loop {
                let tri = triangles[t];
                fan[visited] = t as u32;
                ring_vertices.push(tri[(k + 1) % 3]);
                ring_edges.push(triangle_edges[t][k]);
                visited += 1;
                let arriving = (k + 2) % 3;
                let next = triangle_neighbors[t][arriving];
                if next == none {
                    ring_vertices.push(tri[arriving]);
                    ring_edges.push(triangle_edges[t][arriving]);
                    break;
                }
                if next == start_triangle || visited >= own.len() {
                    break;
                }
                t = next as usize;
                match triangles[t].iter().position(|&w| w as usize == v) {
                    Some(position) => k = position,
                    None => return Err(MeshError::NonManifoldVertex { vertex: v }),
                }
            }
            if visited != own.len() {
                return Err(MeshError::NonManifoldVertex { vertex: v });
            }
        }
        ring_offsets.push(ring_vertices.len() as u32);
    }
    Ok(())
}
