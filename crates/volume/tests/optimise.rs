//! The minimisation of `Σ V_i²`: large reductions of the local and global volume errors of
//! remeshed surfaces, with the triangle quality kept and the vertices kept near `S_adv`; the
//! global constraint; the configuration's limits; the report.

mod common;

use common::*;
use glam::DVec3;
use meniscus_mesh::generators::icosphere;
use meniscus_mesh::{QualityReport, TriMesh};
use meniscus_rvd::{Diagram, RvdConfig, Surface, VoronoiSeeds};
use meniscus_volume::{
    StopReason, SurfaceRole, VolumeConfig, VolumeError, VolumeProblem, local_volumes,
    optimise_volume, optimise_volume_capped, optimise_volume_with_sources,
};

struct Case {
    name: &'static str,
    s_new: TriMesh,
    s_adv: TriMesh,
    seeds: Vec<DVec3>,
    /// Smallest factor by which `|V(S_new) − V(S_adv)|` must shrink.
    volume_factor: f64,
    /// Smallest factor by which `Σ V_i²` must shrink.
    squares_factor: f64,
    /// Largest distance allowed from a moved vertex to `S_adv`.
    max_distance: f64,
}

/// Largest drop of the minimum angle (degrees), and of the mean radius ratio. The offsets
/// are what the geometry asks (on the torus, up to 1.4 % of the edge length where the tube
/// bends most), not what the smoothing allows: they change angles by about a tenth of a
/// degree whatever `μ`.
const MAX_ANGLE_DROP: f64 = 0.25;
const MAX_RADIUS_RATIO_DROP: f64 = 1e-3;

fn check(case: &Case) {
    let config = VolumeConfig::default();
    let (mesh, report) = optimise_volume(&case.s_new, &case.s_adv, &case.seeds, &config).unwrap();
    let name = case.name;
    assert_eq!(mesh.triangles(), case.s_new.triangles(), "{name}");
    // The report agrees with independent measurements.
    let before = local_volumes(&case.s_new, &case.s_adv, &case.seeds).unwrap();
    let after = local_volumes(&mesh, &case.s_adv, &case.seeds).unwrap();
    // (Up to the rounding of the cone sums, about another origin here.)
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-6 * before.rms();
    assert!(close(report.before.rms, before.rms()), "{name}");
    assert!(close(report.after.rms, after.rms()), "{name}");
    assert_eq!(
        report.after.volume_difference,
        after.volume_difference(),
        "{name}"
    );
    assert_eq!(
        report.before.volume_difference,
        before.volume_difference(),
        "{name}"
    );
    assert!(
        report.iterations >= 1 && report.evaluations > report.iterations,
        "{name}: {report:?}"
    );
    // Large reductions.
    let volume_factor = before.volume_difference().abs() / after.volume_difference().abs();
    let squares_factor = before.sum_of_squares() / after.sum_of_squares();
    assert!(
        volume_factor >= case.volume_factor,
        "{name}: |ΔV| reduced {volume_factor:.3e}× only ({report:?})"
    );
    assert!(
        squares_factor >= case.squares_factor,
        "{name}: Σ V_i² reduced {squares_factor:.3e}× only ({report:?})"
    );
    // Quality kept.
    let (q0, q1) = (QualityReport::of(&case.s_new), QualityReport::of(&mesh));
    assert!(
        q1.min_angle_deg >= q0.min_angle_deg - MAX_ANGLE_DROP,
        "{name}: min angle {} → {}",
        q0.min_angle_deg,
        q1.min_angle_deg
    );
    assert!(
        q1.mean_radius_ratio >= q0.mean_radius_ratio - MAX_RADIUS_RATIO_DROP,
        "{name}: mean radius ratio {} → {}",
        q0.mean_radius_ratio,
        q1.mean_radius_ratio
    );
    // Vertices stay near S_adv, and moved along their normals only.
    let distance = max_distance_to(&mesh, &case.s_adv);
    assert!(
        distance <= case.max_distance,
        "{name}: a vertex is {distance:e} from S_adv (bound {:e})",
        case.max_distance
    );
    let normals = case.s_new.vertex_normals();
    for (k, (p, q)) in case
        .s_new
        .positions()
        .iter()
        .zip(mesh.positions())
        .enumerate()
    {
        let step = *q - *p;
        assert!(
            (step - step.dot(normals[k]) * normals[k]).length() <= 1e-15 * p.length().max(1.0),
            "{name}: vertex {k} moved off its normal"
        );
    }
    assert!(report.max_relative_offset <= config.max_offset, "{name}");
}

