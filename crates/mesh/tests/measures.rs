//! Components, Euler characteristics and genera of closed and open surfaces (exact), and the
//! consistency of the per-component volumes and areas with the whole mesh's.

mod common;

use common::{joined_by_tube, tetrahedron, without_triangles};
use glam::DVec3;
use meniscus_mesh::generators::{
    BumpyBlobParams, CapsuleParams, CubeParams, DumbbellParams, EllipsoidParams, TorusParams,
    bumpy_blob, capsule, cube, dumbbell, ellipsoid, icosphere, torus,
};
use meniscus_mesh::measures::{component_measures, euler_characteristic};
use meniscus_mesh::{Adjacency, Components, Openness, SurfaceMeasures, TriMesh};

/// Expected topology of one component: Euler characteristic, genus, boundary loops.
#[derive(Debug, PartialEq)]
struct Topology {
    euler: i64,
    genus: i64,
    loops: usize,
}

const SPHERE: Topology = Topology {
    euler: 2,
    genus: 0,
    loops: 0,
};
const TORUS: Topology = Topology {
    euler: 0,
    genus: 1,
    loops: 0,
};

/// Checks the component structure and topology of `mesh`, and the identities tying the
/// per-component figures to the whole mesh.
fn check(name: &str, mesh: &TriMesh, openness: Openness, expected: &[Topology]) {
    mesh.validate(openness)
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    let adjacency = Adjacency::try_new(mesh).unwrap();
    let components = Components::new(&adjacency);
    let measures = component_measures(mesh, &adjacency, &components);
    let found: Vec<Topology> = measures
        .iter()
        .map(|c| Topology {
            euler: c.euler_characteristic,
            genus: c.genus,
            loops: c.boundary_loop_count,
        })
        .collect();
    assert_eq!(found, expected, "{name}");

    // Labels: neighbours share them; the lists partition triangles and vertices.
    let labels = components.triangle_labels();
    for (t, across) in adjacency.triangle_neighbors().iter().enumerate() {
        for &n in across.iter().filter(|&&n| n != Adjacency::NONE) {
            assert_eq!(
                labels[t], labels[n as usize],
                "{name}: triangles {t} and {n}"
            );
        }
    }
    let mut seen_triangles = vec![0; mesh.triangle_count()];
    let mut seen_vertices = vec![0; mesh.vertex_count()];
    for (c, m) in measures.iter().enumerate() {
        assert!(
            components.triangles(c).windows(2).all(|w| w[0] < w[1]),
            "{name}: sorted"
        );
        for &t in components.triangles(c) {
            seen_triangles[t as usize] += 1;
            assert_eq!(labels[t as usize] as usize, c, "{name}");
            for v in mesh.triangles()[t as usize] {
                assert_eq!(
                    components.vertex_labels()[v as usize] as usize,
                    c,
                    "{name}: vertex {v}"
                );
            }
        }
        for &v in components.vertices(c) {
            seen_vertices[v as usize] += 1;
        }
        assert_eq!(m.triangle_count, components.triangles(c).len(), "{name}");
        assert_eq!(m.vertex_count, components.vertices(c).len(), "{name}");
        assert_eq!(m.is_closed(), m.boundary_edge_count == 0, "{name}");
        if m.is_closed() {
            // Closed, oriented: every edge has two triangles.
            assert_eq!(2 * m.edge_count, 3 * m.triangle_count, "{name}");
            assert!(m.signed_volume > 0.0, "{name}: outward");
        }
    }
    assert!(
        seen_triangles.iter().all(|&s| s == 1),
        "{name}: triangles partitioned"
    );
    assert!(
        seen_vertices.iter().all(|&s| s == 1),
        "{name}: vertices partitioned"
    );
    // Components are numbered by their smallest triangle.
    let firsts: Vec<u32> = (0..components.count())
        .map(|c| components.triangles(c)[0])
        .collect();
    assert!(firsts.windows(2).all(|w| w[0] < w[1]), "{name}: numbering");

    let surface = SurfaceMeasures::new(mesh, &adjacency);
    assert_eq!(surface.component_count, expected.len(), "{name}");
    assert_eq!(
        surface.euler_characteristic,
        euler_characteristic(&adjacency),
        "{name}"
    );
    assert_eq!(
        surface.euler_characteristic,
        measures.iter().map(|c| c.euler_characteristic).sum::<i64>(),
        "{name}"
    );
    assert_eq!(
        surface.total_genus,
        expected.iter().map(|t| t.genus).sum::<i64>(),
        "{name}"
    );
    let scale = measures.iter().map(|c| c.signed_volume.abs()).sum::<f64>();
    assert!(
        (surface.signed_volume - mesh.signed_volume()).abs() <= 1e-12 * scale,
        "{name}: volume"
    );
    assert!(
        (surface.area - mesh.area()).abs() <= 1e-12 * mesh.area(),
        "{name}: area"
    );
    if let [only] = measures.as_slice() {
        // Same triangles in the same order: the same sum, bit for bit.
        assert_eq!(
            only.signed_volume.to_bits(),
            mesh.signed_volume().to_bits(),
            "{name}"
        );
        assert_eq!(only.area.to_bits(), mesh.area().to_bits(), "{name}");
    }
    assert_eq!(
        SurfaceMeasures::compute(mesh).unwrap(),
        surface,
        "{name}: compute"
    );
}

