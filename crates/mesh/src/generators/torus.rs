//! A torus meshed by a staggered regular grid: rings around the tube, every other ring shifted
//! by half a step, so that each quad of the grid splits into two near-equilateral triangles.

use std::f64::consts::{PI, TAU};

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::{Frame, GeneratorError, finish, require, require_positive, require_vertex_budget};
use crate::TriMesh;

/// A ring torus around `axis`: the parameters of [`torus`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TorusParams {
    /// Centre of the hole.
    pub center: DVec3,
    /// Symmetry axis (any non-zero length).
    pub axis: DVec3,
    /// Distance from the centre to the tube's centre line, `R`.
    pub major_radius: f64,
    /// Radius of the tube, `r < R`.
    pub minor_radius: f64,
    /// Wanted edge length (met along the tube's centre circle).
    pub target_edge: f64,
}

impl Default for TorusParams {
    fn default() -> Self {
        Self {
            center: DVec3::ZERO,
            axis: DVec3::Z,
            major_radius: 1.0,
            minor_radius: 0.25,
            target_edge: 0.05,
        }
    }
}

/// A torus with `n_u × n_v` vertices: `n_u = round(2πR / h)` around the axis and
/// `n_v = round(2πr / (h √3 / 2))` (made even, for the staggering) around the tube, so the
/// triangles are equilateral on the circle of radius `R` and stretched by `(R ± r) / R` on the
/// outer and inner equators: well shaped for `r` well below `R`. Exact volume `2π² R r²`,
/// area `4π² R r`.
pub fn torus(params: &TorusParams) -> Result<TriMesh, GeneratorError> {
    let frame = Frame::new(params.center, params.axis)?;
    let (big, small, h) = (params.major_radius, params.minor_radius, params.target_edge);
    require_positive("major_radius", big)?;
    require_positive("minor_radius", small)?;
    require("minor_radius", small, small < big, "below major_radius")?;
    require_positive("target_edge", h)?;
    require_vertex_budget(4.0 * PI * PI * big * small, h)?;
    let n_u = ((TAU * big / h).round() as usize).max(3);
    let row_height = h * 3f64.sqrt() / 2.0;
    let n_v = (((TAU * small / row_height / 2.0).round() as usize) * 2).max(4);
    let mut positions = Vec::with_capacity(n_u * n_v);
    for j in 0..n_v {
        let v = TAU * j as f64 / n_v as f64;
        let shift = if j % 2 == 1 { 0.5 } else { 0.0 };
        let (ring_radius, height) = (big + small * v.cos(), small * v.sin());
        for i in 0..n_u {
            let u = TAU * (i as f64 + shift) / n_u as f64;
            positions.push(frame.place(ring_radius * u.cos(), ring_radius * u.sin(), height));
        }
    }
    // (u, v) counter-clockwise is outward: ∂x/∂u × ∂x/∂v points away from the tube's axis.
    let index = |i: usize, j: usize| ((j % n_v) * n_u + i % n_u) as u32;
    let mut triangles = Vec::with_capacity(2 * n_u * n_v);
    for j in 0..n_v {
        for i in 0..n_u {
            if j % 2 == 0 {
                // Ring j + 1 is shifted forward by half a step.
                triangles.push([index(i, j), index(i + 1, j), index(i, j + 1)]);
                triangles.push([index(i + 1, j), index(i + 1, j + 1), index(i, j + 1)]);
            } else {
                // Ring j is the shifted one.
                triangles.push([index(i, j), index(i + 1, j), index(i + 1, j + 1)]);
                triangles.push([index(i, j), index(i + 1, j + 1), index(i, j + 1)]);
            }
        }
    }
    finish(positions, triangles)
}
