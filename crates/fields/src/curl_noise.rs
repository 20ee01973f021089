//! Curl-noise fields (Bridson, Hourihan, Nordenstam 2007): the velocity is the curl of a vector
//! potential built from Perlin noise, hence exactly divergence-free. The curl and its Jacobian
//! are computed from the noise's analytic gradient and Hessian ([`crate::noise`]), never by
//! finite differences.
//!
//! Two fields: [`ElTopoCurlNoiseField`], the steady single-component variant El Topo's
//! curl-noise test uses, and [`CurlNoiseField`], the three-component, multi-octave,
//! time-varying field of the paper with an optional smooth cut-off outside a ball.

use glam::{DMat3, DVec3};
use serde::{Deserialize, Serialize};

use crate::error::{finite, finite_vector, positive};
use crate::noise::PerlinNoise;
use crate::rng::SplitMix64;
use crate::{FieldConfigError, FieldScale, VelocityField};

/// El Topo's potential gain: `0.5 · 1.3` (El Topo's 0.5 times its noise gain 1.3).
const ELTOPO_GAIN: f64 = 0.5 * 1.3;
/// Centre of El Topo's radial ramp (and of its test sphere).
const ELTOPO_CENTRE: DVec3 = DVec3::new(0.0, 1.0, 0.0);
/// Radius beyond which El Topo's ramp, hence the velocity, is zero.
const ELTOPO_RAMP_RADIUS: f64 = 4.0;
/// El Topo's noise length scale: one lattice cell is 1.5 units.
const ELTOPO_LENGTH: f64 = 1.5;
/// El Topo's offsets of the noise arguments `(z/1.5 + o₀, x/1.5 + o₁, y/1.5 + o₂)`.
const ELTOPO_OFFSET: DVec3 = DVec3::new(-203.994, 169.47, -205.31);
/// Noise argument axis fed by each world axis: world x → noise axis 1, y → 2, z → 0.
const ELTOPO_AXIS: [usize; 3] = [1, 2, 0];

/// Configuration of [`ElTopoCurlNoiseField`]. RON: `ElTopoCurlNoise(())`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ElTopoCurlNoiseConfig {
    /// Seed of the noise permutation table (default 0). El Topo's own table differs, so the
    /// field matches El Topo's in law, not bit for bit.
    pub noise_seed: u64,
}

/// El Topo's steady curl-noise field: potential `(0, 0, ψ)` with
/// `ψ(x) = 0.5 · 1.3 · max((4 − ‖x − (0,1,0)‖)/4, 0) · N(z/1.5 − 203.994, x/1.5 + 169.47,
/// y/1.5 − 205.31)`, `N` single-octave Perlin noise, so `u = (∂ψ/∂y, −∂ψ/∂x, 0)`.
///
/// The ramp has a cone tip at `(0, 1, 0)`: the velocity jumps at that single point (the
/// Jacobian returned there is that of the ramp with zero gradient). It is zero beyond radius 4.
/// Scale: `U = 0.65 / 1.5` (potential amplitude over lattice spacing), `L = 1.5`.
#[derive(Clone, Debug)]
pub struct ElTopoCurlNoiseField {
    noise: PerlinNoise,
}

impl ElTopoCurlNoiseField {
    /// The field with the noise table fixed by `config.noise_seed`.
    pub fn new(config: ElTopoCurlNoiseConfig) -> Self {
        Self {
            noise: PerlinNoise::new(config.noise_seed),
        }
    }

    /// The stream function `ψ` (the z component of the potential; the others are 0).
    pub fn potential(&self, x: DVec3) -> f64 {
        let (ramp, _, _) = eltopo_ramp(x);
        ELTOPO_GAIN * ramp * self.noise.value3(eltopo_noise_point(x))
    }

