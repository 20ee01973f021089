//! The diagram stored: every piece with its labelled vertices, indexed per seed (what the
//! volume stage and the conformation checks read).

use std::borrow::Cow;

use rayon::prelude::*;

use crate::clip::{FIRST_EDGE_CODE, Line, Tri, Vert, is_edge};
use crate::diagram::{BLOCK_TRIANGLES, PieceBlocks, RestrictedVoronoi};
use crate::piece::{EdgeSupport, Piece, VertexLabel, chart_cross, edge_of_code};
use crate::{Point, Surface, VoronoiSeeds};

/// A stored polygon vertex: barycentric coordinates in its triangle and the two lines it lies
/// on (incoming and outgoing polygon edge), each a triangle line code or a seed input index.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct StoredVertex {
    pub(crate) lam: [f64; 3],
    pub(crate) lin: u32,
    pub(crate) lout: u32,
}

/// One stored piece; its vertices are `count` from `first` in its block's list.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct StoredPiece {
    pub(crate) triangle: u32,
    pub(crate) seed: u32,
    pub(crate) first: u32,
    pub(crate) count: u32,
}

/// Every piece of a restricted Voronoi diagram, in triangle order, with a per-seed index.
/// Built by [`RestrictedVoronoi::diagram`], which borrows the surface;
/// [`Diagram::into_owned`] copies it in, so that the diagram can outlive it (a later stage
/// reads the pieces again with [`PieceBlocks`] instead of computing them).
pub struct Diagram<'s, const D: usize> {
    surface: Cow<'s, Surface<D>>,
    seeds: Vec<Point<D>>,
    pub(crate) pieces: Vec<StoredPiece>,
    /// The pieces' vertices, one list per block of [`BLOCK_TRIANGLES`] triangles, as the
    /// traversal wrote them (joined into one, megabytes were copied to fresh pages).
    block_vertices: Vec<Vec<StoredVertex>>,
    /// Piece indices grouped by seed (seed order, then triangle order).
    by_seed: Vec<u32>,
    seed_offsets: Vec<u32>,
}

impl<'s, const D: usize> RestrictedVoronoi<'s, D> {
    /// Computes and stores every piece (memory: about 100 bytes per piece).
    pub fn diagram(&self) -> Diagram<'s, D> {
        self.stored_on(self.surface())
    }

    /// [`Self::diagram`], borrowing `surface` (this diagram's own) for its own lifetime, so
    /// that the result does not borrow the seeds.
    fn stored_on<'t>(&self, surface: &'t Surface<D>) -> Diagram<'t, D> {
        debug_assert!(std::ptr::eq(surface, self.surface()));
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
        let mut block_vertices = Vec::with_capacity(blocks.len());
        for (bp, bv) in blocks {
            pieces.extend(bp);
            block_vertices.push(bv);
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
            surface: Cow::Borrowed(surface),
            seeds: self.seeds().to_vec(),
            pieces,
            block_vertices,
            by_seed,
            seed_offsets,
        }
    }
}

impl<const D: usize> std::fmt::Debug for Diagram<'_, D> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Diagram")
            .field("seeds", &self.seeds.len())
            .field("triangles", &self.surface.triangle_count())
            .field("pieces", &self.pieces.len())
            .finish()
    }
}

impl<'s, const D: usize> Diagram<'s, D> {
    /// The stored diagram of prepared `seeds` on `surface`: that of
    /// `RestrictedVoronoi::with_seeds(surface, seeds).diagram()`, borrowing only the surface.
    pub fn of_prepared(surface: &'s Surface<D>, seeds: &VoronoiSeeds<D>) -> Self {
        RestrictedVoronoi::with_seeds(surface, seeds).stored_on(surface)
    }
}

impl<const D: usize> Diagram<'_, D> {
    /// The vertices of stored piece `p`.
    #[inline]
    pub(crate) fn vertices_of(&self, p: &StoredPiece) -> &[StoredVertex] {
        let block = &self.block_vertices[p.triangle as usize / BLOCK_TRIANGLES];
        &block[p.first as usize..(p.first + p.count) as usize]
    }

    /// The surface.
    pub fn surface(&self) -> &Surface<D> {
        &self.surface
    }

    /// The diagram with its own copy of the surface (none made if it has one already).
    pub fn into_owned(self) -> Diagram<'static, D> {
        Diagram {
            surface: Cow::Owned(self.surface.into_owned()),
            seeds: self.seeds,
            pieces: self.pieces,
            block_vertices: self.block_vertices,
            by_seed: self.by_seed,
            seed_offsets: self.seed_offsets,
        }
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

/// The stored pieces handed out again in the kernel's blocks and order, each as the kernel
/// handed it: the same coordinates, lines and labels, so an integrator gives the same bits.
impl<const D: usize> PieceBlocks<D> for Diagram<'_, D> {
    fn block_triangles(&self) -> usize {
        BLOCK_TRIANGLES.min(self.surface.triangle_count())
    }

    fn fold_blocks<A, F, V>(&self, init: F, fold: V) -> Vec<A>
    where
        A: Send,
        F: Fn() -> A + Sync + Send,
        V: Fn(&mut A, &Piece<'_, D>) + Sync + Send,
    {
        let surface: &Surface<D> = &self.surface;
        let blocks = surface.triangle_count().div_ceil(BLOCK_TRIANGLES);
        // Stored codes are input indices already: the pieces map them through the identity.
        let identity: Vec<u32> = (0..self.seeds.len() as u32).collect();
        (0..blocks)
            .into_par_iter()
            .map_init(
                || (Vec::<Vert>::new(), Vec::<Line>::new()),
                |(verts, lines), b| {
                    let first = self
                        .pieces
                        .partition_point(|p| (p.triangle as usize) < b * BLOCK_TRIANGLES);
                    let last = self
                        .pieces
                        .partition_point(|p| (p.triangle as usize) < (b + 1) * BLOCK_TRIANGLES);
                    let mut acc = init();
                    for stored in &self.pieces[first..last] {
                        let tri = Tri::new(surface, stored.triangle as usize);
                        // The edges at lines 0, 1 and 2, as the clipper has them (a whole
                        // triangle is the piece whose vertices lie on those only).
                        lines.clear();
                        lines.extend((0..3).map(|m| Line::code_only(FIRST_EDGE_CODE + m)));
                        let mut line_of = |code: u32| {
                            if is_edge(code) {
                                code - FIRST_EDGE_CODE
                            } else {
                                lines.push(Line::code_only(code));
                                lines.len() as u32 - 1
                            }
                        };
                        verts.clear();
                        for v in self.vertices_of(stored) {
                            let (lin, lout) = (line_of(v.lin), line_of(v.lout));
                            verts.push(Vert::replayed(v.lam, lin, lout));
                        }
                        fold(
                            &mut acc,
                            &Piece {
                                tri: &tri,
                                seed: stored.seed,
                                seed_point: &self.seeds[stored.seed as usize],
                                verts,
                                lines,
                                original: &identity,
                            },
                        );
                    }
                    acc
                },
            )
            .collect()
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
        &self.diagram.vertices_of(p)[k]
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
        let surface = &self.diagram.surface;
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
