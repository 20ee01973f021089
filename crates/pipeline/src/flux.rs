//! The volume change over a time step from the velocity field's flux, the target of the
//! volume stage under [`crate::VolumeTarget::Flux`].
//!
//! A region `Ω(τ)` carried by a velocity field `u` changes volume at the rate
//! `dV/dτ = ∮_{∂Ω(τ)} u · n dA` (Reynolds' transport theorem), so over a step
//! `ΔV = ∫_t^{t+dt} ∮ u · n dA dτ`. Advecting only the vertices of a polyhedral surface
//! misses this: the flow maps each flat triangle to a curved patch, the advected vertices
//! span a flat one, and the volume between them is lost or gained at every step (it is the
//! drift of the Enright test). The flux does not depend on the triangles following the flow,
//! only on the surface at a few instants, so the target `V(S_t) + ΔV` carries the flow's
//! volume change without that error.
//!
//! **In space** the flux is integrated over the flat triangles themselves: for a closed
//! polyhedron it equals `∫_{In(S)} div u dV` exactly, the rate of change of the very
//! polyhedral volume being tracked. Each triangle uses Radon's 7-point rule, exact for
//! polynomials of degree 5 (error `O(h⁶)` per unit area on a smooth field; the tests measure
//! the order). A curved reconstruction through vertex normals is not used: it would change
//! the flux by the flux through the thin shell between the two surfaces, which is the
//! polyhedral volume's own discretisation, not a change over time.
//!
//! **In time**, [`TimeRule`]: the trapezoid rule on the surface at `t` and the advected one
//! at `t + dt` (local error `O(dt³)`), or Simpson's rule with the surface advected by `dt/2`
//! as the midpoint (local error `O(dt⁵)`, one more advection per step).
//!
//! For a divergence-free field every flux is zero up to quadrature rounding, and the target
//! is the previous volume: the flux is what makes the same code right for a compressible one.
//! Sums run over fixed chunks of triangles added in order, so the result does not depend on
//! the number of threads.

use std::fmt;

use glam::DVec3;
use meniscus_fields::VelocityField;
use meniscus_mesh::TriMesh;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Triangles per parallel work unit; each unit's sum is formed in triangle order and the
/// units are added in order, which fixes the rounding whatever the scheduling.
const CHUNK: usize = 1024;

/// The time-integration rule of the flux over a step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum TimeRule {
    /// `dt/2 (F(t) + F(t + dt))` on the surface before the step and the advected one:
    /// second order, no extra advection.
    Trapezoid,
    /// `dt/6 (F(t) + 4 F(t + dt/2) + F(t + dt))`, the midpoint surface advected by `dt/2`
    /// from the surface before the step: fourth order, one more advection. The default.
    #[default]
    Simpson,
}

/// The flux rates and the volume change of one step.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct FluxReport {
    /// The rule used.
    pub rule: TimeRule,
    /// `∮ u · n dA` on the surface before the step, at `t` (volume per time).
    pub rate_start: f64,
    /// The same on the midpoint surface at `t + dt/2` ([`TimeRule::Simpson`] only).
    pub rate_mid: Option<f64>,
    /// The same on the advected surface, at `t + dt`.
    pub rate_end: f64,
    /// The volume change over the step, from the rule.
    pub change: f64,
}

/// Why a flux could not be computed.
#[derive(Clone, Debug, PartialEq)]
pub enum FluxError {
    /// The field returned a non-finite velocity at a quadrature point of triangle `triangle`.
    NonFiniteVelocity {
        /// The triangle, in the surface's order.
        triangle: usize,
        /// The quadrature point.
        point: DVec3,
    },
}

impl fmt::Display for FluxError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FluxError::NonFiniteVelocity { triangle, point } => write!(
                f,
                "non-finite velocity at {point} (a quadrature point of triangle {triangle})"
            ),
        }
    }
}

impl std::error::Error for FluxError {}

