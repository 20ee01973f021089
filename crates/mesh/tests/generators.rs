//! Every generator returns a valid, outward, single-component mesh of the expected topology,
//! size, quality and shape; volumes converge at second order; bad parameters are named.

use std::f64::consts::PI;

use glam::DVec3;
use meniscus_mesh::generators::{
    BumpyBlobParams, CapsuleParams, CubeParams, DumbbellParams, EllipsoidParams, GeneratorError,
    TorusParams, bumpy_blob, capsule, cube, dumbbell, ellipsoid, icosphere_with_edge, torus,
};
use meniscus_mesh::{Openness, QualityReport, SurfaceMeasures, TriMesh};

/// What a generated mesh must satisfy.
struct Expect {
    genus: i64,
    /// Exact volume and the largest relative error allowed.
    volume: Option<(f64, f64)>,
    /// Target edge and the largest relative deviation of the mean edge from it.
    edge: Option<(f64, f64)>,
    /// Bounds on the smallest and largest angle, in degrees.
    angles: (f64, f64),
}

fn check(name: &str, mesh: &TriMesh, expect: Expect) {
    let (positions, triangles) = mesh.clone().into_parts();
    TriMesh::try_new(positions, triangles).unwrap_or_else(|e| panic!("{name}: {e}"));
    mesh.validate(Openness::Closed).unwrap();
    let measures = SurfaceMeasures::compute(mesh).unwrap();
    assert_eq!(measures.component_count, 1, "{name}");
    assert_eq!(measures.total_genus, expect.genus, "{name}");
    assert!(measures.signed_volume > 0.0, "{name}: outward");
    if let Some((exact, tolerance)) = expect.volume {
        let error = (measures.signed_volume - exact).abs() / exact;
        assert!(
            error < tolerance,
            "{name}: volume {} vs {exact}",
            measures.signed_volume
        );
    }
    let quality = QualityReport::of(mesh);
    if let Some((target, tolerance)) = expect.edge {
        let deviation = (quality.mean_edge_length - target).abs() / target;
        assert!(
            deviation < tolerance,
            "{name}: mean edge {} vs {target}",
            quality.mean_edge_length
        );
    }
    let (min_angle, max_angle) = expect.angles;
    assert!(quality.min_angle_deg >= min_angle, "{name}: {quality:?}");
    assert!(quality.max_angle_deg <= max_angle, "{name}: {quality:?}");
}

