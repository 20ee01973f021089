//! Collision hold: an advected surface that crosses itself is pulled back, vertex by vertex,
//! towards the surface it came from until it no longer does.
//!
//! The flow moves the vertices exactly enough, but the straight edges between them do not
//! follow it: where a fold is thinner than the edges' sag, the two sides of the advected
//! surface cross although the fluid's never do. El Topo prevents this with continuous
//! collision detection and impulses; meniscus does less. The corners of every crossing
//! triangle, and every vertex sharing a triangle with one of them, have their motion of the
//! step halved, round after round (and after [`CollisionHold::halvings`] rounds, cancelled),
//! until the surface is free of self-intersections. The surface at the start of the step is
//! free of them (the tracker refuses any other), so holding every vertex still would end it:
//! the rounds only decide how little motion is given up. A held vertex lags behind the flow,
//! which costs accuracy where it is held; the step's report counts them.

use glam::DVec3;
use meniscus_mesh::TriMesh;
use meniscus_topology::{IntersectionReport, self_intersections, self_intersections_after_moves};
use serde::{Deserialize, Serialize};

/// How [`hold_collisions`] pulls a self-intersecting advected surface back.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CollisionHold {
    /// Rounds in which the motion of the vertices around the crossings is halved before
    /// later rounds cancel it (default 3).
    pub halvings: usize,
    /// Rounds that hold the vertices around the crossings (default 24). Past them, each
    /// round stops every vertex within twice as many rings of a crossing triangle as the
    /// round before (2, 4, 8, … rings), so that the hold always ends: at worst the crossing
    /// region is left where the step started, which was free of crossings. Only a start
    /// surface that crosses itself fails the step.
    pub max_rounds: usize,
}

impl Default for CollisionHold {
    fn default() -> Self {
        Self {
            halvings: 3,
            max_rounds: 24,
        }
    }
}

/// What [`hold_collisions`] did.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct HoldReport {
    /// Crossing triangle pairs of the advected surface before any hold.
    pub initial_pairs: usize,
    /// Vertices whose motion was cut (halved or cancelled).
    pub held_vertices: usize,
    /// Of them, those held at their start position.
    pub stopped_vertices: usize,
    /// Self-intersection checks made (1 when the advected surface was clean).
    pub rounds: usize,
    /// The widest ring count stopped around the crossings past
    /// [`CollisionHold::max_rounds`] (0 when those rounds were enough).
    pub widened_rings: usize,
}

/// The advected surface `end` (the vertices of `start` moved, same triangles) pulled back
/// towards `start` until it is free of self-intersections, with what was done; `Err` with
/// the last check when even the vertices of every component that crosses itself are back
/// at `start` (which then crosses itself). A clean `end` comes back unchanged (the same
/// bits).
pub fn hold_collisions(
    start: &TriMesh,
    end: Vec<DVec3>,
    config: &CollisionHold,
) -> Result<(TriMesh, HoldReport), IntersectionReport> {
    let triangles = start.triangles().to_vec();
    let from = start.positions();
    let mut fraction = vec![1.0f64; end.len()];
    let mut mesh = TriMesh::new_unchecked(end.clone(), triangles);
    let mut report = HoldReport::default();
    let mut touched = vec![false; end.len()];
    // The last check and the vertices moved since: each round checks again only the
    // triangles around the vertices it pulled back (the same report as a full check).
    let mut last: Option<(IntersectionReport, Vec<bool>)> = None;
    loop {
        let found = match &last {
            None => self_intersections(&mesh),
            Some((previous, moved)) => self_intersections_after_moves(&mesh, previous, moved),
        };
        report.rounds += 1;
        if report.rounds == 1 {
            report.initial_pairs = found.pairs.len();
        }
        if found.is_clean() {
            report.held_vertices = touched.iter().filter(|&&t| t).count();
            report.stopped_vertices = fraction.iter().filter(|&&f| f == 0.0).count();
            return Ok((mesh, report));
        }
        let (involved, cut) = if report.rounds < config.max_rounds {
            let cut = if report.rounds <= config.halvings {
                0.5
            } else {
                0.0
            };
            (around_crossings(&mesh, &found), cut)
        } else {
            report.widened_rings = (2 * report.widened_rings).max(2);
            let involved = within_rings(&mesh, &found, report.widened_rings);
            // Nothing left to stop: the crossings are between vertices at the start.
            if involved
                .iter()
                .zip(&fraction)
                .all(|(&hit, &f)| !hit || f == 0.0)
            {
                return Err(found);
            }
            (involved, 0.0)
        };
        let positions = mesh.positions_mut();
        for (v, &hit) in involved.iter().enumerate() {
            if hit {
                touched[v] = true;
                fraction[v] *= cut;
                positions[v] = from[v] + fraction[v] * (end[v] - from[v]);
            }
        }
        last = Some((found, involved));
    }
}

/// Per vertex: within `rings` rings (edges along triangles) of a corner of a crossing or
/// degenerate triangle.
fn within_rings(mesh: &TriMesh, found: &IntersectionReport, rings: usize) -> Vec<bool> {
    let mut near = around_crossings(mesh, found);
    for _ in 1..rings {
        let before = near.clone();
        for triangle in mesh.triangles() {
            if triangle.iter().any(|&v| before[v as usize]) {
                for &v in triangle {
                    near[v as usize] = true;
                }
            }
        }
        if near == before {
            break;
        }
    }
    near
}