    /// `ψ`, `∇ψ` and (when `want_hessian`) the Hessian of `ψ`, in world coordinates.
    #[allow(
        clippy::needless_range_loop,
        reason = "tensor indices read best as indices"
    )]
    fn potential_derivatives(&self, x: DVec3, want_hessian: bool) -> (f64, DVec3, DMat3) {
        let p = eltopo_noise_point(x);
        let (n, gp, hp) = if want_hessian {
            self.noise.hessian3(p)
        } else {
            let (n, gp) = self.noise.gradient3(p);
            (n, gp, DMat3::ZERO)
        };
        let inv = 1.0 / ELTOPO_LENGTH;
        let mut grad_n = DVec3::ZERO;
        let mut hess_n = DMat3::ZERO;
        for a in 0..3 {
            grad_n[a] = gp[ELTOPO_AXIS[a]] * inv;
            for b in 0..3 {
                hess_n.col_mut(b)[a] = hp.col(ELTOPO_AXIS[b])[ELTOPO_AXIS[a]] * inv * inv;
            }
        }
        let (r, grad_r, hess_r) = eltopo_ramp(x);
        let psi = ELTOPO_GAIN * r * n;
        let grad = ELTOPO_GAIN * (grad_r * n + r * grad_n);
        let hess = if want_hessian {
            let cross_terms = outer(grad_r, grad_n) + outer(grad_n, grad_r);
            (hess_r * n + cross_terms + hess_n * r) * ELTOPO_GAIN
        } else {
            DMat3::ZERO
        };
        (psi, grad, hess)
    }
}

impl Default for ElTopoCurlNoiseField {
    fn default() -> Self {
        Self::new(ElTopoCurlNoiseConfig::default())
    }
}

fn eltopo_noise_point(x: DVec3) -> DVec3 {
    DVec3::new(x.z, x.x, x.y) / ELTOPO_LENGTH + ELTOPO_OFFSET
}

/// El Topo's ramp `max((4 − ρ)/4, 0)` with its gradient and Hessian (zero where undefined).
fn eltopo_ramp(x: DVec3) -> (f64, DVec3, DMat3) {
    let d = x - ELTOPO_CENTRE;
    let rho = d.length();
    if rho >= ELTOPO_RAMP_RADIUS {
        return (0.0, DVec3::ZERO, DMat3::ZERO);
    }
    let value = (ELTOPO_RAMP_RADIUS - rho) / ELTOPO_RAMP_RADIUS;
    if rho == 0.0 {
        return (value, DVec3::ZERO, DMat3::ZERO);
    }
    let n = d / rho;
    let grad = -n / ELTOPO_RAMP_RADIUS;
    let hess = (DMat3::IDENTITY - outer(n, n)) * (-1.0 / (ELTOPO_RAMP_RADIUS * rho));
    (value, grad, hess)
}

/// `a bᵀ`.
fn outer(a: DVec3, b: DVec3) -> DMat3 {
    DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}

impl VelocityField for ElTopoCurlNoiseField {
    fn velocity(&self, x: DVec3, _t: f64) -> DVec3 {
        let (_, g, _) = self.potential_derivatives(x, false);
        DVec3::new(g.y, -g.x, 0.0)
    }

    fn jacobian(&self, x: DVec3, _t: f64) -> Option<DMat3> {
        let (_, _, h) = self.potential_derivatives(x, true);
        // Column m: ∂u/∂x_m = (∂²ψ/∂y∂x_m, −∂²ψ/∂x∂x_m, 0).
        let col = |m: usize| DVec3::new(h.col(m).y, -h.col(m).x, 0.0);
        Some(DMat3::from_cols(col(0), col(1), col(2)))
    }

    fn scale(&self) -> FieldScale {
        FieldScale::from_validated(ELTOPO_GAIN / ELTOPO_LENGTH, ELTOPO_LENGTH)
    }
}

/// A smooth cut-off of the potential outside a ball: factor 1 within `inner_radius` of
/// `centre`, 0 beyond `outer_radius`, and `1 − S(s)` in between, with `S(s) = 6s⁵ − 15s⁴ + 10s³`
/// and `s = (ρ − inner)/(outer − inner)` (C² in the distance `ρ`).
///
/// Multiplying the potential (not the velocity) keeps the field a curl, hence divergence-free;
/// the velocity vanishes outside the outer ball. This is a confinement, not Bridson's
/// tangential boundary condition at a solid wall.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BallRamp {
    /// Centre of the ball.
    pub centre: DVec3,
    /// Radius of full strength, `>= 0`.
    pub inner_radius: f64,
    /// Radius of zero velocity, `> inner_radius`.
    pub outer_radius: f64,
}

