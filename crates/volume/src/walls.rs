//! The Voronoi walls: for a seed pair `(i, j)`, the planar region
//! `(In(S_new) − In(S_adv)) ∩ F_ij` of the Voronoi face `F_ij` (the part of the bisector
//! plane where `i` and `j` are the nearest seeds), and its cone volume.
//!
//! Seen from cell `i` (normal `n_ij` pointing into cell `j`), the boundary of `In(S) ∩ F_ij`
//! is the surface's arcs of the pair reversed (they run counter-clockwise around cell `i`'s
//! pieces on `S`) followed by the parts of `∂F_ij` inside `In(S)`. Every arc end is a triple
//! point where the cell of a third seed `k` meets the two, so it lies on the side of `F_ij`
//! carried by the Voronoi edge of `(i, j, k)`; and, going counter-clockwise around `F_ij`
//! (about `n_ij`), `∂F_ij` enters `In(S)` at each arc start and leaves it at the next arc end.
//! The wall loop is therefore
//!
//! ```text
//! − arcs(S_new) + arcs(S_adv) + in-portions(S_new) − in-portions(S_adv),
//! ```
//!
//! closed by construction. The closing rule, in order:
//!
//! 1. **Along a Voronoi edge** (the common case, no face needed). When every `S_new` arc
//!    start has an `S_adv` arc start with the same third seed `k`, and every `S_adv` end an
//!    `S_new` end likewise (one to one, the nearest among equals), the two in-portions differ
//!    by the segments joining these pairs, each along the Voronoi edge of `(i, j, k)` (a
//!    segment containing both triple points).
//! 2. **Around the Voronoi face.** Otherwise `F_ij` is computed locally: the bisector plane,
//!    within a window ([`FACE_WINDOW`]), clipped by the bisectors of `i` with every seed that
//!    neighbours `i` or `j` on either surface. The arc ends are located on its sides by their
//!    third seeds and the in-portions walked counter-clockwise through the Voronoi vertices.
//!    Each vertex, where the sides of seeds `c` and `d` meet, is recomputed as the point
//!    equidistant from `i, j, c, d` from the four seeds in sorted order, so every wall through
//!    it uses the same point and the cells' boundaries close. A surface without arc ends on
//!    the face (no arc, or closed arcs only) has `∂F_ij` wholly inside or wholly outside it:
//!    that is read from an adjacent face `F_ic` of cell `i` where the surface has arc ends
//!    (the shared side, the Voronoi edge of `(i, j, c)`, is inside iff the arc end before it
//!    counter-clockwise is a start), or else from the winding number of the surface about a
//!    point of the face.
//! 3. **Direct** (approximate). When the face does not carry an arc end's side, a walk leaves
//!    the window, or an end lies on a surface boundary: each "negative" point (`S_new` starts,
//!    `S_adv` ends) is joined to the nearest "positive" one left (`S_new` ends, `S_adv` starts)
//!    by a straight segment in the bisector plane.
//!
//! Rules 1 and 2 are exact up to rounding, rule 3 is not. Each wall is computed once per pair
//! and used with opposite signs for its two cells, so walls cancel in the sum over cells
//! whatever rule closed them. Not detected: a face lying wholly between the two surfaces
//! (neither surface crosses it), which needs a Voronoi face smaller than the gap.

use glam::DVec3;
use meniscus_mesh::TriMesh;

use crate::cells::{ArcEnd, CellSides, PairSide};

/// A Voronoi vertex on a closing path is recomputed from its four seeds only if `|det|` of
/// the 3×3 system (edge vectors from the first seed) exceeds this fraction of the product of
/// their lengths; otherwise the clipped position is kept.
pub const VERTEX_CONDITION: f64 = 1e-9;

/// The face of a pair is computed inside a square of its bisector plane centred at the mean
/// of the arc end points, of half-size this multiple of the larger of the two seeds'
/// distance and the end points' spread about the centre. A walk that reaches the square's
/// border falls back to rule 3.
pub const FACE_WINDOW: f64 = 4.0;

