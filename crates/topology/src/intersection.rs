//! Self-intersection check of a triangle surface: a BVH (obvhs) over the triangles' boxes
//! proposes candidate pairs, and exact orientation predicates (`robust`) decide each one, so
//! the verdict never depends on rounding.
//!
//! What counts as an intersection: two triangles that share no vertex and touch at all (even
//! at a single point); two triangles that share one vertex and meet anywhere else; two
//! triangles that share an edge and fold onto each other (coplanar, on the same side of the
//! edge); two triangles with the same three vertices. A degenerate triangle (collinear
//! corners) is reported on its own, not paired.

use std::collections::{HashMap, HashSet};

use glam::{DVec3, Vec3A};
use meniscus_mesh::TriMesh;
use obvhs::BvhBuildParams;
use obvhs::aabb::Aabb;
use obvhs::bvh2::builder::build_bvh2;
use rayon::prelude::*;
use robust::{Coord, Coord3D, orient2d, orient3d};

/// What the check found.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct IntersectionReport {
    /// Intersecting triangle pairs `(first, second)` with `first < second`, sorted.
    pub pairs: Vec<(u32, u32)>,
    /// Triangles whose three corners are collinear (or coincide), sorted.
    pub degenerate: Vec<u32>,
}

impl IntersectionReport {
    /// No intersection and no degenerate triangle.
    pub fn is_clean(&self) -> bool {
        self.pairs.is_empty() && self.degenerate.is_empty()
    }
}

/// The sign of an exact predicate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Sign {
    Negative,
    Zero,
    Positive,
}

fn sign(x: f64) -> Sign {
    if x > 0.0 {
        Sign::Positive
    } else if x < 0.0 {
        Sign::Negative
    } else {
        Sign::Zero
    }
}

fn c3(p: DVec3) -> Coord3D<f64> {
    Coord3D {
        x: p.x,
        y: p.y,
        z: p.z,
    }
}

fn orient(a: DVec3, b: DVec3, c: DVec3, d: DVec3) -> Sign {
    sign(orient3d(c3(a), c3(b), c3(c), c3(d)))
}

/// Finds every self-intersection of `mesh` (any soup whose indices are in range; triangles
/// with an out-of-range index are skipped). Parallel over triangles; the report is the same
/// for any thread count.
pub fn self_intersections(mesh: &TriMesh) -> IntersectionReport {
    check(mesh, None)
}

/// The report of `mesh`, given `previous`, the report of the same triangles before the
/// vertices flagged in `moved` (one flag per vertex) moved: the verdicts on triangles none
/// of whose corners moved are kept, and only the triangles with a moved corner are checked
/// again, against every other. When `previous` is [`self_intersections`] of the earlier
/// positions, the result is [`self_intersections`] of `mesh`, for a fraction of its cost when
/// few vertices moved (rounds that pull back the vertices around crossings). A `moved` of
/// the wrong length counts every vertex as moved.
pub fn self_intersections_after_moves(
    mesh: &TriMesh,
    previous: &IntersectionReport,
    moved: &[bool],
) -> IntersectionReport {
    if moved.len() != mesh.vertex_count() {
        return self_intersections(mesh);
    }
    let changed: Vec<bool> = mesh
        .triangles()
        .iter()
        .map(|t| {
            t.iter()
                .any(|&v| moved.get(v as usize).copied().unwrap_or(true))
        })
        .collect();
    check(mesh, Some((previous, &changed)))
}

