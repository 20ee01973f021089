//! The bumpy blob: a geodesic sphere displaced radially by a smooth sum of low-frequency
//! waves, with optional random vertex noise. Other crates' tests use it as their "noisy bumpy
//! mesh": curved everywhere, not symmetric, and (with noise) of mediocre quality.
//!
//! The radius in direction `x̂` is `R (1 + Σ_k w_k cos(π f_k (d_k · x̂) + φ_k))`, with random
//! unit directions `d_k`, frequencies `f_k` (periods per diameter), phases `φ_k` and weights
//! scaled so that `Σ |w_k|` is the bump amplitude `< 1`: the surface is star-shaped around
//! the centre, so the radial map of the sphere mesh cannot fold. The noise moves each vertex
//! of the unit sphere tangentially (then re-projects it) and scales its radius, both by at most
//! the given fraction of the edge length; a tangential move that turns a triangle over is
//! reported as [`GeneratorError::FoldedTriangle`].

use std::f64::consts::{PI, TAU};

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::{
    GeneratorError, finish, icosphere_with_edge, require, require_finite_point, require_positive,
    require_vertex_budget,
};
use crate::TriMesh;
use crate::rng::SplitMix64;

/// The parameters of [`bumpy_blob`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BumpyBlobParams {
    /// Centre.
    pub center: DVec3,
    /// Mean radius `R`.
    pub radius: f64,
    /// Wanted mean edge length of the underlying geodesic sphere.
    pub target_edge: f64,
    /// Number of waves summed.
    pub bump_count: u32,
    /// `Σ |w_k|`: the largest relative deviation of the radius from `R`, in `[0, 1)`.
    pub bump_amplitude: f64,
    /// Largest wave frequency, in periods per diameter (at least 1; frequencies are drawn in
    /// `[1, max]`).
    pub max_bump_frequency: f64,
    /// Largest radial move per vertex, as a fraction of the edge length: each radius is
    /// scaled by `1 + ε`, `|ε| <= radial_noise · target_edge / R`; in `[0, 0.5]`.
    pub radial_noise: f64,
    /// Largest tangential move per vertex, as a fraction of the edge length, in `[0, 0.3]`.
    pub tangential_noise: f64,
    /// Seed of the random waves and noise.
    pub seed: u64,
}

impl Default for BumpyBlobParams {
    fn default() -> Self {
        Self {
            center: DVec3::ZERO,
            radius: 1.0,
            target_edge: 0.08,
            bump_count: 8,
            bump_amplitude: 0.2,
            max_bump_frequency: 3.0,
            radial_noise: 0.0,
            tangential_noise: 0.0,
            seed: 1,
        }
    }
}

/// One wave of the radius function.
struct Wave {
    direction: DVec3,
    frequency: f64,
    phase: f64,
    weight: f64,
}

/// The bumpy blob (see the module docs). Same parameters, same mesh, bit for bit.
pub fn bumpy_blob(params: &BumpyBlobParams) -> Result<TriMesh, GeneratorError> {
    require_finite_point("center", params.center)?;
    require_positive("radius", params.radius)?;
    require_positive("target_edge", params.target_edge)?;
    let amplitude = params.bump_amplitude;
    require(
        "bump_amplitude",
        amplitude,
        (0.0..1.0).contains(&amplitude),
        "in [0, 1)",
    )?;
    require(
        "max_bump_frequency",
        params.max_bump_frequency,
        params.max_bump_frequency >= 1.0,
        "finite and >= 1",
    )?;
    require(
        "radial_noise",
        params.radial_noise,
        (0.0..=0.5).contains(&params.radial_noise),
        "in [0, 0.5]",
    )?;
    require(
        "tangential_noise",
        params.tangential_noise,
        (0.0..=0.3).contains(&params.tangential_noise),
        "in [0, 0.3]",
    )?;
    let largest = params.radius * (1.0 + amplitude);
    require_vertex_budget(4.0 * PI * largest * largest, params.target_edge)?;

    let mut rng = SplitMix64::new(params.seed);
    let mut waves: Vec<Wave> = (0..params.bump_count)
        .map(|_| {
            let direction = rng.unit_vector();
            let frequency = rng.uniform(1.0, params.max_bump_frequency);
            let phase = rng.uniform(0.0, TAU);
            let sign = if rng.next_u64() & 1 == 0 { 1.0 } else { -1.0 };
            Wave {
                direction,
                frequency,
                phase,
                weight: sign * rng.uniform(0.5, 1.0),
            }
        })
        .collect();
    let total_weight: f64 = waves.iter().map(|w| w.weight.abs()).sum();
    for w in &mut waves {
        w.weight *= amplitude / total_weight;
    }
    let relative_radius = |unit: DVec3| -> f64 {
        1.0 + waves
            .iter()
            .map(|w| w.weight * (PI * w.frequency * w.direction.dot(unit) + w.phase).cos())
            .sum::<f64>()
    };

    let unit_edge = params.target_edge / params.radius;
    let sphere = icosphere_with_edge(DVec3::ZERO, 1.0, unit_edge);
    let edge = sphere.mean_edge_length();
    let (mut directions, triangles) = sphere.into_parts();
    if params.tangential_noise > 0.0 {
        let reach = params.tangential_noise * edge;
        for d in &mut directions {
            let offset = rng.unit_vector() * (reach * rng.next_f64());
            let tangential = offset - offset.dot(*d) * *d;
            *d = (*d + tangential).normalize();
        }
        // A triangle stays outward when its cone from the centre has positive volume.
        if let Some(t) = triangles.iter().position(|&[a, b, c]| {
            let (a, b, c) = (
                directions[a as usize],
                directions[b as usize],
                directions[c as usize],
            );
            a.dot(b.cross(c)) <= 0.0
        }) {
            return Err(GeneratorError::FoldedTriangle { triangle: t });
        }
    }
    let positions = directions
        .iter()
        .map(|&d| {
            let noise = if params.radial_noise > 0.0 {
                1.0 + params.radial_noise * edge * rng.uniform(-1.0, 1.0)
            } else {
                1.0
            };
            params.center + d * (params.radius * relative_radius(d) * noise)
        })
        .collect();
    finish(positions, triangles)
}