/// Radon's degree-5 rule on the reference triangle: barycentric points and weights summing
/// to one (Stroud 1971, T2:5-1). Its two orbits sit at `(6 ∓ √15)/21`.
fn radon_rule() -> [([f64; 3], f64); 7] {
    let s = 15f64.sqrt();
    let (r1, r2) = ((6.0 - s) / 21.0, (6.0 + s) / 21.0);
    let (w1, w2) = ((155.0 - s) / 1200.0, (155.0 + s) / 1200.0);
    let (q1, q2) = (1.0 - 2.0 * r1, 1.0 - 2.0 * r2);
    let third = 1.0 / 3.0;
    [
        ([third, third, third], 9.0 / 40.0),
        ([q1, r1, r1], w1),
        ([r1, q1, r1], w1),
        ([r1, r1, q1], w1),
        ([q2, r2, r2], w2),
        ([r2, q2, r2], w2),
        ([r2, r2, q2], w2),
    ]
}

/// `∮_S u(x, t) · n dA` over the flat triangles of `surface` (outward normals for a
/// positively oriented surface), each by Radon's degree-5 rule. For a closed surface this is
/// `∫_{In(S)} div u dV`; it is also defined, as a sum over triangles, for an open one.
///
/// Fails on the first triangle (in order) where the field is not finite.
pub fn surface_flux(
    surface: &TriMesh,
    field: &dyn VelocityField,
    t: f64,
) -> Result<f64, FluxError> {
    let rule = radon_rule();
    let positions = surface.positions();
    let triangles = surface.triangles();
    let partial: Vec<Result<f64, FluxError>> = triangles
        .par_chunks(CHUNK)
        .enumerate()
        .map(|(chunk, tris)| {
            let mut sum = 0.0;
            for (i, tri) in tris.iter().enumerate() {
                sum += triangle_flux(&rule, tri.map(|k| positions[k as usize]), field, t).map_err(
                    |point| FluxError::NonFiniteVelocity {
                        triangle: chunk * CHUNK + i,
                        point,
                    },
                )?;
            }
            Ok(sum)
        })
        .collect();
    partial.into_iter().sum()
}

/// `∫_T u(x, t) · n dA` over one flat triangle by `rule`; the quadrature point where the
/// field is not finite on failure.
fn triangle_flux(
    rule: &[([f64; 3], f64); 7],
    [a, b, c]: [DVec3; 3],
    field: &dyn VelocityField,
    t: f64,
) -> Result<f64, DVec3> {
    // n dA integrated over the triangle: half the cross product.
    let area_normal = 0.5 * (b - a).cross(c - a);
    let points = rule.map(|([la, lb, lc], _)| la * a + lb * b + lc * c);
    let mut velocities = [DVec3::ZERO; 7];
    field.velocities(&points, t, &mut velocities);
    let mut flux = 0.0;
    for ((&(_, w), x), u) in rule.iter().zip(points).zip(velocities) {
        if !u.is_finite() {
            return Err(x);
        }
        flux += w * u.dot(area_normal);
    }
    Ok(flux)
}

/// Per triangle, the volume the flow moves through it over the step that advecting its
/// corners misses: its flux integrated over the step by `rule` (on the triangle's flat
/// images in `start`, `mid` and `end`, as [`step_volume_change`] does for the whole surface)
/// less the volume the flat triangle sweeps when its corners move along the paths the rule
/// sees: the parabola through their positions in `start`, `mid` and `end` under Simpson's
/// rule, the straight line from `start` to `end` under the trapezoid rule. Both terms then
/// use the same triangles, so what they share with the neighbouring triangles (the volume
/// between the corners' paths and their true curved ones) cancels, and what is left is the
/// flow bending the triangle between its corners.
///
/// The swept volume is `∫₀¹ v̄(s) · A(s) ds`: a point of a flat triangle whose corners move
/// moves with the barycentric blend of their velocities, so the flux of that motion through
/// the triangle is the mean corner velocity `v̄(s)` against the triangle's area vector
/// `A(s)`; on parabolic paths the integrand is a polynomial of degree 5, integrated exactly by
/// the three-point Gauss–Legendre rule. The swept volumes of a closed surface add up to
/// `V(end) − V(start)` (the rate of change of a polyhedron's volume is the flux of its points'
/// velocity), so the defects add up to the flux's volume change less that: what the global
/// target restores, here attributed to the triangles where it arose.
///
/// Fails on the first triangle (in order) where the field is not finite.
pub fn triangle_volume_defects(
    field: &dyn VelocityField,
    step: &StepSurfaces<'_>,
) -> Result<Vec<f64>, FluxError> {
    Ok(step_fluxes(field, step, Defects::Wanted)?
        .1
        .expect("defects were asked for"))
}

