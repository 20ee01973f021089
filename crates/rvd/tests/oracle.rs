//! The kernel against the brute-force oracle (every triangle clipped by the bisectors of
//! every other seed): cell areas and centroids to 1e-10 relative, the same cell adjacency,
//! the same oriented triple points, in 3-D and 6-D, on a sphere, a torus and a noisy bumpy
//! blob.

#![allow(clippy::needless_range_loop)]

mod common;

use std::collections::BTreeSet;

use common::*;
use meniscus_mesh::TriMesh;
use meniscus_rvd::{
    EdgeSupport, Point, RestrictedVoronoi, RvdConfig, Surface, VertexLabel, lift_seeds,
};

fn rotate_min(t: [usize; 3]) -> [usize; 3] {
    let m = (0..3).min_by_key(|&k| t[k]).unwrap();
    [t[m], t[(m + 1) % 3], t[(m + 2) % 3]]
}

fn check<const D: usize>(name: &str, surface: &Surface<D>, seeds: &[Point<D>], config: &RvdConfig) {
    let rvd = RestrictedVoronoi::new(surface, seeds, config).expect("valid input");
    let cvt = rvd.cvt();
    let pieces = oracle(surface.points(), surface.triangles(), seeds);
    let reference = oracle_moments(&pieces, seeds.len());

    let area = surface.area();
    let scale = {
        let mut lo = [f64::INFINITY; D];
        let mut hi = [f64::NEG_INFINITY; D];
        for p in surface.points() {
            for d in 0..D {
                lo[d] = lo[d].min(p[d]);
                hi[d] = hi[d].max(p[d]);
            }
        }
        (0..D).map(|d| (hi[d] - lo[d]).powi(2)).sum::<f64>().sqrt()
    };
    for (i, ((m_ref, mom_ref), cell)) in reference.iter().zip(&cvt.cells).enumerate() {
        assert!(
            (cell.mass - m_ref).abs() <= 1e-10 * m_ref.max(area / seeds.len() as f64 * 1e-3),
            "{name}: seed {i} area {} vs oracle {}",
            cell.mass,
            m_ref
        );
        if *m_ref > 0.0 {
            for d in 0..D {
                let c_ref = mom_ref[d] / m_ref;
                let c = cvt.centroids[i][d];
                assert!(
                    (c - c_ref).abs() <= 1e-10 * scale,
                    "{name}: seed {i} centroid[{d}] {c} vs oracle {c_ref}"
                );
            }
        }
    }

    let mut adjacency = BTreeSet::new();
    let mut triples = BTreeSet::new();
    rvd.for_each_piece(|p| {
        let i = p.seed();
        for k in 0..p.len() {
            if let EdgeSupport::Bisector(j) = p.edge_support(k) {
                adjacency.insert((i.min(j as usize), i.max(j as usize)));
            }
            if let VertexLabel::TriplePoint { neighbours: [j, k] } = p.label(k) {
                triples.insert((p.triangle(), rotate_min([i, j as usize, k as usize])));
            }
        }
    });
    let mut adjacency_ref = BTreeSet::new();
    let mut triples_ref = BTreeSet::new();
    for p in &pieces {
        for &(lin, lout) in &p.lines {
            if let Line::Seed(j) = lout {
                adjacency_ref.insert((p.seed.min(j), p.seed.max(j)));
            }
            if let (Line::Seed(j), Line::Seed(k)) = (lin, lout) {
                triples_ref.insert((p.triangle, rotate_min([p.seed, j, k])));
            }
        }
    }
    assert_eq!(adjacency, adjacency_ref, "{name}: cell adjacency");

    // Cell components: the oracle's pieces of a seed glued along shared mesh edges and
    // corners, compared by count and area with the kernel's.
    let triangles = surface.triangles();
    let mut parent: Vec<usize> = (0..pieces.len()).collect();
    fn find(parent: &mut [usize], mut x: usize) -> usize {
        while parent[x] != x {
            parent[x] = parent[parent[x]];
            x = parent[x];
        }
        x
    }
    let mut links: Vec<((usize, u32, u32), usize)> = Vec::new();
    for (k, p) in pieces.iter().enumerate() {
        let tri = triangles[p.triangle];
        for &(lin, lout) in &p.lines {
            if let Line::Edge(e) = lout {
                let (a, b) = (tri[e], tri[(e + 1) % 3]);
                links.push(((p.seed, a.min(b), a.max(b)), k));
            }
            if let (Line::Edge(a), Line::Edge(b)) = (lin, lout) {
                // Corner between edges a (arriving) and b (leaving) is corner b.
                let _ = a;
                links.push(((p.seed, tri[b], u32::MAX), k));
            }
        }
    }
    links.sort();
    for w in links.windows(2) {
        if w[0].0 == w[1].0 {
            let (a, b) = (find(&mut parent, w[0].1), find(&mut parent, w[1].1));
            parent[a.max(b)] = a.min(b);
        }
    }
    let mut comp_area: std::collections::BTreeMap<usize, (usize, f64)> = Default::default();
    for (k, p) in pieces.iter().enumerate() {
        let r = find(&mut parent, k);
        let area: f64 = (1..p.points.len() - 1)
            .map(|v| tri_area(&p.points[0], &p.points[v], &p.points[v + 1]))
            .sum();
        let e = comp_area.entry(r).or_insert((p.seed, 0.0));
        e.1 += area;
    }
    let comb = rvd.diagram().combinatorics();
    for s in 0..seeds.len() {
        let mut want: Vec<f64> = comp_area
            .values()
            .filter(|c| c.0 == s)
            .map(|c| c.1)
            .collect();
        let mut got: Vec<f64> = comb.components_of(s).iter().map(|c| c.area).collect();
        want.sort_by(f64::total_cmp);
        got.sort_by(f64::total_cmp);
        assert_eq!(got.len(), want.len(), "{name}: seed {s} component count");
        for (g, w) in got.iter().zip(&want) {
            assert!(
                (g - w).abs() <= 1e-10 * w.max(area * 1e-6),
                "{name}: seed {s} component area {g} vs {w}"
            );
        }
    }
    let mut duals: BTreeSet<(usize, [usize; 3])> = BTreeSet::new();
    for d in &comb.dual_triangles {
        duals.insert((d.triangle as usize, d.seeds.map(|x| x as usize)));
    }
    assert_eq!(triples, triples_ref, "{name}: triple points");
    assert_eq!(duals, triples_ref, "{name}: dual triangles");
    assert!(
        !triples.is_empty() || seeds.len() < 3,
        "{name}: no triple point found"
    );
}

