//! Remeshing retries: the jittered draws of a sampling, and a step that refuses its first
//! attempts, retries and either keeps a later one or fails naming the step.

use glam::DVec3;
use meniscus_fields::{
    Integrator, RigidRotationConfig, RigidRotationField, StrainConfig, StrainField, advect,
};
use meniscus_mesh::collapse::CollapseConfig;
use meniscus_mesh::flip::FlipConfig;
use meniscus_mesh::generators::icosphere;
use meniscus_mesh::smooth::SmoothConfig;
use meniscus_mesh::{Adjacency, TriMesh};
use meniscus_pipeline::{
    AttemptFailure, BelowGuardAngle, EdgeBounds, EdgeMetric, FrontTracker, LastResort,
    QualityGuard, RemeshRetry, RemeshingConfig, SamplingError, SelfIntersectionCheck, Sizing,
    StepReport, TrackerConfig, TrackerError, VolumeTarget, adaptive_samples,
};

fn sphere() -> TriMesh {
    icosphere(DVec3::splat(0.5), 0.2, 8)
}

/// The sphere squashed to 0.3 of its radius across x: its first remeshing has a smaller
/// smallest angle than a jittered one (30.3 against 34.2 degrees).
fn ellipsoid() -> TriMesh {
    let mut mesh = sphere();
    let center = DVec3::splat(0.5);
    for p in mesh.positions_mut() {
        *p = center + (*p - center) * DVec3::new(1.0, 0.3, 0.3);
    }
    mesh
}

/// Whether `q` lies on the segment `[a, b]`, at a fraction below `limit` of it from `a`.
fn on_segment_near(q: DVec3, a: DVec3, b: DVec3, limit: f64) -> bool {
    let length = a.distance(b);
    let along = (q - a).dot(b - a) / length;
    let off = (q - a - (b - a) * (along / length)).length();
    off <= 1e-12 * length && along >= 0.0 && along < limit * length
}

/// With no short edge, the seeds are the vertices in order and then the midpoints of the long
/// edges in edge order: each jittered vertex seed lies on one of its edges, less than the
/// amplitude along it, and each midpoint seed on its own edge, less than the amplitude from
/// the midpoint (in units of the edge). Same stream, same seeds; amplitude 0, the sampling.
#[test]
fn jittered_seeds_stay_on_their_edges_and_follow_their_stream() {
    let mesh = sphere();
    let adjacency = Adjacency::try_new(&mesh).expect("adjacency");
    let bounds = EdgeBounds {
        min_factor: 0.0,
        max_factor: 1.0,
        ..EdgeBounds::default()
    };
    let reference = mesh.mean_edge_length();
    let samples = adaptive_samples(
        &mesh,
        reference,
        &Sizing::Uniform,
        bounds,
        EdgeMetric::Euclidean,
    )
    .expect("sample");
    let positions = mesh.positions();
    let long: Vec<[u32; 2]> = adjacency
        .edges()
        .iter()
        .copied()
        .filter(|&[a, b]| positions[a as usize].distance(positions[b as usize]) > reference)
        .collect();
    assert!(!long.is_empty() && long.len() < adjacency.edges().len());
    assert_eq!(samples.seeds.len(), positions.len() + long.len());

    let amplitude = 0.25;
    let jittered = samples.jittered(&mesh, amplitude, 7).expect("jitter");
    assert_eq!(jittered.len(), samples.seeds.len());
    for (v, &q) in jittered[..positions.len()].iter().enumerate() {
        let p = positions[v];
        assert!(
            adjacency
                .vertex_neighbors(v)
                .iter()
                .any(|&u| on_segment_near(q, p, positions[u as usize], amplitude)),
            "vertex {v}: {q} left its edges"
        );
    }
    for (&q, &[a, b]) in jittered[positions.len()..].iter().zip(&long) {
        let (pa, pb) = (positions[a as usize], positions[b as usize]);
        let mid = 0.5 * (pa + pb);
        let towards = if (q - mid).dot(pb - pa) >= 0.0 {
            pb
        } else {
            pa
        };
        assert!(
            on_segment_near(q, mid, towards, 2.0 * amplitude),
            "midpoint of {a}-{b}: {q} left its edge"
        );
    }
    let moved = jittered
        .iter()
        .zip(&samples.seeds)
        .filter(|(q, p)| q != p)
        .count();
    assert!(moved > samples.seeds.len() * 9 / 10, "{moved} seeds moved");

    assert_eq!(
        samples.jittered(&mesh, amplitude, 7).expect("jitter"),
        jittered
    );
    assert_ne!(
        samples.jittered(&mesh, amplitude, 8).expect("jitter"),
        jittered
    );
    assert_eq!(
        samples.jittered(&mesh, 0.0, 7).expect("jitter"),
        samples.seeds
    );
    assert!(matches!(
        samples.jittered(&icosphere(DVec3::ZERO, 1.0, 4), amplitude, 7),
        Err(SamplingError::OtherSurface { .. })
    ));
}

