//! `Adjacency` against a brute-force oracle (every query answered by scanning all triangles),
//! on closed meshes, meshes with boundary, several components and an unreferenced vertex; and
//! its rejections.

mod common;

use std::collections::BTreeSet;

use common::{
    Soup, joined_by_tube, tetrahedron, tetrahedron_positions, tetrahedron_triangles,
    two_tetrahedra_sharing_a_vertex, without_triangles,
};
use glam::DVec3;
use meniscus_mesh::generators::{
    BumpyBlobParams, CapsuleParams, CubeParams, TorusParams, bumpy_blob, capsule, cube, icosphere,
    torus,
};
use meniscus_mesh::{Adjacency, MeshError, TriMesh};

/// The vertex after and before `v` in triangle `tri` (counter-clockwise).
fn next_and_previous(tri: [u32; 3], v: u32) -> (u32, u32) {
    let k = tri
        .iter()
        .position(|&w| w == v)
        .expect("vertex of the triangle");
    (tri[(k + 1) % 3], tri[(k + 2) % 3])
}

/// The triangles holding the directed edge a → b.
fn holding(triangles: &[[u32; 3]], a: u32, b: u32) -> Vec<u32> {
    (0..triangles.len() as u32)
        .filter(|&t| {
            (0..3).any(|k| triangles[t as usize][k] == a && triangles[t as usize][(k + 1) % 3] == b)
        })
        .collect()
}

fn at_most_one(found: Vec<u32>, what: &str) -> Option<u32> {
    assert!(found.len() <= 1, "{what}: oracle found {found:?}");
    found.first().copied()
}

/// Checks every query of `Adjacency::try_new(mesh)` against a scan of all triangles.
fn check(name: &str, mesh: &TriMesh) {
    let adjacency = Adjacency::try_new(mesh).unwrap_or_else(|e| panic!("{name}: {e}"));
    let triangles = mesh.triangles();
    assert_eq!(adjacency.vertex_count(), mesh.vertex_count(), "{name}");
    assert_eq!(adjacency.triangle_count(), mesh.triangle_count(), "{name}");

    // Edges: the sorted set of undirected pairs.
    let oracle_edges: Vec<[u32; 2]> = triangles
        .iter()
        .flat_map(|&[a, b, c]| [[a, b], [b, c], [c, a]])
        .map(|[a, b]| [a.min(b), a.max(b)])
        .collect::<BTreeSet<_>>()
        .into_iter()
        .collect();
    assert_eq!(adjacency.edges(), oracle_edges.as_slice(), "{name}: edges");
    let edge_index = |a: u32, b: u32| {
        oracle_edges
            .binary_search(&[a.min(b), a.max(b)])
            .expect("edge") as u32
    };

    let mut boundary_edges = 0;
    for (e, &[a, b]) in oracle_edges.iter().enumerate() {
        let forward = at_most_one(holding(triangles, a, b), name);
        let backward = at_most_one(holding(triangles, b, a), name);
        assert_eq!(
            adjacency.edge_triangles(e),
            [forward, backward],
            "{name}: edge {e}"
        );
        let boundary = forward.is_none() || backward.is_none();
        assert_eq!(adjacency.is_boundary_edge(e), boundary, "{name}: edge {e}");
        boundary_edges += usize::from(boundary);
        assert_eq!(adjacency.edge_between(a, b), Some(e as u32), "{name}");
        assert_eq!(adjacency.edge_between(b, a), Some(e as u32), "{name}");
    }
    assert_eq!(adjacency.boundary_edge_count(), boundary_edges, "{name}");
    assert_eq!(adjacency.is_closed(), boundary_edges == 0, "{name}");

    for (t, &tri) in triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            assert_eq!(
                adjacency.triangle_edges()[t][k],
                edge_index(a, b),
                "{name}: triangle {t} edge {k}"
            );
            let across = at_most_one(holding(triangles, b, a), name);
            assert_eq!(
                adjacency.opposite_triangle(t, k),
                across,
                "{name}: across {t}.{k}"
            );
            assert_eq!(
                adjacency.triangle_neighbors()[t][k],
                across.unwrap_or(Adjacency::NONE),
                "{name}"
            );
        }
    }

    for v in 0..mesh.vertex_count() {
        let vu = v as u32;
        let fan = adjacency.vertex_triangles(v);
        let ring = adjacency.vertex_neighbors(v);
        let ring_edges = adjacency.vertex_edges(v);
        let incident: BTreeSet<u32> = (0..triangles.len() as u32)
            .filter(|&t| triangles[t as usize].contains(&vu))
            .collect();
        assert_eq!(
            fan.iter().copied().collect::<BTreeSet<_>>(),
            incident,
            "{name}: fan of {v}"
        );
        assert_eq!(fan.len(), incident.len(), "{name}: fan of {v} repeats");
        let neighbours: BTreeSet<u32> = incident
            .iter()
            .flat_map(|&t| triangles[t as usize])
            .filter(|&w| w != vu)
            .collect();
        assert_eq!(
            ring.iter().copied().collect::<BTreeSet<_>>(),
            neighbours,
            "{name}: ring of {v}"
        );
        assert_eq!(ring.len(), neighbours.len(), "{name}: ring of {v} repeats");
        assert_eq!(adjacency.valence(v), neighbours.len(), "{name}");
        let on_boundary = ring
            .iter()
            .any(|&w| holding(triangles, vu, w).is_empty() || holding(triangles, w, vu).is_empty());
        assert_eq!(
            adjacency.is_boundary_vertex(v),
            on_boundary,
            "{name}: boundary vertex {v}"
        );
        if fan.is_empty() {
            assert!(ring.is_empty(), "{name}: unreferenced {v}");
            continue;
        }
        // Fan order: ring[i] follows v in fan[i] and precedes it in fan[i - 1].
        for (i, &t) in fan.iter().enumerate() {
            let (next, previous) = next_and_previous(triangles[t as usize], vu);
            assert_eq!(ring[i], next, "{name}: ring of {v} at {i}");
            let following = ring[(i + 1) % ring.len()];
            assert_eq!(
                previous, following,
                "{name}: fan of {v} at {i} is not contiguous"
            );
        }
        assert_eq!(
            ring.len(),
            fan.len() + usize::from(on_boundary),
            "{name}: ring length of {v}"
        );
        if on_boundary {
            // The open fan starts at the boundary edge leaving v and ends at the one arriving.
            assert!(
                holding(triangles, ring[0], vu).is_empty(),
                "{name}: fan start of {v}"
            );
            assert!(
                holding(triangles, vu, *ring.last().unwrap()).is_empty(),
                "{name}: fan end of {v}"
            );
        }
        for (i, &w) in ring.iter().enumerate() {
            assert_eq!(
                ring_edges[i],
                edge_index(vu, w),
                "{name}: ring edge of {v} at {i}"
            );
        }
    }
    // A pair that is not an edge, and an out-of-range vertex.
    assert_eq!(adjacency.edge_between(u32::MAX - 1, 0), None, "{name}");
    let n = mesh.vertex_count() as u32;
    if let Some(w) = (1..n).find(|&w| oracle_edges.binary_search(&[0, w]).is_err()) {
        assert_eq!(adjacency.edge_between(0, w), None, "{name}");
    }
    // The raw CSR arrays agree with the accessors.
    assert_eq!(
        adjacency.fan_offsets().len(),
        mesh.vertex_count() + 1,
        "{name}"
    );
    assert_eq!(
        adjacency.fan_triangles().len(),
        3 * mesh.triangle_count(),
        "{name}"
    );
    assert_eq!(
        adjacency.ring_vertices().len(),
        adjacency.ring_edges().len(),
        "{name}"
    );
    assert_eq!(
        *adjacency.ring_offsets().last().unwrap() as usize,
        adjacency.ring_vertices().len(),
        "{name}"
    );
}

