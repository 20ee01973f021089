//! Properties of the optimiser: the projector against brute force, area-uniform sampling,
//! Lloyd's monotone energy, over-relaxed Lloyd steps, finite-difference gradients, the one-RVD-per-point cache,
//! L-BFGS against 100 Lloyd iterations, the normalised energy, 6-D runs ending on the
//! surface, thread-count determinism, configuration parsing and typed errors.
// Tests report their measured figures on stderr (`--nocapture`).
#![allow(clippy::print_stderr)]

mod common;

use argmin::core::{CostFunction, Gradient};
use common::{diagonal, shape, slow};
use glam::DVec3;
use meniscus_cvt::{
    CvtConfig, CvtDomain, CvtError, Density, Dimension, EnergyProblem, LbfgsSettings, StopRules,
    SurfaceProjector, closest_on_triangle, optimise, random_surface_points,
    stratified_surface_points,
};
use meniscus_mesh::TriMesh;
use meniscus_mesh::rng::SplitMix64;
use meniscus_rvd::Point;

/// No early stop: every iteration asked for runs.
const NO_STOP: StopRules = StopRules {
    relative_gradient: 0.0,
    relative_energy_change: 0.0,
};

fn config(lloyd: usize, lbfgs: usize) -> CvtConfig {
    CvtConfig {
        lloyd_iterations: lloyd,
        lbfgs_iterations: lbfgs,
        stop: NO_STOP,
        ..CvtConfig::default()
    }
}

fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool")
        .install(f)
}

// ---------------------------------------------------------------------------------------
// Nearest point on a triangle and on a mesh.

/// The nearest point of a triangle is at least as near as every point of a dense
/// barycentric grid on it, and its barycentric coordinates are a convex combination.
fn check_closest_on_triangle(name: &str, [a, b, c]: [DVec3; 3], queries: &[DVec3]) {
    const GRID: usize = 60;
    for (k, &q) in queries.iter().enumerate() {
        let lam = closest_on_triangle(q, a, b, c);
        assert!(
            lam.iter().all(|l| (0.0..=1.0).contains(l))
                && (lam.iter().sum::<f64>() - 1.0).abs() < 1e-12,
            "{name} query {k}: barycentric {lam:?}"
        );
        let d = q.distance_squared(a * lam[0] + b * lam[1] + c * lam[2]);
        for i in 0..=GRID {
            for j in 0..=GRID - i {
                let (u, v) = (i as f64 / GRID as f64, j as f64 / GRID as f64);
                let x = a * (1.0 - u - v) + b * u + c * v;
                assert!(
                    d <= q.distance_squared(x) + 1e-12,
                    "{name} query {k}: grid point ({u}, {v}) is nearer"
                );
            }
        }
    }
}

#[test]
fn closest_point_on_triangles_beats_a_dense_grid() {
    let mut rng = SplitMix64::new(11);
    let queries: Vec<DVec3> = (0..40)
        .map(|_| rng.point_in_box(DVec3::splat(-2.0), DVec3::splat(2.0)))
        .collect();
    let o = DVec3::ZERO;
    let cases = [
        ("acute", [o, DVec3::X, DVec3::new(0.3, 0.8, 0.1)]),
        ("obtuse", [o, DVec3::X, DVec3::new(1.5, 0.2, -0.3)]),
        ("needle", [o, DVec3::X * 2.0, DVec3::new(1.0, 1e-7, 0.0)]),
        ("collinear", [o, DVec3::X, DVec3::X * 2.0]),
        ("repeated corner", [o, o, DVec3::Y]),
        ("point", [DVec3::ONE, DVec3::ONE, DVec3::ONE]),
    ];
    for (name, tri) in cases {
        check_closest_on_triangle(name, tri, &queries);
    }
}

/// The projector's answer is the brute-force minimum over all triangles (same distance
/// bits, smallest index on ties), whatever the hint, one query at a time or in bulk.
fn check_projector(name: &str, mesh: &TriMesh, queries: &[DVec3]) {
    let projector = SurfaceProjector::new(mesh).expect("projector");
    let mut rng = SplitMix64::new(5);
    let hints: Vec<u32> = queries
        .iter()
        .map(|_| (rng.next_u64() % (mesh.triangle_count() as u64 + 10)) as u32)
        .collect();
    let bulk = projector.project_all_from(queries, &hints);
    for (k, &q) in queries.iter().enumerate() {
        let mut best = (f64::INFINITY, u32::MAX);
        for t in 0..mesh.triangle_count() {
            let [a, b, c] = mesh.triangle_corners(t);
            let lam = closest_on_triangle(q, a, b, c);
            let d = q.distance_squared(a * lam[0] + b * lam[1] + c * lam[2]);
            if d < best.0 {
                best = (d, t as u32);
            }
        }
        let p = projector.project(q).expect("finite query");
        assert_eq!(
            (p.distance_squared, p.triangle),
            best,
            "{name} query {k}: projector against brute force"
        );
        assert!(
            (p.point.distance_squared(q) - p.distance_squared).abs()
                <= 1e-15 * (1.0 + p.distance_squared)
        );
        assert_eq!(
            projector.project_from(q, hints[k]),
            Some(p),
            "{name} query {k}: hint"
        );
        assert_eq!(bulk[k], Some(p), "{name} query {k}: bulk");
        // The hint a seed brings in the tracker: its own nearest triangle, or a neighbour.
        for hint in [best.1, p.triangle.saturating_sub(1)] {
            assert_eq!(
                projector.project_from(q, hint),
                Some(p),
                "{name} query {k}: near hint {hint}"
            );
        }
    }
    let near_hints: Vec<u32> = bulk.iter().map(|p| p.expect("finite").triangle).collect();
    assert_eq!(
        projector.project_all_from(queries, &near_hints),
        bulk,
        "{name}: bulk with near hints"
    );
}

