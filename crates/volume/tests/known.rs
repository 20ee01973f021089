//! Local volumes against values derived independently:
//!
//! - **scaled sphere**: seeds on a sphere about `c` make every Voronoi cell a cone with apex
//!   `c` (all bisector planes pass through it), so scaling `S_adv` by `s` about `c` scales the
//!   region in each cell: `V_i = (s³ − 1) vol(In(S_adv) ∩ Ω_i)`, and the latter is the cone
//!   volume about `c` of the cell's pieces on `S_adv` (the walls contribute nothing about
//!   `c`). To first order in `ε = (1 − s) R`, `V_i ≈ −ε · area_i`;
//! - **scaled cube**: seeds on the axes make the cells the six pyramids over the faces, so
//!   `V_i = (s³ − 1) side³ / 6` exactly, with every cell boundary running along cube edges
//!   (exact ties, resolved symbolically by the kernel);
//! - **convex oracle**: for convex surfaces, `vol(In(S) ∩ Ω_i)` is the volume of a convex
//!   polytope, computed by brute-force half-space clipping (every triangle plane of `S` and
//!   every bisector of seed `i`);
//! - **origin independence**: in a cell whose walls all closed exactly, `V_i` does not depend
//!   on the origin of the cone volumes.

mod common;

use common::*;
use glam::DVec3;
use meniscus_mesh::TriMesh;
use meniscus_mesh::generators::{CubeParams, cube};
use meniscus_rvd::{RestrictedVoronoi, RvdConfig, Surface};
use meniscus_volume::{ClosingCounts, local_volumes, local_volumes_about};

/// Per cell: (cone volume about `c` of its pieces on `mesh`, their area).
fn cell_cones(mesh: &TriMesh, seeds: &[DVec3], c: DVec3) -> Vec<(f64, f64)> {
    let surface = Surface::from_mesh(mesh).unwrap();
    let points: Vec<[f64; 3]> = seeds.iter().map(|p| p.to_array()).collect();
    let rvd = RestrictedVoronoi::new(&surface, &points, &RvdConfig::default()).unwrap();
    let diagram = rvd.diagram();
    (0..seeds.len())
        .map(|i| {
            let mut cone = 0.0;
            let mut area = 0.0;
            for piece in diagram.pieces_of_seed(i) {
                let p: Vec<DVec3> = (0..piece.len())
                    .map(|k| DVec3::from_array(piece.point(k)) - c)
                    .collect();
                for k in 1..p.len() - 1 {
                    cone += p[0].dot(p[k].cross(p[k + 1])) / 6.0;
                }
                area += piece.area();
            }
            (cone, area)
        })
        .collect()
}

struct ScaledSphere {
    name: &'static str,
    radius: f64,
    frequency: u32,
    /// `ε / R`.
    relative_shrink: f64,
    /// Seeds: `None` for the vertices of `S_adv`, else this many random points on the
    /// concentric sphere of this radius.
    random_seeds: Option<(usize, f64)>,
}