/// The default tracking configuration with its retry settings replaced.
fn config_with(edit: impl FnOnce(&mut RemeshingConfig)) -> TrackerConfig {
    let mut remeshing = RemeshingConfig::default();
    edit(&mut remeshing);
    TrackerConfig {
        remeshing: Some(remeshing),
        ..TrackerConfig::default()
    }
}

fn first_step(
    surface: TriMesh,
    config: TrackerConfig,
) -> (FrontTracker, Result<StepReport, TrackerError>) {
    let field = RigidRotationField::try_new(RigidRotationConfig::default()).expect("field");
    let mut tracker = FrontTracker::new(surface, config).expect("tracker");
    let report = tracker.step(&field, 0.0, 0.01);
    (tracker, report)
}

/// A step whose first attempt is accepted is the same, bit for bit, with retries and the
/// self-intersection check on (the default) as with both off.
#[test]
fn accepted_first_attempts_do_not_depend_on_the_retry_settings() {
    let (with, report) = first_step(sphere(), TrackerConfig::default());
    let report = report.expect("step");
    assert!(report.retries.is_empty());
    let (without, _) = first_step(
        sphere(),
        config_with(|r| {
            r.retry.max_retries = 0;
            r.retry.accept.self_intersections = SelfIntersectionCheck::Skip;
        }),
    );
    assert_eq!(with.surface().positions(), without.surface().positions());
    assert_eq!(with.surface().triangles(), without.surface().triangles());
}

/// A smallest-angle bound no dual meets refuses every attempt: the step fails after
/// `1 + max_retries` of them, naming the step and the last refusal, and leaves the surface
/// as it was. A bound between the first attempt's smallest angle and a later one's makes the
/// step keep that later attempt, reporting the refusals before it.
#[test]
fn refused_attempts_are_retried_until_one_is_accepted() {
    let bound = |b: f64| {
        config_with(move |r| {
            r.retry.max_retries = 3;
            r.retry.accept.min_angle_deg = Some(b);
        })
    };
    let (tracker, failed) = first_step(ellipsoid(), bound(89.0));
    let Err(TrackerError::Refused {
        step: 1,
        failure: AttemptFailure::SmallAngle {
            min_angle_deg: last,
        },
    }) = failed
    else {
        panic!("expected a refusal of step 1, got {failed:?}");
    };
    assert_eq!(tracker.surface().positions(), ellipsoid().positions());
    assert_eq!(tracker.steps_taken(), 0);

    // With no bound, attempt 0 is kept.
    let (_, free) = first_step(ellipsoid(), TrackerConfig::default());
    let first = free.expect("step").quality.min_angle_deg;
    assert!(first < 89.0 && last < 89.0);
    let (_, kept) = first_step(ellipsoid(), bound(first + 1e-9));
    let kept = kept.expect("a retry meets the bound");
    assert!(!kept.retries.is_empty() && kept.retries.len() <= 3);
    assert_eq!(
        kept.retries[0],
        AttemptFailure::SmallAngle {
            min_angle_deg: first
        }
    );
    for failure in &kept.retries {
        let AttemptFailure::SmallAngle { min_angle_deg } = failure else {
            panic!("unexpected failure {failure:?}");
        };
        assert!(*min_angle_deg <= first + 1e-9);
    }
    assert!(kept.quality.min_angle_deg >= first + 1e-9);
    assert!(kept.timings.retried > 0.0);
}

