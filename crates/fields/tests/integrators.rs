//! Integrator accuracy: measured convergence orders on the rigid rotation (exact solution) and
//! on the time-dependent Enright field (fine-step reference), and Enright's reversibility.

mod common;

use glam::DVec3;
use meniscus_fields::{
    EnrightField, Integrator, RigidRotationConfig, RigidRotationField, VelocityField, advect,
};
use meniscus_mesh::generators::icosphere;

/// A measured order must be within this of the nominal one.
const ORDER_TOLERANCE: f64 = 0.2;

/// Integrates every point from `t0` over `steps` steps of `dt` (times `t0 + n dt`, not a running
/// sum, so that rounding does not drift the clock).
fn integrate(
    field: &dyn VelocityField,
    integrator: Integrator,
    points: &[DVec3],
    t0: f64,
    dt: f64,
    steps: usize,
) -> Vec<DVec3> {
    let mut moved = points.to_vec();
    for n in 0..steps {
        advect(&mut moved, field, integrator, t0 + n as f64 * dt, dt).expect("finite field");
    }
    moved
}

fn max_distance(a: &[DVec3], b: &[DVec3]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| p.distance(*q))
        .fold(0.0, f64::max)
}

/// `log2(e_k / e_{k+1})` for errors measured at successively halved steps.
fn orders(errors: &[f64]) -> Vec<f64> {
    errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect()
}

/// One convergence case: the integrator, the coarsest number of steps over the interval (then
/// doubled three times), chosen so that the coarsest step is already asymptotic and the finest
/// error stays far above rounding.
struct OrderCase {
    integrator: Integrator,
    coarsest_steps: usize,
}

const ORDER_CASES: [OrderCase; 4] = [
    OrderCase {
        integrator: Integrator::ForwardEuler,
        coarsest_steps: 400,
    },
    OrderCase {
        integrator: Integrator::Midpoint,
        coarsest_steps: 40,
    },
    OrderCase {
        integrator: Integrator::SspRk3,
        coarsest_steps: 20,
    },
    OrderCase {
        integrator: Integrator::Rk4,
        coarsest_steps: 20,
    },
];

/// Checks that the errors `error(steps)` at `first_steps` and three halvings of the step fall
/// at the integrator's order.
fn check_order(label: &str, case: &OrderCase, first_steps: usize, error: impl Fn(usize) -> f64) {
    let errors: Vec<f64> = (0..4).map(|k| error(first_steps << k)).collect();
    let nominal = f64::from(case.integrator.order());
    for order in orders(&errors) {
        assert!(
            (order - nominal).abs() <= ORDER_TOLERANCE,
            "{label}, {:?}: measured order {order:.3} (errors {errors:?}), expected {nominal}",
            case.integrator
        );
    }
}

#[test]
fn integrators_converge_at_their_order_on_a_full_rigid_rotation() {
    // One turn per unit time about a skew axis: after T = 1 every point is back.
    let rotation = RigidRotationField::try_new(RigidRotationConfig {
        centre: DVec3::new(0.5, 0.4, 0.6),
        axis: DVec3::new(1.0, 1.0, 1.0),
        angular_velocity: 2.0 * std::f64::consts::PI,
    })
    .expect("valid rotation");
    let start = vec![DVec3::new(0.8, 0.3, 0.5), DVec3::new(0.2, 0.9, 0.1)];
    for case in &ORDER_CASES {
        check_order("rotation", case, case.coarsest_steps, |steps| {
            let end = integrate(
                &rotation,
                case.integrator,
                &start,
                0.0,
                1.0 / steps as f64,
                steps,
            );
            // The exact map over one turn is the identity.
            max_distance(&end, &start)
        });
    }
}