#[test]
fn minimisation_removes_the_remeshing_volume_error() {
    let fine = sphere(1.0, 24);
    let coarse = sphere(1.0, 6);
    let enright_adv = icosphere(DVec3::splat(0.35), 0.15, 32);
    let enright_new = icosphere(DVec3::splat(0.35), 0.15, 8);
    let torus_adv = ring_torus(0.06);
    let torus_new = ring_torus(0.1);
    let cases = [
        // A coarse icosphere whose vertices are vertices of a fine one.
        Case {
            name: "icosphere 6 on icosphere 24",
            seeds: coarse.positions().to_vec(),
            max_distance: inscribed_gap(&coarse, 1.0),
            s_new: coarse.clone(),
            s_adv: fine,
            volume_factor: 1e4,
            squares_factor: 1e8,
        },
        Case {
            name: "Enright-size sphere, icosphere 8 on icosphere 32",
            seeds: enright_new.positions().to_vec(),
            max_distance: inscribed_gap(&enright_new, 0.15),
            s_new: enright_new.clone(),
            s_adv: enright_adv,
            volume_factor: 1e4,
            squares_factor: 1e8,
        },
        // Both inscribed in the same torus; the smallest curvature radius is the tube's.
        Case {
            name: "coarse torus against a fine one",
            seeds: torus_new.positions().to_vec(),
            max_distance: inscribed_gap(&torus_new, 0.35) + inscribed_gap(&torus_adv, 0.35),
            s_new: torus_new.clone(),
            s_adv: torus_adv,
            volume_factor: 1e4,
            squares_factor: 1e8,
        },
    ];
    for case in &cases {
        check(case);
    }
}

#[test]
fn global_constraint_reaches_its_target_and_is_reported_apart() {
    let s_adv = sphere(1.0, 16);
    let s_new = sphere(1.0, 4);
    let seeds = s_new.positions().to_vec();
    let local_only = optimise_volume(&s_new, &s_adv, &seeds, &VolumeConfig::default()).unwrap();
    assert!(local_only.1.global.is_none());
    let target = 1.002 * s_adv.signed_volume();
    let config = VolumeConfig {
        target_volume: Some(target),
        ..VolumeConfig::default()
    };
    let (mesh, report) = optimise_volume(&s_new, &s_adv, &seeds, &config).unwrap();
    let global = report.global.as_ref().expect("global step reported");
    assert!((mesh.signed_volume() - target).abs() <= 1e-12 * target);
    assert_eq!(global.volume_after, mesh.signed_volume());
    assert_eq!(global.target_volume, target);
    // The local part is the same as without the constraint.
    assert_eq!(report.after, local_only.1.after);
    assert_eq!(global.volume_before, local_only.0.signed_volume());
    // To first order the offset is the volume to add over dV/dc = Σ_k n_k · ∂V/∂x_k.
    let normals = s_new.vertex_normals();
    let p = local_only.0.positions();
    let mut slope = 0.0;
    for &[a, b, c] in s_new.triangles() {
        let (a, b, c) = (a as usize, b as usize, c as usize);
        slope += (normals[a].dot(p[b].cross(p[c]))
            + normals[b].dot(p[c].cross(p[a]))
            + normals[c].dot(p[a].cross(p[b])))
            / 6.0;
    }
    let first_order = (target - global.volume_before) / slope;
    assert!(
        (global.offset - first_order).abs() <= 1e-3 * first_order.abs(),
        "offset {} vs {first_order}",
        global.offset
    );
    // Every vertex moved by that offset along its normal beyond the local result.
    for ((p, q), n) in local_only
        .0
        .positions()
        .iter()
        .zip(mesh.positions())
        .zip(&normals)
    {
        assert!((*q - *p - global.offset * *n).length() <= 1e-15);
    }
    // The offset moved every cell's volume by about its share of the added volume: the
    // final local volumes sum to the volume added (the identity), far above what the
    // local minimisation left.
    let after = local_volumes(&mesh, &s_adv, &seeds).unwrap();
    let added = target - s_adv.signed_volume();
    assert!((after.sum() - added).abs() <= 1e-9 * added.abs());
    assert!(after.sum_of_squares() > report.after.sum_of_squares);
}

