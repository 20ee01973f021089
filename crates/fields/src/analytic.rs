//! Closed-form fields: Enright's deformation test, rigid rotation, the merge and split strains,
//! and uniform translation. Each has an analytic Jacobian; the linear ones also give the exact
//! trajectory, which tests and validation use as an oracle.

use std::f64::consts::PI;

use glam::{DMat3, DQuat, DVec3};
use serde::{Deserialize, Serialize};

use crate::error::{finite, finite_vector, positive};
use crate::{FieldConfigError, FieldScale, VelocityField};

/// How the Enright field's amplitude varies in time. Both reverse the flow so that the exact
/// flow map over one period `T` is the identity: the spatial field is fixed and the flow map
/// depends only on `∫₀ᵗ g`, which is `T/π` at `t = T/2` and 0 at `t = T` for both choices.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum EnrightModulation {
    /// `g(t) = cos(π t / T)` (LeVeque 1996; Enright, Fedkiw, Ferziger, Mitchell 2002).
    LeVequeCosine,
    /// `g(t) = sin(2π t / T)`, El Topo's choice (with `T = 3`, `sin(2π t / 3)`): the velocity is
    /// zero at `t = 0` and at the turning point `T/2`.
    ElTopoSine,
}

/// Configuration of [`EnrightField`]. RON: `Enright((period: 3.0, modulation: LeVequeCosine))`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EnrightConfig {
    /// The period `T` after which the flow has returned every point (default 3).
    pub period: f64,
    /// The time modulation `g(t)` (default [`EnrightModulation::LeVequeCosine`]).
    pub modulation: EnrightModulation,
}

impl Default for EnrightConfig {
    fn default() -> Self {
        Self {
            period: 3.0,
            modulation: EnrightModulation::LeVequeCosine,
        }
    }
}

/// Enright's deformation field on the unit cube (LeVeque 1996; Enright et al. 2002):
///
/// `u = 2 sin²(πx) sin(2πy) sin(2πz) g(t)`, `v = −sin(2πx) sin²(πy) sin(2πz) g(t)`,
/// `w = −sin(2πx) sin(2πy) sin²(πz) g(t)`.
///
/// Divergence-free, zero normal velocity on the faces of the unit cube. Defined (periodically)
/// everywhere. Scale: `U = 2` (the amplitude of `u`), `L = 1/(2π)` (its wavelength over 2π).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnrightField {
    period: f64,
    modulation: EnrightModulation,
}

impl EnrightField {
    /// The field with the given period and modulation.
    ///
    /// # Errors
    /// [`FieldConfigError::InvalidParameter`] if the period is not finite and positive.
    pub fn try_new(config: EnrightConfig) -> Result<Self, FieldConfigError> {
        let period = positive("Enright", "period", config.period)?;
        Ok(Self {
            period,
            modulation: config.modulation,
        })
    }

    /// The period `T`.
    pub fn period(&self) -> f64 {
        self.period
    }

    /// The modulation `g(t)`.
    pub fn modulation(&self) -> EnrightModulation {
        self.modulation
    }

    /// The time factor `g(t)`.
    pub fn time_factor(&self, t: f64) -> f64 {
        match self.modulation {
            EnrightModulation::LeVequeCosine => (PI * t / self.period).cos(),
            EnrightModulation::ElTopoSine => (2.0 * PI * t / self.period).sin(),
        }
    }
}

impl Default for EnrightField {
    /// The standard test: `T = 3`, cosine modulation.
    fn default() -> Self {
        let config = EnrightConfig::default();
        Self {
            period: config.period,
            modulation: config.modulation,
        }
    }
}

/// `sin(πa)`, `sin(2πa)`, `cos(2πa)` from one `sin_cos`.
#[inline]
fn enright_trig(a: f64) -> (f64, f64, f64) {
    let (s, c) = (PI * a).sin_cos();
    (s, 2.0 * s * c, c * c - s * s)
}

/// The Enright velocity at `x` for the time factor `g`.
#[inline]
fn enright_velocity(x: DVec3, g: f64) -> DVec3 {
    let (sx, s2x, _) = enright_trig(x.x);
    let (sy, s2y, _) = enright_trig(x.y);
    let (sz, s2z, _) = enright_trig(x.z);
    DVec3::new(
        2.0 * sx * sx * s2y * s2z * g,
        -s2x * sy * sy * s2z * g,
        -s2x * s2y * sz * sz * g,
    )
}

impl VelocityField for EnrightField {
    #[inline]
    fn velocity(&self, x: DVec3, t: f64) -> DVec3 {
        enright_velocity(x, self.time_factor(t))
    }

