//! The conformation check against hand-built diagrams whose violations are known in closed
//! form, and the fix on those diagrams and on thin shapes with too few seeds: the violation
//! exists before, not after, and the dual then has the input's genus.

mod common;

use common::*;
use glam::DVec3;
use meniscus_mesh::generators::{TorusParams, icosphere, torus};
use meniscus_mesh::{SurfaceMeasures, TriMesh};
use meniscus_rvd::{
    Point, RestrictedVoronoi, RvdConfig, Surface, VoronoiSeeds, lift_seeds, spatial_part,
};
use meniscus_topology::{
    ConformationConfig, Violation, ViolationCounts, check_conformation, conform, conform_prepared,
    dual_surface, self_intersections,
};

/// Checks the violations of the diagram of `seeds` on `mesh` against `expected` (in the
/// report's order: kind, then seeds).
fn check(name: &str, mesh: &TriMesh, seeds: &[DVec3], expected: &[Violation]) {
    let surface = Surface::from_mesh(mesh).expect("surface");
    let rvd =
        RestrictedVoronoi::new(&surface, &to_points(seeds), &RvdConfig::default()).expect("rvd");
    let combinatorics = rvd.diagram().combinatorics();
    let report = check_conformation(&combinatorics, seeds.len());
    assert_eq!(report.violations, expected, "{name}: violations");
    assert_eq!(
        report.counts.total(),
        expected.len(),
        "{name}: counts agree with the list"
    );
    assert_eq!(report.is_conforming(), expected.is_empty(), "{name}");
    assert!(report.empty_cells.is_empty(), "{name}: no empty cell");
}

/// Runs the fix on `seeds` (in `R^3`) and checks it (see [`check_fix_in`]).
fn check_fix(
    name: &str,
    mesh: &TriMesh,
    seeds: &[DVec3],
    before: impl Fn(&ViolationCounts) -> bool,
    components: usize,
    genus: i64,
) -> usize {
    let surface = Surface::from_mesh(mesh).expect("surface");
    check_fix_in(
        name,
        mesh,
        &surface,
        &to_points(seeds),
        before,
        components,
        genus,
    )
}

