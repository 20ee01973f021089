//! Degenerate inputs: cospherical seeds (cube corners on a cube and on a sphere, where four
//! cells meet at a point), seeds exactly at mesh vertices (on the flat, cocircular grid of a
//! cube too) and duplicate seeds. No panic; the fix and the dual give a manifold mesh.

mod common;

use common::*;
use glam::DVec3;
use meniscus_mesh::generators::{CubeParams, cube, icosphere};
use meniscus_mesh::{SurfaceMeasures, TriMesh};
use meniscus_rvd::{RvdConfig, Surface};
use meniscus_topology::{
    ConformationConfig, DualSurface, conform, dual_surface, self_intersections,
};

/// What a case must give.
struct Expect {
    /// Seeds inserted by the fix, when known exactly.
    inserted: Option<usize>,
    /// Vertices of the dual, when known exactly.
    vertices: Option<usize>,
}

/// Conforms `seeds` on `mesh`, builds the dual and checks it is a closed, oriented,
/// genus-0, self-intersection-free manifold whose vertices are seeds; returns it.
fn check(name: &str, mesh: &TriMesh, seeds: &[DVec3], expect: Expect) -> DualSurface {
    let surface = Surface::from_mesh(mesh).expect("surface");
    let fixed = conform(
        &surface,
        &to_points(seeds),
        &RvdConfig::default(),
        &ConformationConfig::default(),
    )
    .expect("conform");
    assert!(
        fixed.report.conforming,
        "{name}: {:?}",
        fixed.report.remaining
    );
    if let Some(n) = expect.inserted {
        assert_eq!(fixed.report.inserted.total(), n, "{name}: inserted");
    }
    let dual = dual_surface(&fixed.combinatorics, &fixed.seeds, &|p| p)
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    let m = dual.mesh();
    if let Some(n) = expect.vertices {
        assert_eq!(m.vertex_count(), n, "{name}: vertices");
    }
    let measures = SurfaceMeasures::compute(m).expect("manifold");
    assert_eq!(measures.component_count, 1, "{name}");
    assert_eq!(measures.total_genus, 0, "{name}");
    assert!(measures.signed_volume > 0.0, "{name}: outward");
    assert!(
        self_intersections(m).is_clean(),
        "{name}: self-intersections"
    );
    for (v, &s) in dual.seed_of_vertex().iter().enumerate() {
        assert_eq!(
            m.positions()[v].to_array(),
            fixed.seeds[s as usize],
            "{name}: vertex {v} is seed {s}"
        );
    }
    dual
}

fn corners(half: f64) -> Vec<DVec3> {
    let mut out = Vec::new();
    for x in [-half, half] {
        for y in [-half, half] {
            for z in [-half, half] {
                out.push(DVec3::new(x, y, z));
            }
        }
    }
    out
}

#[test]
fn cospherical_seeds() {
    // Cube corners on the cube: four cells meet at every face centre; the kernel splits each
    // such point into two triple points, so each face becomes two triangles, and the dual is
    // the cube itself (volume 1).
    let c = cube(&CubeParams {
        subdivisions: 6,
        ..CubeParams::default()
    })
    .expect("cube");
    let dual = check(
        "cube corners on a cube",
        &c,
        &corners(0.5),
        Expect {
            inserted: Some(0),
            vertices: Some(8),
        },
    );
    assert_eq!(dual.mesh().triangle_count(), 12);
    assert!((dual.mesh().signed_volume() - 1.0).abs() < 1e-12);
    for t in 0..12 {
        let [a, b, cc] = dual.mesh().triangle_corners(t);
        let n = (b - a).cross(cc - a).normalize();
        let axis = n.abs().max_element();
        assert!(
            (axis - 1.0).abs() < 1e-12,
            "triangle {t} lies in a face: normal {n}"
        );
    }
    // Cube corners and octahedron vertices on a sphere.
    let s = icosphere(DVec3::ZERO, 1.0, 16);
    let on_sphere: Vec<DVec3> = corners(1.0).into_iter().map(DVec3::normalize).collect();
    let dual = check(
        "cube corners on a sphere",
        &s,
        &on_sphere,
        Expect {
            inserted: Some(0),
            vertices: Some(8),
        },
    );
    assert_eq!(dual.mesh().triangle_count(), 12);
    let octahedron = [
        DVec3::X,
        -DVec3::X,
        DVec3::Y,
        -DVec3::Y,
        DVec3::Z,
        -DVec3::Z,
    ];
    let dual = check(
        "octahedron on a sphere",
        &s,
        &octahedron,
        Expect {
            inserted: Some(0),
            vertices: Some(6),
        },
    );
    assert_eq!(dual.mesh().triangle_count(), 8);
}

#[test]
fn seeds_at_mesh_vertices() {
    let s = icosphere(DVec3::ZERO, 1.0, 16);
    let every_fifth: Vec<DVec3> = s.positions().iter().step_by(5).copied().collect();
    check(
        "every fifth icosphere vertex",
        &s,
        &every_fifth,
        Expect {
            inserted: None,
            vertices: None,
        },
    );
    // Every vertex of a subdivided cube: a flat grid of cocircular seeds on each face.
    let c = cube(&CubeParams {
        subdivisions: 4,
        ..CubeParams::default()
    })
    .expect("cube");
    check(
        "every cube vertex",
        &c,
        c.positions(),
        Expect {
            inserted: Some(0),
            vertices: Some(c.vertex_count()),
        },
    );
}

#[test]
fn duplicate_seeds() {
    let s = icosphere(DVec3::ZERO, 1.0, 16);
    let base = lloyd(&s, random_points_on(&s, 300, 5), 3);
    let mut seeds = base.clone();
    seeds.extend(base.iter().step_by(3).copied());
    let dual = check(
        "a third of the seeds twice",
        &s,
        &seeds,
        Expect {
            inserted: None,
            vertices: None,
        },
    );
    // Duplicates (the later copies) have empty cells and no vertex.
    for k in base.len()..seeds.len() {
        assert_eq!(dual.vertex_of_seed()[k], None, "copy {k}");
    }
    assert!(dual.mesh().vertex_count() >= base.len());
}