/// The report of `mesh`, given `report`, the report of `previous`, a surface that shares
/// some of its triangles (the same surface refined again with a few more vertices spared): a
/// triangle of `mesh` whose three corner positions (bits) are those of one triangle of
/// `previous` keeps that triangle's verdicts against every other such triangle, and only the
/// others are checked again, against every triangle. A verdict depends on the corners'
/// positions and on which corners two triangles share; when no two vertices of either
/// surface share a position, sharing a corner is sharing a position, so when `report` is
/// [`self_intersections`] of `previous` the result is [`self_intersections`] of `mesh`.
/// When two vertices of either surface do share one, every triangle is checked.
pub fn self_intersections_since(
    mesh: &TriMesh,
    previous: &TriMesh,
    report: &IntersectionReport,
) -> IntersectionReport {
    if !distinct_positions(mesh) || !distinct_positions(previous) {
        return self_intersections(mesh);
    }
    let key = |surface: &TriMesh, t: &[u32; 3]| -> Option<[[u64; 3]; 3]> {
        let positions = surface.positions();
        let mut corners = [[0u64; 3]; 3];
        for (corner, &v) in corners.iter_mut().zip(t) {
            *corner = positions.get(v as usize)?.to_array().map(f64::to_bits);
        }
        corners.sort_unstable();
        Some(corners)
    };
    // Previous triangle by corner positions; a repeated one matches none.
    let mut by_corners: HashMap<[[u64; 3]; 3], u32> =
        HashMap::with_capacity(previous.triangle_count());
    let mut repeated = HashSet::new();
    for (t, triangle) in previous.triangles().iter().enumerate() {
        if let Some(k) = key(previous, triangle)
            && by_corners.insert(k, t as u32).is_some()
        {
            repeated.insert(k);
        }
    }
    for k in &repeated {
        by_corners.remove(k);
    }
    let none = u32::MAX;
    let mut counterpart: Vec<u32> = mesh
        .triangles()
        .iter()
        .map(|t| {
            key(mesh, t)
                .and_then(|k| by_corners.get(&k).copied())
                .unwrap_or(none)
        })
        .collect();
    // Back from previous triangles; two triangles of `mesh` on one previous triangle match
    // neither.
    let mut back = vec![none; previous.triangle_count()];
    let mut shared = vec![false; previous.triangle_count()];
    for (t, &c) in counterpart.iter().enumerate() {
        if c != none {
            let slot = &mut back[c as usize];
            shared[c as usize] |= *slot != none;
            *slot = t as u32;
        }
    }
    for c in counterpart.iter_mut() {
        if *c != none && shared[*c as usize] {
            *c = none;
        }
    }
    // (A report naming a triangle `previous` lacks keeps nothing of it.)
    let kept = |c: u32| -> Option<u32> {
        let c = c as usize;
        (c < back.len() && !shared[c] && back[c] != none).then_some(back[c])
    };
    let mut mapped = IntersectionReport {
        pairs: report
            .pairs
            .iter()
            .filter_map(|&(a, b)| {
                let (a, b) = (kept(a)?, kept(b)?);
                Some((a.min(b), a.max(b)))
            })
            .collect(),
        degenerate: report.degenerate.iter().filter_map(|&t| kept(t)).collect(),
    };
    mapped.pairs.sort_unstable();
    mapped.degenerate.sort_unstable();
    let changed: Vec<bool> = counterpart.iter().map(|&c| c == none).collect();
    check(mesh, Some((&mapped, &changed)))
}

/// Whether no two vertices of `mesh` have the same position (bits).
fn distinct_positions(mesh: &TriMesh) -> bool {
    let mut bits: Vec<[u64; 3]> = mesh
        .positions()
        .iter()
        .map(|p| p.to_array().map(f64::to_bits))
        .collect();
    bits.sort_unstable();
    bits.windows(2).all(|w| w[0] != w[1])
}

/// The check, of every triangle, or (with `since`) of the changed triangles only, the
/// verdicts on the others kept from the earlier report.
fn check(mesh: &TriMesh, since: Option<(&IntersectionReport, &[bool])>) -> IntersectionReport {
    let positions = mesh.positions();
    let triangles: Vec<[u32; 3]> = mesh.triangles().to_vec();
    let in_range = |t: &[u32; 3]| t.iter().all(|&v| (v as usize) < positions.len());
    let corners = |t: usize| -> [DVec3; 3] { triangles[t].map(|v| positions[v as usize]) };
    let checked = |t: usize| since.is_none_or(|(_, changed)| changed[t]);

    let mut degenerate: Vec<u32> = (0..triangles.len())
        .filter(|&t| checked(t) && in_range(&triangles[t]) && is_degenerate(corners(t)))
        .map(|t| t as u32)
        .collect();
    if let Some((previous, changed)) = since {
        degenerate.extend(
            previous
                .degenerate
                .iter()
                .filter(|&&t| !changed[t as usize]),
        );
        degenerate.sort_unstable();
    }
    let usable: Vec<bool> = (0..triangles.len())
        .map(|t| in_range(&triangles[t]) && degenerate.binary_search(&(t as u32)).is_err())
        .collect();

    let boxes = triangle_boxes(mesh, &usable);
    if boxes.is_empty() {
        return IntersectionReport {
            pairs: Vec::new(),
            degenerate,
        };
    }
    let mut build_time = std::time::Duration::ZERO;
    let bvh = build_bvh2(&boxes, BvhBuildParams::fast_build(), &mut build_time);

    // Each pair is tested from its first triangle, or, when only its second is checked,
    // from that one.
    let queries: Vec<usize> = (0..triangles.len()).filter(|&t| checked(t)).collect();
    let mut pairs: Vec<(u32, u32)> = queries
        .into_par_iter()
        .flat_map_iter(|t| {
            let mut found = Vec::new();
            if usable[t] {
                bvh.aabb_traverse(boxes[t], |bvh, node| {
                    let node = &bvh.nodes[node as usize];
                    for k in node.first_index..node.first_index + node.prim_count {
                        let u = bvh.primitive_indices[k as usize] as usize;
                        if (u > t || (u < t && !checked(u)))
                            && usable[u]
                            && boxes[t].intersect_aabb(&boxes[u])
                            && triangles_intersect(
                                triangles[t],
                                corners(t),
                                triangles[u],
                                corners(u),
                            )
                        {
                            found.push((t.min(u) as u32, t.max(u) as u32));
                        }
                    }
                    true
                });
                found.sort_unstable();
            }
            found
        })
        .collect();
    if let Some((previous, changed)) = since {
        pairs.extend(
            previous
                .pairs
                .iter()
                .filter(|&&(a, b)| !changed[a as usize] && !changed[b as usize]),
        );
        pairs.sort_unstable();
    }
    IntersectionReport { pairs, degenerate }
}

