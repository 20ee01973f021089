//! The clipping kernel: the pieces of one triangle, cell by cell.
//!
//! Everything happens in the triangle's barycentric chart. For a seed `i`, the squared
//! distances `ĝ_i(v) = ‖v − p_i‖²` at the three corners `v` (f64, one formula for all) define
//! the affine function `f_ij = ĝ_j − ĝ_i` on the triangle for each neighbour `j`; the bisector
//! of `i` and `j` restricted to the triangle is its zero line, the row `(f_ij(v0), f_ij(v1),
//! f_ij(v2))`. The triangle's edges are the rows `e_0, e_1, e_2` (the edge opposite corner m is
//! `λ_m = 0`). A polygon vertex is the intersection of two such lines (its label) with
//! homogeneous barycentric coordinates `X = L1 × L2`; its side of a third line `L3` is
//! `sign(det[L1; L2; L3]) · sign(det[L1; L2; 1])`. These determinants only involve the
//! corner values `ĝ`, which are the same bits in every triangle sharing the corner, so the
//! decisions are consistent across triangles and across cells, and a fast floating-point
//! filter with an exact fallback ([`crate::exact`]) makes them exact. Ties are broken by
//! symbolic perturbation `ĝ_s ← ĝ_s + ε_s`, `ε_s` infinitesimal and dominated by the seeds of
//! larger input index (so a point equidistant from two seeds belongs to the smaller index).
//!
//! In the perturbed model no vertex lies on a third line, no triple point on a triangle edge,
//! so the clipped polygons tile each triangle exactly and every combinatorial fact (who
//! neighbours whom, where three cells meet) is decided once and consistently.

use crate::exact::{Expansion, det3};
use crate::seeds::{QueryScratch, SeedIndex};
use crate::surface::squared_distance;
use crate::{Point, Surface};

/// Line codes: a seed's internal index, or one of the three triangle edges. The edge opposite
/// corner `m` has code `FIRST_EDGE_CODE + m`.
pub(crate) const FIRST_EDGE_CODE: u32 = u32::MAX - 3;

#[inline(always)]
pub(crate) fn is_edge(code: u32) -> bool {
    code >= FIRST_EDGE_CODE
}

const EPS: f64 = f64::EPSILON * 0.5;
/// Absolute floor of the filter bound: below it, products may have underflowed.
const FILTER_FLOOR: f64 = 1e-290;
/// A vertex whose barycentric error bound exceeds this is recomputed exactly.
const MAX_VERTEX_ERROR: f64 = 1e-10;
/// Relative slack of the security radius (see [`Clipper::stop_bound`]).
const SECURITY_SLACK: f64 = 1e-9;

/// A line of the current cell's polygon: a triangle edge or a bisector.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Line {
    /// `f_ij` at the corners (rounded), or a unit vector for an edge.
    row: [f64; 3],
    /// `Σ |row|`, for the filter.
    abs: f64,
    /// `ĝ_j` at the corners (bisectors only), for exact re-evaluation.
    g: [f64; 3],
    pub(crate) code: u32,
}

/// A polygon vertex: barycentric coordinates with an error bound, the lines it lies on
/// (incoming edge, outgoing edge; indices into the line list), and cached distances.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Vert {
    pub(crate) lam: [f64; 3],
    /// Bound on `|λ̂_k − λ_k|` plus rounding slack for the filter.
    err: f64,
    /// `‖x − p_i‖²` estimated (exact formula of the barycentric point).
    r2: f64,
    /// `Σ λ_v ĝ_i(v)`, an upper bound of `r2` used to scale slacks.
    q: f64,
    pub(crate) lin: u32,
    pub(crate) lout: u32,
}

/// One triangle of the surface, ready for clipping.
pub(crate) struct Tri<'a, const D: usize> {
    pub(crate) index: u32,
    pub(crate) vertices: [u32; 3],
    pub(crate) corners: [&'a Point<D>; 3],
    pub(crate) area: f64,
    /// Squared edge lengths opposite corners 0, 1, 2.
    pub(crate) edge2: [f64; 3],
}