/// The sphere flattened to a pancake a tenth of an edge thick: a seed's Voronoi cell
/// reaches across it, so its first restricted diagram breaks the ball property.
fn pancake() -> TriMesh {
    let mut mesh = sphere();
    let center = DVec3::splat(0.5);
    for p in mesh.positions_mut() {
        *p = center + (*p - center) * DVec3::new(1.0, 1.0, 0.01);
    }
    mesh
}

/// With [`LastResort::KeepAdvected`], a step whose every attempt fails keeps the advected
/// surface: the pancake's own triangles, rotated by the field, after the volume stage (which
/// brings it to the flux target), every attempt reported. Without repair rounds no
/// remeshing of the pancake is a manifold; under [`LastResort::FailStep`] the step fails,
/// and a smallest-angle bound above the pancake's refuses its advected surface too.
#[test]
fn the_last_resort_keeps_the_advected_surface() {
    let config = |last_resort: LastResort, min_angle_deg: Option<f64>| {
        config_with(move |r| {
            r.retry.max_retries = 2;
            r.remesh.conformation.max_rounds = 0;
            r.retry.last_resort = last_resort;
            r.retry.accept.min_angle_deg = min_angle_deg;
        })
    };
    let (failed, report) = first_step(pancake(), config(LastResort::FailStep, None));
    assert!(
        matches!(report, Err(TrackerError::Remesh { step: 1, .. })),
        "{report:?}"
    );
    assert_eq!(failed.steps_taken(), 0);

    let (kept, report) = first_step(pancake(), config(LastResort::KeepAdvected, None));
    let report = report.expect("the advected surface is kept");
    assert!(report.kept_advected);
    assert_eq!(report.retries.len(), 3, "{:?}", report.retries);
    assert!(
        report
            .retries
            .iter()
            .all(|f| matches!(f, AttemptFailure::NonManifoldDual { .. })),
        "{:?}",
        report.retries
    );
    assert!(report.remesh.is_none() && report.dimension.is_none());
    assert!(report.quality_remeshed.is_none());
    assert_eq!(kept.surface().triangles(), pancake().triangles());
    assert_ne!(kept.surface().positions(), pancake().positions());
    assert!(report.volume_optimisation.is_some());
    let target = report.volumes.target.expect("a flux target");
    assert!(
        (report.volume - target).abs() <= 1e-6 * target,
        "{} {target}",
        report.volume
    );
    assert!(
        kept.surface()
            .validate(meniscus_mesh::Openness::Closed)
            .is_ok()
    );

    let above = meniscus_mesh::quality::smallest_angle_deg(&pancake()) + 1.0;
    let (_, report) = first_step(pancake(), config(LastResort::KeepAdvected, Some(above)));
    assert!(
        matches!(report, Err(TrackerError::Refused { step: 1, .. })),
        "{report:?}"
    );
}

/// The kept advected surface has its edges beyond the band split: the pancake stretched
/// e-fold along x in one step (a strain field) comes back with every edge within
/// `max_factor` times the reference edge, more vertices, the same volume target met.
#[test]
fn the_kept_advected_surface_has_its_long_edges_split() {
    let config = config_with(|r| {
        r.retry.max_retries = 1;
        r.remesh.conformation.max_rounds = 0;
        r.retry.last_resort = LastResort::KeepAdvected;
    });
    let max_factor = RemeshingConfig::default().edge_bounds.max_factor;
    let field = StrainField::try_new(StrainConfig::split()).expect("field");
    let surface = pancake();
    let reference = surface.mean_edge_length();
    let mut tracker = FrontTracker::new(surface.clone(), config).expect("tracker");
    let report = tracker.step(&field, 0.0, 1.0).expect("kept");
    assert!(report.kept_advected);
    let kept = tracker.surface();
    kept.validate(meniscus_mesh::Openness::Closed)
        .expect("closed manifold");
    let adjacency = Adjacency::try_new(kept).expect("adjacency");
    let longest = adjacency
        .edges()
        .iter()
        .map(|&[a, b]| kept.positions()[a as usize].distance(kept.positions()[b as usize]))
        .fold(0.0, f64::max);
    assert!(longest <= max_factor * reference, "{longest} {reference}");
    let added = kept.vertex_count() - surface.vertex_count();
    assert!(added > surface.vertex_count() / 2, "{added}");
    assert_eq!(kept.triangle_count(), surface.triangle_count() + 2 * added);
    let target = report.volumes.target.expect("a flux target");
    assert!((report.volume - target).abs() <= 1e-6 * target);
}

