//! Curl-noise fields: the velocity is the curl of the documented potential (checked by finite
//! differences of the potential, an independent check of the analytic noise gradient), the
//! ramps confine it, and the time dependence is as configured.

mod common;

use common::random_points;
use glam::DVec3;
use meniscus_fields::{
    BallRamp, CurlNoiseConfig, CurlNoiseField, ElTopoCurlNoiseConfig, ElTopoCurlNoiseField,
    VelocityField,
};

/// Step of the central differences of the potential, in units of the field's `L`.
/// The potential is C² (quintic fade), so the error is at most `h²/6 · sup|∂³ψ|` ≈ 1e-11 U
/// everywhere (no lattice-plane exception: only a jump in ψ'' would spoil it) plus rounding
/// `ε |p| |ψ| / h`, about 5e-9 U with noise coordinates of a few hundred lattice units.
const POTENTIAL_FD_STEP: f64 = 1e-5;

/// Bound on `|u − curl_fd ψ|`, in units of `U`.
const CURL_TOLERANCE: f64 = 1e-7;

/// The curl of `potential` by central differences with step `h`.
fn curl_fd(potential: &dyn Fn(DVec3) -> DVec3, x: DVec3, h: f64) -> DVec3 {
    let d = |e: DVec3| (potential(x + h * e) - potential(x - h * e)) / (2.0 * h);
    let (dx, dy, dz) = (d(DVec3::X), d(DVec3::Y), d(DVec3::Z));
    DVec3::new(dy.z - dz.y, dz.x - dx.z, dx.y - dy.x)
}

/// One curl-noise field, its potential, and where it is checked.
struct CurlCase {
    name: &'static str,
    field: Box<dyn VelocityField>,
    potential: Box<dyn Fn(DVec3) -> DVec3>,
    time: f64,
    lo: DVec3,
    hi: DVec3,
}

fn check_curl(case: &CurlCase) {
    let scale = case.field.scale();
    let h = POTENTIAL_FD_STEP * scale.length();
    let mut worst = 0.0f64;
    for x in random_points(0xC0, 1000, case.lo, case.hi) {
        let u = case.field.velocity(x, case.time);
        let fd = curl_fd(case.potential.as_ref(), x, h);
        worst = worst.max((u - fd).length() / scale.velocity());
    }
    assert!(
        worst <= CURL_TOLERANCE,
        "{}: velocity differs from the curl of the potential by {worst:e} U",
        case.name
    );
}

fn ramped_config() -> CurlNoiseConfig {
    CurlNoiseConfig {
        seed: 9,
        length_scale: 0.4,
        octaves: 2,
        ramp: Some(BallRamp {
            centre: DVec3::new(0.5, 0.4, 0.6),
            inner_radius: 0.15,
            outer_radius: 0.35,
        }),
        ..CurlNoiseConfig::default()
    }
}

#[test]
fn every_curl_noise_velocity_is_the_curl_of_its_potential() {
    let eltopo = ElTopoCurlNoiseField::default();
    let multi = CurlNoiseField::try_new(CurlNoiseConfig::default()).expect("valid");
    let ramped = CurlNoiseField::try_new(ramped_config()).expect("valid");
    let cases = [
        CurlCase {
            name: "el topo (potential (0, 0, ψ))",
            potential: {
                let f = eltopo.clone();
                Box::new(move |x| DVec3::new(0.0, 0.0, f.potential(x)))
            },
            field: Box::new(eltopo),
            time: 0.0,
            // Around El Topo's sphere (centre (0, 1, 0), radius 1), inside the ramp radius 4.
            lo: DVec3::new(-1.5, -0.5, -1.5),
            hi: DVec3::new(1.5, 2.5, 1.5),
        },
        CurlCase {
            name: "three components, three octaves",
            potential: {
                let f = multi.clone();
                Box::new(move |x| f.potential(x, 2.25))
            },
            field: Box::new(multi),
            time: 2.25,
            lo: DVec3::splat(-1.0),
            hi: DVec3::splat(2.0),
        },
        CurlCase {
            name: "two octaves with a ball ramp",
            potential: {
                let f = ramped.clone();
                Box::new(move |x| f.potential(x, 0.6))
            },
            field: Box::new(ramped),
            time: 0.6,
            lo: DVec3::ZERO,
            hi: DVec3::ONE,
        },
    ];
    for case in &cases {
        check_curl(case);
    }
}

