//! How far each triangle of a surface is from the rest of it: the distance to the nearest
//! triangle that shares no vertex with it (a BVH over the triangles' boxes proposes the
//! candidates within a search radius).
//!
//! A caller that moves vertices can bound each move by a fraction of the clearance: if no
//! vertex of either of two triangles sharing no vertex moves farther than `f` times that
//! triangle's clearance, with `f < 1/2`, every point of each triangle (a convex combination
//! of its corners) moves at most that far, so the two stay at least `(1 − 2f)` times their
//! distance apart and cannot cross. Triangles that share a vertex are not covered: their
//! distance is zero.
//!
//! Distances are computed in f64 with the usual closest-point formulas (no exact arithmetic):
//! they are accurate to rounding relative to the coordinates, which is what a bound on moves
//! needs. For two triangles that already intersect the formula (the least distance between a
//! corner of one and the other, or between two edges) is not zero; a surface checked free of
//! self-intersections ([`crate::self_intersections`]) has no such pair.

use glam::DVec3;
use meniscus_mesh::TriMesh;
use obvhs::BvhBuildParams;
use obvhs::aabb::Aabb;
use obvhs::bvh2::builder::build_bvh2;
use rayon::prelude::*;

use crate::intersection::triangle_boxes;

/// Per triangle of `mesh`, the distance to the nearest triangle sharing no vertex with it,
/// or `radius` when there is none nearer (the search stops there: make it the largest
/// distance that matters to the caller). A triangle with an out-of-range vertex index gets 0
/// and is no one's neighbour; `radius` is clamped to `[0, ∞)` (NaN gives 0).
///
/// Results are the same bits whatever the number of threads.
pub fn triangle_clearances(mesh: &TriMesh, radius: f64) -> Vec<f64> {
    let radius = if radius > 0.0 { radius } else { 0.0 };
    let positions = mesh.positions();
    let triangles = mesh.triangles();
    let in_range = |t: &[u32; 3]| t.iter().all(|&v| (v as usize) < positions.len());
    let corners = |t: usize| -> [DVec3; 3] { triangles[t].map(|v| positions[v as usize]) };
    let usable: Vec<bool> = triangles.iter().map(in_range).collect();
    let boxes = triangle_boxes(mesh, &usable);
    if boxes.is_empty() {
        return Vec::new();
    }
    let mut build_time = std::time::Duration::ZERO;
    let bvh = build_bvh2(&boxes, BvhBuildParams::fast_build(), &mut build_time);
    // The query box grows by the radius, rounded up in f32 (with a relative margin far above
    // f32's rounding of the box itself), so no triangle within `radius` is missed.
    let pad = (radius * (1.0 + 1e-6)) as f32;
    (0..triangles.len())
        .into_par_iter()
        .map_init(Vec::new, |stack: &mut Vec<(f64, u32)>, t| {
            if !usable[t] {
                return 0.0;
            }
            let own = triangles[t];
            let a = corners(t);
            let query = Aabb::new(
                boxes[t].min - glam::Vec3A::splat(pad),
                boxes[t].max + glam::Vec3A::splat(pad),
            );
            // Nearest boxes first, so that `best` falls early and prunes the rest: a node
            // whose box lies `best` or more from the triangle's holds nothing nearer. The
            // minimum does not depend on the order the candidates come in.
            let mut best = radius;
            stack.clear();
            stack.push((0.0, 0));
            while let Some((distance, node)) = stack.pop() {
                if distance >= best {
                    continue;
                }
                let node = &bvh.nodes[node as usize];
                if !node.is_leaf() {
                    let before = stack.len();
                    for child in [node.first_index, node.first_index + 1] {
                        let aabb = &bvh.nodes[child as usize].aabb;
                        if query.intersect_aabb(aabb) {
                            stack.push((box_distance(&boxes[t], aabb), child));
                        }
                    }
                    // The nearer child on top.
                    if stack.len() == before + 2 && stack[before + 1].0 > stack[before].0 {
                        stack.swap(before, before + 1);
                    }
                    continue;
                }
                for k in node.first_index..node.first_index + node.prim_count {
                    let u = bvh.primitive_indices[k as usize] as usize;
                    if u == t
                        || !usable[u]
                        || triangles[u].iter().any(|v| own.contains(v))
                        || !query.intersect_aabb(&boxes[u])
                        // The boxes contain the triangles: their distance bounds theirs
                        // from below.
                        || box_distance(&boxes[t], &boxes[u]) >= best
                    {
                        continue;
                    }
                    best = best.min(triangle_distance(a, corners(u)));
                }
            }
            best
        })
        .collect()
}

