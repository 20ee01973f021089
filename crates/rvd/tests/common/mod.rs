//! Shared test fixtures: meshes, seed sets, and the brute-force oracle.
#![allow(dead_code)]
#![allow(clippy::needless_range_loop)]

pub mod reference;

use glam::DVec3;
use meniscus_mesh::TriMesh;
use meniscus_mesh::rng::SplitMix64;
use meniscus_rvd::Point;

/// Unit-ish sphere, 20 f² triangles.
pub fn sphere(frequency: u32) -> TriMesh {
    meniscus_mesh::generators::icosphere(DVec3::new(0.1, -0.2, 0.3), 1.0, frequency)
}

/// A torus of major radius 1 and minor radius 0.4 with about `2 / h²·…` triangles of edge
/// `target_edge` (the mesh crate's generator).
pub fn torus(target_edge: f64) -> TriMesh {
    use meniscus_mesh::generators::{TorusParams, torus};
    torus(&TorusParams {
        major_radius: 1.0,
        minor_radius: 0.4,
        target_edge,
        ..TorusParams::default()
    })
    .expect("valid torus parameters")
}

/// A bumpy blob with radial and tangential vertex noise (the mesh crate's generator).
pub fn bumpy(target_edge: f64, seed: u64) -> TriMesh {
    use meniscus_mesh::generators::{BumpyBlobParams, bumpy_blob};
    bumpy_blob(&BumpyBlobParams {
        target_edge,
        radial_noise: 0.3,
        tangential_noise: 0.2,
        seed,
        ..BumpyBlobParams::default()
    })
    .expect("valid blob parameters")
}

/// The unit cube `[0, 1]³` split into `n × n` squares per face.
pub fn cube(n: u32) -> TriMesh {
    use meniscus_mesh::generators::{CubeParams, cube};
    cube(&CubeParams {
        center: DVec3::splat(0.5),
        side: 1.0,
        subdivisions: n,
    })
    .expect("valid cube parameters")
}

/// Uniform random points on the mesh (area-weighted triangle, uniform barycentrics) pushed
/// off the surface by up to `offset` along a random direction; with their interpolated
/// vertex normals.
pub fn surface_points(
    mesh: &TriMesh,
    count: usize,
    offset: f64,
    seed: u64,
) -> (Vec<DVec3>, Vec<DVec3>) {
    let mut rng = SplitMix64::new(seed);
    let normals = mesh.vertex_normals();
    let tris = mesh.triangles();
    let mut cumulative = Vec::with_capacity(tris.len());
    let mut total = 0.0;
    for t in 0..tris.len() {
        let [a, b, c] = mesh.triangle_corners(t);
        total += 0.5 * (b - a).cross(c - a).length();
        cumulative.push(total);
    }
    let mut points = Vec::with_capacity(count);
    let mut pnormals = Vec::with_capacity(count);
    for _ in 0..count {
        let x = rng.uniform(0.0, total);
        let t = cumulative.partition_point(|&c| c < x).min(tris.len() - 1);
        let (mut u, mut v) = (rng.next_f64(), rng.next_f64());
        if u + v > 1.0 {
            u = 1.0 - u;
            v = 1.0 - v;
        }
        let [a, b, c] = mesh.triangle_corners(t);
        let p = a + (b - a) * u + (c - a) * v;
        let [ia, ib, ic] = tris[t];
        let n = (normals[ia as usize] * (1.0 - u - v)
            + normals[ib as usize] * u
            + normals[ic as usize] * v)
            .normalize_or_zero();
        points.push(p + rng.unit_vector() * (offset * rng.next_f64()));
        pnormals.push(n);
    }
    (points, pnormals)
}

pub fn to_points3(v: &[DVec3]) -> Vec<Point<3>> {
    v.iter().map(|p| p.to_array()).collect()
}