    /// The time factor once for all points.
    fn velocities(&self, points: &[DVec3], t: f64, out: &mut [DVec3]) {
        let g = self.time_factor(t);
        for (x, u) in points.iter().zip(out) {
            *u = enright_velocity(*x, g);
        }
    }

    fn jacobian(&self, x: DVec3, t: f64) -> Option<DMat3> {
        let g = self.time_factor(t);
        let (sx, s2x, c2x) = enright_trig(x.x);
        let (sy, s2y, c2y) = enright_trig(x.y);
        let (sz, s2z, c2z) = enright_trig(x.z);
        let (qx, qy, qz) = (sx * sx, sy * sy, sz * sz);
        // d/da sin²(πa) = π sin(2πa); d/da sin(2πa) = 2π cos(2πa).
        let tp = 2.0 * PI;
        let du = DVec3::new(
            2.0 * PI * s2x * s2y * s2z,
            2.0 * qx * tp * c2y * s2z,
            2.0 * qx * s2y * tp * c2z,
        );
        let dv = DVec3::new(
            -tp * c2x * qy * s2z,
            -s2x * PI * s2y * s2z,
            -s2x * qy * tp * c2z,
        );
        let dw = DVec3::new(
            -tp * c2x * s2y * qz,
            -s2x * tp * c2y * qz,
            -s2x * s2y * PI * s2z,
        );
        // Rows are the gradients of u, v, w; columns are ∂/∂x_j.
        Some(DMat3::from_cols(du, dv, dw).transpose() * g)
    }

    fn scale(&self) -> FieldScale {
        FieldScale::from_validated(2.0, 1.0 / (2.0 * PI))
    }
}

/// Configuration of [`RigidRotationField`].
/// RON: `RigidRotation((centre: (0.5, 0.5, 0.5), axis: (0.0, 0.0, 1.0), angular_velocity: 1.0))`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RigidRotationConfig {
    /// A point of the rotation axis (default the centre of the unit cube).
    pub centre: DVec3,
    /// The axis direction, any non-zero length (default +z). Normalised by the constructor.
    pub axis: DVec3,
    /// Angular velocity in radians per unit time, counter-clockwise about `axis`
    /// (default 2π: one full turn per unit time).
    pub angular_velocity: f64,
}

impl Default for RigidRotationConfig {
    fn default() -> Self {
        Self {
            centre: DVec3::splat(0.5),
            axis: DVec3::Z,
            angular_velocity: 2.0 * PI,
        }
    }
}

/// Rigid rotation `u = ω â × (x − c)`. Scale: `U = |ω|` (the speed at unit distance), `L = 1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidRotationField {
    centre: DVec3,
    axis: DVec3,
    angular_velocity: f64,
}

impl RigidRotationField {
    /// The rotation described by `config`.
    ///
    /// # Errors
    /// [`FieldConfigError`] if the centre or axis is not finite, the axis has zero length, or
    /// the angular velocity is not finite.
    pub fn try_new(config: RigidRotationConfig) -> Result<Self, FieldConfigError> {
        let centre = finite_vector("RigidRotation", "centre", config.centre)?;
        let axis = finite_vector("RigidRotation", "axis", config.axis)?;
        let axis = axis
            .try_normalize()
            .ok_or(FieldConfigError::invalid_vector(
                "RigidRotation",
                "axis",
                axis,
                "of non-zero length",
            ))?;
        let angular_velocity =
            finite("RigidRotation", "angular_velocity", config.angular_velocity)?;
        Ok(Self {
            centre,
            axis,
            angular_velocity,
        })
    }

    /// The exact position at time `t` of the point that is at `x0` at time `t0`.
    pub fn exact_position(&self, x0: DVec3, t0: f64, t: f64) -> DVec3 {
        let rotation = DQuat::from_axis_angle(self.axis, self.angular_velocity * (t - t0));
        self.centre + rotation * (x0 - self.centre)
    }

    fn omega(&self) -> DVec3 {
        self.axis * self.angular_velocity
    }
}

impl VelocityField for RigidRotationField {
    #[inline]
    fn velocity(&self, x: DVec3, _t: f64) -> DVec3 {
        self.omega().cross(x - self.centre)
    }

    fn jacobian(&self, _x: DVec3, _t: f64) -> Option<DMat3> {
        let w = self.omega();
        // Column j is ω × e_j.
        Some(DMat3::from_cols(
            DVec3::new(0.0, w.z, -w.y),
            DVec3::new(-w.z, 0.0, w.x),
            DVec3::new(w.y, -w.x, 0.0),
        ))
    }

