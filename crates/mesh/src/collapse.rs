//! Edge collapses that remove the vertices a flow crowded together: a mutating filter that
//! moves no vertex.
//!
//! [`collapse_short_edges`] merges one end of an edge shorter than a bound into the other
//! (the removed vertex's triangles take the kept vertex's position; the two triangles on the
//! edge vanish), shortest edges first. It is for surfaces a flow has compressed: advected as
//! they are, such a surface gathers vertices where the flow converges, as it thins them out
//! where it stretches ([`crate::refine`] mends that). Every kept vertex keeps its position
//! bit for bit; the surface moves where the removed vertex was, so the enclosed volume
//! changes and, where another part of the surface lies closer than an edge, the surface can
//! come to cross itself: callers that need either check afterwards.
//!
//! A collapse is made only when it keeps the surface a closed, oriented, edge- and
//! vertex-manifold one with its genus (the link condition: the edge's two ends share exactly
//! the two neighbours opposite it, and those are not joined by an edge; each of those keeps
//! at least three neighbours), when no triangle that moves turns by more than
//! [`CollapseConfig::max_normal_angle_deg`] or degenerates, and when no edge it lengthens
//! grows beyond the upper bound (so that splitting would not undo it). Every collapse
//! removes a vertex, so the passes end; [`MAX_PASSES`] bounds them all the same.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::TriMesh;
use crate::filter::{FilterError, check_spared, normal_bound_cos};

/// Passes at most (each visits the edges still shorter than the bound, shortest first).
const MAX_PASSES: usize = 16;

/// Which short edges [`collapse_short_edges`] may collapse.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CollapseConfig {
    /// The largest angle, in degrees, by which a triangle that moves may turn (default 20):
    /// a larger turn folds the surface where the removed vertex was.
    pub max_normal_angle_deg: f64,
}

impl Default for CollapseConfig {
    fn default() -> Self {
        Self {
            max_normal_angle_deg: 20.0,
        }
    }
}

/// What [`collapse_short_edges`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct CollapseReport {
    /// Edges collapsed (each removes one vertex and two triangles).
    pub collapses: usize,
    /// Passes over the short edges (the last collapses none, or the limit is reached).
    pub passes: usize,
}

/// `mesh` with its edges shorter than `min_length` collapsed where the module doc allows,
/// shortest first, pass after pass until a pass collapses none (or after [`MAX_PASSES`]).
/// Of an edge's two ends the one removed is the one whose moving triangles turn least (the
/// higher index on a tie); ties in length go to the lower vertex indices. The kept vertices
/// stay in their order with their positions; so the result depends on the input alone.
/// No collapse removes, keeps or moves a triangle around a vertex of `spared` (`true` for
/// spared; `None` spares none). Fails when the bounds are out of range, when `spared` has
/// not one entry per vertex, or when `mesh` is not closed, oriented and manifold
/// ([`TriMesh::validate`]).
pub fn collapse_short_edges(
    mesh: &TriMesh,
    min_length: f64,
    max_length: f64,
    config: &CollapseConfig,
    spared: Option<&[bool]>,
) -> Result<(TriMesh, CollapseReport), FilterError> {
    if !(min_length >= 0.0 && min_length < max_length && max_length.is_finite()) {
        return Err(FilterError::InvalidLengths {
            min_length,
            max_length,
        });
    }
    let min_cos = normal_bound_cos(config.max_normal_angle_deg)?;
    check_spared(spared, mesh.vertex_count())?;
    mesh.validate(crate::Openness::Closed)?;
    let mut state = Collapsing::new(mesh, min_cos, max_length, spared);
    let mut report = CollapseReport::default();
    while report.passes < MAX_PASSES {
        report.passes += 1;
        // Each edge once: a closed, oriented, manifold surface (checked above; collapses
        // keep it one) holds every edge `a b`, `a < b`, as `a -> b` in exactly one triangle.
        let p = &state.positions;
        let mut short: Vec<(f64, u32, u32)> = state
            .triangles
            .iter()
            .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
            .filter(|&(a, b)| a < b)
            .map(|(a, b)| (p[a as usize].distance(p[b as usize]), a, b))
            .filter(|&(length, _, _)| length < min_length)
            .collect();
        short.sort_by(|x, y| x.0.total_cmp(&y.0).then((x.1, x.2).cmp(&(y.1, y.2))));
        let before = report.collapses;
        for (_, a, b) in short {
            if state.try_collapse(a.min(b), a.max(b)) {
                report.collapses += 1;
            }
        }
        state.compact();
        if report.collapses == before {
            break;
        }
    }
    Ok((state.mesh(), report))
}

