//! What the mutating filters ([`crate::refine`], [`crate::collapse`], [`crate::flip`],
//! [`crate::smooth`]) share: one error type and the checks of the inputs they have in common.

use std::fmt;

use crate::MeshError;

/// Why a mutating filter could not change a mesh. Each names the input at fault.
#[derive(Clone, Debug, PartialEq)]
pub enum FilterError {
    /// The upper edge length bound is not a positive finite number.
    InvalidMaxLength {
        /// The bound given.
        value: f64,
    },
    /// The edge length bounds are not finite with `0 <= min_length < max_length`.
    InvalidLengths {
        /// The lower bound given.
        min_length: f64,
        /// The upper bound given.
        max_length: f64,
    },
    /// The normal angle bound is not a finite number in `[0, 90)` degrees.
    InvalidNormalAngle {
        /// The bound given.
        value: f64,
    },
    /// The smoothing step is not in `(0, 1]`.
    InvalidStep {
        /// The step given.
        value: f64,
    },
    /// The spared-vertex mask does not have one entry per vertex.
    SparedLength {
        /// Entries given.
        given: usize,
        /// Vertices of the mesh.
        vertices: usize,
    },
    /// The mesh is not one the filter works on (no edge adjacency, or not closed and
    /// manifold where the filter needs it, or grown past the `u32` index range).
    Mesh(MeshError),
}

impl fmt::Display for FilterError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FilterError::InvalidMaxLength { value } => write!(
                f,
                "the edge length bound {value} is not a positive finite number"
            ),
            FilterError::InvalidLengths {
                min_length,
                max_length,
            } => write!(
                f,
                "the edge length bounds {min_length} and {max_length} are not finite with \
                 0 <= min < max"
            ),
            FilterError::InvalidNormalAngle { value } => write!(
                f,
                "the normal angle bound {value} deg is not a finite angle in [0, 90)"
            ),
            FilterError::InvalidStep { value } => {
                write!(f, "the smoothing step {value} is not in (0, 1]")
            }
            FilterError::SparedLength { given, vertices } => write!(
                f,
                "the spared-vertex mask has {given} entries for {vertices} vertices"
            ),
            FilterError::Mesh(error) => write!(f, "{error}"),
        }
    }
}

impl std::error::Error for FilterError {}

impl From<MeshError> for FilterError {
    fn from(error: MeshError) -> Self {
        FilterError::Mesh(error)
    }
}

/// The cosine of a normal angle bound in degrees, checked to be in `[0, 90)`.
pub(crate) fn normal_bound_cos(degrees: f64) -> Result<f64, FilterError> {
    if degrees.is_finite() && (0.0..90.0).contains(&degrees) {
        Ok(degrees.to_radians().cos())
    } else {
        Err(FilterError::InvalidNormalAngle { value: degrees })
    }
}

/// Checks that a spared-vertex mask, when given, has one entry per vertex.
pub(crate) fn check_spared(spared: Option<&[bool]>, vertices: usize) -> Result<(), FilterError> {
    match spared {
        Some(mask) if mask.len() != vertices => Err(FilterError::SparedLength {
            given: mask.len(),
            vertices,
        }),
        _ => Ok(()),
    }
}
