//! The serde form of fields and integrators: RON round trips, the documented spellings,
//! rejection of unknown fields, and typed errors for out-of-range parameters.

mod common;

use common::random_points;
use glam::DVec3;
use meniscus_fields::{
    BallRamp, CurlNoiseConfig, ElTopoCurlNoiseConfig, EnrightConfig, EnrightModulation,
    FieldConfigError, FieldSpec, Integrator, MacGridGeometry, RigidRotationConfig,
    SampledMacGridConfig, StrainConfig, UniformTranslationConfig, VelocityField,
};

fn every_spec() -> Vec<FieldSpec> {
    vec![
        FieldSpec::Enright(EnrightConfig::default()),
        FieldSpec::Enright(EnrightConfig {
            period: 2.0,
            modulation: EnrightModulation::ElTopoSine,
        }),
        FieldSpec::ElTopoCurlNoise(ElTopoCurlNoiseConfig { noise_seed: 3 }),
        FieldSpec::CurlNoise(CurlNoiseConfig {
            ramp: Some(BallRamp {
                centre: DVec3::splat(0.5),
                inner_radius: 0.1,
                outer_radius: 0.4,
            }),
            ..CurlNoiseConfig::default()
        }),
        FieldSpec::RigidRotation(RigidRotationConfig::default()),
        FieldSpec::Strain(StrainConfig::merge()),
        FieldSpec::Strain(StrainConfig::split()),
        FieldSpec::UniformTranslation(UniformTranslationConfig {
            velocity: DVec3::new(0.1, 0.2, -0.3),
        }),
        FieldSpec::SampledMacGrid(SampledMacGridConfig {
            source: Box::new(FieldSpec::Enright(EnrightConfig::default())),
            grid: MacGridGeometry::try_new(DVec3::ZERO, 0.125, [8, 8, 8]).expect("valid"),
            sample_time: 0.5,
        }),
    ]
}

/// Velocities of two fields at the same points must agree bit for bit.
fn same_field(a: &dyn VelocityField, b: &dyn VelocityField, label: &str) {
    for x in random_points(5, 50, DVec3::ZERO, DVec3::ONE) {
        let (u, v) = (a.velocity(x, 0.3), b.velocity(x, 0.3));
        assert_eq!(
            [u.x.to_bits(), u.y.to_bits(), u.z.to_bits()],
            [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()],
            "{label} at {x}"
        );
    }
}

#[test]
fn every_spec_survives_a_ron_round_trip_and_builds_the_same_field() {
    for spec in every_spec() {
        let text = ron::to_string(&spec).expect("serialise");
        let back: FieldSpec = ron::from_str(&text).expect(&text);
        assert_eq!(back, spec, "{text}");
        let a = spec.build().expect("valid spec");
        let b = back.build().expect("valid spec");
        same_field(a.as_ref(), b.as_ref(), &text);
    }
}

/// A hand-written RON text and the spec it must mean.
struct ParseCase {
    text: &'static str,
    expected: FieldSpec,
}

fn check_parse(case: &ParseCase) {
    let parsed: FieldSpec =
        ron::from_str(case.text).unwrap_or_else(|e| panic!("{}: {e}", case.text));
    assert_eq!(parsed, case.expected, "{}", case.text);
}

#[test]
fn the_documented_spellings_parse() {
    let cases = [
        ParseCase {
            text: "Enright(())",
            expected: FieldSpec::Enright(EnrightConfig::default()),
        },
        ParseCase {
            text: "Enright(EnrightConfig(period: 3.0, modulation: ElTopoSine))",
            expected: FieldSpec::Enright(EnrightConfig {
                period: 3.0,
                modulation: EnrightModulation::ElTopoSine,
            }),
        },
        ParseCase {
            text: "#![enable(unwrap_variant_newtypes)] Strain(direction: Split)",
            expected: FieldSpec::Strain(StrainConfig::split()),
        },
        ParseCase {
            text: "ElTopoCurlNoise(())",
            expected: FieldSpec::ElTopoCurlNoise(ElTopoCurlNoiseConfig::default()),
        },
        ParseCase {
            text: "CurlNoise((octaves: 2, ramp: Some((centre: (0.5, 0.5, 0.5), inner_radius: 0.2, \
                   outer_radius: 0.4))))",
            expected: FieldSpec::CurlNoise(CurlNoiseConfig {
                octaves: 2,
                ramp: Some(BallRamp {
                    centre: DVec3::splat(0.5),
                    inner_radius: 0.2,
                    outer_radius: 0.4,
                }),
                ..CurlNoiseConfig::default()
            }),
        },
        ParseCase {
            text: "SampledMacGrid((source: RigidRotation(()), grid: (origin: (0.0, 0.0, 0.0), \
                   spacing: 0.25, dims: (4, 4, 4))))",
            expected: FieldSpec::SampledMacGrid(SampledMacGridConfig {
                source: Box::new(FieldSpec::RigidRotation(RigidRotationConfig::default())),
                grid: MacGridGeometry::try_new(DVec3::ZERO, 0.25, [4, 4, 4]).expect("valid"),
                sample_time: 0.0,
            }),
        },
    ];
    for case in &cases {
        check_parse(case);
    }
    let integrators: Vec<Integrator> =
        ron::from_str("[ForwardEuler, Midpoint, SspRk3, Rk4]").expect("integrators");
    assert_eq!(
        integrators.iter().map(|i| i.order()).collect::<Vec<_>>(),
        [1, 2, 3, 4]
    );
}