#[test]
fn integrators_converge_at_their_order_in_the_time_dependent_enright_field() {
    // The stages' times matter here: g(t) = cos(πt/3) changes over the interval.
    let enright = EnrightField::default();
    let start = vec![DVec3::new(0.35, 0.5, 0.35), DVec3::new(0.3, 0.25, 0.45)];
    let t0 = 0.1;
    let duration = 0.6;
    // Enright's gradients (≈ 4πU) are larger than the rotation's: start one halving finer.
    let refinement = 2;
    let reference_steps = 8 * refinement * (ORDER_CASES[0].coarsest_steps << 3);
    let reference = integrate(
        &enright,
        Integrator::Rk4,
        &start,
        t0,
        duration / reference_steps as f64,
        reference_steps,
    );
    for case in &ORDER_CASES {
        check_order("enright", case, refinement * case.coarsest_steps, |steps| {
            let dt = duration / steps as f64;
            max_distance(
                &integrate(&enright, case.integrator, &start, t0, dt, steps),
                &reference,
            )
        });
    }
}

/// Enright's test (cosine modulation, T = 3): a sphere of radius 0.15 at (0.35, 0.35, 0.35)
/// (642 vertices) advected with RK4, dt = 0.01.
///
/// The bound. RK4's global error over a fixed time is `C dt⁴` once dt is asymptotic; the test
/// measures it over the forward half (t = 0 to 1.5, against a reference at dt/4) and checks the
/// order. Over the full period the exact map is the identity, so the return distance is pure
/// integration error, and it is smaller than `C dt⁴`: the second half is the time reversal of
/// the first (`g(T − t) = −g(t)`), and for a method of even order the leading error terms of a
/// step and of its reversal are equal and cancel over the round trip, leaving `O(dt⁵)`
/// (measured order ≈ 5). The test requires order at least 4 − 0.2, the fourth-order
/// extrapolation from dt = 0.02 to bound the dt = 0.01 return, the return to be below the
/// forward-half error `C dt⁴` at the same step, and an absolute bound of 1e-6 radii. Measured
/// when written: forward-half errors 3.9e-5 and 2.5e-6 radii at dt = 0.02 and 0.01 (order 3.98,
/// `C` ≈ 250 radii), returns 1.5e-4, 4.9e-6, 1.5e-7 radii at dt = 0.04, 0.02, 0.01 (orders
/// 4.98, 5.00; the extrapolation gives 3.0e-7).
#[test]
fn enright_rk4_returns_every_point_after_a_full_period() {
    let enright = EnrightField::default();
    let radius = 0.15;
    let sphere = icosphere(DVec3::splat(0.35), radius, 8);
    let start = sphere.positions().to_vec();
    let period = enright.period();

    // Forward half: global error at t = T/2 for dt = 0.02 and 0.01 against dt = 0.0025.
    let half = 0.5 * period;
    let reference = integrate(&enright, Integrator::Rk4, &start, 0.0, half / 600.0, 600);
    let forward: Vec<f64> = [75usize, 150]
        .iter()
        .map(|&steps| {
            let end = integrate(
                &enright,
                Integrator::Rk4,
                &start,
                0.0,
                half / steps as f64,
                steps,
            );
            max_distance(&end, &reference) / radius
        })
        .collect();
    let forward_order = (forward[0] / forward[1]).log2();
    assert!(
        (forward_order - 4.0).abs() <= ORDER_TOLERANCE,
        "forward-half errors {forward:?} fall at order {forward_order}, not 4"
    );

    // Full period: return distance relative to the radius, at dt = 0.04, 0.02, 0.01.
    let returns: Vec<f64> = [75usize, 150, 300]
        .iter()
        .map(|&steps| {
            let end = integrate(
                &enright,
                Integrator::Rk4,
                &start,
                0.0,
                period / steps as f64,
                steps,
            );
            max_distance(&end, &start) / radius
        })
        .collect();
    for order in orders(&returns) {
        assert!(
            order >= 4.0 - ORDER_TOLERANCE,
            "return distances {returns:?} fall at order {order}, below 4"
        );
    }
    let constant = returns[1] / 0.02f64.powi(4);
    let extrapolated = constant * 0.01f64.powi(4);
    assert!(
        returns[2] <= extrapolated,
        "return distance {:e} radii exceeds the fourth-order extrapolation {extrapolated:e}",
        returns[2]
    );
    assert!(returns[2] <= 1e-6, "return distance {:e} radii", returns[2]);
    // The round trip is more accurate than the forward half at the same step (the
    // cancellation above): the return is bounded by C dt⁴.
    assert!(
        returns[2] < forward[1],
        "{returns:?} vs forward {forward:?}"
    );
}