#[test]
fn projector_matches_brute_force() {
    for name in ["sphere", "torus", "blob"] {
        let mesh = shape(name);
        let (lo, hi) = mesh.bounding_box().expect("box");
        let pad = (hi - lo) * 0.3;
        let mut rng = SplitMix64::new(3);
        let mut queries: Vec<DVec3> = (0..150)
            .map(|_| rng.point_in_box(lo - pad, hi + pad))
            .collect();
        // Near the surface, where many triangles are almost equally near, and on vertices.
        let near = random_surface_points(&mesh, 150, 9).expect("points");
        queries.extend(near.iter().map(|p| *p + rng.unit_vector() * 1e-3));
        queries.extend(mesh.positions().iter().step_by(37).copied());
        // Exactly on triangles (the surface's own points, as in a re-projection).
        queries.extend(near.iter().take(50).copied());
        check_projector(name, &mesh, &queries);
    }
}

/// Triangles of very unequal sizes in one soup (a fine sphere inside two huge triangles
/// and a sliver): the projector's grid sizes its cells by the mean triangle, so the large
/// ones span many cells and the fine ones share a cell.
#[test]
fn projector_matches_brute_force_on_unequal_triangles() {
    let fine = shape("sphere");
    let mut positions = fine.positions().to_vec();
    let mut triangles = fine.triangles().to_vec();
    let base = positions.len() as u32;
    positions.extend([
        DVec3::new(-30.0, -30.0, 0.05),
        DVec3::new(30.0, -30.0, 0.05),
        DVec3::new(30.0, 30.0, 0.05),
        DVec3::new(-30.0, 30.0, 0.05),
        DVec3::new(-5.0, 2.0, -0.4),
        DVec3::new(5.0, 2.0, -0.4),
        DVec3::new(5.0, 2.0 + 1e-7, -0.4),
    ]);
    triangles.extend([
        [base, base + 1, base + 2],
        [base, base + 2, base + 3],
        [base + 4, base + 5, base + 6],
    ]);
    let mesh = TriMesh::new_unchecked(positions, triangles);
    let mut rng = SplitMix64::new(8);
    let mut queries: Vec<DVec3> = (0..200)
        .map(|_| rng.point_in_box(DVec3::splat(-2.0), DVec3::splat(2.0)))
        .collect();
    let near = random_surface_points(&fine, 100, 4).expect("points");
    queries.extend(near.iter().map(|p| *p + rng.unit_vector() * 1e-4));
    queries.extend(near.iter().take(30).copied());
    queries.extend((0..30).map(|_| rng.point_in_box(DVec3::splat(-40.0), DVec3::splat(40.0))));
    check_projector("soup", &mesh, &queries);
}

#[test]
fn projector_refuses_bad_input() {
    let empty = TriMesh::new_unchecked(vec![DVec3::ZERO], vec![]);
    assert_eq!(
        SurfaceProjector::new(&empty).err(),
        Some(CvtError::EmptyMesh)
    );
    let bad = TriMesh::new_unchecked(vec![DVec3::ZERO, DVec3::X, DVec3::Y], vec![[0, 1, 5]]);
    assert_eq!(
        SurfaceProjector::new(&bad).err(),
        Some(CvtError::BadTriangle {
            triangle: 0,
            vertex: 5
        })
    );
    let nan = TriMesh::new_unchecked(vec![DVec3::ZERO, DVec3::X, DVec3::NAN], vec![[0, 1, 2]]);
    assert_eq!(
        SurfaceProjector::new(&nan).err(),
        Some(CvtError::NonFiniteVertex { vertex: 2 })
    );
    let projector = SurfaceProjector::new(&shape("sphere")).expect("projector");
    assert_eq!(projector.project(DVec3::new(f64::NAN, 0.0, 0.0)), None);
}

// ---------------------------------------------------------------------------------------
// Sampling.

/// Two triangles of areas 1/2 (at z = 0) and 3/2 (at z = 1).
fn two_triangles() -> TriMesh {
    TriMesh::new_unchecked(
        vec![
            DVec3::ZERO,
            DVec3::X,
            DVec3::Y,
            DVec3::new(0.0, 0.0, 1.0),
            DVec3::new(3.0, 0.0, 1.0),
            DVec3::new(0.0, 1.0, 1.0),
        ],
        vec![[0, 1, 2], [3, 4, 5]],
    )
}

/// Every point lies on the projector's surface (to 1e-14 of `diagonal`).
fn assert_on_surface(projector: &SurfaceProjector, points: &[DVec3], diagonal: f64) {
    for p in points {
        let d = projector
            .project(*p)
            .expect("finite")
            .distance_squared
            .sqrt();
        assert!(d < 1e-14 * diagonal, "sample {p} off the surface by {d}");
    }
}