/// Runs the fix on `seeds` on `surface` (`mesh`, possibly lifted) and checks that the
/// violations of `before` kinds existed, that the result conforms, and that its dual is a
/// closed manifold with `components` components of total genus `genus`, free of
/// self-intersections. Returns the number of inserted seeds.
fn check_fix_in<const D: usize>(
    name: &str,
    mesh: &TriMesh,
    surface: &Surface<D>,
    seeds: &[Point<D>],
    before: impl Fn(&ViolationCounts) -> bool,
    components: usize,
    genus: i64,
) -> usize {
    let fixed = conform(
        surface,
        seeds,
        &RvdConfig::default(),
        &ConformationConfig::default(),
    )
    .expect("conform");
    // From seeds prepared by moving a nearby set (with spare neighbours, as an optimiser
    // keeps them), the same result, and the final seeds prepared.
    let spared = RvdConfig {
        spare_neighbours: 12,
        ..RvdConfig::default()
    };
    let nearby: Vec<Point<D>> = seeds
        .iter()
        .map(|p| std::array::from_fn(|d| p[d] * (1.0 + 1e-7)))
        .collect();
    let prepared = VoronoiSeeds::new(&nearby, &spared)
        .and_then(|n| n.moved(seeds, &spared))
        .expect("prepare");
    let (again, last) = conform_prepared(
        surface,
        prepared,
        &RvdConfig::default(),
        &ConformationConfig::default(),
    )
    .expect("conform");
    assert_eq!(again.seeds, fixed.seeds, "{name}");
    assert_eq!(again.combinatorics, fixed.combinatorics, "{name}");
    assert_eq!(again.report, fixed.report, "{name}");
    assert_eq!(last.prepared.points(), fixed.seeds.as_slice(), "{name}");
    assert_eq!(last.diagram.seeds(), fixed.seeds.as_slice(), "{name}");
    assert_eq!(last.diagram.combinatorics(), fixed.combinatorics, "{name}");
    let r = &fixed.report;
    assert!(
        before(&r.initial),
        "{name}: initial violations {:?}",
        r.initial
    );
    assert!(r.conforming, "{name}: still violating {:?}", r.remaining);
    assert_eq!(r.remaining.total(), 0, "{name}");
    assert_eq!(r.diagrams_computed, r.rounds.len() + 1, "{name}");
    assert_eq!(
        fixed.seeds.len(),
        seeds.len() + r.inserted.total(),
        "{name}: seeds appended"
    );
    assert_eq!(
        r.rounds.iter().map(|k| k.inserted.total()).sum::<usize>(),
        r.inserted.total(),
        "{name}: rounds add up"
    );
    assert_eq!(
        &fixed.seeds[..seeds.len()],
        seeds,
        "{name}: input seeds kept"
    );
    // Inserted seeds are points of the surface (their spatial part, in `R^6`).
    let closest = ClosestPoint::new(mesh);
    let scale = diagonal(mesh);
    for s in &fixed.seeds[seeds.len()..] {
        let p = spatial_part(s);
        assert!(
            closest.closest(p).distance(p) <= 1e-12 * scale,
            "{name}: inserted seed {p} off the surface"
        );
    }
    let again = RestrictedVoronoi::new(surface, &fixed.seeds, &RvdConfig::default())
        .expect("rvd")
        .diagram()
        .combinatorics();
    assert!(
        check_conformation(&again, fixed.seeds.len()).is_conforming(),
        "{name}: recomputed diagram conforms"
    );
    let dual = dual_surface(&fixed.combinatorics, &fixed.seeds, &|p| p)
        .unwrap_or_else(|e| panic!("{name}: dual: {e}"));
    let measures = SurfaceMeasures::compute(dual.mesh()).expect("closed manifold");
    assert_eq!(measures.component_count, components, "{name}: components");
    assert_eq!(measures.total_genus, genus, "{name}: genus");
    assert!(measures.signed_volume > 0.0, "{name}: outward");
    assert!(
        self_intersections(dual.mesh()).is_clean(),
        "{name}: self-intersections"
    );
    r.inserted.total()
}

fn sphere() -> TriMesh {
    icosphere(DVec3::ZERO, 1.0, 16)
}

/// Unit vectors of a regular tetrahedron (no vertex at a mesh vertex of the icosphere).
fn tetrahedron(center: DVec3, radius: f64) -> Vec<DVec3> {
    [
        [1.0, 1.0, 1.0],
        [1.0, -1.0, -1.0],
        [-1.0, 1.0, -1.0],
        [-1.0, -1.0, 1.0],
    ]
    .map(|p| center + radius * DVec3::from_array(p).normalize())
    .to_vec()
}

fn thin_torus(minor: f64, edge: f64) -> TriMesh {
    torus(&TorusParams {
        major_radius: 1.0,
        minor_radius: minor,
        target_edge: edge,
        ..TorusParams::default()
    })
    .expect("torus")
}

/// Seeds on the tube's centre circle (inside the tube), at angles `2π k / count + phase`.
fn on_centre_circle(count: usize, phase: f64) -> Vec<DVec3> {
    (0..count)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / count as f64 + phase;
            DVec3::new(a.cos(), a.sin(), 0.0)
        })
        .collect()
}

/// Two unit spheres centred at `(±1.2, 0, 0)`.
fn two_spheres() -> TriMesh {
    TriMesh::concatenate(&[
        icosphere(DVec3::new(-1.2, 0.0, 0.0), 1.0, 12),
        icosphere(DVec3::new(1.2, 0.0, 0.0), 1.0, 12),
    ])
    .expect("union")
}