impl<'a, const D: usize> Tri<'a, D> {
    pub(crate) fn new(surface: &'a Surface<D>, t: usize) -> Self {
        let vertices = surface.triangles()[t];
        let pts = surface.points();
        let m = surface.metrics(t);
        Self {
            index: t as u32,
            vertices,
            corners: vertices.map(|v| &pts[v as usize]),
            area: m[0],
            edge2: [m[1], m[2], m[3]],
        }
    }
}

/// Per-worker clipping state, reused from piece to piece (no allocation in steady state).
pub(crate) struct Clipper {
    pub(crate) lines: Vec<Line>,
    pub(crate) poly: Vec<Vert>,
    next: Vec<Vert>,
    sides: Vec<bool>,
    /// `ĝ_i` at the corners for the current cell.
    gi: [f64; 3],
    /// Current cell (internal index).
    pub(crate) cell: u32,
    pub(crate) query: QueryScratch,
    /// Extended neighbour lists of seeds whose precomputed list fell short.
    extended: Vec<(u32, f64, Vec<u32>)>,
    extended_next: usize,
    /// Seeds already reached in the current triangle (doubles as the BFS queue).
    pub(crate) reached: Vec<u32>,
}

/// Number of extended neighbour lists a worker keeps.
const EXTENDED_CACHE: usize = 8;

impl Clipper {
    pub(crate) fn new() -> Self {
        Self {
            lines: Vec::with_capacity(32),
            poly: Vec::with_capacity(32),
            next: Vec::with_capacity(32),
            sides: Vec::with_capacity(32),
            gi: [0.0; 3],
            cell: 0,
            query: QueryScratch::default(),
            extended: Vec::new(),
            extended_next: 0,
            reached: Vec::with_capacity(16),
        }
    }

    /// Clips triangle `tri` to the cell of internal seed `i`; the polygon is left in
    /// `self.poly` (empty if the cell misses the triangle).
    pub(crate) fn clip<const D: usize>(&mut self, tri: &Tri<'_, D>, i: u32, seeds: &SeedIndex<D>) {
        let pi = &seeds.points[i as usize];
        self.cell = i;
        let gi = tri.corners.map(|c| squared_distance(c, pi));
        self.gi = gi;
        // The three edge lines stay at indices 0, 1, 2 from piece to piece.
        if self.lines.len() < 3 {
            self.lines.clear();
            for m in 0..3 {
                let mut row = [0.0; 3];
                row[m] = 1.0;
                self.lines.push(Line {
                    row,
                    abs: 1.0,
                    g: [0.0; 3],
                    code: FIRST_EDGE_CODE + m as u32,
                });
            }
        }
        self.lines.truncate(3);
        self.poly.clear();
        // Corner m: the edge arriving from corner m−1 lies on λ_{m+1} = 0, the edge leaving
        // to corner m+1 on λ_{m+2} = 0 (counter-clockwise).
        for m in 0..3 {
            let mut lam = [0.0; 3];
            lam[m] = 1.0;
            self.poly.push(Vert {
                lam,
                err: 0.0,
                r2: gi[m],
                q: gi[m],
                lin: ((m + 1) % 3) as u32,
                lout: ((m + 2) % 3) as u32,
            });
        }
        let r_t2 = gi[0].max(gi[1]).max(gi[2]);
        let mut stop = self.stop_bound(r_t2);
        let mut pos = 0usize;
        let mut ext: Option<usize> = None;
        while let Some(j) = self.neighbour_at(seeds, i, pos, stop, &mut ext) {
            pos += 1;
            let pj = &seeds.points[j as usize];
            let d2 = squared_distance(pi, pj);
            if d2 > stop {
                break;
            }
            let gj = tri.corners.map(|c| squared_distance(c, pj));
            let row = [gj[0] - gi[0], gj[1] - gi[1], gj[2] - gi[2]];
            let line = Line {
                row,
                abs: row[0].abs() + row[1].abs() + row[2].abs(),
                g: gj,
                code: j,
            };
            match self.cut(tri, line, seeds) {
                Cut::Unchanged => {}
                Cut::Empty => {
                    self.poly.clear();
                    return;
                }
                Cut::Changed => {
                    stop = self.stop_bound(r_t2);
                }
            }
        }
    }

