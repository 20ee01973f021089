//! A reference for the kernel's combinatorics: the same facts computed globally over the
//! whole diagram (one sort of seed-tagged keys), from the public piece API only.
#![allow(dead_code)]
#![allow(clippy::needless_range_loop)]

use meniscus_rvd::{CellComponent, Diagram, DualTriangle, EdgeSupport, VertexLabel, VoronoiEdge};

/// Connected components of an undirected graph, found by breadth-first search once every
/// edge is known (the kernel uses union–find): each vertex is labelled with the smallest
/// vertex of its component.
struct Graph {
    edges: Vec<(u32, u32)>,
    n: usize,
    labels: Option<Vec<u32>>,
}

impl Graph {
    fn new(n: usize) -> Self {
        Self {
            edges: Vec::new(),
            n,
            labels: None,
        }
    }

    fn union(&mut self, a: u32, b: u32) {
        self.edges.push((a, b));
        self.labels = None;
    }

    fn find(&mut self, x: u32) -> u32 {
        if self.labels.is_none() {
            let mut adjacent = vec![Vec::new(); self.n];
            for &(a, b) in &self.edges {
                adjacent[a as usize].push(b);
                adjacent[b as usize].push(a);
            }
            let mut labels = vec![u32::MAX; self.n];
            for start in 0..self.n {
                if labels[start] != u32::MAX {
                    continue;
                }
                labels[start] = start as u32;
                let mut queue = std::collections::VecDeque::from([start as u32]);
                while let Some(v) = queue.pop_front() {
                    for &w in &adjacent[v as usize] {
                        if labels[w as usize] == u32::MAX {
                            labels[w as usize] = start as u32;
                            queue.push_back(w);
                        }
                    }
                }
            }
            self.labels = Some(labels);
        }
        self.labels.as_ref().expect("computed above")[x as usize]
    }
}

/// A global vertex key: `[kind, seed, a, b, c]` with kind 0 = corner `[v]`, 1 = edge point
/// `[va, vb, j]` (mesh edge by sorted vertex indices), 2 = triple point `[triangle, j, k]`.
type VertexKey = [u32; 5];

fn vertex_key(seed: u32, triangle: u32, tri: [u32; 3], label: VertexLabel) -> VertexKey {
    match label {
        VertexLabel::Corner { vertex, .. } => [0, seed, vertex, 0, 0],
        VertexLabel::EdgeBisector { edge, neighbour } => {
            let (a, b) = mesh_edge(tri, edge);
            [1, seed, a, b, neighbour]
        }
        VertexLabel::TriplePoint { neighbours: [j, k] } => [2, seed, triangle, j, k],
    }
}

fn mesh_edge(tri: [u32; 3], edge: u8) -> (u32, u32) {
    let a = tri[edge as usize];
    let b = tri[(edge as usize + 1) % 3];
    (a.min(b), a.max(b))
}