/// How the walls were closed, summed over walls.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct ClosingCounts {
    /// Walls closed along Voronoi edges (rule 1; exact).
    pub along_edge: usize,
    /// Walls closed around their Voronoi face (rule 2; exact).
    pub around_face: usize,
    /// Of these, surfaces whose inside status on a face came from a winding number.
    pub winding_numbers: usize,
    /// Faces found wholly between the surfaces and added as walls.
    pub between_faces: usize,
    /// Walls closed by straight segments (rule 3; approximate), and faces between the
    /// surfaces that could not be closed.
    pub direct: usize,
    /// End points left without a partner by rule 3 (only on non-manifold or inconsistent
    /// input); the wall loop is then left open about the seeds' midpoint.
    pub unpaired: usize,
}

impl ClosingCounts {
    /// Adds `other` into `self`.
    pub fn add(&mut self, other: &ClosingCounts) {
        self.along_edge += other.along_edge;
        self.around_face += other.around_face;
        self.winding_numbers += other.winding_numbers;
        self.between_faces += other.between_faces;
        self.direct += other.direct;
        self.unpaired += other.unpaired;
    }

    /// Whether every wall was closed exactly (rules 1 and 2 only).
    pub fn is_exact(&self) -> bool {
        self.direct == 0 && self.unpaired == 0
    }
}

/// One surface as the walls see it.
pub(crate) struct SurfaceView<'a> {
    pub cells: &'a CellSides,
    pub mesh: &'a TriMesh,
}

/// Everything a wall needs.
pub(crate) struct WallInput<'a> {
    pub seeds: &'a [DVec3],
    pub origin: DVec3,
    pub new: SurfaceView<'a>,
    pub adv: SurfaceView<'a>,
}

/// The arc ends of one surface on the face of `(i, c)`, seen from cell `i`.
#[derive(Clone, Copy)]
struct Ends<'a> {
    starts: &'a [ArcEnd],
    ends: &'a [ArcEnd],
}

impl Ends<'_> {
    fn is_empty(&self) -> bool {
        self.starts.is_empty() && self.ends.is_empty()
    }
}

const NO_ENDS: Ends<'static> = Ends {
    starts: &[],
    ends: &[],
};

impl<'a> SurfaceView<'a> {
    /// The pair data of `(a, b)`, stored with the smaller seed.
    fn pair(&self, a: usize, b: usize) -> Option<&'a PairSide> {
        self.pair_and_ends(a, b).0
    }

    /// The arc ends of `(i, c)` seen from cell `i` (the smaller seed stores the pair; seen
    /// from the larger one, every arc runs backwards, so starts and ends swap).
    fn ends(&self, i: usize, c: usize) -> Ends<'a> {
        self.pair_and_ends(i, c).1
    }

    /// The pair data of `(i, c)` and its arc ends seen from cell `i` ([`Self::pair`] and
    /// [`Self::ends`], reading the cell once).
    fn pair_and_ends(&self, i: usize, c: usize) -> (Option<&'a PairSide>, Ends<'a>) {
        let (lo, hi) = (i.min(c), i.max(c));
        let cell = self.cells.cell(lo);
        let Ok(k) = cell
            .pairs
            .binary_search_by_key(&(hi as u32), |p| p.neighbour)
        else {
            return (None, NO_ENDS);
        };
        let p = &cell.pairs[k];
        let range = |r: &std::ops::Range<u32>| &cell.arc_ends[r.start as usize..r.end as usize];
        let (starts, ends) = (range(&p.starts), range(&p.ends));
        let ends = if i < c {
            Ends { starts, ends }
        } else {
            Ends {
                starts: ends,
                ends: starts,
            }
        };
        (Some(p), ends)
    }
}

impl WallInput<'_> {
    /// Seeds that may bound the face of `(i, j)`: neighbours of either on either surface.
    fn candidates(&self, i: usize, j: usize) -> Vec<u32> {
        let mut all: Vec<u32> = [&self.new, &self.adv]
            .iter()
            .flat_map(|s| [s.cells.cell(i), s.cells.cell(j)])
            .flat_map(|c| c.neighbours.iter().copied())
            .filter(|&c| c as usize != i && c as usize != j)
            .collect();
        all.sort_unstable();
        all.dedup();
        all
    }
}

