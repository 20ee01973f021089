//! The self-intersection check against hand-made configurations and against an all-pairs
//! brute force on random soups, and the check after moves against a full one.

use glam::DVec3;
use meniscus_mesh::TriMesh;
use meniscus_mesh::generators::{TorusParams, icosphere, torus};
use meniscus_mesh::rng::SplitMix64;
use meniscus_topology::intersection::{
    self_intersections, self_intersections_after_moves, self_intersections_since,
};

/// Runs the check on `mesh` and compares the pairs and degenerate triangles found.
fn check(mesh: &TriMesh, pairs: &[(u32, u32)], degenerate: &[u32]) {
    let report = self_intersections(mesh);
    assert_eq!(report.pairs, pairs, "pairs");
    assert_eq!(report.degenerate, degenerate, "degenerate triangles");
}

fn soup(points: &[[f64; 3]], triangles: &[[u32; 3]]) -> TriMesh {
    TriMesh::new_unchecked(
        points.iter().map(|p| DVec3::from_array(*p)).collect(),
        triangles.to_vec(),
    )
}

#[test]
fn closed_surfaces_are_clean() {
    for mesh in [
        icosphere(DVec3::ZERO, 1.0, 12),
        torus(&TorusParams {
            target_edge: 0.05,
            ..TorusParams::default()
        })
        .expect("torus"),
    ] {
        check(&mesh, &[], &[]);
    }
}

#[test]
fn hand_made_configurations() {
    let flat = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    // Disjoint, parallel planes.
    let mut p = flat.to_vec();
    p.extend(flat.iter().map(|v| [v[0], v[1], 0.5]));
    check(&soup(&p, &[[0, 1, 2], [3, 4, 5]]), &[], &[]);
    // A triangle piercing another.
    let pierce = [[0.2, 0.2, -1.0], [0.3, 0.2, 1.0], [0.2, 0.3, 1.0]];
    let mut p = flat.to_vec();
    p.extend(pierce);
    check(&soup(&p, &[[0, 1, 2], [3, 4, 5]]), &[(0, 1)], &[]);
    // Touching at a single point (a corner of the second lies inside the first).
    let touch = [[0.25, 0.25, 0.0], [0.25, 0.25, 1.0], [0.5, 0.25, 1.0]];
    let mut p = flat.to_vec();
    p.extend(touch);
    check(&soup(&p, &[[0, 1, 2], [3, 4, 5]]), &[(0, 1)], &[]);
    // Sharing one vertex and nothing else: clean. Sharing one vertex and crossing: found.
    let p = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [-1.0, 0.0, 1.0],
        [0.5, 0.5, -1.0],
        [0.5, 0.5, 1.0],
    ];
    check(&soup(&p, &[[0, 1, 2], [0, 3, 4]]), &[], &[]);
    check(&soup(&p, &[[0, 1, 2], [0, 5, 6]]), &[(0, 1)], &[]);
    // Sharing an edge: a hinge is clean, a fold onto the same side is found, opposite
    // coplanar sides are clean.
    let p = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.5, 1.0, 0.0],
        [0.5, 0.5, 1.0],
        [0.5, 0.5, 0.0],
        [0.5, -1.0, 0.0],
    ];
    check(&soup(&p, &[[0, 1, 2], [1, 0, 3]]), &[], &[]);
    check(&soup(&p, &[[0, 1, 2], [1, 0, 4]]), &[(0, 1)], &[]);
    check(&soup(&p, &[[0, 1, 2], [1, 0, 5]]), &[], &[]);
    // Coplanar overlap without shared vertices, and a degenerate triangle.
    let p = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.1, 0.1, 0.0],
        [0.2, 0.1, 0.0],
        [0.1, 0.2, 0.0],
        [0.0, 0.0, 5.0],
        [1.0, 0.0, 5.0],
        [2.0, 0.0, 5.0],
    ];
    check(
        &soup(&p, &[[0, 1, 2], [3, 4, 5], [6, 7, 8]]),
        &[(0, 1)],
        &[2],
    );
}

