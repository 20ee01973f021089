//! Edge flips: the vertices stay where they are, a closed manifold stays one with its genus,
//! the smallest angle never falls, a flat surface keeps its area, and no edge across a crease
//! sharper than the bound is flipped.

mod common;

use common::{sheared_grid, sheared_torus, sorted_smallest_angles, stretched_sphere};
use glam::DVec3;
use meniscus_mesh::filter::FilterError;
use meniscus_mesh::flip::{FlipConfig, FlipReport, flip_edges};
use meniscus_mesh::quality::{angles_deg, smallest_angle_deg};
use meniscus_mesh::{Openness, SurfaceMeasures, TriMesh};

/// Flips `mesh` and checks what must hold: the same positions (bits) and triangle count, the
/// triangles' smallest angles, sorted, lexicographically higher if anything was flipped (the
/// module's termination argument; so the smallest angle is not lower), a fixed point (flipping again flips nothing), the same result
/// each time, and, for a closed input, a closed, oriented, manifold result with its genus.
fn check(mesh: &TriMesh, config: &FlipConfig) -> (TriMesh, FlipReport) {
    let (flipped, report) = flip_edges(mesh, config, None).expect("flip");
    assert_eq!(flipped.positions(), mesh.positions());
    assert_eq!(flipped.triangle_count(), mesh.triangle_count());
    let before = sorted_smallest_angles(mesh);
    let after = sorted_smallest_angles(&flipped);
    if report.flips > 0 {
        assert!(after > before, "the sorted smallest angles did not rise");
    } else {
        assert_eq!(flipped.triangles(), mesh.triangles());
    }
    let (again, second) = flip_edges(&flipped, config, None).expect("flip again");
    assert_eq!(second.flips, 0, "not a fixed point after {report:?}");
    assert_eq!(again.triangles(), flipped.triangles());
    let (same, _) = flip_edges(mesh, config, None).expect("flip");
    assert_eq!(same.triangles(), flipped.triangles());
    if mesh.validate(Openness::Closed).is_ok() {
        flipped.validate(Openness::Closed).expect("closed manifold");
        let before = SurfaceMeasures::compute(mesh).expect("measures");
        let after = SurfaceMeasures::compute(&flipped).expect("measures");
        assert_eq!(after.total_genus, before.total_genus);
        assert_eq!(after.component_count, before.component_count);
    }
    (flipped, report)
}

/// On a flat sheared grid every long diagonal gives way to the short one: one flip per cell,
/// the area unchanged, every triangle then with the short diagonal's angles.
#[test]
fn a_sheared_grid_gets_its_short_diagonals() {
    let n = 8;
    let grid = sheared_grid(n, 0.8);
    let (flipped, report) = check(&grid, &FlipConfig::default());
    assert_eq!(report.flips, (n * n) as usize);
    assert!((flipped.area() - grid.area()).abs() <= 1e-12 * grid.area());
    // Before: every triangle a translate or a half-turn of (0, 0), (1, 0), (1.8, 1) (22.3 deg
    // at (1.8, 1)); after: of (0, 0), (1, 0), (0.8, 1) (50.0 deg at (0.8, 1)).
    let smallest = |corners: [DVec3; 3]| angles_deg(corners).into_iter().fold(f64::MAX, f64::min);
    let long = smallest([DVec3::ZERO, DVec3::X, DVec3::new(1.8, 1.0, 0.0)]);
    let short = smallest([DVec3::ZERO, DVec3::X, DVec3::new(0.8, 1.0, 0.0)]);
    assert!((smallest_angle_deg(&grid) - long).abs() <= 1e-9);
    assert!((smallest_angle_deg(&flipped) - short).abs() <= 1e-9);
    assert!(short > 2.0 * long);
}

/// Closed surfaces with poor triangles: the stretched sphere and the sheared torus get flips
/// (which `check` sees raise the sorted smallest angles) and stay closed manifolds of their
/// genus.
#[test]
fn stretched_closed_surfaces_stay_closed_and_gain_angles() {
    for mesh in [stretched_sphere(), sheared_torus()] {
        let (_, report) = check(&mesh, &FlipConfig::default());
        assert!(report.flips > 0);
    }
}

/// A quad with a long diagonal folded along it by `fold_deg`: flipped below the normal angle
/// bound, kept above.
#[test]
fn no_flip_crosses_a_crease_sharper_than_the_bound() {
    let quad = |fold_deg: f64| {
        // The diagonal a b along x, long; c and d off it by 0.3, folded down by half the
        // angle each side.
        let half = (fold_deg / 2.0).to_radians();
        let (y, z) = (0.3 * half.cos(), -0.3 * half.sin());
        let positions = vec![
            DVec3::ZERO,
            DVec3::new(2.0, 0.0, 0.0),
            DVec3::new(1.0, y, z),
            DVec3::new(1.0, -y, z),
        ];
        TriMesh::new_unchecked(positions, vec![[0, 1, 2], [1, 0, 3]])
    };
    let config = FlipConfig {
        max_normal_angle_deg: 10.0,
    };
    for (fold, flips) in [(0.0, 1), (6.0, 1), (14.0, 0), (60.0, 0)] {
        let (_, report) = check(&quad(fold), &config);
        assert_eq!(report.flips, flips, "folded by {fold} deg");
    }
}

#[test]
fn bad_bounds_and_non_manifold_meshes_are_refused() {
    let sphere = stretched_sphere();
    for bound in [-1.0, 90.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            flip_edges(
                &sphere,
                &FlipConfig {
                    max_normal_angle_deg: bound
                },
                None
            ),
            Err(FilterError::InvalidNormalAngle { .. })
        ));
    }
    assert!(matches!(
        flip_edges(&sphere, &FlipConfig::default(), Some(&[false; 3])),
        Err(FilterError::SparedLength { given: 3, .. })
    ));
    let positions = vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::NEG_Y, DVec3::Z];
    let fan = TriMesh::new_unchecked(positions, vec![[0, 1, 2], [1, 0, 3], [0, 1, 4]]);
    assert!(matches!(
        flip_edges(&fan, &FlipConfig::default(), None),
        Err(FilterError::Mesh(_))
    ));
}

/// No flip touches a spared vertex: sparing the sheared grid's left half, only the cells
/// wholly in its right half get their short diagonals; sparing every vertex flips nothing.
#[test]
fn spared_vertices_are_left_alone() {
    let n = 8;
    let grid = sheared_grid(n, 0.8);
    let spared: Vec<bool> = (0..=n).flat_map(|_| (0..=n).map(|i| i <= n / 2)).collect();
    let (flipped, report) = flip_edges(&grid, &FlipConfig::default(), Some(&spared)).expect("flip");
    // Cells with both columns above n / 2: (n / 2 - 1) of n per row.
    assert_eq!(report.flips, ((n / 2 - 1) * n) as usize);
    for (old, new) in grid.triangles().iter().zip(flipped.triangles()) {
        if old != new {
            assert!(old.iter().chain(new).all(|&v| !spared[v as usize]));
        }
    }
    let all = vec![true; grid.vertex_count()];
    let (same, none) = flip_edges(&grid, &FlipConfig::default(), Some(&all)).expect("flip");
    assert_eq!(none.flips, 0);
    assert_eq!(same.triangles(), grid.triangles());
}
