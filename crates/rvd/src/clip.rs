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
/// Relative slack of the security radius (see [`Bounds::of`]).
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

impl Line {
    /// A line that carries only its code: what a replayed piece ([`crate::Diagram`]) needs,
    /// since [`crate::Piece`] reads nothing else of its lines.
    pub(crate) fn code_only(code: u32) -> Self {
        Line {
            row: [0.0; 3],
            abs: 0.0,
            g: [0.0; 3],
            code,
        }
    }
}

/// A polygon vertex: barycentric coordinates with an error bound, the lines it lies on
/// (incoming edge, outgoing edge; indices into the line list).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Vert {
    pub(crate) lam: [f64; 3],
    /// Bound on `|λ̂_k − λ_k|` plus rounding slack for the filter.
    err: f64,
    pub(crate) lin: u32,
    pub(crate) lout: u32,
}

impl Vert {
    /// A stored vertex handed out again ([`crate::Diagram`]): its coordinates and lines, no
    /// error bound (pieces do not read it).
    pub(crate) fn replayed(lam: [f64; 3], lin: u32, lout: u32) -> Self {
        Vert {
            lam,
            err: 0.0,
            lin,
            lout,
        }
    }
}

/// A polygon vertex's position relative to the current seed, and its squared norm.
#[derive(Clone, Copy, Debug)]
struct Offset<const D: usize> {
    y: Point<D>,
    r2: f64,
}

/// One triangle of the surface, ready for clipping.
pub(crate) struct Tri<'a, const D: usize> {
    pub(crate) index: u32,
    pub(crate) vertices: [u32; 3],
    pub(crate) corners: [&'a Point<D>; 3],
    pub(crate) area: f64,
}

impl<'a, const D: usize> Tri<'a, D> {
    pub(crate) fn new(surface: &'a Surface<D>, t: usize) -> Self {
        let vertices = surface.triangles()[t];
        let pts = surface.points();
        Self {
            index: t as u32,
            vertices,
            corners: vertices.map(|v| &pts[v as usize]),
            area: surface.triangle_area(t),
        }
    }
}

/// Per-worker clipping state, reused from piece to piece (no allocation in steady state).
pub(crate) struct Clipper<const D: usize> {
    pub(crate) lines: Vec<Line>,
    /// The polygon is the first `count` slots of `poly` (and of `ys`, `sides`). The slot
    /// buffers only grow ([`Self::reserve_slots`]) and are written by index: the cut's hot
    /// loops carry no capacity checks and keep the buffers in registers.
    poly: Vec<Vert>,
    count: usize,
    next: Vec<Vert>,
    /// Position `y` of each polygon vertex relative to the seed, in `R^D`, with `‖y‖²`, so
    /// that the bounds after a cut come from the rebuild's own pass.
    ys: Vec<Offset<D>>,
    next_ys: Vec<Offset<D>>,
    /// Side of each vertex during a cut: [`INSIDE`], [`OUTSIDE`] ([`UNDECIDED`] while the
    /// half-plane filter leaves it to the barycentric test).
    sides: Vec<u8>,
    /// `ĝ_i` at the corners for the current cell.
    gi: [f64; 3],
    /// Corners relative to the current seed.
    offsets: [Point<D>; 3],
    /// Current cell (internal index).
    pub(crate) cell: u32,
    pub(crate) query: QueryScratch,
    /// Extended neighbour lists: (seed, squared radius covered, seeds within it).
    extended: Vec<(u32, f64, Vec<u32>)>,
    extended_next: usize,
    /// Seeds already reached in the current triangle (doubles as the BFS queue).
    pub(crate) reached: Vec<u32>,
    /// Membership of `reached` once it is long (pathological triangles crossing many cells).
    reached_set: std::collections::HashSet<u32>,
}

/// A vertex's side of the bisector being cut by (see [`Clipper::sides`]).
const INSIDE: u8 = 1;
const OUTSIDE: u8 = 0;
const UNDECIDED: u8 = 2;

/// Beyond this many cells in one triangle, membership goes through a hash set.
const LINEAR_REACHED: usize = 32;

/// Neighbours per group of [`Clipper::group_filter`]: one vector lane each (four f64 lanes
/// of AVX2), and few read past the polygon's security radius.
const GROUP: usize = 4;

/// Number of extended neighbour lists a worker keeps.
const EXTENDED_CACHE: usize = 16;

