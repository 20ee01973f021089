//! Every `MeshError` variant is triggered by a minimal mesh, and the error names the offending
//! element; `try_new_with` and `validate` agree.

mod common;

use common::{Soup, tetrahedron_positions, tetrahedron_triangles, two_tetrahedra_sharing_a_vertex};
use glam::DVec3;
use meniscus_mesh::{MeshError, Openness, TriMesh};

/// Builds the mesh through `try_new_with` and checks the outcome, then checks that `validate`
/// on the same soup reports the same.
fn check(
    name: &str,
    positions: Vec<DVec3>,
    triangles: Vec<[u32; 3]>,
    openness: Openness,
    expected: Result<(), MeshError>,
) {
    let built = TriMesh::try_new_with(positions.clone(), triangles.clone(), openness);
    assert_eq!(built.clone().map(|_| ()), expected, "{name}: try_new_with");
    if let Ok(mesh) = &built {
        assert_eq!(
            mesh.positions(),
            positions.as_slice(),
            "{name}: positions kept"
        );
        assert_eq!(
            mesh.triangles(),
            triangles.as_slice(),
            "{name}: triangles kept"
        );
    }
    let soup = TriMesh::new_unchecked(positions, triangles);
    assert_eq!(soup.validate(openness), expected, "{name}: validate");
    if let Err(error) = &expected {
        assert!(!error.to_string().is_empty(), "{name}: message");
    }
}

fn tetra_with(edit: impl FnOnce(&mut Vec<DVec3>, &mut Vec<[u32; 3]>)) -> Soup {
    let mut positions = tetrahedron_positions();
    let mut triangles = tetrahedron_triangles();
    edit(&mut positions, &mut triangles);
    (positions, triangles)
}

#[test]
fn valid_meshes_are_accepted() {
    let (p, t) = tetra_with(|_, _| {});
    check("tetrahedron", p, t, Openness::Closed, Ok(()));
    // Scale-free degeneracy: a tiny well-shaped tetrahedron is not degenerate.
    let (p, t) = tetra_with(|p, _| {
        p.iter_mut()
            .for_each(|x| *x = *x * 1e-9 + DVec3::splat(1e3))
    });
    check("tiny tetrahedron far away", p, t, Openness::Closed, Ok(()));
}

