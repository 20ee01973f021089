//! Shared test fixtures: shapes, random seeds on a mesh, the closest point on a mesh (a
//! uniform grid over the triangles, checked against brute force), and a minimal Lloyd loop.
#![allow(dead_code)]

use glam::DVec3;
use meniscus_mesh::TriMesh;
use meniscus_mesh::generators::{
    BumpyBlobParams, DumbbellParams, TorusParams, bumpy_blob, dumbbell, icosphere, torus,
};
use meniscus_mesh::rng::SplitMix64;
use meniscus_rvd::{Point, RestrictedVoronoi, RvdConfig, Surface};

/// Whether the slow cases run (`MENISCUS_SLOW_TESTS=1`).
pub fn slow_tests() -> bool {
    std::env::var("MENISCUS_SLOW_TESTS").is_ok_and(|v| v == "1")
}

/// The shapes of the remeshing acceptance list with their genus: `fine` ones for 10k seeds
/// (30k–60k triangles), coarse ones for 1k seeds (5k–10k triangles).
pub fn shapes(fine: bool) -> Vec<(&'static str, TriMesh, i64)> {
    let k = if fine { 1.0 } else { 2.5 };
    vec![
        (
            "icosphere",
            icosphere(DVec3::new(0.1, -0.2, 0.3), 1.0, if fine { 48 } else { 20 }),
            0,
        ),
        (
            "torus",
            torus(&TorusParams {
                target_edge: 0.02 * k,
                ..TorusParams::default()
            })
            .expect("torus"),
            1,
        ),
        (
            "dumbbell",
            dumbbell(&DumbbellParams {
                target_edge: 0.006 * k,
                ..DumbbellParams::default()
            })
            .expect("dumbbell"),
            0,
        ),
        (
            "bumpy noisy blob",
            bumpy_blob(&BumpyBlobParams {
                target_edge: 0.03 * k,
                radial_noise: 0.2,
                tangential_noise: 0.1,
                ..BumpyBlobParams::default()
            })
            .expect("blob"),
            0,
        ),
    ]
}

/// Length of the bounding-box diagonal.
pub fn diagonal(mesh: &TriMesh) -> f64 {
    let (lo, hi) = mesh.bounding_box().expect("vertices");
    (hi - lo).length()
}

/// `count` points uniformly distributed on the mesh (area-weighted triangle, uniform
/// barycentric coordinates): they lie on the surface.
pub fn random_points_on(mesh: &TriMesh, count: usize, seed: u64) -> Vec<DVec3> {
    let mut rng = SplitMix64::new(seed);
    let areas: Vec<f64> = (0..mesh.triangle_count())
        .map(|t| {
            let [a, b, c] = mesh.triangle_corners(t);
            0.5 * (b - a).cross(c - a).length()
        })
        .collect();
    let mut cumulative = Vec::with_capacity(areas.len());
    let mut total = 0.0;
    for a in &areas {
        total += a;
        cumulative.push(total);
    }
    (0..count)
        .map(|_| {
            let x = rng.next_f64() * total;
            let t = cumulative.partition_point(|&c| c < x).min(areas.len() - 1);
            let [a, b, c] = mesh.triangle_corners(t);
            let (mut u, mut v) = (rng.next_f64(), rng.next_f64());
            if u + v > 1.0 {
                u = 1.0 - u;
                v = 1.0 - v;
            }
            a + u * (b - a) + v * (c - a)
        })
        .collect()
}

/// The point of triangle `abc` closest to `p` (Ericson, "Real-Time Collision Detection",
/// 5.1.5: Voronoi regions of the corners, edges and face).
pub fn closest_on_triangle(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> DVec3 {
    let [u, v, w] = meniscus_mesh::closest_on_triangle(p, a, b, c);
    a * u + b * v + c * w
}

/// The closest point on a mesh by brute force over all triangles (the oracle).
pub fn closest_on_mesh_brute(mesh: &TriMesh, p: DVec3) -> DVec3 {
    let mut best = DVec3::splat(f64::INFINITY);
    let mut d = f64::INFINITY;
    for t in 0..mesh.triangle_count() {
        let [a, b, c] = mesh.triangle_corners(t);
        let q = closest_on_triangle(p, a, b, c);
        let dq = q.distance_squared(p);
        if dq < d {
            d = dq;
            best = q;
        }
    }
    best
}

/// Closest point on a mesh through a uniform grid of triangle boxes: rings of cells around
/// the query's cell are searched until the best distance found is within the searched box.
pub struct ClosestPoint<'m> {
    mesh: &'m TriMesh,
    lo: DVec3,
    cell: f64,
    dims: [usize; 3],
    offsets: Vec<u32>,
    items: Vec<u32>,
}

