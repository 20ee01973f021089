//! One remeshing of a surface: seeds optimised into a restricted CVT (meniscus-cvt), the
//! topological ball property enforced by seed insertion and the dual built
//! (meniscus-topology). The front tracker runs it on every advected surface; `cargo xtask
//! remesh` runs it on a file.

use std::any::Any;
use std::fmt;
use std::sync::Arc;
use std::time::Instant;

use glam::DVec3;
use meniscus_cvt::{CvtConfig, CvtDomain, CvtError, CvtReport, Dimension, optimise_on};
use meniscus_mesh::Adjacency;
use meniscus_mesh::TriMesh;
use meniscus_mesh::quality::{angles_deg, smallest_angle_deg};
use meniscus_rvd::{Diagram, Point, RvdConfig, RvdError, VoronoiSeeds};
use meniscus_topology::{ConformationConfig, DualError, FixReport, conform_prepared, dual_surface};
use serde::{Deserialize, Serialize};

/// Parameters of one remeshing.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RemeshConfig {
    /// The CVT optimisation (iterations, isotropic or anisotropic, density).
    pub cvt: CvtConfig,
    /// The budget of the ball-property repair.
    pub conformation: ConformationConfig,
    /// More CVT rounds when the dual comes out with a small angle (default `None`: the
    /// iterations of `cvt` only).
    pub quality_guard: Option<QualityGuard>,
}

/// Further CVT rounds for a remeshing whose dual has a triangle with a small angle: the
/// optimisation is resumed from the dual's vertices (repair seeds included; those of the
/// small-angle triangles first moved to the mean of their neighbours), then repaired and
/// dualised again, until the smallest angle is reached or the rounds run out; the dual with
/// the largest smallest angle is kept. A CVT that stopped short of convergence, where a
/// density or a fresh sampling moved many seeds, is what leaves such triangles; most steps
/// of a tracking run never need a round.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct QualityGuard {
    /// The smallest angle, in degrees, a dual may have without another round (default 30).
    pub min_angle_deg: f64,
    /// Rounds allowed (default 4).
    pub max_rounds: usize,
    /// Lloyd iterations per round (default 2).
    pub lloyd_iterations: usize,
    /// L-BFGS iterations per round (default 4).
    pub lbfgs_iterations: usize,
}

impl Default for QualityGuard {
    fn default() -> Self {
        Self {
            min_angle_deg: 30.0,
            max_rounds: 4,
            lloyd_iterations: 2,
            lbfgs_iterations: 4,
        }
    }
}

/// Wall time of each remeshing phase, in seconds.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct RemeshTimings {
    /// Building the RVD surface and the projection BVH.
    pub prepare: f64,
    /// Lloyd and L-BFGS.
    pub cvt: f64,
    /// Ball-property check and repair.
    pub conformation: f64,
    /// Building the dual surface.
    pub dual: f64,
}

/// What a remeshing did.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RemeshReport {
    /// The CVT optimisation.
    pub cvt: CvtReport,
    /// The ball-property repair of the dual kept (the first one, or the guard's best).
    pub conformation: FixReport,
    /// The smallest angle of the best dual so far before each round of the quality guard, in
    /// degrees (empty when no round ran).
    pub guard_rounds: Vec<f64>,
    /// Seeds given.
    pub input_seeds: usize,
    /// Vertices of the new surface.
    pub vertices: usize,
    /// Triangles of the new surface.
    pub triangles: usize,
    /// Wall time per phase.
    pub timings: RemeshTimings,
}

/// A remeshed surface and the seeds it is the dual of.
#[derive(Clone, Debug)]
pub struct Remeshed {
    /// The new surface: closed, oriented, manifold (checked by `TriMesh::try_new`).
    pub mesh: TriMesh,
    /// The seed of each vertex (its position, on the input surface), for the volume stage.
    pub seeds: Vec<DVec3>,
    /// [`Remeshed::seeds`] prepared for the kernel by the conformation check's last diagram,
    /// when its seeds are exactly these (isotropic remeshing, no seed without a dual vertex):
    /// the volume stage's diagrams then need no preparation of their own.
    pub prepared_seeds: Option<Arc<VoronoiSeeds<3>>>,
    /// The diagram of [`Remeshed::seeds`] on the input surface (the conformation check's
    /// last), under the same condition: the volume stage reads its pieces on `S_adv` instead
    /// of computing them.
    pub seeds_diagram: Option<Arc<Diagram<'static, 3>>>,
    /// What was done.
    pub report: RemeshReport,
}