#[test]
fn matches_the_brute_force_oracle() {
    let sphere = icosphere(DVec3::ZERO, 1.0, 3);
    let torus = torus(&TorusParams {
        target_edge: 0.3,
        ..Default::default()
    })
    .unwrap();
    let two = TriMesh::concatenate([&sphere, &torus]).unwrap();
    let mut with_loose_vertex = tetrahedron().into_parts();
    with_loose_vertex.0.insert(2, DVec3::ONE);
    for tri in &mut with_loose_vertex.1 {
        for v in tri {
            *v += u32::from(*v >= 2);
        }
    }
    let cases: Vec<(&str, TriMesh)> = vec![
        ("tetrahedron", tetrahedron()),
        ("geodesic sphere", sphere.clone()),
        ("torus", torus.clone()),
        (
            "capsule",
            capsule(&CapsuleParams {
                target_edge: 0.2,
                ..Default::default()
            })
            .unwrap(),
        ),
        (
            "cube",
            cube(&CubeParams {
                subdivisions: 3,
                ..Default::default()
            })
            .unwrap(),
        ),
        (
            "noisy bumpy blob",
            bumpy_blob(&BumpyBlobParams {
                target_edge: 0.3,
                radial_noise: 0.3,
                tangential_noise: 0.3,
                ..Default::default()
            })
            .unwrap(),
        ),
        ("sphere and torus", two),
        ("sphere with a handle", joined_by_tube(&sphere, 0, 150)),
        ("open tetrahedron", without_triangles(&tetrahedron(), &[3])),
        (
            "one triangle",
            TriMesh::new_unchecked(vec![DVec3::ZERO, DVec3::X, DVec3::Y], vec![[0, 1, 2]]),
        ),
        (
            "sphere with three holes",
            without_triangles(&sphere, &[0, 1, 77]),
        ),
        ("torus with a hole", without_triangles(&torus, &[5])),
        (
            "unreferenced vertex",
            TriMesh::new_unchecked(with_loose_vertex.0, with_loose_vertex.1),
        ),
        ("empty", TriMesh::new_unchecked(vec![DVec3::ZERO], vec![])),
    ];
    for (name, mesh) in &cases {
        check(name, mesh);
    }
}

