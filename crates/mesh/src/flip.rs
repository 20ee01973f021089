//! Edge flips that raise the smallest angle: a mutating filter that keeps every vertex.
//!
//! [`flip_edges`] replaces the diagonal `ab` of two triangles `abc`, `bad` by `cd` where the
//! worse of the two new triangles has a larger smallest angle than the worse of the two old
//! ones, and the two old triangles are nearly coplanar (their normals within
//! [`FlipConfig::max_normal_angle_deg`]). It is for surfaces a flow has sheared: the
//! triangles' corners follow the flow, the long diagonals of the sheared quads get shorter,
//! and no vertex is added or moved. A flip moves the surface by at most the height of the
//! tetrahedron `abcd`, so it changes the enclosed volume (by that tetrahedron's volume) and
//! can, where another part of the surface lies closer than that, make the surface cross
//! itself: callers that need either check afterwards.
//!
//! Each flip strictly raises the smaller of the two smallest angles it replaces, so the
//! sorted list of the triangles' smallest angles rises with every flip and the passes end;
//! [`MAX_PASSES`] bounds them all the same. A pass after the first visits only the edges
//! whose decision may have changed since the pass before, which flips what a visit of every
//! edge would (a test compares the two).

use std::collections::{HashMap, HashSet};

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::filter::{FilterError, check_spared, normal_bound_cos};
use crate::quality::angles_deg;
use crate::{Adjacency, TriMesh};

/// Passes at most (each flips every edge it may whose triangles no other flip of the pass
/// touched).
const MAX_PASSES: usize = 64;

/// Relative margin by which a flip must raise the smallest angle: below it, two diagonals of
/// a nearly cocircular quad are taken as equal and the edge stays.
const ANGLE_GAIN_MARGIN: f64 = 1e-9;

/// Which edges [`flip_edges`] may flip.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FlipConfig {
    /// The largest angle, in degrees, between the normals of the two triangles of an edge
    /// (and between either new triangle's normal and theirs) at which it is flipped (default
    /// 10): a flip across a sharper crease would cut the crease off.
    pub max_normal_angle_deg: f64,
}

impl Default for FlipConfig {
    fn default() -> Self {
        Self {
            max_normal_angle_deg: 10.0,
        }
    }
}

/// What [`flip_edges`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct FlipReport {
    /// Edges flipped.
    pub flips: usize,
    /// Passes over the edges (the last flips none, or the limit is reached).
    pub passes: usize,
}

/// `mesh` with its edges flipped (see the module doc) until no flip raises the smallest
/// angle, or after [`MAX_PASSES`] passes. Within a pass the edges are visited in index
/// order, and an edge is flipped only if neither of its triangles was flipped already in the
/// pass and the new diagonal is not an edge yet (a flip must not make the surface
/// non-manifold); so the result depends on the input alone. The vertices, their positions
/// and the number of triangles stay; a closed, oriented, manifold mesh stays one. Fails when
/// the bound is out of range, when `spared` (vertices no flip may touch, `true` for spared;
/// `None` spares none) has not one entry per vertex, or when `mesh` has no edge adjacency
/// ([`Adjacency::try_new`]).
pub fn flip_edges(
    mesh: &TriMesh,
    config: &FlipConfig,
    spared: Option<&[bool]>,
) -> Result<(TriMesh, FlipReport), FilterError> {
    flip_edges_revisiting(mesh, config, spared, Revisit::Changed)
}

/// Which edges a pass after the first visits.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Revisit {
    /// Those whose decision may have changed (see [`flip_edges_revisiting`]).
    Changed,
    /// Every edge, as the definition has it: the tests' reference.
    #[cfg_attr(not(test), allow(dead_code))]
    Every,
}

