//! Surfaces of revolution: a profile curve from a bottom pole to a top pole, cut into rings
//! spaced `h √3 / 2` apart in arc length, each ring carrying `round(2π ρ / h)` vertices
//! (every other ring shifted by half a step), consecutive rings stitched by the greedy
//! shortest-diagonal rule, and a fan at each pole. Triangles come
//! out near-equilateral except where the ring radius changes fast relative to `h`.
//!
//! Two profiles: the [`capsule`] (exact arc length: arcs and a segment) and the [`dumbbell`]
//! (`ρ² = g(z)` with `g` a smooth maximum of two spheres and a neck; its arc length is
//! measured on a fine polyline).

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::{Frame, GeneratorError, finish, require, require_positive, require_vertex_budget};
use crate::TriMesh;

/// A cylinder with hemispherical caps: the parameters of [`capsule`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CapsuleParams {
    /// Centre (midpoint of the axis segment).
    pub center: DVec3,
    /// Direction of the axis (any non-zero length).
    pub axis: DVec3,
    /// Radius of the cylinder and of the caps.
    pub radius: f64,
    /// Length of the cylindrical part (the distance between the two caps' centres; 0 gives a
    /// sphere).
    pub cylinder_length: f64,
    /// Wanted edge length.
    pub target_edge: f64,
}

impl Default for CapsuleParams {
    fn default() -> Self {
        Self {
            center: DVec3::ZERO,
            axis: DVec3::Z,
            radius: 0.5,
            cylinder_length: 1.0,
            target_edge: 0.05,
        }
    }
}

/// A capsule: exact volume `π r² L + 4/3 π r³`, area `2π r L + 4π r²`.
pub fn capsule(params: &CapsuleParams) -> Result<TriMesh, GeneratorError> {
    let frame = Frame::new(params.center, params.axis)?;
    let (r, length, h) = (params.radius, params.cylinder_length, params.target_edge);
    require_positive("radius", r)?;
    require("cylinder_length", length, length >= 0.0, "finite and >= 0")?;
    require_positive("target_edge", h)?;
    require_vertex_budget(TAU * r * length + 4.0 * PI * r * r, h)?;
    let cap = FRAC_PI_2 * r;
    let half = length / 2.0;
    let total = 2.0 * cap + length;
    let point_at = |s: f64| -> ProfilePoint {
        if s < cap {
            let angle = s / r;
            ProfilePoint {
                radius: r * angle.sin(),
                height: -half - r * angle.cos(),
            }
        } else if s <= cap + length {
            ProfilePoint {
                radius: r,
                height: -half + (s - cap),
            }
        } else {
            let angle = (s - cap - length) / r;
            ProfilePoint {
                radius: r * angle.cos(),
                height: half + r * angle.sin(),
            }
        }
    };
    let rings = ring_count(total, h);
    let profile: Vec<ProfilePoint> = (1..rings)
        .map(|k| point_at(total * k as f64 / rings as f64))
        .collect();
    let (positions, triangles) = revolve(&frame, -half - r, &profile, half + r, h);
    finish(positions, triangles)
}

/// Two spheres joined by a thin neck: the parameters of [`dumbbell`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DumbbellParams {
    /// Centre (midpoint between the two spheres' centres).
    pub center: DVec3,
    /// Direction from the first sphere's centre to the second's (any non-zero length).
    pub axis: DVec3,
    /// Radius `a` of each sphere.
    pub sphere_radius: f64,
    /// Distance `d` between the two spheres' centres (the neck is visible for `d > 2a`).
    pub separation: f64,
    /// Radius `r_n` of the neck in its middle, `0 < r_n < a`.
    pub neck_radius: f64,
    /// Width of the smooth junction between neck and spheres, as the fraction `β` in the
    /// blending scale `k = β a r_n` (see [`dumbbell`]), `0 < β <= 0.5`.
    pub neck_blend: f64,
    /// Wanted edge length.
    pub target_edge: f64,
}

impl Default for DumbbellParams {
    fn default() -> Self {
        Self {
            center: DVec3::ZERO,
            axis: DVec3::X,
            sphere_radius: 0.25,
            separation: 0.7,
            neck_radius: 0.06,
            neck_blend: 0.5,
            target_edge: 0.02,
        }
    }
}