#[test]
fn generated_meshes_are_valid_and_well_shaped() {
    let tilted = DVec3::new(1.0, -2.0, 0.5);
    let torus_params = TorusParams {
        center: DVec3::new(0.5, 0.5, 0.5),
        axis: tilted,
        ..Default::default()
    };
    let (big, small) = (torus_params.major_radius, torus_params.minor_radius);
    let capsule_params = CapsuleParams {
        axis: tilted,
        ..Default::default()
    };
    let (r, l) = (capsule_params.radius, capsule_params.cylinder_length);
    let ellipsoid_params = EllipsoidParams::default();
    let axes = ellipsoid_params.semi_axes;
    let dumbbell_params = DumbbellParams::default();
    let a = dumbbell_params.sphere_radius;
    let cases: Vec<(&str, Result<TriMesh, GeneratorError>, Expect)> = vec![
        (
            "geodesic sphere of a given edge",
            Ok(icosphere_with_edge(DVec3::new(1.0, 2.0, 3.0), 0.5, 0.03)),
            Expect {
                genus: 0,
                volume: Some((4.0 / 3.0 * PI * 0.125, 0.005)),
                edge: Some((0.03, 0.05)),
                angles: (50.0, 75.0),
            },
        ),
        (
            "torus",
            torus(&torus_params),
            Expect {
                genus: 1,
                volume: Some((2.0 * PI * PI * big * small * small, 0.01)),
                edge: Some((torus_params.target_edge, 0.05)),
                angles: (45.0, 75.0),
            },
        ),
        (
            "capsule",
            capsule(&capsule_params),
            Expect {
                genus: 0,
                volume: Some((PI * r * r * l + 4.0 / 3.0 * PI * r.powi(3), 0.005)),
                edge: Some((capsule_params.target_edge, 0.05)),
                angles: (40.0, 92.0),
            },
        ),
        (
            "capsule without cylinder",
            capsule(&CapsuleParams {
                cylinder_length: 0.0,
                ..Default::default()
            }),
            Expect {
                genus: 0,
                volume: Some((4.0 / 3.0 * PI * r.powi(3), 0.005)),
                edge: None,
                angles: (40.0, 92.0),
            },
        ),
        (
            "ellipsoid",
            ellipsoid(&ellipsoid_params),
            Expect {
                genus: 0,
                volume: Some((4.0 / 3.0 * PI * axes.x * axes.y * axes.z, 0.01)),
                edge: Some((ellipsoid_params.target_edge, 0.05)),
                angles: (30.0, 105.0),
            },
        ),
        (
            "dumbbell",
            dumbbell(&dumbbell_params),
            Expect {
                genus: 0,
                // Both balls, plus at most a cylinder of radius 2 r_n between them.
                volume: None,
                edge: Some((dumbbell_params.target_edge, 0.05)),
                angles: (40.0, 92.0),
            },
        ),
        (
            "dumbbell with overlapping spheres",
            dumbbell(&DumbbellParams {
                separation: 1.2 * a,
                ..Default::default()
            }),
            Expect {
                genus: 0,
                volume: None,
                edge: None,
                angles: (40.0, 92.0),
            },
        ),
        (
            "cube",
            cube(&CubeParams::default()),
            Expect {
                genus: 0,
                volume: Some((1.0, 1e-14)),
                edge: None,
                angles: (45.0 - 1e-9, 90.0 + 1e-9),
            },
        ),
        (
            "bumpy blob",
            bumpy_blob(&BumpyBlobParams::default()),
            Expect {
                genus: 0,
                volume: None,
                edge: None,
                angles: (35.0, 90.0),
            },
        ),
        (
            "noisy bumpy blob",
            bumpy_blob(&BumpyBlobParams {
                radial_noise: 0.5,
                tangential_noise: 0.3,
                seed: 7,
                ..Default::default()
            }),
            Expect {
                genus: 0,
                volume: None,
                edge: None,
                angles: (5.0, 170.0),
            },
        ),
    ];
    for (name, mesh, expect) in cases {
        let mesh = mesh.unwrap_or_else(|e| panic!("{name}: {e}"));
        check(name, &mesh, expect);
    }
}

#[test]
fn enright_initial_sphere() {
    // Enright et al. 2002: centre (0.35, 0.35, 0.35), radius 0.15; El Topo's initial mesh has
    // mean edge 0.00999 with 3292 vertices. The nearest geodesic sphere is frequency 18.
    let sphere = icosphere_with_edge(DVec3::splat(0.35), 0.15, 0.010);
    assert_eq!(sphere.vertex_count(), 10 * 18 * 18 + 2);
    let mean_edge = QualityReport::of(&sphere).mean_edge_length;
    assert!((mean_edge - 0.010).abs() < 0.0001, "{mean_edge}");
}