/// The seed at the origin sees the near caps of both spheres; each sphere also has seeds at
/// five octahedron vertices (all but the one facing the gap).
fn two_spheres_seeds() -> Vec<DVec3> {
    let mut seeds = vec![DVec3::ZERO];
    for (c, away) in [(-1.2, -1.0), (1.2, 1.0)] {
        let centre = DVec3::new(c, 0.0, 0.0);
        for d in [
            DVec3::new(away, 0.0, 0.0),
            DVec3::Y,
            -DVec3::Y,
            DVec3::Z,
            -DVec3::Z,
        ] {
            seeds.push(centre + d);
        }
    }
    seeds
}

#[test]
fn hand_built_diagrams() {
    let s = sphere();
    // A seed that sees two separate pieces of surface: a two-component cell, both discs.
    check(
        "seed between two spheres",
        &two_spheres(),
        &two_spheres_seeds(),
        &[Violation::SeveralComponents {
            seed: 0,
            components: 2,
        }],
    );
    // One cell is the whole sphere: χ = 2, no boundary.
    check(
        "one seed on a sphere",
        &s,
        &[DVec3::new(0.1, 0.2, 0.9)],
        &[Violation::NotADisc {
            seed: 0,
            component: 0,
            euler_characteristic: 2,
            boundary_loops: 0,
        }],
    );
    // Two hemispheres: discs sharing one closed arc.
    check(
        "two seeds on a sphere",
        &s,
        &[DVec3::new(0.0, 0.1, 0.9), DVec3::new(0.0, -0.1, -0.9)],
        &[Violation::EdgeNotAnArc {
            seeds: [0, 1],
            arcs: 1,
            closed_arcs: 1,
        }],
    );
    // Three lunes: each pair shares one arc pole to pole, the three meet at both poles.
    let lunes: Vec<DVec3> = (0..3)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / 3.0 + 0.1;
            DVec3::new(a.cos(), a.sin(), 0.05)
        })
        .collect();
    check(
        "three seeds on the equator",
        &s,
        &lunes,
        &[Violation::SeveralTriplePoints {
            seeds: [0, 1, 2],
            points: 2,
        }],
    );
    // Polar caps N (0) and S (1) between two deep seeds E1 (2), E2 (3) whose cells split the
    // rest along x = 0: E1 and E2 share two arcs (around ±y), each cap meets them at both
    // ends of its boundary.
    check(
        "two caps and two deep seeds",
        &s,
        &[
            DVec3::new(0.0, 0.0, 1.0),
            DVec3::new(0.0, 0.0, -1.0),
            DVec3::new(0.3, 0.01, 0.02),
            DVec3::new(-0.3, 0.01, 0.02),
        ],
        &[
            Violation::EdgeNotAnArc {
                seeds: [2, 3],
                arcs: 2,
                closed_arcs: 0,
            },
            Violation::SeveralTriplePoints {
                seeds: [0, 2, 3],
                points: 2,
            },
            Violation::SeveralTriplePoints {
                seeds: [1, 2, 3],
                points: 2,
            },
        ],
    );
    // Seeds on the centre circle of a torus: every cell is a band around the tube (χ = 0, two
    // boundary loops) and neighbours share one closed arc.
    let ring = on_centre_circle(8, 0.05);
    let mut expected: Vec<Violation> = (0..8)
        .map(|seed| Violation::NotADisc {
            seed,
            component: 0,
            euler_characteristic: 0,
            boundary_loops: 2,
        })
        .collect();
    expected.extend((0..8u32).map(|k| {
        let (a, b) = (k, (k + 1) % 8);
        Violation::EdgeNotAnArc {
            seeds: [a.min(b), a.max(b)],
            arcs: 1,
            closed_arcs: 1,
        }
    }));
    expected.sort_by_key(|v| match v {
        Violation::NotADisc { seed, .. } => (0, [*seed, 0]),
        Violation::EdgeNotAnArc { seeds, .. } => (1, *seeds),
        _ => unreachable!(),
    });
    check(
        "bands around a torus tube",
        &thin_torus(0.25, 0.05),
        &ring,
        &expected,
    );
    // Two bands share two closed arcs.
    check(
        "two bands around a torus tube",
        &thin_torus(0.25, 0.05),
        &on_centre_circle(2, 0.05),
        &[
            Violation::NotADisc {
                seed: 0,
                component: 0,
                euler_characteristic: 0,
                boundary_loops: 2,
            },
            Violation::NotADisc {
                seed: 1,
                component: 0,
                euler_characteristic: 0,
                boundary_loops: 2,
            },
            Violation::EdgeNotAnArc {
                seeds: [0, 1],
                arcs: 2,
                closed_arcs: 2,
            },
        ],
    );
    // Four seeds at a regular tetrahedron's vertices conform.
    check("tetrahedron", &s, &tetrahedron(DVec3::ZERO, 1.0), &[]);
}

