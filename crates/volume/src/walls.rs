//! The Voronoi walls: for a seed pair `(i, j)`, the planar region of their bisector plane
//! between the arcs the two surfaces trace on it, and its cone volume.
//!
//! The wall loop (oriented so that its area vector points from cell `i` into cell `j`) is
//! the `S_new` arcs reversed, the `S_adv` arcs forward, and closing paths that join arc end
//! points. The closing rule, in order:
//!
//! 1. **Along a Voronoi edge.** An `S_new` arc start and an `S_adv` arc start at triple
//!    points with the same third seed `k` both lie on the Voronoi edge of `(i, j, k)`: they
//!    are joined by the segment `S_new → S_adv` along it (the nearest such start when there
//!    are several). Likewise an `S_adv` arc end and an `S_new` arc end: `S_adv → S_new`.
//! 2. **Through a Voronoi vertex.** Every end point left over is paired, in order, with the
//!    nearest left-over point of opposite sign (the "negative" points are `S_new` starts and
//!    `S_adv` ends, the "positive" ones `S_new` ends and `S_adv` starts; a pair may come from
//!    one surface only, e.g. an arc `S_adv` has and `S_new` has not). When their third seeds
//!    `a ≠ b` are known, the path runs through the Voronoi vertex of `{i, j, a, b}` (the
//!    point equidistant from the four seeds, where the edges of `(i, j, a)` and `(i, j, b)`
//!    meet), which is exact when the two surfaces differ by one flip of the dual. The vertex
//!    is computed from the four seeds in sorted order, so every wall that uses it gets the
//!    same point.
//! 3. **Direct.** Otherwise (an arc at a surface boundary, a vertex too ill-conditioned or
//!    too far, see [`VERTEX_CONDITION`] and [`VERTEX_REACH`]), a straight segment in the
//!    bisector plane.
//!
//! Each wall is computed once per pair and used with opposite signs for its two cells, so
//! walls cancel in the sum over cells whatever rule closed them.

use glam::DVec3;

use crate::cells::{ArcEnd, PairSide};

/// A Voronoi vertex is used only if `|det|` of its 3×3 system (the edge vectors from the
/// first seed) exceeds this fraction of the product of their lengths: four seeds closer to
/// coplanar than that have their vertex too far or too ill-conditioned to route through.
pub const VERTEX_CONDITION: f64 = 1e-9;

/// A Voronoi vertex is used only if it lies within this multiple of the four seeds' diameter
/// from their centroid (the vertex of a dual flip between two nearby surfaces lies between
/// them, near the seeds; a far vertex means the arcs do not meet through it).
pub const VERTEX_REACH: f64 = 2.0;

/// How many closing paths of each kind the walls used.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct ClosingCounts {
    /// Segments along the Voronoi edge of a common triple (rule 1; exact).
    pub along_edge: usize,
    /// Paths through the Voronoi vertex of four seeds (rule 2; exact for one dual flip).
    pub through_vertex: usize,
    /// Straight segments (rule 3; approximate).
    pub direct: usize,
    /// End points left without a partner (a pair whose end points do not balance: only on
    /// non-manifold or inconsistent input); the wall loop is then left open about the seeds'
    /// midpoint.
    pub unpaired: usize,
}

impl ClosingCounts {
    /// Adds `other` into `self`.
    pub fn add(&mut self, other: &ClosingCounts) {
        self.along_edge += other.along_edge;
        self.through_vertex += other.through_vertex;
        self.direct += other.direct;
        self.unpaired += other.unpaired;
    }

    /// Whether every closing path is exact (rules 1 and 2 only).
    pub fn is_exact(&self) -> bool {
        self.direct == 0 && self.unpaired == 0
    }
}

/// Which surface and role a left-over end point has.
#[derive(Clone, Copy)]
struct Loose {
    end: ArcEnd,
    used: bool,
}

