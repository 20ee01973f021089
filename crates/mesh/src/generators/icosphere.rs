//! Geodesic spheres (the icosahedron with subdivided faces, projected onto the sphere) and
//! the ellipsoids scaled from them.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::{
    GeneratorError, finish, require_finite_point, require_positive, require_vertex_budget,
};
use crate::TriMesh;

/// A geodesic sphere: the icosahedron with each face split into `frequency²` triangles,
/// projected onto the sphere. It has `10 f² + 2` vertices and `20 f²` triangles (frequency 128
/// gives the 327,680-triangle benchmark sphere). `frequency` is clamped to at least 1.
pub fn icosphere(center: DVec3, radius: f64, frequency: u32) -> TriMesh {
    let n = frequency.max(1) as usize;
    let (corners, faces) = icosahedron();
    let edge_key = |a: usize, b: usize| (a.min(b), a.max(b));
    let mut edges: Vec<(usize, usize)> = faces
        .iter()
        .flat_map(|f| {
            [
                edge_key(f[0], f[1]),
                edge_key(f[1], f[2]),
                edge_key(f[2], f[0]),
            ]
        })
        .collect();
    edges.sort_unstable();
    edges.dedup();

    let mut positions: Vec<DVec3> = corners.clone();
    // Interior points of edge e start at 12 + e (n - 1), ordered from the smaller corner.
    for &(a, b) in &edges {
        for s in 1..n {
            positions.push(corners[a].lerp(corners[b], s as f64 / n as f64));
        }
    }
    let edge_point = |a: usize, b: usize, s: usize| -> u32 {
        // Point s steps from corner a towards corner b (0 < s < n).
        let e = edges
            .binary_search(&edge_key(a, b))
            .expect("edge of the icosahedron");
        let steps = if a < b { s } else { n - s };
        (12 + e * (n - 1) + steps - 1) as u32
    };
    let mut triangles = Vec::with_capacity(20 * n * n);
    for f in &faces {
        let [a, b, c] = *f;
        // Interior lattice points (i, j) with i, j >= 1 and i + j <= n - 1, row by row.
        let mut interior_index = vec![0u32; (n + 1) * (n + 1)];
        for i in 1..n {
            for j in 1..n - i {
                interior_index[i * (n + 1) + j] = positions.len() as u32;
                let p = corners[a]
                    + (corners[b] - corners[a]) * (i as f64 / n as f64)
                    + (corners[c] - corners[a]) * (j as f64 / n as f64);
                positions.push(p);
            }
        }
        let index = |i: usize, j: usize| -> u32 {
            let k = n - i - j;
            match (i, j, k) {
                (0, 0, _) => a as u32,
                (_, 0, 0) => b as u32,
                (0, _, 0) => c as u32,
                (_, 0, _) => edge_point(a, b, i),
                (0, _, _) => edge_point(a, c, j),
                (_, _, 0) => edge_point(b, c, j),
                _ => interior_index[i * (n + 1) + j],
            }
        };
        for i in 0..n {
            for j in 0..n - i {
                triangles.push([index(i, j), index(i + 1, j), index(i, j + 1)]);
                if i + j + 2 <= n {
                    triangles.push([index(i + 1, j), index(i + 1, j + 1), index(i, j + 1)]);
                }
            }
        }
    }
    for p in &mut positions {
        *p = center + p.normalize() * radius;
    }
    TriMesh::new_unchecked(positions, triangles)
}

/// The geodesic sphere whose mean edge length is closest to `target_edge` (see [`icosphere`]).
/// The frequency is chosen from the measured mean edge of a reference subdivision, since the
/// projection stretches edges unevenly.
pub fn icosphere_with_edge(center: DVec3, radius: f64, target_edge: f64) -> TriMesh {
    const REFERENCE_FREQUENCY: u32 = 16;
    let reference = icosphere(DVec3::ZERO, 1.0, REFERENCE_FREQUENCY).mean_edge_length();
    // The mean edge scales as 1 / frequency; pick the nearer of the two bracketing integers.
    let ideal =
        reference * REFERENCE_FREQUENCY as f64 * radius / target_edge.max(f64::MIN_POSITIVE);
    let lo = (ideal.floor().max(1.0)) as u32;
    let hi = lo + 1;
    let edge_at = |f: u32| reference * REFERENCE_FREQUENCY as f64 * radius / f as f64;
    let frequency = if (edge_at(lo) - target_edge).abs() <= (edge_at(hi) - target_edge).abs() {
        lo
    } else {
        hi
    };
    icosphere(center, radius, frequency.min(4096))
}