#[test]
fn el_topo_field_is_planar_steady_and_zero_beyond_its_ramp() {
    let field = ElTopoCurlNoiseField::new(ElTopoCurlNoiseConfig { noise_seed: 4 });
    let other_seed = ElTopoCurlNoiseField::default();
    let mut differs = 0;
    for x in random_points(21, 500, DVec3::splat(-2.0), DVec3::splat(3.0)) {
        let u = field.velocity(x, 0.0);
        assert_eq!(u.z, 0.0);
        assert_eq!(u, field.velocity(x, 17.5), "steady");
        if u != other_seed.velocity(x, 0.0) {
            differs += 1;
        }
    }
    assert!(
        differs > 450,
        "seeds 0 and 4 agree at {} points",
        500 - differs
    );
    // ψ has the factor max((4 − ‖x − (0,1,0)‖)/4, 0).
    for direction in random_points(22, 100, DVec3::splat(-1.0), DVec3::splat(1.0)) {
        let x = DVec3::new(0.0, 1.0, 0.0) + direction.normalize() * 4.001;
        assert_eq!(field.velocity(x, 0.0), DVec3::ZERO);
        assert_eq!(field.potential(x), 0.0);
    }
    // The typical speed near the sphere is of the order of the stated scale.
    let scale = field.scale();
    let speeds: Vec<f64> = random_points(
        23,
        1000,
        DVec3::new(-1.0, 0.0, -1.0),
        DVec3::new(1.0, 2.0, 1.0),
    )
    .iter()
    .map(|&x| field.velocity(x, 0.0).length())
    .collect();
    let mean = speeds.iter().sum::<f64>() / speeds.len() as f64;
    assert!(
        mean > 0.1 * scale.velocity() && mean < 10.0 * scale.velocity(),
        "mean speed {mean} vs scale {}",
        scale.velocity()
    );
}

#[test]
fn the_ball_ramp_confines_the_flow_and_leaves_the_core_untouched() {
    let config = ramped_config();
    let ramp = config.ramp.expect("ramp");
    let ramped = CurlNoiseField::try_new(config).expect("valid");
    let free = CurlNoiseField::try_new(CurlNoiseConfig {
        ramp: None,
        ..config
    })
    .expect("valid");
    for direction in random_points(31, 300, DVec3::splat(-1.0), DVec3::splat(1.0)) {
        let n = direction.normalize();
        let inside = ramp.centre + n * 0.9 * ramp.inner_radius;
        assert_eq!(ramped.velocity(inside, 0.3), free.velocity(inside, 0.3));
        let outside = ramp.centre + n * 1.01 * ramp.outer_radius;
        assert_eq!(ramped.velocity(outside, 0.3), DVec3::ZERO);
    }
}

#[test]
fn the_evolution_rate_sets_the_time_dependence() {
    let varying = CurlNoiseField::try_new(CurlNoiseConfig::default()).expect("valid");
    let steady = CurlNoiseField::try_new(CurlNoiseConfig {
        evolution_rate: 0.0,
        ..CurlNoiseConfig::default()
    })
    .expect("valid");
    let points = random_points(41, 200, DVec3::ZERO, DVec3::ONE);
    let mut change = 0.0f64;
    for &x in &points {
        assert_eq!(steady.velocity(x, 0.0), steady.velocity(x, 5.0));
        // Over 1/rate = 2 time units the pattern decorrelates: changes of order U.
        change = change.max((varying.velocity(x, 0.0) - varying.velocity(x, 2.0)).length());
        // And it is continuous in time.
        let small = (varying.velocity(x, 1.0) - varying.velocity(x, 1.0 + 1e-9)).length();
        assert!(small <= 1e-7 * varying.scale().velocity(), "{small}");
    }
    assert!(
        change > 0.3 * varying.scale().velocity(),
        "largest change {change}"
    );
}
