//! The dual surface: after random seeds, a few Lloyd steps and the conformation fix, on the
//! four remeshing shapes at 1k and 10k seeds (in `R^3`, and in the lifted `R^6` on two of
//! them), the dual is a closed, oriented, manifold mesh with the input's genus, free of
//! self-intersections, every vertex on the input surface; hand-built diagrams give the
//! expected triangles or the expected typed error.

mod common;

use common::*;
use glam::DVec3;
use meniscus_mesh::generators::icosphere;
use meniscus_mesh::{Openness, SurfaceMeasures, TriMesh};
use meniscus_rvd::{Point, RestrictedVoronoi, RvdConfig, Surface, lift_seeds};
use meniscus_topology::{
    ConformationConfig, DualError, check_conformation, conform, dual_surface, self_intersections,
};

/// Remeshes `mesh` with `count` random seeds, `lloyd_steps` Lloyd steps and the fix, in
/// `R^3`, or in `R^6` with anisotropy `scale` (relative to the bounding-box diagonal) when
/// given, and checks the dual.
fn check(
    name: &str,
    mesh: &TriMesh,
    genus: i64,
    count: usize,
    lloyd_steps: usize,
    lift: Option<f64>,
) {
    let seeds = lloyd(mesh, random_points_on(mesh, count, 11), lloyd_steps);
    let diag = diagonal(mesh);
    let config = ConformationConfig::default();
    let (dual, fixed_seeds, report) = match lift {
        None => {
            let surface = Surface::from_mesh(mesh).expect("surface");
            let fixed = conform(&surface, &to_points(&seeds), &RvdConfig::default(), &config)
                .expect("conform");
            let dual = dual_surface(&fixed.combinatorics, &fixed.seeds, &|p| p);
            let spatial: Vec<DVec3> = fixed.seeds.iter().map(|p| DVec3::from_array(*p)).collect();
            (dual, spatial, fixed.report)
        }
        Some(factor) => {
            let scale = factor * diag;
            let surface = Surface::<6>::lifted(mesh, scale).expect("lifted surface");
            let closest = ClosestPoint::new(mesh);
            let normals: Vec<DVec3> = seeds
                .iter()
                .map(|&p| {
                    let [a, b, c] = mesh.triangle_corners(closest.closest_with_triangle(p).1);
                    (b - a).cross(c - a).normalize()
                })
                .collect();
            let lifted: Vec<Point<6>> = lift_seeds(&seeds, &normals, scale).expect("lift");
            let fixed =
                conform(&surface, &lifted, &RvdConfig::default(), &config).expect("conform");
            let dual = dual_surface(&fixed.combinatorics, &fixed.seeds, &|p| p);
            let spatial = fixed
                .seeds
                .iter()
                .map(|p| DVec3::new(p[0], p[1], p[2]))
                .collect();
            (dual, spatial, fixed.report)
        }
    };
    assert!(
        report.conforming,
        "{name}: violations left {:?}",
        report.remaining
    );
    let dual = dual.unwrap_or_else(|e| panic!("{name}: {e}"));
    let m = dual.mesh();
    m.validate(Openness::Closed)
        .expect("closed oriented manifold");
    let measures = SurfaceMeasures::compute(m).expect("adjacency");
    assert_eq!(measures.component_count, 1, "{name}: components");
    assert_eq!(measures.total_genus, genus, "{name}: genus");
    assert!(measures.signed_volume > 0.0, "{name}: oriented outward");
    // A closed surface of genus g: F = 2V − 4 + 4g.
    assert_eq!(
        m.triangle_count() as i64,
        2 * m.vertex_count() as i64 - 4 + 4 * genus,
        "{name}: Euler"
    );
    let empty = report.last_check.empty_cells.len();
    assert_eq!(
        m.vertex_count(),
        fixed_seeds.len() - empty,
        "{name}: vertices"
    );
    for (v, &s) in dual.seed_of_vertex().iter().enumerate() {
        assert_eq!(
            dual.vertex_of_seed()[s as usize],
            Some(v as u32),
            "{name}: maps"
        );
        assert_eq!(
            m.positions()[v],
            fixed_seeds[s as usize],
            "{name}: vertex is its seed"
        );
    }
    let intersections = self_intersections(m);
    assert!(
        intersections.is_clean(),
        "{name}: {} intersecting pairs, {} degenerate triangles",
        intersections.pairs.len(),
        intersections.degenerate.len()
    );
    let closest = ClosestPoint::new(mesh);
    for &p in m.positions() {
        let d = closest.closest(p).distance(p);
        assert!(
            d <= 1e-9 * diag,
            "{name}: vertex {p} at {d} from the surface"
        );
    }
}