#[test]
fn configuration_limits_hold() {
    let s_adv = sphere(1.0, 12);
    let s_new = sphere(1.0, 3);
    let seeds = s_new.positions().to_vec();
    // No iteration: nothing moves, and the report says so.
    let config = VolumeConfig {
        max_iterations: 0,
        ..VolumeConfig::default()
    };
    let (mesh, report) = optimise_volume(&s_new, &s_adv, &seeds, &config).unwrap();
    assert_eq!(mesh, s_new);
    assert_eq!(report.before, report.after);
    assert_eq!((report.iterations, report.evaluations), (0, 1));
    assert_eq!(report.stop, StopReason::IterationLimit);
    // Small steps: each iteration moves a vertex by at most max_step of its edge length.
    let config = VolumeConfig {
        max_iterations: 2,
        max_step: 1e-4,
        relative_tolerance: 0.0,
        ..VolumeConfig::default()
    };
    let (_, report) = optimise_volume(&s_new, &s_adv, &seeds, &config).unwrap();
    assert_eq!(report.iterations, 2);
    assert!(report.max_relative_offset <= 2.0 * 1e-4 * (1.0 + 1e-12));
    assert!(report.after.sum_of_squares < report.before.sum_of_squares);
    // A tight offset cap binds.
    let config = VolumeConfig {
        max_offset: 1e-4,
        ..VolumeConfig::default()
    };
    let (_, report) = optimise_volume(&s_new, &s_adv, &seeds, &config).unwrap();
    assert!(report.max_relative_offset <= 1e-4 * (1.0 + 1e-12));
    // Strong smoothing gives a smoother offset field than none.
    let roughness = |smoothing: f64| {
        let config = VolumeConfig {
            smoothing,
            ..VolumeConfig::default()
        };
        let (mesh, _) = optimise_volume(&s_new, &s_adv, &seeds, &config).unwrap();
        let d: Vec<f64> = mesh
            .positions()
            .iter()
            .zip(s_new.positions())
            .map(|(q, p)| q.distance(CENTRE) - p.distance(CENTRE))
            .collect();
        let mut sum = 0.0;
        for &[a, b, c] in s_new.triangles() {
            for (u, v) in [(a, b), (b, c), (c, a)] {
                sum += (d[u as usize] - d[v as usize]).powi(2);
            }
        }
        sum
    };
    assert!(roughness(100.0) < 0.5 * roughness(0.0));
}

#[test]
fn slow_progress_stops_after_the_step_that_made_it() {
    let s_adv = sphere(1.0, 12);
    let s_new = sphere(1.0, 3);
    let seeds = s_new.positions().to_vec();
    let run = |max_iterations, min_relative_progress| {
        let config = VolumeConfig {
            max_iterations,
            min_relative_progress,
            relative_tolerance: 0.0,
            ..VolumeConfig::default()
        };
        optimise_volume(&s_new, &s_adv, &seeds, &config).unwrap()
    };
    // Unbounded, the minimisation makes several steps, each lowering the objective.
    let (_, free) = run(10, 0.0);
    assert!(free.iterations >= 2, "{free:?}");
    // Asking every step for more progress than any makes stops after the first, which is
    // the first of the unbounded run: the same surface as one iteration.
    let (slow, report) = run(10, 1.0 - 1e-12);
    assert_eq!(report.stop, StopReason::SlowProgress);
    assert_eq!(report.iterations, 1);
    let (one, one_report) = run(1, 0.0);
    assert_eq!(slow, one);
    assert_eq!(report.objective_after, one_report.objective_after);
    assert!(report.objective_after < report.objective_before);
    // A threshold no step falls below changes nothing.
    let (_, none) = run(10, 1e-300);
    assert_eq!((none.iterations, none.stop), (free.iterations, free.stop));
    assert_eq!(none.objective_after, free.objective_after);
}