/// Bounds of the current polygon used to skip neighbours (see [`Bounds::of`]).
#[derive(Clone, Copy)]
struct Bounds {
    /// Squared seed distance beyond which no bisector reaches the polygon.
    stop: f64,
    /// Absolute slack of the half-plane filter, less its `d²` part.
    slack: f64,
}

impl Bounds {
    /// Bounds of a polygon from `r2`, the largest squared distance from the seed to a
    /// vertex, and `err`, the largest barycentric error bound `e` of a vertex. With
    /// `Q = R_T² = r_t2` the largest `ĝ_i` at the corners (which bounds `Σ λ_m ĝ_i(c_m)` at
    /// every point of the triangle) and `δ = 3 e R_T` the largest vertex position error:
    /// - the security radius: no seed with `d² > 4 R² (1 + 3s) + s Q + 4 (1 + 1/s) δ²`
    ///   (`s` = [`SECURITY_SLACK`]) can cut, its bisector lying beyond the polygon even
    ///   allowing for the rounding of the vertex distances and positions and of the model's
    ///   corner values;
    /// - the filter slack `s (Q + 2 d²) + δ²/s` bounds, by the same errors, how far the
    ///   computed `2 y·u` may sit from the model's `d² − f_ij` at a vertex.
    #[inline]
    fn of(r2: f64, err: f64, r_t2: f64) -> Self {
        let q = r_t2;
        let delta2 = 9.0 * err * err * r_t2;
        Bounds {
            stop: 4.0 * r2 * (1.0 + 3.0 * SECURITY_SLACK)
                + SECURITY_SLACK * q
                + 4.0 * (1.0 + 1.0 / SECURITY_SLACK) * delta2,
            slack: FILTER_SLACK * q + delta2 * (1.0 / FILTER_SLACK),
        }
    }
}

impl<const D: usize> Clipper<D> {
    pub(crate) fn new() -> Self {
        Self {
            lines: Vec::with_capacity(32),
            poly: Vec::new(),
            count: 0,
            next: Vec::new(),
            ys: Vec::new(),
            next_ys: Vec::new(),
            sides: Vec::new(),
            gi: [0.0; 3],
            offsets: [[0.0; D]; 3],
            cell: 0,
            query: QueryScratch::default(),
            extended: Vec::new(),
            extended_next: 0,
            reached: Vec::with_capacity(16),
            reached_set: std::collections::HashSet::new(),
        }
    }

    /// Starts the propagation over a new triangle from seed `s`.
    pub(crate) fn start_triangle(&mut self, s: u32) {
        self.reached.clear();
        self.reached_set.clear();
        self.reached.push(s);
    }

    /// Whether seed `s` was reached in the current triangle.
    #[inline]
    pub(crate) fn has_reached(&self, s: u32) -> bool {
        if self.reached.len() <= LINEAR_REACHED {
            // Every entry compared, no early exit: the loop's length, not where `s` sits,
            // decides its branches (the same for the whole triangle).
            self.reached
                .iter()
                .fold(false, |found, &r| found | (r == s))
        } else {
            self.reached_set.contains(&s)
        }
    }

    /// Marks seed `s` reached (queued for the current triangle).
    pub(crate) fn reach(&mut self, s: u32) {
        self.reached.push(s);
        if self.reached.len() == LINEAR_REACHED + 1 {
            self.reached_set.extend(self.reached.iter().copied());
        } else if self.reached.len() > LINEAR_REACHED + 1 {
            self.reached_set.insert(s);
        }
    }