#[test]
fn remeshed_shapes_give_manifold_duals() {
    for (name, mesh, genus) in shapes(false) {
        check(&format!("{name}, 1k"), &mesh, genus, 1_000, 5, None);
    }
}

/// The 10k cases: about 10 s in release, minutes in a debug build.
#[test]
fn remeshed_shapes_give_manifold_duals_at_10k() {
    if !slow_tests() {
        return;
    }
    for (name, mesh, genus) in shapes(true) {
        check(&format!("{name}, 10k"), &mesh, genus, 10_000, 5, None);
    }
}

#[test]
fn lifted_remeshing_gives_manifold_duals() {
    for (name, mesh, genus) in shapes(false).into_iter().take(2) {
        check(
            &format!("{name}, 1k, 6-D"),
            &mesh,
            genus,
            1_000,
            3,
            Some(0.02),
        );
    }
}

fn sphere() -> TriMesh {
    icosphere(DVec3::ZERO, 1.0, 16)
}

/// The dual of the diagram of `seeds` on `mesh`, without any fix.
fn dual_of(mesh: &TriMesh, seeds: &[DVec3]) -> Result<meniscus_topology::DualSurface, DualError> {
    let surface = Surface::from_mesh(mesh).expect("surface");
    let rvd =
        RestrictedVoronoi::new(&surface, &to_points(seeds), &RvdConfig::default()).expect("rvd");
    let combinatorics = rvd.diagram().combinatorics();
    dual_surface(&combinatorics, &to_points(seeds), &|p| p)
}

/// Triangles rotated to start at their smallest index, sorted.
fn canonical(triangles: &[[u32; 3]]) -> Vec<[u32; 3]> {
    let mut out: Vec<[u32; 3]> = triangles
        .iter()
        .map(|t| {
            let m = (0..3).min_by_key(|&k| t[k]).unwrap_or(0);
            [t[m], t[(m + 1) % 3], t[(m + 2) % 3]]
        })
        .collect();
    out.sort_unstable();
    out
}