/// One step of `field` over a unit time on the pancake, its every remeshing attempt failing
/// (no repair rounds, no retry), so that the advected surface is kept, refined as `refine`
/// asks.
fn kept_pancake(
    field: &StrainField,
    refine: impl FnOnce(&mut RemeshRetry),
) -> (TriMesh, StepReport) {
    let config = config_with(|r| {
        r.retry.max_retries = 0;
        r.remesh.conformation.max_rounds = 0;
        r.retry.last_resort = LastResort::KeepAdvected;
        refine(&mut r.retry);
    });
    let mut tracker = FrontTracker::new(pancake(), config).expect("tracker");
    let report = tracker.step(field, 0.0, 1.0).expect("kept");
    assert!(report.kept_advected);
    let target = report.volumes.target.expect("a flux target");
    assert!((report.volume - target).abs() <= 1e-6 * target);
    let kept = tracker.surface().clone();
    kept.validate(meniscus_mesh::Openness::Closed)
        .expect("closed manifold");
    assert!(meniscus_topology::self_intersections(&kept).is_clean());
    (kept, report)
}

/// With `kept_flips`, the split surface of the strained pancake has its sheared edges
/// flipped: the same vertex and triangle counts, a smallest angle no lower and a mean
/// radius ratio higher than without flips, the flips reported, and (in `kept_pancake`) a
/// closed manifold free of self-intersections meeting the volume target.
#[test]
fn the_kept_advected_surface_has_its_sheared_edges_flipped() {
    let field = StrainField::try_new(StrainConfig::split()).expect("field");
    let (split, split_report) = kept_pancake(&field, |_| {});
    let (flipped, report) = kept_pancake(&field, |r| r.kept_flips = Some(FlipConfig::default()));
    assert!(split_report.kept_flips.is_none() && report.kept_collapses.is_none());
    let flips = report.kept_flips.expect("kept flipped");
    assert!(flips.flips > 0, "{flips:?}");
    assert_eq!(flipped.vertex_count(), split.vertex_count());
    assert_eq!(flipped.triangle_count(), split.triangle_count());
    assert_ne!(flipped.triangles(), split.triangles());
    assert!(report.quality.min_angle_deg >= split_report.quality.min_angle_deg);
    // Measured: 2,172 flips, mean radius ratio 0.45 -> 0.61, smallest angle 0.31 -> 0.43 deg.
    assert!(report.quality.mean_radius_ratio > split_report.quality.mean_radius_ratio);

    // Smoothed after the flips: better still, with the same vertex count.
    let (smoothed, smoothed_report) = kept_pancake(&field, |r| {
        r.kept_flips = Some(FlipConfig::default());
        r.kept_smoothing = Some(SmoothConfig::default());
    });
    let moves = smoothed_report.kept_smoothing.expect("kept smoothed").moves;
    assert!(moves > 0);
    assert_eq!(smoothed.vertex_count(), split.vertex_count());
    assert!(smoothed_report.quality.min_angle_deg >= report.quality.min_angle_deg);
    assert!(smoothed_report.quality.mean_radius_ratio > report.quality.mean_radius_ratio);
    // Measured: 5,219 moves, mean radius ratio 0.68, smallest angle 0.48 deg.
}