/// The combinatorics of `diagram` computed globally: every key carries its seed and one sort
/// over the whole diagram groups them (the kernel works seed by seed instead). Components in
/// seed order (each seed's in order of first piece), edges by seed pair, dual triangles by
/// (triangle, seeds).
pub fn reference_combinatorics<const D: usize>(
    diagram: &Diagram<'_, D>,
) -> (
    Vec<CellComponent<D>>,
    Vec<VoronoiEdge>,
    Vec<DualTriangle<D>>,
) {
    {
        let this = diagram;
        let surface = this.surface();
        let triangles = surface.triangles();
        let n_pieces = this.piece_count();
        let mut pieces_uf = Graph::new(n_pieces);

        // Connectivity keys of pieces: (seed, a, b) for a stretch of mesh edge (a, b), and
        // (seed, v, u32::MAX) for a corner vertex.
        let mut links: Vec<([u32; 3], u32)> = Vec::new();
        let mut stretches: Vec<([u32; 3], VertexKey, VertexKey, u32)> = Vec::new();
        let mut boundary_edges: Vec<(VertexKey, VertexKey, u32)> = Vec::new();
        let mut vertex_keys: Vec<(VertexKey, u32)> = Vec::new();
        let mut bisector_edges = vec![0i64; n_pieces];
        let mut segments: Vec<([u32; 2], VertexKey, VertexKey)> = Vec::new();
        let mut dual_triangles = Vec::new();
        for piece in this.pieces() {
            let k = piece.index() as u32;
            let seed = piece.seed() as u32;
            let t = piece.triangle() as u32;
            let tri = triangles[t as usize];
            let n = piece.len();
            for v in 0..n {
                let label = piece.label(v);
                let key = vertex_key(seed, t, tri, label);
                vertex_keys.push((key, k));
                match label {
                    VertexLabel::Corner { vertex, .. } => links.push(([seed, vertex, u32::MAX], k)),
                    VertexLabel::TriplePoint { neighbours: [j, l] } if seed < j && seed < l => {
                        dual_triangles.push(DualTriangle {
                            seeds: [seed, j, l],
                            triangle: t,
                            point: piece.point(v),
                        });
                    }
                    _ => {}
                }
                let next = vertex_key(seed, t, tri, piece.label((v + 1) % n));
                match piece.edge_support(v) {
                    EdgeSupport::TriangleEdge(e) => {
                        let (a, b) = mesh_edge(tri, e);
                        links.push(([seed, a, b], k));
                        stretches.push(([seed, a, b], key, next, k));
                    }
                    EdgeSupport::Bisector(j) => {
                        bisector_edges[k as usize] += 1;
                        boundary_edges.push((key, next, k));
                        if seed < j {
                            segments.push(([seed, j], key, next));
                        }
                    }
                }
            }
        }
        links.sort_unstable();
        for w in links.windows(2) {
            if w[0].0 == w[1].0 {
                pieces_uf.union(w[0].1, w[1].1);
            }
        }
        // Mesh-edge stretches held by a single piece are surface boundary: part of the
        // cell's boundary too.
        stretches.sort_unstable_by_key(|s| s.0);
        let mut g = 0;
        while g < stretches.len() {
            let mut h = g + 1;
            while h < stretches.len() && stretches[h].0 == stretches[g].0 {
                h += 1;
            }
            if h == g + 1 {
                let (_, a, b, k) = stretches[g];
                boundary_edges.push((a, b, k));
            }
            g = h;
        }

        // Components: group pieces by root, order by (seed, first piece).
        let roots: Vec<u32> = (0..n_pieces as u32).map(|k| pieces_uf.find(k)).collect();
        let mut comp_of_root = vec![u32::MAX; n_pieces];
        let mut order: Vec<u32> = (0..n_pieces as u32)
            .filter(|&k| roots[k as usize] == k)
            .collect();
        order.sort_unstable_by_key(|&r| (this.piece(r as usize).seed(), r));
        for (c, &r) in order.iter().enumerate() {
            comp_of_root[r as usize] = c as u32;
        }
        let comp = |k: u32| comp_of_root[roots[k as usize] as usize] as usize;
        let mut components: Vec<CellComponent<D>> = order
            .iter()
            .map(|&r| CellComponent {
                seed: this.piece(r as usize).seed() as u32,
                area: 0.0,
                centroid: [0.0; D],
                pieces: 0,
                euler_characteristic: 0,
                boundary_loops: 0,
            })
            .collect();
        for piece in this.pieces() {
            let c = &mut components[comp(piece.index() as u32)];
            c.pieces += 1;
            c.euler_characteristic += 1 - bisector_edges[piece.index()];
            let p0 = piece.point(0);
            for v in 1..piece.len().saturating_sub(1) {
                let (p1, p2) = (piece.point(v), piece.point(v + 1));
                // From positions (the kernel uses the barycentric chart).
                let area = super::tri_area(&p0, &p1, &p2);
                c.area += area;
                for d in 0..D {
                    c.centroid[d] += area * (p0[d] + p1[d] + p2[d]) / 3.0;
                }
            }
        }
        for c in &mut components {
            if c.area > 0.0 {
                for d in 0..D {
                    c.centroid[d] /= c.area;
                }
            } else {
                c.centroid = this.seeds()[c.seed as usize];
            }
        }
        // Distinct mesh-edge stretches are edges, distinct vertices are vertices.
        let mut g = 0;
        while g < links.len() {
            let key = links[g].0;
            let mut h = g + 1;
            while h < links.len() && links[h].0 == key {
                h += 1;
            }
            if key[2] != u32::MAX {
                components[comp(links[g].1)].euler_characteristic -= 1;
            }
            g = h;
        }
        vertex_keys.sort_unstable();
        vertex_keys.dedup_by(|a, b| a.0 == b.0);
        for &(_, k) in &vertex_keys {
            components[comp(k)].euler_characteristic += 1;
        }

        // Boundary loops: connected components of the boundary graph, per cell component.
        let id = |key: &VertexKey| -> Option<u32> {
            vertex_keys
                .binary_search_by(|probe| probe.0.cmp(key))
                .ok()
                .map(|i| i as u32)
        };
        let mut boundary_uf = Graph::new(vertex_keys.len());
        let mut on_boundary = vec![false; vertex_keys.len()];
        for (a, b, _) in &boundary_edges {
            if let (Some(a), Some(b)) = (id(a), id(b)) {
                boundary_uf.union(a, b);
                on_boundary[a as usize] = true;
                on_boundary[b as usize] = true;
            }
        }
        for v in 0..vertex_keys.len() as u32 {
            if on_boundary[v as usize] && boundary_uf.find(v) == v {
                components[comp(vertex_keys[v as usize].1)].boundary_loops += 1;
            }
        }

        // Voronoi arcs: segments of a pair continue through shared edge–bisector points.
        segments.sort_unstable_by_key(|s| s.0);
        let mut edges = Vec::new();
        let mut g = 0;
        while g < segments.len() {
            let pair = segments[g].0;
            let mut h = g + 1;
            while h < segments.len() && segments[h].0 == pair {
                h += 1;
            }
            edges.push(arcs_of(pair, &segments[g..h]));
            g = h;
        }

        dual_triangles.sort_unstable_by_key(|t: &DualTriangle<D>| (t.triangle, t.seeds));
        (components, edges, dual_triangles)
    }
}