    /// `d²(p_i, p_j)` beyond which no bisector can reach the current polygon: four times the
    /// squared distance from the seed to the farthest vertex, inflated by relative and
    /// absolute slacks that cover the rounding of the vertex distances, of the vertex
    /// positions (their error bounds `err`), and of the corner values `ĝ`.
    fn stop_bound(&self, r_t2: f64) -> f64 {
        let mut r2 = 0.0f64;
        let mut q = 0.0f64;
        let mut err = 0.0f64;
        for v in &self.poly {
            r2 = r2.max(v.r2);
            q = q.max(v.q);
            err = err.max(v.err);
        }
        // A barycentric error e moves a point by at most 3 e R_T.
        let delta2 = 9.0 * err * err * r_t2;
        4.0 * r2 * (1.0 + 3.0 * SECURITY_SLACK)
            + SECURITY_SLACK * q
            + 4.0 * (1.0 + 1.0 / SECURITY_SLACK) * delta2
    }

    /// Neighbour number `pos` of internal seed `i`, or `None` when no further seed lies
    /// within squared distance `stop`. Past the precomputed list, the neighbours come from a
    /// range query of radius² `stop` (sorted the same way, so positions agree), cached per
    /// worker with the radius it covers.
    #[inline]
    fn neighbour_at<const D: usize>(
        &mut self,
        seeds: &SeedIndex<D>,
        i: u32,
        pos: usize,
        stop: f64,
        ext: &mut Option<usize>,
    ) -> Option<u32> {
        if ext.is_none() {
            if pos < seeds.list_len() {
                return Some(seeds.list(i)[pos]);
            }
            if seeds.lists_complete() {
                return None;
            }
            *ext = Some(self.extend(seeds, i, stop));
        }
        let e = ext.expect("set above");
        if let Some(&j) = self.extended[e].2.get(pos) {
            return Some(j);
        }
        if self.extended[e].1 >= stop {
            return None;
        }
        // A cached list of smaller radius: redo it for this one.
        *ext = Some(self.extend(seeds, i, stop));
        self.extended[ext.expect("set above")].2.get(pos).copied()
    }

    /// The cache entry holding every seed within squared distance `radius2` of seed `i`.
    fn extend<const D: usize>(&mut self, seeds: &SeedIndex<D>, i: u32, radius2: f64) -> usize {
        if let Some(e) = self
            .extended
            .iter()
            .position(|(s, r, _)| *s == i && *r >= radius2)
        {
            return e;
        }
        let p = &seeds.points[i as usize];
        seeds.knn(p, Some(i), usize::MAX, radius2, &mut self.query);
        let list: Vec<u32> = self.query.best.iter().map(|&(_, _, j)| j).collect();
        let entry = (i, radius2, list);
        if let Some(e) = self.extended.iter().position(|(s, _, _)| *s == i) {
            self.extended[e] = entry;
            return e;
        }
        if self.extended.len() < EXTENDED_CACHE {
            self.extended.push(entry);
            self.extended.len() - 1
        } else {
            let e = self.extended_next;
            self.extended_next = (e + 1) % EXTENDED_CACHE;
            self.extended[e] = entry;
            e
        }
    }

    /// Sutherland–Hodgman step by one bisector line.
    fn cut<const D: usize>(&mut self, tri: &Tri<'_, D>, line: Line, seeds: &SeedIndex<D>) -> Cut {
        let n = self.poly.len();
        if n > 64 {
            return self.cut_large(tri, line, seeds);
        }
        let mut inside = 0u64;
        for (k, v) in self.poly.iter().enumerate() {
            let s = line.row[0] * v.lam[0] + line.row[1] * v.lam[1] + line.row[2] * v.lam[2];
            let b = line.abs * v.err + FILTER_FLOOR;
            let side = if s > b {
                true
            } else if s < -b {
                false
            } else {
                exact_side(&self.lines, self.gi, self.cell, v, &line, &seeds.original) > 0
            };
            inside |= (side as u64) << k;
        }
        let all = if n == 64 { u64::MAX } else { (1u64 << n) - 1 };
        if inside == all {
            return Cut::Unchanged;
        }
        if inside == 0 {
            return Cut::Empty;
        }
        self.sides.clear();
        self.sides.extend((0..n).map(|k| inside >> k & 1 == 1));
        self.rebuild(tri, line, seeds);
        Cut::Changed
    }