#[test]
fn random_seeds_are_on_the_surface_uniform_by_area_and_reproducible() {
    // Two triangles of areas 1/2 and 3/2: a quarter of the points fall in the first.
    let mesh = two_triangles();
    let n = 20_000;
    let points = random_surface_points(&mesh, n, 42).expect("points");
    let first = points.iter().filter(|p| p.z < 0.5).count() as f64;
    let sigma = (n as f64 * 0.25 * 0.75).sqrt();
    assert!(
        (first - 0.25 * n as f64).abs() < 5.0 * sigma,
        "{first} points in the small triangle"
    );
    // Uniform inside a triangle: the mean is its centroid.
    let mean = points
        .iter()
        .filter(|p| p.z > 0.5)
        .fold(DVec3::ZERO, |s, p| s + *p)
        / (n as f64 - first);
    assert!(
        mean.distance(DVec3::new(1.0, 1.0 / 3.0, 1.0)) < 0.02,
        "mean {mean}"
    );
    assert_eq!(points, random_surface_points(&mesh, n, 42).expect("again"));
    assert_ne!(
        points,
        random_surface_points(&mesh, n, 43).expect("other seed")
    );

    let sphere = shape("sphere");
    let projector = SurfaceProjector::new(&sphere).expect("projector");
    let points = random_surface_points(&sphere, 500, 1).expect("points");
    assert_on_surface(&projector, &points, diagonal(&sphere));
    let flat = TriMesh::new_unchecked(vec![DVec3::ZERO, DVec3::X, DVec3::X], vec![[0, 1, 2]]);
    assert!(matches!(
        random_surface_points(&flat, 3, 1),
        Err(CvtError::DegenerateMesh { .. })
    ));
}

#[test]
fn stratified_seeds_are_on_the_surface_uniform_by_area_evenly_spread_and_reproducible() {
    // Two triangles of areas 1/2 and 3/2: the small one is a quarter of the area, so exactly
    // a quarter of the strata (to one, for rounding) fall in it.
    let mesh = two_triangles();
    let n = 20_000;
    let points = stratified_surface_points(&mesh, n, 42).expect("points");
    assert_eq!(points.len(), n);
    let first = points.iter().filter(|p| p.z < 0.5).count();
    assert!(
        first.abs_diff(n / 4) <= 1,
        "{first} points in the small triangle"
    );
    let mean = points
        .iter()
        .filter(|p| p.z > 0.5)
        .fold(DVec3::ZERO, |s, p| s + *p)
        / (n - first) as f64;
    assert!(
        mean.distance(DVec3::new(1.0, 1.0 / 3.0, 1.0)) < 0.02,
        "mean {mean}"
    );
    assert_eq!(
        points,
        stratified_surface_points(&mesh, n, 42).expect("again")
    );
    assert_ne!(
        points,
        stratified_surface_points(&mesh, n, 43).expect("other seed")
    );

    // On a sphere of triangles smaller than the seeds' spacing (the remeshing case): on the
    // surface; each octant (equal areas by the icosahedron's symmetry) gets its share to
    // within a few points, where independent points deviate by sqrt(n p (1 - p)) ≈ 30; and
    // the normalised energy starts far below random's 0.318.
    let sphere = shape("sphere64");
    let center = DVec3::ZERO;
    let projector = SurfaceProjector::new(&sphere).expect("projector");
    let n = 8000;
    let counts = |points: &[DVec3]| {
        let mut octants = [0usize; 8];
        for p in points {
            let d = *p - center;
            octants[usize::from(d.x > 0.0)
                + 2 * usize::from(d.y > 0.0)
                + 4 * usize::from(d.z > 0.0)] += 1;
        }
        octants
            .iter()
            .map(|&c| c.abs_diff(n / 8))
            .max()
            .unwrap_or(0)
    };
    let stratified = stratified_surface_points(&sphere, n, 1).expect("points");
    let random = random_surface_points(&sphere, n, 1).expect("points");
    eprintln!(
        "octant deviations from n/8 at n = {n}: stratified {}, random {}",
        counts(&stratified),
        counts(&random)
    );
    assert!(
        counts(&stratified) <= 10,
        "stratified octants off by {}",
        counts(&stratified)
    );
    assert_on_surface(&projector, &stratified, diagonal(&sphere));
    let domain = CvtDomain::isotropic(&sphere).expect("domain");
    let start = |points: &[DVec3]| {
        let seeds: Vec<Point<3>> = points.iter().map(|p| p.to_array()).collect();
        domain.normalised_energy(domain.evaluate(&seeds).expect("rvd").energy, points.len())
    };
    let (e_stratified, e_random) = (start(&stratified), start(&random));
    eprintln!("starting F·N/A²: stratified {e_stratified:.4}, random {e_random:.4}");
    assert!(
        e_stratified < 0.26 && e_random > 0.30,
        "{e_stratified} {e_random}"
    );

    let flat = TriMesh::new_unchecked(vec![DVec3::ZERO, DVec3::X, DVec3::X], vec![[0, 1, 2]]);
    assert!(matches!(
        stratified_surface_points(&flat, 3, 1),
        Err(CvtError::DegenerateMesh { .. })
    ));
    let empty = TriMesh::new_unchecked(vec![], vec![]);
    assert!(matches!(
        stratified_surface_points(&empty, 3, 1),
        Err(CvtError::EmptyMesh)
    ));
}

