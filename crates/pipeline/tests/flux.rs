//! The flux volume target: the divergence theorem on closed polyhedra, the convergence order
//! of the quadrature in space and of the rules in time, and the tracker's volumes under
//! compressible, translating and divergence-free flows.

use glam::DVec3;
use meniscus_fields::{
    EnrightConfig, EnrightField, FieldScale, UniformTranslationConfig, UniformTranslationField,
    VelocityField,
};
use meniscus_mesh::TriMesh;
use meniscus_mesh::generators::{TorusParams, icosphere, torus};
use meniscus_pipeline::{
    FluxError, FrontTracker, StepSurfaces, TimeRule, TrackerConfig, TrackerError, VolumeTarget,
    step_volume_change, step_volume_change_and_defects, surface_flux, triangle_volume_defects,
};
use meniscus_volume::VolumeConfig;

/// `u = a (x − c)`: divergence `3a` everywhere, so the flux through any closed surface is
/// `3a` times the volume it encloses, and a region carried by it grows as `e^{3at}`.
struct UniformExpansion {
    rate: f64,
    centre: DVec3,
}

impl VelocityField for UniformExpansion {
    fn velocity(&self, x: DVec3, _t: f64) -> DVec3 {
        self.rate * (x - self.centre)
    }
    fn scale(&self) -> FieldScale {
        FieldScale::try_new(self.rate.abs(), 1.0).expect("scale")
    }
}

/// Finite where `x < limit`, NaN beyond.
struct NanBeyond(f64);

impl VelocityField for NanBeyond {
    fn velocity(&self, x: DVec3, _t: f64) -> DVec3 {
        if x.x < self.0 { DVec3::X } else { DVec3::NAN }
    }
    fn scale(&self) -> FieldScale {
        FieldScale::try_new(1.0, 1.0).expect("scale")
    }
}

fn sphere() -> TriMesh {
    icosphere(DVec3::splat(0.5), 0.2, 8)
}

fn small_torus() -> TriMesh {
    torus(&TorusParams {
        center: DVec3::new(0.1, -0.2, 0.3),
        major_radius: 1.0,
        minor_radius: 0.35,
        target_edge: 0.1,
        ..TorusParams::default()
    })
    .expect("torus")
}

/// The step from `t` to `t + dt` through `start`, `mid` and `end`.
fn surfaces<'a>(
    start: &'a TriMesh,
    mid: &'a TriMesh,
    end: &'a TriMesh,
    t: f64,
    dt: f64,
    rule: TimeRule,
) -> StepSurfaces<'a> {
    StepSurfaces {
        start,
        mid: Some(mid),
        end,
        t,
        dt,
        rule,
    }
}

