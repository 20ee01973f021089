//! The curvature-adaptive sizing field of the sampling: its value on a sphere, its clamps,
//! its grading and the density it hands to the CVT.

use glam::DVec3;
use meniscus_mesh::generators::{EllipsoidParams, ellipsoid, icosphere};
use meniscus_mesh::{Adjacency, TriMesh};
use meniscus_pipeline::{
    CurvatureSizing, EdgeBounds, EdgeMetric, Samples, Sizing, adaptive_samples,
};

fn sample(mesh: &TriMesh, reference: f64, sizing: CurvatureSizing) -> Samples {
    adaptive_samples(
        mesh,
        reference,
        &Sizing::Curvature(sizing),
        EdgeBounds::default(),
        EdgeMetric::Euclidean,
    )
    .expect("sample")
}

/// The chord estimate `2 |n·e| / |e|²` is the exact curvature of a sphere through the vertex
/// along the edge when `n` is the sphere's normal. The area-weighted normal of an icosphere
/// tilts by a fraction of a degree, which moves the estimate by about `2 R sin θ / |e|` (here
/// `R / |e|` is about 11) and the largest of a vertex's edges is kept: the target comes out
/// a few percent short of `angle × R` (measured: median 4.5 %, worst 7.6 %; 3.0 % and 6.7 %
/// at twice the resolution), on the safe side.
#[test]
fn target_on_a_sphere_is_the_angle_times_the_radius() {
    let radius = 2.0;
    let mesh = icosphere(DVec3::new(0.3, -0.1, 0.2), radius, 12);
    let angle = 0.3;
    let samples = sample(
        &mesh,
        10.0,
        CurvatureSizing {
            angle_per_edge: angle,
            min_factor: 0.001,
            gradation: 100.0,
        },
    );
    let mut errors: Vec<f64> = samples
        .sizes
        .lengths()
        .iter()
        .map(|&h| (h - angle * radius).abs() / (angle * radius))
        .collect();
    errors.sort_by(f64::total_cmp);
    let (median, worst) = (errors[errors.len() / 2], errors[errors.len() - 1]);
    assert!(
        median < 0.06 && worst < 0.1,
        "median {median}, worst {worst}"
    );
}

/// Where the curvature asks for less than the shortest allowed target, or more than the
/// reference, the clamps hold; a sphere flat on the reference scale keeps the reference and
/// is sampled exactly as uniform sizing samples it.
#[test]
fn targets_are_clamped_to_the_allowed_range() {
    let mesh = icosphere(DVec3::ZERO, 1.0, 8);
    let reference = mesh.mean_edge_length();
    let tight = sample(
        &mesh,
        reference,
        CurvatureSizing {
            angle_per_edge: 1e-6,
            min_factor: 0.25,
            gradation: 0.3,
        },
    );
    assert!(tight.sizes.lengths().iter().all(|&h| h == 0.25 * reference));
    assert_eq!(tight.report.min_size_factor, 0.25);
    let loose = sample(&mesh, reference, CurvatureSizing::default());
    assert!(loose.sizes.is_uniform());
    let uniform = adaptive_samples(
        &mesh,
        reference,
        &Sizing::Uniform,
        EdgeBounds::default(),
        EdgeMetric::Euclidean,
    )
    .expect("sample");
    assert_eq!(loose.seeds, uniform.seeds);
}

/// On a thin ellipsoid (tips of curvature radius 0.01 against a reference of 0.05) the field
/// is refined at the tips, stays within its clamps, grows at most `gradation` per unit of
/// length along every edge, and the density is `(reference / h)⁴`.
#[test]
fn graded_field_on_a_thin_ellipsoid() {
    let mesh = ellipsoid(&EllipsoidParams {
        center: DVec3::ZERO,
        semi_axes: DVec3::new(1.0, 0.1, 0.1),
        target_edge: 0.05,
    })
    .expect("ellipsoid");
    let reference = 0.05;
    let sizing = CurvatureSizing {
        angle_per_edge: 0.35,
        min_factor: 0.2,
        gradation: 0.3,
    };
    let samples = sample(&mesh, reference, sizing);
    let h = samples.sizes.lengths();
    let positions = mesh.positions();
    let adjacency = Adjacency::try_new(&mesh).expect("adjacency");
    for &[a, b] in adjacency.edges() {
        let (a, b) = (a as usize, b as usize);
        let allowed = sizing.gradation * positions[a].distance(positions[b]);
        assert!(
            (h[a] - h[b]).abs() <= allowed * (1.0 + 1e-12),
            "edge ({a}, {b}): {} and {}",
            h[a],
            h[b]
        );
    }
    assert!(
        h.iter()
            .all(|&x| (0.2 * reference..=reference).contains(&x))
    );
    // The tips (|x| near 1) bend with radius 0.01: they get the shortest target.
    let tip = (0..positions.len())
        .max_by(|&a, &b| positions[a].x.total_cmp(&positions[b].x))
        .expect("vertices");
    assert_eq!(h[tip], 0.2 * reference);
    // Along the middle the section's radius is 0.1: the target is about 0.035.
    let middle = (0..positions.len())
        .min_by(|&a, &b| positions[a].x.abs().total_cmp(&positions[b].x.abs()))
        .expect("vertices");
    assert!((h[middle] - 0.035).abs() < 0.002, "middle: {}", h[middle]);
    assert!(samples.report.long_edges > 0);
    for (rho, &x) in samples.sizes.density().iter().zip(h) {
        assert_eq!(*rho, (reference / x).powi(4));
    }
}

