//! Tangential smoothing that keeps every vertex on the surface: a mutating filter that
//! moves vertices within their own one-ring.
//!
//! [`smooth_tangentially`] moves each vertex part of the way towards the centroid of its
//! neighbours, along its tangent plane, then onto the nearest point of its own incident
//! triangles: the vertex stays on the piecewise-linear surface, which changes only by the
//! re-triangulation of its one-ring (less than a flip of its edges would change it). A move
//! is kept only when it raises the smallest angle of the vertex's triangles, and when none of
//! them turns by more than [`SmoothConfig::max_normal_angle_deg`] or degenerates ("smart"
//! Laplacian smoothing). It is for surfaces a flow has skewed within an edge-length band,
//! where neither splits, collapses nor flips help: the connectivity stays as it is. The
//! enclosed volume changes a little, and where another part of the surface lies within the
//! one-ring's sag the surface can come to cross itself: callers that need either check
//! afterwards.
//!
//! The vertices are visited in index order, each move seeing the ones before (Gauss–Seidel),
//! so the result depends on the input alone.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::filter::{FilterError, check_spared, normal_bound_cos};
use crate::quality::angles_deg;
use crate::{Adjacency, TriMesh, closest_on_triangle};

/// Relative margin by which a move must raise its one-ring's smallest angle.
const ANGLE_GAIN_MARGIN: f64 = 1e-9;

/// How [`smooth_tangentially`] moves vertices.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SmoothConfig {
    /// Sweeps over the vertices at most (default 3; a sweep that moves none ends it).
    pub sweeps: usize,
    /// The fraction of the way to the neighbours' centroid a move goes (default 0.5; in
    /// `(0, 1]`).
    pub step: f64,
    /// The largest angle, in degrees, by which a triangle may turn in a move (default 10).
    pub max_normal_angle_deg: f64,
}

impl Default for SmoothConfig {
    fn default() -> Self {
        Self {
            sweeps: 3,
            step: 0.5,
            max_normal_angle_deg: 10.0,
        }
    }
}

/// What [`smooth_tangentially`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct SmoothReport {
    /// Vertex moves kept (a vertex may move once per sweep).
    pub moves: usize,
    /// Sweeps made.
    pub sweeps: usize,
}

/// `mesh` with its vertices moved as the module doc says, for up to `config.sweeps` sweeps;
/// the vertices of `spared` (`true` for spared; `None` spares none) and boundary vertices stay.
/// The triangles stay as they are. Fails when the step or the bound is out of range, when
/// `spared` has not one entry per vertex, or when `mesh` has no edge adjacency
/// ([`Adjacency::try_new`]).
pub fn smooth_tangentially(
    mesh: &TriMesh,
    config: &SmoothConfig,
    spared: Option<&[bool]>,
) -> Result<(TriMesh, SmoothReport), FilterError> {
    if !(config.step > 0.0 && config.step <= 1.0) {
        return Err(FilterError::InvalidStep { value: config.step });
    }
    let min_cos = normal_bound_cos(config.max_normal_angle_deg)?;
    check_spared(spared, mesh.vertex_count())?;
    let adjacency = Adjacency::try_new(mesh)?;
    let triangles = mesh.triangles();
    let mut positions = mesh.positions().to_vec();
    let mut report = SmoothReport::default();
    while report.sweeps < config.sweeps {
        report.sweeps += 1;
        let moves_before = report.moves;
        for v in 0..positions.len() {
            if spared.is_some_and(|mask| mask[v]) || adjacency.is_boundary_vertex(v) {
                continue;
            }
            let ring = adjacency.vertex_triangles(v);
            let neighbours = adjacency.vertex_neighbors(v);
            if ring.is_empty() {
                continue;
            }
            let corners = |t: u32, at: DVec3| {
                triangles[t as usize].map(|w| {
                    if w as usize == v {
                        at
                    } else {
                        positions[w as usize]
                    }
                })
            };
            let p = positions[v];
            let Some(normal) = ring
                .iter()
                .map(|&t| {
                    let [a, b, c] = corners(t, p);
                    (b - a).cross(c - a)
                })
                .sum::<DVec3>()
                .try_normalize()
            else {
                continue;
            };
            let centroid = neighbours
                .iter()
                .map(|&w| positions[w as usize])
                .sum::<DVec3>()
                / neighbours.len() as f64;
            let towards = config.step * (centroid - p);
            let target = p + towards - normal * normal.dot(towards);
            // Back onto the surface: the nearest point of the vertex's own triangles.
            let Some(moved) = ring
                .iter()
                .map(|&t| {
                    let [a, b, c] = corners(t, p);
                    let [u, s, w] = closest_on_triangle(target, a, b, c);
                    u * a + s * b + w * c
                })
                .min_by(|x, y| {
                    x.distance_squared(target)
                        .total_cmp(&y.distance_squared(target))
                })
            else {
                continue;
            };
            if moved == p {
                continue;
            }
            let mut before = f64::MAX;
            let mut after = f64::MAX;
            let mut turns_little = true;
            for &t in ring {
                let (old, new) = (corners(t, p), corners(t, moved));
                let (Some(n_old), Some(n_new)) = (face_normal(old), face_normal(new)) else {
                    turns_little = false;
                    break;
                };
                if n_old.dot(n_new) < min_cos {
                    turns_little = false;
                    break;
                }
                before = before.min(smallest(old));
                after = after.min(smallest(new));
            }
            let raises = after > before * (1.0 + ANGLE_GAIN_MARGIN);
            if turns_little && raises {
                positions[v] = moved;
                report.moves += 1;
            }
        }
        if report.moves == moves_before {
            break;
        }
    }
    Ok((
        TriMesh::new_unchecked(positions, triangles.to_vec()),
        report,
    ))
}

fn face_normal([a, b, c]: [DVec3; 3]) -> Option<DVec3> {
    (b - a).cross(c - a).try_normalize()
}

fn smallest(corners: [DVec3; 3]) -> f64 {
    angles_deg(corners).into_iter().fold(f64::MAX, f64::min)
}
