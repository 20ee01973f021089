//! The diagram stored: every piece with its labelled vertices, indexed per seed (what the
//! volume stage and the conformation checks read).

use rayon::prelude::*;

use crate::clip::{FIRST_EDGE_CODE, is_edge};
use crate::diagram::RestrictedVoronoi;
use crate::piece::{EdgeSupport, VertexLabel, chart_cross, edge_of_code};
use crate::{Point, Surface};

/// A stored polygon vertex: barycentric coordinates in its triangle and the two lines it lies
/// on (incoming and outgoing polygon edge), each a triangle line code or a seed input index.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct StoredVertex {
    pub(crate) lam: [f64; 3],
    pub(crate) lin: u32,
    pub(crate) lout: u32,
}

/// One stored piece.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct StoredPiece {
    pub(crate) triangle: u32,
    pub(crate) seed: u32,
    pub(crate) first: u32,
    pub(crate) count: u32,
}

/// Every piece of a restricted Voronoi diagram, in triangle order, with a per-seed index.
/// Built by [`RestrictedVoronoi::diagram`].
pub struct Diagram<'s, const D: usize> {
    surface: &'s Surface<D>,
    seeds: Vec<Point<D>>,
    pub(crate) pieces: Vec<StoredPiece>,
    pub(crate) vertices: Vec<StoredVertex>,
    /// Piece indices grouped by seed (seed order, then triangle order).
    by_seed: Vec<u32>,
    seed_offsets: Vec<u32>,
}

impl<'s, const D: usize> RestrictedVoronoi<'s, D> {
    /// Computes and stores every piece (memory: about 100 bytes per piece).
    pub fn diagram(&self) -> Diagram<'s, D> {
        // Room for a block's pieces from the start (growing by doubling copies each list
        // about once more): about three pieces per triangle, of about five vertices.
        let pieces_per_block = 3 * self.block_triangles();
        let blocks: Vec<(Vec<StoredPiece>, Vec<StoredVertex>)> = (0..self.block_count())
            .into_par_iter()
            .map_init(crate::clip::Clipper::<D>::new, |clipper, b| {
                let mut pieces = Vec::with_capacity(pieces_per_block);
                let mut vertices = Vec::with_capacity(5 * pieces_per_block);
                self.visit_block(b, clipper, |p| {
                    pieces.push(StoredPiece {
                        triangle: p.tri.index,
                        seed: p.seed,
                        first: vertices.len() as u32,
                        count: p.verts.len() as u32,
                    });
                    let code = |l: u32| {
                        let c = p.lines[l as usize].code;
                        if is_edge(c) {
                            c
                        } else {
                            p.original[c as usize]
                        }
                    };
                    vertices.extend(p.verts.iter().map(|v| StoredVertex {
                        lam: v.lam,
                        lin: code(v.lin),
                        lout: code(v.lout),
                    }));
                });
                (pieces, vertices)
            })
            .collect();
        let mut pieces = Vec::with_capacity(blocks.iter().map(|b| b.0.len()).sum());
        let mut vertices = Vec::with_capacity(blocks.iter().map(|b| b.1.len()).sum());
        for (bp, bv) in blocks {
            let offset = vertices.len() as u32;
            pieces.extend(bp.into_iter().map(|mut p| {
                p.first += offset;
                p
            }));
            vertices.extend(bv);
        }
        let n = self.seeds().len();
        let mut seed_offsets = vec![0u32; n + 1];
        for p in &pieces {
            seed_offsets[p.seed as usize + 1] += 1;
        }
        for s in 0..n {
            seed_offsets[s + 1] += seed_offsets[s];
        }
        let mut fill = seed_offsets.clone();
        let mut by_seed = vec![0u32; pieces.len()];
        for (k, p) in pieces.iter().enumerate() {
            let slot = &mut fill[p.seed as usize];
            by_seed[*slot as usize] = k as u32;
            *slot += 1;
        }
        Diagram {
            surface: self.surface(),
            seeds: self.seeds().to_vec(),
            pieces,
            vertices,
            by_seed,
            seed_offsets,
        }
    }
}

