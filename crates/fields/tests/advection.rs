//! Parallel advection: bit-identical for any thread count and equal to the sequential steps;
//! non-finite velocities are reported with the offending point, and the input is untouched.

mod common;

use common::random_points;
use glam::DVec3;
use meniscus_fields::{
    AdvectionError, CurlNoiseConfig, CurlNoiseField, EnrightField, Integrator, MacGridField,
    UniformTranslationConfig, UniformTranslationField, VelocityField, advect, advect_into,
};

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool")
}

fn bits(points: &[DVec3]) -> Vec<[u64; 3]> {
    points
        .iter()
        .map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()])
        .collect()
}

/// One determinism case: a field, an integrator, a step.
struct DeterminismCase {
    name: &'static str,
    field: Box<dyn VelocityField>,
    integrator: Integrator,
    dt: f64,
    points: usize,
}

/// Five steps of `points` points in a 1-thread and a 2-thread pool, and sequentially with
/// `Integrator::step`: the three results must agree bit for bit.
fn check_deterministic(case: &DeterminismCase) {
    let start = random_points(0xABC, case.points, DVec3::ZERO, DVec3::ONE);
    let run = |threads: usize| {
        pool(threads).install(|| {
            let mut points = start.clone();
            for n in 0..5 {
                advect(
                    &mut points,
                    case.field.as_ref(),
                    case.integrator,
                    n as f64 * case.dt,
                    case.dt,
                )
                .expect("finite");
            }
            points
        })
    };
    let one = run(1);
    let two = run(2);
    let mut sequential = start.clone();
    for n in 0..5 {
        for p in &mut sequential {
            *p = case
                .integrator
                .step(case.field.as_ref(), *p, n as f64 * case.dt, case.dt);
        }
    }
    assert_ne!(bits(&one), bits(&start), "{}: nothing moved", case.name);
    assert_eq!(bits(&one), bits(&two), "{}: 1 vs 2 threads", case.name);
    assert_eq!(
        bits(&one),
        bits(&sequential),
        "{}: parallel vs sequential",
        case.name
    );
}

#[test]
fn advection_is_bit_identical_for_any_thread_count() {
    let enright = EnrightField::default();
    let grid = pool(2)
        .install(|| MacGridField::sample(common::unit_grid(16), &enright, 0.2).expect("finite"));
    let grid_one_thread = pool(1)
        .install(|| MacGridField::sample(common::unit_grid(16), &enright, 0.2).expect("finite"));
    for component in meniscus_fields::FaceComponent::ALL {
        let a: Vec<u64> = grid
            .face_values(component)
            .iter()
            .map(|v| v.to_bits())
            .collect();
        let b: Vec<u64> = grid_one_thread
            .face_values(component)
            .iter()
            .map(|v| v.to_bits())
            .collect();
        assert_eq!(a, b, "MAC sampling differs between 1 and 2 threads");
    }
    let cases = [
        DeterminismCase {
            name: "enright rk4",
            field: Box::new(enright),
            integrator: Integrator::Rk4,
            dt: 0.01,
            points: 10_000,
        },
        DeterminismCase {
            name: "curl noise ssp-rk3",
            field: Box::new(CurlNoiseField::try_new(CurlNoiseConfig::default()).expect("valid")),
            integrator: Integrator::SspRk3,
            dt: 0.02,
            // Fewer: noise is costly in debug builds.
            points: 2_000,
        },
        DeterminismCase {
            name: "mac grid midpoint",
            field: Box::new(grid),
            integrator: Integrator::Midpoint,
            dt: 0.01,
            points: 10_000,
        },
    ];
    for case in &cases {
        check_deterministic(case);
    }
}

/// A field that is NaN (or infinite) in part of space or of time, to test error reporting.
struct Poisoned {
    /// Points with x above this get a non-finite velocity.
    x_above: f64,
    /// Times above this give a non-finite velocity everywhere.
    t_above: f64,
    value: f64,
}

impl VelocityField for Poisoned {
    fn velocity(&self, x: DVec3, t: f64) -> DVec3 {
        if x.x > self.x_above || t > self.t_above {
            DVec3::new(0.0, self.value, 0.0)
        } else {
            DVec3::new(0.1, 0.0, 0.0)
        }
    }
    fn scale(&self) -> meniscus_fields::FieldScale {
        meniscus_fields::FieldScale::try_new(0.1, 1.0).expect("valid scale")
    }
}