fn relative_gap(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// Flux of a linear field through a closed polyhedron against `3a V` (the integrand is
/// linear on each flat triangle, so the rule is exact): identical up to rounding on a
/// sphere and on a torus (not star-shaped about the field's centre).
#[test]
fn flux_of_a_uniform_expansion_is_three_a_times_the_volume() {
    let field = UniformExpansion {
        rate: 0.7,
        centre: DVec3::new(0.3, 0.1, -0.2),
    };
    for mesh in [sphere(), small_torus()] {
        let flux = surface_flux(&mesh, &field, 0.0).expect("flux");
        let expected = 3.0 * field.rate * mesh.signed_volume();
        assert!(relative_gap(flux, expected) < 1e-12, "{flux} vs {expected}");
    }
}

/// A constant field has no divergence: zero flux through a closed surface, to rounding of
/// the `|u| A` terms summed.
#[test]
fn flux_of_a_uniform_translation_vanishes() {
    let field = UniformTranslationField::try_new(UniformTranslationConfig {
        velocity: DVec3::new(0.4, -1.3, 0.9),
    })
    .expect("field");
    for mesh in [sphere(), small_torus()] {
        let flux = surface_flux(&mesh, &field, 0.0).expect("flux");
        let scale = 1.7 * mesh.area();
        assert!(flux.abs() < 1e-14 * scale, "{flux:e} against {scale:e}");
    }
}

/// Enright's field is divergence-free: through a closed polyhedron the exact flux is zero,
/// and what the rule leaves is its quadrature error, far below `U A`.
#[test]
fn flux_of_enright_through_a_closed_surface_is_quadrature_error() {
    let field = EnrightField::try_new(EnrightConfig::default()).expect("field");
    let mesh = icosphere(DVec3::splat(0.35), 0.15, 16);
    for t in [0.0, 0.4, 1.1] {
        let flux = surface_flux(&mesh, &field, t).expect("flux");
        let scale = field.scale().velocity() * mesh.area();
        assert!(flux.abs() < 1e-10 * scale, "t = {t}: {flux:e}");
    }
}

/// The composite rule on one curved-integrand triangle split into `4^k` congruent ones:
/// successive differences shrink by `2^6` (degree 5 exact, error `O(h⁶)` per unit area).
#[test]
fn quadrature_error_decreases_as_the_sixth_power_of_the_size() {
    struct Smooth;
    impl VelocityField for Smooth {
        fn velocity(&self, x: DVec3, _t: f64) -> DVec3 {
            DVec3::new(0.0, 0.0, (2.0 * x.x + x.y).cos())
        }
        fn scale(&self) -> FieldScale {
            FieldScale::try_new(1.0, 1.0).expect("scale")
        }
    }
    let flux_at = |level: u32| {
        let n = 1usize << level;
        let (mut positions, mut triangles) = (Vec::new(), Vec::new());
        let index = |i: usize, j: usize| (i * (n + 1) + j) as u32;
        for i in 0..=n {
            for j in 0..=n {
                positions.push(DVec3::new(i as f64 / n as f64, j as f64 / n as f64, 0.0));
            }
        }
        // The triangle (0,0), (1,0), (0,1): cells below the anti-diagonal.
        for i in 0..n {
            for j in 0..n - i {
                triangles.push([index(i, j), index(i + 1, j), index(i, j + 1)]);
                if i + j + 1 < n {
                    triangles.push([index(i + 1, j), index(i + 1, j + 1), index(i, j + 1)]);
                }
            }
        }
        let mesh = TriMesh::new_unchecked(positions, triangles);
        surface_flux(&mesh, &Smooth, 0.0).expect("flux")
    };
    let values: Vec<f64> = (0..5).map(flux_at).collect();
    let differences: Vec<f64> = values.windows(2).map(|w| (w[0] - w[1]).abs()).collect();
    for pair in differences.windows(2) {
        let order = (pair[0] / pair[1]).log2();
        assert!(
            (5.8..6.2).contains(&order),
            "order {order}: {differences:?}"
        );
    }
}

/// `V(τ) = V₀ e^{3aτ}` for the surface carried exactly by a uniform expansion: the
/// trapezoid rule's error falls 8 times per halving of `dt`, Simpson's 32 times.
#[test]
fn time_rules_have_orders_two_and_four() {
    let field = UniformExpansion {
        rate: 1.5,
        centre: DVec3::splat(0.5),
    };
    let start = sphere();
    let carried = |tau: f64| {
        let s = (field.rate * tau).exp();
        let positions = start
            .positions()
            .iter()
            .map(|&p| field.centre + s * (p - field.centre))
            .collect();
        TriMesh::new_unchecked(positions, start.triangles().to_vec())
    };
    let error = |rule: TimeRule, dt: f64| {
        let (mid, end) = (carried(0.5 * dt), carried(dt));
        let flux =
            step_volume_change(&field, &surfaces(&start, &mid, &end, 0.0, dt, rule)).expect("flux");
        assert_eq!(flux.rule, rule);
        let exact = end.signed_volume() - start.signed_volume();
        (flux.change - exact).abs()
    };
    for (rule, expected) in [(TimeRule::Trapezoid, 3.0), (TimeRule::Simpson, 5.0)] {
        let order = (error(rule, 0.04) / error(rule, 0.02)).log2();
        assert!(
            (order - expected).abs() < 0.2,
            "{rule:?}: local order {order}"
        );
    }
}

#[test]
fn a_non_finite_velocity_names_the_triangle() {
    let mesh = TriMesh::new_unchecked(
        vec![
            DVec3::ZERO,
            DVec3::new(0.1, 0.0, 0.0),
            DVec3::new(0.0, 0.1, 0.0),
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(1.1, 0.0, 0.0),
            DVec3::new(1.0, 0.1, 0.0),
        ],
        vec![[0, 1, 2], [3, 4, 5]],
    );
    assert!(matches!(
        surface_flux(&mesh, &NanBeyond(0.5), 0.0),
        Err(FluxError::NonFiniteVelocity { triangle: 1, .. })
    ));
}

/// Runs `steps` tracker steps of `dt` through `field` with `target`, checking the reported
/// volumes at each, and returns the tracker.
fn track(
    field: &dyn VelocityField,
    target: VolumeTarget,
    steps: u32,
    dt: f64,
) -> (FrontTracker, Vec<meniscus_pipeline::StepReport>) {
    let mut config = TrackerConfig::default();
    config.remeshing.as_mut().expect("remeshing").volume_target = target;
    let mut tracker = FrontTracker::new(sphere(), config).expect("tracker");
    let mut reports = Vec::new();
    for k in 0..steps {
        let report = tracker.step(field, f64::from(k) * dt, dt).expect("step");
        let v = &report.volumes;
        match target {
            VolumeTarget::Flux { .. } | VolumeTarget::LocalFlux { .. } => {
                let flux = v.flux.as_ref().expect("flux reported");
                assert_eq!(v.target, Some(v.before + flux.change));
                assert!(relative_gap(v.after, v.before + flux.change) < 1e-12);
            }
            VolumeTarget::Advected => assert!(v.flux.is_none() && v.target.is_none()),
        }
        reports.push(report);
    }
    (tracker, reports)
}

/// Under `u = a (x − c)` the tracked volume grows as `e^{3at}` (Simpson's and RK4's errors
/// are `O(dt⁵)` per step), and the flux rates are `3a` times the volumes they are taken on.
#[test]
fn tracker_follows_the_volume_of_a_compressible_flow() {
    let field = UniformExpansion {
        rate: -0.8,
        centre: DVec3::new(0.45, 0.5, 0.55),
    };
    let dt = 0.01;
    let (tracker, reports) = track(&field, VolumeTarget::default(), 3, dt);
    for report in &reports {
        let flux = report.volumes.flux.as_ref().expect("flux");
        assert!(relative_gap(flux.rate_start, 3.0 * field.rate * report.volumes.before) < 1e-12);
        assert!(relative_gap(flux.rate_end, 3.0 * field.rate * report.volumes.advected) < 1e-12);
        let grown = report.volumes.before * (3.0 * field.rate * dt).exp();
        assert!(relative_gap(report.volumes.after, grown) < 1e-11);
    }
    let expected = tracker.initial_volume() * (3.0 * field.rate * 3.0 * dt).exp();
    assert!(relative_gap(tracker.surface().signed_volume(), expected) < 1e-10);
}

/// A translation moves the surface without changing its volume: zero flux, target the
/// volume before the step.
#[test]
fn tracker_keeps_the_volume_of_a_translation() {
    let field = UniformTranslationField::try_new(UniformTranslationConfig {
        velocity: DVec3::new(0.3, 0.2, -0.1),
    })
    .expect("field");
    let (tracker, reports) = track(&field, VolumeTarget::default(), 2, 0.01);
    for report in &reports {
        let flux = report.volumes.flux.as_ref().expect("flux");
        assert!(flux.change.abs() < 1e-15 * report.volumes.before);
    }
    assert!(relative_gap(tracker.surface().signed_volume(), tracker.initial_volume()) < 1e-12);
}

/// Through Enright's divergence-free field, advecting the vertices alone changes the
/// polyhedral volume at every step; the flux target keeps it to rounding, the advected
/// target keeps the drift.
#[test]
fn flux_target_removes_the_vertex_advection_drift() {
    let field = EnrightField::try_new(EnrightConfig::default()).expect("field");
    let drift = |target| {
        let (tracker, reports) = track(&field, target, 2, 0.02);
        let advection: f64 = reports
            .iter()
            .map(|r| (r.volumes.advected - r.volumes.before).abs())
            .sum();
        let drift = (tracker.surface().signed_volume() - tracker.initial_volume()).abs();
        (
            drift / tracker.initial_volume(),
            advection / tracker.initial_volume(),
        )
    };
    let (flux_drift, advection) = drift(VolumeTarget::default());
    let (advected_drift, _) = drift(VolumeTarget::Advected);
    // Measured: advection 3.4e-4 of the volume over the two steps, flux drift 1.4e-11.
    assert!(
        advection > 1e-5,
        "the vertex advection changes the volume: {advection:e}"
    );
    assert!(flux_drift < 1e-6 * advection, "flux target: {flux_drift:e}");
    assert!(
        advected_drift > 0.1 * advection,
        "advected target: {advected_drift:e}"
    );
}

#[test]
fn a_fixed_target_volume_conflicts_with_the_flux_target() {
    let mut config = TrackerConfig::default();
    let remeshing = config.remeshing.as_mut().expect("remeshing");
    remeshing.volume = Some(VolumeConfig {
        target_volume: Some(1.0),
        ..VolumeConfig::default()
    });
    assert!(matches!(
        FrontTracker::new(sphere(), config.clone()),
        Err(TrackerError::InvalidConfig {
            field: "remeshing.volume.target_volume",
            ..
        })
    ));
    config.remeshing.as_mut().expect("remeshing").volume_target = VolumeTarget::Advected;
    assert!(FrontTracker::new(sphere(), config).is_ok());
}

/// The RON form of the enum, as scenario files write it.
#[test]
fn volume_target_reads_from_ron() {
    let config: TrackerConfig =
        ron::from_str("(remeshing: Some((volume_target: Flux(time_rule: Trapezoid))))")
            .expect("ron");
    assert_eq!(
        config.remeshing.expect("remeshing").volume_target,
        VolumeTarget::Flux {
            time_rule: TimeRule::Trapezoid
        }
    );
    let config: TrackerConfig =
        ron::from_str("(remeshing: Some((volume_target: Advected)))").expect("ron");
    assert_eq!(
        config.remeshing.expect("remeshing").volume_target,
        VolumeTarget::Advected
    );
}

/// The surface at `t` and advected by `dt/2` and `dt` with RK4 (the midpoint for Simpson).
fn advected_states(
    mesh: &TriMesh,
    field: &dyn VelocityField,
    t: f64,
    dt: f64,
) -> (TriMesh, TriMesh) {
    let moved = |h: f64| {
        let mut p = mesh.positions().to_vec();
        meniscus_fields::advect(&mut p, field, meniscus_fields::Integrator::Rk4, t, h)
            .expect("advect");
        TriMesh::new_unchecked(p, mesh.triangles().to_vec())
    };
    (moved(0.5 * dt), moved(dt))
}

/// A translation moves every flat triangle rigidly along the straight lines its corners
/// follow, so nothing is missed: every defect is zero, to the rounding of `|u| dt A`.
#[test]
fn triangle_defects_of_a_translation_vanish() {
    let field = UniformTranslationField::try_new(UniformTranslationConfig {
        velocity: DVec3::new(0.4, -1.3, 0.9),
    })
    .expect("field");
    let dt = 0.05;
    for mesh in [sphere(), small_torus()] {
        let (mid, end) = advected_states(&mesh, &field, 0.0, dt);
        for rule in [TimeRule::Simpson, TimeRule::Trapezoid] {
            let defects =
                triangle_volume_defects(&field, &surfaces(&mesh, &mid, &end, 0.0, dt, rule))
                    .expect("defects");
            assert_eq!(defects.len(), mesh.triangle_count());
            let scale = 1.7 * dt * mesh.area() / mesh.triangle_count() as f64;
            for (t, d) in defects.iter().enumerate() {
                assert!(d.abs() < 1e-12 * scale, "{rule:?} triangle {t}: {d:e}");
            }
        }
    }
}

/// Per unit area, the mean magnitude of `values` (one per triangle) and the mean jump
/// across an edge.
fn density_and_jump(mesh: &TriMesh, values: &[f64]) -> (f64, f64) {
    let density: Vec<f64> = (0..mesh.triangle_count())
        .map(|t| {
            let [a, b, c] = mesh.triangle_corners(t);
            values[t] / (0.5 * (b - a).cross(c - a).length())
        })
        .collect();
    let mut sides: Vec<([u32; 2], usize)> = Vec::new();
    for (t, tri) in mesh.triangles().iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            sides.push(([a.min(b), a.max(b)], t));
        }
    }
    sides.sort_unstable();
    let jumps: Vec<f64> = sides
        .windows(2)
        .filter(|w| w[0].0 == w[1].0)
        .map(|w| (density[w[0].1] - density[w[1].1]).abs())
        .collect();
    let mean = density.iter().map(|d| d.abs()).sum::<f64>() / density.len() as f64;
    (mean, jumps.iter().sum::<f64>() / jumps.len() as f64)
}