/// With `kept_collapses`, the pancake compressed e-fold along x keeps fewer vertices: its
/// edges below the band's lower bound collapse (one vertex fewer each), and nine in ten of
/// them go.
#[test]
fn the_kept_advected_surface_has_its_crowded_edges_collapsed() {
    let field = StrainField::try_new(StrainConfig::merge()).expect("field");
    let (plain, plain_report) = kept_pancake(&field, |_| {});
    let (collapsed, report) = kept_pancake(&field, |r| {
        r.kept_collapses = Some(CollapseConfig::default());
    });
    assert!(plain_report.kept_collapses.is_none() && report.kept_flips.is_none());
    let collapses = report.kept_collapses.expect("kept collapsed").collapses;
    assert!(collapses > 0);
    assert_eq!(collapsed.vertex_count(), plain.vertex_count() - collapses);
    let min_length =
        RemeshingConfig::default().edge_bounds.min_factor * pancake().mean_edge_length();
    let short = |mesh: &TriMesh| {
        let p = mesh.positions();
        Adjacency::try_new(mesh)
            .expect("adjacency")
            .edges()
            .iter()
            .filter(|&&[a, b]| p[a as usize].distance(p[b as usize]) < min_length)
            .count()
    };
    assert!(
        short(&collapsed) * 10 < short(&plain),
        "{} {}",
        short(&collapsed),
        short(&plain)
    );
    // Measured: 706 collapses of 1,174 vertices, 1,092 short edges down to 66.
}

/// A configuration whose every remeshing attempt fails (no ball-property repair on the
/// pancake) and which then keeps the advected surface, after `max_retries` retries, edited.
fn keeping(max_retries: usize, edit: impl FnOnce(&mut RemeshingConfig)) -> TrackerConfig {
    config_with(move |r| {
        r.retry.max_retries = max_retries;
        r.remesh.conformation.max_rounds = 0;
        r.retry.last_resort = LastResort::KeepAdvected;
        edit(r);
    })
}

/// After a step that kept the advected surface, `max_retries_after_kept` bounds the next
/// step's attempts; the count of kept steps in a row travels in the checkpoint, so a resumed
/// run takes the same next step, bit for bit. Unset, every step makes all its attempts.
#[test]
fn a_step_after_a_kept_one_makes_fewer_attempts() {
    let config = |after: Option<usize>| keeping(2, move |r| r.retry.max_retries_after_kept = after);
    let field = RigidRotationField::try_new(RigidRotationConfig::default()).expect("field");
    let steps = |after: Option<usize>| {
        let mut tracker = FrontTracker::new(pancake(), config(after)).expect("tracker");
        let first = tracker.step(&field, 0.0, 0.01).expect("step 1");
        let checkpoint = tracker.checkpoint();
        let second = tracker.step(&field, 0.01, 0.01).expect("step 2");
        (tracker, first, checkpoint, second)
    };
    let (bounded, first, checkpoint, second) = steps(Some(0));
    assert!(first.kept_advected && second.kept_advected);
    assert_eq!(first.retries.len(), 3);
    assert_eq!(second.retries.len(), 1);
    assert_eq!(checkpoint.kept_in_a_row, 1);
    assert_eq!(bounded.checkpoint().kept_in_a_row, 2);

    let (_, _, _, unbounded) = steps(None);
    assert_eq!(unbounded.retries.len(), 3);

    // Resumed after step 1, step 2 is the same.
    let mut before = FrontTracker::new(pancake(), config(Some(0))).expect("tracker");
    before.step(&field, 0.0, 0.01).expect("step 1");
    let mut resumed = FrontTracker::resume(before.surface().clone(), config(Some(0)), checkpoint)
        .expect("resume");
    let again = resumed.step(&field, 0.01, 0.01).expect("step 2");
    assert_eq!(again.retries.len(), 1);
    assert_eq!(resumed.surface().positions(), bounded.surface().positions());
    assert_eq!(resumed.surface().triangles(), bounded.surface().triangles());
}