#[test]
fn empty_cells_are_listed_not_violations() {
    let s = sphere();
    let mut seeds = tetrahedron(DVec3::ZERO, 1.0);
    // A duplicate of seed 2 (ties go to the smaller index) and a seed count one beyond the
    // diagram's: both cells are empty.
    seeds.push(seeds[2]);
    let surface = Surface::from_mesh(&s).expect("surface");
    let rvd =
        RestrictedVoronoi::new(&surface, &to_points(&seeds), &RvdConfig::default()).expect("rvd");
    let report = check_conformation(&rvd.diagram().combinatorics(), seeds.len() + 1);
    assert!(report.is_conforming());
    assert_eq!(report.empty_cells, [4, 5]);
}

#[test]
fn fix_repairs_hand_built_diagrams() {
    let s = sphere();
    let any = |c: &ViolationCounts| c.total() > 0;
    check_fix(
        "seed between two spheres",
        &two_spheres(),
        &two_spheres_seeds(),
        |c| c.several_components == 1,
        2,
        0,
    );
    check_fix(
        "one seed on a sphere",
        &s,
        &[DVec3::new(0.1, 0.2, 0.9)],
        |c| c.not_a_disc == 1,
        1,
        0,
    );
    check_fix(
        "two seeds on a sphere",
        &s,
        &[DVec3::new(0.0, 0.1, 0.9), DVec3::new(0.0, -0.1, -0.9)],
        |c| c.edge_not_an_arc == 1,
        1,
        0,
    );
    check_fix(
        "bands around a torus tube",
        &thin_torus(0.25, 0.05),
        &on_centre_circle(8, 0.05),
        any,
        1,
        1,
    );
}

#[test]
fn fix_repairs_too_few_seeds_on_thin_shapes() {
    // Random seeds on the surface, too few for the thin parts: cells wrap around the tube or
    // the neck, or reach across it.
    let thin = thin_torus(0.08, 0.03);
    let neck = meniscus_mesh::generators::dumbbell(&meniscus_mesh::generators::DumbbellParams {
        neck_radius: 0.03,
        target_edge: 0.012,
        ..Default::default()
    })
    .expect("dumbbell");
    for (name, mesh, count, genus) in [
        ("thin torus, 60 seeds", &thin, 60, 1),
        ("thin torus, 150 seeds", &thin, 150, 1),
        ("thin dumbbell neck, 80 seeds", &neck, 80, 0),
        ("thin dumbbell neck, 200 seeds", &neck, 200, 0),
    ] {
        let seeds = random_points_on(mesh, count, 7);
        let inserted = check_fix(name, mesh, &seeds, |c| c.total() > 0, 1, genus);
        assert!(inserted > 0, "{name}");
    }
    // The same in the lifted space, seeds lifted with their triangle's normal.
    let closest = ClosestPoint::new(&thin);
    for (count, factor) in [(60, 0.02), (100, 0.01)] {
        let name = format!("thin torus, {count} seeds, 6-D, s = {factor} diagonal");
        let scale = factor * diagonal(&thin);
        let surface = Surface::<6>::lifted(&thin, scale).expect("lifted");
        let seeds = random_points_on(&thin, count, 7);
        let normals: Vec<DVec3> = seeds
            .iter()
            .map(|&p| {
                let [a, b, c] = thin.triangle_corners(closest.closest_with_triangle(p).1);
                (b - a).cross(c - a).normalize()
            })
            .collect();
        let lifted = lift_seeds(&seeds, &normals, scale).expect("lift");
        let inserted = check_fix_in(&name, &thin, &surface, &lifted, |c| c.total() > 0, 1, 1);
        assert!(inserted > 0, "{name}");
    }
}

