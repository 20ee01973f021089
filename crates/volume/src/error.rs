//! The error type of the crate: every variant names the offending input.

use std::fmt;

use meniscus_rvd::RvdError;

/// Which of the two surfaces an error is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SurfaceRole {
    /// The remeshed surface `S_new` (the one whose vertices move).
    New,
    /// The advected surface `S_adv` (the reference).
    Advected,
}

impl fmt::Display for SurfaceRole {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            SurfaceRole::New => "S_new",
            SurfaceRole::Advected => "S_adv",
        })
    }
}

/// Why local volumes could not be computed or optimised.
#[derive(Clone, Debug, PartialEq)]
pub enum VolumeError {
    /// The seed set is empty.
    NoSeeds,
    /// Seed `seed` has a non-finite coordinate.
    NonFiniteSeed {
        /// Index of the seed.
        seed: usize,
    },
    /// A surface has no triangle.
    EmptySurface {
        /// Which surface.
        surface: SurfaceRole,
    },
    /// A surface vertex has a non-finite coordinate.
    NonFiniteVertex {
        /// Which surface.
        surface: SurfaceRole,
        /// Index of the vertex.
        vertex: usize,
    },
    /// A triangle refers to a vertex that does not exist.
    BadTriangle {
        /// Which surface.
        surface: SurfaceRole,
        /// Index of the triangle.
        triangle: usize,
        /// The missing vertex index.
        vertex: u32,
    },
    /// The origin of the cone volumes is not finite.
    NonFiniteOrigin,
    /// A per-vertex array does not have one entry per vertex of `S_new` (or the volume
    /// sources one per triangle of `S_adv`).
    LengthMismatch {
        /// What the array holds.
        what: &'static str,
        /// Entries expected.
        expected: usize,
        /// Entries given.
        found: usize,
    },
    /// The volume source of triangle `triangle` of `S_adv` is not finite.
    NonFiniteSource {
        /// Index of the triangle.
        triangle: usize,
    },
    /// The offset cap of vertex `vertex` of `S_new` is NaN or negative.
    BadOffsetCap {
        /// Index of the vertex.
        vertex: usize,
        /// Its cap.
        value: f64,
    },
    /// A configuration value is out of its documented range.
    BadConfig {
        /// The field.
        field: &'static str,
        /// The documented range it violates.
        expected: &'static str,
    },
    /// A stored diagram handed in for a surface is not that of the seeds on it: its `what`
    /// (`"seed"`, `"vertex"` or `"triangle"`) number `index` differs (`None`: their counts
    /// differ).
    ForeignDiagram {
        /// Which surface.
        surface: SurfaceRole,
        /// What differs first.
        what: &'static str,
        /// Which one (`None`: the counts differ).
        index: Option<usize>,
    },
    /// The restricted Voronoi diagram of the seeds on a surface failed (the kernel's error
    /// names the seed, vertex or triangle).
    Rvd {
        /// Which surface.
        surface: SurfaceRole,
        /// The kernel's error.
        source: RvdError,
    },
}

impl VolumeError {
    /// `Ok` when `found` entries are the `expected` ones, else [`VolumeError::LengthMismatch`]
    /// naming `what` the array holds.
    pub(crate) fn check_length(
        what: &'static str,
        expected: usize,
        found: usize,
    ) -> Result<(), VolumeError> {
        if found == expected {
            Ok(())
        } else {
            Err(VolumeError::LengthMismatch {
                what,
                expected,
                found,
            })
        }
    }
}

impl fmt::Display for VolumeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            VolumeError::NoSeeds => write!(f, "the seed set is empty"),
            VolumeError::NonFiniteSeed { seed } => {
                write!(f, "seed {seed} has a non-finite coordinate")
            }
            VolumeError::EmptySurface { surface } => write!(f, "{surface} has no triangle"),
            VolumeError::NonFiniteVertex { surface, vertex } => {
                write!(
                    f,
                    "vertex {vertex} of {surface} has a non-finite coordinate"
                )
            }
            VolumeError::BadTriangle {
                surface,
                triangle,
                vertex,
            } => write!(
                f,
                "triangle {triangle} of {surface} refers to missing vertex {vertex}"
            ),
            VolumeError::NonFiniteOrigin => write!(f, "the origin is not finite"),
            VolumeError::LengthMismatch {
                what,
                expected,
                found,
            } => write!(f, "{what}: expected {expected} entries, found {found}"),
            VolumeError::NonFiniteSource { triangle } => {
                write!(
                    f,
                    "the volume source of triangle {triangle} of S_adv is not finite"
                )
            }
            VolumeError::BadOffsetCap { vertex, value } => write!(
                f,
                "the offset cap of vertex {vertex} of S_new is {value}; caps are >= 0"
            ),
            VolumeError::BadConfig { field, expected } => {
                write!(f, "configuration field `{field}` must be {expected}")
            }
            VolumeError::ForeignDiagram {
                surface,
                what,
                index,
            } => match index {
                Some(k) => write!(
                    f,
                    "the stored diagram given for {surface} is not that of its seeds: {what} {k} differs"
                ),
                None => write!(
                    f,
                    "the stored diagram given for {surface} is not that of its seeds: the {what} counts differ"
                ),
            },
            VolumeError::Rvd { surface, source } => {
                write!(f, "restricted Voronoi diagram on {surface}: {source}")
            }
        }
    }
}

impl std::error::Error for VolumeError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            VolumeError::Rvd { source, .. } => Some(source),
            _ => None,
        }
    }
}