fn flip_edges_revisiting(
    mesh: &TriMesh,
    config: &FlipConfig,
    spared: Option<&[bool]>,
    revisit: Revisit,
) -> Result<(TriMesh, FlipReport), FilterError> {
    let min_cos = normal_bound_cos(config.max_normal_angle_deg)?;
    check_spared(spared, mesh.vertex_count())?;
    let is_spared = |v: u32| spared.is_some_and(|mask| mask[v as usize]);
    let adjacency = Adjacency::try_new(mesh)?;
    let (positions, mut triangles) = mesh.clone().into_parts();
    let mut edges = EdgeTriangles::of(&adjacency);
    // A pass visits, in lexicographic order, the edges whose decision may have changed since
    // the pass before: the first pass all of them, a later one the edges of the triangles the
    // last pass flipped and the edges it refused because their new diagonal was an edge then.
    // Every other edge keeps its two triangles (positions never change), so it is refused
    // again for the same reason: visiting only these gives the flips a visit of every edge
    // gives, in the same order.
    let mut visit: Vec<[u32; 2]> = adjacency.edges().to_vec();
    let mut report = FlipReport::default();
    let mut touched = vec![false; triangles.len()];
    let mut touched_list: Vec<usize> = Vec::new();
    let mut removed: HashSet<[u32; 2]> = HashSet::new();
    let mut diagonal_taken: Vec<[u32; 2]> = Vec::new();
    while report.passes < MAX_PASSES {
        report.passes += 1;
        let flips_before = report.flips;
        for &t in &touched_list {
            touched[t] = false;
        }
        touched_list.clear();
        removed.clear();
        diagonal_taken.clear();
        for &[a, b] in &visit {
            let Some([s, t]) = edges.triangles(a, b) else {
                continue;
            };
            let (s, t) = (s as usize, t as usize);
            if touched[s] || touched[t] {
                continue;
            }
            // Name the quad: `abc` holds `a -> b`, `bad` holds `b -> a`.
            let (a, b, c) = match third_after(triangles[s], a, b) {
                Some(c) => (a, b, c),
                None => match third_after(triangles[s], b, a) {
                    Some(c) => (b, a, c),
                    // The edge map's triangles hold their edges: not reached.
                    None => continue,
                },
            };
            let Some(d) = third_after(triangles[t], b, a) else {
                // Two triangles with `a -> b`: not oriented, so not flipped.
                continue;
            };
            if c == d || [a, b, c, d].into_iter().any(is_spared) {
                continue;
            }
            // An edge now, or at the start of the pass (a flip of the pass removed it).
            let cd = sorted(c, d);
            if edges.contains(cd) || removed.contains(&cd) {
                diagonal_taken.push(sorted(a, b));
                continue;
            }
            let p = |v: u32| positions[v as usize];
            let old = [[p(a), p(b), p(c)], [p(b), p(a), p(d)]];
            let new = [[p(c), p(a), p(d)], [p(d), p(b), p(c)]];
            if !normals_agree(&old, &new, min_cos) {
                continue;
            }
            let worst = |tris: &[[DVec3; 3]; 2]| {
                tris.iter()
                    .map(|&corners| angles_deg(corners).into_iter().fold(f64::MAX, f64::min))
                    .fold(f64::MAX, f64::min)
            };
            // Written so that a NaN angle (not reached past `normals_agree`) keeps the edge.
            let raises = worst(&new) > worst(&old) * (1.0 + ANGLE_GAIN_MARGIN);
            if !raises {
                continue;
            }
            edges.remove(sorted(a, b));
            removed.insert(sorted(a, b));
            triangles[s] = [c, a, d];
            triangles[t] = [d, b, c];
            edges.set_triangle(s, triangles[s]);
            edges.set_triangle(t, triangles[t]);
            touched[s] = true;
            touched[t] = true;
            touched_list.extend([s, t]);
            report.flips += 1;
        }
        if report.flips == flips_before {
            break;
        }
        visit.clear();
        if revisit == Revisit::Every {
            visit.extend(edges.map.keys().copied());
            visit.sort_unstable();
            continue;
        }
        for &t in &touched_list {
            let [a, b, c] = triangles[t];
            visit.extend([sorted(a, b), sorted(b, c), sorted(c, a)]);
        }
        visit.extend(
            diagonal_taken
                .iter()
                .copied()
                .filter(|&e| edges.contains(e)),
        );
        visit.sort_unstable();
        visit.dedup();
    }
    Ok((TriMesh::new_unchecked(positions, triangles), report))
}

/// The two triangles of each edge `[a, b]`, `a < b`, as [`Adjacency::edge_triangles`] has
/// them (the one holding `a -> b` first), kept current through the flips.
struct EdgeTriangles {
    map: HashMap<[u32; 2], [u32; 2]>,
}

impl EdgeTriangles {
    fn of(adjacency: &Adjacency) -> Self {
        let map = adjacency
            .edges()
            .iter()
            .zip(adjacency.edge_triangles_raw())
            .map(|(&e, &pair)| (e, pair))
            .collect();
        Self { map }
    }

    /// The edge's two triangles, when it has two.
    fn triangles(&self, a: u32, b: u32) -> Option<[u32; 2]> {
        self.map
            .get(&[a, b])
            .copied()
            .filter(|pair| !pair.contains(&Adjacency::NONE))
    }

    fn contains(&self, edge: [u32; 2]) -> bool {
        self.map.contains_key(&edge)
    }

    fn remove(&mut self, edge: [u32; 2]) {
        self.map.remove(&edge);
    }