#[test]
fn two_overlapping_spheres_intersect_along_a_curve() {
    let a = icosphere(DVec3::ZERO, 1.0, 8);
    let b = icosphere(DVec3::new(1.0, 0.0, 0.0), 1.0, 8);
    let (mut p, mut t) = a.into_parts();
    let offset = p.len() as u32;
    let (pb, tb) = b.into_parts();
    p.extend(pb);
    t.extend(tb.into_iter().map(|tri| tri.map(|v| v + offset)));
    let mesh = TriMesh::new_unchecked(p, t);
    let report = self_intersections(&mesh);
    assert!(report.pairs.len() > 20, "found {}", report.pairs.len());
    let n = 20 * 64;
    assert!(
        report
            .pairs
            .iter()
            .all(|&(i, j)| (i as usize) < n && (j as usize) >= n)
    );
}

/// All pairs against the BVH-culled search, on random small triangles in a box (many
/// near-contacts, shared vertices by reuse of indices).
#[test]
fn agrees_with_all_pairs_on_random_soups() {
    let mut rng = SplitMix64::new(7);
    for round in 0..20 {
        let n_points = 60;
        let points: Vec<DVec3> = (0..n_points)
            .map(|_| {
                // A coarse lattice makes exact coplanarity and collinearity common.
                let q = |r: &mut SplitMix64| (r.uniform(0.0, 8.0).floor()) / 8.0;
                DVec3::new(q(&mut rng), q(&mut rng), q(&mut rng))
            })
            .collect();
        let triangles: Vec<[u32; 3]> = (0..80)
            .map(|_| {
                let mut pick = || (rng.next_u64() % n_points as u64) as u32;
                [pick(), pick(), pick()]
            })
            .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
            .collect();
        let mesh = TriMesh::new_unchecked(points, triangles.clone());
        let report = self_intersections(&mesh);
        let mut brute = Vec::new();
        for i in 0..triangles.len() {
            for j in i + 1..triangles.len() {
                let single = TriMesh::new_unchecked(
                    mesh.positions().to_vec(),
                    vec![triangles[i], triangles[j]],
                );
                let r = self_intersections(&single);
                if !r.pairs.is_empty() {
                    brute.push((i as u32, j as u32));
                }
            }
        }
        let brute: Vec<(u32, u32)> = brute
            .into_iter()
            .filter(|(i, j)| !report.degenerate.contains(i) && !report.degenerate.contains(j))
            .collect();
        assert_eq!(report.pairs, brute, "round {round}");
    }
}

/// After moving some vertices, the incremental check (keeping the verdicts on triangles
/// none of whose corners moved) gives the full check's report, on random soups with exact
/// coplanarities and degenerate triangles appearing and disappearing.
#[test]
fn the_check_after_moves_agrees_with_a_full_check() {
    let mut rng = SplitMix64::new(11);
    let lattice = |r: &mut SplitMix64| (r.uniform(0.0, 6.0).floor()) / 6.0;
    for round in 0..30 {
        let n_points = 50;
        let mut points: Vec<DVec3> = (0..n_points)
            .map(|_| DVec3::new(lattice(&mut rng), lattice(&mut rng), lattice(&mut rng)))
            .collect();
        let triangles: Vec<[u32; 3]> = (0..70)
            .map(|_| {
                let mut pick = || (rng.next_u64() % n_points as u64) as u32;
                [pick(), pick(), pick()]
            })
            .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
            .collect();
        let mut report =
            self_intersections(&TriMesh::new_unchecked(points.clone(), triangles.clone()));
        for _ in 0..4 {
            let moved: Vec<bool> = (0..n_points)
                .map(|_| rng.next_u64().is_multiple_of(5))
                .collect();
            for (p, &m) in points.iter_mut().zip(&moved) {
                if m {
                    *p = DVec3::new(lattice(&mut rng), lattice(&mut rng), lattice(&mut rng));
                }
            }
            let mesh = TriMesh::new_unchecked(points.clone(), triangles.clone());
            let incremental = self_intersections_after_moves(&mesh, &report, &moved);
            let full = self_intersections(&mesh);
            assert_eq!(incremental, full, "round {round}");
            report = incremental;
        }
    }
}