/// The defects add up to the flux's volume change less the change of the polyhedral volume
/// (the swept volumes tile the region between the two polyhedra), and on Enright's field
/// they are a smooth field, far from zero (the flow bends the triangles between their
/// corners), of which the sum is a small remainder; Simpson's parabolic paths leave out the
/// corners' own curved motion, which the trapezoid rule's straight ones count.
#[test]
fn triangle_defects_add_up_to_what_the_flux_target_restores() {
    let field = EnrightField::try_new(EnrightConfig::default()).expect("field");
    let mesh = icosphere(DVec3::splat(0.35), 0.15, 16);
    let (t, dt) = (0.4, 0.02);
    let (mid, end) = advected_states(&mesh, &field, t, dt);
    let mut magnitudes = Vec::new();
    for rule in [TimeRule::Simpson, TimeRule::Trapezoid] {
        let defects = triangle_volume_defects(&field, &surfaces(&mesh, &mid, &end, t, dt, rule))
            .expect("defects");
        let flux = step_volume_change(&field, &surfaces(&mesh, &mid, &end, t, dt, rule))
            .expect("flux")
            .change;
        let polyhedral = end.signed_volume() - mesh.signed_volume();
        let sum: f64 = defects.iter().sum();
        let largest = defects.iter().fold(0.0f64, |m, d| m.max(d.abs()));
        let magnitude: f64 = defects.iter().map(|d| d.abs()).sum();
        // (Rounding: that of the two mesh volumes, each a sum of cones about the origin.)
        assert!(
            (sum - (flux - polyhedral)).abs() < 1e-12 * mesh.signed_volume(),
            "{rule:?}: {sum:e} against {:e}",
            flux - polyhedral
        );
        // Measured: the sum is 1/40 of the magnitudes under Simpson, 1/90 under the trapezoid.
        assert!(largest > 0.0 && sum.abs() < 0.1 * magnitude, "{rule:?}");
        // A smooth field: per unit area, neighbours differ by a small part of its size (the
        // trapezoid rule's straight paths leave more of the corners' curved motion in it).
        // Measured: 6 % under Simpson, 9 % under the trapezoid rule.
        let (mean, jump) = density_and_jump(&mesh, &defects);
        let smooth = match rule {
            TimeRule::Simpson => 0.1,
            TimeRule::Trapezoid => 0.15,
        };
        assert!(
            jump < smooth * mean,
            "{rule:?}: jump {jump:e}, mean {mean:e}"
        );
        magnitudes.push(magnitude);
    }
    // On the parabolic paths Simpson's flux sees, the corners' curved motion no longer counts
    // as a defect: the field is less than half the straight paths' (measured: 0.45).
    assert!(
        magnitudes[0] < 0.6 * magnitudes[1],
        "Simpson {:e}, trapezoid {:e}",
        magnitudes[0],
        magnitudes[1]
    );
}

