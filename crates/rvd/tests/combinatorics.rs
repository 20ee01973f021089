//! Cell components, Voronoi edges and dual triangles: exact identities on well-sampled
//! surfaces (discs everywhere, Euler's formula for the dual) and hand-checked small cases.

mod common;

use common::reference;
use common::*;
use meniscus_mesh::TriMesh;
use meniscus_rvd::{Point, RestrictedVoronoi, RvdConfig, Surface};

/// Lloyd iterations on a sphere of radius 1 around `centre` (centroids projected back).
fn lloyd_sphere(
    surface: &Surface<3>,
    centre: [f64; 3],
    mut seeds: Vec<Point<3>>,
    iterations: usize,
) -> Vec<Point<3>> {
    for _ in 0..iterations {
        let rvd = RestrictedVoronoi::new(surface, &seeds, &RvdConfig::default()).unwrap();
        let cvt = rvd.cvt();
        seeds = cvt
            .centroids
            .iter()
            .map(|c| {
                let d = [c[0] - centre[0], c[1] - centre[1], c[2] - centre[2]];
                let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                [
                    centre[0] + d[0] / l,
                    centre[1] + d[1] / l,
                    centre[2] + d[2] / l,
                ]
            })
            .collect();
    }
    seeds
}

/// What a combinatorics check expects.
struct Expect {
    /// Per seed number of components (None: do not check).
    components_per_seed: Option<usize>,
    euler: Option<i64>,
    loops: Option<u32>,
    /// Number of Voronoi edges, and arcs per edge / closed arcs per edge.
    edges: Option<usize>,
    arcs_per_edge: Option<(u32, u32)>,
    dual_triangles: Option<usize>,
}

fn check(name: &str, mesh: &TriMesh, seeds: &[Point<3>], expect: Expect) {
    let surface = Surface::from_mesh(mesh).unwrap();
    let rvd = RestrictedVoronoi::new(&surface, seeds, &RvdConfig::default()).unwrap();
    let diagram = rvd.diagram();
    let comb = diagram.combinatorics();
    // Component areas add up to the cell masses, and these to the surface area.
    let cvt = rvd.cvt();
    for s in 0..seeds.len() {
        let area: f64 = comb.components_of(s).iter().map(|c| c.area).sum();
        assert!(
            (area - cvt.cells[s].mass).abs() <= 1e-12 * surface.area(),
            "{name}: seed {s} component areas"
        );
        if let Some(k) = expect.components_per_seed {
            assert_eq!(
                comb.components_of(s).len(),
                k,
                "{name}: seed {s} components"
            );
        }
    }
    for c in &comb.components {
        if let Some(e) = expect.euler {
            assert_eq!(
                c.euler_characteristic, e,
                "{name}: seed {} Euler characteristic",
                c.seed
            );
        }
        if let Some(l) = expect.loops {
            assert_eq!(
                c.boundary_loops, l,
                "{name}: seed {} boundary loops",
                c.seed
            );
        }
    }
    if let Some(e) = expect.edges {
        assert_eq!(comb.edges.len(), e, "{name}: edge count");
    }
    if let Some((arcs, closed)) = expect.arcs_per_edge {
        for e in &comb.edges {
            assert_eq!(
                (e.arcs, e.closed_arcs),
                (arcs, closed),
                "{name}: edge {:?}",
                e.seeds
            );
        }
    }
    if let Some(t) = expect.dual_triangles {
        assert_eq!(comb.dual_triangles.len(), t, "{name}: dual triangles");
    }
    // Every dual triangle is a distinct seed triple whose edges are Voronoi edges.
    let mut triples: Vec<[u32; 3]> = comb.dual_triangles.iter().map(|d| d.seeds).collect();
    triples.sort_unstable();
    let before = triples.len();
    triples.dedup();
    if expect.dual_triangles.is_some() {
        assert_eq!(triples.len(), before, "{name}: a seed triple meets twice");
    }
    for d in &comb.dual_triangles {
        let [a, b, c] = d.seeds;
        assert!(
            a < b && a < c,
            "{name}: dual triangle not rotated to its smallest seed"
        );
        for (x, y) in [(a, b), (b, c), (a, c)] {
            let pair = [x.min(y), x.max(y)];
            assert!(
                comb.edges.binary_search_by(|e| e.seeds.cmp(&pair)).is_ok(),
                "{name}: dual edge {pair:?} is no Voronoi edge"
            );
        }
    }
    // Piece lists per seed cover every piece once.
    let per_seed: usize = (0..seeds.len())
        .map(|s| diagram.pieces_of_seed(s).count())
        .sum();
    assert_eq!(
        per_seed,
        diagram.piece_count(),
        "{name}: per-seed piece lists"
    );
}