#[test]
fn each_error_names_the_offending_element() {
    let closed = Openness::Closed;
    let cases: Vec<(&str, Soup, Openness, MeshError)> = vec![
        (
            "no vertices, no triangles",
            (vec![], vec![]),
            closed,
            MeshError::Empty,
        ),
        (
            "vertices but no triangle",
            (tetrahedron_positions(), vec![]),
            closed,
            MeshError::Empty,
        ),
        (
            "index out of range",
            tetra_with(|_, t| t[2] = [0, 3, 9]),
            closed,
            MeshError::IndexOutOfRange {
                triangle: 2,
                vertex: 9,
                vertex_count: 4,
            },
        ),
        (
            "NaN coordinate",
            tetra_with(|p, _| p[2].y = f64::NAN),
            closed,
            MeshError::NonFiniteCoordinate { vertex: 2 },
        ),
        (
            "infinite coordinate",
            tetra_with(|p, _| p[3].z = f64::NEG_INFINITY),
            closed,
            MeshError::NonFiniteCoordinate { vertex: 3 },
        ),
        (
            "repeated index",
            tetra_with(|_, t| t[3] = [1, 2, 2]),
            closed,
            MeshError::DegenerateTriangle { triangle: 3 },
        ),
        (
            // Vertex 3 on the line through vertices 0 and 1: triangle [0, 1, 3] is flat.
            "collinear corners",
            tetra_with(|p, _| p[3] = DVec3::new(2.0, 0.0, 0.0)),
            closed,
            MeshError::DegenerateTriangle { triangle: 1 },
        ),
        (
            // Off the line by 1e-15 relative to the longest edge: below the tolerance.
            "nearly collinear corners",
            tetra_with(|p, _| p[3] = DVec3::new(2.0, 1e-15, 0.0)),
            closed,
            MeshError::DegenerateTriangle { triangle: 1 },
        ),
        (
            "repeated triangle",
            tetra_with(|_, t| t.push([0, 2, 1])),
            closed,
            MeshError::RepeatedTriangle {
                first: 0,
                triangle: 4,
            },
        ),
        (
            "repeated triangle, rotated",
            tetra_with(|_, t| t.push([2, 1, 0])),
            closed,
            MeshError::RepeatedTriangle {
                first: 0,
                triangle: 4,
            },
        ),
        (
            "repeated triangle, reversed",
            tetra_with(|_, t| t.push([1, 2, 0])),
            closed,
            MeshError::RepeatedTriangle {
                first: 0,
                triangle: 4,
            },
        ),
        (
            // A fin on edge (0, 1): triangles 0, 1 and 4 share it.
            "non-manifold edge",
            tetra_with(|p, t| {
                p.push(DVec3::new(0.5, -1.0, -1.0));
                t.push([0, 1, 4]);
            }),
            closed,
            MeshError::NonManifoldEdge {
                a: 0,
                b: 1,
                triangles: [0, 1, 4],
            },
        ),
        (
            // Triangle 3 flipped: it and triangle 0 both run 2 → 1.
            "inconsistent orientation",
            tetra_with(|_, t| t[3] = [1, 3, 2]),
            closed,
            MeshError::InconsistentOrientation {
                a: 2,
                b: 1,
                first: 0,
                second: 3,
            },
        ),
        (
            // Without face [1, 2, 3], edge 2 → 1 of triangle 0 has no neighbour.
            "open boundary",
            tetra_with(|_, t| {
                t.pop();
            }),
            closed,
            MeshError::OpenBoundary {
                a: 2,
                b: 1,
                triangle: 0,
            },
        ),
        (
            "unreferenced vertex",
            tetra_with(|p, _| p.push(DVec3::ONE)),
            closed,
            MeshError::UnreferencedVertex { vertex: 4 },
        ),
        (
            "non-manifold vertex (two tetrahedra sharing one vertex)",
            two_tetrahedra_sharing_a_vertex(),
            closed,
            MeshError::NonManifoldVertex { vertex: 0 },
        ),
        (
            // Two triangles touching at vertex 0 only: two open fans.
            "non-manifold vertex with boundary",
            (
                vec![DVec3::ZERO, DVec3::X, DVec3::Y, -DVec3::X, -DVec3::Y],
                vec![[0, 1, 2], [0, 3, 4]],
            ),
            Openness::AllowBoundary,
            MeshError::NonManifoldVertex { vertex: 0 },
        ),
    ];
    for (name, (positions, triangles), openness, expected) in cases {
        check(name, positions, triangles, openness, Err(expected));
    }
}

#[test]
fn boundary_is_accepted_when_allowed() {
    let (p, t) = tetra_with(|_, t| {
        t.pop();
    });
    check("open tetrahedron", p, t, Openness::AllowBoundary, Ok(()));
    check(
        "one triangle",
        vec![DVec3::ZERO, DVec3::X, DVec3::Y],
        vec![[0, 1, 2]],
        Openness::AllowBoundary,
        Ok(()),
    );
    // Allowing a boundary does not excuse anything else.
    let (p, t) = tetra_with(|_, t| {
        t.pop();
        t[2] = [0, 2, 3];
    });
    check(
        "open and inconsistent",
        p,
        t,
        Openness::AllowBoundary,
        Err(MeshError::InconsistentOrientation {
            a: 0,
            b: 2,
            first: 0,
            second: 2,
        }),
    );
}

#[test]
fn a_pillow_of_opposite_triangles_is_a_repeat() {
    // Combinatorially closed (each edge has two opposite triangles), but the same triangle
    // twice.
    check(
        "pillow",
        vec![DVec3::ZERO, DVec3::X, DVec3::Y],
        vec![[0, 1, 2], [0, 2, 1]],
        Openness::Closed,
        Err(MeshError::RepeatedTriangle {
            first: 0,
            triangle: 1,
        }),
    );
}
