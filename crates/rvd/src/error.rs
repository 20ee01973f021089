//! The error type of the kernel.

use std::fmt;

/// Why a surface or a seed set was refused. Every variant names the offending item.
#[derive(Clone, Debug, PartialEq)]
pub enum RvdError {
    /// The seed set is empty: a Voronoi diagram needs at least one seed.
    NoSeeds,
    /// Seed `seed` has a non-finite coordinate.
    NonFiniteSeed {
        /// Index of the seed in the input order.
        seed: usize,
    },
    /// Seed `seed` has a coordinate whose magnitude exceeds [`crate::MAX_COORDINATE`].
    SeedOutOfRange {
        /// Index of the seed in the input order.
        seed: usize,
    },
    /// More seeds than the kernel can label (indices are `u32` with a few reserved codes).
    TooManySeeds {
        /// Number of seeds given.
        count: usize,
    },
    /// Surface vertex `vertex` has a non-finite coordinate or one out of range.
    BadVertex {
        /// Index of the vertex.
        vertex: usize,
    },
    /// Triangle `triangle` refers to a vertex index that does not exist.
    BadTriangle {
        /// Index of the triangle.
        triangle: usize,
        /// The offending vertex index.
        vertex: u32,
    },
    /// A per-vertex array (normals, density) does not have one entry per surface vertex.
    LengthMismatch {
        /// What the array holds.
        what: &'static str,
        /// Entries expected.
        expected: usize,
        /// Entries given.
        found: usize,
    },
    /// A density value is negative or not finite.
    BadDensity {
        /// Index of the vertex.
        vertex: usize,
    },
    /// A configuration value is out of its documented range.
    BadConfig {
        /// Which field.
        field: &'static str,
    },
}

impl fmt::Display for RvdError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RvdError::NoSeeds => write!(f, "the seed set is empty"),
            RvdError::NonFiniteSeed { seed } => {
                write!(f, "seed {seed} has a non-finite coordinate")
            }
            RvdError::SeedOutOfRange { seed } => {
                write!(f, "seed {seed} has a coordinate out of range")
            }
            RvdError::TooManySeeds { count } => write!(f, "too many seeds ({count})"),
            RvdError::BadVertex { vertex } => {
                write!(
                    f,
                    "surface vertex {vertex} has a non-finite or out-of-range coordinate"
                )
            }
            RvdError::BadTriangle { triangle, vertex } => {
                write!(f, "triangle {triangle} refers to missing vertex {vertex}")
            }
            RvdError::LengthMismatch {
                what,
                expected,
                found,
            } => write!(f, "{what}: expected {expected} entries, found {found}"),
            RvdError::BadDensity { vertex } => {
                write!(f, "density at vertex {vertex} is negative or not finite")
            }
            RvdError::BadConfig { field } => {
                write!(f, "configuration field `{field}` is out of range")
            }
        }
    }
}

impl std::error::Error for RvdError {}