// ---------------------------------------------------------------------------------------
// Lloyd.

/// In 3-D a Lloyd step (centroid, then nearest surface point) never increases the energy.
fn check_lloyd_monotone(name: &str, seeds: usize, steps: usize) {
    let mesh = shape(name);
    let domain = CvtDomain::isotropic(&mesh).expect("domain");
    let start = random_surface_points(&mesh, seeds, 17).expect("seeds");
    let mut hints = vec![u32::MAX; seeds];
    let mut p: Vec<Point<3>> = start.iter().map(|x| x.to_array()).collect();
    p = domain.place_all(&p, &mut hints).expect("placed");
    let mut energies = Vec::new();
    for _ in 0..steps {
        let step = domain.lloyd_step(&p, &mut hints).expect("step");
        energies.push(step.energy);
        p = step.seeds;
    }
    for (k, w) in energies.windows(2).enumerate() {
        assert!(
            w[1] <= w[0] * (1.0 + 1e-12),
            "{name}: Lloyd step {} raised the energy from {} to {}",
            k + 1,
            w[0],
            w[1]
        );
    }
    assert!(
        energies[steps - 1] < 0.7 * energies[0],
        "{name}: energies {energies:?}"
    );
}

#[test]
fn lloyd_never_increases_the_energy() {
    for (name, seeds, steps) in [("sphere", 300, 12), ("torus", 400, 12), ("blob", 300, 12)] {
        check_lloyd_monotone(name, seeds, steps);
    }
}

/// On a flat square (where the nearest surface point of an inner point is itself) an
/// over-relaxed step moves each seed `p` to exactly `p + omega (c − p)`, `c` the centroid of
/// a plain step from the same seeds, and reports the same energy.
fn check_over_relaxed_step(omega: f64) {
    let square = TriMesh::new_unchecked(
        vec![DVec3::ZERO, DVec3::X, DVec3::new(1.0, 1.0, 0.0), DVec3::Y],
        vec![[0, 1, 2], [0, 2, 3]],
    );
    let domain = CvtDomain::isotropic(&square).expect("domain");
    let mut rng = SplitMix64::new(3);
    let seeds: Vec<Point<3>> = (0..16)
        .map(|i| {
            let jitter = |r: &mut SplitMix64| 0.05 * (r.next_f64() - 0.5);
            let x = (f64::from(i % 4) + 0.5) / 4.0 + jitter(&mut rng);
            let y = (f64::from(i / 4) + 0.5) / 4.0 + jitter(&mut rng);
            [x, y, 0.0]
        })
        .collect();
    let plain = domain
        .lloyd_step(&seeds, &mut [u32::MAX; 16])
        .expect("plain");
    let relaxed = domain
        .lloyd_step_relaxed(&seeds, &mut [u32::MAX; 16], omega)
        .expect("relaxed");
    assert_eq!(plain.energy, relaxed.energy, "omega {omega}");
    for ((p, c), q) in seeds.iter().zip(&plain.centroids).zip(&relaxed.seeds) {
        let target: [f64; 3] = std::array::from_fn(|k| p[k] + omega * (c[k] - p[k]));
        assert!(
            target[..2].iter().all(|t| (0.0..=1.0).contains(t)),
            "omega {omega}: target {target:?} left the square"
        );
        let gap = (0..3).map(|k| (q[k] - target[k]).abs()).fold(0.0, f64::max);
        assert!(
            gap < 1e-14,
            "omega {omega}: seed {p:?} went to {q:?}, not {target:?}"
        );
    }
}

#[test]
fn over_relaxed_lloyd_steps_past_the_centroid() {
    for omega in [0.5, 1.0, 1.5, 1.8] {
        check_over_relaxed_step(omega);
    }
}

/// L-BFGS starts from the last Lloyd step's cell centroids, not from their projections:
/// its first iterate has the energy of the centroids, which is below that of the projected
/// seeds the Lloyd phase would otherwise hand over (the centroid minimises its cell's energy).
fn check_lbfgs_starts_at_the_centroids(name: &str, seeds: usize) {
    let mesh = shape(name);
    let domain = CvtDomain::isotropic(&mesh).expect("domain");
    let start = random_surface_points(&mesh, seeds, 5).expect("seeds");
    let mut hints = vec![u32::MAX; seeds];
    let mut p: Vec<Point<3>> = start.iter().map(|x| x.to_array()).collect();
    p = domain.place_all(&p, &mut hints).expect("placed");
    let mut last = None;
    let omega = config(3, 1).lloyd_over_relaxation;
    for k in 0..3 {
        // As `optimise` does: a plain first step, then over-relaxed ones.
        let step = domain
            .lloyd_step_relaxed(&p, &mut hints, if k == 0 { 1.0 } else { omega })
            .expect("step");
        p = step.seeds.clone();
        last = Some(step);
    }
    let last = last.expect("three steps");
    let at_centroids = domain.evaluate(&last.centroids).expect("rvd").energy;
    // The centroids' own projections (the last step's seeds are those of its over-relaxed
    // targets, which may be lower still; starting L-BFGS there instead was worse, measured
    // with omega 1.5 on the 100k-seed sphere and torus of the remeshing table).
    let projected = domain
        .place_all(&last.centroids, &mut hints)
        .expect("placed");
    let at_projections = domain.evaluate(&projected).expect("rvd").energy;
    let (_, report) = optimise(&mesh, start, &config(3, 1)).expect("optimise");
    let first = report
        .iterations
        .iter()
        .find(|r| r.phase == meniscus_cvt::Phase::Lbfgs)
        .expect("an L-BFGS record");
    assert!(
        (first.energy - at_centroids).abs() <= 1e-12 * at_centroids,
        "{name}: L-BFGS starts at F = {}, the centroids have {at_centroids}",
        first.energy
    );
    assert!(
        at_centroids < at_projections,
        "{name}: centroids {at_centroids}, projections {at_projections}"
    );
}