    /// [`Self::cut`] for polygons of more than 64 vertices (pathological inputs only).
    #[cold]
    fn cut_large<const D: usize>(
        &mut self,
        tri: &Tri<'_, D>,
        line: Line,
        seeds: &SeedIndex<D>,
    ) -> Cut {
        self.sides.clear();
        for v in &self.poly {
            let s = line.row[0] * v.lam[0] + line.row[1] * v.lam[1] + line.row[2] * v.lam[2];
            let b = line.abs * v.err + FILTER_FLOOR;
            let side = if s > b {
                true
            } else if s < -b {
                false
            } else {
                exact_side(&self.lines, self.gi, self.cell, v, &line, &seeds.original) > 0
            };
            self.sides.push(side);
        }
        let inside = self.sides.iter().filter(|&&s| s).count();
        if inside == self.poly.len() {
            return Cut::Unchanged;
        }
        if inside == 0 {
            return Cut::Empty;
        }
        self.rebuild(tri, line, seeds);
        Cut::Changed
    }

    /// Sutherland–Hodgman rebuild of the polygon from `self.sides`.
    fn rebuild<const D: usize>(&mut self, tri: &Tri<'_, D>, line: Line, seeds: &SeedIndex<D>) {
        let n = self.poly.len();
        let new_line = self.lines.len() as u32;
        self.lines.push(line);
        self.next.clear();
        for a in 0..n {
            let b = if a + 1 == n { 0 } else { a + 1 };
            let va = self.poly[a];
            let (ia, ib) = (self.sides[a], self.sides[b]);
            if ia {
                self.next.push(va);
                if !ib {
                    let v = self.intersect(tri, va.lout, new_line, seeds);
                    self.next.push(v);
                }
            } else if ib {
                let v = self.intersect(tri, new_line, va.lout, seeds);
                self.next.push(v);
            }
        }
        std::mem::swap(&mut self.poly, &mut self.next);
    }

    /// The vertex where lines `lin` (incoming) and `lout` (outgoing) meet.
    fn intersect<const D: usize>(
        &self,
        tri: &Tri<'_, D>,
        lin: u32,
        lout: u32,
        seeds: &SeedIndex<D>,
    ) -> Vert {
        let a = &self.lines[lin as usize];
        let b = &self.lines[lout as usize];
        let (r1, r2) = (a.row, b.row);
        let x = [
            r1[1] * r2[2] - r1[2] * r2[1],
            r1[2] * r2[0] - r1[0] * r2[2],
            r1[0] * r2[1] - r1[1] * r2[0],
        ];
        let p = [
            (r1[1] * r2[2]).abs() + (r1[2] * r2[1]).abs(),
            (r1[2] * r2[0]).abs() + (r1[0] * r2[2]).abs(),
            (r1[0] * r2[1]).abs() + (r1[1] * r2[0]).abs(),
        ];
        let w = x[0] + x[1] + x[2];
        // |X̂_k − X_k| ≤ 4ε P_k (entries carry one rounding each); the sum adds 2ε Σ|X̂|.
        let ew = 8.0 * EPS * (p[0] + p[1] + p[2]);
        let den = w.abs() - ew;
        let mut vert = Vert {
            lam: [0.0; 3],
            err: f64::INFINITY,
            r2: 0.0,
            q: 0.0,
            lin,
            lout,
        };
        if den > ew {
            let inv = 1.0 / w;
            let lam = [x[0] * inv, x[1] * inv, x[2] * inv];
            let xmax = x[0].abs().max(x[1].abs()).max(x[2].abs());
            let lmax = lam[0].abs().max(lam[1].abs()).max(lam[2].abs());
            let err = ew * (1.0 + xmax / den) / den + EPS * lmax;
            vert.lam = lam;
            vert.err = err + 6.0 * EPS;
        }
        if vert.err.is_nan() || vert.err > MAX_VERTEX_ERROR {
            vert.lam = exact_vertex(&self.lines, self.gi, lin, lout);
            vert.err = 16.0 * EPS;
        }
        let (r2, q) = self.distances(tri, &vert.lam);
        vert.r2 = r2;
        vert.q = q;
        let _ = seeds;
        vert
    }