/// Parameters out of range are named.
#[test]
fn invalid_parameters_are_named() {
    let check = |sizing: CurvatureSizing, field: &str| {
        assert_eq!(Sizing::Curvature(sizing).invalid_field(), Some(field));
    };
    let good = CurvatureSizing::default();
    assert_eq!(Sizing::Curvature(good).invalid_field(), None);
    check(
        CurvatureSizing {
            angle_per_edge: 0.0,
            ..good
        },
        "angle_per_edge",
    );
    check(
        CurvatureSizing {
            min_factor: 1.5,
            ..good
        },
        "min_factor",
    );
    check(
        CurvatureSizing {
            gradation: f64::NAN,
            ..good
        },
        "gradation",
    );
}

/// The lifted metric with scale `s = 2R` on a sphere of radius `R`: the unit normals are
/// nearly radial, so `|Δn| ≈ |Δx| / R` and every edge is about `√5` times longer than in
/// space (the shortest edge is more than half the longest). With the band's top just above
/// the longest edge, the Euclidean sampling splits nothing and the lifted one every edge
/// (none when the lifting is capped hard); at scale 0 the lifted sampling is the Euclidean
/// one.
#[test]
fn lifted_edges_across_a_bend_are_longer() {
    let radius = 0.5;
    let mesh = icosphere(DVec3::new(0.1, 0.2, 0.3), radius, 10);
    let adjacency = Adjacency::try_new(&mesh).expect("adjacency");
    let p = mesh.positions();
    let lengths: Vec<f64> = adjacency
        .edges()
        .iter()
        .map(|&[a, b]| p[a as usize].distance(p[b as usize]))
        .collect();
    let longest = lengths.iter().copied().fold(0.0, f64::max);
    let shortest = lengths.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(shortest > 0.5 * longest, "{shortest} against {longest}");
    let reference = mesh.mean_edge_length();
    let bounds = EdgeBounds {
        min_factor: 0.0,
        max_factor: 1.001 * longest / reference,
        ..EdgeBounds::default()
    };
    let draw = |metric| {
        adaptive_samples(&mesh, reference, &Sizing::Uniform, bounds, metric).expect("sample")
    };
    let euclidean = draw(EdgeMetric::Euclidean);
    assert_eq!(euclidean.report.long_edges, 0);
    let lifted = draw(EdgeMetric::Lifted {
        scale: 2.0 * radius,
        max_scaled_curvature: None,
    });
    assert_eq!(lifted.report.long_edges, lengths.len());
    assert_eq!(lifted.seeds.len(), p.len() + lengths.len());
    // Capped at s·κ = 0.01 the lifting all but vanishes on the sphere: nothing is split.
    let capped = draw(EdgeMetric::Lifted {
        scale: 2.0 * radius,
        max_scaled_curvature: Some(0.01),
    });
    assert_eq!(capped.report.long_edges, 0);
    assert_eq!(
        draw(EdgeMetric::Lifted {
            scale: 0.0,
            max_scaled_curvature: None
        }),
        euclidean
    );
}

/// The spatial floor of the lifted metric: with a lifting so strong that every edge of a
/// sphere is far too long in the lifted space, the sampling splits every edge when the
/// floor is 0, and splits none (collapsing a matching instead) when the floor is above the
/// longest edge in space. The Euclidean metric ignores the floor.
#[test]
fn lifted_edges_short_in_space_collapse_whatever_their_normals() {
    let radius = 0.5;
    let mesh = icosphere(DVec3::ZERO, radius, 6);
    let p = mesh.positions();
    let adjacency = Adjacency::try_new(&mesh).expect("adjacency");
    let edges = adjacency.edges().len();
    let longest = adjacency
        .edges()
        .iter()
        .map(|&[a, b]| p[a as usize].distance(p[b as usize]))
        .fold(0.0, f64::max);
    let reference = mesh.mean_edge_length();
    let draw = |floor: f64, metric| {
        let bounds = EdgeBounds {
            min_factor: 0.5,
            max_factor: 1.5,
            lifted_spatial_min_factor: floor,
        };
        adaptive_samples(&mesh, reference, &Sizing::Uniform, bounds, metric).expect("sample")
    };
    let strong = EdgeMetric::Lifted {
        scale: 100.0 * radius,
        max_scaled_curvature: None,
    };
    let unfloored = draw(0.0, strong);
    assert_eq!(unfloored.report.long_edges, edges);
    assert_eq!(unfloored.report.short_edges, 0);
    let floored = draw(1.01 * longest / reference, strong);
    assert_eq!(floored.report.long_edges, 0);
    assert_eq!(floored.report.short_edges, edges);
    assert!(floored.report.collapsed_edges > 0);
    assert!(floored.seeds.len() < p.len());
    assert_eq!(
        draw(1.01 * longest / reference, EdgeMetric::Euclidean),
        draw(0.0, EdgeMetric::Euclidean)
    );
}