#[test]
fn configuration_reads_and_validates() {
    let config: VolumeConfig =
        ron::from_str("(max_iterations: 7, target_volume: Some(2.5))").unwrap();
    assert_eq!(config.max_iterations, 7);
    assert_eq!(config.target_volume, Some(2.5));
    assert_eq!(config.smoothing, VolumeConfig::default().smoothing);
    assert!(ron::from_str::<VolumeConfig>("(max_iteration: 7)").is_err());
    let text = ron::to_string(&VolumeConfig::default()).unwrap();
    assert_eq!(
        ron::from_str::<VolumeConfig>(&text).unwrap(),
        VolumeConfig::default()
    );
    let bad: [(&str, VolumeConfig); 9] = [
        (
            "relative_tolerance",
            VolumeConfig {
                relative_tolerance: 1.0,
                ..Default::default()
            },
        ),
        (
            "smoothing",
            VolumeConfig {
                smoothing: -1.0,
                ..Default::default()
            },
        ),
        (
            "smoothing",
            VolumeConfig {
                smoothing: f64::INFINITY,
                ..Default::default()
            },
        ),
        (
            "max_step",
            VolumeConfig {
                max_step: 0.0,
                ..Default::default()
            },
        ),
        (
            "max_offset",
            VolumeConfig {
                max_offset: 2.0,
                ..Default::default()
            },
        ),
        (
            "linear_max_iterations",
            VolumeConfig {
                linear_max_iterations: 0,
                ..Default::default()
            },
        ),
        (
            "min_relative_progress",
            VolumeConfig {
                min_relative_progress: 1.0,
                ..Default::default()
            },
        ),
        (
            "linear_tolerance",
            VolumeConfig {
                linear_tolerance: f64::NAN,
                ..Default::default()
            },
        ),
        (
            "target_volume",
            VolumeConfig {
                target_volume: Some(-1.0),
                ..Default::default()
            },
        ),
    ];
    let s = sphere(1.0, 2);
    for (field, config) in &bad {
        match optimise_volume(&s, &s, s.positions(), config) {
            Err(VolumeError::BadConfig { field: f, .. }) => assert_eq!(f, *field),
            other => panic!("{field}: {other:?}"),
        }
    }
}

#[test]
fn report_serialises() {
    let s_adv = sphere(1.0, 8);
    let s_new = sphere(1.0, 2);
    let (_, report) =
        optimise_volume(&s_new, &s_adv, s_new.positions(), &VolumeConfig::default()).unwrap();
    let json = serde_json::to_value(&report).unwrap();
    for key in ["before", "after", "iterations", "stop", "seconds", "global"] {
        assert!(json.get(key).is_some(), "{key} missing");
    }
    assert_eq!(
        json["after"]["sum_of_squares"].as_f64(),
        Some(report.after.sum_of_squares)
    );
    assert_eq!(
        json["stop"],
        serde_json::json!(format!("{:?}", report.stop))
    );
}