#[test]
fn closed_surfaces_have_the_expected_topology() {
    let sphere = icosphere(DVec3::ZERO, 1.0, 4);
    let far_sphere = icosphere(DVec3::new(3.0, 0.0, 0.0), 0.5, 3);
    let ring = torus(&TorusParams {
        target_edge: 0.1,
        ..Default::default()
    })
    .unwrap();
    let far_ring = torus(&TorusParams {
        center: DVec3::new(0.0, 5.0, 0.0),
        target_edge: 0.1,
        ..Default::default()
    })
    .unwrap();
    let two_spheres = TriMesh::concatenate([&sphere, &far_sphere]).unwrap();
    let two_tori = TriMesh::concatenate([&ring, &far_ring]).unwrap();
    let cases: Vec<(&str, TriMesh, Vec<Topology>)> = vec![
        ("tetrahedron", tetrahedron(), vec![SPHERE]),
        ("geodesic sphere", sphere.clone(), vec![SPHERE]),
        ("torus", ring.clone(), vec![TORUS]),
        ("two disjoint spheres", two_spheres, vec![SPHERE, SPHERE]),
        (
            "torus then sphere",
            TriMesh::concatenate([&ring, &far_sphere]).unwrap(),
            vec![TORUS, SPHERE],
        ),
        (
            "dumbbell",
            dumbbell(&DumbbellParams::default()).unwrap(),
            vec![SPHERE],
        ),
        (
            "capsule",
            capsule(&CapsuleParams::default()).unwrap(),
            vec![SPHERE],
        ),
        (
            "ellipsoid",
            ellipsoid(&EllipsoidParams::default()).unwrap(),
            vec![SPHERE],
        ),
        ("cube", cube(&CubeParams::default()).unwrap(), vec![SPHERE]),
        (
            "bumpy blob",
            bumpy_blob(&BumpyBlobParams::default()).unwrap(),
            vec![SPHERE],
        ),
        // Surgery: a handle on a sphere is a torus; the connected sum of two tori has genus 2.
        (
            "sphere with a handle",
            joined_by_tube(&sphere, 0, 200),
            vec![TORUS],
        ),
        (
            "double torus",
            joined_by_tube(&two_tori, 10, ring.triangle_count() + 20),
            vec![Topology {
                euler: -2,
                genus: 2,
                loops: 0,
            }],
        ),
        (
            "connected sum of two spheres",
            joined_by_tube(
                &TriMesh::concatenate([&sphere, &far_sphere]).unwrap(),
                3,
                sphere.triangle_count() + 7,
            ),
            vec![SPHERE],
        ),
    ];
    for (name, mesh, expected) in &cases {
        check(name, mesh, Openness::Closed, expected);
    }
}

#[test]
fn open_surfaces_count_their_boundary_loops() {
    let sphere = icosphere(DVec3::ZERO, 1.0, 4);
    let ring = torus(&TorusParams {
        target_edge: 0.1,
        ..Default::default()
    })
    .unwrap();
    // Triangles 0 and 1 share an edge: removing both opens one hole; 300 is far away.
    let cases: Vec<(&str, TriMesh, Vec<Topology>)> = vec![
        (
            "open tetrahedron",
            without_triangles(&tetrahedron(), &[3]),
            vec![Topology {
                euler: 1,
                genus: 0,
                loops: 1,
            }],
        ),
        (
            "disc",
            without_triangles(&sphere, &[0]),
            vec![Topology {
                euler: 1,
                genus: 0,
                loops: 1,
            }],
        ),
        (
            "disc with a bigger hole",
            without_triangles(&sphere, &[0, 1]),
            vec![Topology {
                euler: 1,
                genus: 0,
                loops: 1,
            }],
        ),
        (
            "annulus",
            without_triangles(&sphere, &[0, 300]),
            vec![Topology {
                euler: 0,
                genus: 0,
                loops: 2,
            }],
        ),
        (
            "punctured torus",
            without_triangles(&ring, &[7]),
            vec![Topology {
                euler: -1,
                genus: 1,
                loops: 1,
            }],
        ),
        (
            "one triangle",
            TriMesh::new_unchecked(vec![DVec3::ZERO, DVec3::X, DVec3::Y], vec![[0, 1, 2]]),
            vec![Topology {
                euler: 1,
                genus: 0,
                loops: 1,
            }],
        ),
    ];
    for (name, mesh, expected) in &cases {
        check(name, mesh, Openness::AllowBoundary, expected);
    }
}

#[test]
fn unreferenced_vertices_belong_to_no_component() {
    let (mut positions, triangles) = tetrahedron().into_parts();
    positions.push(DVec3::ONE);
    let mesh = TriMesh::new_unchecked(positions, triangles);
    let adjacency = Adjacency::try_new(&mesh).unwrap();
    let components = Components::new(&adjacency);
    assert_eq!(components.count(), 1);
    assert_eq!(components.vertex_labels()[4], Components::UNREFERENCED);
    assert_eq!(components.vertices(0), &[0, 1, 2, 3]);
    // The loose vertex counts in the whole mesh's V − E + F, not in the component's.
    assert_eq!(euler_characteristic(&adjacency), 3);
    assert_eq!(
        component_measures(&mesh, &adjacency, &components)[0].euler_characteristic,
        2
    );
}

#[test]
fn volumes_of_shapes_with_flat_faces_are_exact() {
    // The unit right tetrahedron encloses 1/6; the cube side³; both up to rounding.
    let tetra = SurfaceMeasures::compute(&tetrahedron()).unwrap();
    assert!((tetra.signed_volume - 1.0 / 6.0).abs() < 1e-15);
    assert!((tetra.area - (1.5 + 3f64.sqrt() / 2.0)).abs() < 1e-15);
    let side = 0.7;
    let box_measures = SurfaceMeasures::compute(
        &cube(&CubeParams {
            center: DVec3::new(0.1, -0.2, 0.3),
            side,
            subdivisions: 5,
        })
        .unwrap(),
    )
    .unwrap();
    assert!((box_measures.signed_volume - side.powi(3)).abs() < 1e-14);
    assert!((box_measures.area - 6.0 * side * side).abs() < 1e-13);
}