/// One oracle piece: the polygon of seed `seed` on triangle `triangle`, with per-vertex line
/// pairs (incoming, outgoing). A line is `Line::Edge(e)` (edge joining corners e, e+1) or
/// `Line::Seed(j)`.
#[derive(Clone, Debug)]
pub struct OraclePiece<const D: usize> {
    pub triangle: usize,
    pub seed: usize,
    pub points: Vec<Point<D>>,
    pub lines: Vec<(Line, Line)>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Line {
    Edge(usize),
    Seed(usize),
}

fn d2<const D: usize>(a: &Point<D>, b: &Point<D>) -> f64 {
    (0..D).map(|k| (a[k] - b[k]) * (a[k] - b[k])).sum()
}

/// Brute force: every triangle clipped, for every seed, by the bisectors of every other seed
/// (plain floating point, in R^D, in order of distance to the triangle so that empty cells
/// are rejected early; the result is the intersection of all half-spaces regardless).
pub fn oracle<const D: usize>(
    points: &[Point<D>],
    triangles: &[[u32; 3]],
    seeds: &[Point<D>],
) -> Vec<OraclePiece<D>> {
    let mut out = Vec::new();
    for (t, tri) in triangles.iter().enumerate() {
        let corners = tri.map(|v| points[v as usize]);
        let mut centre = [0.0; D];
        for k in 0..D {
            centre[k] = (corners[0][k] + corners[1][k] + corners[2][k]) / 3.0;
        }
        let mut order: Vec<usize> = (0..seeds.len()).collect();
        order.sort_by(|&a, &b| {
            d2(&seeds[a], &centre)
                .total_cmp(&d2(&seeds[b], &centre))
                .then(a.cmp(&b))
        });
        for i in 0..seeds.len() {
            let mut poly: Vec<(Point<D>, Line)> = vec![
                (corners[0], Line::Edge(0)),
                (corners[1], Line::Edge(1)),
                (corners[2], Line::Edge(2)),
            ];
            // poly[k].1 is the line of the edge from vertex k to k+1.
            for &j in &order {
                if j == i {
                    continue;
                }
                let h = |x: &Point<D>| d2(x, &seeds[i]) - d2(x, &seeds[j]);
                let vals: Vec<f64> = poly.iter().map(|(x, _)| h(x)).collect();
                if vals.iter().all(|&v| v <= 0.0) {
                    continue;
                }
                let mut next = Vec::with_capacity(poly.len() + 1);
                let n = poly.len();
                for a in 0..n {
                    let b = (a + 1) % n;
                    let (ia, ib) = (vals[a] <= 0.0, vals[b] <= 0.0);
                    if ia {
                        next.push(poly[a]);
                    }
                    if ia != ib {
                        let s = vals[a] / (vals[a] - vals[b]);
                        let mut x = [0.0; D];
                        for k in 0..D {
                            x[k] = poly[a].0[k] + s * (poly[b].0[k] - poly[a].0[k]);
                        }
                        if ia {
                            next.push((x, Line::Seed(j)));
                        } else {
                            next.push((x, poly[a].1));
                        }
                    }
                }
                poly = next;
                if poly.is_empty() {
                    break;
                }
            }
            if poly.len() >= 3 {
                let n = poly.len();
                out.push(OraclePiece {
                    triangle: t,
                    seed: i,
                    points: poly.iter().map(|p| p.0).collect(),
                    lines: (0..n)
                        .map(|k| (poly[(k + n - 1) % n].1, poly[k].1))
                        .collect(),
                });
            }
        }
    }
    out
}

/// Area of a triangle in R^D (Lagrange identity).
pub fn tri_area<const D: usize>(a: &Point<D>, b: &Point<D>, c: &Point<D>) -> f64 {
    let mut s = 0.0;
    for k in 0..D {
        for l in k + 1..D {
            let m = (b[k] - a[k]) * (c[l] - a[l]) - (b[l] - a[l]) * (c[k] - a[k]);
            s += m * m;
        }
    }
    0.5 * s.sqrt()
}

/// Per-seed (area, first moment) of oracle pieces, by fan triangulation.
pub fn oracle_moments<const D: usize>(
    pieces: &[OraclePiece<D>],
    seeds: usize,
) -> Vec<(f64, Point<D>)> {
    let mut out = vec![(0.0, [0.0; D]); seeds];
    for p in pieces {
        for k in 1..p.points.len() - 1 {
            let (a, b, c) = (&p.points[0], &p.points[k], &p.points[k + 1]);
            let area = tri_area(a, b, c);
            out[p.seed].0 += area;
            for d in 0..D {
                out[p.seed].1[d] += area * (a[d] + b[d] + c[d]) / 3.0;
            }
        }
    }
    out
}
