//! Quality metrics against closed forms, and the mesh report against exact identities.

use std::f64::consts::SQRT_2;

use glam::{DQuat, DVec3};
use meniscus_mesh::generators::{BumpyBlobParams, TorusParams, bumpy_blob, icosphere, torus};
use meniscus_mesh::quality::{
    TriangleQuality, angles_deg, frey_borouchaki, radius_ratio, smallest_angle_deg,
};
use meniscus_mesh::{Adjacency, QualityReport, TriMesh};

const TOLERANCE: f64 = 1e-12;

/// Checks the measures of `corners` against `expected` (angles in corner order), and the
/// free functions against the struct.
fn check(name: &str, corners: [DVec3; 3], expected: TriangleQuality) {
    let got = TriangleQuality::of(corners);
    for k in 0..3 {
        assert!(
            (got.angles_deg[k] - expected.angles_deg[k]).abs() < 1e-9,
            "{name}: angle {k}: {got:?}"
        );
    }
    assert!(
        (got.radius_ratio - expected.radius_ratio).abs() < TOLERANCE,
        "{name}: q {got:?}"
    );
    assert!(
        (got.frey_borouchaki - expected.frey_borouchaki).abs() < TOLERANCE,
        "{name}: Q {got:?}"
    );
    assert_eq!(radius_ratio(corners), got.radius_ratio, "{name}");
    assert_eq!(frey_borouchaki(corners), got.frey_borouchaki, "{name}");
    assert_eq!(angles_deg(corners), got.angles_deg, "{name}");
}

/// The triangle `[a, b, c]` rotated, scaled by `scale` and moved by a few times its size (a
/// move far beyond its size would cost digits to cancellation, not to the metrics): the
/// metrics are invariant.
fn placed(corners: [DVec3; 3], scale: f64) -> [DVec3; 3] {
    let rotation = DQuat::from_axis_angle(DVec3::new(1.0, 2.0, 3.0).normalize(), 0.7);
    corners.map(|p| rotation * (p * scale) + DVec3::new(-3.0, 0.5, 7.0) * scale)
}

#[test]
fn triangle_metrics_match_closed_forms() {
    let equilateral = [
        DVec3::ZERO,
        DVec3::X,
        DVec3::new(0.5, 3f64.sqrt() / 2.0, 0.0),
    ];
    let right_isosceles = [DVec3::ZERO, DVec3::X, DVec3::Y];
    let half_equilateral = [DVec3::ZERO, DVec3::new(3f64.sqrt(), 0.0, 0.0), DVec3::Y];
    // Equilateral: q = Q = 1 by construction of both normalisations.
    let one = TriangleQuality {
        angles_deg: [60.0; 3],
        radius_ratio: 1.0,
        frey_borouchaki: 1.0,
    };
    // Right isosceles, legs 1, hypotenuse √2: A = 1/2, s = 1 + √2/2, r_in = A/s = (2 − √2)/2,
    // R_circ = √2/2 (half the hypotenuse), so q = 2 r_in / R_circ = 2√2 − 2 ≈ 0.8284;
    // Q = (6/√3) A / (s √2) = √3 / (√2 + 1) = √3 (√2 − 1) ≈ 0.7174.
    let right = TriangleQuality {
        angles_deg: [90.0, 45.0, 45.0],
        radius_ratio: 2.0 * SQRT_2 - 2.0,
        frey_borouchaki: 3f64.sqrt() * (SQRT_2 - 1.0),
    };
    // 30-60-90, sides 1, √3, 2: A = √3/2, s = (3 + √3)/2, r_in = (√3 − 1)/2, R_circ = 1, so
    // q = √3 − 1 ≈ 0.7321; Q = (6/√3)(√3/2) / (s · 2) = 3 / (3 + √3) = (3 − √3)/2 ≈ 0.6340.
    let thirty = TriangleQuality {
        angles_deg: [90.0, 30.0, 60.0],
        radius_ratio: 3f64.sqrt() - 1.0,
        frey_borouchaki: (3.0 - 3f64.sqrt()) / 2.0,
    };
    // Degenerate: zero area gives q = Q = 0, never NaN.
    let flat = TriangleQuality {
        angles_deg: [0.0, 180.0, 0.0],
        radius_ratio: 0.0,
        frey_borouchaki: 0.0,
    };
    let coincident = TriangleQuality {
        angles_deg: [0.0, 0.0, 0.0],
        radius_ratio: 0.0,
        frey_borouchaki: 0.0,
    };
    let cases = [
        ("equilateral", equilateral, one),
        ("equilateral, placed", placed(equilateral, 1e-4), one),
        ("equilateral, large", placed(equilateral, 1e6), one),
        ("right isosceles", right_isosceles, right),
        (
            "right isosceles, placed",
            placed(right_isosceles, 3.0),
            right,
        ),
        ("30-60-90", half_equilateral, thirty),
        ("collinear", [DVec3::ZERO, DVec3::X, 2.0 * DVec3::X], flat),
        (
            "two coincident corners",
            [DVec3::ZERO, DVec3::ZERO, DVec3::X],
            coincident,
        ),
    ];
    for (name, corners, expected) in cases {
        check(name, corners, expected);
    }
    // Angles follow the corners.
    let rolled = [right_isosceles[1], right_isosceles[2], right_isosceles[0]];
    check(
        "right isosceles, rolled",
        rolled,
        TriangleQuality {
            angles_deg: [45.0, 45.0, 90.0],
            ..right
        },
    );
}