#[test]
fn shapes_lie_on_their_exact_surfaces() {
    let axis = DVec3::new(0.3, 1.0, -0.4);
    let unit_axis = axis.normalize();
    let center = DVec3::new(-1.0, 2.0, 0.5);
    // Torus: distance r from the tube's centre circle.
    let params = TorusParams {
        center,
        axis,
        target_edge: 0.1,
        ..Default::default()
    };
    for p in torus(&params).unwrap().positions() {
        let d = *p - center;
        let height = d.dot(unit_axis);
        let from_axis = (d - height * unit_axis).length();
        let tube = (from_axis - params.major_radius).hypot(height);
        assert!((tube - params.minor_radius).abs() < 1e-12, "torus: {tube}");
    }
    // Ellipsoid: on the quadric.
    let params = EllipsoidParams {
        center,
        semi_axes: DVec3::new(2.0, 0.5, 1.0),
        target_edge: 0.2,
    };
    for p in ellipsoid(&params).unwrap().positions() {
        let q = (*p - center) / params.semi_axes;
        assert!((q.length_squared() - 1.0).abs() < 1e-12, "ellipsoid");
    }
    // Capsule: distance r from the axis segment; the poles at its ends.
    let params = CapsuleParams {
        center,
        axis,
        target_edge: 0.1,
        ..Default::default()
    };
    let mesh = capsule(&params).unwrap();
    let half = params.cylinder_length / 2.0;
    let mut reach = 0.0f64;
    for p in mesh.positions() {
        let d = *p - center;
        let along = d.dot(unit_axis).clamp(-half, half);
        let distance = (d - along * unit_axis).length();
        assert!(
            (distance - params.radius).abs() < 1e-12,
            "capsule: {distance}"
        );
        reach = reach.max(d.dot(unit_axis).abs());
    }
    assert!((reach - (half + params.radius)).abs() < 1e-12);
    // Dumbbell: outside both balls, radius r_n in the middle of the neck.
    let params = DumbbellParams {
        center,
        axis,
        separation: 1.0,
        ..Default::default()
    };
    let c = params.separation / 2.0;
    let mesh = dumbbell(&params).unwrap();
    let mut neck = Vec::new();
    for p in mesh.positions() {
        let d = *p - center;
        for centre in [-c, c] {
            let distance = (d - centre * unit_axis).length();
            assert!(
                distance >= params.sphere_radius * (1.0 - 1e-12),
                "dumbbell inside a ball"
            );
        }
        let height = d.dot(unit_axis);
        if height.abs() < 0.1 {
            neck.push((d - height * unit_axis).length());
        }
    }
    assert!(!neck.is_empty());
    for radius in neck {
        assert!(
            (radius - params.neck_radius).abs() < 1e-5 * params.neck_radius,
            "neck radius {radius}"
        );
    }
    // Cube: on the box, 6 n² + 2 vertices and 12 n² triangles.
    let params = CubeParams {
        center,
        side: 2.0,
        subdivisions: 5,
    };
    let mesh = cube(&params).unwrap();
    assert_eq!(
        (mesh.vertex_count(), mesh.triangle_count()),
        (6 * 25 + 2, 12 * 25)
    );
    for p in mesh.positions() {
        let d = (*p - center).abs();
        assert!((d.max_element() - 1.0).abs() < 1e-15, "cube");
    }
    // Blob: the radius stays within R (1 ± amplitude), widened by the radial noise.
    let params = BumpyBlobParams {
        center,
        radial_noise: 0.5,
        ..Default::default()
    };
    let noise = params.radial_noise * params.target_edge * 1.1;
    for p in bumpy_blob(&params).unwrap().positions() {
        let relative = p.distance(center) / params.radius;
        assert!(
            relative >= (1.0 - params.bump_amplitude) * (1.0 - noise),
            "{relative}"
        );
        assert!(
            relative <= (1.0 + params.bump_amplitude) * (1.0 + noise),
            "{relative}"
        );
    }
}

/// Observed convergence orders of `volume(h)` for halving target edges: against `exact` when
/// given, else self-convergence `log2((V_h − V_{h/2}) / (V_{h/2} − V_{h/4}))`.
fn check_order(name: &str, volume: impl Fn(f64) -> f64, coarsest: f64, exact: Option<f64>) {
    let edges: Vec<f64> = (0..4).map(|k| coarsest / f64::from(1 << k)).collect();
    let volumes: Vec<f64> = edges.iter().map(|&h| volume(h)).collect();
    let errors: Vec<f64> = match exact {
        Some(exact) => volumes.iter().map(|v| (v - exact).abs()).collect(),
        None => volumes.windows(2).map(|w| (w[0] - w[1]).abs()).collect(),
    };
    for pair in errors.windows(2) {
        let order = (pair[0] / pair[1]).log2();
        assert!(
            (order - 2.0).abs() < 0.2,
            "{name}: order {order}, volumes {volumes:?}"
        );
    }
}

