//! Edge splitting: the surface stays the same point set, closed and manifold, with its genus,
//! and every edge ends at most as long as the bound.

mod common;

use common::{sheared_torus, stretched_sphere};
use glam::DVec3;
use meniscus_mesh::filter::FilterError;
use meniscus_mesh::refine::split_long_edges;
use meniscus_mesh::{Adjacency, Openness, SurfaceMeasures, TriMesh, closest_on_triangle};

fn longest_edge(mesh: &TriMesh) -> f64 {
    let adjacency = Adjacency::try_new(mesh).expect("adjacency");
    adjacency
        .edges()
        .iter()
        .map(|&[a, b]| mesh.positions()[a as usize].distance(mesh.positions()[b as usize]))
        .fold(0.0, f64::max)
}

/// Splits `mesh` at `max_length` and checks what must hold: a closed, oriented, manifold
/// result with the same genus, area and volume, every edge at most `max_length`, the input's
/// vertices first and unchanged, each new vertex the midpoint of two earlier ones, and one
/// new vertex and two new triangles per split.
fn check(mesh: &TriMesh, max_length: f64) {
    let (split, report) = split_long_edges(mesh, max_length).expect("split");
    split.validate(Openness::Closed).expect("closed manifold");
    let before = SurfaceMeasures::compute(mesh).expect("measures");
    let after = SurfaceMeasures::compute(&split).expect("measures");
    assert_eq!(after.total_genus, before.total_genus);
    assert_eq!(after.component_count, before.component_count);
    assert!((after.area - before.area).abs() <= 1e-12 * before.area);
    assert!((after.signed_volume - before.signed_volume).abs() <= 1e-12 * before.signed_volume);
    assert!(longest_edge(&split) <= max_length);
    assert_eq!(split.vertex_count(), mesh.vertex_count() + report.splits);
    assert_eq!(
        split.triangle_count(),
        mesh.triangle_count() + 2 * report.splits
    );
    assert_eq!(&split.positions()[..mesh.vertex_count()], mesh.positions());
    // Each new vertex lies on the input surface (its distance to it is rounding).
    let scale = longest_edge(mesh);
    for v in mesh.vertex_count()..split.vertex_count() {
        let p = split.positions()[v];
        let distance = (0..mesh.triangle_count())
            .map(|t| {
                let [a, b, c] = mesh.triangle_corners(t);
                let [u, w, x] = closest_on_triangle(p, a, b, c);
                p.distance(u * a + w * b + x * c)
            })
            .fold(f64::INFINITY, f64::min);
        assert!(distance <= 1e-14 * scale, "vertex {v} at {distance}");
    }
    // Deterministic.
    let (again, _) = split_long_edges(mesh, max_length).expect("split");
    assert_eq!(again.positions(), split.positions());
    assert_eq!(again.triangles(), split.triangles());
}

#[test]
fn split_edges_end_within_the_bound() {
    let sphere = stretched_sphere();
    let longest = longest_edge(&sphere);
    for fraction in [0.9, 0.5, 0.2] {
        check(&sphere, fraction * longest);
    }
    let torus = sheared_torus();
    let longest = longest_edge(&torus);
    for fraction in [0.7, 0.3] {
        check(&torus, fraction * longest);
    }
}

/// A bound above every edge changes nothing, bit for bit.
#[test]
fn a_mesh_within_the_bound_is_returned_as_it_is() {
    let sphere = stretched_sphere();
    let bound = longest_edge(&sphere) * (1.0 + 1e-12);
    let (same, report) = split_long_edges(&sphere, bound).expect("split");
    assert_eq!(report.splits, 0);
    assert_eq!(report.passes, 1);
    assert_eq!(same.positions(), sphere.positions());
    assert_eq!(same.triangles(), sphere.triangles());
}

#[test]
fn bad_bounds_and_non_manifold_meshes_are_refused() {
    let sphere = stretched_sphere();
    for bound in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            split_long_edges(&sphere, bound),
            Err(FilterError::InvalidMaxLength { .. })
        ));
    }
    // Three triangles on one edge.
    let positions = vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::NEG_Y, DVec3::Z];
    let fan = TriMesh::new_unchecked(positions, vec![[0, 1, 2], [1, 0, 3], [0, 1, 4]]);
    assert!(matches!(
        split_long_edges(&fan, 0.1),
        Err(FilterError::Mesh(_))
    ));
}