impl BallRamp {
    fn validate(&self) -> Result<(), FieldConfigError> {
        finite_vector("CurlNoise", "ramp.centre", self.centre)?;
        let inner = finite("CurlNoise", "ramp.inner_radius", self.inner_radius)?;
        if inner < 0.0 {
            return Err(FieldConfigError::invalid(
                "CurlNoise",
                "ramp.inner_radius",
                inner,
                ">= 0",
            ));
        }
        let outer = finite("CurlNoise", "ramp.outer_radius", self.outer_radius)?;
        if outer <= inner {
            return Err(FieldConfigError::invalid(
                "CurlNoise",
                "ramp.outer_radius",
                outer,
                "greater than ramp.inner_radius",
            ));
        }
        Ok(())
    }

    /// The factor, its gradient and its Hessian at `x`.
    fn evaluate(&self, x: DVec3) -> (f64, DVec3, DMat3) {
        let d = x - self.centre;
        let rho = d.length();
        if rho <= self.inner_radius {
            return (1.0, DVec3::ZERO, DMat3::ZERO);
        }
        if rho >= self.outer_radius {
            return (0.0, DVec3::ZERO, DMat3::ZERO);
        }
        let width = self.outer_radius - self.inner_radius;
        let s = (rho - self.inner_radius) / width;
        let value = 1.0 - s * s * s * (s * (s * 6.0 - 15.0) + 10.0);
        let d1 = -30.0 * s * s * (s - 1.0) * (s - 1.0) / width;
        let d2 = -60.0 * s * (s - 1.0) * (2.0 * s - 1.0) / (width * width);
        // rho > inner_radius >= 0 here, so the direction is defined.
        let n = d / rho;
        let nn = outer(n, n);
        let hess = nn * d2 + (DMat3::IDENTITY - nn) * (d1 / rho);
        (value, n * d1, hess)
    }
}

/// Configuration of [`CurlNoiseField`]; every parameter has a default. RON:
/// `CurlNoise((length_scale: 0.5, speed: 1.0, octaves: 3, ramp: Some((centre: (0.5, 0.5, 0.5),
/// inner_radius: 0.3, outer_radius: 0.5))))`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CurlNoiseConfig {
    /// Seed of the permutation table and of the per-component, per-octave offsets (default 0).
    pub seed: u64,
    /// Lattice spacing of the first (coarsest) octave, in world units (default 1).
    pub length_scale: f64,
    /// The characteristic speed: the potential is normalised so that the velocity scale summed
    /// over octaves is this (default 1).
    pub speed: f64,
    /// Number of octaves, 1 to 16 (default 3).
    pub octaves: u32,
    /// Frequency ratio between successive octaves, `>= 1` (default 2).
    pub lacunarity: f64,
    /// Potential amplitude ratio between successive octaves, `> 0` (default 0.5). With the
    /// default lacunarity every octave contributes the same velocity amplitude.
    pub gain: f64,
    /// Speed of the noise along its fourth (time) axis, in lattice units per unit time:
    /// the pattern decorrelates over about `1 / evolution_rate` (default 0.5; 0 is steady).
    pub evolution_rate: f64,
    /// Optional cut-off of the flow outside a ball (default none).
    pub ramp: Option<BallRamp>,
}

impl Default for CurlNoiseConfig {
    fn default() -> Self {
        Self {
            seed: 0,
            length_scale: 1.0,
            speed: 1.0,
            octaves: 3,
            lacunarity: 2.0,
            gain: 0.5,
            evolution_rate: 0.5,
            ramp: None,
        }
    }
}

/// Largest accepted octave count (the cost is linear in it).
const MAX_OCTAVES: u32 = 16;

/// One octave of one potential component.
#[derive(Clone, Copy, Debug)]
struct Octave {
    /// World-to-lattice factor `lacunarity^o / length_scale`.
    frequency: f64,
    /// Potential amplitude.
    amplitude: f64,
    /// Noise-space offsets per potential component, the fourth coordinate is time's.
    offsets: [[f64; 4]; 3],
}

