//! The polyhedral volume and area of the geodesic sphere converge to the ball's at second
//! order in the edge length: measured over four refinements (frequency 4 → 64, each halving
//! the edges), every observed order must lie within 0.2 of 2.

use std::f64::consts::PI;

use glam::DVec3;
use meniscus_mesh::generators::icosphere;

/// Observed orders `log(e_k / e_{k+1}) / log(h_k / h_{k+1})` of the relative errors `e` of
/// `measure` against `exact`, over meshes of mean edge `h`, must lie within `tolerance` of
/// `order`.
fn check(
    name: &str,
    measure: fn(&meniscus_mesh::TriMesh) -> f64,
    exact: f64,
    order: f64,
    tolerance: f64,
) {
    let (center, radius) = (DVec3::new(0.35, -0.2, 0.1), 0.7);
    let samples: Vec<(f64, f64)> = [4u32, 8, 16, 32, 64]
        .iter()
        .map(|&f| {
            let sphere = icosphere(center, radius, f);
            (
                (measure(&sphere) - exact).abs() / exact,
                sphere.mean_edge_length(),
            )
        })
        .collect();
    for pair in samples.windows(2) {
        let [(coarse_error, coarse_edge), (fine_error, fine_edge)] = [pair[0], pair[1]];
        let observed = (coarse_error / fine_error).ln() / (coarse_edge / fine_edge).ln();
        assert!(
            (observed - order).abs() < tolerance,
            "{name}: observed order {observed} ({samples:?})"
        );
    }
}

#[test]
fn sphere_volume_and_area_converge_at_second_order() {
    let radius: f64 = 0.7;
    check(
        "volume",
        |m| m.signed_volume(),
        4.0 / 3.0 * PI * radius.powi(3),
        2.0,
        0.2,
    );
    check("area", |m| m.area(), 4.0 * PI * radius * radius, 2.0, 0.2);
}
