//! The front tracker end to end on small surfaces: what a step guarantees and the errors it
//! names.

use glam::DVec3;
use meniscus_fields::{
    FieldScale, Integrator, RigidRotationConfig, RigidRotationField, UniformTranslationConfig,
    UniformTranslationField, VelocityField,
};
use meniscus_mesh::generators::icosphere;
use meniscus_mesh::measures::SurfaceMeasures;
use meniscus_mesh::quality::QualityReport;
use meniscus_mesh::{Openness, TriMesh};
use meniscus_pipeline::{
    Checkpoint, CollisionHold, EdgeBounds, EdgeMetric, FrontTracker, QualityGuard, RemeshConfig,
    SamplingError, Sizing, TrackerConfig, TrackerError, adaptive_samples, remesh,
};
use meniscus_topology::self_intersections;

fn sphere() -> TriMesh {
    icosphere(DVec3::splat(0.5), 0.2, 8)
}

/// A field that is NaN at one point of the surface and zero elsewhere.
struct NanAt(DVec3);

impl VelocityField for NanAt {
    fn velocity(&self, x: DVec3, _t: f64) -> DVec3 {
        if x == self.0 { DVec3::NAN } else { DVec3::ZERO }
    }
    fn scale(&self) -> FieldScale {
        FieldScale::try_new(1.0, 1.0).expect("scale")
    }
}

#[test]
fn remeshing_steps_keep_a_closed_genus_zero_surface_and_its_volume() {
    let field = RigidRotationField::try_new(RigidRotationConfig::default()).expect("field");
    let mut tracker = FrontTracker::new(sphere(), TrackerConfig::default()).expect("tracker");
    for k in 0..3 {
        let report = tracker.step(&field, k as f64 * 0.01, 0.01).expect("step");
        let surface = tracker.surface();
        surface
            .validate(Openness::Closed)
            .expect("closed, oriented, manifold");
        let measures = SurfaceMeasures::compute(surface).expect("measures");
        assert_eq!((measures.component_count, measures.total_genus), (1, 0));
        assert!(report.remesh.is_some() && report.volume_optimisation.is_some());
        // A rotation keeps the volume; remeshing alone loses some, the volume stage restores it.
        let remesh_loss = (report.volumes.remeshed - report.volumes.advected).abs();
        let final_error = (report.volumes.after - report.volumes.advected).abs();
        assert!(
            final_error < 0.1 * remesh_loss,
            "volume error {final_error:e} vs remeshing's {remesh_loss:e}"
        );
        assert!(
            report.volume_change_pct.abs() < 0.05,
            "{}",
            report.volume_change_pct
        );
    }
}

#[test]
fn advection_only_moves_vertices_and_keeps_triangles() {
    let field = RigidRotationField::try_new(RigidRotationConfig::default()).expect("field");
    let config = TrackerConfig {
        remeshing: None,
        ..TrackerConfig::default()
    };
    let initial = sphere();
    let mut tracker = FrontTracker::new(initial.clone(), config).expect("tracker");
    let report = tracker.step(&field, 0.0, 0.01).expect("step");
    assert_eq!(tracker.surface().triangles(), initial.triangles());
    assert!(report.remesh.is_none() && report.sampling.is_none());
    assert!(tracker.surface().positions() != initial.positions());
}

#[test]
fn errors_name_the_step_and_the_vertex() {
    let mesh = sphere();
    let bad = mesh.positions()[17];
    let mut tracker = FrontTracker::new(mesh.clone(), TrackerConfig::default()).expect("tracker");
    assert_eq!(
        tracker
            .step(&NanAt(bad), 0.0, 0.01)
            .expect_err("NaN velocity"),
        TrackerError::NonFiniteVelocity {
            step: 1,
            vertex: 17
        }
    );
    assert_eq!(
        tracker.surface(),
        &mesh,
        "a failed step leaves the surface as it was"
    );
    assert!(matches!(
        tracker.step(&NanAt(bad), 0.0, -1.0),
        Err(TrackerError::InvalidTime { .. })
    ));
    let (p, mut t) = mesh.into_parts();
    t.iter_mut().for_each(|tri| tri.swap(1, 2));
    let inside_out = TriMesh::new_unchecked(p, t);
    assert!(matches!(
        FrontTracker::new(inside_out, TrackerConfig::default()),
        Err(TrackerError::NonPositiveVolume { .. })
    ));
}