/// An axis-aligned ellipsoid: the parameters of [`ellipsoid`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EllipsoidParams {
    /// Centre.
    pub center: DVec3,
    /// Semi-axis lengths along x, y and z.
    pub semi_axes: DVec3,
    /// Wanted mean edge length.
    pub target_edge: f64,
}

impl Default for EllipsoidParams {
    fn default() -> Self {
        Self {
            center: DVec3::ZERO,
            semi_axes: DVec3::new(1.0, 0.75, 0.5),
            target_edge: 0.1,
        }
    }
}

/// A geodesic sphere scaled by the semi-axes: triangles are stretched by the axis ratios, so
/// keep them moderate (below about 2) where shape quality matters. The frequency is the one
/// whose scaled mean edge is nearest `target_edge`.
pub fn ellipsoid(params: &EllipsoidParams) -> Result<TriMesh, GeneratorError> {
    require_finite_point("center", params.center)?;
    require_positive("semi_axes.x", params.semi_axes.x)?;
    require_positive("semi_axes.y", params.semi_axes.y)?;
    require_positive("semi_axes.z", params.semi_axes.z)?;
    require_positive("target_edge", params.target_edge)?;
    let axes = params.semi_axes;
    // The ellipsoid's area lies between 4π times the products of the two smallest and of the
    // two largest semi-axes.
    let largest = axes.max_element();
    require_vertex_budget(
        4.0 * std::f64::consts::PI * largest * largest,
        params.target_edge,
    )?;
    const REFERENCE_FREQUENCY: u32 = 16;
    let scaled = |mesh: TriMesh| {
        let (mut positions, triangles) = mesh.into_parts();
        for p in &mut positions {
            *p = params.center + *p * axes;
        }
        (positions, triangles)
    };
    let (p, t) = scaled(icosphere(DVec3::ZERO, 1.0, REFERENCE_FREQUENCY));
    let reference_edge = TriMesh::new_unchecked(p, t).mean_edge_length();
    let frequency = (REFERENCE_FREQUENCY as f64 * reference_edge / params.target_edge)
        .round()
        .max(1.0) as u32;
    let (positions, triangles) = scaled(icosphere(DVec3::ZERO, 1.0, frequency));
    finish(positions, triangles)
}

/// The regular icosahedron on the unit sphere: 12 corners and 20 outward faces.
fn icosahedron() -> (Vec<DVec3>, Vec<[usize; 3]>) {
    let phi = (1.0 + 5f64.sqrt()) / 2.0;
    let mut corners = Vec::with_capacity(12);
    for &(s, t) in &[(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)] {
        corners.push(DVec3::new(0.0, s, t * phi));
        corners.push(DVec3::new(s, t * phi, 0.0));
        corners.push(DVec3::new(t * phi, 0.0, s));
    }
    for c in &mut corners {
        *c = c.normalize();
    }
    // Faces: triples of mutually adjacent corners (edge length = the minimum distance).
    let edge = corners[0].distance(corners.iter().skip(1).copied().fold(corners[1], |best, c| {
        if corners[0].distance(c) < corners[0].distance(best) {
            c
        } else {
            best
        }
    }));
    let adjacent = |a: usize, b: usize| (corners[a].distance(corners[b]) - edge).abs() < 1e-9;
    let mut faces = Vec::with_capacity(20);
    for a in 0..12 {
        for b in a + 1..12 {
            for c in b + 1..12 {
                if adjacent(a, b) && adjacent(b, c) && adjacent(c, a) {
                    let normal = (corners[b] - corners[a]).cross(corners[c] - corners[a]);
                    let centroid = corners[a] + corners[b] + corners[c];
                    faces.push(if normal.dot(centroid) > 0.0 {
                        [a, b, c]
                    } else {
                        [a, c, b]
                    });
                }
            }
        }
    }
    (corners, faces)
}
