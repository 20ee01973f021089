//! Small meshes and mesh surgery shared by the integration tests.

// Each test crate uses a different subset of these helpers.
#![allow(dead_code)]

use glam::DVec3;
use meniscus_mesh::TriMesh;
use meniscus_mesh::generators::{TorusParams, icosphere, torus};
use meniscus_mesh::quality::angles_deg;

/// Positions and triangles, before any check.
pub type Soup = (Vec<DVec3>, Vec<[u32; 3]>);

/// The corners of the unit right tetrahedron.
pub fn tetrahedron_positions() -> Vec<DVec3> {
    vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z]
}

/// Its four outward triangles (normals −z, −y, −x, (1, 1, 1)).
pub fn tetrahedron_triangles() -> Vec<[u32; 3]> {
    vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]
}

/// The unit right tetrahedron as a valid closed mesh.
pub fn tetrahedron() -> TriMesh {
    TriMesh::try_new(tetrahedron_positions(), tetrahedron_triangles()).expect("tetrahedron")
}

/// Two tetrahedra sharing only vertex 0 (the second one is the first reflected through the
/// origin, with its triangles reversed to stay outward): a pinch point.
pub fn two_tetrahedra_sharing_a_vertex() -> Soup {
    let mut positions = tetrahedron_positions();
    positions.extend([-DVec3::X, -DVec3::Y, -DVec3::Z]);
    let mut triangles = tetrahedron_triangles();
    let mirrored = |v: u32| if v == 0 { 0 } else { v + 3 };
    for [a, b, c] in tetrahedron_triangles() {
        triangles.push([mirrored(a), mirrored(c), mirrored(b)]);
    }
    (positions, triangles)
}

/// `mesh` without the triangles listed in `removed` (a soup or a surface with boundary).
pub fn without_triangles(mesh: &TriMesh, removed: &[usize]) -> TriMesh {
    let triangles = mesh
        .triangles()
        .iter()
        .enumerate()
        .filter(|(t, _)| !removed.contains(t))
        .map(|(_, tri)| *tri)
        .collect();
    TriMesh::new_unchecked(mesh.positions().to_vec(), triangles)
}

/// Removes triangles `first` and `second` of the closed `mesh` and joins the two holes by a
/// triangular tube (six triangles): a handle within one component, a connected sum between
/// two. The tube traverses each removed triangle's edges in that triangle's direction, so the
/// result stays consistently oriented.
pub fn joined_by_tube(mesh: &TriMesh, first: usize, second: usize) -> TriMesh {
    let a = mesh.triangles()[first];
    let b = mesh.triangles()[second];
    let mut triangles = without_triangles(mesh, &[first, second]).into_parts().1;
    // Quad i runs a_i → a_{i+1} → b_j → b_{j+1} with j = −i mod 3, so neighbouring quads share
    // their side edges in opposite directions.
    for i in 0..3 {
        let j = (3 - i) % 3;
        let (a0, a1) = (a[i], a[(i + 1) % 3]);
        let (b0, b1) = (b[j], b[(j + 1) % 3]);
        triangles.push([a0, a1, b0]);
        triangles.push([a0, b0, b1]);
    }
    TriMesh::new_unchecked(mesh.positions().to_vec(), triangles)
}

/// An icosphere stretched five-fold along x: its edges range over a factor of about five.
pub fn stretched_sphere() -> TriMesh {
    let mut mesh = icosphere(DVec3::ZERO, 1.0, 6);
    for p in mesh.positions_mut() {
        p.x *= 5.0;
    }
    mesh
}

/// A torus sheared along z: edges of several lengths and genus one.
pub fn sheared_torus() -> TriMesh {
    let mut mesh = torus(&TorusParams {
        target_edge: 0.2,
        ..TorusParams::default()
    })
    .expect("torus");
    for p in mesh.positions_mut() {
        p.z += 2.0 * p.x;
    }
    mesh
}

/// A flat `n × n` grid sheared along x by `shear` per row, each cell cut by its long
/// diagonal (from `(i, j)` to `(i + 1, j + 1)`).
pub fn sheared_grid(n: u32, shear: f64) -> TriMesh {
    let positions = (0..=n)
        .flat_map(|j| {
            (0..=n).map(move |i| DVec3::new(f64::from(i) + shear * f64::from(j), f64::from(j), 0.0))
        })
        .collect();
    let at = |i: u32, j: u32| j * (n + 1) + i;
    let triangles = (0..n)
        .flat_map(|j| {
            (0..n).flat_map(move |i| {
                [
                    [at(i, j), at(i + 1, j), at(i + 1, j + 1)],
                    [at(i, j), at(i + 1, j + 1), at(i, j + 1)],
                ]
            })
        })
        .collect();
    TriMesh::new_unchecked(positions, triangles)
}

/// Each triangle's smallest angle, in degrees, ascending.
pub fn sorted_smallest_angles(mesh: &TriMesh) -> Vec<f64> {
    let mut angles: Vec<f64> = (0..mesh.triangle_count())
        .map(|t| {
            angles_deg(mesh.triangle_corners(t))
                .into_iter()
                .fold(f64::MAX, f64::min)
        })
        .collect();
    angles.sort_by(f64::total_cmp);
    angles
}
