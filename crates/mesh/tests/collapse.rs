//! Edge collapses: the kept vertices stay where they were, in their order; a closed manifold
//! stays one with its genus; the crowded edges go; no collapse lengthens an edge past the
//! upper bound or turns a triangle past the normal bound.

mod common;

use common::{tetrahedron, without_triangles};
use glam::DVec3;
use meniscus_mesh::collapse::{CollapseConfig, CollapseReport, collapse_short_edges};
use meniscus_mesh::filter::FilterError;
use meniscus_mesh::generators::{TorusParams, icosphere, torus};
use meniscus_mesh::{Adjacency, Openness, SurfaceMeasures, TriMesh};

/// Every edge's length.
fn edge_lengths(mesh: &TriMesh) -> Vec<f64> {
    let p = mesh.positions();
    Adjacency::try_new(mesh)
        .expect("adjacency")
        .edges()
        .iter()
        .map(|&[a, b]| p[a as usize].distance(p[b as usize]))
        .collect()
}

/// Collapses `mesh` and checks what must hold: the kept positions a subsequence of the input's
/// (bits), one vertex and two triangles fewer per collapse, a closed manifold with the same
/// components and genus, no edge longer than `max_length` unless the input had it, a fixed
/// point, the same result each time.
fn check(
    mesh: &TriMesh,
    min_length: f64,
    max_length: f64,
    config: &CollapseConfig,
) -> (TriMesh, CollapseReport) {
    let (collapsed, report) =
        collapse_short_edges(mesh, min_length, max_length, config, None).expect("collapse");
    assert_eq!(
        collapsed.vertex_count(),
        mesh.vertex_count() - report.collapses
    );
    assert_eq!(
        collapsed.triangle_count(),
        mesh.triangle_count() - 2 * report.collapses
    );
    let mut input = mesh.positions().iter();
    for p in collapsed.positions() {
        assert!(
            input.any(|q| q.to_array().map(f64::to_bits) == p.to_array().map(f64::to_bits)),
            "{p} is not an input position in order"
        );
    }
    collapsed
        .validate(Openness::Closed)
        .expect("closed manifold");
    let before = SurfaceMeasures::compute(mesh).expect("measures");
    let after = SurfaceMeasures::compute(&collapsed).expect("measures");
    assert_eq!(after.component_count, before.component_count);
    assert_eq!(after.total_genus, before.total_genus);
    let longest_before = edge_lengths(mesh).into_iter().fold(0.0, f64::max);
    let longest = edge_lengths(&collapsed).into_iter().fold(0.0, f64::max);
    assert!(longest <= max_length.max(longest_before), "{longest}");
    let (_, second) =
        collapse_short_edges(&collapsed, min_length, max_length, config, None).expect("again");
    assert_eq!(second.collapses, 0, "not a fixed point after {report:?}");
    let (same, _) =
        collapse_short_edges(mesh, min_length, max_length, config, None).expect("collapse");
    assert_eq!(same.positions(), collapsed.positions());
    assert_eq!(same.triangles(), collapsed.triangles());
    (collapsed, report)
}

/// `mesh` with the band `|x| < half_width` squeezed towards `x = 0` by `factor`.
fn squeezed(mut mesh: TriMesh, half_width: f64, factor: f64) -> TriMesh {
    for p in mesh.positions_mut() {
        if p.x.abs() < half_width {
            p.x *= factor;
        } else {
            p.x -= p.x.signum() * half_width * (1.0 - factor);
        }
    }
    mesh
}

