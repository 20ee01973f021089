//! Tangential smoothing: the triangles stay, the spared and boundary vertices stay, every
//! vertex stays on the surface (exactly on a plane), and the smallest angle rises.

mod common;

use common::{sheared_grid, sorted_smallest_angles};
use glam::DVec3;
use meniscus_mesh::filter::FilterError;
use meniscus_mesh::generators::icosphere;
use meniscus_mesh::quality::smallest_angle_deg;
use meniscus_mesh::rng::SplitMix64;
use meniscus_mesh::smooth::{SmoothConfig, SmoothReport, smooth_tangentially};
use meniscus_mesh::{Adjacency, TriMesh};

/// Smooths `mesh` and checks what must hold: the same triangles, the spared and boundary
/// vertices in place (bits), a smallest angle not lower, the triangles' smallest angles,
/// sorted, lexicographically higher when anything moved (each move raises its one-ring's
/// smallest), the same result each time.
fn check(
    mesh: &TriMesh,
    config: &SmoothConfig,
    spared: Option<&[bool]>,
) -> (TriMesh, SmoothReport) {
    let (smoothed, report) = smooth_tangentially(mesh, config, spared).expect("smooth");
    assert_eq!(smoothed.triangles(), mesh.triangles());
    let adjacency = Adjacency::try_new(mesh).expect("adjacency");
    for v in 0..mesh.vertex_count() {
        if spared.is_some_and(|s| s[v]) || adjacency.is_boundary_vertex(v) {
            assert_eq!(
                smoothed.positions()[v],
                mesh.positions()[v],
                "vertex {v} moved"
            );
        }
    }
    assert!(smallest_angle_deg(&smoothed) >= smallest_angle_deg(mesh));
    if report.moves > 0 {
        assert!(sorted_smallest_angles(&smoothed) > sorted_smallest_angles(mesh));
    } else {
        assert_eq!(smoothed.positions(), mesh.positions());
    }
    let (same, _) = smooth_tangentially(mesh, config, spared).expect("smooth");
    assert_eq!(same.positions(), smoothed.positions());
    (smoothed, report)
}

/// The `n × n` unit grid with its interior vertices moved in the plane by up to `amplitude`.
fn jittered_grid(n: u32, amplitude: f64) -> TriMesh {
    let mut grid = sheared_grid(n, 0.0);
    let mut rng = SplitMix64::new(5);
    let boundary: Vec<bool> = {
        let adjacency = Adjacency::try_new(&grid).expect("adjacency");
        (0..grid.vertex_count())
            .map(|v| adjacency.is_boundary_vertex(v))
            .collect()
    };
    for (p, on_boundary) in grid.positions_mut().iter_mut().zip(boundary) {
        if !on_boundary {
            p.x += rng.uniform(-amplitude, amplitude);
            p.y += rng.uniform(-amplitude, amplitude);
        }
    }
    grid
}

/// On a jittered flat grid every vertex stays in the plane (z exactly 0), the area stays the
/// square's, and the smallest angle rises.
#[test]
fn a_jittered_flat_grid_stays_flat_and_gains_angles() {
    let n = 10;
    let grid = jittered_grid(n, 0.3);
    let (smoothed, report) = check(&grid, &SmoothConfig::default(), None);
    assert!(report.moves > 0);
    assert!(smoothed.positions().iter().all(|p| p.z == 0.0));
    let square = f64::from(n * n);
    assert!((smoothed.area() - square).abs() <= 1e-12 * square);
}

/// On a sphere whose vertices were jittered along it, the smoothed vertices stay within the
/// jittered mesh's own distance from the sphere (they stay on its triangles), the surface
/// keeps its triangles, and the smallest angle rises.
#[test]
fn a_jittered_sphere_gains_angles_and_stays_on_its_triangles() {
    let mut sphere = icosphere(DVec3::ZERO, 1.0, 12);
    let h = sphere.mean_edge_length();
    let mut rng = SplitMix64::new(9);
    for p in sphere.positions_mut() {
        *p = (*p + 0.3 * h * rng.unit_vector()).normalize();
    }
    let inside = |mesh: &TriMesh| {
        mesh.positions()
            .iter()
            .map(|p| 1.0 - p.length())
            .fold(0.0, f64::max)
    };
    let sag = {
        // The deepest point of a triangle below the sphere: its centroid, nearly.
        (0..sphere.triangle_count())
            .map(|t| {
                let [a, b, c] = sphere.triangle_corners(t);
                1.0 - ((a + b + c) / 3.0).length()
            })
            .fold(0.0, f64::max)
    };
    let (smoothed, report) = check(&sphere, &SmoothConfig::default(), None);
    assert!(report.moves > 0);
    assert!(inside(&smoothed) <= sag, "{} {sag}", inside(&smoothed));
    assert!(
        smoothed
            .positions()
            .iter()
            .all(|p| p.length() <= 1.0 + 1e-12)
    );
}

/// Spared vertices stay (checked in `check`); sparing all of them moves none.
#[test]
fn spared_vertices_stay() {
    let grid = jittered_grid(10, 0.3);
    let half: Vec<bool> = grid.positions().iter().map(|p| p.x < 5.0).collect();
    let (_, report) = check(&grid, &SmoothConfig::default(), Some(&half));
    assert!(report.moves > 0);
    let all = vec![true; grid.vertex_count()];
    let (_, none) = check(&grid, &SmoothConfig::default(), Some(&all));
    assert_eq!(none.moves, 0);
}

#[test]
fn bad_settings_are_refused() {
    let grid = jittered_grid(4, 0.2);
    for step in [0.0, 1.5, f64::NAN] {
        let config = SmoothConfig {
            step,
            ..SmoothConfig::default()
        };
        assert!(matches!(
            smooth_tangentially(&grid, &config, None),
            Err(FilterError::InvalidStep { .. })
        ));
    }
    let config = SmoothConfig {
        max_normal_angle_deg: 90.0,
        ..SmoothConfig::default()
    };
    assert!(matches!(
        smooth_tangentially(&grid, &config, None),
        Err(FilterError::InvalidNormalAngle { .. })
    ));
    assert!(matches!(
        smooth_tangentially(&grid, &SmoothConfig::default(), Some(&[false])),
        Err(FilterError::SparedLength { given: 1, .. })
    ));
}