/// Under the local flux target the volume stage aims each cell at its share of the defects:
/// the volume after the step is the flux target as under [`VolumeTarget::Flux`], and the
/// uniform offset that meets it is smaller (the defects were put back where they arose).
#[test]
fn local_flux_target_keeps_the_volume_with_a_smaller_global_offset() {
    let field = EnrightField::try_new(EnrightConfig::default()).expect("field");
    let offsets = |target| {
        let (tracker, reports) = track(&field, target, 2, 0.02);
        let drift = (tracker.surface().signed_volume() - tracker.initial_volume()).abs()
            / tracker.initial_volume();
        let offset: f64 = reports
            .iter()
            .map(|r| {
                let v = r.volume_optimisation.as_ref().expect("volume stage");
                v.global.as_ref().expect("global step").offset.abs()
            })
            .sum();
        (drift, offset)
    };
    let (flux_drift, flux_offset) = offsets(VolumeTarget::Flux {
        time_rule: TimeRule::Simpson,
    });
    let (local_drift, local_offset) = offsets(VolumeTarget::LocalFlux {
        time_rule: TimeRule::Simpson,
    });
    assert!(
        flux_drift < 1e-9 && local_drift < 1e-9,
        "{flux_drift:e} {local_drift:e}"
    );
    assert!(
        local_offset < 0.5 * flux_offset,
        "global offsets: local flux {local_offset:e}, flux {flux_offset:e}"
    );
}