    /// Clips triangle `tri` to the cell of internal seed `i`; the polygon is left in
    /// `self.poly` (empty if the cell misses the triangle).
    pub(crate) fn clip(&mut self, tri: &Tri<'_, D>, i: u32, seeds: &SeedIndex<D>) {
        let pi = &seeds.points[i as usize];
        self.cell = i;
        let gi = tri.corners.map(|c| squared_distance(c, pi));
        self.gi = gi;
        for m in 0..3 {
            for d in 0..D {
                self.offsets[m][d] = tri.corners[m][d] - pi[d];
            }
        }
        self.reset_to_triangle();
        // The corners' ‖y‖² are their ĝ_i (the same sum, in the same order); their error
        // bound is 0.
        for m in 0..3 {
            self.ys[m] = Offset {
                y: self.offsets[m],
                r2: gi[m],
            };
        }
        let r_t2 = max3(gi[0], gi[1], gi[2]);
        let mut bounds = Bounds::of(r_t2, 0.0, r_t2);
        let list = seeds.list(i);
        // The list is filtered a group at a time ([`Self::group_filter`]): the bits of
        // `survivors` are the positions, from `base`, still to be tried; `filled` entries have
        // been filtered, the last with squared distance `last_d2`; `past` once an entry lay
        // beyond the security radius of the polygon it was filtered against.
        let (mut survivors, mut base, mut filled) = (0u32, 0usize, 0usize);
        let (mut past, mut last_d2) = (false, 0.0);
        let mut pos = list.len();
        let mut ext: Option<usize> = None;
        loop {
            let j = loop {
                if survivors != 0 {
                    let at = base + survivors.trailing_zeros() as usize;
                    survivors &= survivors - 1;
                    break Some(list[at]);
                }
                // The last entry filtered is beyond the polygon's security radius (the list is
                // nearest first): no later one cuts.
                if past || last_d2 > bounds.stop {
                    break None;
                }
                if filled == list.len() {
                    // Past the list, still inside the security radius: the extended lists.
                    let beyond = self.neighbour_beyond(seeds, i, pos, bounds.stop, &mut ext);
                    pos += 1;
                    break beyond;
                }
                let end = (filled + GROUP).min(list.len());
                (survivors, past, last_d2) =
                    self.group_filter(&list[filled..end], pi, seeds, bounds);
                base = filled;
                filled = end;
            };
            let Some(j) = j else { break };
            let pj = &seeds.points[j as usize];
            let mut u = [0.0; D];
            let mut d2 = 0.0;
            for d in 0..D {
                u[d] = pj[d] - pi[d];
                d2 += u[d] * u[d];
            }
            if d2 > bounds.stop {
                break;
            }
            // Half-plane filter: f_ij(x) = d² − 2 (x − p_i)·(p_j − p_i); when it is clearly
            // positive at every vertex (beyond its error bound) the bisector cannot cut: the
            // exact test would keep every vertex, so skip it. (A ball around the triangle
            // settling some neighbours with one dot product cost more in its mispredicted
            // branch than the vertices' branch-free test it saved.)
            let margin = bounds.slack + 2.0 * FILTER_SLACK * d2;
            // The same bound decides the vertices clearly outside, so only the vertices
            // within it need the barycentric test (exact when that is uncertain too).
            let n = self.count;
            let mut inside = 0usize;
            let mut uncertain = false;
            let sides = &mut self.sides[..n];
            for (Offset { y, .. }, slot) in self.ys[..n].iter().zip(sides.iter_mut()) {
                let mut s = 0.0;
                for d in 0..D {
                    s += y[d] * u[d];
                }
                let f = d2 - 2.0 * s;
                // Without branches: which side a vertex is on is as good as random.
                let (is_in, is_out) = (f > margin, f < -margin);
                let undecided = !(is_in | is_out);
                uncertain |= undecided;
                inside += usize::from(is_in);
                *slot = u8::from(is_in) * INSIDE + u8::from(undecided) * UNDECIDED;
            }
            if inside == n {
                continue;
            }
            let gj = tri.corners.map(|c| squared_distance(c, pj));
            let row = [gj[0] - gi[0], gj[1] - gi[1], gj[2] - gi[2]];
            // Straight into the line list (taken back if it does not cut): built on the stack
            // and moved in, its fields' small stores were read back by one wide load, which
            // stalls store-to-load forwarding.
            self.lines.push(Line {
                row,
                abs: row[0].abs() + row[1].abs() + row[2].abs(),
                g: gj,
                code: j,
            });
            if uncertain {
                let (line, lines) = self.lines.split_last().expect("just pushed");
                for (k, slot) in sides.iter_mut().enumerate() {
                    if *slot != UNDECIDED {
                        continue;
                    }
                    // By reference: a copy of the vertex to the stack, read back at another
                    // offset, stalls store-to-load forwarding on this hot path.
                    let side = side_of(
                        &self.poly[k],
                        line,
                        lines,
                        self.gi,
                        self.cell,
                        &seeds.original,
                    );
                    inside += usize::from(side);
                    *slot = if side { INSIDE } else { OUTSIDE };
                }
                if inside == n {
                    self.lines.pop();
                    continue;
                }
            }
            if inside == 0 {
                self.lines.pop();
                self.count = 0;
                return;
            }
            let (r2, err) = self.rebuild(inside);
            bounds = Bounds::of(r2, err, r_t2);
        }
    }