/// Three-component, multi-octave, time-varying curl noise:
/// `ψ_k(x, t) = α(x) Σ_o a_o N(x f_o + s_{k,o}, r t + τ_{k,o})` for `k = x, y, z`, with
/// `N` 4D Perlin noise, `f_o = λ^o / ℓ`, `a_o ∝ γ^o` normalised so that `Σ a_o f_o = U`,
/// independent offsets per component and octave, `α` the optional [`BallRamp`]; `u = ∇ × ψ`.
///
/// Scale: `U = speed`, `L = ℓ / λ^(octaves − 1)` (the finest lattice spacing).
#[derive(Clone, Debug)]
pub struct CurlNoiseField {
    noise: PerlinNoise,
    octaves: Vec<Octave>,
    evolution_rate: f64,
    ramp: Option<BallRamp>,
    scale: FieldScale,
}

impl CurlNoiseField {
    /// The field described by `config`.
    ///
    /// # Errors
    /// [`FieldConfigError::InvalidParameter`] naming the first parameter out of range (see the
    /// ranges on [`CurlNoiseConfig`]).
    pub fn try_new(config: CurlNoiseConfig) -> Result<Self, FieldConfigError> {
        let length = positive("CurlNoise", "length_scale", config.length_scale)?;
        let speed = finite("CurlNoise", "speed", config.speed)?;
        if speed < 0.0 {
            return Err(FieldConfigError::invalid(
                "CurlNoise",
                "speed",
                speed,
                ">= 0",
            ));
        }
        if config.octaves == 0 || config.octaves > MAX_OCTAVES {
            return Err(FieldConfigError::invalid(
                "CurlNoise",
                "octaves",
                f64::from(config.octaves),
                "between 1 and 16",
            ));
        }
        let lacunarity = finite("CurlNoise", "lacunarity", config.lacunarity)?;
        if lacunarity < 1.0 {
            return Err(FieldConfigError::invalid(
                "CurlNoise",
                "lacunarity",
                lacunarity,
                ">= 1",
            ));
        }
        let gain = positive("CurlNoise", "gain", config.gain)?;
        let evolution_rate = finite("CurlNoise", "evolution_rate", config.evolution_rate)?;
        if let Some(ramp) = &config.ramp {
            ramp.validate()?;
        }

        // Velocity weight of octave o is gain^o · lacunarity^o (before normalisation).
        let weight_sum: f64 = (0..config.octaves)
            .map(|o| (gain * lacunarity).powi(o as i32))
            .sum();
        if !(weight_sum.is_finite() && weight_sum > 0.0) {
            return Err(FieldConfigError::invalid(
                "CurlNoise",
                "gain",
                gain,
                "such that gain · lacunarity to the power octaves stays finite",
            ));
        }
        let mut offset_rng = SplitMix64::new(config.seed ^ 0xC0FF_EE00_D15E_A5E5);
        let mut octaves = Vec::with_capacity(config.octaves as usize);
        for o in 0..config.octaves {
            let frequency = lacunarity.powi(o as i32) / length;
            let amplitude = speed * length * gain.powi(o as i32) / weight_sum;
            let mut offsets = [[0.0; 4]; 3];
            for component in &mut offsets {
                for coordinate in component.iter_mut() {
                    // Offsets within one period of the lattice (256 cells).
                    *coordinate = 256.0 * offset_rng.next_f64();
                }
            }
            octaves.push(Octave {
                frequency,
                amplitude,
                offsets,
            });
        }
        let finest = length / lacunarity.powi(config.octaves as i32 - 1);
        let scale = FieldScale::try_new(speed, finest)?;
        Ok(Self {
            noise: PerlinNoise::new(config.seed),
            octaves,
            evolution_rate,
            ramp: config.ramp,
            scale,
        })
    }

