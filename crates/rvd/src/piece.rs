//! A piece of the diagram: the convex polygon where one seed's cell meets one triangle, with
//! the symbolic label of every vertex.

use crate::Point;
use crate::clip::{FIRST_EDGE_CODE, Line, Tri, Vert, is_edge};

/// What defines a polygon vertex. Triangle edges are numbered so that edge `e` joins corners
/// `e` and `(e + 1) % 3`; seeds are given by their input index.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum VertexLabel {
    /// Corner `corner` (0, 1, 2) of the triangle, which is surface vertex `vertex`.
    Corner {
        /// Corner of the triangle.
        corner: u8,
        /// Surface vertex index.
        vertex: u32,
    },
    /// The point of triangle edge `edge` on the bisector of the piece's seed and `neighbour`.
    EdgeBisector {
        /// Edge of the triangle.
        edge: u8,
        /// The other seed.
        neighbour: u32,
    },
    /// The point where the bisectors with `neighbours[0]` (the polygon edge arriving at this
    /// vertex) and `neighbours[1]` (the edge leaving it) meet: the cells of the piece's seed
    /// `i`, `neighbours[0]` and `neighbours[1]` meet here, and `(i, n0, n1)` turns
    /// counter-clockwise with the triangle's orientation (the dual triangle, oriented like
    /// the surface).
    TriplePoint {
        /// The two other seeds, in counter-clockwise order after the piece's seed.
        neighbours: [u32; 2],
    },
}

/// What a polygon edge lies on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EdgeSupport {
    /// On edge `e` of the triangle (joining corners `e` and `(e + 1) % 3`).
    TriangleEdge(u8),
    /// On the bisector of the piece's seed and this seed (input index): across it is the
    /// neighbouring cell.
    Bisector(u32),
}

/// The polygon where the restricted cell of one seed meets one triangle, as the kernel
/// hands it to integrators and visitors. Vertices run counter-clockwise with the triangle's
/// orientation (corners 0 → 1 → 2).
pub struct Piece<'a, const D: usize> {
    pub(crate) tri: &'a Tri<'a, D>,
    pub(crate) seed: u32,
    pub(crate) seed_point: &'a Point<D>,
    pub(crate) verts: &'a [Vert],
    pub(crate) lines: &'a [Line],
    pub(crate) original: &'a [u32],
}

impl<'a, const D: usize> Piece<'a, D> {
    /// The triangle index.
    pub fn triangle(&self) -> usize {
        self.tri.index as usize
    }

    /// The seed (input index) whose cell this is.
    pub fn seed(&self) -> usize {
        self.seed as usize
    }

    /// The seed's position.
    pub fn seed_point(&self) -> &Point<D> {
        self.seed_point
    }

    /// The triangle's corners.
    pub fn corners(&self) -> [&Point<D>; 3] {
        self.tri.corners
    }

    /// The triangle's surface vertex indices.
    pub fn corner_vertices(&self) -> [u32; 3] {
        self.tri.vertices
    }

    /// Area of the whole triangle in `R^D`.
    pub fn triangle_area(&self) -> f64 {
        self.tri.area
    }

    /// Number of polygon vertices (at least 3).
    pub fn len(&self) -> usize {
        self.verts.len()
    }

    /// Always false: the kernel hands over non-empty pieces only.
    pub fn is_empty(&self) -> bool {
        self.verts.is_empty()
    }

    /// Whether the piece is the whole triangle (the cell contains it).
    pub fn is_whole_triangle(&self) -> bool {
        self.verts.len() == 3 && self.verts.iter().all(|v| v.lin < 3 && v.lout < 3)
    }

    /// Barycentric coordinates of vertex `k` with respect to the triangle's corners.
    pub fn barycentric(&self, k: usize) -> [f64; 3] {
        self.verts[k].lam
    }

    /// Position of vertex `k` in `R^D`.
    pub fn point(&self, k: usize) -> Point<D> {
        let lam = self.verts[k].lam;
        let [a, b, c] = self.tri.corners;
        let mut p = [0.0; D];
        for d in 0..D {
            p[d] = lam[0] * a[d] + lam[1] * b[d] + lam[2] * c[d];
        }
        p
    }

    /// Symbolic label of vertex `k`.
    pub fn label(&self, k: usize) -> VertexLabel {
        let v = &self.verts[k];
        let a = self.lines[v.lin as usize].code;
        let b = self.lines[v.lout as usize].code;
        match (is_edge(a), is_edge(b)) {
            (true, true) => {
                let corner = (3 - (a - FIRST_EDGE_CODE) - (b - FIRST_EDGE_CODE)) as u8;
                VertexLabel::Corner {
                    corner,
                    vertex: self.tri.vertices[corner as usize],
                }
            }
            (true, false) => VertexLabel::EdgeBisector {
                edge: edge_of_code(a),
                neighbour: self.original[b as usize],
            },
            (false, true) => VertexLabel::EdgeBisector {
                edge: edge_of_code(b),
                neighbour: self.original[a as usize],
            },
            (false, false) => VertexLabel::TriplePoint {
                neighbours: [self.original[a as usize], self.original[b as usize]],
            },
        }
    }

    /// What the polygon edge from vertex `k` to vertex `k + 1` (cyclically) lies on.
    pub fn edge_support(&self, k: usize) -> EdgeSupport {
        let code = self.lines[self.verts[k].lout as usize].code;
        if is_edge(code) {
            EdgeSupport::TriangleEdge(edge_of_code(code))
        } else {
            EdgeSupport::Bisector(self.original[code as usize])
        }
    }

    /// Area of the polygon in `R^D`.
    pub fn area(&self) -> f64 {
        let o = self.verts[0].lam;
        let mut twice = 0.0;
        for k in 1..self.verts.len().saturating_sub(1) {
            twice += chart_cross(o, self.verts[k].lam, self.verts[k + 1].lam);
        }
        twice * self.tri.area
    }

    /// The fan triangulation from vertex 0: `(corners, area)` of each sub-triangle.
    pub fn fan(&self) -> impl Iterator<Item = ([Point<D>; 3], f64)> + '_ {
        let o = self.verts[0].lam;
        let p0 = self.point(0);
        (1..self.verts.len().saturating_sub(1)).map(move |k| {
            let area = chart_cross(o, self.verts[k].lam, self.verts[k + 1].lam) * self.tri.area;
            ([p0, self.point(k), self.point(k + 1)], area)
        })
    }
}

/// Twice the signed chart area of the barycentric triangle `(a, b, c)` as a fraction of the
/// whole triangle's area (the chart is `(λ1, λ2)`, where the triangle has area 1/2).
#[inline]
pub(crate) fn chart_cross(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> f64 {
    (b[1] - a[1]) * (c[2] - a[2]) - (b[2] - a[2]) * (c[1] - a[1])
}

/// Public edge number of the line opposite corner `m`: it joins corners `m + 1` and `m + 2`.
#[inline]
pub(crate) fn edge_of_code(code: u32) -> u8 {
    (((code - FIRST_EDGE_CODE) + 1) % 3) as u8
}