#[test]
fn lbfgs_starts_at_the_last_lloyd_centroids() {
    check_lbfgs_starts_at_the_centroids("sphere", 300);
    check_lbfgs_starts_at_the_centroids("torus", 400);
}

// ---------------------------------------------------------------------------------------
// Energy, gradient, cache.

/// Central finite differences of the energy along random directions match the gradient.
fn check_gradient<const D: usize>(name: &str, domain: &CvtDomain<D>, seeds: &[Point<D>]) {
    let problem = EnergyProblem::new(domain, seeds.len());
    let x: Vec<f64> = seeds.iter().flat_map(|p| p.iter().copied()).collect();
    let (_, g) = problem.evaluate(&x).expect("evaluate");
    let mut rng = SplitMix64::new(23);
    let scale = diagonal_of(domain) / (seeds.len() as f64).sqrt();
    for trial in 0..3 {
        let d: Vec<f64> = x.iter().map(|_| rng.uniform(-1.0, 1.0)).collect();
        let h = 1e-4 * scale;
        let shifted = |s: f64| -> Vec<f64> { x.iter().zip(&d).map(|(a, b)| a + s * b).collect() };
        let fp = problem.evaluate(&shifted(h)).expect("f+").0;
        let fm = problem.evaluate(&shifted(-h)).expect("f-").0;
        let fd = (fp - fm) / (2.0 * h);
        let an: f64 = g.iter().zip(&d).map(|(a, b)| a * b).sum();
        assert!(
            (fd - an).abs() <= 1e-4 * an.abs().max(1e-12),
            "{name} trial {trial}: finite difference {fd}, gradient {an}"
        );
    }
}

fn diagonal_of<const D: usize>(domain: &CvtDomain<D>) -> f64 {
    domain.projector().diagonal()
}

fn placed<const D: usize>(
    domain: &CvtDomain<D>,
    mesh: &TriMesh,
    n: usize,
    seed: u64,
) -> Vec<Point<D>> {
    let start = random_surface_points(mesh, n, seed).expect("seeds");
    let mut hints = vec![u32::MAX; n];
    let p: Vec<Point<D>> = start
        .iter()
        .map(|x| {
            let mut q = [0.0; D];
            q[..3].copy_from_slice(&x.to_array());
            q
        })
        .collect();
    domain.place_all(&p, &mut hints).expect("placed")
}

#[test]
fn energy_gradient_matches_finite_differences() {
    let mesh = shape("torus");
    let iso = CvtDomain::isotropic(&mesh).expect("domain");
    check_gradient("torus 3-D", &iso, &placed(&iso, &mesh, 200, 4));
    let aniso = CvtDomain::anisotropic(&mesh, 0.04 * diagonal(&mesh)).expect("domain");
    check_gradient("torus 6-D", &aniso, &placed(&aniso, &mesh, 200, 4));
    let rho: Vec<f64> = mesh
        .positions()
        .iter()
        .map(|p| 1.0 + p.z.max(0.0) * 4.0)
        .collect();
    let dense = CvtDomain::isotropic(&mesh)
        .expect("domain")
        .with_density(rho)
        .expect("density");
    check_gradient("torus density", &dense, &placed(&dense, &mesh, 200, 4));
}

#[test]
fn cost_and_gradient_at_one_point_cost_one_rvd() {
    let mesh = shape("sphere");
    let domain = CvtDomain::isotropic(&mesh).expect("domain");
    let seeds = placed(&domain, &mesh, 100, 2);
    let problem = EnergyProblem::new(&domain, seeds.len());
    let x: Vec<f64> = seeds.iter().flat_map(|p| p.iter().copied()).collect();
    let mut y = x.clone();
    y[0] += 1e-3;
    let z = x.clone(); // Another vector, the same bits.
    let f = problem.cost(&x).expect("cost");
    let g = problem.gradient(&x).expect("gradient");
    assert_eq!(problem.evaluations(), 1, "cost then gradient at one point");
    assert_eq!(problem.gradient(&z).expect("gradient"), g);
    assert_eq!(problem.cost(&x).expect("cost"), f);
    assert_eq!(problem.evaluations(), 1, "asking again");
    problem.gradient(&y).expect("gradient");
    problem.cost(&y).expect("cost");
    assert_eq!(problem.evaluations(), 2, "a new point");
    problem.cost(&x).expect("cost");
    assert_eq!(
        problem.evaluations(),
        2,
        "the earlier point is still cached"
    );
    // A different point by one bit is a different point.
    let mut w = x.clone();
    w[2] = f64::from_bits(w[2].to_bits() + 1);
    problem.cost(&w).expect("cost");
    assert_eq!(problem.evaluations(), 3, "one bit apart");
    // The cache answers with the bits of the original evaluation: ‖∇F‖ of a fresh problem.
    let fresh = EnergyProblem::new(&domain, seeds.len());
    assert_eq!(fresh.gradient(&x).expect("gradient"), g);
}