/// Whether [`step_fluxes`] also forms the per-triangle defects.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Defects {
    Wanted,
    NotWanted,
}

/// The flux rates at the rule's instants summed over the triangles (the figures of
/// [`step_volume_change`]) and, when wanted, the per-triangle defects of
/// [`triangle_volume_defects`], from one evaluation of each triangle's flux at each instant
/// (the field is the costly part). The rates are summed per chunk in triangle order and the
/// chunks in order, as [`surface_flux`] sums them, so they are the same bits. Fails on the
/// first triangle (in order) with a non-finite velocity at one of its quadrature points on
/// any of the surfaces.
fn step_fluxes(
    field: &dyn VelocityField,
    step: &StepSurfaces<'_>,
    wanted: Defects,
) -> Result<(FluxReport, Option<Vec<f64>>), FluxError> {
    let StepSurfaces {
        start,
        mid,
        end,
        t,
        dt,
        rule,
    } = *step;
    let quadrature = radon_rule();
    let (p0, p1) = (start.positions(), end.positions());
    let pm = match (rule, mid) {
        (TimeRule::Simpson, Some(m)) => Some(m.positions()),
        _ => None,
    };
    let corners = |p: &[DVec3], tri: &[u32; 3]| tri.map(|k| p[k as usize]);
    let area = |[a, b, c]: [DVec3; 3]| 0.5 * (b - a).cross(c - a);
    // Gauss–Legendre on [0, 1]: exact to degree 5.
    let g = 0.5 * (0.6f64).sqrt();
    let gauss = [
        (0.5 - g, 5.0 / 18.0),
        (0.5, 8.0 / 18.0),
        (0.5 + g, 5.0 / 18.0),
    ];
    /// One chunk's rates at start, mid and end, and its defects.
    type Chunk = ([f64; 3], Vec<f64>);
    let per_chunk: Vec<Result<Chunk, FluxError>> = start
        .triangles()
        .par_chunks(CHUNK)
        .enumerate()
        .map(|(chunk, tris)| {
            let mut rates = [0.0; 3];
            let mut out = Vec::with_capacity(if wanted == Defects::Wanted {
                tris.len()
            } else {
                0
            });
            for (i, tri) in tris.iter().enumerate() {
                let triangle = chunk * CHUNK + i;
                let fail = |point| FluxError::NonFiniteVelocity { triangle, point };
                let (c0, c1) = (corners(p0, tri), corners(p1, tri));
                let f0 = triangle_flux(&quadrature, c0, field, t).map_err(fail)?;
                let f1 = triangle_flux(&quadrature, c1, field, t + dt).map_err(fail)?;
                rates[0] += f0;
                rates[2] += f1;
                // Corner paths x(s) = x0 + s b + s² c over the step (s from 0 to 1).
                let (through, b, c) = match pm {
                    Some(pm) => {
                        let cm = corners(pm, tri);
                        let fm =
                            triangle_flux(&quadrature, cm, field, t + 0.5 * dt).map_err(fail)?;
                        rates[1] += fm;
                        (
                            dt / 6.0 * (f0 + 4.0 * fm + f1),
                            [0, 1, 2].map(|k| -3.0 * c0[k] + 4.0 * cm[k] - c1[k]),
                            [0, 1, 2].map(|k| 2.0 * c0[k] - 4.0 * cm[k] + 2.0 * c1[k]),
                        )
                    }
                    None => (
                        0.5 * dt * (f0 + f1),
                        [0, 1, 2].map(|k| c1[k] - c0[k]),
                        [DVec3::ZERO; 3],
                    ),
                };
                if wanted == Defects::NotWanted {
                    continue;
                }
                let swept: f64 = gauss
                    .iter()
                    .map(|&(s, w)| {
                        let x = [0, 1, 2].map(|k| c0[k] + s * b[k] + s * s * c[k]);
                        let v = [0, 1, 2].map(|k| b[k] + 2.0 * s * c[k]);
                        w * ((v[0] + v[1] + v[2]) / 3.0).dot(area(x))
                    })
                    .sum();
                out.push(through - swept);
            }
            Ok((rates, out))
        })
        .collect();
    let mut rates = [0.0; 3];
    let mut defects = match wanted {
        Defects::Wanted => Some(Vec::with_capacity(start.triangle_count())),
        Defects::NotWanted => None,
    };
    for part in per_chunk {
        let (r, d) = part?;
        for (total, r) in rates.iter_mut().zip(r) {
            *total += r;
        }
        if let Some(defects) = &mut defects {
            defects.extend(d);
        }
    }
    let [rate_start, rate_mid, rate_end] = rates;
    let report = match pm {
        Some(_) => FluxReport {
            rule: TimeRule::Simpson,
            rate_start,
            rate_mid: Some(rate_mid),
            rate_end,
            change: dt / 6.0 * (rate_start + 4.0 * rate_mid + rate_end),
        },
        None => FluxReport {
            rule: TimeRule::Trapezoid,
            rate_start,
            rate_mid: None,
            rate_end,
            change: 0.5 * dt * (rate_start + rate_end),
        },
    };
    Ok((report, defects))
}

