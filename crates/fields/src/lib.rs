//! Velocity fields for front tracking, the Runge–Kutta steps that move points through them, and
//! parallel advection of a surface's vertices.
//!
//! A field implements [`VelocityField`] (`velocity(x, t)`, optionally an analytic Jacobian, and
//! a [`FieldScale`] that tests and callers use to state tolerances relatively). Provided:
//! the analytic test fields ([`EnrightField`], [`RigidRotationField`], [`StrainField`],
//! [`UniformTranslationField`]), curl noise ([`ElTopoCurlNoiseField`], [`CurlNoiseField`],
//! differentiated analytically through [`noise::PerlinNoise`]), and a staggered grid
//! ([`MacGridField`]) for fields handed over by a grid solver. [`FieldSpec`] is the serde form
//! scenario files use. [`Integrator`] and [`advect`] move points; results do not depend on the
//! number of threads.
//!
//! The crate does no I/O and holds no global state.

mod analytic;
mod curl_noise;
mod error;
mod field;
mod integrate;
mod mac;
pub mod noise;
mod rng;
mod spec;

pub use analytic::{
    EnrightConfig, EnrightField, EnrightModulation, RigidRotationConfig, RigidRotationField,
    StrainConfig, StrainDirection, StrainField, UniformTranslationConfig, UniformTranslationField,
};
pub use curl_noise::{
    BallRamp, CurlNoiseConfig, CurlNoiseField, ElTopoCurlNoiseConfig, ElTopoCurlNoiseField,
};
pub use error::FieldConfigError;
pub use field::{FieldScale, VelocityField};
pub use integrate::{AdvectionError, Integrator, advect, advect_into};
pub use mac::{FaceComponent, MacGridError, MacGridField, MacGridGeometry, MacGridGeometryConfig};
pub use spec::{FieldSpec, SampledMacGridConfig};