#[test]
fn combinatorics_cases() {
    let mesh = sphere(12);
    let surface = Surface::from_mesh(&mesh).unwrap();
    let centre = [0.1, -0.2, 0.3];
    let (points, _) = surface_points(&mesh, 300, 0.0, 21);
    let seeds = lloyd_sphere(&surface, centre, to_points3(&points), 20);
    // A centroidal sphere sampling: every cell a disc, every pair one open arc, and the dual
    // a closed triangulated sphere (F = 2V − 4, E = 3V − 6).
    check(
        "cvt sphere",
        &mesh,
        &seeds,
        Expect {
            components_per_seed: Some(1),
            euler: Some(1),
            loops: Some(1),
            edges: Some(3 * seeds.len() - 6),
            arcs_per_edge: Some((1, 0)),
            dual_triangles: Some(2 * seeds.len() - 4),
        },
    );
    // One seed: its cell is the whole sphere (χ = 2, no boundary).
    check(
        "one seed",
        &mesh,
        &[[0.1, -0.2, 1.3]],
        Expect {
            components_per_seed: Some(1),
            euler: Some(2),
            loops: Some(0),
            edges: Some(0),
            arcs_per_edge: None,
            dual_triangles: Some(0),
        },
    );
    // Two seeds: two discs sharing one closed arc.
    check(
        "two seeds",
        &mesh,
        &[[0.1, -0.2, 1.3], [0.1, -0.2, -0.7]],
        Expect {
            components_per_seed: Some(1),
            euler: Some(1),
            loops: Some(1),
            edges: Some(1),
            arcs_per_edge: Some((1, 1)),
            dual_triangles: Some(0),
        },
    );
    // A torus with one seed: χ = 0.
    check(
        "torus one seed",
        &torus(0.2),
        &[[2.0, 0.0, 0.0]],
        Expect {
            components_per_seed: Some(1),
            euler: Some(0),
            loops: Some(0),
            edges: Some(0),
            arcs_per_edge: None,
            dual_triangles: Some(0),
        },
    );
    // Two seeds above and below a torus: each cell is an annulus (χ = 0, two loops), and
    // they meet along two closed arcs (inner and outer equator).
    check(
        "torus two seeds",
        &torus(0.15),
        &[[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]],
        Expect {
            components_per_seed: Some(1),
            euler: Some(0),
            loops: Some(2),
            edges: Some(1),
            arcs_per_edge: Some((2, 2)),
            dual_triangles: Some(0),
        },
    );
    // Two seeds far on either side along x: the plane x = 0 cuts the torus into two half
    // tori, each a cylinder (χ = 0, two loops), meeting in two closed arcs.
    check(
        "torus halves",
        &torus(0.15),
        &[[3.0, 0.0, 0.0], [-3.0, 0.0, 0.0]],
        Expect {
            components_per_seed: Some(1),
            euler: Some(0),
            loops: Some(2),
            edges: Some(1),
            arcs_per_edge: Some((2, 2)),
            dual_triangles: Some(0),
        },
    );
}

/// The kernel's seed-by-seed combinatorics agree with the global reference: the same
/// components (counts, Euler characteristics, loops exactly; areas and centroids to 1e-9 of
/// the surface's scale), the same edges and arcs, the same dual triangles.
fn check_reference<const D: usize>(name: &str, surface: &Surface<D>, seeds: &[Point<D>]) {
    let rvd = RestrictedVoronoi::new(surface, seeds, &RvdConfig::default()).unwrap();
    let diagram = rvd.diagram();
    let comb = diagram.combinatorics();
    let (components, edges, duals) = reference::reference_combinatorics(&diagram);
    let area_scale = surface.area();
    let length_scale = area_scale.sqrt();
    assert_eq!(
        comb.components.len(),
        components.len(),
        "{name}: components"
    );
    for (got, want) in comb.components.iter().zip(&components) {
        assert_eq!(
            (
                got.seed,
                got.pieces,
                got.euler_characteristic,
                got.boundary_loops
            ),
            (
                want.seed,
                want.pieces,
                want.euler_characteristic,
                want.boundary_loops
            ),
            "{name}: a component of seed {}",
            want.seed
        );
        assert!(
            (got.area - want.area).abs() <= 1e-9 * area_scale,
            "{name}: area of a component of seed {}",
            want.seed
        );
        for d in 0..D {
            assert!(
                (got.centroid[d] - want.centroid[d]).abs() <= 1e-9 * length_scale,
                "{name}: centroid of a component of seed {}",
                want.seed
            );
        }
    }
    for s in 0..seeds.len() {
        assert!(
            comb.components_of(s).iter().all(|c| c.seed as usize == s),
            "{name}: components_of({s})"
        );
    }
    assert_eq!(comb.edges, edges, "{name}: Voronoi edges");
    let got: Vec<([u32; 3], u32)> = comb
        .dual_triangles
        .iter()
        .map(|t| (t.seeds, t.triangle))
        .collect();
    let want: Vec<([u32; 3], u32)> = duals.iter().map(|t| (t.seeds, t.triangle)).collect();
    assert_eq!(got, want, "{name}: dual triangles");
}

#[test]
fn seedwise_combinatorics_match_the_global_reference() {
    // Well-sampled and coarse (cells with several components and rings), noisy, a cube's
    // corners (cospherical), in 3-D and lifted to 6-D.
    let cases = [
        ("sphere", sphere(12), 400, 0.0),
        ("coarse torus", torus(0.15), 12, 0.0),
        ("torus", torus(0.15), 300, 0.01),
        ("bumpy", bumpy(0.2, 7), 150, 0.02),
    ];
    for (name, mesh, count, offset) in cases {
        let surface = Surface::from_mesh(&mesh).unwrap();
        let (points, normals) = surface_points(&mesh, count, offset, 3);
        check_reference(name, &surface, &to_points3(&points));
        let lifted = Surface::lifted(&mesh, 0.3).unwrap();
        let seeds = meniscus_rvd::lift_seeds(&points, &normals, 0.3).unwrap();
        check_reference(&format!("{name}, 6-D"), &lifted, &seeds);
    }
    let mesh = cube(4);
    let surface = Surface::from_mesh(&mesh).unwrap();
    let corners: Vec<Point<3>> = (0..8)
        .map(|c| {
            let [lo, hi] = [0.0, 1.0];
            [
                if c & 1 == 0 { lo } else { hi },
                if c & 2 == 0 { lo } else { hi },
                if c & 4 == 0 { lo } else { hi },
            ]
        })
        .collect();
    check_reference("cube corners", &surface, &corners);
}