/// The cone volume `W_ij = (1/3) A_ij · (m_ij − o)` of the wall of `(i, j)` seen from cell `i`
/// (`A_ij` the area vector of the closed wall loop, `m_ij` the seeds' midpoint), and the
/// closing paths it used.
pub(crate) fn wall_volume(
    i: usize,
    j: usize,
    new: Option<&PairSide>,
    adv: Option<&PairSide>,
    seeds: &[DVec3],
    origin: DVec3,
) -> (f64, ClosingCounts) {
    let m = 0.5 * (seeds[i] + seeds[j]);
    let mut twice = DVec3::ZERO;
    let empty: &[ArcEnd] = &[];
    let (new_starts, new_ends) = new.map_or((empty, empty), |s| {
        twice -= s.twice_area;
        (&s.starts[..], &s.ends[..])
    });
    let (adv_starts, adv_ends) = adv.map_or((empty, empty), |s| {
        twice += s.twice_area;
        (&s.starts[..], &s.ends[..])
    });
    let mut counts = ClosingCounts::default();
    let segment = |a: DVec3, b: DVec3| (a - m).cross(b - m);

    // Rule 1, both kinds: negative points (`from`) meet positive points (`to`) on a common
    // Voronoi edge.
    let mut negatives: Vec<Loose> = Vec::new();
    let mut positives: Vec<Loose> = Vec::new();
    for (from, to) in [(new_starts, adv_starts), (adv_ends, new_ends)] {
        let mut to_used = vec![false; to.len()];
        for a in from {
            let best = a.third.and_then(|third| {
                nearest(
                    to.iter()
                        .enumerate()
                        .filter(|(k, b)| !to_used[*k] && b.third == Some(third)),
                    a.point,
                )
            });
            match best {
                Some(k) => {
                    to_used[k] = true;
                    twice += segment(a.point, to[k].point);
                    counts.along_edge += 1;
                }
                None => negatives.push(Loose {
                    end: *a,
                    used: false,
                }),
            }
        }
        positives.extend(
            to.iter()
                .zip(&to_used)
                .filter(|(_, used)| !**used)
                .map(|(b, _)| Loose {
                    end: *b,
                    used: false,
                }),
        );
    }

    // Rules 2 and 3: the rest, each negative point with the nearest positive one.
    for a in &negatives {
        let Some(k) = nearest(
            positives
                .iter()
                .enumerate()
                .filter(|(_, b)| !b.used)
                .map(|(k, b)| (k, &b.end)),
            a.end.point,
        ) else {
            counts.unpaired += 1;
            continue;
        };
        positives[k].used = true;
        let b = positives[k].end;
        match (a.end.third, b.third) {
            (Some(s), Some(t)) if s == t => {
                twice += segment(a.end.point, b.point);
                counts.along_edge += 1;
            }
            (Some(s), Some(t)) => match voronoi_vertex(seeds, [i, j, s as usize, t as usize]) {
                Some(v) => {
                    twice += segment(a.end.point, v) + segment(v, b.point);
                    counts.through_vertex += 1;
                }
                None => {
                    twice += segment(a.end.point, b.point);
                    counts.direct += 1;
                }
            },
            _ => {
                twice += segment(a.end.point, b.point);
                counts.direct += 1;
            }
        }
    }
    counts.unpaired += positives.iter().filter(|b| !b.used).count();
    (twice.dot(m - origin) / 6.0, counts)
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

/// The point equidistant from four seeds, if they are distinct, not too close to coplanar
/// ([`VERTEX_CONDITION`]) and the point not too far ([`VERTEX_REACH`]). Computed from the
/// seeds in increasing index order, so the result depends on the set only.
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
    let centroid = (u + v + w) / 4.0;
    let diameter = [u, v, w, u - v, v - w, w - u]
        .iter()
        .map(|e| e.length())
        .fold(0.0, f64::max);
    let x = p0 + y;
    (x.is_finite() && (y - centroid).length() <= VERTEX_REACH * diameter).then_some(x)
}