fn check_scaled_sphere(case: &ScaledSphere) {
    let s_adv = sphere(case.radius, case.frequency);
    let s = 1.0 - case.relative_shrink;
    let s_new = scaled(&s_adv, CENTRE, s);
    let seeds = match case.random_seeds {
        None => s_adv.positions().to_vec(),
        Some((count, r)) => on_sphere(CENTRE, r, count, 11),
    };
    let cones = cell_cones(&s_adv, &seeds, CENTRE);
    let epsilon = case.relative_shrink * case.radius;
    // First-order bound: |V_i / (−ε area_i) − 1| ≤ ε/R + ρ²/R² (ρ the largest circumradius:
    // a flat triangle lies at least sqrt(R² − ρ²) from the centre).
    let rho = max_circumradius(&s_adv) / case.radius;
    let first_order_tolerance = case.relative_shrink + rho * rho + 1e-9;
    // The origin off the centre, so the walls contribute (and must cancel to the cone form).
    for origin in [CENTRE, CENTRE + DVec3::new(0.3, -0.5, 0.2) * case.radius] {
        let local = local_volumes_about(&s_new, &s_adv, &seeds, origin).unwrap();
        assert!(
            local.closings.is_exact(),
            "{}: {:?}",
            case.name,
            local.closings
        );
        for (i, (&v, &(cone, area))) in local.volumes.iter().zip(&cones).enumerate() {
            let exact = (s * s * s - 1.0) * cone;
            // Rounding of the cone terms that cancel (each about |cone|).
            assert!(
                (v - exact).abs() <= 1e-11 * cone.abs(),
                "{}: cell {i}: V = {v:e}, exact {exact:e}, origin {origin}",
                case.name
            );
            if area > 0.0 {
                let ratio = v / (-epsilon * area);
                assert!(
                    (ratio - 1.0).abs() <= first_order_tolerance,
                    "{}: cell {i}: V / (−ε area) = {ratio}, tolerance {first_order_tolerance:e}",
                    case.name
                );
            } else {
                assert_eq!(v, 0.0, "{}: cell {i} is empty", case.name);
            }
        }
    }
}

#[test]
fn scaled_sphere_local_volumes_are_the_scaled_cone_volumes() {
    let cases = [
        ScaledSphere {
            name: "Enright-size sphere, seeds at the vertices",
            radius: 0.15,
            frequency: 24,
            relative_shrink: 1e-3,
            random_seeds: None,
        },
        ScaledSphere {
            name: "unit sphere, 1 % shrink, seeds at the vertices",
            radius: 1.0,
            frequency: 12,
            relative_shrink: 1e-2,
            random_seeds: None,
        },
        ScaledSphere {
            name: "unit sphere, random seeds on a smaller concentric sphere",
            radius: 1.0,
            frequency: 16,
            relative_shrink: 2e-3,
            random_seeds: Some((150, 0.6)),
        },
        ScaledSphere {
            name: "unit sphere, random seeds on a larger concentric sphere",
            radius: 1.0,
            frequency: 16,
            relative_shrink: 2e-3,
            random_seeds: Some((150, 1.7)),
        },
    ];
    for case in &cases {
        check_scaled_sphere(case);
    }
}

#[test]
fn scaled_cube_cells_are_pyramids() {
    for (subdivisions, s, axis_distance) in [(1, 0.9, 0.5), (4, 0.99, 0.5), (3, 1.05, 2.0)] {
        let params = CubeParams {
            center: CENTRE,
            side: 1.0,
            subdivisions,
        };
        let s_adv = cube(&params).unwrap();
        let s_new = cube(&CubeParams { side: s, ..params }).unwrap();
        let seeds: Vec<DVec3> = [
            DVec3::X,
            -DVec3::X,
            DVec3::Y,
            -DVec3::Y,
            DVec3::Z,
            -DVec3::Z,
        ]
        .iter()
        .map(|&e| CENTRE + axis_distance * e)
        .collect();
        let local = local_volumes(&s_new, &s_adv, &seeds).unwrap();
        let exact = (s * s * s - 1.0) / 6.0;
        for (i, v) in local.volumes.iter().enumerate() {
            assert!(
                (v - exact).abs() <= 1e-13,
                "cube n = {subdivisions}, s = {s}: cell {i}: {v:e} vs {exact:e} ({:?})",
                local.closings
            );
        }
    }
}

/// A convex polytope as outward-oriented faces.
type Polytope = Vec<Vec<DVec3>>;