/// One poisoned run and the error it must give.
struct PoisonCase {
    name: &'static str,
    field: Poisoned,
    integrator: Integrator,
    dt: f64,
    expected_index: usize,
    expected_failures: usize,
}

fn check_poisoned(case: &PoisonCase) {
    // Points 3 and 7 start beyond x = 0.9; point 1 starts just below and moves 0.005 to
    // the right by the midpoint stage, so only multi-stage schemes see poison there.
    let mut points: Vec<DVec3> = (0..10)
        .map(|i| DVec3::new(0.05 * i as f64, 0.0, 0.0))
        .collect();
    points[1].x = 0.899;
    points[3].x = 0.95;
    points[7].x = 0.99;
    let before = bits(&points);
    let error =
        advect(&mut points, &case.field, case.integrator, 0.0, case.dt).expect_err(case.name);
    match &error {
        AdvectionError::NonFinitePosition {
            index,
            start,
            failures,
        } => {
            assert_eq!(*index, case.expected_index, "{}", case.name);
            assert_eq!(*start, points[case.expected_index], "{}", case.name);
            assert_eq!(*failures, case.expected_failures, "{}", case.name);
        }
        other => panic!("{}: {other:?}", case.name),
    }
    assert!(
        error
            .to_string()
            .contains(&format!("point {}", case.expected_index))
    );
    assert_eq!(
        bits(&points),
        before,
        "{}: points changed on error",
        case.name
    );
}

#[test]
fn non_finite_velocities_are_reported_with_the_point_and_leave_the_points_unchanged() {
    let cases = [
        PoisonCase {
            name: "NaN where x > 0.9, euler",
            field: Poisoned {
                x_above: 0.9,
                t_above: f64::INFINITY,
                value: f64::NAN,
            },
            integrator: Integrator::ForwardEuler,
            dt: 0.1,
            expected_index: 3,
            expected_failures: 2,
        },
        PoisonCase {
            name: "infinity where x > 0.9, rk4",
            field: Poisoned {
                x_above: 0.9,
                t_above: f64::INFINITY,
                value: f64::INFINITY,
            },
            integrator: Integrator::Rk4,
            dt: 0.1,
            expected_index: 1,
            expected_failures: 3,
        },
        PoisonCase {
            // Only the later stages (t > dt/4) see the NaN: every point fails.
            name: "NaN at the intermediate stages only, ssp-rk3",
            field: Poisoned {
                x_above: f64::INFINITY,
                t_above: 0.025,
                value: f64::NAN,
            },
            integrator: Integrator::SspRk3,
            dt: 0.1,
            expected_index: 0,
            expected_failures: 10,
        },
        PoisonCase {
            name: "NaN where x > 0.9, midpoint: point 1 fails at its second stage",
            field: Poisoned {
                x_above: 0.9,
                t_above: f64::INFINITY,
                value: f64::NAN,
            },
            integrator: Integrator::Midpoint,
            dt: 0.1,
            expected_index: 1,
            expected_failures: 3,
        },
    ];
    for case in &cases {
        check_poisoned(case);
    }
}

#[test]
fn bad_arguments_are_rejected() {
    let field = UniformTranslationField::try_new(UniformTranslationConfig { velocity: DVec3::X })
        .expect("valid");
    let mut points = vec![DVec3::ZERO; 4];
    assert_eq!(
        advect(&mut points, &field, Integrator::Rk4, 0.0, f64::NAN)
            .map_err(|e| matches!(e, AdvectionError::NonFiniteTime { .. })),
        Err(true)
    );
    let mut short = vec![DVec3::ZERO; 3];
    assert_eq!(
        advect_into(&points, &mut short, &field, Integrator::Rk4, 0.0, 0.1),
        Err(AdvectionError::LengthMismatch {
            source_len: 4,
            destination_len: 3
        })
    );
    // A uniform translation is integrated exactly (to rounding) by every scheme.
    for integrator in [
        Integrator::ForwardEuler,
        Integrator::Midpoint,
        Integrator::SspRk3,
        Integrator::Rk4,
    ] {
        let mut moved = vec![DVec3::new(0.25, 0.5, 0.75)];
        advect(&mut moved, &field, integrator, 1.0, 0.125).expect("finite");
        assert!(
            (moved[0] - DVec3::new(0.375, 0.5, 0.75)).length() <= 1e-15,
            "{integrator:?}"
        );
    }
}