    /// The vector potential `ψ(x, t)` (its curl is the velocity).
    pub fn potential(&self, x: DVec3, t: f64) -> DVec3 {
        let alpha = self.ramp.map_or(1.0, |r| r.evaluate(x).0);
        let mut psi = DVec3::ZERO;
        for octave in &self.octaves {
            for (k, offset) in octave.offsets.iter().enumerate() {
                let p = self.noise_point(octave, offset, x, t);
                psi[k] += octave.amplitude * self.noise.gradient4(p).value;
            }
        }
        psi * alpha
    }

    fn noise_point(&self, octave: &Octave, offset: &[f64; 4], x: DVec3, t: f64) -> [f64; 4] {
        let s = x * octave.frequency;
        [
            s.x + offset[0],
            s.y + offset[1],
            s.z + offset[2],
            t * self.evolution_rate + offset[3],
        ]
    }

    /// The un-ramped potential components `φ_k` with their spatial gradients (rows of the
    /// returned matrix's transpose: `grads[k]`) and, when `want_hessian`, spatial Hessians.
    fn raw_potential(
        &self,
        x: DVec3,
        t: f64,
        want_hessian: bool,
    ) -> (DVec3, [DVec3; 3], [DMat3; 3]) {
        let mut phi = DVec3::ZERO;
        let mut grads = [DVec3::ZERO; 3];
        let mut hessians = [DMat3::ZERO; 3];
        for octave in &self.octaves {
            let f = octave.frequency;
            let a = octave.amplitude;
            for (k, offset) in octave.offsets.iter().enumerate() {
                let p = self.noise_point(octave, offset, x, t);
                if want_hessian {
                    let s = self.noise.hessian4(p);
                    phi[k] += a * s.value;
                    grads[k] += DVec3::new(s.gradient[0], s.gradient[1], s.gradient[2]) * (a * f);
                    let h = &s.hessian;
                    let spatial = DMat3::from_cols(
                        DVec3::new(h[0][0], h[1][0], h[2][0]),
                        DVec3::new(h[0][1], h[1][1], h[2][1]),
                        DVec3::new(h[0][2], h[1][2], h[2][2]),
                    );
                    hessians[k] += spatial * (a * f * f);
                } else {
                    let s = self.noise.gradient4(p);
                    phi[k] += a * s.value;
                    grads[k] += DVec3::new(s.gradient[0], s.gradient[1], s.gradient[2]) * (a * f);
                }
            }
        }
        (phi, grads, hessians)
    }

    /// Spatial gradients (and Hessians) of the ramped potential components.
    fn potential_derivatives(
        &self,
        x: DVec3,
        t: f64,
        want_hessian: bool,
    ) -> ([DVec3; 3], [DMat3; 3]) {
        let (phi, mut grads, mut hessians) = self.raw_potential(x, t, want_hessian);
        if let Some(ramp) = &self.ramp {
            let (alpha, grad_alpha, hess_alpha) = ramp.evaluate(x);
            for k in 0..3 {
                if want_hessian {
                    hessians[k] = hess_alpha * phi[k]
                        + outer(grad_alpha, grads[k])
                        + outer(grads[k], grad_alpha)
                        + hessians[k] * alpha;
                }
                grads[k] = grad_alpha * phi[k] + grads[k] * alpha;
            }
        }
        (grads, hessians)
    }
}

impl VelocityField for CurlNoiseField {
    fn velocity(&self, x: DVec3, t: f64) -> DVec3 {
        let ([gx, gy, gz], _) = self.potential_derivatives(x, t, false);
        DVec3::new(gz.y - gy.z, gx.z - gz.x, gy.x - gx.y)
    }

    fn jacobian(&self, x: DVec3, t: f64) -> Option<DMat3> {
        let (_, [hx, hy, hz]) = self.potential_derivatives(x, t, true);
        // Column m: ∂u/∂x_m from the curl of the m-th derivative of the potential.
        let col = |m: usize| {
            let (cx, cy, cz) = (hx.col(m), hy.col(m), hz.col(m));
            DVec3::new(cz.y - cy.z, cx.z - cz.x, cy.x - cx.y)
        };
        Some(DMat3::from_cols(col(0), col(1), col(2)))
    }

    fn scale(&self) -> FieldScale {
        self.scale
    }
}