    /// Records triangle `t`, now `corners`, on its three edges.
    fn set_triangle(&mut self, t: usize, corners: [u32; 3]) {
        for k in 0..3 {
            let (from, to) = (corners[k], corners[(k + 1) % 3]);
            let slot = usize::from(from > to);
            let pair = self
                .map
                .entry(sorted(from, to))
                .or_insert([Adjacency::NONE; 2]);
            pair[slot] = t as u32;
        }
    }
}

/// The third corner of `tri` when it holds the directed edge `p -> q`.
fn third_after(tri: [u32; 3], p: u32, q: u32) -> Option<u32> {
    (0..3)
        .find(|&k| tri[k] == p && tri[(k + 1) % 3] == q)
        .map(|k| tri[(k + 2) % 3])
}

fn sorted(a: u32, b: u32) -> [u32; 2] {
    if a < b { [a, b] } else { [b, a] }
}

/// Whether the two old triangles' normals lie within the bound of each other and each new
/// triangle's within it of both (a degenerate triangle, old or new, has no normal: no).
fn normals_agree(old: &[[DVec3; 3]; 2], new: &[[DVec3; 3]; 2], min_cos: f64) -> bool {
    let normal = |[a, b, c]: [DVec3; 3]| (b - a).cross(c - a).try_normalize();
    let (Some(n0), Some(n1)) = (normal(old[0]), normal(old[1])) else {
        return false;
    };
    if n0.dot(n1) < min_cos {
        return false;
    }
    new.iter()
        .all(|&tri| normal(tri).is_some_and(|m| m.dot(n0) >= min_cos && m.dot(n1) >= min_cos))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generators::icosphere;
    use crate::rng::SplitMix64;

    /// A unit icosphere stretched along x and jittered along its surface: sheared triangles
    /// whose flips cascade over several passes.
    fn sheared_sphere(frequency: u32, stretch: f64, seed: u64) -> TriMesh {
        let sphere = icosphere(DVec3::ZERO, 1.0, frequency);
        let mut rng = SplitMix64::new(seed);
        let (positions, triangles) = sphere.into_parts();
        let positions = positions
            .into_iter()
            .map(|p| {
                let q = (p + 0.3 / frequency as f64 * rng.unit_vector()).normalize();
                DVec3::new(stretch * q.x, q.y, q.z)
            })
            .collect();
        TriMesh::new_unchecked(positions, triangles)
    }

    /// Visiting only the edges whose decision may have changed flips what visiting every
    /// edge flips, in the same passes.
    #[test]
    fn revisiting_changed_edges_flips_what_revisiting_every_edge_flips() {
        let mut cascades = 0;
        for (frequency, stretch, seed, spare_every) in [
            (8, 3.0, 1, 0),
            (12, 5.0, 2, 0),
            (12, 2.0, 3, 7),
            (24, 8.0, 4, 0),
            (20, 4.0, 5, 11),
        ] {
            let mesh = sheared_sphere(frequency, stretch, seed);
            let spared: Vec<bool> = (0..mesh.vertex_count())
                .map(|v| spare_every > 0 && v % spare_every == 0)
                .collect();
            let spared = (spare_every > 0).then_some(&spared[..]);
            for degrees in [10.0, 30.0] {
                let config = FlipConfig {
                    max_normal_angle_deg: degrees,
                };
                let changed =
                    flip_edges_revisiting(&mesh, &config, spared, Revisit::Changed).unwrap();
                let every = flip_edges_revisiting(&mesh, &config, spared, Revisit::Every).unwrap();
                assert_eq!(changed.1, every.1, "{frequency} {stretch} {seed} {degrees}");
                assert_eq!(changed.0.triangles(), every.0.triangles());
                assert!(changed.1.flips > 0);
                cascades += usize::from(changed.1.passes > 2);
            }
        }
        assert!(
            cascades >= 5,
            "too few cascades ({cascades}) to test the revisits"
        );
        // Coarse spheres with a wide normal bound: low valences, and quads whose new
        // diagonal is an edge already.
        for seed in 0..200 {
            let mesh = sheared_sphere(2 + (seed % 3) as u32, 2.0 + (seed % 5) as f64, seed);
            let config = FlipConfig {
                max_normal_angle_deg: 60.0,
            };
            let changed = flip_edges_revisiting(&mesh, &config, None, Revisit::Changed).unwrap();
            let every = flip_edges_revisiting(&mesh, &config, None, Revisit::Every).unwrap();
            assert_eq!(changed.1, every.1, "seed {seed}");
            assert_eq!(changed.0.triangles(), every.0.triangles(), "seed {seed}");
        }
    }
}
