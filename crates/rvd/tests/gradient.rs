//! The CVT gradient `2 m_i (p_i − c_i)` against central finite differences of the energy
//! (relative 1e-6), in 3-D, in 6-D, and with a density.

mod common;

use common::*;
use meniscus_mesh::rng::SplitMix64;
use meniscus_rvd::{
    DensityCvtIntegrator, Point, RestrictedVoronoi, RvdConfig, Surface, lift_seeds,
};

fn energy<const D: usize>(
    surface: &Surface<D>,
    seeds: &[Point<D>],
    density: Option<&[f64]>,
) -> (f64, Vec<Point<D>>) {
    let rvd = RestrictedVoronoi::new(surface, seeds, &RvdConfig::default()).unwrap();
    let cvt = match density {
        None => rvd.cvt(),
        Some(rho) => rvd.cvt_with_density(&DensityCvtIntegrator::try_new(surface, rho).unwrap()),
    };
    (cvt.energy, cvt.gradient)
}

fn check<const D: usize>(
    name: &str,
    surface: &Surface<D>,
    seeds: &[Point<D>],
    density: Option<&[f64]>,
) {
    let (_, gradient) = energy(surface, seeds, density);
    let gmax = gradient
        .iter()
        .flatten()
        .fold(0.0f64, |m, g| m.max(g.abs()));
    let mut rng = SplitMix64::new(99);
    for _ in 0..12 {
        let i = (rng.next_u64() % seeds.len() as u64) as usize;
        let d = (rng.next_u64() % D as u64) as usize;
        // Truncation error ~ h² F'''/6 is large near tiny cells (measured: 4e-7 at h = 1e-5
        // on the noisy blob in 6-D, shrinking as h²); rounding ~ ε F / h stays far below.
        let h = 1e-6;
        let mut plus = seeds.to_vec();
        plus[i][d] += h;
        let mut minus = seeds.to_vec();
        minus[i][d] -= h;
        let fd =
            (energy(surface, &plus, density).0 - energy(surface, &minus, density).0) / (2.0 * h);
        let g = gradient[i][d];
        assert!(
            (fd - g).abs() <= 1e-6 * gmax,
            "{name}: seed {i} coordinate {d}: gradient {g} vs finite difference {fd}"
        );
    }
}

#[test]
fn gradient_matches_finite_differences() {
    let mesh = bumpy(0.15, 5);
    let surface = Surface::from_mesh(&mesh).unwrap();
    let (points, normals) = surface_points(&mesh, 60, 0.05, 8);
    let seeds = to_points3(&points);
    check("bumpy 3d", &surface, &seeds, None);
    let density: Vec<f64> = mesh
        .positions()
        .iter()
        .map(|p| 1.0 + 0.5 * p.x * p.x + 0.3 * p.y)
        .collect();
    check("bumpy 3d density", &surface, &seeds, Some(&density));
    let s = 0.3;
    let lifted = Surface::lifted(&mesh, s).unwrap();
    check(
        "bumpy 6d",
        &lifted,
        &lift_seeds(&points, &normals, s).unwrap(),
        None,
    );
}

#[test]
fn density_one_is_no_density() {
    let mesh = torus(0.2);
    let surface = Surface::from_mesh(&mesh).unwrap();
    let (points, _) = surface_points(&mesh, 40, 0.02, 3);
    let seeds = to_points3(&points);
    let ones = vec![1.0; mesh.vertex_count()];
    let (e0, g0) = energy(&surface, &seeds, None);
    let (e1, g1) = energy(&surface, &seeds, Some(&ones));
    assert!((e0 - e1).abs() <= 1e-12 * e0, "energy {e0} vs {e1}");
    for (a, b) in g0.iter().flatten().zip(g1.iter().flatten()) {
        assert!((a - b).abs() <= 1e-12 * e0, "gradient {a} vs {b}");
    }
}