#[test]
fn hand_built_duals() {
    let s = sphere();
    // A regular tetrahedron: its four outward faces.
    let tet: Vec<DVec3> = [
        [1.0, 1.0, 1.0],
        [1.0, -1.0, -1.0],
        [-1.0, 1.0, -1.0],
        [-1.0, -1.0, 1.0],
    ]
    .map(|p| DVec3::from_array(p).normalize())
    .to_vec();
    let dual = dual_of(&s, &tet).expect("tetrahedron");
    let outward: Vec<[u32; 3]> = [[0, 1, 2], [0, 2, 3], [0, 3, 1], [1, 3, 2]]
        .into_iter()
        .map(|t| {
            let [a, b, c] = t.map(|k| tet[k as usize]);
            if (b - a).cross(c - a).dot(a + b + c) > 0.0 {
                t
            } else {
                [t[0], t[2], t[1]]
            }
        })
        .collect();
    assert_eq!(canonical(dual.mesh().triangles()), canonical(&outward));
    assert_eq!(dual.seed_of_vertex(), [0, 1, 2, 3]);

    // Errors, each naming what broke.
    let check_error = |name: &str, mesh: &TriMesh, seeds: &[DVec3], expected: DualError| {
        let got = dual_of(mesh, seeds).map(|d| d.mesh().triangle_count());
        assert_eq!(got.err(), Some(expected), "{name}");
    };
    check_error("one seed", &s, &[DVec3::Z], DualError::NoTriangles);
    check_error(
        "two seeds",
        &s,
        &[DVec3::Z, -DVec3::Z],
        DualError::NoTriangles,
    );
    let lunes: Vec<DVec3> = (0..3)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / 3.0 + 0.1;
            DVec3::new(a.cos(), a.sin(), 0.05)
        })
        .collect();
    let got = dual_of(&s, &lunes).err();
    assert!(
        matches!(got, Some(DualError::RepeatedTriangle { seeds }) if {
            let mut t = seeds; t.sort_unstable(); t == [0, 1, 2]
        }),
        "three lunes: {got:?}"
    );
    // Sphere B holds a single seed: its cell is the whole of B.
    let two = TriMesh::concatenate(&[
        icosphere(DVec3::new(-1.5, 0.0, 0.0), 1.0, 8),
        icosphere(DVec3::new(4.0, 0.0, 0.0), 1.0, 8),
    ])
    .expect("union");
    let mut seeds: Vec<DVec3> = tet
        .iter()
        .map(|&p| p + DVec3::new(-1.5, 0.0, 0.0))
        .collect();
    seeds.push(DVec3::new(5.0, 0.0, 0.0));
    check_error(
        "seed alone on a sphere",
        &two,
        &seeds,
        DualError::SeedWithoutTriangle { seed: 4 },
    );
    // Fewer seeds than the diagram names.
    let surface = Surface::from_mesh(&s).expect("surface");
    let combinatorics = RestrictedVoronoi::new(&surface, &to_points(&tet), &RvdConfig::default())
        .expect("rvd")
        .diagram()
        .combinatorics();
    assert!(matches!(
        dual_surface(&combinatorics, &to_points(&tet[..3]), &|p| p).err(),
        Some(DualError::SeedCountMismatch {
            seed: 3,
            seed_count: 3
        })
    ));
    // A projection that breaks a vertex is refused, not passed on.
    assert!(matches!(
        dual_surface(
            &combinatorics,
            &to_points(&tet),
            &|p| if p.x > 0.9 / 3f64.sqrt() {
                DVec3::NAN
            } else {
                p
            }
        )
        .err(),
        Some(DualError::NonFinitePosition { .. })
    ));
    // A projection that moves every vertex reaches the vertices.
    let moved = dual_surface(&combinatorics, &to_points(&tet), &|p| 2.0 * p).expect("dual");
    assert_eq!(moved.mesh().positions()[0], 2.0 * tet[0]);
}

#[test]
fn violating_diagrams_give_typed_errors_never_broken_meshes() {
    // Random seeds, no Lloyd, no fix, on thin shapes: whatever the dual is, it is either a
    // valid closed manifold or an error.
    for (name, mesh, _) in shapes(false) {
        for count in [20, 60, 200] {
            let seeds = random_points_on(&mesh, count, 3);
            let surface = Surface::from_mesh(&mesh).expect("surface");
            let rvd = RestrictedVoronoi::new(&surface, &to_points(&seeds), &RvdConfig::default())
                .expect("rvd");
            let combinatorics = rvd.diagram().combinatorics();
            let conforming = check_conformation(&combinatorics, count).is_conforming();
            match dual_surface(&combinatorics, &to_points(&seeds), &|p| p) {
                Ok(dual) => {
                    dual.mesh()
                        .validate(Openness::Closed)
                        .unwrap_or_else(|e| panic!("{name}, {count}: {e}"));
                }
                Err(e) => assert!(!conforming, "{name}, {count}: conforming but {e}"),
            }
        }
    }
}