/// The mesh being collapsed: its triangles with a live flag, each vertex's incident
/// triangles (live or not) and a removed flag. Compacted between passes, so that a pass's
/// vertex indices are those of the mesh it started from.
struct Collapsing {
    positions: Vec<DVec3>,
    triangles: Vec<[u32; 3]>,
    live: Vec<bool>,
    incident: Vec<Vec<u32>>,
    removed: Vec<bool>,
    spared: Vec<bool>,
    min_cos: f64,
    max_length: f64,
}

impl Collapsing {
    fn new(mesh: &TriMesh, min_cos: f64, max_length: f64, spared: Option<&[bool]>) -> Self {
        let (positions, triangles) = mesh.clone().into_parts();
        let mut state = Self {
            spared: spared.map_or_else(|| vec![false; positions.len()], <[bool]>::to_vec),
            live: vec![true; triangles.len()],
            incident: Vec::new(),
            removed: vec![false; positions.len()],
            positions,
            triangles,
            min_cos,
            max_length,
        };
        state.rebuild_incidence();
        state
    }

    fn rebuild_incidence(&mut self) {
        self.incident = vec![Vec::new(); self.positions.len()];
        for (t, tri) in self.triangles.iter().enumerate() {
            for &v in tri {
                self.incident[v as usize].push(t as u32);
            }
        }
    }

    /// Drops the removed vertices and the dead triangles (kept vertices in their order).
    fn compact(&mut self) {
        let mut new_index = vec![u32::MAX; self.positions.len()];
        let mut positions = Vec::with_capacity(self.positions.len());
        let mut spared = Vec::with_capacity(self.positions.len());
        for (v, &p) in self.positions.iter().enumerate() {
            if !self.removed[v] {
                new_index[v] = positions.len() as u32;
                positions.push(p);
                spared.push(self.spared[v]);
            }
        }
        self.spared = spared;
        let triangles = self
            .triangles
            .iter()
            .zip(&self.live)
            .filter(|(_, live)| **live)
            .map(|(tri, _)| tri.map(|v| new_index[v as usize]))
            .collect::<Vec<_>>();
        self.live = vec![true; triangles.len()];
        self.removed = vec![false; positions.len()];
        self.positions = positions;
        self.triangles = triangles;
        self.rebuild_incidence();
    }

    /// The mesh, once compacted.
    fn mesh(&self) -> TriMesh {
        TriMesh::new_unchecked(self.positions.clone(), self.triangles.clone())
    }

    /// The neighbours of `v`, through its live triangles, sorted.
    fn neighbours(&self, v: u32) -> Vec<u32> {
        let mut ring: Vec<u32> = self.incident[v as usize]
            .iter()
            .filter(|&&t| self.live[t as usize])
            .flat_map(|&t| self.triangles[t as usize])
            .filter(|&w| w != v)
            .collect();
        ring.sort_unstable();
        ring.dedup();
        ring
    }

    /// The live triangles holding both `a` and `b`.
    fn edge_triangles(&self, a: u32, b: u32) -> Vec<u32> {
        self.incident[a as usize]
            .iter()
            .copied()
            .filter(|&t| self.live[t as usize] && self.triangles[t as usize].contains(&b))
            .collect()
    }