/// Per triangle of `mesh`, an f32 box that contains it ([`conservative_box`]), or, where
/// `usable` is false, a box far away that callers skip anyway.
pub(crate) fn triangle_boxes(mesh: &TriMesh, usable: &[bool]) -> Vec<Aabb> {
    let positions = mesh.positions();
    mesh.triangles()
        .iter()
        .zip(usable)
        .map(|(t, &usable)| {
            if usable {
                conservative_box(&t.map(|v| positions[v as usize]))
            } else {
                Aabb::new(Vec3A::splat(f32::MAX), Vec3A::splat(f32::MAX))
            }
        })
        .collect()
}

/// An f32 box that contains the f64 triangle: each bound rounded outwards.
pub(crate) fn conservative_box(corners: &[DVec3; 3]) -> Aabb {
    let lo = corners[0].min(corners[1]).min(corners[2]);
    let hi = corners[0].max(corners[1]).max(corners[2]);
    let down = |x: f64| {
        let f = x as f32;
        if f as f64 > x { f.next_down() } else { f }
    };
    let up = |x: f64| {
        let f = x as f32;
        if (f as f64) < x { f.next_up() } else { f }
    };
    Aabb::new(
        Vec3A::new(down(lo.x), down(lo.y), down(lo.z)),
        Vec3A::new(up(hi.x), up(hi.y), up(hi.z)),
    )
}

/// Collinear or coincident corners, decided exactly: every axis projection is degenerate.
fn is_degenerate([a, b, c]: [DVec3; 3]) -> bool {
    (0..3).all(|axis| projected_orient(a, b, c, axis) == Sign::Zero)
}

/// `orient2d` of the points with coordinate `axis` dropped.
fn projected_orient(a: DVec3, b: DVec3, c: DVec3, axis: usize) -> Sign {
    let p = |v: DVec3| {
        let (x, y) = match axis {
            0 => (v.y, v.z),
            1 => (v.z, v.x),
            _ => (v.x, v.y),
        };
        Coord { x, y }
    };
    sign(orient2d(p(a), p(b), p(c)))
}