/// A soup that keeps some triangles of `previous` (renumbered: its vertices and triangles
/// shuffled), drops others and adds new ones, some on moved vertices: the check since
/// `previous` agrees with a full check. Points on a coarse lattice make contacts, shared
/// corners and coplanar pairs common.
#[test]
fn the_check_since_another_surface_agrees_with_a_full_check() {
    let mut rng = SplitMix64::new(23);
    let lattice = |r: &mut SplitMix64| (r.uniform(0.0, 6.0).floor()) / 6.0;
    let mut kept_verdicts = 0;
    for round in 0..48 {
        // Distinct lattice points (repeated ones only in the last rounds, then merged: the fallback).
        let n_points = 50;
        let mut points: Vec<DVec3> = Vec::new();
        while points.len() < n_points {
            let p = DVec3::new(lattice(&mut rng), lattice(&mut rng), lattice(&mut rng));
            if round >= 36 || !points.contains(&p) {
                points.push(p);
            }
        }
        let pick = |r: &mut SplitMix64| {
            let t = [0; 3].map(|_| (r.next_u64() % n_points as u64) as u32);
            (t[0] != t[1] && t[1] != t[2] && t[0] != t[2]).then_some(t)
        };
        let triangles: Vec<[u32; 3]> = (0..70).filter_map(|_| pick(&mut rng)).collect();
        let previous = TriMesh::new_unchecked(points.clone(), triangles.clone());
        let report = self_intersections(&previous);
        // The next surface: vertices renumbered, a fifth of them moved, a quarter of the
        // triangles dropped, new ones added, the triangles shuffled.
        let order: Vec<u32> = {
            let mut order: Vec<u32> = (0..n_points as u32).collect();
            for i in (1..order.len()).rev() {
                order.swap(i, (rng.next_u64() % (i as u64 + 1)) as usize);
            }
            order
        };
        let mut moved_points = vec![DVec3::ZERO; n_points];
        for (old, &new) in order.iter().enumerate() {
            moved_points[new as usize] = if rng.next_u64().is_multiple_of(5) {
                DVec3::new(lattice(&mut rng), lattice(&mut rng), lattice(&mut rng)) + 0.01
            } else {
                points[old]
            };
        }
        let mut next: Vec<[u32; 3]> = triangles
            .iter()
            .filter(|_| !rng.next_u64().is_multiple_of(4))
            .map(|t| t.map(|v| order[v as usize]))
            .collect();
        next.extend((0..20).filter_map(|_| pick(&mut rng)));
        if round >= 36 {
            // Coincident vertices merged: corners shared by index that were shared only by
            // position, which the check since `previous` must not take for the same.
            let first: Vec<u32> = (0..n_points)
                .map(|v| {
                    (0..n_points)
                        .find(|&w| moved_points[w] == moved_points[v])
                        .unwrap() as u32
                })
                .collect();
            next = next
                .into_iter()
                .map(|t| t.map(|v| first[v as usize]))
                .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
                .collect();
        }
        for i in (1..next.len()).rev() {
            next.swap(i, (rng.next_u64() % (i as u64 + 1)) as usize);
        }
        let mesh = TriMesh::new_unchecked(moved_points, next);
        let since = self_intersections_since(&mesh, &previous, &report);
        let full = self_intersections(&mesh);
        assert_eq!(since, full, "round {round}");
        kept_verdicts += full.pairs.len();
    }
    assert!(
        kept_verdicts > 100,
        "too few crossings ({kept_verdicts}) to test the kept verdicts"
    );
}