/// A dumbbell: the surface of revolution `ρ² = g(z)` around the axis, with
/// `g = k ln(e^{g₁/k} + e^{g₂/k} + e^{g_n/k})` the smooth maximum (scale `k = β a r_n`) of the
/// spheres `g_{1,2} = a² − (z ± d/2)²` and the neck `g_n = r_n² − (a² + r_n²) τ(z)⁴`, where the
/// taper `τ = max(0, |z| − z₀) / (d/2 − z₀)`, `z₀ = max(0, d/2 − a/2)`, ends the neck inside
/// the spheres. `g` is C³ (C∞ away from `|z| = z₀`), the solid contains both balls, and its
/// radius in the middle of a long neck is `r_n` (the spheres' terms add at most
/// `k Σ e^{(g_i − r_n²)/k}` to `ρ²` there). The topology is a sphere's (genus 0), whatever
/// the parameters.
pub fn dumbbell(params: &DumbbellParams) -> Result<TriMesh, GeneratorError> {
    let frame = Frame::new(params.center, params.axis)?;
    let (a, d, neck, h) = (
        params.sphere_radius,
        params.separation,
        params.neck_radius,
        params.target_edge,
    );
    require_positive("sphere_radius", a)?;
    require_positive("separation", d)?;
    require_positive("neck_radius", neck)?;
    require("neck_radius", neck, neck < a, "below sphere_radius")?;
    require(
        "neck_blend",
        params.neck_blend,
        params.neck_blend > 0.0 && params.neck_blend <= 0.5,
        "in (0, 0.5]",
    )?;
    require_positive("target_edge", h)?;
    // Two spheres plus a cylinder of radius a: an upper bound on the area.
    require_vertex_budget(8.0 * PI * a * a + TAU * a * d, h)?;
    let profile = DumbbellProfile::new(a, d, neck, params.neck_blend);
    let (bottom, top) = profile.poles();
    // Cosine spacing of z makes (z(t), ρ(t)) smooth in t up to the poles, where ρ ~ √(z − z₀).
    let mid = 0.5 * (bottom + top);
    let half = 0.5 * (top - bottom);
    let point_at = |t: f64| -> ProfilePoint {
        let z = mid - half * (PI * t).cos();
        ProfilePoint {
            radius: profile.squared_radius(z).max(0.0).sqrt(),
            height: z,
        }
    };
    // Arc length on a fine polyline in t (chord error ~ (step)² × curvature).
    const SAMPLES_PER_RING: usize = 64;
    let fine = (SAMPLES_PER_RING * ring_count(PI * a + d, h)).max(4096);
    let mut arc = Vec::with_capacity(fine + 1);
    arc.push(0.0);
    let mut previous = point_at(0.0);
    for i in 1..=fine {
        let p = point_at(i as f64 / fine as f64);
        let step = (p.radius - previous.radius).hypot(p.height - previous.height);
        arc.push(arc[i - 1] + step);
        previous = p;
    }
    let total = arc[fine];
    let rings = ring_count(total, h);
    let mut profile_points = Vec::with_capacity(rings);
    let mut sample = 0;
    for k in 1..rings {
        let s = total * k as f64 / rings as f64;
        while arc[sample + 1] < s {
            sample += 1;
        }
        let fraction = (s - arc[sample]) / (arc[sample + 1] - arc[sample]);
        let ring = point_at((sample as f64 + fraction) / fine as f64);
        require(
            "target_edge",
            h,
            ring.radius > 0.0,
            "small enough to resolve the profile",
        )?;
        profile_points.push(ring);
    }
    let (positions, triangles) = revolve(&frame, bottom, &profile_points, top, h);
    finish(positions, triangles)
}

/// The dumbbell's squared-radius profile `g(z)` (see [`dumbbell`]).
struct DumbbellProfile {
    sphere_radius: f64,
    half_separation: f64,
    neck_radius: f64,
    taper_start: f64,
    blend: f64,
}

impl DumbbellProfile {
    fn new(sphere_radius: f64, separation: f64, neck_radius: f64, neck_blend: f64) -> Self {
        let half_separation = separation / 2.0;
        Self {
            sphere_radius,
            half_separation,
            neck_radius,
            taper_start: (half_separation - sphere_radius / 2.0).max(0.0),
            blend: neck_blend * sphere_radius * neck_radius,
        }
    }

    fn squared_radius(&self, z: f64) -> f64 {
        let a2 = self.sphere_radius * self.sphere_radius;
        let n2 = self.neck_radius * self.neck_radius;
        let c = self.half_separation;
        let taper = (z.abs() - self.taper_start).max(0.0) / (c - self.taper_start);
        let parts = [
            a2 - (z + c) * (z + c),
            a2 - (z - c) * (z - c),
            n2 - (a2 + n2) * taper.powi(4),
        ];
        // Log-sum-exp shifted by the maximum, so no exponential overflows.
        let top = parts[0].max(parts[1]).max(parts[2]);
        let sum: f64 = parts.iter().map(|g| ((g - top) / self.blend).exp()).sum();
        top + self.blend * sum.ln()
    }