/// `W_ij = (1/3) A_ij · (m_ij − o)` for `i < j`, seen from cell `i` (`A_ij` the area vector of
/// the wall loop, `m_ij` the seeds' midpoint), and how it was closed.
pub(crate) fn wall_volume(
    input: &WallInput<'_>,
    i: usize,
    j: usize,
    between: &mut Vec<BetweenFace>,
) -> (f64, ClosingCounts) {
    let seeds = input.seeds;
    let m = 0.5 * (seeds[i] + seeds[j]);
    let (new, new_ends) = input.new.pair_and_ends(i, j);
    let (adv, adv_ends) = input.adv.pair_and_ends(i, j);
    let mut twice = DVec3::ZERO;
    if let Some(p) = new {
        twice -= p.twice_area;
    }
    if let Some(p) = adv {
        twice += p.twice_area;
    }
    let mut counts = ClosingCounts::default();
    if let Some(closing) = along_edges(new_ends, adv_ends, m) {
        twice += closing;
        counts.along_edge = 1;
    } else if let Some((closing, windings, found)) = around_face(input, i, j, new_ends, adv_ends, m)
    {
        twice += closing;
        counts.around_face = 1;
        counts.winding_numbers = windings;
        between.extend(found);
    } else {
        let (closing, unpaired) = direct(new_ends, adv_ends, m);
        twice += closing;
        counts.direct = 1;
        counts.unpaired = unpaired;
    }
    (twice.dot(m - input.origin) / 6.0, counts)
}

/// `(a − m) × (b − m)`: twice the area vector of the segment `a → b` about `m`.
fn segment(m: DVec3, a: DVec3, b: DVec3) -> DVec3 {
    (a - m).cross(b - m)
}

/// Index of the candidate nearest to `p` (the first in order among equals).
fn nearest<'a>(candidates: impl Iterator<Item = (usize, &'a ArcEnd)>, p: DVec3) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for (k, c) in candidates {
        let d = c.point.distance_squared(p);
        if best.is_none_or(|(_, bd)| d < bd) {
            best = Some((k, d));
        }
    }
    best.map(|(k, _)| k)
}

/// Rule 1: `Σ` of the closing segments if every end has a partner on the same Voronoi edge.
fn along_edges(new: Ends<'_>, adv: Ends<'_>, m: DVec3) -> Option<DVec3> {
    if new.starts.len() != adv.starts.len() || new.ends.len() != adv.ends.len() {
        return None;
    }
    let mut twice = DVec3::ZERO;
    for (from, to) in [(new.starts, adv.starts), (adv.ends, new.ends)] {
        let mut used = Taken::of(to.len());
        for a in from {
            let third = a.third?;
            let k = nearest(
                to.iter()
                    .enumerate()
                    .filter(|(k, b)| !used.get(*k) && b.third == Some(third)),
                a.point,
            )?;
            used.set(k);
            twice += segment(m, a.point, to[k].point);
        }
    }
    Some(twice)
}

/// Which of `n` candidates are taken: a bit mask up to 64 of them (a wall has a few arc
/// ends, so the common case allocates nothing), flags beyond.
enum Taken {
    Mask(u64),
    Flags(Vec<bool>),
}

impl Taken {
    fn of(n: usize) -> Self {
        if n <= 64 {
            Taken::Mask(0)
        } else {
            Taken::Flags(vec![false; n])
        }
    }

    fn get(&self, k: usize) -> bool {
        match self {
            Taken::Mask(mask) => mask >> k & 1 == 1,
            Taken::Flags(flags) => flags[k],
        }
    }

    fn set(&mut self, k: usize) {
        match self {
            Taken::Mask(mask) => *mask |= 1 << k,
            Taken::Flags(flags) => flags[k] = true,
        }
    }
}

