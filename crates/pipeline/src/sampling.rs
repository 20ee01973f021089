//! Adaptive sampling (Lopez & Lévy 2012, Algorithm 1), with a target edge length that may
//! vary over the surface: the seeds of the next remeshing are the advected surface's
//! vertices, plus the midpoint of every edge whose length left its allowed band, less both
//! end points of every edge that became too short (short edges taken as a matching, in edge
//! order: one whose end point already went with another edge is left).
//!
//! The band of an edge is `[min_factor · h, max_factor · h]` for the smaller target length
//! `h` of its two end points. [`Sizing::Uniform`] sets `h` to the reference length (the
//! initial surface's mean edge) everywhere, as the seed paper does. [`Sizing::Curvature`]
//! shortens it where the surface bends, so that the normal turns by at most a fixed angle
//! along an edge: `h = angle / κ`, `κ` the largest normal curvature seen along the vertex's
//! edges, clamped to `[min_factor, 1] ×` the reference and graded so that it grows by at most
//! `gradation` per unit of distance. The same field gives the CVT its density
//! `ρ = (reference / h)⁴` (cells of a density CVT scale like `ρ^(-1/4)`).
//!
//! Edges are measured by an [`EdgeMetric`]: their length in space, or, for an anisotropic
//! remeshing, in the lifted space of its CVT, `√(|Δx|² + s²|Δn|²)` (`n` the unit vertex
//! normals): an edge across a strong bend is long there and gets split, one along a flat
//! direction keeps its length, so the seeds follow the anisotropy the CVT gives their cells
//! instead of undoing it (with [`Sizing::Uniform`], since the lifting already adapts to the
//! curvature). Edges very short in space are collapsed whatever their lifted length
//! ([`EdgeBounds::lifted_spatial_min_factor`]), and the lifting is capped where the CVT caps
//! it.

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::fmt;

use glam::DVec3;
use meniscus_cvt::capped_lift_scales;
use meniscus_mesh::rng::SplitMix64;
use meniscus_mesh::{Adjacency, MeshError, TriMesh};
use serde::{Deserialize, Serialize};

/// The allowed edge-length band, as factors of the local target length.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EdgeBounds {
    /// Edges shorter than `min_factor × h` are collapsed to their midpoint (default 0.5).
    pub min_factor: f64,
    /// Edges longer than `max_factor × h` get their midpoint added (default 1.5).
    pub max_factor: f64,
    /// Under [`EdgeMetric::Lifted`] only: edges shorter *in space* than
    /// `lifted_spatial_min_factor × h` are collapsed whatever their lifted length, and an
    /// edge is split only if it is at least twice that long in space (default 0.2, the
    /// shortest target of the default curvature sizing). An edge across a sharp bend is
    /// long in the lifted space however short it is in space, so without this floor the
    /// sampling refines such a bend below any spatial scale, and the denser the seeds there
    /// the more the ball property breaks: resumed from step 100 of the anisotropic Enright
    /// run, steps 101–119 fell back to the isotropic remeshing 7 times without it, twice with
    /// it.
    pub lifted_spatial_min_factor: f64,
}

impl Default for EdgeBounds {
    fn default() -> Self {
        Self {
            min_factor: 0.5,
            max_factor: 1.5,
            lifted_spatial_min_factor: 0.2,
        }
    }
}

/// How the sampling measures an edge's length.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EdgeMetric {
    /// The distance between its end points.
    Euclidean,
    /// The distance between its end points lifted to `(x, scale · n)`, `n` the unit
    /// area-weighted vertex normal (the lifting of an anisotropic CVT, `scale` its `s`, a
    /// length; finite and at least 0, else treated as 0), the scale capped per vertex as the
    /// CVT caps it when `max_scaled_curvature` is given
    /// ([`meniscus_cvt::capped_lift_scales`]; a cap that is not positive and finite is
    /// ignored).
    Lifted {
        /// `s`, a length.
        scale: f64,
        /// The CVT's cap on `s·κ`, if any.
        max_scaled_curvature: Option<f64>,
    },
}

/// How the target edge length `h` varies over the surface.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Sizing {
    /// The reference length everywhere (the seed paper's sampling).
    Uniform,
    /// Shorter where the surface bends (see the module documentation).
    Curvature(CurvatureSizing),
}

impl Default for Sizing {
    fn default() -> Self {
        Sizing::Curvature(CurvatureSizing::default())
    }
}