#[test]
fn lbfgs_uses_one_rvd_per_distinct_point() {
    let mesh = shape("sphere");
    let domain = CvtDomain::isotropic(&mesh).expect("domain");
    let seeds = placed(&domain, &mesh, 300, 8);
    let settings = LbfgsSettings {
        iterations: 15,
        memory: 7,
        stop: NO_STOP,
    };
    let out = domain.lbfgs(seeds, &settings).expect("lbfgs");
    assert_eq!(out.iterations, 15);
    assert_eq!(out.records.len(), 16);
    // Every iteration needs at least its line search's trial point; argmin asks for cost
    // and gradient there and for the gradient again afterwards, which cost no RVD.
    assert!(out.rvd_evaluations >= 16);
    assert!(
        out.rvd_evaluations <= 16 + 15,
        "{} evaluations for 15 iterations",
        out.rvd_evaluations
    );
    for w in out.records.windows(2) {
        assert!(w[1].energy <= w[0].energy, "L-BFGS energy rose: {w:?}");
    }
}

// ---------------------------------------------------------------------------------------
// L-BFGS against Lloyd; the normalised energy.

/// `(Lloyd evaluations, L-BFGS evaluations)` to reach the energy of `lloyd_steps` Lloyd
/// steps; the L-BFGS side is 5 Lloyd steps and then L-BFGS, both ending with projected
/// seeds whose energy is evaluated.
fn lloyd_vs_lbfgs(mesh: &TriMesh, n: usize, lloyd_steps: usize) -> (usize, usize, f64) {
    let seeds = random_surface_points(mesh, n, 31).expect("seeds");
    let (_, lloyd) = optimise(mesh, seeds.clone(), &config(lloyd_steps, 0)).expect("lloyd");
    let target = lloyd.final_energy.expect("evaluated");
    let (_, probe) = optimise(mesh, seeds.clone(), &config(5, lloyd_steps)).expect("probe");
    let first = probe
        .iterations
        .iter()
        .find(|r| r.phase == meniscus_cvt::Phase::Lbfgs && r.energy <= target)
        .map_or(lloyd_steps, |r| r.iteration);
    // Rerun to exactly that many iterations and check the projected result.
    let mut k = first;
    loop {
        let (_, report) = optimise(mesh, seeds.clone(), &config(5, k)).expect("lbfgs");
        if report.final_energy.expect("evaluated") <= target || k >= lloyd_steps {
            return (lloyd.rvd_evaluations, report.rvd_evaluations, target);
        }
        k += 1;
    }
}

fn check_lbfgs_beats_lloyd(name: &str, mesh: &TriMesh, n: usize) {
    let (lloyd, lbfgs, target) = lloyd_vs_lbfgs(mesh, n, 100);
    eprintln!(
        "{name}, {n} seeds: 100 Lloyd steps reach F = {target:.6e} with {lloyd} RVD evaluations, \
         5 Lloyd + L-BFGS with {lbfgs}"
    );
    assert!(
        lbfgs < lloyd,
        "{name}: L-BFGS needed {lbfgs} evaluations, Lloyd {lloyd}"
    );
}

#[test]
fn lbfgs_reaches_100_lloyd_iterations_with_fewer_evaluations() {
    check_lbfgs_beats_lloyd("sphere", &shape("sphere"), 500);
    if slow() {
        check_lbfgs_beats_lloyd("sphere", &shape("sphere64"), 10_000);
        check_lbfgs_beats_lloyd("torus", &shape("torus_fine"), 10_000);
    }
}

/// Normalised energy after 5 Lloyd + 30 L-BFGS from random or stratified seeds, against a
/// bound.
fn check_normalised_energy(name: &str, mesh: &TriMesh, n: usize, stratified: bool, bound: f64) {
    let (seeds, sampling, start) = if stratified {
        let seeds = stratified_surface_points(mesh, n, 77).expect("seeds");
        (seeds, "stratified", 0.2..0.26)
    } else {
        (
            random_surface_points(mesh, n, 77).expect("seeds"),
            "random",
            0.30..0.33,
        )
    };
    let (_, report) = optimise(mesh, seeds, &config(5, 30)).expect("optimise");
    let first = report.iterations[0].normalised_energy;
    let last = report.final_normalised_energy.expect("evaluated");
    eprintln!(
        "{name}, {n} seeds: F·N/A² {first:.5} ({sampling}) → {last:.6} after 5 Lloyd + 30 L-BFGS"
    );
    assert!(
        start.contains(&first),
        "{name}: {sampling} seeds give {first}"
    );
    assert!(last <= bound, "{name}: {last} above {bound}");
}