/// The distance between two boxes (0 when they overlap), in f64.
fn box_distance(a: &Aabb, b: &Aabb) -> f64 {
    let mut d2 = 0.0;
    for axis in 0..3 {
        let gap = (f64::from(b.min[axis]) - f64::from(a.max[axis]))
            .max(f64::from(a.min[axis]) - f64::from(b.max[axis]))
            .max(0.0);
        d2 += gap * gap;
    }
    d2.sqrt()
}

/// The distance between two triangles that do not intersect: the least of the distances from
/// each corner of one to the other triangle and between their edges.
pub(crate) fn triangle_distance(a: [DVec3; 3], b: [DVec3; 3]) -> f64 {
    let mut best = f64::INFINITY;
    for k in 0..3 {
        best = best
            .min(point_triangle_distance_squared(a[k], b))
            .min(point_triangle_distance_squared(b[k], a));
        for m in 0..3 {
            best = best.min(segment_distance_squared(
                a[k],
                a[(k + 1) % 3],
                b[m],
                b[(m + 1) % 3],
            ));
        }
    }
    best.sqrt()
}

/// Squared distance from `p` to the closed triangle `t`: to its plane when `p` projects
/// inside it, else to the nearest edge (a degenerate triangle is its edges).
fn point_triangle_distance_squared(p: DVec3, t: [DVec3; 3]) -> f64 {
    let [a, b, c] = t;
    let normal = (b - a).cross(c - a);
    let n2 = normal.length_squared();
    if n2 > 0.0 {
        // Barycentric signs of the projection, from the sub-triangles' normals.
        let inside = [(a, b), (b, c), (c, a)]
            .iter()
            .all(|&(u, v)| (v - u).cross(p - u).dot(normal) >= 0.0);
        if inside {
            let h = (p - a).dot(normal);
            return h * h / n2;
        }
    }
    point_segment_distance_squared(p, a, b)
        .min(point_segment_distance_squared(p, b, c))
        .min(point_segment_distance_squared(p, c, a))
}