    /// `(‖x − p_i‖², Σ λ_v ĝ_i(v))` at barycentric point `lam`.
    #[inline]
    fn distances<const D: usize>(&self, tri: &Tri<'_, D>, lam: &[f64; 3]) -> (f64, f64) {
        let g = self.gi;
        let q = lam[0] * g[0] + lam[1] * g[1] + lam[2] * g[2];
        let e = tri.edge2;
        let r2 = q - (lam[1] * lam[2] * e[0] + lam[2] * lam[0] * e[1] + lam[0] * lam[1] * e[2]);
        (r2.max(0.0), q.abs())
    }
}

enum Cut {
    Unchanged,
    Empty,
    Changed,
}

/// The exact row of a line: unit vector for an edge, `ĝ_j − ĝ_i` for a bisector.
fn exact_row(line: &Line, gi: [f64; 3]) -> [Expansion; 3] {
    if is_edge(line.code) {
        line.row.map(Expansion::from_f64)
    } else {
        [0, 1, 2].map(|v| Expansion::difference(line.g[v], gi[v]))
    }
}

const ONES: [f64; 3] = [1.0; 3];

#[cold]
#[inline(never)]
/// Exact side of vertex `v` (in the polygon of internal cell `cell`) of `line`: +1 inside
/// (closer to the cell's seed in the perturbed model), −1 outside.
fn exact_side(
    lines: &[Line],
    gi: [f64; 3],
    cell: u32,
    v: &Vert,
    line: &Line,
    original: &[u32],
) -> i32 {
    let l1 = &lines[v.lin as usize];
    let l2 = &lines[v.lout as usize];
    let rows = [exact_row(l1, gi), exact_row(l2, gi), exact_row(line, gi)];
    let ones = ONES.map(Expansion::from_f64);
    let w = det3(&[rows[0], rows[1], ones]).sign();
    let d0 = det3(&rows);
    let s = if !d0.is_zero() {
        d0.sign()
    } else {
        // Symbolic perturbation: each bisector row r carries + (ε_{j_r} − ε_i)·1, so the
        // perturbed determinant is Σ_r (ε_{j_r} − ε_i) C_r, C_r = det with row r → ones.
        let codes = [l1.code, l2.code, line.code];
        let mut terms: [(u32, Expansion); 4] = [(0, Expansion::ZERO); 4];
        let mut count = 0;
        let mut sum_c = Expansion::ZERO;
        for r in 0..3 {
            if is_edge(codes[r]) {
                continue;
            }
            let mut m = rows;
            m[r] = ones;
            let c = det3(&m);
            sum_c = sum_c.add(&c);
            terms[count] = (original[codes[r] as usize], c);
            count += 1;
        }
        terms[count] = (original[cell as usize], sum_c.negated());
        count += 1;
        let terms = &mut terms[..count];
        // Larger input index dominates.
        terms.sort_unstable_by_key(|t| std::cmp::Reverse(t.0));
        terms
            .iter()
            .map(|(_, c)| c.sign())
            .find(|&s| s != 0)
            .unwrap_or(0)
    };
    debug_assert!(w != 0, "a polygon vertex has a non-zero homogeneous weight");
    s * w
}

#[cold]
#[inline(never)]
/// Barycentric coordinates of the intersection of two lines, from exact homogeneous
/// coordinates (for ill-conditioned intersections).
fn exact_vertex(lines: &[Line], gi: [f64; 3], lin: u32, lout: u32) -> [f64; 3] {
    let r1 = exact_row(&lines[lin as usize], gi);
    let r2 = exact_row(&lines[lout as usize], gi);
    let cross = |a: usize, b: usize| r1[a].mul(&r2[b]).sub(&r1[b].mul(&r2[a]));
    let x = [cross(1, 2), cross(2, 0), cross(0, 1)];
    let w = x[0].add(&x[1]).add(&x[2]).estimate();
    if w == 0.0 {
        // Parallel lines never make a vertex in the exact model; stay finite regardless.
        return [1.0 / 3.0; 3];
    }
    x.map(|c| c.estimate() / w)
}