/// Exact test of two non-degenerate triangles given with their vertex indices.
pub(crate) fn triangles_intersect(
    ti: [u32; 3],
    a: [DVec3; 3],
    tj: [u32; 3],
    b: [DVec3; 3],
) -> bool {
    // The shared corners as (index in ti, index in tj); no allocation on this hot path.
    let mut shared = [(0usize, 0usize); 9];
    let mut count = 0;
    for (i, vi) in ti.iter().enumerate() {
        for (j, vj) in tj.iter().enumerate() {
            if vi == vj {
                shared[count] = (i, j);
                count += 1;
            }
        }
    }
    let shared = &shared[..count];
    match shared.len() {
        0 => {
            // A triangle strictly on one side of the other's plane meets it nowhere: each
            // corner's side is computed once, not once per edge through it.
            let sides_a = a.map(|p| orient(b[0], b[1], b[2], p));
            if strictly_one_side(sides_a) {
                return false;
            }
            let sides_b = b.map(|p| orient(a[0], a[1], a[2], p));
            if strictly_one_side(sides_b) {
                return false;
            }
            (0..3).any(|k| segment_meets_triangle(a[k], a[(k + 1) % 3], b))
                || (0..3).any(|k| segment_meets_triangle(b[k], b[(k + 1) % 3], a))
        }
        1 => {
            // The edges opposite the shared vertex decide (see the module documentation).
            // When one triangle's other corners lie strictly on one side of the other's
            // plane, it meets that plane at the shared vertex only, so neither edge can meet
            // the other triangle: the common case on a surface, settled by two predicates.
            let (i, j) = shared[0];
            let (p, q) = (a[(i + 1) % 3], a[(i + 2) % 3]);
            let sides = [orient(b[0], b[1], b[2], p), orient(b[0], b[1], b[2], q)];
            if sides[0] != Sign::Zero && sides[0] == sides[1] {
                return false;
            }
            segment_meets_triangle(p, q, b)
                || segment_meets_triangle(b[(j + 1) % 3], b[(j + 2) % 3], a)
        }
        2 => {
            // Shared edge (p, q); the third corners fold onto each other only when coplanar
            // and on the same side of the edge.
            let (i0, _) = shared[0];
            let (i1, _) = shared[1];
            let p = a[i0];
            let q = a[i1];
            let c = a[3 - i0 - i1];
            let j_other = (0..3)
                .find(|j| !shared.iter().any(|s| s.1 == *j))
                .unwrap_or(0);
            let d = b[j_other];
            if orient(a[0], a[1], a[2], d) != Sign::Zero {
                return false;
            }
            // A point off the common plane: along the axis of the normal's largest component.
            let normal = (a[1] - a[0]).cross(a[2] - a[0]);
            let axis = normal.abs().max_position();
            let mut off = p;
            off[axis] += 1.0 + p[axis].abs();
            let side_c = orient(p, q, off, c);
            let side_d = orient(p, q, off, d);
            side_c == side_d && side_c != Sign::Zero
        }
        _ => true,
    }
}

/// Whether three orientations are all positive or all negative.
fn strictly_one_side(sides: [Sign; 3]) -> bool {
    sides[0] != Sign::Zero && sides[0] == sides[1] && sides[1] == sides[2]
}

/// Whether the closed segment `[p, q]` meets the closed, non-degenerate triangle `t`.
fn segment_meets_triangle(p: DVec3, q: DVec3, t: [DVec3; 3]) -> bool {
    let [a, b, c] = t;
    let op = orient(a, b, c, p);
    let oq = orient(a, b, c, q);
    if op != Sign::Zero && op == oq {
        return false;
    }
    if op == Sign::Zero && oq == Sign::Zero {
        return coplanar_segment_meets_triangle(p, q, t);
    }
    // The segment crosses (or touches) the plane at one point; the line through p and q
    // passes through the closed triangle iff the three edge orientations do not disagree.
    let s = [orient(p, q, a, b), orient(p, q, b, c), orient(p, q, c, a)];
    !(s.contains(&Sign::Positive) && s.contains(&Sign::Negative))
}

/// The coplanar case, in the axis projection where the triangle stays non-degenerate (an
/// affine bijection of the plane, so every relation is kept exactly).
fn coplanar_segment_meets_triangle(p: DVec3, q: DVec3, t: [DVec3; 3]) -> bool {
    let [a, b, c] = t;
    let Some(axis) = (0..3).find(|&axis| projected_orient(a, b, c, axis) != Sign::Zero) else {
        return false;
    };
    let o = |u: DVec3, v: DVec3, w: DVec3| projected_orient(u, v, w, axis);
    let inside = |x: DVec3| {
        let s = [o(a, b, x), o(b, c, x), o(c, a, x)];
        !(s.contains(&Sign::Positive) && s.contains(&Sign::Negative))
    };
    if inside(p) || inside(q) {
        return true;
    }
    (0..3).any(|k| segments_meet_2d(p, q, t[k], t[(k + 1) % 3], axis))
}