#[test]
fn unknown_fields_and_invalid_grids_are_rejected_when_read() {
    for (text, needle) in [
        ("Enright((perod: 3.0))", "perod"),
        ("Strain((direction: Merge, speed: 2.0))", "speed"),
        ("Vortex(())", "Vortex"),
        (
            "SampledMacGrid((source: Enright(()), grid: (origin: (0.0, 0.0, 0.0), spacing: 0.0, \
             dims: (4, 4, 4))))",
            "cell size",
        ),
        (
            "SampledMacGrid((source: Enright(()), grid: (origin: (0.0, 0.0, 0.0), spacing: 0.5, \
             dims: (4, 0, 4))))",
            "cell counts",
        ),
    ] {
        let error = ron::from_str::<FieldSpec>(text)
            .expect_err(text)
            .to_string();
        assert!(error.contains(needle), "{text}: {error}");
    }
}

/// A spec that parses but cannot be built, and the parameter the error must name.
struct InvalidCase {
    spec: FieldSpec,
    field: &'static str,
    parameter: &'static str,
}

fn check_invalid(case: &InvalidCase) {
    let error = match case.spec.build() {
        Ok(_) => panic!("{:?} built", case.spec),
        Err(e) => e,
    };
    let (field, parameter) = match &error {
        FieldConfigError::InvalidParameter {
            field, parameter, ..
        }
        | FieldConfigError::InvalidVector {
            field, parameter, ..
        } => (*field, *parameter),
        FieldConfigError::MacGrid(e) => panic!("unexpected grid error {e}"),
    };
    assert_eq!((field, parameter), (case.field, case.parameter), "{error}");
    assert!(error.to_string().contains(case.parameter));
}

#[test]
fn out_of_range_parameters_give_typed_errors_naming_them() {
    let cases = [
        InvalidCase {
            spec: FieldSpec::Enright(EnrightConfig {
                period: -3.0,
                ..EnrightConfig::default()
            }),
            field: "Enright",
            parameter: "period",
        },
        InvalidCase {
            spec: FieldSpec::RigidRotation(RigidRotationConfig {
                axis: DVec3::ZERO,
                ..RigidRotationConfig::default()
            }),
            field: "RigidRotation",
            parameter: "axis",
        },
        InvalidCase {
            spec: FieldSpec::RigidRotation(RigidRotationConfig {
                angular_velocity: f64::NAN,
                ..RigidRotationConfig::default()
            }),
            field: "RigidRotation",
            parameter: "angular_velocity",
        },
        InvalidCase {
            spec: FieldSpec::Strain(StrainConfig {
                centre: DVec3::new(0.0, f64::INFINITY, 0.0),
                ..StrainConfig::merge()
            }),
            field: "Strain",
            parameter: "centre",
        },
        InvalidCase {
            spec: FieldSpec::CurlNoise(CurlNoiseConfig {
                octaves: 0,
                ..CurlNoiseConfig::default()
            }),
            field: "CurlNoise",
            parameter: "octaves",
        },
        InvalidCase {
            spec: FieldSpec::CurlNoise(CurlNoiseConfig {
                length_scale: 0.0,
                ..CurlNoiseConfig::default()
            }),
            field: "CurlNoise",
            parameter: "length_scale",
        },
        InvalidCase {
            spec: FieldSpec::CurlNoise(CurlNoiseConfig {
                ramp: Some(BallRamp {
                    centre: DVec3::ZERO,
                    inner_radius: 0.5,
                    outer_radius: 0.5,
                }),
                ..CurlNoiseConfig::default()
            }),
            field: "CurlNoise",
            parameter: "ramp.outer_radius",
        },
        InvalidCase {
            spec: FieldSpec::SampledMacGrid(SampledMacGridConfig {
                source: Box::new(FieldSpec::Enright(EnrightConfig {
                    period: 0.0,
                    ..EnrightConfig::default()
                })),
                grid: MacGridGeometry::try_new(DVec3::ZERO, 0.25, [4, 4, 4]).expect("valid"),
                sample_time: 0.0,
            }),
            field: "Enright",
            parameter: "period",
        },
        InvalidCase {
            spec: FieldSpec::SampledMacGrid(SampledMacGridConfig {
                source: Box::new(FieldSpec::Enright(EnrightConfig::default())),
                grid: MacGridGeometry::try_new(DVec3::ZERO, 0.25, [4, 4, 4]).expect("valid"),
                sample_time: f64::INFINITY,
            }),
            field: "SampledMacGrid",
            parameter: "sample_time",
        },
    ];
    for case in &cases {
        check_invalid(case);
    }
}