    fn scale(&self) -> FieldScale {
        FieldScale::from_validated(self.angular_velocity.abs(), 1.0)
    }
}

/// Which way a [`StrainField`] drives the flow.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum StrainDirection {
    /// `u = r (−(x − cₓ), (y − c_y)/2, (z − c_z)/2)`: compresses along x and stretches along y
    /// and z, driving two bodies placed along x together.
    Merge,
    /// The opposite field: stretches along x, thinning a neck along x until it pinches.
    Split,
}

/// Configuration of [`StrainField`]. RON: `Strain((direction: Merge))`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StrainConfig {
    /// Merge or split.
    pub direction: StrainDirection,
    /// The stagnation point (default the centre of the unit cube).
    #[serde(default = "unit_cube_centre")]
    pub centre: DVec3,
    /// The strain rate `r` (default 1, the field of DESIGN §6).
    #[serde(default = "unit_rate")]
    pub rate: f64,
}

fn unit_cube_centre() -> DVec3 {
    DVec3::splat(0.5)
}

fn unit_rate() -> f64 {
    1.0
}

impl StrainConfig {
    /// The merge strain of the design document: centre `(½, ½, ½)`, rate 1.
    pub fn merge() -> Self {
        Self {
            direction: StrainDirection::Merge,
            centre: unit_cube_centre(),
            rate: unit_rate(),
        }
    }

    /// The split strain: the opposite of [`StrainConfig::merge`].
    pub fn split() -> Self {
        Self {
            direction: StrainDirection::Split,
            ..Self::merge()
        }
    }
}

/// A steady linear, divergence-free strain (see [`StrainDirection`]). Scale: `U = |r|` (the
/// speed at unit distance along x), `L = 1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StrainField {
    centre: DVec3,
    /// The diagonal of the velocity gradient: `(−r, r/2, r/2)` for merge, negated for split.
    diagonal: DVec3,
}

impl StrainField {
    /// The strain described by `config`.
    ///
    /// # Errors
    /// [`FieldConfigError`] if the centre or rate is not finite.
    pub fn try_new(config: StrainConfig) -> Result<Self, FieldConfigError> {
        let centre = finite_vector("Strain", "centre", config.centre)?;
        let rate = finite("Strain", "rate", config.rate)?;
        let merge = DVec3::new(-rate, 0.5 * rate, 0.5 * rate);
        let diagonal = match config.direction {
            StrainDirection::Merge => merge,
            StrainDirection::Split => -merge,
        };
        Ok(Self { centre, diagonal })
    }

    /// The exact position at time `t` of the point that is at `x0` at time `t0`:
    /// `c + exp(D (t − t0)) (x0 − c)` with `D` the diagonal gradient.
    pub fn exact_position(&self, x0: DVec3, t0: f64, t: f64) -> DVec3 {
        let growth = (self.diagonal * (t - t0)).exp();
        self.centre + growth * (x0 - self.centre)
    }
}

impl VelocityField for StrainField {
    #[inline]
    fn velocity(&self, x: DVec3, _t: f64) -> DVec3 {
        self.diagonal * (x - self.centre)
    }

    fn jacobian(&self, _x: DVec3, _t: f64) -> Option<DMat3> {
        Some(DMat3::from_diagonal(self.diagonal))
    }

    fn scale(&self) -> FieldScale {
        FieldScale::from_validated(self.diagonal.x.abs(), 1.0)
    }
}

/// Configuration of [`UniformTranslationField`]. RON: `UniformTranslation((velocity: (1.0, 0.0, 0.0)))`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UniformTranslationConfig {
    /// The constant velocity.
    pub velocity: DVec3,
}

/// The constant field `u = U`. Scale: `U = |U|`, `L = 1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UniformTranslationField {
    velocity: DVec3,
}

impl UniformTranslationField {
    /// The translation described by `config`.
    ///
    /// # Errors
    /// [`FieldConfigError::InvalidVector`] if the velocity is not finite.
    pub fn try_new(config: UniformTranslationConfig) -> Result<Self, FieldConfigError> {
        let velocity = finite_vector("UniformTranslation", "velocity", config.velocity)?;
        Ok(Self { velocity })
    }
}

impl VelocityField for UniformTranslationField {
    #[inline]
    fn velocity(&self, _x: DVec3, _t: f64) -> DVec3 {
        self.velocity
    }

    fn jacobian(&self, _x: DVec3, _t: f64) -> Option<DMat3> {
        Some(DMat3::ZERO)
    }

    fn scale(&self) -> FieldScale {
        FieldScale::from_validated(self.velocity.length(), 1.0)
    }
}