/// Keeps the part `n · x ≤ b` of a convex polytope.
fn clip(faces: &Polytope, n: DVec3, b: f64) -> Polytope {
    let mut out = Vec::with_capacity(faces.len() + 1);
    let mut cap: Vec<DVec3> = Vec::new();
    for face in faces {
        let s: Vec<f64> = face.iter().map(|p| n.dot(*p) - b).collect();
        if s.iter().all(|&v| v <= 0.0) {
            out.push(face.clone());
            continue;
        }
        let mut kept = Vec::new();
        for k in 0..face.len() {
            let l = (k + 1) % face.len();
            if s[k] <= 0.0 {
                kept.push(face[k]);
            }
            if (s[k] <= 0.0) != (s[l] <= 0.0) {
                let t = s[k] / (s[k] - s[l]);
                let x = face[k] + t * (face[l] - face[k]);
                kept.push(x);
                cap.push(x);
            }
        }
        if kept.len() >= 3 {
            out.push(kept);
        }
    }
    if cap.len() >= 3 {
        let g = cap.iter().copied().sum::<DVec3>() / cap.len() as f64;
        let u = n.any_orthonormal_vector();
        let v = n.normalize().cross(u);
        cap.sort_by(|a, c| {
            let (da, dc) = (*a - g, *c - g);
            da.dot(v)
                .atan2(da.dot(u))
                .total_cmp(&dc.dot(v).atan2(dc.dot(u)))
        });
        out.push(cap);
    }
    out
}

fn polytope_volume(faces: &Polytope) -> f64 {
    let Some(q) = faces.first().map(|f| f[0]) else {
        return 0.0;
    };
    faces
        .iter()
        .map(|f| {
            (1..f.len() - 1)
                .map(|k| (f[0] - q).dot((f[k] - q).cross(f[k + 1] - q)) / 6.0)
                .sum::<f64>()
        })
        .sum()
}

/// `vol(In(S) ∩ Ω_i)` for a convex closed mesh: the cell (from a box) clipped by the
/// bisectors, then by every triangle plane of `S`.
fn convex_cell_volume(mesh: &TriMesh, seeds: &[DVec3], i: usize) -> f64 {
    let (lo, hi) = mesh.bounding_box().unwrap();
    let (lo, hi) = (lo - (hi - lo), hi + (hi - lo));
    let corner = |x: usize, y: usize, z: usize| {
        DVec3::new([lo.x, hi.x][x], [lo.y, hi.y][y], [lo.z, hi.z][z])
    };
    let quad = |a: [usize; 3], b: [usize; 3], c: [usize; 3], d: [usize; 3]| {
        [a, b, c, d].map(|[x, y, z]| corner(x, y, z)).to_vec()
    };
    let mut cell: Polytope = vec![
        quad([0, 0, 0], [0, 1, 0], [1, 1, 0], [1, 0, 0]),
        quad([0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]),
        quad([0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1]),
        quad([0, 1, 0], [0, 1, 1], [1, 1, 1], [1, 1, 0]),
        quad([0, 0, 0], [0, 0, 1], [0, 1, 1], [0, 1, 0]),
        quad([1, 0, 0], [1, 1, 0], [1, 1, 1], [1, 0, 1]),
    ];
    let p = seeds[i];
    let mut others: Vec<usize> = (0..seeds.len()).filter(|&j| j != i).collect();
    others.sort_by(|&a, &b| p.distance(seeds[a]).total_cmp(&p.distance(seeds[b])));
    for j in others {
        let q = seeds[j];
        cell = clip(
            &cell,
            2.0 * (q - p),
            q.length_squared() - p.length_squared(),
        );
    }
    // A bounding sphere of the cell skips the triangle planes that cannot cut it.
    let points: Vec<DVec3> = cell.iter().flatten().copied().collect();
    let centre = points.iter().copied().sum::<DVec3>() / points.len().max(1) as f64;
    let radius = points
        .iter()
        .map(|p| p.distance(centre))
        .fold(0.0, f64::max);
    for t in 0..mesh.triangle_count() {
        let [a, b, c] = mesh.triangle_corners(t);
        let n = (b - a).cross(c - a).normalize();
        if n.dot(centre - a) < -radius {
            continue;
        }
        cell = clip(&cell, n, n.dot(a));
    }
    polytope_volume(&cell)
}

fn assert_convex(mesh: &TriMesh) {
    for t in 0..mesh.triangle_count() {
        let [a, b, c] = mesh.triangle_corners(t);
        let n = (b - a).cross(c - a).normalize();
        for p in mesh.positions() {
            assert!(n.dot(*p - a) <= 1e-12, "mesh not convex at triangle {t}");
        }
    }
}