/// Arcs of one seed pair from its segments `(pair, start, end)`.
fn arcs_of(pair: [u32; 2], segments: &[([u32; 2], VertexKey, VertexKey)]) -> VoronoiEdge {
    let mut ends: Vec<(VertexKey, u32)> = Vec::with_capacity(2 * segments.len());
    for (k, s) in segments.iter().enumerate() {
        ends.push((s.1, k as u32));
        ends.push((s.2, k as u32));
    }
    ends.sort_unstable();
    let mut uf = Graph::new(segments.len());
    let mut open = vec![false; segments.len()];
    let mut g = 0;
    while g < ends.len() {
        let mut h = g + 1;
        while h < ends.len() && ends[h].0 == ends[g].0 {
            h += 1;
        }
        // A triple point, or an edge point seen once (surface boundary), ends an arc.
        if ends[g].0[0] == 2 || h == g + 1 {
            for e in &ends[g..h] {
                open[e.1 as usize] = true;
            }
        }
        for w in g + 1..h {
            uf.union(ends[g].1, ends[w].1);
        }
        g = h;
    }
    let mut arcs = 0;
    let mut arc_open = vec![false; segments.len()];
    for k in 0..segments.len() as u32 {
        let r = uf.find(k);
        arc_open[r as usize] |= open[k as usize];
    }
    let mut closed = 0;
    for k in 0..segments.len() as u32 {
        if uf.find(k) == k {
            arcs += 1;
            if !arc_open[k as usize] {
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
