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
//! [`MAX_PASSES`] bounds them all the same.

use std::collections::HashSet;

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
    let min_cos = normal_bound_cos(config.max_normal_angle_deg)?;
    check_spared(spared, mesh.vertex_count())?;
    let is_spared = |v: u32| spared.is_some_and(|mask| mask[v as usize]);
    let (mut positions, mut triangles) = mesh.clone().into_parts();
    let mut report = FlipReport::default();
    let mut created: HashSet<[u32; 2]> = HashSet::new();
    while report.passes < MAX_PASSES {
        report.passes += 1;
        let current = TriMesh::new_unchecked(positions, triangles);
        let adjacency = Adjacency::try_new(&current)?;
        let flips_before = report.flips;
        let (positions_now, mut triangles_now) = current.into_parts();
        let mut touched = vec![false; triangles_now.len()];
        created.clear();
        for (e, &[a, b]) in adjacency.edges().iter().enumerate() {
            let [Some(s), Some(t)] = adjacency.edge_triangles(e) else {
                continue;
            };
            let (s, t) = (s as usize, t as usize);
            if touched[s] || touched[t] {
                continue;
            }
            // Name the quad: `abc` holds `a -> b`, `bad` holds `b -> a`.
            let (a, b, c) = match third_after(triangles_now[s], a, b) {
                Some(c) => (a, b, c),
                None => match third_after(triangles_now[s], b, a) {
                    Some(c) => (b, a, c),
                    // The adjacency's triangles hold their edges: not reached.
                    None => continue,
                },
            };
            let Some(d) = third_after(triangles_now[t], b, a) else {
                // Two triangles with `a -> b`: not oriented, so not flipped.
                continue;
            };
            if c == d || [a, b, c, d].into_iter().any(is_spared) {
                continue;
            }
            if has_edge(&adjacency, &created, c, d) {
                continue;
            }
            let p = |v: u32| positions_now[v as usize];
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
            triangles_now[s] = [c, a, d];
            triangles_now[t] = [d, b, c];
            touched[s] = true;
            touched[t] = true;
            created.insert(sorted(c, d));
            report.flips += 1;
        }
        let done = report.flips == flips_before;
        (positions, triangles) = (positions_now, triangles_now);
        if done {
            break;
        }
    }
    Ok((TriMesh::new_unchecked(positions, triangles), report))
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

/// Whether `c d` is an edge already, in the mesh the pass started from or made by a flip of
/// the pass.
fn has_edge(adjacency: &Adjacency, created: &HashSet<[u32; 2]>, c: u32, d: u32) -> bool {
    adjacency.edge_between(c, d).is_some() || created.contains(&sorted(c, d))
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
