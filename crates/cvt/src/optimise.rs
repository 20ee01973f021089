//! The entry point [`optimise`]: Lloyd, then L-BFGS, then the final projection, in 3-D or 6-D.

use std::time::Instant;

use glam::DVec3;
use meniscus_mesh::TriMesh;
use meniscus_rvd::{Point, spatial_part};

use crate::domain::{gradient_norm, relaxed_targets};
use crate::report::{CvtReport, IterationRecord, Phase, PhaseReport};
use crate::{CvtConfig, CvtDomain, CvtError, Dimension, LbfgsSettings};

/// Optimises `seeds` (3-D points, normally on the mesh) into a centroidal Voronoi
/// tessellation of `mesh`: `config.lloyd_iterations` Lloyd steps (all but the first
/// over-relaxed by `config.lloyd_over_relaxation`), then
/// `config.lbfgs_iterations` L-BFGS iterations from the last Lloyd step's cell centroids,
/// in 3-D or in the 6-D lifted space. The seeds are first projected onto the mesh (and
/// lifted in 6-D); every output seed is a point of the mesh (the nearest to where the
/// optimiser left it), in input order.
///
/// Fails on a bad configuration, no seed, a non-finite seed (naming it), an empty or
/// degenerate mesh, a density of the wrong length, or an RVD error.
pub fn optimise(
    mesh: &TriMesh,
    seeds: Vec<DVec3>,
    config: &CvtConfig,
) -> Result<(Vec<DVec3>, CvtReport), CvtError> {
    config.validate()?;
    if seeds.is_empty() {
        return Err(CvtError::NoSeeds);
    }
    if let Some(seed) = seeds.iter().position(|p| !p.is_finite()) {
        return Err(CvtError::NonFiniteSeed { seed });
    }
    match config.dimension {
        Dimension::Isotropic => {
            let domain = CvtDomain::isotropic(mesh)?.with_density_of(&config.density)?;
            run(&domain, &seeds, config)
        }
        Dimension::Anisotropic {
            factor,
            max_scaled_curvature,
        } => {
            let (lo, hi) = mesh.bounding_box().ok_or(CvtError::EmptyMesh)?;
            let scale = factor * (hi - lo).length();
            let domain = CvtDomain::anisotropic_capped(mesh, scale, max_scaled_curvature)?
                .with_density_of(&config.density)?;
            run(&domain, &seeds, config)
        }
    }
}

/// The optimisation on a prepared domain (build it once to optimise several seed sets on one
/// surface), seeds in and out as 3-D points. The domain's dimension and density stand:
/// `config.dimension` and `config.density` are not read.
pub fn optimise_on<const D: usize>(
    domain: &CvtDomain<D>,
    seeds: &[DVec3],
    config: &CvtConfig,
) -> Result<(Vec<DVec3>, CvtReport), CvtError> {
    config.validate()?;
    if seeds.is_empty() {
        return Err(CvtError::NoSeeds);
    }
    run(domain, seeds, config)
}