fn meshes() -> Vec<(&'static str, TriMesh)> {
    vec![
        ("sphere", sphere(8)),
        ("torus", torus(0.15)),
        ("bumpy", bumpy(0.2, 7)),
    ]
}

#[test]
fn oracle_3d() {
    for (name, mesh) in meshes() {
        let surface = Surface::from_mesh(&mesh).unwrap();
        for (count, offset, seed) in [(1, 0.0, 1), (7, 0.05, 2), (60, 0.02, 3), (500, 0.01, 4)] {
            let (points, _) = surface_points(&mesh, count, offset, seed);
            check(
                &format!("{name}/3d/{count}"),
                &surface,
                &to_points3(&points),
                &RvdConfig::default(),
            );
        }
        // Tiny neighbour lists force the on-demand extension path.
        let (points, _) = surface_points(&mesh, 200, 0.01, 5);
        let config = RvdConfig {
            neighbours: 2,
            seeds_per_leaf: 1,
            spare_neighbours: 0,
        };
        check(
            &format!("{name}/3d/short-lists"),
            &surface,
            &to_points3(&points),
            &config,
        );
    }
}

#[test]
fn oracle_6d() {
    for (name, mesh) in meshes() {
        let (lo, hi) = mesh.bounding_box().unwrap();
        let s = 0.3 * (hi - lo).length();
        let surface = Surface::lifted(&mesh, s).unwrap();
        for (count, seed) in [(5, 11), (80, 12), (500, 13)] {
            let (points, normals) = surface_points(&mesh, count, 0.0, seed);
            let seeds = lift_seeds(&points, &normals, s).unwrap();
            check(
                &format!("{name}/6d/{count}"),
                &surface,
                &seeds,
                &RvdConfig::default(),
            );
        }
        // A scale per vertex (a capped lifting): still flat triangles in R^6.
        let scales: Vec<f64> = (0..mesh.positions().len())
            .map(|v| s * (0.2 + 0.8 * ((v * 37 % 101) as f64 / 100.0)))
            .collect();
        let varied = Surface::lifted_with_scales(&mesh, &scales).unwrap();
        let (points, normals) = surface_points(&mesh, 80, 0.0, 14);
        let seeds = lift_seeds(&points, &normals, 0.6 * s).unwrap();
        check(
            &format!("{name}/6d/vertex-scales"),
            &varied,
            &seeds,
            &RvdConfig::default(),
        );
    }
}

/// Equal vertex scales are the uniform lifting, bit for bit; a wrong count or a non-finite
/// scale is refused.
#[test]
fn vertex_scales_generalise_the_uniform_lifting() {
    let (_, mesh) = meshes().into_iter().next().unwrap();
    let n = mesh.positions().len();
    let uniform = Surface::lifted(&mesh, 0.25).unwrap();
    let same = Surface::lifted_with_scales(&mesh, &vec![0.25; n]).unwrap();
    assert_eq!(uniform.points(), same.points());
    assert!(Surface::lifted_with_scales(&mesh, &vec![0.25; n - 1]).is_err());
    let mut bad = vec![0.25; n];
    bad[n / 2] = f64::NAN;
    assert!(Surface::lifted_with_scales(&mesh, &bad).is_err());
}