/// Parameters of [`Sizing::Curvature`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CurvatureSizing {
    /// The angle, in radians, the normal may turn along one edge (default 0.35, about 20°;
    /// a half circle then gets about nine edges).
    pub angle_per_edge: f64,
    /// The shortest target length, as a factor of the reference length (default 0.2: at 0.3
    /// the tips of the Enright sheet stay under-resolved, and what the remeshing loses there
    /// comes back at t = 3 as a bump of 0.8 % of the radius).
    pub min_factor: f64,
    /// How fast the target length may grow with distance (dimensionless, default 0.15): `h`
    /// is at most `h(u) + gradation × |x − u|` for every vertex `u`, along edges.
    pub gradation: f64,
}

impl Default for CurvatureSizing {
    fn default() -> Self {
        Self {
            angle_per_edge: 0.35,
            min_factor: 0.2,
            gradation: 0.15,
        }
    }
}

impl Sizing {
    /// Whether every parameter is in its documented range: `None`, or the name of the first
    /// one that is not.
    pub fn invalid_field(&self) -> Option<&'static str> {
        match self {
            Sizing::Uniform => None,
            Sizing::Curvature(c) => {
                if !(c.angle_per_edge.is_finite() && c.angle_per_edge > 0.0) {
                    Some("angle_per_edge")
                } else if !(c.min_factor > 0.0 && c.min_factor <= 1.0) {
                    Some("min_factor")
                } else if !(c.gradation.is_finite() && c.gradation > 0.0) {
                    Some("gradation")
                } else {
                    None
                }
            }
        }
    }
}

/// A target edge length per vertex of one surface.
#[derive(Clone, Debug, PartialEq)]
pub struct SizingField {
    reference: f64,
    lengths: Vec<f64>,
}

impl SizingField {
    /// The target lengths of `surface`'s vertices under `sizing`, for the reference length
    /// `reference` (positive and finite; [`adaptive_samples`] checks it).
    fn of(
        surface: &TriMesh,
        adjacency: &Adjacency,
        reference: f64,
        sizing: &Sizing,
    ) -> SizingField {
        let n = surface.vertex_count();
        let lengths = match sizing {
            Sizing::Uniform => vec![reference; n],
            Sizing::Curvature(c) => curvature_lengths(surface, adjacency, reference, c),
        };
        SizingField { reference, lengths }
    }

    /// The reference length.
    pub fn reference(&self) -> f64 {
        self.reference
    }

    /// The target length of each vertex.
    pub fn lengths(&self) -> &[f64] {
        &self.lengths
    }

    /// Whether the target is the reference length at every vertex.
    pub fn is_uniform(&self) -> bool {
        self.lengths.iter().all(|&h| h == self.reference)
    }

    /// The CVT density that makes cells follow the field: `(reference / h)⁴` per vertex.
    pub fn density(&self) -> Vec<f64> {
        self.lengths
            .iter()
            .map(|&h| (self.reference / h).powi(4))
            .collect()
    }
}

/// `angle / κ` per vertex, clamped and graded (see [`CurvatureSizing`]).
fn curvature_lengths(
    surface: &TriMesh,
    adjacency: &Adjacency,
    reference: f64,
    c: &CurvatureSizing,
) -> Vec<f64> {
    let positions = surface.positions();
    let normals = surface.vertex_normals();
    let shortest = c.min_factor * reference;
    let mut lengths: Vec<f64> = (0..positions.len())
        .map(|v| {
            // The normal curvature along edge (v, u) from the circle through u tangent to
            // the surface at v: 2 |n·e| / |e|² (exact on a sphere).
            let p = positions[v];
            let n = normals[v];
            let curvature = adjacency
                .vertex_neighbors(v)
                .iter()
                .map(|&u| {
                    let e = positions[u as usize] - p;
                    let e2 = e.length_squared();
                    if e2 > 0.0 {
                        2.0 * n.dot(e).abs() / e2
                    } else {
                        0.0
                    }
                })
                .fold(0.0, f64::max);
            let h = if curvature > 0.0 {
                c.angle_per_edge / curvature
            } else {
                reference
            };
            h.clamp(shortest, reference)
        })
        .collect();
    grade(&mut lengths, positions, adjacency, c.gradation);
    lengths
}