/// Sources change what the cells aim at and nothing else: zero sources give the plain
/// result bit for bit; a source of `c` per unit area of `S_adv` makes the new surface enclose
/// about `c · A` more than `S_adv`, with the figures reported against the sources; sources of
/// the wrong length or not finite are refused, naming the triangle.
#[test]
fn sources_set_the_local_volumes_aimed_at() {
    let s_adv = sphere(1.0, 16);
    let s_new = sphere(1.0, 4);
    let seeds = s_new.positions().to_vec();
    let config = VolumeConfig::default();
    let plain = optimise_volume(&s_new, &s_adv, &seeds, &config).unwrap();
    let zero = vec![0.0; s_adv.triangle_count()];
    let zeroed = optimise_volume_with_sources(&s_new, &s_adv, &seeds, &zero, &config).unwrap();
    assert_eq!(plain.0.positions(), zeroed.0.positions());
    assert_eq!(plain.1.after, zeroed.1.after);

    let c = 2e-4;
    let sources: Vec<f64> = (0..s_adv.triangle_count())
        .map(|t| {
            let [a, b, d] = s_adv.triangle_corners(t);
            c * 0.5 * (b - a).cross(d - a).length()
        })
        .collect();
    let total: f64 = sources.iter().sum();
    let (mesh, report) =
        optimise_volume_with_sources(&s_new, &s_adv, &seeds, &sources, &config).unwrap();
    // Before any motion the residuals are the plain local volumes less the sources.
    let before = local_volumes(&s_new, &s_adv, &seeds).unwrap();
    assert!(
        (report.before.sum - (before.sum() - total)).abs() <= 1e-9 * total,
        "{} against {}",
        report.before.sum,
        before.sum() - total
    );
    // After, the residuals are small and the surface encloses the sources' total more.
    assert!(report.after.rms <= 1e-2 * report.before.rms, "{report:?}");
    let gained = mesh.signed_volume() - s_adv.signed_volume();
    assert!(
        (gained - total).abs() <= 1e-3 * total,
        "gained {gained:e}, sources {total:e}"
    );
    // Cell by cell: each local volume is its share of the sources, c times the area of the
    // cell on S_adv (the masses of the kernel's CVT pass).
    let after = local_volumes(&mesh, &s_adv, &seeds).unwrap();
    let surface = Surface::from_mesh(&s_adv).unwrap();
    let points: Vec<[f64; 3]> = seeds.iter().map(|p| p.to_array()).collect();
    let cells = meniscus_rvd::RestrictedVoronoi::new(&surface, &points, &Default::default())
        .unwrap()
        .cvt();
    let mean = total / seeds.len() as f64;
    for (i, v) in after.volumes.iter().enumerate() {
        let share = c * cells.cells[i].mass;
        assert!(
            (v - share).abs() <= 0.02 * mean,
            "cell {i}: V_i {v:e} against c A_i {share:e}"
        );
    }

    let short = vec![0.0; s_adv.triangle_count() - 1];
    assert!(matches!(
        optimise_volume_with_sources(&s_new, &s_adv, &seeds, &short, &config),
        Err(VolumeError::LengthMismatch { found, .. }) if found == short.len()
    ));
    let mut bad = zero.clone();
    bad[17] = f64::NAN;
    assert!(matches!(
        optimise_volume_with_sources(&s_new, &s_adv, &seeds, &bad, &config),
        Err(VolumeError::NonFiniteSource { triangle: 17 })
    ));
}

/// The case of the cap tests: a coarse sphere inside a fine one, the coarse vertices as
/// seeds, with the global volume constraint.
fn capped_case() -> (TriMesh, TriMesh, Vec<DVec3>, VolumeConfig) {
    let s_adv = sphere(1.0, 16);
    let s_new = sphere(1.0, 4);
    let seeds = s_new.positions().to_vec();
    let config = VolumeConfig {
        target_volume: Some(s_adv.signed_volume()),
        ..VolumeConfig::default()
    };
    (s_new, s_adv, seeds, config)
}

