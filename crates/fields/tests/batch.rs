//! A batch of points at one time gets the same velocities, bit for bit, as the points one by
//! one, for every field and through every pointer the trait is forwarded through.

mod common;

use std::sync::Arc;

use common::{FieldCase, catalogue};
use glam::DVec3;
use meniscus_fields::VelocityField;

/// Points per field.
const SAMPLES: usize = 200;

fn bits(u: DVec3) -> [u64; 3] {
    u.to_array().map(f64::to_bits)
}

/// `field`'s batch at `points` and time `t` against its one-by-one velocities, with one slot
/// more in `out` than there are points (left as it was).
fn check_batch(name: &str, field: &dyn VelocityField, points: &[DVec3], t: f64) {
    let sentinel = DVec3::splat(-7.0);
    let mut out = vec![sentinel; points.len() + 1];
    field.velocities(points, t, &mut out);
    for (k, (&x, &u)) in points.iter().zip(&out).enumerate() {
        assert_eq!(
            bits(u),
            bits(field.velocity(x, t)),
            "{name}: point {k} at t = {t}"
        );
    }
    assert_eq!(
        bits(out[points.len()]),
        bits(sentinel),
        "{name}: wrote past the points"
    );
}

fn check(case: &FieldCase) {
    let points = case.region.points(0xBA7, SAMPLES);
    let field = case.field.as_ref();
    for t in [case.time, 0.0, 0.37, 1.9] {
        check_batch(case.name, field, &points, t);
        check_batch(case.name, &field, &points, t);
        check_batch(case.name, &Box::new(field), &points, t);
        check_batch(case.name, &Arc::new(field), &points, t);
    }
    // Fewer slots than points: only those are written.
    let mut short = [DVec3::ZERO; 3];
    field.velocities(&points, case.time, &mut short);
    for (k, u) in short.iter().enumerate() {
        assert_eq!(
            bits(*u),
            bits(field.velocity(points[k], case.time)),
            "{}",
            case.name
        );
    }
}

#[test]
fn batches_are_the_pointwise_velocities_bit_for_bit() {
    let cases = catalogue();
    assert!(cases.len() >= 11);
    for case in &cases {
        check(case);
    }
}