#[test]
fn convex_surfaces_match_the_polytope_oracle() {
    let s_adv = sphere(1.0, 8);
    let s_new = scaled(&sphere(1.0, 4), CENTRE, 0.995);
    assert_convex(&s_adv);
    assert_convex(&s_new);
    // Seeds near S_new's vertices, off the sphere (the cells are no longer cones), then
    // random seeds in the box (cells of every size, arcs that do not match between the
    // surfaces, faces wholly between them).
    let box_lo = CENTRE - DVec3::splat(1.1);
    let box_hi = CENTRE + DVec3::splat(1.1);
    let seed_sets = [
        ("jitter 0.02", jittered(s_new.positions(), 0.02, 21)),
        ("jitter 0.08", jittered(s_new.positions(), 0.08, 22)),
        ("random 150", in_box(box_lo, box_hi, 150, 23)),
        ("random 400", in_box(box_lo, box_hi, 400, 24)),
    ];
    let mut exercised = ClosingCounts::default();
    for (name, seeds) in &seed_sets {
        let local = local_volumes(&s_new, &s_adv, seeds).unwrap();
        assert!(local.closings.is_exact(), "{name}: {:?}", local.closings);
        exercised.add(&local.closings);
        let scale = s_adv.signed_volume() / seeds.len() as f64;
        for (i, &v) in local.volumes.iter().enumerate() {
            let oracle =
                convex_cell_volume(&s_new, seeds, i) - convex_cell_volume(&s_adv, seeds, i);
            assert!(
                (v - oracle).abs() <= 1e-10 * scale,
                "{name}: cell {i}: V = {v:e}, oracle {oracle:e} ({:?})",
                local.closings
            );
        }
    }
    // Every exact closing rule was checked against the oracle.
    assert!(
        exercised.along_edge > 0
            && exercised.around_face > 0
            && exercised.winding_numbers > 0
            && exercised.between_faces > 0,
        "{exercised:?}"
    );
}

#[test]
fn exact_cells_do_not_depend_on_the_origin() {
    let torus = ring_torus(0.12);
    let cases: [(&str, TriMesh, TriMesh, Vec<DVec3>); 3] = [
        (
            "torus vs perturbed torus, jittered seeds",
            perturbed(&torus, 0.01, 2),
            torus.clone(),
            jittered(&every(&torus, 3), 0.01, 3),
        ),
        (
            "torus vs perturbed torus, random seeds",
            perturbed(&torus, 0.02, 5),
            torus.clone(),
            in_box(
                CENTRE - DVec3::splat(1.4),
                CENTRE + DVec3::splat(1.4),
                400,
                6,
            ),
        ),
        (
            "spheres, random seeds",
            scaled(&sphere(1.0, 5), CENTRE, 0.98),
            sphere(1.0, 9),
            in_box(
                CENTRE - DVec3::splat(1.2),
                CENTRE + DVec3::splat(1.2),
                300,
                4,
            ),
        ),
    ];
    for (name, s_new, s_adv, seeds) in &cases {
        let a = local_volumes_about(s_new, s_adv, seeds, CENTRE).unwrap();
        let b =
            local_volumes_about(s_new, s_adv, seeds, CENTRE + DVec3::new(2.0, -1.5, 1.0)).unwrap();
        assert_eq!(a.inexact_cells, b.inexact_cells, "{name}");
        assert!(
            a.closings.around_face > 0,
            "{name}: no closing around a face to test"
        );
        let scale = s_adv.signed_volume().abs() / seeds.len() as f64;
        for i in 0..seeds.len() {
            if a.inexact_cells.binary_search(&(i as u32)).is_ok() {
                continue;
            }
            assert!(
                (a.volumes[i] - b.volumes[i]).abs() <= 1e-11 * scale,
                "{name}: cell {i}: {:e} vs {:e}",
                a.volumes[i],
                b.volumes[i]
            );
        }
    }
}