    /// Collapses the edge `a b` when the module doc allows, removing whichever end turns its
    /// moving triangles least; whether it did.
    fn try_collapse(&mut self, a: u32, b: u32) -> bool {
        if a == b || self.removed[a as usize] || self.removed[b as usize] {
            return false;
        }
        let on_edge = self.edge_triangles(a, b);
        let [s, t] = on_edge[..] else {
            // No longer an edge (a collapse of the pass removed it).
            return false;
        };
        let third = |tri: [u32; 3]| tri.into_iter().find(|&w| w != a && w != b);
        let (Some(c), Some(d)) = (
            third(self.triangles[s as usize]),
            third(self.triangles[t as usize]),
        ) else {
            return false;
        };
        if c == d {
            return false;
        }
        let (ring_a, ring_b) = (self.neighbours(a), self.neighbours(b));
        let spared = |v: &u32| self.spared[*v as usize];
        if spared(&a) || spared(&b) || ring_a.iter().chain(&ring_b).any(spared) {
            return false;
        }
        let shared = ring_a
            .iter()
            .filter(|w| ring_b.binary_search(w).is_ok())
            .count();
        // `c` and `d` are shared: so nothing else is.
        if shared != 2
            || self.neighbours(c).binary_search(&d).is_ok()
            || self.neighbours(c).len() <= 3
            || self.neighbours(d).len() <= 3
        {
            return false;
        }
        let turn_b = self.largest_turn(b, a, [s, t]);
        let turn_a = self.largest_turn(a, b, [s, t]);
        // The removed end: the smaller turn, a cosine nearer 1 (None: not allowed).
        let (removed, kept) = match (turn_a, turn_b) {
            (None, None) => return false,
            (Some(_), None) => (a, b),
            (None, Some(_)) => (b, a),
            (Some(cos_a), Some(cos_b)) => {
                if cos_a > cos_b {
                    (a, b)
                } else {
                    (b, a)
                }
            }
        };
        for &tri in &[s, t] {
            self.live[tri as usize] = false;
        }
        let moved: Vec<u32> = self.incident[removed as usize]
            .iter()
            .copied()
            .filter(|&tri| self.live[tri as usize])
            .collect();
        for &tri in &moved {
            for v in &mut self.triangles[tri as usize] {
                if *v == removed {
                    *v = kept;
                }
            }
        }
        self.incident[kept as usize].extend(moved);
        self.incident[removed as usize].clear();
        self.removed[removed as usize] = true;
        true
    }

    /// Moving `from` onto `to` (the triangles `on_edge` vanishing): the smallest cosine
    /// between a moving triangle's old and new normal, or `None` when a moving triangle would
    /// turn beyond the bound or degenerate, or a moving edge would grow beyond the upper
    /// bound.
    fn largest_turn(&self, from: u32, to: u32, on_edge: [u32; 2]) -> Option<f64> {
        let target = self.positions[to as usize];
        let mut smallest_cos = 1.0f64;
        for &tri in &self.incident[from as usize] {
            if !self.live[tri as usize] || on_edge.contains(&tri) {
                continue;
            }
            let corners = self.triangles[tri as usize].map(|v| self.positions[v as usize]);
            let moved = self.triangles[tri as usize].map(|v| {
                if v == from {
                    target
                } else {
                    self.positions[v as usize]
                }
            });
            let old = normal(corners)?;
            let new = normal(moved)?;
            let cos = old.dot(new);
            if cos < self.min_cos {
                return None;
            }
            smallest_cos = smallest_cos.min(cos);
            for (&v, &p) in self.triangles[tri as usize].iter().zip(&moved) {
                if v != from && p.distance(target) > self.max_length {
                    return None;
                }
            }
        }
        Some(smallest_cos)
    }
}

fn normal([a, b, c]: [DVec3; 3]) -> Option<DVec3> {
    (b - a).cross(c - a).try_normalize()
}