#[test]
fn is_deterministic_and_independent_of_positions() {
    let blob = bumpy_blob(&BumpyBlobParams {
        target_edge: 0.2,
        ..Default::default()
    })
    .unwrap();
    let first = Adjacency::try_new(&blob).unwrap();
    let (mut positions, triangles) = blob.into_parts();
    positions.iter_mut().for_each(|p| *p = DVec3::ZERO);
    let second = Adjacency::try_new(&TriMesh::new_unchecked(positions, triangles)).unwrap();
    assert_eq!(first, second);
}

/// `Adjacency::try_new` on a soup fails with `expected`.
fn check_rejection(
    name: &str,
    positions: Vec<DVec3>,
    triangles: Vec<[u32; 3]>,
    expected: MeshError,
) {
    let soup = TriMesh::new_unchecked(positions, triangles);
    assert_eq!(Adjacency::try_new(&soup), Err(expected), "{name}");
}

#[test]
fn rejects_ambiguous_connectivity() {
    let tetra = |edit: fn(&mut Vec<DVec3>, &mut Vec<[u32; 3]>)| {
        let (mut p, mut t) = (tetrahedron_positions(), tetrahedron_triangles());
        edit(&mut p, &mut t);
        (p, t)
    };
    let cases: Vec<(&str, Soup, MeshError)> = vec![
        (
            "index out of range",
            tetra(|_, t| t[2] = [0, 3, 9]),
            MeshError::IndexOutOfRange {
                triangle: 2,
                vertex: 9,
                vertex_count: 4,
            },
        ),
        (
            "repeated index",
            tetra(|_, t| t[3] = [1, 2, 2]),
            MeshError::DegenerateTriangle { triangle: 3 },
        ),
        (
            "non-manifold edge",
            tetra(|p, t| {
                p.push(DVec3::new(0.5, -1.0, -1.0));
                t.push([0, 1, 4]);
            }),
            MeshError::NonManifoldEdge {
                a: 0,
                b: 1,
                triangles: [0, 1, 4],
            },
        ),
        (
            "inconsistent orientation",
            tetra(|_, t| t[3] = [1, 3, 2]),
            MeshError::InconsistentOrientation {
                a: 2,
                b: 1,
                first: 0,
                second: 3,
            },
        ),
        (
            "repeated triangle, same orientation",
            tetra(|_, t| t.push([2, 1, 0])),
            MeshError::NonManifoldEdge {
                a: 0,
                b: 1,
                triangles: [0, 1, 4],
            },
        ),
        (
            "two tetrahedra sharing a vertex",
            two_tetrahedra_sharing_a_vertex(),
            MeshError::NonManifoldVertex { vertex: 0 },
        ),
        (
            "two triangles sharing a vertex",
            (
                vec![DVec3::ZERO, DVec3::X, DVec3::Y, -DVec3::X, -DVec3::Y],
                vec![[0, 1, 2], [0, 3, 4]],
            ),
            MeshError::NonManifoldVertex { vertex: 0 },
        ),
    ];
    for (name, (positions, triangles), expected) in cases {
        check_rejection(name, positions, triangles, expected);
    }
}

#[test]
fn accepts_what_only_geometry_forbids() {
    // Collinear corners and a pillow of two opposite triangles are combinatorially fine.
    let flat = TriMesh::new_unchecked(
        vec![DVec3::ZERO, DVec3::X, 2.0 * DVec3::X],
        vec![[0, 1, 2], [0, 2, 1]],
    );
    let adjacency = Adjacency::try_new(&flat).unwrap();
    assert!(adjacency.is_closed());
    assert_eq!(adjacency.edge_count(), 3);
    assert_eq!(adjacency.vertex_neighbors(0), &[1, 2]);
    assert_eq!(adjacency.vertex_triangles(0), &[0, 1]);
}

#[test]
fn rebuild_reuses_and_matches_try_new() {
    let sphere = icosphere(DVec3::ZERO, 1.0, 5);
    let ring = torus(&TorusParams {
        target_edge: 0.2,
        ..Default::default()
    })
    .unwrap();
    let mut adjacency = Adjacency::default();
    assert_eq!(
        (
            adjacency.vertex_count(),
            adjacency.triangle_count(),
            adjacency.edge_count()
        ),
        (0, 0, 0)
    );
    for mesh in [&sphere, &ring, &sphere] {
        adjacency.rebuild(mesh).unwrap();
        assert_eq!(adjacency, Adjacency::try_new(mesh).unwrap());
    }
    // A failed rebuild leaves the empty adjacency, not a half-built one.
    let (positions, triangles) = two_tetrahedra_sharing_a_vertex();
    let pinched = TriMesh::new_unchecked(positions, triangles);
    assert_eq!(
        adjacency.rebuild(&pinched),
        Err(MeshError::NonManifoldVertex { vertex: 0 })
    );
    assert_eq!(adjacency, Adjacency::default());
}
