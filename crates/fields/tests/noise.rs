//! Perlin noise: zero on the lattice, analytic derivatives against finite differences,
//! C² continuity across lattice planes, determinism.

mod common;

use common::random_points;
use glam::{DMat3, DVec3};
use meniscus_fields::noise::PerlinNoise;

/// Finite-difference step in lattice units, and the bound on the difference. Central
/// differences have truncation `h²/6 · |N'''|` ≈ 1e-9 (third derivatives are O(60)) and
/// rounding `ε |p| |N'| / h` ≈ 2e-16 · 300 / 1e-5 ≈ 7e-9 at coordinates of a few hundred
/// lattice units. The same holds for differences of the gradient (fourth derivatives are
/// O(400)) as long as the stencil stays inside one lattice cell, where the noise is a
/// polynomial: the third derivative jumps across lattice planes.
const FD_STEP: f64 = 1e-5;
const FD_TOLERANCE: f64 = 1e-7;

/// Random points whose stencil stays within one lattice cell, including far coordinates (the
/// offsets the fields use are a few hundred cells).
fn noise_points(seed: u64, n: usize) -> Vec<DVec3> {
    random_points(seed, 2 * n, DVec3::splat(-300.0), DVec3::splat(300.0))
        .into_iter()
        .filter(|p| {
            p.to_array()
                .iter()
                .all(|c| (c - c.round()).abs() > 2.0 * FD_STEP)
        })
        .take(n)
        .collect()
}

#[test]
fn noise_vanishes_on_lattice_points() {
    let noise = PerlinNoise::new(3);
    for i in -5..5 {
        for j in [-200, 0, 7] {
            let p = DVec3::new(i as f64, j as f64, 41.0);
            assert_eq!(noise.value3(p), 0.0, "{p}");
            assert_eq!(noise.gradient4([i as f64, j as f64, 2.0, -9.0]).value, 0.0);
        }
    }
}

/// One derivative check: a noise function of `D` coordinates and its claimed derivatives.
fn check_derivatives<const D: usize>(
    label: &str,
    value: impl Fn([f64; D]) -> f64,
    derivatives: impl Fn([f64; D]) -> ([f64; D], [[f64; D]; D]),
    gradient_of: impl Fn([f64; D]) -> [f64; D],
    points: &[[f64; D]],
) {
    for &p in points {
        let (gradient, hessian) = derivatives(p);
        for a in 0..D {
            let mut plus = p;
            let mut minus = p;
            plus[a] += FD_STEP;
            minus[a] -= FD_STEP;
            let fd = (value(plus) - value(minus)) / (2.0 * FD_STEP);
            assert!(
                (fd - gradient[a]).abs() <= FD_TOLERANCE,
                "{label} at {p:?}: ∂{a} {} vs finite difference {fd}",
                gradient[a]
            );
            let (gp, gm) = (gradient_of(plus), gradient_of(minus));
            for b in 0..D {
                let fd = (gp[b] - gm[b]) / (2.0 * FD_STEP);
                assert!(
                    (fd - hessian[a][b]).abs() <= FD_TOLERANCE,
                    "{label} at {p:?}: ∂{a}∂{b} {} vs finite difference {fd}",
                    hessian[a][b]
                );
            }
        }
    }
}

#[test]
fn analytic_gradients_and_hessians_match_finite_differences() {
    let noise = PerlinNoise::new(11);
    let points3: Vec<[f64; 3]> = noise_points(1, 300).iter().map(|p| p.to_array()).collect();
    check_derivatives(
        "3D",
        |p| noise.value3(DVec3::from_array(p)),
        |p| {
            let (_, g, h) = noise.hessian3(DVec3::from_array(p));
            (g.to_array(), h.to_cols_array_2d())
        },
        |p| noise.gradient3(DVec3::from_array(p)).1.to_array(),
        &points3,
    );
    let time = noise_points(2, 300);
    let points4: Vec<[f64; 4]> = points3
        .iter()
        .zip(&time)
        .map(|(p, t)| [p[0], p[1], p[2], t.x])
        .collect();
    check_derivatives(
        "4D",
        |p| noise.gradient4(p).value,
        |p| {
            let s = noise.hessian4(p);
            (s.gradient, s.hessian)
        },
        |p| noise.gradient4(p).gradient,
        &points4,
    );
}

#[test]
fn both_evaluation_paths_agree_and_the_hessian_is_symmetric() {
    let noise = PerlinNoise::new(5);
    for p in noise_points(3, 200) {
        let (v, g) = noise.gradient3(p);
        let (vh, gh, h) = noise.hessian3(p);
        assert!(
            (v - vh).abs() <= 1e-15 && (g - gh).abs().max_element() <= 1e-14,
            "{p}"
        );
        assert_eq!(h, h.transpose());
        let q = [p.x, p.y, p.z, 0.5 * p.x];
        let a = noise.gradient4(q);
        let b = noise.hessian4(q);
        assert!((a.value - b.value).abs() <= 1e-15);
        for d in 0..4 {
            assert!((a.gradient[d] - b.gradient[d]).abs() <= 1e-14);
            for e in 0..4 {
                assert_eq!(b.hessian[d][e], b.hessian[e][d]);
            }
        }
    }
}

#[test]
fn gradient_and_hessian_are_continuous_across_lattice_planes() {
    // The quintic fade has zero first and second derivatives at 0 and 1, so the Hessian
    // (hence the curl-noise Jacobian) is continuous; with a cubic fade it would jump by O(1).
    let noise = PerlinNoise::new(8);
    let delta = 1e-9;
    for p in random_points(4, 200, DVec3::splat(-20.0), DVec3::splat(20.0)) {
        for axis in 0..3 {
            let mut on_plane = p;
            on_plane[axis] = p[axis].round();
            let mut below = on_plane;
            let mut above = on_plane;
            below[axis] -= delta;
            above[axis] += delta;
            let (vb, gb, hb) = noise.hessian3(below);
            let (va, ga, ha) = noise.hessian3(above);
            // Third derivatives are O(100): the differences over 2δ are O(1e-7).
            assert!((va - vb).abs() <= 1e-7, "value jumps at {on_plane}");
            assert!(
                (ga - gb).abs().max_element() <= 1e-6,
                "gradient jumps at {on_plane}"
            );
            let jump: DMat3 = ha - hb;
            assert!(
                common::max_abs(jump) <= 1e-6,
                "Hessian jumps by {jump} at {on_plane}"
            );
        }
    }
}

#[test]
fn noise_is_fixed_by_its_seed_and_never_panics() {
    let a = PerlinNoise::new(42);
    let b = PerlinNoise::new(42);
    let c = PerlinNoise::new(43);
    let points = noise_points(5, 100);
    let mut differs = 0;
    for &p in &points {
        assert_eq!(a.value3(p).to_bits(), b.value3(p).to_bits());
        if a.value3(p) != c.value3(p) {
            differs += 1;
        }
    }
    assert!(
        differs > 90,
        "seeds 42 and 43 agree at {} points",
        100 - differs
    );
    // The values are non-trivial and of order one.
    let largest = points
        .iter()
        .map(|&p| a.value3(p).abs())
        .fold(0.0, f64::max);
    assert!(largest > 0.3 && largest < 1.5, "largest |N| = {largest}");
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e300] {
        let v = a.value3(DVec3::new(bad, 0.3, 0.2));
        assert!(v.is_nan() || v.abs() < 1.5, "{bad}: {v}");
        let _ = a.hessian4([0.1, bad, 0.2, 0.3]);
    }
}