#[test]
fn normalised_energy_after_5_lloyd_and_30_lbfgs() {
    // geogram reaches 0.1624 after 5 Lloyd + 30 Newton iterations from random seeds (issue
    // 4); regular planar hexagons give 0.1604. The figure depends on the start by a few
    // 1e-5. Measured here: 0.16232 (random) and 0.16237 (stratified) at 2000 seeds; at 10k
    // 0.16249 (random), 0.16229 (stratified), torus 0.16221 (stratified).
    check_normalised_energy("sphere", &shape("sphere64"), 2000, false, 0.1624);
    check_normalised_energy("sphere", &shape("sphere64"), 2000, true, 0.1624);
    if slow() {
        check_normalised_energy("sphere", &shape("sphere64"), 10_000, false, 0.1625);
        check_normalised_energy("sphere", &shape("sphere64"), 10_000, true, 0.1624);
        check_normalised_energy("torus", &shape("torus_fine"), 10_000, true, 0.1624);
    }
}

// ---------------------------------------------------------------------------------------
// Surfaces, threads, configuration.

/// Every output seed lies on the input mesh to 1e-9 of its bounding-box diagonal.
fn check_on_surface(name: &str, mesh: &TriMesh, n: usize, dimension: Dimension) {
    let seeds = random_surface_points(mesh, n, 5).expect("seeds");
    let cfg = CvtConfig {
        dimension,
        ..config(3, 10)
    };
    let (out, report) = optimise(mesh, seeds, &cfg).expect("optimise");
    assert_eq!(out.len(), n);
    let projector = SurfaceProjector::new(mesh).expect("projector");
    let tol = 1e-9 * diagonal(mesh);
    for (i, p) in out.iter().enumerate() {
        let d = projector
            .project(*p)
            .expect("finite")
            .distance_squared
            .sqrt();
        assert!(d <= tol, "{name}: seed {i} is {d} off the surface");
    }
    assert!(
        report.final_energy.expect("evaluated") < report.iterations[0].energy,
        "{name}: no progress"
    );
}

#[test]
fn output_seeds_lie_on_the_surface() {
    check_on_surface(
        "ellipsoid 3-D",
        &shape("ellipsoid"),
        300,
        Dimension::Isotropic,
    );
    check_on_surface(
        "ellipsoid 6-D",
        &shape("ellipsoid"),
        300,
        Dimension::Anisotropic {
            factor: 0.04,
            max_scaled_curvature: None,
        },
    );
    check_on_surface(
        "torus 6-D",
        &shape("torus"),
        400,
        Dimension::Anisotropic {
            factor: 0.04,
            max_scaled_curvature: None,
        },
    );
    check_on_surface(
        "blob 6-D",
        &shape("blob"),
        300,
        Dimension::Anisotropic {
            factor: 0.02,
            max_scaled_curvature: None,
        },
    );
}

fn check_threads(name: &str, mesh: &TriMesh, n: usize, dimension: Dimension) {
    let seeds = random_surface_points(mesh, n, 12).expect("seeds");
    let cfg = CvtConfig {
        dimension,
        ..config(3, 8)
    };
    let run = |threads| {
        in_pool(threads, || {
            optimise(mesh, seeds.clone(), &cfg).expect("optimise")
        })
    };
    let (one, r1) = run(1);
    let (two, r2) = run(2);
    let bits = |v: &[DVec3]| {
        v.iter()
            .flat_map(|p| p.to_array().map(f64::to_bits))
            .collect::<Vec<_>>()
    };
    assert_eq!(
        bits(&one),
        bits(&two),
        "{name}: seeds differ between 1 and 2 threads"
    );
    let energies = |r: &meniscus_cvt::CvtReport| {
        r.iterations
            .iter()
            .map(|i| i.energy.to_bits())
            .collect::<Vec<_>>()
    };
    assert_eq!(energies(&r1), energies(&r2), "{name}: energies differ");
}

#[test]
fn one_and_two_threads_give_the_same_seeds() {
    check_threads("torus 3-D", &shape("torus"), 3000, Dimension::Isotropic);
    check_threads(
        "blob 6-D",
        &shape("blob"),
        2000,
        Dimension::Anisotropic {
            factor: 0.04,
            max_scaled_curvature: None,
        },
    );
}

#[test]
fn density_gathers_seeds_where_it_is_large() {
    // ρ = 16 above a plane, 1 below. Asymptotically seed density scales like ρ^(1/2)
    // (Gersho), four times as many seeds per area above; with few, large cells and seeds that
    // must migrate across the sphere the ratio stays lower, so the test asserts a clear
    // majority above and, exactly, that the density-weighted energy is what was minimised.
    let mesh = shape("sphere");
    let equator = 0.3;
    let rho: Vec<f64> = mesh
        .positions()
        .iter()
        .map(|p| if p.z > equator { 16.0 } else { 1.0 })
        .collect();
    let seeds = random_surface_points(&mesh, 150, 3).expect("seeds");
    let weighted = CvtConfig {
        density: Density::PerVertex(rho.clone()),
        ..config(10, 60)
    };
    let (with_density, _) = optimise(&mesh, seeds.clone(), &weighted).expect("optimise");
    let (without, _) = optimise(&mesh, seeds, &config(10, 60)).expect("optimise");
    let above = with_density.iter().filter(|p| p.z > equator).count() as f64;
    let ratio = above / (with_density.len() as f64 - above);
    let judge = CvtDomain::isotropic(&mesh)
        .expect("domain")
        .with_density(rho)
        .expect("density");
    let energy = |s: &[DVec3]| {
        let p: Vec<Point<3>> = s.iter().map(|x| x.to_array()).collect();
        judge.evaluate(&p).expect("evaluate").energy
    };
    let (fw, fu) = (energy(&with_density), energy(&without));
    eprintln!("density 16 vs 1: seed ratio {ratio}; weighted energy {fw} vs {fu} without density");
    assert!(ratio > 1.5, "seed ratio above/below {ratio}");
    assert!(
        fw < 0.9 * fu,
        "weighted energy {fw}, uniform optimum gives {fu}"
    );
}