/// Uniform sampling of a sphere with bands chosen so that every edge is too long (each adds
/// its midpoint) or too short.
#[test]
fn adaptive_sampling_follows_the_edge_band() {
    let mesh = sphere();
    let edges = 3 * mesh.triangle_count() / 2;
    let mean = mesh.mean_edge_length();
    let sample = |reference: f64, min_factor: f64, max_factor: f64| {
        let bounds = EdgeBounds {
            min_factor,
            max_factor,
            ..EdgeBounds::default()
        };
        adaptive_samples(
            &mesh,
            reference,
            &Sizing::Uniform,
            bounds,
            EdgeMetric::Euclidean,
        )
        .expect("sample")
    };
    let all_long = sample(0.1 * mean, 0.0, 1.0);
    assert_eq!(
        (
            all_long.report.long_edges,
            all_long.report.short_edges,
            all_long.seeds.len()
        ),
        (edges, 0, mesh.vertex_count() + edges)
    );
    // Short edges collapse as a matching: each collapse trades two seeds for one, and every
    // short edge left has an end point that went with another (at least a quarter of the
    // vertices are matched).
    let all_short = sample(20.0 * mean, 0.5, 1.0);
    let collapsed = all_short.report.collapsed_edges;
    assert_eq!(
        (
            all_short.report.short_edges,
            all_short.report.removed_vertices,
            all_short.seeds.len()
        ),
        (edges, 2 * collapsed, mesh.vertex_count() - collapsed)
    );
    assert!(
        4 * collapsed >= mesh.vertex_count(),
        "{collapsed} collapses"
    );
    let inside = sample(10.0 * mean, 0.01, 1.0);
    assert_eq!(
        (inside.report.short_edges, inside.report.long_edges),
        (0, 0)
    );
    assert_eq!(inside.seeds, mesh.positions());
    assert!(matches!(
        adaptive_samples(
            &mesh,
            0.0,
            &Sizing::Uniform,
            EdgeBounds::default(),
            EdgeMetric::Euclidean
        ),
        Err(SamplingError::BadReference { .. })
    ));
}

#[test]
fn remesh_gives_a_closed_surface_with_the_requested_vertices() {
    let mesh = icosphere(DVec3::ZERO, 1.0, 24);
    let seeds = meniscus_cvt::random_surface_points(&mesh, 500, 3).expect("seeds");
    let remeshed = remesh(&mesh, &seeds, &RemeshConfig::default()).expect("remesh");
    remeshed.mesh.validate(Openness::Closed).expect("closed");
    assert_eq!(
        remeshed.mesh.vertex_count(),
        500 + remeshed.report.conformation.inserted.total()
    );
    assert_eq!(remeshed.seeds, remeshed.mesh.positions());
    assert!(remeshed.report.conformation.conforming);
}

/// Random seeds left unoptimised give a dual with small angles; the guard resumes the CVT
/// until the smallest angle is reached, and does nothing for a dual that already has it.
#[test]
fn quality_guard_resumes_the_cvt_until_the_smallest_angle_is_reached() {
    let mesh = icosphere(DVec3::ZERO, 1.0, 24);
    let seeds = meniscus_cvt::random_surface_points(&mesh, 500, 3).expect("seeds");
    let guard = QualityGuard {
        min_angle_deg: 25.0,
        max_rounds: 4,
        lloyd_iterations: 5,
        lbfgs_iterations: 10,
    };
    let mut config = RemeshConfig::default();
    config.cvt.lloyd_iterations = 0;
    config.cvt.lbfgs_iterations = 0;
    let unguarded = remesh(&mesh, &seeds, &config).expect("remesh");
    let first = QualityReport::of(&unguarded.mesh).min_angle_deg;
    assert!(first < 25.0, "random seeds gave {first} deg");
    assert!(unguarded.report.guard_rounds.is_empty());

    config.quality_guard = Some(guard);
    let guarded = remesh(&mesh, &seeds, &config).expect("remesh");
    let rounds = &guarded.report.guard_rounds;
    assert_eq!(rounds[0], first);
    assert!(rounds.len() < guard.max_rounds, "{rounds:?}");
    let last = QualityReport::of(&guarded.mesh).min_angle_deg;
    assert!(last >= 25.0, "{last} deg after {rounds:?}");
    guarded.mesh.validate(Openness::Closed).expect("closed");
    assert_eq!(guarded.seeds, guarded.mesh.positions());

    config.quality_guard = Some(QualityGuard {
        min_angle_deg: 0.0,
        ..guard
    });
    let untouched = remesh(&mesh, &seeds, &config).expect("remesh");
    assert!(untouched.report.guard_rounds.is_empty());
    assert_eq!(untouched.mesh.positions(), unguarded.mesh.positions());
}

