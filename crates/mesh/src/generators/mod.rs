//! Shape generators for tests, fixtures and benchmarks.
//!
//! Every generator returns a closed, outward-oriented mesh that passes [`TriMesh::try_new`]
//! (positive [`TriMesh::signed_volume`]), with triangles close to equilateral wherever the
//! shape allows, sized from a target edge length:
//!
//! - [`icosphere`], [`icosphere_with_edge`]: geodesic spheres (subdivided icosahedron);
//! - [`ellipsoid`]: a geodesic sphere scaled along the axes;
//! - [`bumpy_blob`]: a geodesic sphere displaced radially by smooth low-frequency waves, with
//!   optional random vertex noise: the "noisy bumpy mesh" of other crates' tests;
//! - [`torus`]: a staggered regular grid on a torus;
//! - [`capsule`] and [`dumbbell`]: surfaces of revolution (rings of near-equilateral
//!   triangles stitched between two poles);
//! - [`cube`]: an axis-aligned cube with subdivided, flat faces (coplanar triangles, right
//!   angles: degenerate-input tests).
//!
//! The shapes with several parameters take a parameter struct with a [`Default`] (and serde
//! derives, for scenario files); invalid parameters give a [`GeneratorError`] naming the
//! parameter. Everything is deterministic: the random parts draw from
//! [`crate::rng::SplitMix64`] with the given seed.

mod blob;
mod cube;
mod icosphere;
mod revolution;
mod torus;

use std::fmt;

use glam::DVec3;

use crate::{MeshError, TriMesh};

pub use blob::{BumpyBlobParams, bumpy_blob};
pub use cube::{CubeParams, cube};
pub use icosphere::{EllipsoidParams, ellipsoid, icosphere, icosphere_with_edge};
pub use revolution::{CapsuleParams, DumbbellParams, capsule, dumbbell};
pub use torus::{TorusParams, torus};

/// The most vertices a generator agrees to build (about 1.5 GB of mesh and scratch): a guard
/// against a target edge length given in the wrong unit.
pub const MAX_GENERATED_VERTICES: usize = 50_000_000;

/// Why a generator could not build its shape.
#[derive(Clone, Debug, PartialEq)]
pub enum GeneratorError {
    /// Parameter `name` has the value `value`, which breaks `requirement`.
    InvalidParameter {
        /// The parameter's field name.
        name: &'static str,
        /// Its value (a count converted to `f64`).
        value: f64,
        /// What the parameter must satisfy.
        requirement: &'static str,
    },
    /// The random vertex noise turned triangle `triangle` over (lower the noise).
    FoldedTriangle {
        /// Index of the triangle.
        triangle: usize,
    },
    /// The generated mesh failed validation: a bug in the generator, reported rather than
    /// returned as an invalid mesh.
    InvalidMesh(MeshError),
}

impl fmt::Display for GeneratorError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            GeneratorError::InvalidParameter {
                name,
                value,
                requirement,
            } => write!(f, "parameter {name} = {value} breaks: {requirement}"),
            GeneratorError::FoldedTriangle { triangle } => {
                write!(f, "the vertex noise folded triangle {triangle} over")
            }
            GeneratorError::InvalidMesh(error) => {
                write!(
                    f,
                    "the generated mesh is invalid (a generator bug): {error}"
                )
            }
        }
    }
}

impl std::error::Error for GeneratorError {}

/// Checks `requirement` on parameter `name`, which must also be finite.
fn require(
    name: &'static str,
    value: f64,
    holds: bool,
    requirement: &'static str,
) -> Result<(), GeneratorError> {
    if value.is_finite() && holds {
        Ok(())
    } else {
        Err(GeneratorError::InvalidParameter {
            name,
            value,
            requirement,
        })
    }
}

fn require_positive(name: &'static str, value: f64) -> Result<(), GeneratorError> {
    require(name, value, value > 0.0, "finite and > 0")
}

fn require_finite_point(name: &'static str, p: DVec3) -> Result<(), GeneratorError> {
    let bad = [p.x, p.y, p.z].into_iter().find(|c| !c.is_finite());
    match bad {
        Some(value) => Err(GeneratorError::InvalidParameter {
            name,
            value,
            requirement: "finite coordinates",
        }),
        None => Ok(()),
    }
}

/// Rejects a target edge that would give more than [`MAX_GENERATED_VERTICES`] vertices on a
/// surface of area `area` (a closed mesh of near-equilateral triangles of edge `h` has about
/// `2 A / (√3 h²)` vertices).
fn require_vertex_budget(area: f64, target_edge: f64) -> Result<(), GeneratorError> {
    let estimate = 2.0 * area / (3f64.sqrt() * target_edge * target_edge);
    require(
        "target_edge",
        target_edge,
        estimate <= MAX_GENERATED_VERTICES as f64,
        "large enough for at most MAX_GENERATED_VERTICES vertices",
    )
}

/// A right-handed orthonormal frame `(e1, e2, axis)` placed at `center`: the local z axis of
/// a generated shape.
#[derive(Clone, Copy, Debug)]
struct Frame {
    center: DVec3,
    e1: DVec3,
    e2: DVec3,
    axis: DVec3,
}

impl Frame {
    fn new(center: DVec3, axis: DVec3) -> Result<Self, GeneratorError> {
        require_finite_point("center", center)?;
        require_finite_point("axis", axis)?;
        let length = axis.length();
        require("axis", length, length > 0.0, "a non-zero direction")?;
        let axis = axis / length;
        let helper = if axis.x.abs() < 0.9 {
            DVec3::X
        } else {
            DVec3::Y
        };
        let e1 = (helper - helper.dot(axis) * axis).normalize();
        let e2 = axis.cross(e1);
        Ok(Self {
            center,
            e1,
            e2,
            axis,
        })
    }

    /// The point with local coordinates `(x, y, z)`.
    fn place(&self, x: f64, y: f64, z: f64) -> DVec3 {
        self.center + x * self.e1 + y * self.e2 + z * self.axis
    }
}

/// Validates a generated mesh (a generator bug becomes [`GeneratorError::InvalidMesh`]).
fn finish(positions: Vec<DVec3>, triangles: Vec<[u32; 3]>) -> Result<TriMesh, GeneratorError> {
    TriMesh::try_new(positions, triangles).map_err(GeneratorError::InvalidMesh)
}