/// With `attempt_backoff_after_kept`, a run of kept steps attempts to remesh after 1, 2, 4,
/// … kept steps in a row, then every `longest`, and keeps the advected surface at once in
/// between (no attempt in the report, the same surface as an attempt that failed would
/// leave). The count in a row travels in the checkpoint, so a resumed run skips the same.
#[test]
fn kept_steps_back_off_their_attempts() {
    let config =
        |backoff: Option<u64>| keeping(0, move |r| r.retry.attempt_backoff_after_kept = backoff);
    let field = RigidRotationField::try_new(RigidRotationConfig::default()).expect("field");
    let run = |backoff: Option<u64>, steps: usize| {
        let mut tracker = FrontTracker::new(pancake(), config(backoff)).expect("tracker");
        let attempts: Vec<usize> = (0..steps)
            .map(|k| {
                let report = tracker
                    .step(&field, 0.01 * k as f64, 0.01)
                    .expect("a kept step");
                assert!(report.kept_advected);
                report.retries.len()
            })
            .collect();
        (tracker, attempts)
    };
    // Step k + 1 follows k kept steps: attempts after 0, 1 and 2 (powers of two below 3),
    // then 3 and 6 (multiples of 3).
    let (backed_off, attempts) = run(Some(3), 7);
    assert_eq!(attempts, [1, 1, 1, 1, 0, 0, 1]);
    let (every_step, attempts) = run(None, 7);
    assert_eq!(attempts, [1; 7]);
    // A failed attempt leaves the advected surface as a skipped one does.
    assert_eq!(
        backed_off.surface().positions(),
        every_step.surface().positions()
    );
    assert_eq!(
        backed_off.surface().triangles(),
        every_step.surface().triangles()
    );

    // Resumed after four kept steps, the fifth skips its attempt as well.
    let mut before = FrontTracker::new(pancake(), config(Some(3))).expect("tracker");
    for k in 0..4 {
        before.step(&field, 0.01 * k as f64, 0.01).expect("step");
    }
    let checkpoint = before.checkpoint();
    assert_eq!(checkpoint.kept_in_a_row, 4);
    let mut resumed = FrontTracker::resume(before.surface().clone(), config(Some(3)), checkpoint)
        .expect("resume");
    let fifth = resumed.step(&field, 0.04, 0.01).expect("step 5");
    assert!(fifth.kept_advected && fifth.retries.is_empty());
    assert!(fifth.timings.keep > 0.0);

    match FrontTracker::new(pancake(), config(Some(0))) {
        Err(TrackerError::InvalidConfig { field, .. }) => {
            assert_eq!(field, "remeshing.retry.attempt_backoff_after_kept")
        }
        other => panic!("expected a configuration error, got {other:?}"),
    }
}

/// Below the quality guard's angle an attempt is retried, but the shortfall never fails the
/// step. With an angle no dual reaches, every attempt falls short and the step keeps the one
/// with the largest smallest angle (a jittered draw: the first remeshing of the ellipsoid is
/// its worst), reporting the others in order; with `Keep`, the first attempt stays. A guard
/// angle the first attempt reaches leaves the step as it is with `Keep`, bit for bit.
#[test]
fn attempts_below_the_guard_angle_are_retried_and_the_best_kept() {
    let guarded = |angle: f64, below: BelowGuardAngle| {
        config_with(move |r| {
            r.retry.max_retries = 3;
            // No rounds: each attempt's dual is the plain CVT's.
            r.remesh.quality_guard = Some(QualityGuard {
                min_angle_deg: angle,
                max_rounds: 0,
                ..QualityGuard::default()
            });
            r.retry.accept.below_guard_angle = below;
        })
    };
    let (first, report) = first_step(ellipsoid(), guarded(59.0, BelowGuardAngle::Keep));
    let report = report.expect("step");
    assert!(report.retries.is_empty());
    let first_angle = report.quality.min_angle_deg;

    let (_, kept) = first_step(
        ellipsoid(),
        guarded(59.0, BelowGuardAngle::RetryKeepingBest),
    );
    let kept = kept.expect("a shortfall keeps the best attempt");
    let short: Vec<f64> = kept
        .retries
        .iter()
        .map(|failure| match failure {
            AttemptFailure::BelowGuardAngle { min_angle_deg } => *min_angle_deg,
            other => panic!("unexpected failure {other:?}"),
        })
        .collect();
    assert_eq!(short.len(), 3, "{short:?}");
    assert_eq!(short[0], first_angle);
    assert!(short.iter().all(|&a| a < kept.quality.min_angle_deg));
    assert!(kept.quality.min_angle_deg < 59.0);
    assert!(kept.timings.retried > 0.0);

    let (reached, report) = first_step(
        ellipsoid(),
        guarded(first_angle, BelowGuardAngle::RetryKeepingBest),
    );
    assert!(report.expect("step").retries.is_empty());
    assert_eq!(reached.surface().positions(), first.surface().positions());
    assert_eq!(reached.surface().triangles(), first.surface().triangles());
}