/// The one-pass figures of a step are those of the separate integrals, bit for bit: its rates
/// are [`surface_flux`] on each surface (summed in the same order), its defects those of
/// [`triangle_volume_defects`], under both rules and with more triangles than one chunk.
#[test]
fn one_pass_flux_and_defects_are_the_separate_integrals() {
    let field = EnrightField::try_new(EnrightConfig::default()).expect("field");
    let mesh = icosphere(DVec3::splat(0.35), 0.15, 16);
    assert!(mesh.triangle_count() > 2048, "several chunks");
    let (t, dt) = (0.4, 0.02);
    let (mid, end) = advected_states(&mesh, &field, t, dt);
    for rule in [TimeRule::Simpson, TimeRule::Trapezoid] {
        let step = surfaces(&mesh, &mid, &end, t, dt, rule);
        let (report, defects) = step_volume_change_and_defects(&field, &step).expect("flux");
        assert_eq!(
            report.rate_start,
            surface_flux(&mesh, &field, t).expect("start")
        );
        assert_eq!(
            report.rate_end,
            surface_flux(&end, &field, t + dt).expect("end")
        );
        let mid_rate = surface_flux(&mid, &field, t + 0.5 * dt).expect("mid");
        match rule {
            TimeRule::Simpson => assert_eq!(report.rate_mid, Some(mid_rate)),
            TimeRule::Trapezoid => assert_eq!(report.rate_mid, None),
        }
        assert_eq!(report, step_volume_change(&field, &step).expect("flux"));
        assert_eq!(
            defects,
            triangle_volume_defects(&field, &step).expect("defects")
        );
    }
}