impl<'s, const D: usize> Diagram<'s, D> {
    /// The surface.
    pub fn surface(&self) -> &'s Surface<D> {
        self.surface
    }

    /// The seeds (input order).
    pub fn seeds(&self) -> &[Point<D>] {
        &self.seeds
    }

    /// Number of pieces.
    pub fn piece_count(&self) -> usize {
        self.pieces.len()
    }

    /// Piece `k` (pieces are numbered in triangle order).
    pub fn piece(&self, k: usize) -> PieceView<'_, D> {
        PieceView {
            diagram: self,
            index: k,
        }
    }

    /// All pieces, in triangle order.
    pub fn pieces(&self) -> impl Iterator<Item = PieceView<'_, D>> + '_ {
        (0..self.pieces.len()).map(|k| self.piece(k))
    }

    /// The pieces of seed `seed`'s cell, in triangle order.
    pub fn pieces_of_seed(&self, seed: usize) -> impl Iterator<Item = PieceView<'_, D>> + '_ {
        let range = self.seed_offsets[seed] as usize..self.seed_offsets[seed + 1] as usize;
        self.by_seed[range].iter().map(|&k| self.piece(k as usize))
    }
}

/// A stored piece: the polygon where one seed's cell meets one triangle (see
/// [`crate::Piece`] for the conventions).
#[derive(Clone, Copy)]
pub struct PieceView<'d, const D: usize> {
    diagram: &'d Diagram<'d, D>,
    index: usize,
}

impl<'d, const D: usize> PieceView<'d, D> {
    fn stored(&self) -> &'d StoredPiece {
        &self.diagram.pieces[self.index]
    }

    fn vertex(&self, k: usize) -> &'d StoredVertex {
        let p = self.stored();
        &self.diagram.vertices[p.first as usize + k]
    }

    /// Index of this piece in the diagram.
    pub fn index(&self) -> usize {
        self.index
    }

    /// The triangle index.
    pub fn triangle(&self) -> usize {
        self.stored().triangle as usize
    }

    /// The seed (input index).
    pub fn seed(&self) -> usize {
        self.stored().seed as usize
    }

    /// Number of polygon vertices.
    pub fn len(&self) -> usize {
        self.stored().count as usize
    }

    /// Always false (pieces have at least three vertices).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Barycentric coordinates of vertex `k` in the triangle.
    pub fn barycentric(&self, k: usize) -> [f64; 3] {
        self.vertex(k).lam
    }

    /// Position of vertex `k` in `R^D`.
    pub fn point(&self, k: usize) -> Point<D> {
        let lam = self.vertex(k).lam;
        let surface = self.diagram.surface;
        let [a, b, c] = surface.triangles()[self.triangle()].map(|v| &surface.points()[v as usize]);
        std::array::from_fn(|d| lam[0] * a[d] + lam[1] * b[d] + lam[2] * c[d])
    }

    /// Symbolic label of vertex `k`.
    pub fn label(&self, k: usize) -> VertexLabel {
        let v = self.vertex(k);
        let tri = self.diagram.surface.triangles()[self.triangle()];
        label_of(v.lin, v.lout, tri)
    }

    /// What the polygon edge from vertex `k` to vertex `k + 1` (cyclically) lies on.
    pub fn edge_support(&self, k: usize) -> EdgeSupport {
        let c = self.vertex(k).lout;
        if is_edge(c) {
            EdgeSupport::TriangleEdge(edge_of_code(c))
        } else {
            EdgeSupport::Bisector(c)
        }
    }

    /// Area in `R^D`.
    pub fn area(&self) -> f64 {
        let o = self.vertex(0).lam;
        let twice: f64 = (1..self.len().saturating_sub(1))
            .map(|k| chart_cross(o, self.vertex(k).lam, self.vertex(k + 1).lam))
            .sum();
        twice * self.diagram.surface.triangle_area(self.triangle())
    }
}

/// The label of a vertex on lines `a` (incoming) and `b` (outgoing), in global codes.
pub(crate) fn label_of(a: u32, b: u32, tri: [u32; 3]) -> VertexLabel {
    match (is_edge(a), is_edge(b)) {
        (true, true) => {
            let corner = (3 - (a - FIRST_EDGE_CODE) - (b - FIRST_EDGE_CODE)) as u8;
            VertexLabel::Corner {
                corner,
                vertex: tri[corner as usize],
            }
        }
        (true, false) => VertexLabel::EdgeBisector {
            edge: edge_of_code(a),
            neighbour: b,
        },
        (false, true) => VertexLabel::EdgeBisector {
            edge: edge_of_code(b),
            neighbour: a,
        },
        (false, false) => VertexLabel::TriplePoint { neighbours: [a, b] },
    }
}