/// A run resumed from a checkpoint (through RON, as a solver would store it) takes the steps
/// the uninterrupted run takes, bit for bit; a bad checkpoint is refused, naming its field.
#[test]
fn a_resumed_run_continues_bit_for_bit() {
    let field = RigidRotationField::try_new(RigidRotationConfig::default()).expect("field");
    let config = TrackerConfig::default();
    let mut whole = FrontTracker::new(sphere(), config.clone()).expect("tracker");
    let mut first = FrontTracker::new(sphere(), config.clone()).expect("tracker");
    for k in 0..2 {
        whole.step(&field, k as f64 * 0.01, 0.01).expect("step");
        first.step(&field, k as f64 * 0.01, 0.01).expect("step");
    }
    let stored = ron::to_string(&first.checkpoint()).expect("serialise");
    let checkpoint: Checkpoint = ron::from_str(&stored).expect("parse");
    assert_eq!(checkpoint.steps_taken, 2);
    let mut resumed =
        FrontTracker::resume(first.surface().clone(), config.clone(), checkpoint).expect("resume");
    for k in 2..4 {
        let a = whole.step(&field, k as f64 * 0.01, 0.01).expect("step");
        let b = resumed.step(&field, k as f64 * 0.01, 0.01).expect("step");
        assert_eq!(a.step, b.step);
        assert_eq!(a.volume_change_pct.to_bits(), b.volume_change_pct.to_bits());
    }
    assert_eq!(whole.surface().triangles(), resumed.surface().triangles());
    let bits = |m: &TriMesh| -> Vec<[u64; 3]> {
        m.positions()
            .iter()
            .map(|p| p.to_array().map(f64::to_bits))
            .collect()
    };
    assert!(bits(whole.surface()) == bits(resumed.surface()));

    let bad = Checkpoint {
        reference_edge: f64::NAN,
        ..checkpoint
    };
    assert_eq!(
        FrontTracker::resume(sphere(), config, bad).map(|_| ()),
        Err(TrackerError::InvalidCheckpoint {
            field: "reference_edge",
            expected: "finite and > 0"
        })
    );
}

/// A field that pushes the sphere's +x cap (x > 0.55) by −0.6 along x: one forward Euler step
/// of length 1 drives the cap through the far side of the sphere.
struct PokeThrough;

impl VelocityField for PokeThrough {
    fn velocity(&self, x: DVec3, _t: f64) -> DVec3 {
        if x.x > 0.55 {
            DVec3::new(-0.6, 0.0, 0.0)
        } else {
            DVec3::ZERO
        }
    }
    fn scale(&self) -> FieldScale {
        FieldScale::try_new(1.0, 1.0).expect("scale")
    }
}

/// Advection only, forward Euler, with or without the collision hold.
fn advecting(collision_hold: Option<CollisionHold>) -> TrackerConfig {
    TrackerConfig {
        integrator: Integrator::ForwardEuler,
        remeshing: None,
        collision_hold,
    }
}

/// The cap driven through the sphere crosses it without the hold; with it the step's surface
/// is free of self-intersections, only vertices of the cap held back, the others where the
/// flow took them; with too few rounds it stops a wider region, here the whole sphere.
#[test]
fn the_collision_hold_pulls_a_crossing_surface_back() {
    let start = sphere();
    let mut free = FrontTracker::new(start.clone(), advecting(None)).expect("tracker");
    let report = free.step(&PokeThrough, 0.0, 1.0).expect("step");
    assert!(report.collision_hold.is_none());
    assert!(!self_intersections(free.surface()).is_clean());

    let mut held = FrontTracker::new(start.clone(), advecting(Some(CollisionHold::default())))
        .expect("tracker");
    let report = held.step(&PokeThrough, 0.0, 1.0).expect("step");
    let hold = report.collision_hold.expect("hold report");
    assert!(self_intersections(held.surface()).is_clean());
    assert!(hold.initial_pairs > 0 && hold.held_vertices > 0 && hold.rounds > 1);
    for (v, (&p, &q)) in held
        .surface()
        .positions()
        .iter()
        .zip(free.surface().positions())
        .enumerate()
    {
        let origin = start.positions()[v];
        if p != q {
            // Held: on the segment from its start towards where the flow took it.
            assert!(origin.x > 0.55, "vertex {v} outside the cap was held");
            assert!(
                p.x >= q.x && p.x <= origin.x,
                "vertex {v} held off its path"
            );
        }
    }

    // A surface moved rigidly comes through as the flow moved it, after one check.
    let shift = UniformTranslationField::try_new(UniformTranslationConfig {
        velocity: DVec3::new(0.1, 0.0, 0.0),
    })
    .expect("field");
    let mut moved = FrontTracker::new(start.clone(), advecting(Some(CollisionHold::default())))
        .expect("tracker");
    let report = moved.step(&shift, 0.0, 1.0).expect("step");
    assert_eq!(report.collision_hold.map(|h| h.rounds), Some(1));
    let mut plain = FrontTracker::new(start.clone(), advecting(None)).expect("tracker");
    plain.step(&shift, 0.0, 1.0).expect("step");
    assert_eq!(moved.surface().positions(), plain.surface().positions());

    let mut short = FrontTracker::new(
        start.clone(),
        advecting(Some(CollisionHold {
            halvings: 1,
            max_rounds: 1,
        })),
    )
    .expect("tracker");
    // Past its rounds the hold widens the stopped region until the surface is clean: here
    // the rings reach round the small sphere, which stays where it started.
    let report = short.step(&PokeThrough, 0.0, 1.0).expect("widened");
    let hold = report.collision_hold.expect("hold report");
    assert!(hold.widened_rings >= 2);
    assert!(self_intersections(short.surface()).is_clean());
    assert_eq!(short.surface().positions(), start.positions());
    assert_eq!(short.steps_taken(), 1);
}
