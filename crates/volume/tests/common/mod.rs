//! Shared test fixtures: surfaces, perturbations and seed sets, all deterministic.
#![allow(dead_code)]

use glam::DVec3;
use meniscus_mesh::TriMesh;
use meniscus_mesh::generators::{TorusParams, icosphere, torus};
use meniscus_mesh::rng::SplitMix64;

/// A centre away from the coordinate origin, so nothing relies on symmetry about 0.
pub const CENTRE: DVec3 = DVec3::new(0.3, -0.2, 0.45);

/// The geodesic sphere of radius `r` around [`CENTRE`].
pub fn sphere(r: f64, frequency: u32) -> TriMesh {
    icosphere(CENTRE, r, frequency)
}

/// A ring torus around [`CENTRE`] (axis z), major radius 1, minor radius 0.35.
pub fn ring_torus(target_edge: f64) -> TriMesh {
    torus(&TorusParams {
        center: CENTRE,
        axis: DVec3::new(0.1, 0.2, 1.0),
        major_radius: 1.0,
        minor_radius: 0.35,
        target_edge,
    })
    .expect("valid torus parameters")
}

/// `mesh` scaled by `s` about `centre` (same triangles).
pub fn scaled(mesh: &TriMesh, centre: DVec3, s: f64) -> TriMesh {
    let mut out = mesh.clone();
    for p in out.positions_mut() {
        *p = centre + s * (*p - centre);
    }
    out
}

/// Every vertex moved along its unit normal by a uniform amount in `[-amplitude, amplitude]`.
pub fn perturbed(mesh: &TriMesh, amplitude: f64, seed: u64) -> TriMesh {
    let mut rng = SplitMix64::new(seed);
    let normals = mesh.vertex_normals();
    let mut out = mesh.clone();
    for (p, n) in out.positions_mut().iter_mut().zip(&normals) {
        *p += rng.uniform(-amplitude, amplitude) * *n;
    }
    out
}

/// Each point moved by a random vector of length up to `amplitude`.
pub fn jittered(points: &[DVec3], amplitude: f64, seed: u64) -> Vec<DVec3> {
    let mut rng = SplitMix64::new(seed);
    points
        .iter()
        .map(|&p| p + rng.unit_vector() * amplitude * rng.next_f64())
        .collect()
}

/// `count` uniform random points in the box `[lo, hi]`.
pub fn in_box(lo: DVec3, hi: DVec3, count: usize, seed: u64) -> Vec<DVec3> {
    let mut rng = SplitMix64::new(seed);
    (0..count).map(|_| rng.point_in_box(lo, hi)).collect()
}

/// `count` uniform random points on the sphere of radius `r` around `centre`.
pub fn on_sphere(centre: DVec3, r: f64, count: usize, seed: u64) -> Vec<DVec3> {
    let mut rng = SplitMix64::new(seed);
    (0..count).map(|_| centre + r * rng.unit_vector()).collect()
}

/// Every `step`-th vertex of `mesh`.
pub fn every(mesh: &TriMesh, step: usize) -> Vec<DVec3> {
    mesh.positions().iter().step_by(step).copied().collect()
}

/// The largest circumradius of the triangles of `mesh`.
pub fn max_circumradius(mesh: &TriMesh) -> f64 {
    (0..mesh.triangle_count())
        .map(|t| {
            let [a, b, c] = mesh.triangle_corners(t);
            let (ab, bc, ca) = (a.distance(b), b.distance(c), c.distance(a));
            let twice_area = (b - a).cross(c - a).length();
            ab * bc * ca / (2.0 * twice_area)
        })
        .fold(0.0, f64::max)
}

/// The closest point of triangle `abc` to `p` (Ericson, Real-Time Collision Detection 5.1.5).
pub fn closest_on_triangle(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> DVec3 {
    let [u, v, w] = meniscus_mesh::closest_on_triangle(p, a, b, c);
    a * u + b * v + c * w
}

/// The largest distance from a vertex of `mesh` to the surface `to` (brute force).
pub fn max_distance_to(mesh: &TriMesh, to: &TriMesh) -> f64 {
    mesh.positions()
        .iter()
        .map(|&p| {
            (0..to.triangle_count())
                .map(|t| {
                    let [a, b, c] = to.triangle_corners(t);
                    p.distance(closest_on_triangle(p, a, b, c))
                })
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max)
}

/// How far a mesh inscribed in a surface of smallest curvature radius `radius` can be from
/// it: a flat triangle of circumradius `ρ` bulges by at most `ρ² / (2 radius)` (to first
/// order) from the sphere of that radius through its corners.
pub fn inscribed_gap(mesh: &TriMesh, radius: f64) -> f64 {
    let rho = max_circumradius(mesh);
    rho * rho / (2.0 * radius)
}