/// Out-of-range retry settings are refused, naming the field.
#[test]
fn retry_settings_are_checked_and_read_from_ron() {
    let invalid_with = |edit: &dyn Fn(&mut RemeshingConfig)| match FrontTracker::new(
        sphere(),
        config_with(edit),
    ) {
        Err(TrackerError::InvalidConfig { field, .. }) => field,
        other => panic!("expected a configuration error, got {other:?}"),
    };
    let invalid = |edit: fn(&mut RemeshingConfig)| invalid_with(&edit);
    assert_eq!(invalid(|r| r.retry.jitter = 0.6), "remeshing.retry.jitter");
    assert_eq!(
        invalid(|r| r.retry.jitter = f64::NAN),
        "remeshing.retry.jitter"
    );
    assert_eq!(
        invalid(|r| r.retry.anisotropy_per_retry = 0.0),
        "remeshing.retry.anisotropy_per_retry"
    );
    assert_eq!(
        invalid(|r| {
            r.retry.kept_flips = Some(FlipConfig {
                max_normal_angle_deg: 90.0,
            })
        }),
        "remeshing.retry.kept_flips.max_normal_angle_deg"
    );
    assert_eq!(
        invalid(|r| {
            r.retry.kept_collapses = Some(CollapseConfig {
                max_normal_angle_deg: f64::NAN,
            })
        }),
        "remeshing.retry.kept_collapses.max_normal_angle_deg"
    );
    assert_eq!(
        invalid(|r| {
            r.retry.kept_smoothing = Some(SmoothConfig {
                step: 0.0,
                ..SmoothConfig::default()
            })
        }),
        "remeshing.retry.kept_smoothing.step"
    );
    for fraction in [0.0, 0.5, f64::NAN] {
        assert_eq!(
            invalid_with(
                &move |r: &mut RemeshingConfig| r.retry.kept_offset_clearance = Some(fraction)
            ),
            "remeshing.retry.kept_offset_clearance"
        );
    }
    for angle in [61.0, -1.0, f64::NAN] {
        let field = match FrontTracker::new(
            sphere(),
            config_with(|r| {
                r.remesh.quality_guard = Some(QualityGuard {
                    min_angle_deg: angle,
                    ..QualityGuard::default()
                })
            }),
        ) {
            Err(TrackerError::InvalidConfig { field, .. }) => field,
            other => panic!("expected a configuration error, got {other:?}"),
        };
        assert_eq!(field, "remeshing.remesh.quality_guard.min_angle_deg");
    }
    let read: RemeshingConfig = ron::from_str(
        "(retry: (max_retries: 1, accept: (self_intersections: Skip, min_angle_deg: Some(10.0))))",
    )
    .expect("ron");
    assert_eq!(read.retry.max_retries, 1);
    assert_eq!(read.retry.jitter, RemeshingConfig::default().retry.jitter);
    assert_eq!(
        read.retry.accept.self_intersections,
        SelfIntersectionCheck::Skip
    );
    assert!(ron::from_str::<RemeshingConfig>("(retry: (retries: 1))").is_err());
    let read: RemeshingConfig = ron::from_str("(retry: (last_resort: KeepAdvected))").expect("ron");
    assert_eq!(read.retry.last_resort, LastResort::KeepAdvected);
    assert_eq!(read.retry.max_retries_after_kept, None);
    let read: RemeshingConfig =
        ron::from_str("(retry: (max_retries_after_kept: Some(0)))").expect("ron");
    assert_eq!(read.retry.max_retries_after_kept, Some(0));
    assert_eq!(read.retry.attempt_backoff_after_kept, None);
    let read: RemeshingConfig =
        ron::from_str("(retry: (attempt_backoff_after_kept: Some(16)))").expect("ron");
    assert_eq!(read.retry.attempt_backoff_after_kept, Some(16));
    assert_eq!(read.retry.kept_flips, None);
    let read: RemeshingConfig =
        ron::from_str("(retry: (kept_flips: Some((max_normal_angle_deg: 5.0))))").expect("ron");
    assert_eq!(
        read.retry.kept_flips,
        Some(FlipConfig {
            max_normal_angle_deg: 5.0
        })
    );
    assert_eq!(
        RemeshingConfig::default().retry.last_resort,
        LastResort::FailStep
    );
}