/// Whether the closed segments `[p, q]` and `[r, s]` of one plane meet (projection `axis`).
fn segments_meet_2d(p: DVec3, q: DVec3, r: DVec3, s: DVec3, axis: usize) -> bool {
    let o = |u: DVec3, v: DVec3, w: DVec3| projected_orient(u, v, w, axis);
    let (d1, d2, d3, d4) = (o(r, s, p), o(r, s, q), o(p, q, r), o(p, q, s));
    let opposite = |x: Sign, y: Sign| {
        (x == Sign::Positive && y == Sign::Negative) || (x == Sign::Negative && y == Sign::Positive)
    };
    if opposite(d1, d2) && opposite(d3, d4) {
        return true;
    }
    // Collinear contacts: a point on the other segment (collinear and within its box).
    let within = |u: DVec3, v: DVec3, x: DVec3| {
        (0..3).all(|k| x[k] >= u[k].min(v[k]) && x[k] <= u[k].max(v[k]))
    };
    (d1 == Sign::Zero && within(r, s, p))
        || (d2 == Sign::Zero && within(r, s, q))
        || (d3 == Sign::Zero && within(p, q, r))
        || (d4 == Sign::Zero && within(p, q, s))
}

#[cfg(test)]
mod tests {
    use super::*;
    use meniscus_mesh::rng::SplitMix64;

    /// A corner of the coarse lattice `{0, 1/4, 1/2, 3/4}³`, where corners on the other
    /// triangle's plane, touching edges and coplanar pairs are common.
    fn lattice_corner(rng: &mut SplitMix64) -> DVec3 {
        let mut q = || (rng.uniform(0.0, 4.0).floor()) / 4.0;
        DVec3::new(q(), q(), q())
    }

    /// Runs `case` 20,000 times (its draw number given); each gives the pair's triangles,
    /// the verdict and what the edge tests alone decide, or `None` to skip. They must agree,
    /// and both outcomes must be common.
    fn check_against_edge_tests(
        seed: u64,
        mut case: impl FnMut(&mut SplitMix64, usize) -> Option<([[DVec3; 3]; 2], bool, bool)>,
    ) {
        let mut rng = SplitMix64::new(seed);
        let (mut meeting, mut apart) = (0, 0);
        for n in 0..20_000 {
            let Some(([a, b], verdict, edges)) = case(&mut rng, n) else {
                continue;
            };
            assert_eq!(verdict, edges, "{a:?} {b:?}");
            if edges { meeting += 1 } else { apart += 1 }
        }
        assert!(
            meeting > 1000 && apart > 1000,
            "{meeting} meeting, {apart} apart"
        );
    }

    /// Two triangles sharing no vertex are decided as the six edge-against-triangle tests
    /// alone decide them, with the rejection of a triangle wholly on one side of the other's
    /// plane first.
    #[test]
    fn the_plane_side_rejection_agrees_with_the_edge_tests() {
        check_against_edge_tests(11, |rng, _| {
            let a = [(); 3].map(|_| lattice_corner(rng));
            let b = [(); 3].map(|_| lattice_corner(rng));
            if is_degenerate(a) || is_degenerate(b) {
                return None;
            }
            let edges = (0..3).any(|k| segment_meets_triangle(a[k], a[(k + 1) % 3], b))
                || (0..3).any(|k| segment_meets_triangle(b[k], b[(k + 1) % 3], a));
            let verdict = triangles_intersect([0, 1, 2], a, [3, 4, 5], b);
            Some(([a, b], verdict, edges))
        });
    }

    /// Two triangles sharing one vertex are decided as the two tests of the edges opposite
    /// it alone decide them, with the rejection of a triangle whose other corners lie
    /// strictly on one side of the other's plane first, the shared vertex in every position
    /// of either triangle.
    #[test]
    fn the_shared_vertex_rejection_agrees_with_the_edge_tests() {
        check_against_edge_tests(12, |rng, n| {
            let s = lattice_corner(rng);
            let (i, j) = (n % 3, (n / 3) % 3);
            let mut a = [(); 3].map(|_| lattice_corner(rng));
            let mut b = [(); 3].map(|_| lattice_corner(rng));
            a[i] = s;
            b[j] = s;
            if is_degenerate(a)
                || is_degenerate(b)
                || a.iter().filter(|&&p| b.contains(&p)).count() != 1
            {
                return None;
            }
            let (mut ti, mut tj) = ([0, 1, 2], [3, 4, 5]);
            ti[i] = 9;
            tj[j] = 9;
            let edges = segment_meets_triangle(a[(i + 1) % 3], a[(i + 2) % 3], b)
                || segment_meets_triangle(b[(j + 1) % 3], b[(j + 2) % 3], a);
            Some(([a, b], triangles_intersect(ti, a, tj, b), edges))
        });
    }
}