/// Squared distance from `p` to the closed segment `[a, b]`.
fn point_segment_distance_squared(p: DVec3, a: DVec3, b: DVec3) -> f64 {
    let d = b - a;
    let l2 = d.length_squared();
    let s = if l2 > 0.0 {
        ((p - a).dot(d) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + d * s - p).length_squared()
}

/// Squared distance between the closed segments `[p0, p1]` and `[q0, q1]`: the minimum of
/// `‖p0 + s d − q0 − t e‖²` over `[0, 1]²`, at the interior critical point when there is one
/// (non-parallel segments), else on the square's boundary, which is four point–segment
/// distances.
fn segment_distance_squared(p0: DVec3, p1: DVec3, q0: DVec3, q1: DVec3) -> f64 {
    let d = p1 - p0;
    let e = q1 - q0;
    let r = p0 - q0;
    let (dd, ee, de) = (d.length_squared(), e.length_squared(), d.dot(e));
    let denominator = dd * ee - de * de;
    // Away from parallel (relative to the lengths), solve the 2 × 2 normal equations.
    if denominator > 1e-12 * dd * ee {
        let (dr, er) = (d.dot(r), e.dot(r));
        let s = (de * er - ee * dr) / denominator;
        let t = (dd * er - de * dr) / denominator;
        if (0.0..=1.0).contains(&s) && (0.0..=1.0).contains(&t) {
            return (r + d * s - e * t).length_squared();
        }
    }
    point_segment_distance_squared(p0, q0, q1)
        .min(point_segment_distance_squared(p1, q0, q1))
        .min(point_segment_distance_squared(q0, p0, p1))
        .min(point_segment_distance_squared(q1, p0, p1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use meniscus_mesh::rng::SplitMix64;

    /// A brute-force oracle: the least distance between many points spread over each
    /// triangle (an upper bound that closes on the distance as the sampling refines).
    fn sampled_distance(a: [DVec3; 3], b: [DVec3; 3], n: usize) -> f64 {
        let points = |t: [DVec3; 3]| {
            let mut out = Vec::new();
            for i in 0..=n {
                for j in 0..=n - i {
                    let (u, v) = (i as f64 / n as f64, j as f64 / n as f64);
                    out.push(t[0] + (t[1] - t[0]) * u + (t[2] - t[0]) * v);
                }
            }
            out
        };
        let (pa, pb) = (points(a), points(b));
        pa.iter()
            .flat_map(|p| pb.iter().map(move |q| p.distance(*q)))
            .fold(f64::INFINITY, f64::min)
    }

    fn random_point(rng: &mut SplitMix64) -> DVec3 {
        DVec3::new(rng.next_f64(), rng.next_f64(), rng.next_f64())
    }

    #[test]
    fn triangle_distances_agree_with_dense_sampling() {
        let mut rng = SplitMix64::new(7);
        let mut checked = 0;
        while checked < 200 {
            let a = [0; 3].map(|_| random_point(&mut rng));
            let b = [0; 3].map(|_| random_point(&mut rng) + DVec3::new(0.6, 0.0, 0.0));
            if crate::intersection::triangles_intersect([0, 1, 2], a, [3, 4, 5], b) {
                continue;
            }
            let exact = triangle_distance(a, b);
            let sampled = sampled_distance(a, b, 40);
            // Sampling at 1/40 of the sides can only overestimate, by at most a spacing.
            let spacing = a.iter().chain(&b).map(|p| p.length()).fold(0.0, f64::max) * 2.0 / 40.0;
            assert!(exact <= sampled + 1e-12, "{exact} > {sampled}");
            assert!(sampled - exact <= spacing, "{exact} far below {sampled}");
            checked += 1;
        }
    }

    /// Two square grids of `n × n` cells, side 1, at heights 0 and `gap`, as one soup.
    fn two_sheets(n: usize, gap: f64) -> TriMesh {
        let mut positions = Vec::new();
        let mut triangles = Vec::new();
        for (sheet, z) in [0.0, gap].into_iter().enumerate() {
            let base = (sheet * (n + 1) * (n + 1)) as u32;
            for j in 0..=n {
                for i in 0..=n {
                    positions.push(DVec3::new(i as f64 / n as f64, j as f64 / n as f64, z));
                }
            }
            let v = |i: usize, j: usize| base + (j * (n + 1) + i) as u32;
            for j in 0..n {
                for i in 0..n {
                    triangles.push([v(i, j), v(i + 1, j), v(i + 1, j + 1)]);
                    triangles.push([v(i, j), v(i + 1, j + 1), v(i, j + 1)]);
                }
            }
        }
        TriMesh::new_unchecked(positions, triangles)
    }

    #[test]
    fn parallel_sheets_are_their_gap_apart() {
        // Within a sheet every triangle is at least a cell's diagonal from those sharing no
        // vertex with it... except along the diagonals, where it is 1/n / sqrt(2).
        let n = 8;
        let mesh = two_sheets(n, 0.01);
        let clearances = triangle_clearances(&mesh, 1.0);
        assert_eq!(clearances.len(), 4 * n * n);
        for (t, c) in clearances.iter().enumerate() {
            assert!((c - 0.01).abs() < 1e-15, "triangle {t}: {c}");
        }
        // Searched no farther than the radius.
        let far = two_sheets(n, 0.5);
        let within = std::f64::consts::FRAC_1_SQRT_2 / n as f64;
        for c in triangle_clearances(&far, 0.05) {
            assert!(c == 0.05 || (c - within).abs() < 1e-15, "{c}");
        }
    }

    /// Each clearance is the least distance to a triangle sharing no vertex, over all of
    /// them (the search radius aside), to the bit: a soup of random triangles, many sharing
    /// corners, searched at several radii.
    #[test]
    fn clearances_are_the_least_distance_over_all_triangles() {
        let mut rng = SplitMix64::new(5);
        let points: Vec<DVec3> = (0..300).map(|_| random_point(&mut rng)).collect();
        // Each triangle a point and two of its six nearest: small, near one another, many
        // sharing corners.
        let nearest = |a: usize| -> Vec<u32> {
            let mut others: Vec<u32> = (0..points.len() as u32)
                .filter(|&b| b as usize != a)
                .collect();
            others.sort_by(|&b, &c| {
                points[a]
                    .distance_squared(points[b as usize])
                    .total_cmp(&points[a].distance_squared(points[c as usize]))
            });
            others.truncate(6);
            others
        };
        let triangles: Vec<[u32; 3]> = (0..400)
            .filter_map(|_| {
                let a = (rng.next_u64() % 300) as usize;
                let near = nearest(a);
                let b = near[(rng.next_u64() % 6) as usize];
                let c = near[(rng.next_u64() % 6) as usize];
                (b != c).then_some([a as u32, b, c])
            })
            .collect();
        let mesh = TriMesh::new_unchecked(points, triangles);
        let corners = |t: &[u32; 3]| t.map(|v| mesh.positions()[v as usize]);
        for radius in [0.02, 0.08, 2.0] {
            let clearances = triangle_clearances(&mesh, radius);
            for (t, own) in mesh.triangles().iter().enumerate() {
                let brute = mesh
                    .triangles()
                    .iter()
                    .filter(|u| !u.iter().any(|v| own.contains(v)))
                    .map(|u| triangle_distance(corners(own), corners(u)))
                    .fold(radius, f64::min);
                assert_eq!(
                    clearances[t].to_bits(),
                    brute.to_bits(),
                    "triangle {t}, radius {radius}"
                );
            }
        }
    }

    /// Moves of at most 0.45 of each vertex's clearance (the least over its triangles), in
    /// random directions, leave two close sheets apart; 0.55 of it, two facing vertices
    /// towards each other, makes them cross.
    #[test]
    fn moves_within_the_clearance_do_not_cross() {
        let n = 6;
        let gap = 0.004;
        let mesh = two_sheets(n, gap);
        let clearances = triangle_clearances(&mesh, 1.0);
        let mut cap = vec![f64::INFINITY; mesh.vertex_count()];
        for (t, c) in mesh.triangles().iter().zip(&clearances) {
            for &v in t {
                cap[v as usize] = cap[v as usize].min(*c);
            }
        }
        let moved = |fraction: f64, direction: &mut dyn FnMut(usize) -> DVec3| {
            let mut m = mesh.clone();
            for (k, p) in m.positions_mut().iter_mut().enumerate() {
                *p += direction(k) * (fraction * cap[k]);
            }
            m
        };
        let mut rng = SplitMix64::new(3);
        for _ in 0..20 {
            let m = moved(0.45, &mut |_| rng.unit_vector());
            assert!(crate::self_intersections(&m).is_clean());
        }
        // The middle vertex of each sheet, pushed towards the other: two bumps that meet.
        let lower = (n + 1) * (n + 1);
        let middle = (n / 2) * (n + 1) + n / 2;
        let towards = |k: usize| match k {
            k if k == middle => DVec3::Z,
            k if k == lower + middle => -DVec3::Z,
            _ => DVec3::ZERO,
        };
        assert!(crate::self_intersections(&moved(0.45, &mut { towards })).is_clean());
        assert!(!crate::self_intersections(&moved(0.55, &mut { towards })).is_clean());
    }

    #[test]
    fn closest_features_of_every_kind() {
        let tri = [DVec3::ZERO, DVec3::X, DVec3::Y];
        // A corner above the face, beside an edge, beyond a corner.
        let shifted = |o: DVec3| tri.map(|p| p * 0.1 + o);
        let check = |b: [DVec3; 3], expected: f64| {
            let d = triangle_distance(tri, b);
            assert!((d - expected).abs() < 1e-14, "{d} against {expected}");
            assert_eq!(d.to_bits(), triangle_distance(tri, b).to_bits());
        };
        check(shifted(DVec3::new(0.2, 0.2, 0.5)), 0.5);
        check(shifted(DVec3::new(0.5, -0.3, 0.0)), 0.2);
        let away = [
            DVec3::new(-0.3, -0.4, 0.0),
            DVec3::new(-0.4, -0.4, 0.0),
            DVec3::new(-0.3, -0.5, 0.0),
        ];
        check(away, 0.5);
        // Crossed edges: the segment from (0.5, -0.5, 1) to (0.5, 0.5, 1) over the edge x.
        let crossing = [
            DVec3::new(0.5, -0.5, 1.0),
            DVec3::new(0.5, 0.5, 1.0),
            DVec3::new(0.5, 0.0, 3.0),
        ];
        check(crossing, 1.0);
        // A degenerate triangle is its edges.
        let flat = [
            DVec3::new(0.0, 0.0, 2.0),
            DVec3::new(1.0, 0.0, 2.0),
            DVec3::new(2.0, 0.0, 2.0),
        ];
        check(flat, 2.0);
    }
}