/// Rule 3: each negative point to the nearest positive one left, straight; and the number of
/// points left unpaired.
fn direct(new: Ends<'_>, adv: Ends<'_>, m: DVec3) -> (DVec3, usize) {
    let negatives: Vec<&ArcEnd> = new.starts.iter().chain(adv.ends).collect();
    let positives: Vec<&ArcEnd> = new.ends.iter().chain(adv.starts).collect();
    let mut used = vec![false; positives.len()];
    let mut twice = DVec3::ZERO;
    let mut unpaired = 0;
    for a in &negatives {
        // Same Voronoi edge first, then any.
        let same = a.third.and_then(|t| {
            nearest(
                positives
                    .iter()
                    .enumerate()
                    .filter(|(k, b)| !used[*k] && b.third == Some(t))
                    .map(|(k, b)| (k, *b)),
                a.point,
            )
        });
        let pick = same.or_else(|| {
            nearest(
                positives
                    .iter()
                    .enumerate()
                    .filter(|(k, _)| !used[*k])
                    .map(|(k, b)| (k, *b)),
                a.point,
            )
        });
        match pick {
            Some(k) => {
                used[k] = true;
                twice += segment(m, a.point, positives[k].point);
            }
            None => unpaired += 1,
        }
    }
    unpaired += used.iter().filter(|u| !**u).count();
    (twice, unpaired)
}