#[test]
fn config_parses_with_defaults_and_refuses_unknown_fields() {
    let default: CvtConfig = serde_json::from_str("{}").expect("empty config");
    assert_eq!(default, CvtConfig::default());
    assert_eq!(
        (
            default.lloyd_iterations,
            default.lbfgs_iterations,
            default.lbfgs_memory,
            default.lloyd_over_relaxation
        ),
        (5, 30, 7, 1.8)
    );
    let text = r#"{"lbfgs_iterations": 12, "dimension": {"Anisotropic": {"factor": 0.04}},
                   "stop": {"relative_gradient": 1e-6}}"#;
    let parsed: CvtConfig = serde_json::from_str(text).expect("config");
    assert_eq!(parsed.lbfgs_iterations, 12);
    assert_eq!(
        parsed.dimension,
        Dimension::Anisotropic {
            factor: 0.04,
            max_scaled_curvature: None
        }
    );
    assert_eq!(parsed.stop.relative_gradient, 1e-6);
    assert_eq!(
        parsed.stop.relative_energy_change,
        StopRules::default().relative_energy_change
    );
    let round: CvtConfig =
        serde_json::from_str(&serde_json::to_string(&parsed).expect("json")).expect("back");
    assert_eq!(round, parsed);
    for bad in [
        r#"{"lloyd": 3}"#,
        r#"{"stop": {"gradient": 1}}"#,
        r#"{"dimension": {"Anisotropic": {"s": 1}}}"#,
    ] {
        assert!(
            serde_json::from_str::<CvtConfig>(bad).is_err(),
            "accepted {bad}"
        );
    }
}

#[test]
fn bad_input_gets_a_typed_error() {
    let mesh = shape("sphere");
    let seeds = random_surface_points(&mesh, 50, 1).expect("seeds");
    let run = |seeds: Vec<DVec3>, cfg: &CvtConfig| optimise(&mesh, seeds, cfg).err();
    assert_eq!(run(vec![], &config(1, 1)), Some(CvtError::NoSeeds));
    let mut nan = seeds.clone();
    nan[7].y = f64::NAN;
    assert_eq!(
        run(nan, &config(1, 1)),
        Some(CvtError::NonFiniteSeed { seed: 7 })
    );
    let cfg = CvtConfig {
        lbfgs_memory: 0,
        ..CvtConfig::default()
    };
    assert_eq!(
        run(seeds.clone(), &cfg),
        Some(CvtError::BadConfig {
            field: "lbfgs_memory"
        })
    );
    for omega in [0.0, 2.0, f64::NAN] {
        let cfg = CvtConfig {
            lloyd_over_relaxation: omega,
            ..CvtConfig::default()
        };
        assert_eq!(
            run(seeds.clone(), &cfg),
            Some(CvtError::BadConfig {
                field: "lloyd_over_relaxation"
            }),
            "omega {omega}"
        );
    }
    let cfg = CvtConfig {
        dimension: Dimension::Anisotropic {
            factor: -1.0,
            max_scaled_curvature: None,
        },
        ..CvtConfig::default()
    };
    assert_eq!(
        run(seeds.clone(), &cfg),
        Some(CvtError::BadConfig {
            field: "dimension.factor"
        })
    );
    let cfg = CvtConfig {
        density: Density::PerVertex(vec![1.0; 3]),
        ..CvtConfig::default()
    };
    assert_eq!(
        run(seeds.clone(), &cfg),
        Some(CvtError::DensityLength {
            expected: mesh.vertex_count(),
            found: 3
        })
    );
    let cfg = CvtConfig {
        stop: StopRules {
            relative_gradient: f64::NAN,
            ..StopRules::default()
        },
        ..CvtConfig::default()
    };
    assert_eq!(
        run(seeds, &cfg),
        Some(CvtError::BadConfig {
            field: "stop.relative_gradient"
        })
    );
}

#[test]
fn stop_rules_end_a_phase_early() {
    let mesh = shape("sphere");
    let seeds = random_surface_points(&mesh, 200, 6).expect("seeds");
    let cfg = CvtConfig {
        lloyd_iterations: 50,
        lbfgs_iterations: 50,
        stop: StopRules {
            relative_gradient: 0.5,
            relative_energy_change: 0.0,
        },
        ..CvtConfig::default()
    };
    let (_, report) = optimise(&mesh, seeds, &cfg).expect("optimise");
    assert!(
        report.lloyd.iterations < 50,
        "Lloyd ran {}",
        report.lloyd.iterations
    );
    assert!(
        report.lbfgs.iterations < 50,
        "L-BFGS ran {}",
        report.lbfgs.iterations
    );
    let lloyd: Vec<_> = report
        .iterations
        .iter()
        .filter(|r| r.phase == meniscus_cvt::Phase::Lloyd)
        .collect();
    let last = lloyd.last().expect("records");
    assert!(last.gradient_norm <= 0.5 * lloyd[0].gradient_norm);
}