impl<'m> ClosestPoint<'m> {
    /// Grid with cells of about twice the mean edge length.
    pub fn new(mesh: &'m TriMesh) -> Self {
        let (lo, hi) = mesh.bounding_box().expect("vertices");
        let cell = 2.0 * mesh.mean_edge_length();
        let dims = [0, 1, 2].map(|k| (((hi[k] - lo[k]) / cell).floor() as usize + 1).max(1));
        let index = |c: [usize; 3]| (c[2] * dims[1] + c[1]) * dims[0] + c[0];
        let cell_of = |p: DVec3| {
            [0, 1, 2].map(|k| (((p[k] - lo[k]) / cell).floor().max(0.0) as usize).min(dims[k] - 1))
        };
        let mut pairs: Vec<(u32, u32)> = Vec::new();
        for t in 0..mesh.triangle_count() {
            let [a, b, c] = mesh.triangle_corners(t);
            let (c0, c1) = (cell_of(a.min(b).min(c)), cell_of(a.max(b).max(c)));
            for z in c0[2]..=c1[2] {
                for y in c0[1]..=c1[1] {
                    for x in c0[0]..=c1[0] {
                        pairs.push((index([x, y, z]) as u32, t as u32));
                    }
                }
            }
        }
        pairs.sort_unstable();
        let n = dims[0] * dims[1] * dims[2];
        let mut offsets = vec![0u32; n + 1];
        for &(c, _) in &pairs {
            offsets[c as usize + 1] += 1;
        }
        for k in 0..n {
            offsets[k + 1] += offsets[k];
        }
        Self {
            mesh,
            lo,
            cell,
            dims,
            offsets,
            items: pairs.into_iter().map(|(_, t)| t).collect(),
        }
    }

    /// The closest point of the mesh to `p`.
    pub fn closest(&self, p: DVec3) -> DVec3 {
        self.closest_with_triangle(p).0
    }

    /// The closest point of the mesh to `p` and the triangle it lies on.
    pub fn closest_with_triangle(&self, p: DVec3) -> (DVec3, usize) {
        let dims = self.dims;
        let c: [i64; 3] = [0, 1, 2].map(|k| ((p[k] - self.lo[k]) / self.cell).floor() as i64);
        let mut best = (DVec3::splat(f64::INFINITY), usize::MAX);
        let mut best_d2 = f64::INFINITY;
        let max_ring = dims.iter().copied().max().unwrap_or(1) as i64
            + c.iter().map(|x| x.abs()).max().unwrap_or(0);
        for ring in 0..=max_ring {
            for z in c[2] - ring..=c[2] + ring {
                for y in c[1] - ring..=c[1] + ring {
                    for x in c[0] - ring..=c[0] + ring {
                        let on_shell = [x - c[0], y - c[1], z - c[2]]
                            .iter()
                            .any(|d| d.abs() == ring);
                        if !on_shell
                            || x < 0
                            || y < 0
                            || z < 0
                            || x >= dims[0] as i64
                            || y >= dims[1] as i64
                            || z >= dims[2] as i64
                        {
                            continue;
                        }
                        let i = ((z as usize * dims[1]) + y as usize) * dims[0] + x as usize;
                        for &t in
                            &self.items[self.offsets[i] as usize..self.offsets[i + 1] as usize]
                        {
                            let [a, b, cc] = self.mesh.triangle_corners(t as usize);
                            let q = closest_on_triangle(p, a, b, cc);
                            let d2 = q.distance_squared(p);
                            if d2 < best_d2 || (d2 == best_d2 && (t as usize) < best.1) {
                                best_d2 = d2;
                                best = (q, t as usize);
                            }
                        }
                    }
                }
            }
            // Everything outside the searched box is at least `ring` cells away.
            let reach = ring as f64 * self.cell;
            if best_d2 <= reach * reach {
                break;
            }
        }
        best
    }
}

/// Seeds in `R^3`.
pub fn to_points(v: &[DVec3]) -> Vec<Point<3>> {
    v.iter().map(|p| p.to_array()).collect()
}

/// `iterations` Lloyd steps on `mesh`: every seed moves to its cell's centroid, then to the
/// closest point of the mesh.
pub fn lloyd(mesh: &TriMesh, seeds: Vec<DVec3>, iterations: usize) -> Vec<DVec3> {
    let surface = Surface::from_mesh(mesh).expect("surface");
    let closest = ClosestPoint::new(mesh);
    let mut seeds = seeds;
    for _ in 0..iterations {
        let rvd = RestrictedVoronoi::new(&surface, &to_points(&seeds), &RvdConfig::default())
            .expect("diagram");
        let cvt = rvd.cvt();
        seeds = cvt
            .centroids
            .iter()
            .map(|c| closest.closest(DVec3::from_array(*c)))
            .collect();
    }
    seeds
}