/// Lowers `lengths` to the largest field below it that grows by at most `gradation` per unit
/// of distance along edges (Dijkstra from the shortest targets; ties by vertex index, so the
/// result is deterministic).
fn grade(lengths: &mut [f64], positions: &[DVec3], adjacency: &Adjacency, gradation: f64) {
    // Non-negative f64s order like their bit patterns.
    let mut queue: BinaryHeap<Reverse<(u64, u32)>> = lengths
        .iter()
        .enumerate()
        .map(|(v, h)| Reverse((h.to_bits(), v as u32)))
        .collect();
    while let Some(Reverse((bits, v))) = queue.pop() {
        let h = f64::from_bits(bits);
        if h > lengths[v as usize] {
            continue;
        }
        let p = positions[v as usize];
        for &u in adjacency.vertex_neighbors(v as usize) {
            let bound = h + gradation * p.distance(positions[u as usize]);
            if bound < lengths[u as usize] {
                lengths[u as usize] = bound;
                queue.push(Reverse((bound.to_bits(), u)));
            }
        }
    }
}

/// What the sampling did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct SamplingReport {
    /// Vertices of the advected surface.
    pub vertices: usize,
    /// Edges shorter than the band.
    pub short_edges: usize,
    /// Short edges collapsed to their midpoint (each adds its midpoint and removes its end
    /// points; a short edge is not collapsed when an end point already went with another).
    pub collapsed_edges: usize,
    /// Edges longer than the band (each adds its midpoint).
    pub long_edges: usize,
    /// Vertices removed as end points of short edges.
    pub removed_vertices: usize,
    /// Seeds returned.
    pub seeds: usize,
    /// The shortest target length over the surface, as a factor of the reference length.
    pub min_size_factor: f64,
}

/// Why a sampling failed.
#[derive(Clone, Debug, PartialEq)]
pub enum SamplingError {
    /// The surface has no edge adjacency (it is not an edge-manifold mesh).
    Mesh(MeshError),
    /// The reference length is not positive and finite.
    BadReference {
        /// The length given.
        reference: f64,
    },
    /// [`Samples::jittered`] was given a surface other than the one sampled.
    OtherSurface {
        /// Vertices of the surface given.
        vertices: usize,
        /// Vertices of the surface sampled.
        sampled: usize,
    },
}

impl fmt::Display for SamplingError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SamplingError::Mesh(e) => write!(f, "{e}"),
            SamplingError::BadReference { reference } => write!(
                f,
                "the reference edge length {reference} is not positive and finite"
            ),
            SamplingError::OtherSurface { vertices, sampled } => write!(
                f,
                "a surface of {vertices} vertices given for samples of one with {sampled}"
            ),
        }
    }
}

impl std::error::Error for SamplingError {}

/// Where a seed of [`Samples`] comes from, for [`Samples::jittered`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum SeedOrigin {
    /// A kept vertex.
    Vertex(u32),
    /// The midpoint of an edge (of a long one, or of a collapsed short one).
    Midpoint(u32, u32),
}

/// Seeds for the next remeshing and the sizing field they were drawn for.
#[derive(Clone, Debug, PartialEq)]
pub struct Samples {
    /// Kept vertices in vertex order, then midpoints in edge order (deterministic).
    pub seeds: Vec<DVec3>,
    /// The target edge length at each vertex of the sampled surface.
    pub sizes: SizingField,
    /// What the sampling did.
    pub report: SamplingReport,
    /// The origin of each seed, in the order of `seeds`.
    origins: Vec<SeedOrigin>,
}

impl Samples {
    /// Another draw of the same sampling, for a remeshing retried after a failure: each seed
    /// moved along the sampled `surface` by a random fraction in `[0, amplitude)` of an edge
    /// (a vertex's seed towards one of its neighbours, chosen at random; a midpoint's seed
    /// along its edge, either way), the fractions drawn from [`SplitMix64`] seeded with
    /// `stream`. The seeds stay on the surface, on the same sheet however thin it is (a
    /// jitter off the surface could be placed back onto the other side). `surface` must be
    /// the surface these samples were drawn from; `amplitude` is clamped to `[0, 0.5]` so
    /// that a midpoint's seed stays on its edge. Same `stream`, same seeds.
    ///
    /// Fails, as [`adaptive_samples`] does, when `surface` has no edge adjacency.
    pub fn jittered(
        &self,
        surface: &TriMesh,
        amplitude: f64,
        stream: u64,
    ) -> Result<Vec<DVec3>, SamplingError> {
        if surface.vertex_count() != self.sizes.lengths.len() {
            return Err(SamplingError::OtherSurface {
                vertices: surface.vertex_count(),
                sampled: self.sizes.lengths.len(),
            });
        }
        let adjacency = Adjacency::try_new(surface).map_err(SamplingError::Mesh)?;
        let amplitude = if amplitude.is_nan() {
            0.0
        } else {
            amplitude.clamp(0.0, 0.5)
        };
        let positions = surface.positions();
        let mut rng = SplitMix64::new(stream);
        Ok(self
            .seeds
            .iter()
            .zip(&self.origins)
            .map(|(&seed, origin)| match *origin {
                SeedOrigin::Vertex(v) => {
                    let ring = adjacency.vertex_neighbors(v as usize);
                    let pick = rng.next_u64();
                    let fraction = amplitude * rng.next_f64();
                    match ring.get((pick % ring.len().max(1) as u64) as usize) {
                        Some(&u) => seed.lerp(positions[u as usize], fraction),
                        None => seed,
                    }
                }
                SeedOrigin::Midpoint(a, b) => {
                    let shift = amplitude * (2.0 * rng.next_f64() - 1.0);
                    seed + shift * (positions[b as usize] - positions[a as usize])
                }
            })
            .collect())
    }
}