/// Why a remeshing failed.
#[derive(Clone, Debug, PartialEq)]
pub enum RemeshError {
    /// The CVT optimisation failed.
    Cvt(CvtError),
    /// The RVD kernel refused the seeds of the repair.
    Rvd(RvdError),
    /// The dual is not a closed manifold, even after the repair (whose report is given).
    Dual {
        /// Why the dual failed.
        error: DualError,
        /// What the repair did and what it left.
        conformation: Box<FixReport>,
    },
}

impl fmt::Display for RemeshError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RemeshError::Cvt(e) => write!(f, "CVT: {e}"),
            RemeshError::Rvd(e) => write!(f, "restricted Voronoi diagram: {e}"),
            RemeshError::Dual {
                error,
                conformation,
            } => write!(
                f,
                "dual surface: {error} (ball property {} after {} repair round(s))",
                if conformation.conforming {
                    "holds"
                } else {
                    "still violated"
                },
                conformation.rounds.len()
            ),
        }
    }
}

impl std::error::Error for RemeshError {}

impl From<CvtError> for RemeshError {
    fn from(e: CvtError) -> Self {
        RemeshError::Cvt(e)
    }
}

impl From<RvdError> for RemeshError {
    fn from(e: RvdError) -> Self {
        RemeshError::Rvd(e)
    }
}

/// Remeshes `surface` with `seeds` as the starting samples (any points; they are first
/// placed on the surface). The result's vertices are the optimised seeds, plus those the
/// repair inserted, less those whose cell came out empty.
pub fn remesh(
    surface: &TriMesh,
    seeds: &[DVec3],
    config: &RemeshConfig,
) -> Result<Remeshed, RemeshError> {
    let started = Instant::now();
    match config.cvt.dimension {
        Dimension::Isotropic => {
            let domain = CvtDomain::isotropic(surface)?.with_density_of(&config.cvt.density)?;
            remesh_on(&domain, seeds, config, started)
        }
        Dimension::Anisotropic {
            factor,
            max_scaled_curvature,
        } => {
            let (lo, hi) = surface.bounding_box().ok_or(CvtError::EmptyMesh)?;
            let scale = factor * (hi - lo).length();
            let domain = CvtDomain::anisotropic_capped(surface, scale, max_scaled_curvature)?
                .with_density_of(&config.cvt.density)?;
            remesh_on(&domain, seeds, config, started)
        }
    }
}

fn remesh_on<const D: usize>(
    domain: &CvtDomain<D>,
    seeds: &[DVec3],
    config: &RemeshConfig,
    started: Instant,
) -> Result<Remeshed, RemeshError> {
    let prepare = started.elapsed().as_secs_f64();
    let mut timings = RemeshTimings {
        prepare,
        ..RemeshTimings::default()
    };
    let Dualised {
        mut mesh,
        mut conformation,
        cvt,
        mut prepared,
        mut diagram,
    } = optimise_and_dualise(
        domain,
        seeds,
        &config.cvt,
        &config.conformation,
        &mut timings,
    )?;
    let mut guard_rounds = Vec::new();
    if let Some(guard) = &config.quality_guard {
        let resumed = CvtConfig {
            lloyd_iterations: guard.lloyd_iterations,
            lbfgs_iterations: guard.lbfgs_iterations,
            evaluate_final: false,
            ..config.cvt.clone()
        };
        // Each round resumes from the previous round's dual; the dual with the largest
        // smallest angle is kept (`latest` holds the previous one when it was not).
        let mut best_angle = smallest_angle_deg(&mesh);
        let mut latest: Option<TriMesh> = None;
        while best_angle < guard.min_angle_deg && guard_rounds.len() < guard.max_rounds {
            guard_rounds.push(best_angle);
            let from = relax_small_angles(latest.as_ref().unwrap_or(&mesh), guard.min_angle_deg);
            let round =
                optimise_and_dualise(domain, &from, &resumed, &config.conformation, &mut timings)?;
            let angle = smallest_angle_deg(&round.mesh);
            if angle > best_angle {
                best_angle = angle;
                mesh = round.mesh;
                conformation = round.conformation;
                prepared = round.prepared;
                diagram = round.diagram;
                latest = None;
            } else {
                latest = Some(round.mesh);
            }
        }
    }
    // The dual's vertices are the (spatial parts of the) seeds themselves.
    let seeds_out: Vec<DVec3> = mesh.positions().to_vec();
    let (prepared_seeds, seeds_diagram) = match prepared {
        Some(p)
            if p.len() == seeds_out.len()
                && p.points()
                    .iter()
                    .zip(&seeds_out)
                    .all(|(a, b)| *a == b.to_array()) =>
        {
            (Some(Arc::new(p)), diagram.map(Arc::new))
        }
        _ => (None, None),
    };
    let report = RemeshReport {
        cvt,
        conformation,
        guard_rounds,
        input_seeds: seeds.len(),
        vertices: mesh.vertex_count(),
        triangles: mesh.triangle_count(),
        timings,
    };
    Ok(Remeshed {
        mesh,
        seeds: seeds_out,
        prepared_seeds,
        seeds_diagram,
        report,
    })
}