#[test]
fn geodesic_sphere_report_is_sane() {
    for frequency in [4, 8, 16] {
        let sphere = icosphere(DVec3::ONE, 2.0, frequency);
        let adjacency = Adjacency::try_new(&sphere).unwrap();
        let report = QualityReport::with_adjacency(&sphere, &adjacency);
        let name = format!("frequency {frequency}");
        assert_eq!(
            report,
            QualityReport::of(&sphere),
            "{name}: both paths agree"
        );
        assert_eq!(report.triangle_count, sphere.triangle_count());
        // The icosahedron's 12 corners keep valence 5; every other vertex has 6.
        let v = sphere.vertex_count() as f64;
        assert!(
            (report.percent_valence_6 - 100.0 * (v - 12.0) / v).abs() < 1e-12,
            "{name}"
        );
        // Near-equilateral everywhere (the projection distorts by at most ~20 %).
        assert!(
            report.min_angle_deg > 50.0 && report.max_angle_deg < 75.0,
            "{name}: {report:?}"
        );
        assert!(
            report.min_angle_deg <= report.mean_min_angle_deg && report.mean_min_angle_deg <= 60.0,
            "{name}"
        );
        assert_eq!(report.percent_min_angle_below_30, 0.0, "{name}");
        assert_eq!(report.percent_max_angle_above_90, 0.0, "{name}");
        assert!(
            report.min_radius_ratio > 0.95 && report.mean_radius_ratio > 0.99,
            "{name}: {report:?}"
        );
        assert!(
            report.mean_radius_ratio <= 1.0 && report.min_radius_ratio <= report.mean_radius_ratio,
            "{name}"
        );
        assert!(
            report.min_frey_borouchaki > 0.85 && report.mean_frey_borouchaki > 0.95,
            "{name}: {report:?}"
        );
        // Each edge once: the mean is the mean over the 30 f² edges.
        let edges = adjacency.edge_count() as f64;
        let sum: f64 = adjacency
            .edges()
            .iter()
            .map(|&[a, b]| sphere.positions()[a as usize].distance(sphere.positions()[b as usize]))
            .sum();
        assert!((report.mean_edge_length - sum / edges).abs() < 1e-15);
        assert!(
            report.min_edge_length < report.mean_edge_length
                && report.mean_edge_length < report.max_edge_length
        );
        assert!(
            report.max_edge_length / report.min_edge_length < 1.5,
            "{name}: {report:?}"
        );
    }
}