/// With `kept_offset_clearance`, the volume stage of the same kept pancake moves each vertex
/// by at most that fraction of its clearance, global offset included: the two sides cannot
/// be pushed through each other, so the stage is kept (short of its target) with no vertex
/// held, and no vertex moved farther than its cap.
#[test]
fn clearance_caps_keep_the_volume_stage_of_a_thin_kept_surface() {
    let volume = pancake().signed_volume();
    let config = config_with(|r| {
        r.retry.max_retries = 0;
        r.remesh.conformation.max_rounds = 0;
        r.retry.last_resort = LastResort::KeepAdvected;
        r.retry.kept_offset_clearance = Some(0.45);
        r.volume_target = VolumeTarget::Advected;
        if let Some(v) = r.volume.as_mut() {
            v.target_volume = Some(0.2 * volume);
        }
    });
    let field = RigidRotationField::try_new(RigidRotationConfig::default()).expect("field");
    let mut tracker = FrontTracker::new(pancake(), config).expect("tracker");
    let report = tracker
        .step(&field, 0.0, 0.01)
        .expect("the advected surface is kept");
    assert!(report.kept_advected);
    let stage = report
        .volume_optimisation
        .expect("the volume stage is kept");
    assert_eq!(stage.fixed_vertices, 0);
    let kept = tracker.surface();
    assert!(meniscus_topology::self_intersections(kept).is_clean());
    // Every vertex of the pancake is nearer the other side than its offset limit, so none
    // takes the global offset, and the local volumes of a surface kept as it was advected
    // are already zero: the volume stays far from the target.
    let global = stage.global.expect("the global target is asked for");
    assert!(global.target_volume < 0.25 * report.volumes.advected);
    assert!((report.volume - report.volumes.advected).abs() <= 1e-6 * report.volumes.advected);

    // Each vertex moved at most 0.45 of its clearance on the kept surface before the stage
    // (the advected pancake: the rotation moves no edge out of the band, so nothing split).
    let mut advected = pancake();
    advect(advected.positions_mut(), &field, Integrator::Rk4, 0.0, 0.01).expect("advect");
    assert_eq!(advected.triangles(), kept.triangles());
    let clearances = meniscus_topology::triangle_clearances(&advected, 1.0);
    let mut cap = vec![f64::INFINITY; advected.vertex_count()];
    for (t, c) in advected.triangles().iter().zip(&clearances) {
        for &v in t {
            cap[v as usize] = cap[v as usize].min(0.45 * c);
        }
    }
    for (k, (a, b)) in advected
        .positions()
        .iter()
        .zip(kept.positions())
        .enumerate()
    {
        assert!(a.distance(*b) <= cap[k] * (1.0 + 1e-9), "vertex {k}");
    }
}

/// A kept advected surface whose volume stage would cross it (the pancake asked for a fifth
/// of its volume: its two sides pushed through each other, held or not) is kept without the
/// stage: as the flow left it, free of self-intersections.
#[test]
fn a_kept_surface_the_volume_stage_would_cross_is_kept_without_it() {
    let volume = pancake().signed_volume();
    let config = config_with(|r| {
        r.retry.max_retries = 0;
        r.remesh.conformation.max_rounds = 0;
        r.retry.last_resort = LastResort::KeepAdvected;
        r.volume_target = VolumeTarget::Advected;
        if let Some(v) = r.volume.as_mut() {
            v.target_volume = Some(0.2 * volume);
        }
    });
    let (kept, report) = first_step(pancake(), config);
    let report = report.expect("the advected surface is kept");
    assert!(report.kept_advected);
    assert!(report.volume_optimisation.is_none());
    assert!(meniscus_topology::self_intersections(kept.surface()).is_clean());
    assert_eq!(report.volume, report.volumes.advected);
}