/// The vertices of `mesh`, those of every triangle with an angle below `min_angle_deg` moved
/// to the mean of their neighbours: a CVT resumed from the mesh as it is can settle back into
/// the same local minimum, and this nudges it out (the CVT puts the points back on the
/// surface). A mesh without edge adjacency (never a dual, which is manifold) is returned
/// unchanged.
fn relax_small_angles(mesh: &TriMesh, min_angle_deg: f64) -> Vec<DVec3> {
    let positions = mesh.positions();
    let mut moved = positions.to_vec();
    let Ok(adjacency) = Adjacency::try_new(mesh) else {
        return moved;
    };
    let mut bad = vec![false; positions.len()];
    for t in 0..mesh.triangle_count() {
        if angles_deg(mesh.triangle_corners(t))
            .iter()
            .any(|&a| a < min_angle_deg)
        {
            for v in mesh.triangles()[t] {
                bad[v as usize] = true;
            }
        }
    }
    for (v, p) in moved.iter_mut().enumerate() {
        let ring = adjacency.vertex_neighbors(v);
        if bad[v] && !ring.is_empty() {
            *p = ring.iter().map(|&u| positions[u as usize]).sum::<DVec3>() / ring.len() as f64;
        }
    }
    moved
}

/// A CVT's dual and what was done to make it.
struct Dualised {
    mesh: TriMesh,
    conformation: FixReport,
    cvt: CvtReport,
    /// The conformation check's final seeds prepared, when they are spatial (`D = 3`).
    prepared: Option<VoronoiSeeds<3>>,
    /// Their diagram (the check's last), under the same condition.
    diagram: Option<Diagram<'static, 3>>,
}

/// `value` as its `R^3` type `U`, when it is one (`D = 3`).
fn spatial<T: Any, U: Any>(value: T) -> Option<U> {
    let any: Box<dyn Any> = Box::new(value);
    any.downcast::<U>().ok().map(|value| *value)
}