/// Per vertex: a corner of a crossing or degenerate triangle, or sharing a triangle with one.
fn around_crossings(mesh: &TriMesh, found: &IntersectionReport) -> Vec<bool> {
    let triangles = mesh.triangles();
    let mut corner = vec![false; mesh.vertex_count()];
    let crossing = found
        .pairs
        .iter()
        .flat_map(|&(a, b)| [a, b])
        .chain(found.degenerate.iter().copied());
    for t in crossing {
        for v in triangles[t as usize] {
            corner[v as usize] = true;
        }
    }
    let mut involved = corner.clone();
    for triangle in triangles {
        if triangle.iter().any(|&v| corner[v as usize]) {
            for &v in triangle {
                involved[v as usize] = true;
            }
        }
    }
    involved
}

#[cfg(test)]
mod tests {
    use super::*;
    use meniscus_mesh::generators::icosphere;

    /// Two unit spheres `gap` apart along x (frequency `frequency`), and the positions with
    /// the second pushed `push` towards the first; the second's first vertex index.
    fn pushed_together(frequency: u32, gap: f64, push: f64) -> (TriMesh, Vec<DVec3>, usize) {
        let a = icosphere(DVec3::ZERO, 1.0, frequency);
        let b = icosphere(DVec3::new(2.0 + gap, 0.0, 0.0), 1.0, frequency);
        let offset = a.vertex_count();
        let mut positions = a.positions().to_vec();
        positions.extend_from_slice(b.positions());
        let mut triangles = a.triangles().to_vec();
        triangles.extend(b.triangles().iter().map(|t| t.map(|v| v + offset as u32)));
        let start = TriMesh::try_new(positions, triangles).unwrap();
        assert!(self_intersections(&start).is_clean());
        let end = start
            .positions()
            .iter()
            .enumerate()
            .map(|(v, &p)| {
                if v >= offset {
                    p - DVec3::new(push, 0.0, 0.0)
                } else {
                    p
                }
            })
            .collect();
        (start, end, offset)
    }

    /// The second sphere pushed 0.2 into the first: the pulled-back surface is clean, only
    /// vertices near the contact moved less, and a clean surface comes back untouched.
    #[test]
    fn crossing_spheres_are_pulled_apart_near_the_contact() {
        let (start, end, offset) = pushed_together(6, 0.2, 0.4);
        let (held, report) =
            hold_collisions(&start, end.clone(), &CollisionHold::default()).unwrap();
        assert!(self_intersections(&held).is_clean());
        assert!(report.initial_pairs > 0 && report.held_vertices > 0);
        assert!(report.rounds > 1);
        // Only the moving sphere's side facing the first was held.
        for (v, (&p, &q)) in held.positions().iter().zip(&end).enumerate() {
            if p != q {
                assert!(v >= offset && p.x > 0.5, "vertex {v} held far away");
            }
            if q.x > 2.0 {
                assert_eq!(p, q, "vertex {v} on the far side was held");
            }
        }
        // A clean advected surface is returned as it was.
        let (same, report) = hold_collisions(
            &start,
            start.positions().to_vec(),
            &CollisionHold::default(),
        )
        .unwrap();
        assert_eq!(same.positions(), start.positions());
        assert_eq!(
            report,
            HoldReport {
                rounds: 1,
                ..HoldReport::default()
            }
        );
    }

    /// With one round only, a crossing surface is an error carrying the crossings.
    #[test]
    fn past_its_rounds_the_hold_widens_until_clean() {
        let (start, end, offset) = pushed_together(8, 0.5, 0.6);
        let config = CollisionHold {
            halvings: 3,
            max_rounds: 1,
        };
        let (mesh, report) = hold_collisions(&start, end.clone(), &config).expect("widened");
        assert!(self_intersections(&mesh).is_clean());
        assert!(report.widened_rings >= 2);
        // Widened by rings of whole triangles: the far side of each sphere still moved.
        let moved = |v: usize| mesh.positions()[v] == end[v] && end[v] != start.positions()[v];
        assert!((offset..mesh.vertex_count()).any(moved));
        let plenty = CollisionHold {
            halvings: 3,
            max_rounds: 24,
        };
        let (_, enough) = hold_collisions(&start, end, &plenty).expect("held");
        assert_eq!(enough.widened_rings, 0);
    }

    #[test]
    fn a_start_that_crosses_itself_fails_with_the_crossings() {
        let (start, _, _) = pushed_together(4, 0.5, 1.0);
        let crossing = start
            .positions()
            .iter()
            .enumerate()
            .map(|(v, &p)| {
                if v >= start.vertex_count() / 2 {
                    p - DVec3::new(1.0, 0.0, 0.0)
                } else {
                    p
                }
            })
            .collect::<Vec<_>>();
        let start = TriMesh::new_unchecked(crossing.clone(), start.triangles().to_vec());
        let found = hold_collisions(&start, crossing, &CollisionHold::default()).unwrap_err();
        assert!(!found.pairs.is_empty());
    }
}