    /// Which neighbours of `group` (at most [`GROUP`] consecutive entries of the seed's
    /// list, nearest first) may cut the current polygon, whose bounds are `bounds`, as bits
    /// by position: those before the first beyond its security radius whose half-plane
    /// filter does not keep every vertex clearly inside; with whether the group reached past
    /// that radius (so that no later neighbour cuts), and the squared distance of its last.
    ///
    /// A neighbour whose half-plane holds the polygon holds every polygon later clipped from
    /// it, so the loop in [`Self::clip`] may skip it even after another neighbour of the
    /// group has cut: skipping what does not cut leaves the same cuts in the same order, the
    /// same polygon bit for bit. The group's neighbours are filtered side by side, one vector
    /// lane each, with one branch per vertex for the whole group, where a filter per
    /// neighbour ends in a branch that is as good as random (does it cut?).
    #[inline(always)]
    fn group_filter(
        &self,
        group: &[u32],
        pi: &Point<D>,
        seeds: &SeedIndex<D>,
        bounds: Bounds,
    ) -> (u32, bool, f64) {
        const L: usize = GROUP;
        let n = group.len();
        debug_assert!((1..=L).contains(&n));
        // A short group fills its last lanes with its last neighbour, masked out below.
        let mut u = [[0.0; L]; D];
        for (lane, j) in (0..L).map(|lane| (lane, group[lane.min(n - 1)])) {
            let pj = &seeds.points[j as usize];
            for d in 0..D {
                u[d][lane] = pj[d] - pi[d];
            }
        }
        // The clip loop's sums, term for term: the same `d²`.
        let mut d2 = [0.0; L];
        for ud in &u {
            for lane in 0..L {
                d2[lane] += ud[lane] * ud[lane];
            }
        }
        // The clip loop's filter at each vertex.
        let mut margin = [0.0; L];
        for lane in 0..L {
            margin[lane] = bounds.slack + 2.0 * FILTER_SLACK * d2[lane];
        }
        let mut keeps = [true; L];
        for Offset { y, .. } in &self.ys[..self.count] {
            let mut s = [0.0; L];
            for (ud, &yd) in u.iter().zip(y) {
                for lane in 0..L {
                    s[lane] += yd * ud[lane];
                }
            }
            for lane in 0..L {
                keeps[lane] &= d2[lane] - 2.0 * s[lane] > margin[lane];
            }
        }
        let (mut may_cut, mut beyond) = (0u32, 0u32);
        for lane in 0..L {
            may_cut |= u32::from(!keeps[lane]) << lane;
            beyond |= u32::from(d2[lane] > bounds.stop) << lane;
        }
        let valid = (1u32 << n) - 1;
        beyond &= valid;
        // The positions before the first one beyond the radius.
        let before = (beyond & beyond.wrapping_neg()).wrapping_sub(1) & valid;
        (may_cut & before, beyond != 0, d2[n - 1])
    }

    /// Makes the whole triangle the polygon of internal seed `i`, without clipping: for a
    /// triangle whose three corners lie in `i`'s cell (the cell restricted to the triangle
    /// is convex, so it is the whole triangle, exactly what clipping would leave).
    pub(crate) fn whole_triangle(&mut self, i: u32) {
        self.cell = i;
        self.reset_to_triangle();
    }

    /// The polygon becomes the triangle: its three corners, the lines its three edges.
    fn reset_to_triangle(&mut self) {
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
        self.reserve_slots(3);
        // Corner m: the edge arriving from corner m−1 lies on λ_{m+1} = 0, the edge leaving
        // to corner m+1 on λ_{m+2} = 0 (counter-clockwise).
        let corner = |m: usize| {
            let mut lam = [0.0; 3];
            lam[m] = 1.0;
            Vert {
                lam,
                err: 0.0,
                lin: ((m + 1) % 3) as u32,
                lout: ((m + 2) % 3) as u32,
            }
        };
        for m in 0..3 {
            self.poly[m] = corner(m);
        }
        self.count = 3;
    }

    /// The current polygon.
    #[inline]
    pub(crate) fn polygon(&self) -> &[Vert] {
        &self.poly[..self.count]
    }

    /// Grows the slot buffers to at least `slots` (rarely: they never shrink).
    #[inline]
    fn reserve_slots(&mut self, slots: usize) {
        if self.poly.len() < slots {
            self.grow_slots(slots);
        }
    }