/// A sphere and a torus with a band squeezed five-fold: nine in ten of the band's short edges
/// go (measured: 416 to 16 on the sphere's 1,442 vertices, 286 to 12 on the torus's 1,134),
/// the surfaces stay closed manifolds of their genus, and with a normal bound of zero (every
/// moving triangle of these curved surfaces turns) nothing is collapsed.
#[test]
fn squeezed_bands_lose_their_short_edges() {
    let surfaces = [
        squeezed(icosphere(DVec3::ZERO, 1.0, 12), 0.4, 0.2),
        squeezed(
            torus(&TorusParams {
                target_edge: 0.1,
                ..TorusParams::default()
            })
            .expect("torus"),
            0.4,
            0.2,
        ),
    ];
    for mesh in surfaces {
        let h = mesh.mean_edge_length();
        let (min_length, max_length) = (0.5 * h, 1.5 * h);
        let short = |m: &TriMesh| {
            edge_lengths(m)
                .into_iter()
                .filter(|&l| l < min_length)
                .count()
        };
        let (collapsed, report) = check(&mesh, min_length, max_length, &CollapseConfig::default());

        assert!(report.collapses > 0);
        assert!(
            short(&collapsed) * 10 < short(&mesh),
            "{} short edges left of {}",
            short(&collapsed),
            short(&mesh)
        );
        let flat = CollapseConfig {
            max_normal_angle_deg: 0.0,
        };
        let (_, none) = check(&mesh, min_length, max_length, &flat);
        assert_eq!(none.collapses, 0);
    }
}

/// A vertex pulled nearly onto a neighbour of a sphere goes, and only it: its edge is the only
/// short one.
#[test]
fn a_vertex_pulled_onto_its_neighbour_is_removed() {
    let mut mesh = icosphere(DVec3::ZERO, 1.0, 3);
    let h = mesh.mean_edge_length();
    let [a, b] = Adjacency::try_new(&mesh).expect("adjacency").edges()[10];
    let (pa, pb) = (mesh.positions()[a as usize], mesh.positions()[b as usize]);
    mesh.positions_mut()[b as usize] = pa + 1e-3 * (pb - pa);
    let (collapsed, report) = check(&mesh, 0.1 * h, 1.5 * h, &CollapseConfig::default());
    assert_eq!(report.collapses, 1);
    let gone = mesh
        .positions()
        .iter()
        .filter(|p| !collapsed.positions().contains(p))
        .count();
    assert_eq!(gone, 1);
    // Spared, either end (or a neighbour) keeps the edge.
    for v in [a, b] {
        let mut spared = vec![false; mesh.vertex_count()];
        spared[v as usize] = true;
        let (kept, none) = collapse_short_edges(
            &mesh,
            0.1 * h,
            1.5 * h,
            &CollapseConfig::default(),
            Some(&spared),
        )
        .expect("collapse");
        assert_eq!(none.collapses, 0);
        assert_eq!(kept.positions(), mesh.positions());
    }
}

/// A tetrahedron has no edge whose collapse keeps a closed manifold: each end has three
/// neighbours.
#[test]
fn a_tetrahedron_is_left_whole() {
    let (_, report) = check(&tetrahedron(), 10.0, 20.0, &CollapseConfig::default());
    assert_eq!(report.collapses, 0);
}

#[test]
fn bad_bounds_and_open_meshes_are_refused() {
    let sphere = icosphere(DVec3::ZERO, 1.0, 2);
    let config = CollapseConfig::default();
    for (min, max) in [
        (-0.1, 1.0),
        (1.0, 1.0),
        (0.1, f64::INFINITY),
        (f64::NAN, 1.0),
    ] {
        assert!(matches!(
            collapse_short_edges(&sphere, min, max, &config, None),
            Err(FilterError::InvalidLengths { .. })
        ));
    }
    for bound in [-1.0, 90.0, f64::NAN] {
        assert!(matches!(
            collapse_short_edges(
                &sphere,
                0.1,
                1.0,
                &CollapseConfig {
                    max_normal_angle_deg: bound
                },
                None
            ),
            Err(FilterError::InvalidNormalAngle { .. })
        ));
    }
    let open = without_triangles(&sphere, &[0]);
    assert!(matches!(
        collapse_short_edges(&open, 0.1, 1.0, &config, None),
        Err(FilterError::Mesh(_))
    ));
    assert!(matches!(
        collapse_short_edges(&sphere, 0.1, 1.0, &config, Some(&[true; 2])),
        Err(FilterError::SparedLength { given: 2, .. })
    ));
}