/// Offset caps: infinite ones change nothing, bit for bit; a vertex capped at 0 stays where it
/// was, even under the global offset, while the others take up the volume; a positive cap
/// bounds the offset, the global one included; bad caps are refused, naming the vertex.
#[test]
fn offset_caps_bound_the_vertices_they_name() {
    let (s_new, s_adv, seeds, config) = capped_case();
    let n = s_new.vertex_count();
    let plain = optimise_volume(&s_new, &s_adv, &seeds, &config).unwrap();
    let uncapped = vec![f64::INFINITY; n];
    let same = optimise_volume_capped(&s_new, &s_adv, &seeds, None, &uncapped, &config).unwrap();
    assert_eq!(plain.0.positions(), same.0.positions());
    assert_eq!(plain.1.after, same.1.after);
    assert_eq!(same.1.fixed_vertices, 0);

    // Hold every fifth vertex.
    let held: Vec<bool> = (0..n).map(|k| k % 5 == 0).collect();
    let caps: Vec<f64> = held
        .iter()
        .map(|&h| if h { 0.0 } else { f64::INFINITY })
        .collect();
    let (mesh, report) =
        optimise_volume_capped(&s_new, &s_adv, &seeds, None, &caps, &config).unwrap();
    assert_eq!(report.fixed_vertices, held.iter().filter(|h| **h).count());
    let mut moved = 0;
    for (k, (p, q)) in s_new.positions().iter().zip(mesh.positions()).enumerate() {
        if held[k] {
            assert_eq!(p, q, "held vertex {k} moved");
        } else if p != q {
            moved += 1;
        }
    }
    assert_eq!(moved, n - report.fixed_vertices);
    // The others still remove most of the local volume error (to 0.26 of it here), and the
    // global offset still reaches its target.
    assert!(
        report.after.rms <= 0.3 * report.before.rms,
        "{:?} -> {:?}",
        report.before,
        report.after
    );
    let target = s_adv.signed_volume();
    assert!((mesh.signed_volume() - target).abs() <= 1e-12 * target);

    // A small cap bounds every local offset (no global constraint here).
    let local = VolumeConfig::default();
    let free = optimise_volume(&s_new, &s_adv, &seeds, &local).unwrap().0;
    let largest = |m: &TriMesh| {
        s_new
            .positions()
            .iter()
            .zip(m.positions())
            .map(|(p, q)| p.distance(*q))
            .fold(0.0, f64::max)
    };
    let cap = 0.25 * largest(&free);
    let caps = vec![cap; n];
    let capped = optimise_volume_capped(&s_new, &s_adv, &seeds, None, &caps, &local)
        .unwrap()
        .0;
    assert!(
        largest(&capped) <= cap * (1.0 + 1e-12),
        "{} > {cap}",
        largest(&capped)
    );

    // With the global constraint too: a vertex whose cap binds takes no global offset, so
    // it moves at most its cap; the uncapped half takes up the whole global correction.
    let half: Vec<f64> = (0..n)
        .map(|k| if k % 2 == 0 { cap } else { f64::INFINITY })
        .collect();
    let (both, report) =
        optimise_volume_capped(&s_new, &s_adv, &seeds, None, &half, &config).unwrap();
    let global = report.global.expect("the global target");
    assert!(global.offset.abs() > cap, "{} against {cap}", global.offset);
    for (k, (p, q)) in s_new.positions().iter().zip(both.positions()).enumerate() {
        if k % 2 == 0 {
            assert!(p.distance(*q) <= cap * (1.0 + 1e-12), "vertex {k}");
        }
    }
    assert!((both.signed_volume() - target).abs() <= 1e-12 * target);

    for (k, value) in [(3, -1e-3), (7, f64::NAN)] {
        let mut bad = vec![f64::INFINITY; n];
        bad[k] = value;
        let error =
            optimise_volume_capped(&s_new, &s_adv, &seeds, None, &bad, &config).unwrap_err();
        assert!(
            matches!(error, VolumeError::BadOffsetCap { vertex, .. } if vertex == k),
            "{error:?}"
        );
    }
    assert!(matches!(
        optimise_volume_capped(&s_new, &s_adv, &seeds, None, &caps[1..], &config),
        Err(VolumeError::LengthMismatch { found, .. }) if found == n - 1
    ));
}