/// Rule 2: the closing chain `in-portions(S_new) − in-portions(S_adv)` walked around the
/// computed face, the number of winding-number tests used, and the faces found wholly
/// between the surfaces (see [`BetweenFace`]).
///
/// The difference `χ_new − χ_adv` along `∂F_ij` is piecewise constant, changing at the arc
/// ends (`+1` at an `S_new` start or an `S_adv` end, `−1` at an `S_new` end or an `S_adv`
/// start); only the stretches where it is not zero are walked, so parts of the boundary
/// inside both surfaces (far parts of a large face, its window border) cancel symbolically.
fn around_face(
    input: &WallInput<'_>,
    i: usize,
    j: usize,
    new: Ends<'_>,
    adv: Ends<'_>,
    m: DVec3,
) -> Option<(DVec3, usize, Vec<BetweenFace>)> {
    let seeds = input.seeds;
    let points = [new.starts, new.ends, adv.starts, adv.ends]
        .into_iter()
        .flatten()
        .map(|e| e.point);
    let face = Face::new(i, j, &input.candidates(i, j), seeds, points)?;
    let mut windings = 0;
    // χ of each surface at the origin of the boundary parameter (the start of side 0), and
    // the arc ends as events.
    let mut events: Vec<(Located, i32)> = Vec::new();
    let mut at_origin = 0i32;
    for (surface, ends, sign) in [(&input.new, new, 1i32), (&input.adv, adv, -1i32)] {
        let located = face.locate(ends)?;
        let inside = match located.last() {
            // The last end before the origin (counter-clockwise, cyclically).
            Some(last) => last.start,
            None => {
                let (inside, winding) = face_inside(input, surface, i, j, &face)?;
                windings += usize::from(winding);
                inside
            }
        };
        at_origin += sign * i32::from(inside);
        events.extend(
            located
                .into_iter()
                .map(|l| (l, if l.start { sign } else { -sign })),
        );
    }
    events.sort_by(|x, y| {
        (x.0.side, x.0.t)
            .partial_cmp(&(y.0.side, y.0.t))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    let mut twice = DVec3::ZERO;
    let mut walked: Vec<(u32, i32)> = Vec::new();
    if events.is_empty() {
        if at_origin != 0 {
            twice +=
                f64::from(at_origin) * face.walk(None, None, m, seeds, at_origin, &mut walked)?;
        }
    } else {
        let mut difference = at_origin;
        for k in 0..events.len() {
            difference += events[k].1;
            if difference == 0 {
                continue;
            }
            let from = events[k].0;
            let to = events[(k + 1) % events.len()].0;
            let wraps = k + 1 == events.len();
            let path = face.walk(
                Some((from, wraps)),
                Some(to),
                m,
                seeds,
                difference,
                &mut walked,
            )?;
            twice += f64::from(difference) * path;
        }
        if difference != at_origin {
            return None;
        }
    }
    // A side walked whole where the surfaces differ, whose face carries no arc of either:
    // that face lies between the surfaces.
    walked.sort_unstable();
    let mut between = Vec::new();
    let mut g = 0;
    while g < walked.len() {
        let c = walked[g].0;
        let mut net = 0;
        while g < walked.len() && walked[g].0 == c {
            net += walked[g].1;
            g += 1;
        }
        if net == 0 {
            continue;
        }
        let c = c as usize;
        // The side is the Voronoi edge of (i, j, c): it bounds the faces of (i, c) and
        // (j, c) too.
        for other in [i, j] {
            let (a, b) = (other.min(c), other.max(c));
            if input.new.pair(a, b).is_none() && input.adv.pair(a, b).is_none() {
                between.push(BetweenFace {
                    seeds: [a as u32, b as u32],
                    difference: net.signum() as i8,
                    hint: face.side_midpoint(c as u32, seeds),
                });
            }
        }
    }
    Some((twice, windings, between))
}

/// A Voronoi face that no surface crosses but that lies inside one surface and outside the
/// other (found from the sides other walls walk), to be added as a whole wall.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct BetweenFace {
    /// The pair, smaller seed first.
    pub seeds: [u32; 2],
    /// `χ_new − χ_adv` on the face (±1).
    pub difference: i8,
    /// A point of the face (for its window).
    pub hint: DVec3,
}

/// The cone volume `W_ab` (seen from the smaller seed `a`) of a face wholly between the
/// surfaces; `None` if the face cannot be closed locally.
pub(crate) fn between_face_volume(input: &WallInput<'_>, face: &BetweenFace) -> Option<f64> {
    let [a, b] = face.seeds.map(|s| s as usize);
    let seeds = input.seeds;
    let m = 0.5 * (seeds[a] + seeds[b]);
    let polygon = Face::new(
        a,
        b,
        &input.candidates(a, b),
        seeds,
        std::iter::once(face.hint),
    )?;
    let mut walked = Vec::new();
    let twice = f64::from(face.difference) * polygon.walk(None, None, m, seeds, 0, &mut walked)?;
    Some(twice.dot(m - input.origin) / 6.0)
}

/// Whether `∂F_ij` lies inside a surface that has no arc end on it, from an adjacent face
/// of cell `i`, else from the winding number; the flag tells whether the winding number was
/// used.
fn face_inside(
    input: &WallInput<'_>,
    surface: &SurfaceView<'_>,
    i: usize,
    j: usize,
    face: &Face,
) -> Option<(bool, bool)> {
    for side in face.sides.iter().flatten() {
        let c = *side as usize;
        let ends = surface.ends(i, c);
        if ends.is_empty() {
            continue;
        }
        let points = ends.starts.iter().chain(ends.ends).map(|e| e.point);
        let Some(adjacent) = Face::new(i, c, &input.candidates(i, c), input.seeds, points) else {
            continue;
        };
        if let Some(inside) = adjacent.side_inside(ends, j as u32) {
            return Some((inside, false));
        }
    }
    let centroid = face.vertices.iter().copied().sum::<DVec3>() / face.vertices.len() as f64;
    Some((winding_number(surface.mesh, centroid) > 0.5, true))
}

/// The generalised winding number of a triangle surface about `x` (1 inside a closed
/// outward-oriented surface, 0 outside): the sum of the triangles' solid angles over `4π`
/// (Van Oosterom and Strackee's formula).
fn winding_number(mesh: &TriMesh, x: DVec3) -> f64 {
    let positions = mesh.positions();
    let mut total = 0.0;
    for &[a, b, c] in mesh.triangles() {
        let (a, b, c) = (
            positions[a as usize] - x,
            positions[b as usize] - x,
            positions[c as usize] - x,
        );
        let (la, lb, lc) = (a.length(), b.length(), c.length());
        let numerator = a.dot(b.cross(c));
        let denominator = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
        total += 2.0 * numerator.atan2(denominator);
    }
    total / (4.0 * std::f64::consts::PI)
}

/// The point equidistant from four distinct seeds, computed from them in increasing index
/// order (so it depends on the set only); `None` when they are too close to coplanar
/// ([`VERTEX_CONDITION`]).
pub(crate) fn voronoi_vertex(seeds: &[DVec3], mut set: [usize; 4]) -> Option<DVec3> {
    set.sort_unstable();
    if set.windows(2).any(|w| w[0] == w[1]) {
        return None;
    }
    let p0 = seeds[set[0]];
    let [u, v, w] = [set[1], set[2], set[3]].map(|s| seeds[s] - p0);
    let vw = v.cross(w);
    let det = u.dot(vw);
    let scale = u.length() * v.length() * w.length();
    if det.is_nan() || det.abs() <= VERTEX_CONDITION * scale {
        return None;
    }
    // y · u = |u|²/2 (and likewise for v, w): Cramer's rule.
    let y = (u.length_squared() * vw
        + v.length_squared() * w.cross(u)
        + w.length_squared() * u.cross(v))
        / (2.0 * det);
    let x = p0 + y;
    x.is_finite().then_some(x)
}

/// An arc end located on a face: its side, its parameter along the side, whether it starts
/// an arc, and the point.
#[derive(Clone, Copy)]
struct Located {
    side: usize,
    t: f64,
    start: bool,
    point: DVec3,
}

/// The Voronoi face of a pair `(i, j)`, locally: a convex polygon of the bisector plane,
/// counter-clockwise about `n_ij`, whose side `k` (from vertex `k` to `k + 1`) lies on the
/// bisector of `i` with seed `sides[k]` (`None`: the window's border).
struct Face {
    i: usize,
    j: usize,
    vertices: Vec<DVec3>,
    sides: Vec<Option<u32>>,
}

impl Face {
    /// The face within the window around `points`, clipped by the `candidates`' bisectors;
    /// `None` for coincident seeds or no point.
    fn new(
        i: usize,
        j: usize,
        candidates: &[u32],
        seeds: &[DVec3],
        points: impl Iterator<Item = DVec3> + Clone,
    ) -> Option<Self> {
        let (pi, pj) = (seeds[i], seeds[j]);
        let normal = (pj - pi).try_normalize()?;
        let m = 0.5 * (pi + pj);
        let count = points.clone().count();
        if count == 0 {
            return None;
        }
        let mean = points.clone().sum::<DVec3>() / count as f64;
        let centre = mean - normal * normal.dot(mean - m);
        let spread = points.map(|p| p.distance(centre)).fold(0.0, f64::max);
        let half = FACE_WINDOW * spread.max(pi.distance(pj));
        let u = normal.any_orthonormal_vector() * half;
        let w = normal.cross(u);
        let mut face = Face {
            i,
            j,
            vertices: vec![
                centre - u - w,
                centre + u - w,
                centre + u + w,
                centre - u + w,
            ],
            sides: vec![None; 4],
        };
        for &c in candidates {
            face.clip(c, seeds);
            if face.vertices.len() < 3 {
                return None;
            }
        }
        Some(face)
    }

    /// Keeps the side of the bisector of `i` and `c` nearer to `i`.
    fn clip(&mut self, c: u32, seeds: &[DVec3]) {
        let pi = seeds[self.i];
        let pc = seeds[c as usize];
        let a = pc - pi;
        let mid = 0.5 * (pi + pc);
        let s: Vec<f64> = self.vertices.iter().map(|x| a.dot(*x - mid)).collect();
        if s.iter().all(|&v| v <= 0.0) {
            return;
        }
        let n = self.vertices.len();
        let mut vertices = Vec::with_capacity(n + 1);
        let mut sides = Vec::with_capacity(n + 1);
        for k in 0..n {
            let l = (k + 1) % n;
            let (inside_k, inside_l) = (s[k] <= 0.0, s[l] <= 0.0);
            if inside_k {
                vertices.push(self.vertices[k]);
                sides.push(self.sides[k]);
            }
            if inside_k != inside_l {
                let t = s[k] / (s[k] - s[l]);
                vertices.push(self.vertices[k] + t * (self.vertices[l] - self.vertices[k]));
                // Leaving: the new side runs along the clip line; entering: along side k.
                sides.push(if inside_k { Some(c) } else { self.sides[k] });
            }
        }
        self.vertices = vertices;
        self.sides = sides;
    }

    /// The midpoint of the side on the bisector with seed `c` (the face's first vertex if
    /// there is none).
    fn side_midpoint(&self, c: u32, seeds: &[DVec3]) -> DVec3 {
        let n = self.vertices.len();
        self.side_of(c)
            .and_then(|k| Some(0.5 * (self.vertex(k, seeds)? + self.vertex((k + 1) % n, seeds)?)))
            .unwrap_or(self.vertices[0])
    }

    /// The side on the bisector with seed `c`.
    fn side_of(&self, c: u32) -> Option<usize> {
        self.sides.iter().position(|&s| s == Some(c))
    }

    /// Vertex `k` (where sides `k − 1` and `k` meet), recomputed from its four seeds; `None`
    /// on the window's border.
    fn vertex(&self, k: usize, seeds: &[DVec3]) -> Option<DVec3> {
        let n = self.vertices.len();
        let before = self.sides[(k + n - 1) % n]?;
        let after = self.sides[k]?;
        Some(
            voronoi_vertex(seeds, [self.i, self.j, before as usize, after as usize])
                .unwrap_or(self.vertices[k]),
        )
    }

    /// The arc ends located on the sides, in counter-clockwise order; `None` if one has no
    /// side here (or lies on a surface boundary).
    fn locate(&self, ends: Ends<'_>) -> Option<Vec<Located>> {
        let n = self.vertices.len();
        let mut out = Vec::with_capacity(ends.starts.len() + ends.ends.len());
        for (list, start) in [(ends.starts, true), (ends.ends, false)] {
            for e in list {
                let side = self.side_of(e.third?)?;
                let (a, b) = (self.vertices[side], self.vertices[(side + 1) % n]);
                let t = (e.point - a).dot(b - a) / (b - a).length_squared();
                out.push(Located {
                    side,
                    t,
                    start,
                    point: e.point,
                });
            }
        }
        out.sort_by(|x, y| {
            (x.side, x.t)
                .partial_cmp(&(y.side, y.t))
                .unwrap_or(std::cmp::Ordering::Equal)
        });
        Some(out)
    }

    /// `Σ (a − m) × (b − m)` along the boundary counter-clockwise from `from` to `to`
    /// (`wraps`: the stretch passes the origin of the parameter; both `None`: the whole
    /// boundary), through the vertices between; the seeds of the sides walked whole are
    /// pushed on `walked` with `weight`. `None` if the stretch crosses the window's border.
    fn walk(
        &self,
        from: Option<(Located, bool)>,
        to: Option<Located>,
        m: DVec3,
        seeds: &[DVec3],
        weight: i32,
        walked: &mut Vec<(u32, i32)>,
    ) -> Option<DVec3> {
        let n = self.vertices.len();
        let (Some((from, wraps)), Some(to)) = (from, to) else {
            let vertices: Vec<DVec3> = (0..n)
                .map(|k| self.vertex(k, seeds))
                .collect::<Option<_>>()?;
            for side in &self.sides {
                walked.push(((*side)?, weight));
            }
            return Some(
                (0..n)
                    .map(|k| segment(m, vertices[k], vertices[(k + 1) % n]))
                    .sum(),
            );
        };
        let mut twice = DVec3::ZERO;
        let mut last = from.point;
        let along_one_side = from.side == to.side && !wraps && to.t >= from.t;
        if !along_one_side {
            let mut k = (from.side + 1) % n;
            loop {
                let v = self.vertex(k, seeds)?;
                twice += segment(m, last, v);
                last = v;
                if k == to.side {
                    break;
                }
                walked.push((self.sides[k]?, weight));
                k = (k + 1) % n;
            }
        }
        twice += segment(m, last, to.point);
        Some(twice)
    }

    /// Whether the side on the bisector with `c` lies inside the surface whose arc ends on
    /// this face are `ends` (none of them on that side): the arc end before it,
    /// counter-clockwise, is a start.
    fn side_inside(&self, ends: Ends<'_>, c: u32) -> Option<bool> {
        let side = self.side_of(c)?;
        let located = self.locate(ends)?;
        if located.iter().any(|l| l.side == side) {
            return None;
        }
        let before = located
            .iter()
            .rev()
            .find(|l| l.side < side)
            .or_else(|| located.last())?;
        Some(before.start)
    }
}