#[test]
fn report_of_known_meshes() {
    // The regular tetrahedron: four equilateral triangles, six equal edges, valence 3.
    let s = 1.0 / 3f64.sqrt();
    let regular = TriMesh::try_new(
        vec![
            DVec3::new(s, s, s),
            DVec3::new(s, -s, -s),
            DVec3::new(-s, s, -s),
            DVec3::new(-s, -s, s),
        ],
        vec![[0, 1, 2], [0, 3, 1], [0, 2, 3], [1, 3, 2]],
    )
    .unwrap();
    let report = QualityReport::of(&regular);
    let edge = 2.0 * SQRT_2 * s;
    for (value, expected) in [
        (report.min_angle_deg, 60.0),
        (report.max_angle_deg, 60.0),
        (report.mean_min_angle_deg, 60.0),
        (report.min_radius_ratio, 1.0),
        (report.mean_radius_ratio, 1.0),
        (report.min_frey_borouchaki, 1.0),
        (report.mean_frey_borouchaki, 1.0),
        (report.min_edge_length, edge),
        (report.mean_edge_length, edge),
        (report.max_edge_length, edge),
        (report.percent_valence_6, 0.0),
        (report.percent_min_angle_below_30, 0.0),
    ] {
        assert!(
            (value - expected).abs() < 1e-12,
            "{value} vs {expected}: {report:?}"
        );
    }
    // Two triangles of a soup: one 30-60-90 (below 30? no: its minimum is exactly 30, counted
    // only when below), one obtuse with a 120-degree corner and two 30-degree corners.
    let soup = TriMesh::new_unchecked(
        vec![
            DVec3::ZERO,
            DVec3::new(3f64.sqrt(), 0.0, 0.0),
            DVec3::Y,
            DVec3::new(10.0, 0.0, 0.0),
            DVec3::new(12.0, 0.0, 0.0),
            DVec3::new(11.0, 1.0 / 3f64.sqrt(), 0.0),
        ],
        vec![[0, 1, 2], [3, 4, 5]],
    );
    let report = QualityReport::of(&soup);
    assert_eq!(report.triangle_count, 2);
    assert!((report.max_angle_deg - 120.0).abs() < 1e-9);
    assert!((report.min_angle_deg - 30.0).abs() < 1e-9);
    assert!(
        (report.percent_max_angle_above_90 - 50.0).abs() < 1e-12,
        "{report:?}"
    );
    // Soup edges are counted once each: 3 + 3 of them.
    assert!((report.max_edge_length - 2.0).abs() < 1e-12);
}

#[test]
fn report_survives_soups_and_empty_meshes() {
    let empty = QualityReport::of(&TriMesh::new_unchecked(vec![DVec3::ZERO], vec![]));
    assert_eq!(empty.triangle_count, 0);
    assert!(
        empty.min_angle_deg.is_nan()
            && empty.mean_radius_ratio.is_nan()
            && empty.max_edge_length.is_nan()
    );
    // An out-of-range index: the triangle is left out, nothing panics.
    let broken = TriMesh::new_unchecked(
        vec![DVec3::ZERO, DVec3::X, DVec3::Y],
        vec![[0, 1, 2], [0, 1, 7]],
    );
    let report = QualityReport::of(&broken);
    assert_eq!(report.triangle_count, 1);
    assert!((report.max_angle_deg - 90.0).abs() < 1e-12);
}

#[test]
fn both_paths_agree_on_other_shapes() {
    let shapes = [
        torus(&TorusParams {
            target_edge: 0.1,
            ..Default::default()
        })
        .unwrap(),
        bumpy_blob(&BumpyBlobParams {
            radial_noise: 0.4,
            tangential_noise: 0.3,
            ..Default::default()
        })
        .unwrap(),
    ];
    for mesh in &shapes {
        let adjacency = Adjacency::try_new(mesh).unwrap();
        assert_eq!(
            QualityReport::with_adjacency(mesh, &adjacency),
            QualityReport::of(mesh)
        );
    }
}

/// The smallest angle alone is the report's, on a mesh and on a soup with a broken triangle;
/// NaN positions make it NaN (a bound check must not pass them), no triangle makes it infinite.
#[test]
fn smallest_angle_is_the_reports_and_keeps_nan() {
    let blob = bumpy_blob(&BumpyBlobParams {
        radial_noise: 0.4,
        tangential_noise: 0.3,
        ..Default::default()
    })
    .unwrap();
    assert_eq!(
        smallest_angle_deg(&blob),
        QualityReport::of(&blob).min_angle_deg
    );
    let broken = TriMesh::new_unchecked(
        vec![DVec3::ZERO, DVec3::X, 2.0 * DVec3::Y],
        vec![[0, 1, 2], [0, 1, 7]],
    );
    assert_eq!(
        smallest_angle_deg(&broken),
        QualityReport::of(&broken).min_angle_deg
    );
    let mut nan = blob.clone();
    nan.positions_mut()[3].x = f64::NAN;
    assert!(smallest_angle_deg(&nan).is_nan());
    let empty = TriMesh::new_unchecked(vec![DVec3::ZERO], vec![]);
    assert_eq!(smallest_angle_deg(&empty), f64::INFINITY);
}