#[test]
fn volumes_converge_at_second_order() {
    let torus_volume = |h| {
        torus(&TorusParams {
            target_edge: h,
            ..Default::default()
        })
        .unwrap()
        .signed_volume()
    };
    check_order(
        "torus",
        torus_volume,
        0.1,
        Some(2.0 * PI * PI * 0.25 * 0.25 * 1.0),
    );
    let capsule_volume = |h| {
        capsule(&CapsuleParams {
            target_edge: h,
            ..Default::default()
        })
        .unwrap()
        .signed_volume()
    };
    check_order(
        "capsule",
        capsule_volume,
        0.1,
        Some(PI * 0.25 + 4.0 / 3.0 * PI * 0.125),
    );
    let ellipsoid_volume = |h| {
        ellipsoid(&EllipsoidParams {
            target_edge: h,
            ..Default::default()
        })
        .unwrap()
        .signed_volume()
    };
    check_order(
        "ellipsoid",
        ellipsoid_volume,
        0.1,
        Some(4.0 / 3.0 * PI * 1.0 * 0.75 * 0.5),
    );
    let dumbbell_volume = |h| {
        dumbbell(&DumbbellParams {
            target_edge: h,
            ..Default::default()
        })
        .unwrap()
        .signed_volume()
    };
    check_order("dumbbell", dumbbell_volume, 0.08, None);
}

#[test]
fn generators_are_deterministic() {
    let blob = BumpyBlobParams {
        radial_noise: 0.3,
        tangential_noise: 0.2,
        ..Default::default()
    };
    assert_eq!(bumpy_blob(&blob), bumpy_blob(&blob));
    assert_ne!(
        bumpy_blob(&blob).unwrap(),
        bumpy_blob(&BumpyBlobParams { seed: 2, ..blob }).unwrap()
    );
    let params = DumbbellParams::default();
    assert_eq!(dumbbell(&params), dumbbell(&params));
    let params = TorusParams::default();
    assert_eq!(torus(&params), torus(&params));
}

#[test]
fn bad_parameters_are_named() {
    let cases: Vec<(Result<TriMesh, GeneratorError>, &str)> = vec![
        (
            torus(&TorusParams {
                minor_radius: 2.0,
                ..Default::default()
            }),
            "minor_radius",
        ),
        (
            torus(&TorusParams {
                major_radius: -1.0,
                ..Default::default()
            }),
            "major_radius",
        ),
        (
            torus(&TorusParams {
                axis: DVec3::ZERO,
                ..Default::default()
            }),
            "axis",
        ),
        (
            torus(&TorusParams {
                target_edge: 1e-6,
                ..Default::default()
            }),
            "target_edge",
        ),
        (
            capsule(&CapsuleParams {
                cylinder_length: -0.1,
                ..Default::default()
            }),
            "cylinder_length",
        ),
        (
            capsule(&CapsuleParams {
                center: DVec3::new(f64::NAN, 0.0, 0.0),
                ..Default::default()
            }),
            "center",
        ),
        (
            dumbbell(&DumbbellParams {
                neck_radius: 0.3,
                ..Default::default()
            }),
            "neck_radius",
        ),
        (
            dumbbell(&DumbbellParams {
                neck_blend: 0.0,
                ..Default::default()
            }),
            "neck_blend",
        ),
        (
            dumbbell(&DumbbellParams {
                separation: f64::INFINITY,
                ..Default::default()
            }),
            "separation",
        ),
        (
            ellipsoid(&EllipsoidParams {
                semi_axes: DVec3::new(1.0, 0.0, 1.0),
                ..Default::default()
            }),
            "semi_axes.y",
        ),
        (
            cube(&CubeParams {
                subdivisions: 0,
                ..Default::default()
            }),
            "subdivisions",
        ),
        (
            cube(&CubeParams {
                side: 0.0,
                ..Default::default()
            }),
            "side",
        ),
        (
            bumpy_blob(&BumpyBlobParams {
                bump_amplitude: 1.0,
                ..Default::default()
            }),
            "bump_amplitude",
        ),
        (
            bumpy_blob(&BumpyBlobParams {
                tangential_noise: 0.5,
                ..Default::default()
            }),
            "tangential_noise",
        ),
        (
            bumpy_blob(&BumpyBlobParams {
                max_bump_frequency: 0.5,
                ..Default::default()
            }),
            "max_bump_frequency",
        ),
    ];
    for (result, expected) in cases {
        match result {
            Err(GeneratorError::InvalidParameter { name, .. }) => assert_eq!(name, expected),
            other => panic!("{expected}: {other:?}"),
        }
    }
}