#[test]
fn reports_serialize_with_kinds_and_seeds() {
    let s = sphere();
    let surface = Surface::from_mesh(&s).expect("surface");
    let seeds = to_points(&[DVec3::new(0.0, 0.1, 0.9), DVec3::new(0.0, -0.1, -0.9)]);
    let rvd = RestrictedVoronoi::new(&surface, &seeds, &RvdConfig::default()).expect("rvd");
    let report = check_conformation(&rvd.diagram().combinatorics(), seeds.len());
    let json = serde_json::to_value(&report).expect("json");
    assert_eq!(
        json["violations"][0]["EdgeNotAnArc"]["seeds"],
        serde_json::json!([0, 1])
    );
    assert_eq!(json["counts"]["edge_not_an_arc"], 1);
    let fixed = conform(
        &surface,
        &seeds,
        &RvdConfig::default(),
        &ConformationConfig::default(),
    )
    .expect("conform");
    let json = serde_json::to_value(&fixed.report).expect("json");
    assert_eq!(json["initial"]["edge_not_an_arc"], 1);
    assert_eq!(json["conforming"], true);
    assert_eq!(
        json["inserted"]["farthest_arc_point"],
        fixed.report.inserted.farthest_arc_point
    );
}

#[test]
fn budget_is_respected() {
    // Bands around a tube need several rounds: a budget of one round and two seeds stops
    // early and says so.
    let mesh = thin_torus(0.25, 0.05);
    let surface = Surface::from_mesh(&mesh).expect("surface");
    let seeds = to_points(&on_centre_circle(8, 0.05));
    for (rounds, max_seeds) in [(0, 100), (1, 2), (1, 100)] {
        let fixed = conform(
            &surface,
            &seeds,
            &RvdConfig::default(),
            &ConformationConfig {
                max_rounds: rounds,
                max_inserted_seeds: max_seeds,
            },
        )
        .expect("conform");
        let r = &fixed.report;
        assert!(!r.conforming, "{rounds} rounds, {max_seeds} seeds");
        assert_eq!(r.rounds.len(), rounds);
        assert!(r.inserted.total() <= max_seeds);
        assert_eq!(fixed.seeds.len(), seeds.len() + r.inserted.total());
        assert_eq!(r.remaining, r.last_check.counts);
        if rounds == 0 {
            assert_eq!(r.remaining, r.initial);
        }
    }
}

#[test]
fn fix_is_deterministic_across_thread_counts() {
    let mesh = thin_torus(0.08, 0.03);
    let surface = Surface::from_mesh(&mesh).expect("surface");
    let seeds = to_points(&random_points_on(&mesh, 60, 7));
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool")
            .install(|| {
                let fixed = conform(
                    &surface,
                    &seeds,
                    &RvdConfig::default(),
                    &ConformationConfig::default(),
                )
                .expect("conform");
                let dual = dual_surface(&fixed.combinatorics, &fixed.seeds, &|p| p).expect("dual");
                (fixed.seeds, fixed.report, dual.into_mesh().into_parts())
            })
    };
    let (a, b) = (run(1), run(2));
    assert_eq!(a.0, b.0, "seeds");
    assert_eq!(a.1, b.1, "report");
    assert_eq!(a.2, b.2, "dual");
}