fn run<const D: usize>(
    domain: &CvtDomain<D>,
    seeds: &[DVec3],
    config: &CvtConfig,
) -> Result<(Vec<DVec3>, CvtReport), CvtError> {
    let start = Instant::now();
    let n = seeds.len();
    let mut hints = vec![u32::MAX; n];
    let mut lifted: Vec<Point<D>> = seeds
        .iter()
        .map(|p| {
            let mut q = [0.0; D];
            q[..3].copy_from_slice(&p.to_array());
            q
        })
        .collect();
    let t0 = Instant::now();
    lifted = domain.place_all(&lifted, &mut hints)?;
    let mut lloyd = PhaseReport {
        projection_seconds: t0.elapsed().as_secs_f64(),
        ..PhaseReport::default()
    };
    let mut records: Vec<IterationRecord> = Vec::new();
    let mut evaluations = 0;

    // Lloyd: record k is the state before step k.
    let stop = config.stop;
    let (mut e0, mut g0, mut e_prev) = (0.0, 0.0, f64::INFINITY);
    // The centroids of the last step taken: where L-BFGS starts (see below).
    let mut centroids: Option<Vec<Point<D>>> = None;
    for k in 0..config.lloyd_iterations {
        // The first step starts from random seeds: plain Lloyd, then over-relaxed.
        let omega = if k == 0 {
            1.0
        } else {
            config.lloyd_over_relaxation
        };
        // The step of `CvtDomain::lloyd_step_relaxed`, its placement left until it is known
        // to be needed.
        let t1 = Instant::now();
        let moments = domain.evaluate(&lifted)?;
        evaluations += 1;
        lloyd.rvd_seconds += t1.elapsed().as_secs_f64();
        let (energy, gradient_norm) = (moments.energy, gradient_norm(&moments.gradient));
        records.push(IterationRecord {
            phase: Phase::Lloyd,
            iteration: k,
            energy,
            gradient_norm,
            normalised_energy: domain.normalised_energy(energy, n),
            rvd_evaluations: evaluations,
            seconds: start.elapsed().as_secs_f64(),
        });
        if k == 0 {
            (e0, g0) = (energy, gradient_norm);
        } else if gradient_norm <= stop.relative_gradient * g0
            || e_prev - energy <= stop.relative_energy_change * e0
        {
            // The current seeds already satisfy the stop rule: keep them, not the step.
            break;
        }
        e_prev = energy;
        // L-BFGS starts from the last step's centroids: that step's seeds would go unused,
        // so they are not placed (the placements' triangle hints only make later ones
        // faster, never different).
        if k + 1 < config.lloyd_iterations || config.lbfgs_iterations == 0 {
            let t2 = Instant::now();
            lifted = domain.place_all(
                &relaxed_targets(&lifted, &moments.centroids, omega),
                &mut hints,
            )?;
            lloyd.projection_seconds += t2.elapsed().as_secs_f64();
        }
        centroids = Some(moments.centroids);
        lloyd.iterations += 1;
    }
    lloyd.rvd_evaluations = evaluations;
    lloyd.seconds = start.elapsed().as_secs_f64();

    // L-BFGS, then back onto the surface. It starts from the last Lloyd step's centroids,
    // not from their projections: L-BFGS lets the seeds leave the surface, and a CVT's
    // centroids lie off it (inside a convex part), so starting on the surface would spend
    // its first steps, and the curvature pairs they leave in its memory, on moving the
    // seeds back. Measured on a 288,000-triangle sphere at 10k seeds, 5 Lloyd + 30 L-BFGS,
    // three starts: F·N/A² 3e-5 lower, 0.3–0.7 points more vertices of valence 6.
    let mut lbfgs = PhaseReport::default();
    let mut termination = None;
    if config.lbfgs_iterations > 0 {
        let t0 = Instant::now();
        let outcome = domain.lbfgs(
            centroids.take().unwrap_or(lifted),
            &LbfgsSettings {
                iterations: config.lbfgs_iterations,
                memory: config.lbfgs_memory,
                stop,
            },
        )?;
        let offset = start.elapsed().as_secs_f64() - t0.elapsed().as_secs_f64();
        records.extend(outcome.records.iter().map(|r| IterationRecord {
            rvd_evaluations: r.rvd_evaluations + evaluations,
            seconds: r.seconds + offset,
            ..*r
        }));
        evaluations += outcome.rvd_evaluations;
        let t1 = Instant::now();
        lifted = domain.place_all(&outcome.seeds, &mut hints)?;
        lbfgs = PhaseReport {
            iterations: outcome.iterations,
            rvd_evaluations: outcome.rvd_evaluations,
            seconds: t0.elapsed().as_secs_f64(),
            rvd_seconds: outcome.rvd_seconds,
            projection_seconds: t1.elapsed().as_secs_f64(),
        };
        termination = Some(outcome.termination);
    }

    let final_energy = if config.evaluate_final {
        evaluations += 1;
        Some(domain.evaluate(&lifted)?.energy)
    } else {
        None
    };
    let report = CvtReport {
        seeds: n,
        dimension: D,
        area: domain.area(),
        iterations: records,
        lloyd,
        lbfgs,
        lbfgs_termination: termination,
        final_energy,
        final_normalised_energy: final_energy.map(|e| domain.normalised_energy(e, n)),
        rvd_evaluations: evaluations,
        seconds: start.elapsed().as_secs_f64(),
    };
    Ok((lifted.iter().map(spatial_part).collect(), report))
}