/// One step's surfaces, as the flux integrals in time see them.
#[derive(Clone, Copy, Debug)]
pub struct StepSurfaces<'a> {
    /// The surface at `t`.
    pub start: &'a TriMesh,
    /// The surface at `t + dt/2`, `start` advected by half a step (needed by
    /// [`TimeRule::Simpson`], ignored by the trapezoid rule; `None` under Simpson falls back
    /// to the trapezoid).
    pub mid: Option<&'a TriMesh>,
    /// The surface at `t + dt`, with the same triangles as `start` (and `mid`).
    pub end: &'a TriMesh,
    /// The time at the start of the step.
    pub t: f64,
    /// The step.
    pub dt: f64,
    /// The rule in time.
    pub rule: TimeRule,
}

/// The volume change over the step by its rule.
pub fn step_volume_change(
    field: &dyn VelocityField,
    step: &StepSurfaces<'_>,
) -> Result<FluxReport, FluxError> {
    Ok(step_fluxes(field, step, Defects::NotWanted)?.0)
}

/// [`step_volume_change`] and [`triangle_volume_defects`] together, from one evaluation of
/// the field per quadrature point (half the work of calling both).
pub fn step_volume_change_and_defects(
    field: &dyn VelocityField,
    step: &StepSurfaces<'_>,
) -> Result<(FluxReport, Vec<f64>), FluxError> {
    let (report, defects) = step_fluxes(field, step, Defects::Wanted)?;
    Ok((report, defects.expect("defects were asked for")))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rule integrates every monomial `x^i y^j`, `i + j ≤ 5`, over the reference
    /// triangle exactly: `i! j! / (i + j + 2)!`.
    #[test]
    fn radon_rule_is_exact_to_degree_five_and_not_six() {
        let factorial = |n: u32| (1..=n).map(f64::from).product::<f64>();
        let exact = |i: u32, j: u32| factorial(i) * factorial(j) / factorial(i + j + 2);
        let rule = radon_rule();
        let quadrature = |i: i32, j: i32| {
            // Area of the reference triangle: 1/2.
            0.5 * rule
                .iter()
                .map(|&([_, x, y], w)| w * x.powi(i) * y.powi(j))
                .sum::<f64>()
        };
        for degree in 0..=5u32 {
            for i in 0..=degree {
                let j = degree - i;
                let (q, e) = (quadrature(i as i32, j as i32), exact(i, j));
                assert!((q - e).abs() <= 1e-14 * e, "x^{i} y^{j}: {q} vs {e}");
            }
        }
        let (q, e) = (quadrature(6, 0), exact(6, 0));
        assert!((q - e).abs() > 1e-6 * e, "x^6 is not integrated exactly");
    }
}
