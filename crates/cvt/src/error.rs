//! The error type of the optimiser.

use std::fmt;

use meniscus_rvd::RvdError;

/// Why an optimisation (or a projector, or a sampler) refused its input. Every variant names
/// the offending item.
#[derive(Clone, Debug, PartialEq)]
pub enum CvtError {
    /// The mesh has no triangle.
    EmptyMesh,
    /// The mesh's total area is zero or not finite, so nothing can be sampled or normalised.
    DegenerateMesh {
        /// The area found.
        area: f64,
    },
    /// Mesh vertex `vertex` has a non-finite coordinate.
    NonFiniteVertex {
        /// Index of the vertex.
        vertex: usize,
    },
    /// Triangle `triangle` refers to a vertex that does not exist.
    BadTriangle {
        /// Index of the triangle.
        triangle: usize,
        /// The offending vertex index.
        vertex: u32,
    },
    /// No seed was given.
    NoSeeds,
    /// Seed `seed` has a non-finite coordinate (in the input, or reached during the run).
    NonFiniteSeed {
        /// Index of the seed.
        seed: usize,
    },
    /// A configuration value is out of its documented range.
    BadConfig {
        /// Which field.
        field: &'static str,
    },
    /// The per-vertex density does not have one value per mesh vertex.
    DensityLength {
        /// Mesh vertices.
        expected: usize,
        /// Density values given.
        found: usize,
    },
    /// argmin failed (an internal error of the solver, not of the input).
    Optimiser {
        /// argmin's message.
        message: String,
    },
    /// The RVD kernel refused the surface or the seeds.
    Rvd(RvdError),
}

impl fmt::Display for CvtError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CvtError::EmptyMesh => write!(f, "the mesh has no triangle"),
            CvtError::DegenerateMesh { area } => {
                write!(f, "the mesh area ({area}) is zero or not finite")
            }
            CvtError::NonFiniteVertex { vertex } => {
                write!(f, "mesh vertex {vertex} has a non-finite coordinate")
            }
            CvtError::BadTriangle { triangle, vertex } => {
                write!(f, "triangle {triangle} refers to missing vertex {vertex}")
            }
            CvtError::NoSeeds => write!(f, "no seed was given"),
            CvtError::NonFiniteSeed { seed } => {
                write!(f, "seed {seed} has a non-finite coordinate")
            }
            CvtError::BadConfig { field } => {
                write!(f, "configuration field `{field}` is out of range")
            }
            CvtError::DensityLength { expected, found } => write!(
                f,
                "density: expected one value per mesh vertex ({expected}), found {found}"
            ),
            CvtError::Optimiser { message } => write!(f, "optimiser: {message}"),
            CvtError::Rvd(e) => write!(f, "restricted Voronoi diagram: {e}"),
        }
    }
}

impl std::error::Error for CvtError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            CvtError::Rvd(e) => Some(e),
            _ => None,
        }
    }
}

impl From<RvdError> for CvtError {
    fn from(e: RvdError) -> Self {
        CvtError::Rvd(e)
    }
}