/// The seeds for remeshing `surface` so that each edge's length (measured by `metric`)
/// stays in `bounds` times the smaller target length of its end points, the targets
/// following `sizing` around the `reference` length.
pub fn adaptive_samples(
    surface: &TriMesh,
    reference: f64,
    sizing: &Sizing,
    bounds: EdgeBounds,
    metric: EdgeMetric,
) -> Result<Samples, SamplingError> {
    if !(reference.is_finite() && reference > 0.0) {
        return Err(SamplingError::BadReference { reference });
    }
    let adjacency = Adjacency::try_new(surface).map_err(SamplingError::Mesh)?;
    let sizes = SizingField::of(surface, &adjacency, reference, sizing);
    let positions = surface.positions();
    let mut removed = vec![false; positions.len()];
    let mut midpoints = Vec::new();
    let mut report = SamplingReport {
        vertices: positions.len(),
        min_size_factor: sizes.lengths.iter().copied().fold(reference, f64::min) / reference,
        ..SamplingReport::default()
    };
    // The lifted normals, when the metric has them.
    let lifted_normals: Option<Vec<DVec3>> = match metric {
        EdgeMetric::Euclidean => None,
        EdgeMetric::Lifted {
            scale,
            max_scaled_curvature,
        } => {
            let scale = if scale.is_finite() {
                scale.max(0.0)
            } else {
                0.0
            };
            let normals = surface.vertex_normals();
            Some(
                match max_scaled_curvature.filter(|c| c.is_finite() && *c > 0.0) {
                    None => normals.into_iter().map(|n| n * scale).collect(),
                    Some(cap) => normals
                        .into_iter()
                        .zip(capped_lift_scales(surface, scale, cap))
                        .map(|(n, s)| n * s)
                        .collect(),
                },
            )
        }
    };
    for &[a, b] in adjacency.edges() {
        let (pa, pb) = (positions[a as usize], positions[b as usize]);
        let h = sizes.lengths[a as usize].min(sizes.lengths[b as usize]);
        let spatial = pa.distance(pb);
        let (length, floor) = match &lifted_normals {
            None => (spatial, 0.0),
            Some(n) => (
                (pa.distance_squared(pb) + n[a as usize].distance_squared(n[b as usize])).sqrt(),
                bounds.lifted_spatial_min_factor * h,
            ),
        };
        if length < bounds.min_factor * h || spatial < floor {
            report.short_edges += 1;
            // A matching: an edge collapses only if neither end point went with an earlier
            // one, so each collapse trades two seeds for one. (Collapsing every short edge
            // adds one midpoint per edge but removes each vertex once: a patch of short
            // edges would triple its seeds at every step.)
            if !removed[a as usize] && !removed[b as usize] {
                report.collapsed_edges += 1;
                removed[a as usize] = true;
                removed[b as usize] = true;
                midpoints.push(((pa + pb) * 0.5, SeedOrigin::Midpoint(a, b)));
            }
        } else if length > bounds.max_factor * h && spatial >= 2.0 * floor {
            report.long_edges += 1;
            midpoints.push(((pa + pb) * 0.5, SeedOrigin::Midpoint(a, b)));
        }
    }
    let (mut seeds, mut origins): (Vec<DVec3>, Vec<SeedOrigin>) = positions
        .iter()
        .zip(&removed)
        .enumerate()
        .filter(|(_, (_, gone))| !**gone)
        .map(|(v, (p, _))| (*p, SeedOrigin::Vertex(v as u32)))
        .unzip();
    report.removed_vertices = positions.len() - seeds.len();
    for (p, origin) in midpoints {
        seeds.push(p);
        origins.push(origin);
    }
    report.seeds = seeds.len();
    Ok(Samples {
        seeds,
        sizes,
        report,
        origins,
    })
}