    #[cold]
    #[inline(never)]
    fn grow_slots(&mut self, slots: usize) {
        let slots = slots.max(2 * self.poly.len()).max(16);
        let vert = Vert {
            lam: [0.0; 3],
            err: 0.0,
            lin: 0,
            lout: 0,
        };
        let offset = Offset {
            y: [0.0; D],
            r2: 0.0,
        };
        self.poly.resize(slots, vert);
        self.next.resize(slots, vert);
        self.ys.resize(slots, offset);
        self.next_ys.resize(slots, offset);
        self.sides.resize(slots, 0);
    }

    /// Neighbour number `pos` of internal seed `i`, past its precomputed list, or `None`
    /// when no further seed lies within squared distance `stop`: the neighbours come from a
    /// range query of radius² `stop` (sorted the same way, so positions agree), cached per
    /// worker with the radius it covers.
    #[cold]
    #[inline(never)]
    fn neighbour_beyond(
        &mut self,
        seeds: &SeedIndex<D>,
        i: u32,
        pos: usize,
        stop: f64,
        ext: &mut Option<usize>,
    ) -> Option<u32> {
        if ext.is_none() {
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
    fn extend(&mut self, seeds: &SeedIndex<D>, i: u32, radius2: f64) -> usize {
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

    /// Sutherland–Hodgman rebuild of the polygon by the last line of `self.lines`, from
    /// `self.sides` (every side decided, `run` vertices inside and at least one outside);
    /// returns the new polygon's largest `‖y‖²` and largest vertex error bound (for
    /// [`Bounds::of`]).
    ///
    /// The decisions are exact and the polygon convex, so the inside vertices form one
    /// cyclic run, entered across the edge leaving vertex `entry` and left across the edge
    /// leaving vertex `exit`. The new polygon is that run with the two crossings, in the order
    /// a walk from vertex 0 emits them (the order the integrators' fans start from). Which
    /// vertex is inside is as good as random, so nothing here branches on it: a branch per
    /// vertex mispredicts often enough to cost more than the rebuild's arithmetic.
    fn rebuild(&mut self, run: usize) -> (f64, f64) {
        let new_line = (self.lines.len() - 1) as u32;
        let n = self.count;
        // The run and the two crossings: at most n + 1 vertices.
        self.reserve_slots(n + 1);
        let sides = &self.sides[..n];
        // Exactly one edge leaves the run and one enters it; an edge from vertex n − 1 to
        // vertex 0 is the one the loop does not see.
        let (mut exit, mut entry) = (n - 1, n - 1);
        for (a, pair) in sides.windows(2).enumerate() {
            exit = if pair[0] > pair[1] { a } else { exit };
            entry = if pair[0] < pair[1] { a } else { entry };
        }
        debug_assert_eq!(
            (0..n).filter(|&a| sides[a] != sides[(a + 1) % n]).count(),
            2,
            "the inside vertices of a convex polygon form one run"
        );
        let leave = self.intersect(self.poly[exit].lout, new_line);
        let enter = self.intersect(new_line, self.poly[entry].lout);
        let leave_y = self.offset(&leave.lam);
        let enter_y = self.offset(&enter.lam);
        let leave_ys = Offset {
            y: leave_y,
            r2: squared_norm(&leave_y),
        };
        let enter_ys = Offset {
            y: enter_y,
            r2: squared_norm(&enter_y),
        };
        // The run starts after `entry` and ends at `exit`.
        let first = entry + 1;
        let mut next = std::mem::take(&mut self.next);
        let mut next_ys = std::mem::take(&mut self.next_ys);
        let mut r2_max = if leave_ys.r2 > enter_ys.r2 {
            leave_ys.r2
        } else {
            enter_ys.r2
        };
        let mut err_max = if leave.err > enter.err {
            leave.err
        } else {
            enter.err
        };
        // In walk order the new polygon is a rotation of [enter, the run, leave]: by none
        // when vertex 0 is outside; when it is inside, so that it comes first. Each vertex
        // goes to its slot modulo the length, with no branch on which case it is.
        let len = run + 2;
        let rotation = if sides[0] == INSIDE { 1 + n - first } else { 0 };
        for q in 0..run {
            let src = wrap(first + q, n);
            let dst = wrap(1 + q + len - rotation, len);
            let (v, o) = (self.poly[src], self.ys[src]);
            r2_max = if o.r2 > r2_max { o.r2 } else { r2_max };
            err_max = if v.err > err_max { v.err } else { err_max };
            next[dst] = v;
            next_ys[dst] = o;
        }
        let at_enter = wrap(len - rotation, len);
        let at_leave = wrap(run + 1 + len - rotation, len);
        next[at_enter] = enter;
        next_ys[at_enter] = enter_ys;
        next[at_leave] = leave;
        next_ys[at_leave] = leave_ys;
        self.next = std::mem::replace(&mut self.poly, next);
        self.next_ys = std::mem::replace(&mut self.ys, next_ys);
        self.count = len;
        (r2_max, err_max)
    }

    /// Position relative to the seed of the barycentric point `lam`.
    #[inline]
    fn offset(&self, lam: &[f64; 3]) -> Point<D> {
        let o = &self.offsets;
        std::array::from_fn(|d| lam[0] * o[0][d] + lam[1] * o[1][d] + lam[2] * o[2][d])
    }

    /// The vertex where lines `lin` (incoming) and `lout` (outgoing) meet. Inlined into the
    /// rebuild, its only caller: the passes measured a few per cent faster so (see
    /// `docs/performance.md`).
    #[inline(always)]
    fn intersect(&self, lin: u32, lout: u32) -> Vert {
        let a = &self.lines[lin as usize];
        let b = &self.lines[lout as usize];
        let (r1, r2) = (a.row, b.row);
        let m = [
            r1[1] * r2[2],
            r1[2] * r2[1],
            r1[2] * r2[0],
            r1[0] * r2[2],
            r1[0] * r2[1],
            r1[1] * r2[0],
        ];
        let x = [m[0] - m[1], m[2] - m[3], m[4] - m[5]];
        let perm = m[0].abs() + m[1].abs() + m[2].abs() + m[3].abs() + m[4].abs() + m[5].abs();
        let w = x[0] + x[1] + x[2];
        // |X̂_k − X_k| ≤ 4ε P_k (entries carry one rounding each); the sum adds 2ε Σ|X̂|, so
        // |ŵ − w| ≤ ew. With ew ≤ |ŵ|/2, |λ̂_k − λ_k| ≤ 2 ew (1 + 2 max|λ̂|) / |ŵ| + ε |λ̂_k|.
        let ew = 8.0 * EPS * perm;
        let mut vert = Vert {
            lam: [0.0; 3],
            err: f64::INFINITY,
            lin,
            lout,
        };
        if 2.0 * ew <= w.abs() {
            let inv = 1.0 / w;
            let lam = [x[0] * inv, x[1] * inv, x[2] * inv];
            let lmax = max3(lam[0].abs(), lam[1].abs(), lam[2].abs());
            vert.lam = lam;
            vert.err = 2.0 * ew * inv.abs() * (1.0 + 2.0 * lmax) + EPS * lmax + 6.0 * EPS;
        }
        if vert.err.is_nan() || vert.err > MAX_VERTEX_ERROR {
            vert.lam = exact_vertex(&self.lines, self.gi, lin, lout);
            vert.err = 16.0 * EPS;
        }
        vert
    }
}

/// Side of vertex `v` (of the polygon of internal cell `cell`, whose lines are `lines`) of
/// `line` from the barycentric filter, exact when uncertain: true inside.
#[inline(always)]
fn side_of(
    v: &Vert,
    line: &Line,
    lines: &[Line],
    gi: [f64; 3],
    cell: u32,
    original: &[u32],
) -> bool {
    let s = line.row[0] * v.lam[0] + line.row[1] * v.lam[1] + line.row[2] * v.lam[2];
    let b = line.abs * v.err + FILTER_FLOOR;
    if s > b {
        true
    } else if s < -b {
        false
    } else {
        exact_side(lines, gi, cell, v, line, original) > 0
    }
}

/// `i` modulo `n`, for `i < 2n`.
#[inline(always)]
fn wrap(i: usize, n: usize) -> usize {
    if i >= n { i - n } else { i }
}

#[inline(always)]
fn squared_norm<const D: usize>(y: &Point<D>) -> f64 {
    let mut r2 = 0.0;
    for d in 0..D {
        r2 += y[d] * y[d];
    }
    r2
}

#[inline(always)]
fn max3(a: f64, b: f64, c: f64) -> f64 {
    let m = if a > b { a } else { b };
    if m > c { m } else { c }
}

/// Relative slack of the half-plane filter, far above the rounding of its terms.
const FILTER_SLACK: f64 = 1e-9;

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

#[cfg(test)]
mod tests {
    use super::*;
    use meniscus_mesh::rng::SplitMix64;

    /// What the rebuild must leave: the vertices a walk from vertex 0 of the old polygon
    /// emits, an inside vertex as it is and a crossing after the vertex whose outgoing edge
    /// it lies on (the plain Sutherland–Hodgman loop), with the largest `‖y‖²` and error.
    fn walk_order(clipper: &Clipper<3>, old: &[Vert], sides: &[u8]) -> (Vec<Vert>, f64, f64) {
        let new_line = (clipper.lines.len() - 1) as u32;
        let n = old.len();
        let mut out = Vec::new();
        for a in 0..n {
            let (ia, ib) = (sides[a] == INSIDE, sides[(a + 1) % n] == INSIDE);
            if ia {
                out.push(old[a]);
            }
            if ia != ib {
                let lout = old[a].lout;
                out.push(if ia {
                    clipper.intersect(lout, new_line)
                } else {
                    clipper.intersect(new_line, lout)
                });
            }
        }
        let r2 = out
            .iter()
            .map(|v| squared_norm(&clipper.offset(&v.lam)))
            .fold(0.0, f64::max);
        let err = out.iter().map(|v| v.err).fold(0.0, f64::max);
        (out, r2, err)
    }

    /// Every neighbour the group filter lets the clip skip keeps the polygon: each vertex of
    /// the whole triangle and of every clipped polygon lies inside its bisector, by the exact
    /// test; and a group reported past the security radius holds a neighbour beyond it.
    /// Random seeds around a random triangle, every seed's cell clipped.
    #[test]
    fn group_filter_skips_only_neighbours_that_keep_the_polygon() {
        let mut rng = SplitMix64::new(5);
        let (mut skipped, mut kept, mut polygons) = (0, 0, 0);
        for round in 0..20 {
            let corners: Vec<Point<3>> = (0..3)
                .map(|_| std::array::from_fn(|_| rng.uniform(-1.0, 1.0)))
                .collect();
            let surface = Surface::try_new(corners, vec![[0, 1, 2]]).expect("one triangle");
            let points: Vec<Point<3>> = (0..80)
                .map(|_| std::array::from_fn(|_| rng.uniform(-1.5, 1.5)))
                .collect();
            let seeds = SeedIndex::build(&points, &crate::RvdConfig::default()).expect("seeds");
            let tri = Tri::new(&surface, 0);
            let mut clipper = Clipper::<3>::new();
            for i in 0..points.len() as u32 {
                let pi = seeds.points[i as usize];
                // The whole triangle, then the clipped cell.
                for clipped in [false, true] {
                    if clipped {
                        clipper.clip(&tri, i, &seeds);
                    } else {
                        clipper.gi = tri.corners.map(|c| squared_distance(c, &pi));
                        clipper.offsets = std::array::from_fn(|m| {
                            std::array::from_fn(|d| tri.corners[m][d] - pi[d])
                        });
                        clipper.reset_to_triangle();
                        for m in 0..3 {
                            clipper.ys[m] = Offset {
                                y: clipper.offsets[m],
                                r2: clipper.gi[m],
                            };
                        }
                    }
                    let n = clipper.count;
                    if n < 3 {
                        continue;
                    }
                    polygons += 1;
                    let r2 = clipper.ys[..n].iter().fold(0.0f64, |a, o| a.max(o.r2));
                    let err = clipper.poly[..n].iter().fold(0.0f64, |a, v| a.max(v.err));
                    let r_t2 = max3(clipper.gi[0], clipper.gi[1], clipper.gi[2]);
                    let bounds = Bounds::of(r2, err, r_t2);
                    let list = seeds.list(i);
                    for (g, group) in list.chunks(GROUP).enumerate() {
                        let (may_cut, past, _) = clipper.group_filter(group, &pi, &seeds, bounds);
                        for (lane, &j) in group.iter().enumerate() {
                            let pj = &seeds.points[j as usize];
                            if past && squared_distance(&pi, pj) > bounds.stop {
                                // Beyond the radius: nothing from here on needs a check.
                                break;
                            }
                            if may_cut >> lane & 1 == 1 {
                                kept += 1;
                                continue;
                            }
                            skipped += 1;
                            let gj = tri.corners.map(|c| squared_distance(c, pj));
                            let row = [0, 1, 2].map(|m| gj[m] - clipper.gi[m]);
                            let line = Line {
                                row,
                                abs: row.iter().map(|r| r.abs()).sum(),
                                g: gj,
                                code: j,
                            };
                            for v in &clipper.poly[..n] {
                                let side = exact_side(
                                    &clipper.lines,
                                    clipper.gi,
                                    i,
                                    v,
                                    &line,
                                    &seeds.original,
                                );
                                assert_eq!(side, 1, "round {round}, seed {i}, group {g}");
                            }
                        }
                        if past {
                            let beyond = group.iter().any(|&j| {
                                squared_distance(&pi, &seeds.points[j as usize]) > bounds.stop
                            });
                            assert!(beyond, "round {round}, seed {i}, group {g}");
                            break;
                        }
                    }
                }
            }
        }
        assert!(
            polygons > 500 && skipped > 1000 && kept > 500,
            "{polygons} {skipped} {kept}"
        );
    }

    fn same(a: &Vert, b: &Vert) -> bool {
        a.lam.map(f64::to_bits) == b.lam.map(f64::to_bits)
            && a.err.to_bits() == b.err.to_bits()
            && (a.lin, a.lout) == (b.lin, b.lout)
    }

    /// Random lines cut a triangle again and again; after every cut the polygon must be the
    /// walk order's, bit for bit (the integrators' fans start at vertex 0, so a rotation
    /// would change their sums' rounding), whichever vertex the inside run starts at.
    #[test]
    fn rebuild_keeps_the_walk_order() {
        let mut rng = SplitMix64::new(7);
        let mut clipper = Clipper::<3>::new();
        clipper.offsets = [[0.1, -0.2, 0.3], [1.3, 0.1, -0.2], [-0.4, 1.1, 0.5]];
        let mut cuts = 0;
        let mut rotated = 0;
        for round in 0..400 {
            clipper.reset_to_triangle();
            for m in 0..3 {
                let y = clipper.offsets[m];
                clipper.ys[m] = Offset {
                    y,
                    r2: squared_norm(&y),
                };
            }
            for _ in 0..8 {
                // A line through the triangle's middle, keeping about half of it.
                let row: [f64; 3] = std::array::from_fn(|_| rng.uniform(-1.0, 1.0));
                let mid = (row[0] + row[1] + row[2]) / 3.0;
                let row = row.map(|r| r - mid + rng.uniform(-0.2, 0.2));
                let n = clipper.count;
                let values: Vec<f64> = clipper.poly[..n]
                    .iter()
                    .map(|v| row[0] * v.lam[0] + row[1] * v.lam[1] + row[2] * v.lam[2])
                    .collect();
                let inside = values.iter().filter(|&&f| f > 0.0).count();
                if values.iter().any(|f| f.abs() < 1e-6) || inside == 0 || inside == n {
                    continue;
                }
                for (slot, f) in clipper.sides[..n].iter_mut().zip(&values) {
                    *slot = if *f > 0.0 { INSIDE } else { OUTSIDE };
                }
                rotated += usize::from(clipper.sides[0] == INSIDE);
                let line = Line {
                    row,
                    abs: row.iter().map(|r| r.abs()).sum(),
                    g: row,
                    code: round,
                };
                clipper.lines.push(line);
                let (r2, err) = clipper.rebuild(inside);
                // The rebuild swapped the old polygon into `next`.
                let old: Vec<Vert> = clipper.next[..n].to_vec();
                let sides: Vec<u8> = clipper.sides[..n].to_vec();
                let (want, want_r2, want_err) = walk_order(&clipper, &old, &sides);
                let got = clipper.polygon();
                assert_eq!(got.len(), want.len(), "round {round}");
                assert!(
                    got.iter().zip(&want).all(|(a, b)| same(a, b)),
                    "round {round}"
                );
                for (k, v) in got.iter().enumerate() {
                    let y = clipper.offset(&v.lam);
                    assert_eq!(clipper.ys[k].y, y, "round {round}, vertex {k}");
                    assert_eq!(clipper.ys[k].r2, squared_norm(&y));
                }
                assert_eq!((r2, err), (want_r2, want_err), "round {round}");
                cuts += 1;
            }
        }
        // Both layouts of the run (holding vertex 0 or not) were exercised, often.
        assert!(
            cuts > 1000 && rotated > 300 && cuts - rotated > 300,
            "{cuts} {rotated}"
        );
    }
}
