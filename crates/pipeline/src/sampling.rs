//! Adaptive sampling (Lopez & Lévy 2012, Algorithm 1): the seeds of the next remeshing are
//! the advected surface's vertices, plus the midpoint of every edge whose length left the
//! allowed band, less both end points of every edge that became too short.

use glam::DVec3;
use meniscus_mesh::{Adjacency, MeshError, TriMesh};
use serde::{Deserialize, Serialize};

/// The allowed edge-length band, as factors of a reference length (the initial surface's
/// mean edge, fixed for the whole run).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EdgeBounds {
    /// Edges shorter than `min_factor × reference` are collapsed to their midpoint
    /// (default 0.5).
    pub min_factor: f64,
    /// Edges longer than `max_factor × reference` get their midpoint added (default 1.5).
    pub max_factor: f64,
}

impl Default for EdgeBounds {
    fn default() -> Self {
        Self {
            min_factor: 0.5,
            max_factor: 1.5,
        }
    }
}

/// What the sampling did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct SamplingReport {
    /// Vertices of the advected surface.
    pub vertices: usize,
    /// Edges shorter than the band (each adds its midpoint and removes its end points).
    pub short_edges: usize,
    /// Edges longer than the band (each adds its midpoint).
    pub long_edges: usize,
    /// Vertices removed as end points of short edges.
    pub removed_vertices: usize,
    /// Seeds returned.
    pub seeds: usize,
}

/// The seeds for remeshing `surface` with edge lengths kept in `[min_len, max_len]`: kept
/// vertices in vertex order, then midpoints in edge order (deterministic).
pub fn adaptive_samples(
    surface: &TriMesh,
    min_len: f64,
    max_len: f64,
) -> Result<(Vec<DVec3>, SamplingReport), MeshError> {
    let adjacency = Adjacency::try_new(surface)?;
    let positions = surface.positions();
    let mut removed = vec![false; positions.len()];
    let mut midpoints = Vec::new();
    let mut report = SamplingReport {
        vertices: positions.len(),
        ..SamplingReport::default()
    };
    for &[a, b] in adjacency.edges() {
        let (pa, pb) = (positions[a as usize], positions[b as usize]);
        let length = pa.distance(pb);
        if length < min_len {
            report.short_edges += 1;
            removed[a as usize] = true;
            removed[b as usize] = true;
            midpoints.push((pa + pb) * 0.5);
        } else if length > max_len {
            report.long_edges += 1;
            midpoints.push((pa + pb) * 0.5);
        }
    }
    let mut seeds: Vec<DVec3> = positions
        .iter()
        .zip(&removed)
        .filter(|(_, gone)| !**gone)
        .map(|(p, _)| *p)
        .collect();
    report.removed_vertices = positions.len() - seeds.len();
    seeds.extend(midpoints);
    report.seeds = seeds.len();
    Ok((seeds, report))
}