    /// The two zeros of `g`, by bisection. `g > 0` at the spheres' outer poles `±(d/2 + a)`
    /// (the smooth maximum exceeds the largest part, 0 there) and `g < 0` at `±(d/2 + 2a)` (all
    /// parts are at most `−a²` and the smoothing adds at most `k ln 3 < a²`); `g` is even.
    fn poles(&self) -> (f64, f64) {
        let (a, c) = (self.sphere_radius, self.half_separation);
        let (mut inside, mut outside) = (c + a, c + 2.0 * a);
        // 200 halvings reach adjacent floating-point numbers from any start.
        for _ in 0..200 {
            let middle = 0.5 * (inside + outside);
            if middle == inside || middle == outside {
                break;
            }
            if self.squared_radius(middle) > 0.0 {
                inside = middle;
            } else {
                outside = middle;
            }
        }
        (-inside, inside)
    }
}

/// A point of a profile curve: distance from the axis and height along it.
#[derive(Clone, Copy, Debug)]
struct ProfilePoint {
    radius: f64,
    height: f64,
}

/// Number of arc-length intervals between the poles, spaced about `h √3 / 2` (the height of
/// an equilateral triangle); at least 2, so there is a ring.
fn ring_count(length: f64, h: f64) -> usize {
    ((length / (h * 3f64.sqrt() / 2.0)).round() as usize).max(2)
}

/// One ring of vertices: `count` points at angles `2π (i + shift) / count`, numbered from
/// `start`.
#[derive(Clone, Copy, Debug)]
struct Ring {
    start: usize,
    count: usize,
    shift: f64,
}

impl Ring {
    /// Angle of point `i` (any integer: it wraps), in turns, unwrapped.
    fn turns(&self, i: i64) -> f64 {
        (i as f64 + self.shift) / self.count as f64
    }

    fn vertex(&self, i: i64) -> u32 {
        (self.start + i.rem_euclid(self.count as i64) as usize) as u32
    }
}

/// Meshes the surface of revolution through the `rings` (bottom to top), closed by the poles
/// at heights `bottom` and `top`. Vertex 0 is the bottom pole, the last one the top pole.
fn revolve(
    frame: &Frame,
    bottom: f64,
    rings: &[ProfilePoint],
    top: f64,
    h: f64,
) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let mut positions = vec![frame.place(0.0, 0.0, bottom)];
    let mut layout = Vec::with_capacity(rings.len());
    for (j, p) in rings.iter().enumerate() {
        let ring = Ring {
            start: positions.len(),
            count: ((TAU * p.radius / h).round() as usize).max(3),
            shift: if j % 2 == 1 { 0.5 } else { 0.0 },
        };
        for i in 0..ring.count as i64 {
            let angle = TAU * ring.turns(i);
            positions.push(frame.place(p.radius * angle.cos(), p.radius * angle.sin(), p.height));
        }
        layout.push(ring);
    }
    let top_pole = positions.len() as u32;
    positions.push(frame.place(0.0, 0.0, top));
    // Counter-clockwise in (angle, height) is outward (∂/∂φ × ∂/∂s points away from the axis).
    let mut triangles = Vec::with_capacity(2 * positions.len());
    if let (Some(first), Some(last)) = (layout.first(), layout.last()) {
        for i in 0..first.count as i64 {
            triangles.push([0, first.vertex(i + 1), first.vertex(i)]);
        }
        for pair in layout.windows(2) {
            stitch(pair[0], pair[1], &positions, &mut triangles);
        }
        for i in 0..last.count as i64 {
            triangles.push([last.vertex(i), last.vertex(i + 1), top_pole]);
        }
    }
    (positions, triangles)
}

/// Triangulates the band between ring `lower` and ring `upper` (above it): `lower.count +
/// upper.count` triangles, each closing the band's front with the shorter of its two possible
/// diagonals (the greedy rule that keeps triangles closest to equilateral).
fn stitch(lower: Ring, upper: Ring, positions: &[DVec3], triangles: &mut Vec<[u32; 3]>) {
    // The upper point nearest in angle to the lower ring's point 0 starts the band.
    let start = (lower.turns(0) * upper.count as f64 - upper.shift).round() as i64;
    let (lower_count, upper_count) = (lower.count as i64, upper.count as i64);
    let distance = |a: u32, b: u32| positions[a as usize].distance_squared(positions[b as usize]);
    let (mut i, mut m) = (0i64, 0i64);
    while i < lower_count || m < upper_count {
        let advance_lower = m == upper_count
            || (i < lower_count
                && distance(lower.vertex(i + 1), upper.vertex(start + m))
                    <= distance(lower.vertex(i), upper.vertex(start + m + 1)));
        if advance_lower {
            triangles.push([
                lower.vertex(i),
                lower.vertex(i + 1),
                upper.vertex(start + m),
            ]);
            i += 1;
        } else {
            triangles.push([
                lower.vertex(i),
                upper.vertex(start + m + 1),
                upper.vertex(start + m),
            ]);
            m += 1;
        }
    }
}
