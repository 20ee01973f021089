//! One remeshing of a surface: seeds optimised into a restricted CVT (meniscus-cvt), the
//! topological ball property enforced by seed insertion and the dual built
//! (meniscus-topology). The front tracker runs it on every advected surface; `cargo xtask
//! remesh` runs it on a file.

use std::fmt;
use std::time::Instant;

use glam::DVec3;
use meniscus_cvt::{CvtConfig, CvtDomain, CvtError, CvtReport, Dimension, optimise_on};
use meniscus_mesh::TriMesh;
use meniscus_rvd::{Point, RvdConfig, RvdError};
use meniscus_topology::{ConformationConfig, DualError, FixReport, conform, dual_surface};
use serde::{Deserialize, Serialize};

/// Parameters of one remeshing.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RemeshConfig {
    /// The CVT optimisation (iterations, isotropic or anisotropic, density).
    pub cvt: CvtConfig,
    /// The budget of the ball-property repair.
    pub conformation: ConformationConfig,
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
    /// The ball-property repair.
    pub conformation: FixReport,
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
        Dimension::Anisotropic { factor } => {
            let (lo, hi) = surface.bounding_box().ok_or(CvtError::EmptyMesh)?;
            let domain = CvtDomain::anisotropic(surface, factor * (hi - lo).length())?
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
    let t = Instant::now();
    let (optimised, cvt) = optimise_on(domain, seeds, &config.cvt)?;
    let cvt_seconds = t.elapsed().as_secs_f64();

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
    let conformed = conform(
        domain.surface(),
        &lifted,
        &RvdConfig::default(),
        &config.conformation,
    )?;
    let conformation_seconds = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let dual =
        dual_surface(&conformed.combinatorics, &conformed.seeds, &|p| p).map_err(|error| {
            RemeshError::Dual {
                error,
                conformation: Box::new(conformed.report.clone()),
            }
        })?;
    let dual_seconds = t.elapsed().as_secs_f64();
    let mesh = dual.into_mesh();
    // The dual's vertices are the (spatial parts of the) seeds themselves.
    let seeds_out: Vec<DVec3> = mesh.positions().to_vec();
    let report = RemeshReport {
        cvt,
        conformation: conformed.report,
        input_seeds: seeds.len(),
        vertices: mesh.vertex_count(),
        triangles: mesh.triangle_count(),
        timings: RemeshTimings {
            prepare,
            cvt: cvt_seconds,
            conformation: conformation_seconds,
            dual: dual_seconds,
        },
    };
    Ok(Remeshed {
        mesh,
        seeds: seeds_out,
        report,
    })
}