/// One CVT optimisation from `seeds`, the ball-property repair and the dual, adding their
/// times to `timings`.
fn optimise_and_dualise<const D: usize>(
    domain: &CvtDomain<D>,
    seeds: &[DVec3],
    cvt: &CvtConfig,
    conformation: &ConformationConfig,
    timings: &mut RemeshTimings,
) -> Result<Dualised, RemeshError> {
    let t = Instant::now();
    let (optimised, report) = optimise_on(domain, seeds, cvt)?;
    timings.cvt += t.elapsed().as_secs_f64();

    let t = Instant::now();
    let as_points: Vec<Point<D>> = optimised
        .iter()
        .map(|p| {
            let mut q = [0.0; D];
            q[..3].copy_from_slice(&p.to_array());
            q
        })
        .collect();
    // The optimiser's seeds lie on the surface; placing them again lifts them in 6-D.
    let mut hints = vec![u32::MAX; as_points.len()];
    let lifted = domain.place_all(&as_points, &mut hints)?;
    // Moved from the seeds of the optimiser's last evaluation, which lie near these.
    let (conformed, last) = conform_prepared(
        domain.surface(),
        domain.prepared_seeds(&lifted)?,
        &RvdConfig::default(),
        conformation,
    )?;
    timings.conformation += t.elapsed().as_secs_f64();

    let t = Instant::now();
    let dual =
        dual_surface(&conformed.combinatorics, &conformed.seeds, &|p| p).map_err(|error| {
            RemeshError::Dual {
                error,
                conformation: Box::new(conformed.report.clone()),
            }
        })?;
    timings.dual += t.elapsed().as_secs_f64();
    Ok(Dualised {
        mesh: dual.into_mesh(),
        conformation: conformed.report,
        cvt: report,
        prepared: spatial(last.prepared),
        // Owned (a copy of the surface) only where it will be read.
        diagram: (D == 3)
            .then(|| last.diagram.into_owned())
            .and_then(spatial),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use meniscus_mesh::generators::icosphere;

    /// Pulling one vertex almost onto a neighbour makes small angles around it: exactly the
    /// vertices of those triangles move, each to the mean of its neighbours.
    #[test]
    fn relaxation_moves_exactly_the_vertices_of_small_angle_triangles() {
        let mut mesh = icosphere(DVec3::ZERO, 1.0, 4);
        let adjacency = Adjacency::try_new(&mesh).expect("adjacency");
        let neighbour = adjacency.vertex_neighbors(0)[0] as usize;
        let pulled = mesh.positions()[0].lerp(mesh.positions()[neighbour], 0.9);
        mesh.positions_mut()[0] = pulled;
        let positions = mesh.positions().to_vec();
        let mut bad = vec![false; positions.len()];
        for t in 0..mesh.triangle_count() {
            if angles_deg(mesh.triangle_corners(t))
                .iter()
                .any(|&a| a < 30.0)
            {
                mesh.triangles()[t]
                    .iter()
                    .for_each(|&v| bad[v as usize] = true);
            }
        }
        assert!(bad[0] && bad.iter().filter(|&&b| !b).count() > positions.len() / 2);
        let moved = relax_small_angles(&mesh, 30.0);
        for v in 0..positions.len() {
            let ring = adjacency.vertex_neighbors(v);
            let mean =
                ring.iter().map(|&u| positions[u as usize]).sum::<DVec3>() / ring.len() as f64;
            let expected = if bad[v] { mean } else { positions[v] };
            assert_eq!(moved[v], expected, "vertex {v}");
        }
        assert!(smallest_angle_deg(&mesh) < 30.0);
        assert_eq!(relax_small_angles(&mesh, 0.0), positions);
    }

    /// Isotropic remeshing hands the volume stage its seeds prepared and their diagram on the
    /// input surface (the same bits as computing it again); anisotropic remeshing neither.
    #[test]
    fn isotropic_remeshing_hands_over_its_seeds_diagram() {
        let mesh = icosphere(DVec3::ZERO, 1.0, 3);
        let seeds: Vec<DVec3> = mesh.positions().iter().step_by(3).copied().collect();
        let mut config = RemeshConfig::default();
        config.cvt.lloyd_iterations = 2;
        config.cvt.lbfgs_iterations = 2;
        let remeshed = remesh(&mesh, &seeds, &config).expect("remesh");
        let prepared = remeshed.prepared_seeds.as_deref().expect("prepared seeds");
        let diagram = remeshed.seeds_diagram.as_deref().expect("diagram");
        let points: Vec<[f64; 3]> = remeshed.seeds.iter().map(|p| p.to_array()).collect();
        assert_eq!(diagram.seeds(), &points[..]);
        let surface = meniscus_rvd::Surface::from_mesh(&mesh).expect("surface");
        assert_eq!(diagram.surface().points(), surface.points());
        assert_eq!(diagram.surface().triangles(), surface.triangles());
        let again = Diagram::of_prepared(&surface, prepared);
        assert_eq!(diagram.combinatorics(), again.combinatorics());
        assert_eq!(diagram.piece_count(), again.piece_count());

        config.cvt.dimension = Dimension::Anisotropic {
            factor: 0.1,
            max_scaled_curvature: None,
        };
        let lifted = remesh(&mesh, &seeds, &config).expect("anisotropic remesh");
        assert!(lifted.prepared_seeds.is_none() && lifted.seeds_diagram.is_none());
    }
}
