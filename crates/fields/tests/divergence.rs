//! Every field is divergence-free, and every analytic Jacobian agrees with finite differences.
//!
//! Units: divergences and Jacobian entries are measured in the field's `U / L`
//! ([`meniscus_fields::FieldScale::rate`]), finite-difference steps in its `L`.

mod common;

use common::{FieldCase, catalogue, central_jacobian, fourth_order_divergence, max_abs};

/// Points per field.
const SAMPLES: usize = 1000;

/// Bound on `|div u|` in units of `U / L`.
const DIVERGENCE_TOLERANCE: f64 = 1e-8;

/// Step of the fourth-order divergence stencil, in units of `L`. Its truncation error is
/// `h⁴/30 · |∂⁵u|` ≈ 3e-14 U/L for fields whose derivatives scale as `U / Lⁿ`, and its rounding
/// error is about `(18/12) ε U / h` ≈ 3e-13 U/L: both far below the tolerance.
const DIVERGENCE_FD_STEP: f64 = 1e-3;

/// Step of the second-order Jacobian stencil, in units of `L`. Truncation, `h²/6 · |∂³u|`, is
/// about 1e-11 U/L where the field is C³. Rounding is about `ε |p| |∂u| / h`, where `|p|` is the
/// size of the coordinates the field works in: 1 for the analytic fields (measured maximum
/// 3e-10 U/L), up to ~460 noise-lattice units for the noise fields, whose lattices are offset
/// by hundreds of cells (measured maximum 6e-8 U/L). Noise and grid fields are only piecewise
/// C³: a stencil straddling a lattice plane (probability about 6h per point, axis and octave)
/// is off by up to `h/2 · |[∂²u]|`, below the tolerance for jumps up to 200 U/L² (a quintic fade
/// has third derivatives of order 60). A wrong analytic formula is off by O(1) U/L.
const JACOBIAN_FD_STEP: f64 = 1e-6;

/// Bound on `max |J − J_fd|` in units of `U / L`.
const JACOBIAN_TOLERANCE: f64 = 1e-4;

/// Checks one field: the trace of the analytic Jacobian, the fourth-order finite-difference
/// divergence where the field is smooth, and the Jacobian against central differences.
fn check(case: &FieldCase) {
    let field = case.field.as_ref();
    let scale = field.scale();
    let rate = scale.rate();
    let points = case.region.points(0xD1F, SAMPLES);
    let mut worst_trace = 0.0f64;
    let mut worst_fd_divergence = 0.0f64;
    let mut worst_jacobian = 0.0f64;
    for &x in &points {
        let analytic = field.jacobian(x, case.time);
        let fd = central_jacobian(field, x, case.time, JACOBIAN_FD_STEP * scale.length());
        let divergence = match analytic {
            Some(j) => {
                worst_jacobian = worst_jacobian.max(max_abs(j - fd) / rate);
                j.x_axis.x + j.y_axis.y + j.z_axis.z
            }
            None => {
                fourth_order_divergence(field, x, case.time, DIVERGENCE_FD_STEP * scale.length())
            }
        };
        worst_trace = worst_trace.max(divergence.abs() / rate);
        if case.smooth {
            let d =
                fourth_order_divergence(field, x, case.time, DIVERGENCE_FD_STEP * scale.length());
            worst_fd_divergence = worst_fd_divergence.max(d.abs() / rate);
        }
    }
    assert!(
        worst_trace <= DIVERGENCE_TOLERANCE,
        "{}: divergence {worst_trace:e} U/L",
        case.name
    );
    assert!(
        worst_fd_divergence <= DIVERGENCE_TOLERANCE,
        "{}: finite-difference divergence {worst_fd_divergence:e} U/L",
        case.name
    );
    assert!(
        worst_jacobian <= JACOBIAN_TOLERANCE,
        "{}: Jacobian differs from finite differences by {worst_jacobian:e} U/L",
        case.name
    );
}

#[test]
fn every_field_is_divergence_free_and_its_jacobian_matches_finite_differences() {
    let cases = catalogue();
    assert!(cases.len() >= 11);
    for case in &cases {
        assert!(
            case.field
                .jacobian(glam::DVec3::splat(0.5), case.time)
                .is_some(),
            "{} should provide an analytic Jacobian",
            case.name
        );
        check(case);
    }
}
