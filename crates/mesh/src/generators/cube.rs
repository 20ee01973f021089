//! An axis-aligned cube with each face split into an `n × n` grid of squares, each square cut
//! along the same diagonal: flat faces (many coplanar triangles), right angles, and six corners
//! of valence 4 (the other two corners and every other vertex have valence 6). Meant for
//! degenerate-input tests of algorithms that assume curvature.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::{GeneratorError, MAX_GENERATED_VERTICES, finish, require, require_finite_point};
use crate::TriMesh;

/// An axis-aligned cube: the parameters of [`cube`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CubeParams {
    /// Centre.
    pub center: DVec3,
    /// Edge length of the cube.
    pub side: f64,
    /// Number of grid cells along each edge of the cube (at least 1).
    pub subdivisions: u32,
}

impl Default for CubeParams {
    fn default() -> Self {
        Self {
            center: DVec3::ZERO,
            side: 1.0,
            subdivisions: 8,
        }
    }
}

/// A cube with `6 n² + 2` vertices and `12 n²` triangles. Its volume is `side³` up to
/// rounding (the faces are exactly flat).
pub fn cube(params: &CubeParams) -> Result<TriMesh, GeneratorError> {
    require_finite_point("center", params.center)?;
    require("side", params.side, params.side > 0.0, "finite and > 0")?;
    let n = params.subdivisions as usize;
    require(
        "subdivisions",
        n as f64,
        n >= 1 && 6 * n * n + 2 <= MAX_GENERATED_VERTICES,
        "at least 1, and at most MAX_GENERATED_VERTICES vertices",
    )?;
    // Every face's grid points, as integer lattice coordinates in [0, n]³ (shared points on
    // the cube's edges coincide exactly, so they weld by their key).
    let mut keys: Vec<[u32; 3]> = Vec::with_capacity(6 * (n + 1) * (n + 1));
    let mut local_triangles: Vec<[usize; 3]> = Vec::with_capacity(12 * n * n);
    for axis in 0..3 {
        for positive in [false, true] {
            // (u, v, axis) right-handed for the positive face; swapped for the negative one, so
            // that u × v is the outward normal.
            let (mut u, mut v) = ((axis + 1) % 3, (axis + 2) % 3);
            if !positive {
                std::mem::swap(&mut u, &mut v);
            }
            let base = keys.len();
            for q in 0..=n {
                for p in 0..=n {
                    let mut key = [0u32; 3];
                    key[axis] = if positive { n as u32 } else { 0 };
                    key[u] = p as u32;
                    key[v] = q as u32;
                    keys.push(key);
                }
            }
            let point = |p: usize, q: usize| base + q * (n + 1) + p;
            for q in 0..n {
                for p in 0..n {
                    local_triangles.push([point(p, q), point(p + 1, q), point(p + 1, q + 1)]);
                    local_triangles.push([point(p, q), point(p + 1, q + 1), point(p, q + 1)]);
                }
            }
        }
    }
    let mut order: Vec<u32> = (0..keys.len() as u32).collect();
    order.sort_unstable_by_key(|&i| keys[i as usize]);
    let mut welded = vec![0u32; keys.len()];
    let mut positions = Vec::with_capacity(6 * n * n + 2);
    for (rank, &i) in order.iter().enumerate() {
        let key = keys[i as usize];
        if rank == 0 || keys[order[rank - 1] as usize] != key {
            let unit = DVec3::new(key[0] as f64, key[1] as f64, key[2] as f64) / n as f64;
            positions.push(params.center + params.side * (unit - DVec3::splat(0.5)));
        }
        welded[i as usize] = (positions.len() - 1) as u32;
    }
    let triangles = local_triangles
        .iter()
        .map(|t| t.map(|i| welded[i]))
        .collect();
    finish(positions, triangles)
}