/// One prepared problem run under several caps, in any order, gives what a fresh call gives
/// for each, bit for bit: a run leaves nothing behind for the next.
#[test]
fn a_prepared_problem_serves_every_set_of_caps() {
    let (s_new, s_adv, seeds, config) = capped_case();
    let n = s_new.vertex_count();
    let problem = VolumeProblem::new(&s_new, &s_adv, &seeds, None).unwrap();
    let free = vec![f64::INFINITY; n];
    let every_fifth: Vec<f64> = (0..n)
        .map(|k| if k % 5 == 0 { 0.0 } else { f64::INFINITY })
        .collect();
    let small = vec![1e-4; n];
    for caps in [&free, &every_fifth, &small, &free, &every_fifth] {
        let (mesh, report) = problem.optimise(Some(caps), &config).unwrap();
        let (fresh, fresh_report) =
            optimise_volume_capped(&s_new, &s_adv, &seeds, None, caps, &config).unwrap();
        assert_eq!(mesh.positions(), fresh.positions());
        assert_eq!(report.after, fresh_report.after);
        assert_eq!(report.iterations, fresh_report.iterations);
        assert_eq!(report.fixed_vertices, fresh_report.fixed_vertices);
        assert_eq!(report.global, fresh_report.global);
    }
    // With the seeds prepared by the caller, the same.
    let points: Vec<[f64; 3]> = seeds.iter().map(|p| p.to_array()).collect();
    let prepared = VoronoiSeeds::new(&points, &RvdConfig::default()).unwrap();
    let shared = VolumeProblem::with_prepared_seeds(&s_new, &s_adv, &prepared, None, None).unwrap();
    let (mesh, report) = shared.optimise(Some(&every_fifth), &config).unwrap();
    let (fresh, fresh_report) =
        optimise_volume_capped(&s_new, &s_adv, &seeds, None, &every_fifth, &config).unwrap();
    assert_eq!(mesh.positions(), fresh.positions());
    assert_eq!(report.after, fresh_report.after);
    // And with their stored diagram on S_adv, read instead of computed (owned, as the
    // pipeline hands it over).
    let adv_surface = Surface::from_mesh(&s_adv).unwrap();
    let stored = Diagram::of_prepared(&adv_surface, &prepared).into_owned();
    drop(adv_surface);
    let read =
        VolumeProblem::with_prepared_seeds(&s_new, &s_adv, &prepared, Some(&stored), None).unwrap();
    let (mesh, report) = read.optimise(Some(&every_fifth), &config).unwrap();
    assert_eq!(mesh.positions(), fresh.positions());
    assert_eq!(report.after, fresh_report.after);
    assert_eq!(report.objective_after, fresh_report.objective_after);
    // A diagram of another surface, or of other seeds, is refused, naming what differs.
    let refusal = |mesh: &TriMesh, seeds: &VoronoiSeeds<3>| {
        let surface = Surface::from_mesh(mesh).unwrap();
        let diagram = Diagram::of_prepared(&surface, seeds);
        match VolumeProblem::with_prepared_seeds(&s_new, &s_adv, &prepared, Some(&diagram), None) {
            Err(VolumeError::ForeignDiagram {
                surface: SurfaceRole::Advected,
                what,
                index,
            }) => Some((what, index)),
            _ => None,
        }
    };
    let mut nudged = s_adv.positions().to_vec();
    nudged[3].x += 1e-9;
    let nudged = TriMesh::new_unchecked(nudged, s_adv.triangles().to_vec());
    let mut others = points.clone();
    others[7][0] += 1e-3;
    let other_seeds = VoronoiSeeds::new(&others, &RvdConfig::default()).unwrap();
    for (name, mesh, seeds, expected) in [
        (
            "S_new (other vertex count)",
            &s_new,
            &prepared,
            ("vertex", None),
        ),
        (
            "S_adv, vertex 3 nudged",
            &nudged,
            &prepared,
            ("vertex", Some(3)),
        ),
        (
            "S_adv, seed 7 moved",
            &s_adv,
            &other_seeds,
            ("seed", Some(7)),
        ),
    ] {
        assert_eq!(refusal(mesh, seeds), Some(expected), "{name}");
    }
    // Without caps it is the plain optimisation.
    let (mesh, _) = problem.optimise(None, &config).unwrap();
    let plain = optimise_volume(&s_new, &s_adv, &seeds, &config).unwrap().0;
    assert_eq!(mesh.positions(), plain.positions());
}
