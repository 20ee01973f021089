//! Degenerate input: no panic, the partition identity kept (1e-12 relative), and typed
//! errors naming the culprit for invalid seeds.

mod common;

use common::*;
use glam::DVec3;
use meniscus_mesh::TriMesh;
use meniscus_rvd::{Point, RestrictedVoronoi, RvdConfig, RvdError, Surface};

fn check(name: &str, mesh: &TriMesh, seeds: &[Point<3>]) {
    let surface = Surface::from_mesh(mesh).unwrap();
    for config in [
        RvdConfig::default(),
        RvdConfig {
            neighbours: 1,
            seeds_per_leaf: 1,
            spare_neighbours: 2,
        },
    ] {
        let rvd = RestrictedVoronoi::new(&surface, seeds, &config).unwrap();
        let cvt = rvd.cvt();
        let total: f64 = cvt.cells.iter().map(|c| c.mass).sum();
        let area = surface.area();
        assert!(
            (total - area).abs() <= 1e-12 * area,
            "{name}: cells {total} vs surface {area}"
        );
        assert!(
            cvt.centroids.iter().flatten().all(|c| c.is_finite()),
            "{name}: centroid"
        );
        // The stored diagram and its combinatorics survive too, and agree on the areas.
        let diagram = rvd.diagram();
        let comb = diagram.combinatorics();
        let comp_total: f64 = comb.components.iter().map(|c| c.area).sum();
        assert!(
            (comp_total - area).abs() <= 1e-12 * area,
            "{name}: component areas"
        );
    }
}

#[test]
fn degenerate_inputs() {
    let mesh = sphere(6);
    let verts: Vec<Point<3>> = mesh.positions().iter().map(|p| p.to_array()).collect();
    // Seeds exactly on mesh vertices (all of them, and every third one).
    check("on all vertices", &mesh, &verts);
    check(
        "on some vertices",
        &mesh,
        &verts.iter().step_by(3).copied().collect::<Vec<_>>(),
    );
    // Seeds exactly at edge midpoints (they are equidistant from the edge's end points).
    let mids: Vec<Point<3>> = mesh
        .triangles()
        .iter()
        .step_by(2)
        .map(|t| {
            let (a, b) = (
                mesh.positions()[t[0] as usize],
                mesh.positions()[t[1] as usize],
            );
            ((a + b) * 0.5).to_array()
        })
        .collect();
    check("on edges", &mesh, &mids);
    // Duplicate seeds: every seed three times.
    let (points, _) = surface_points(&mesh, 50, 0.0, 1);
    let mut dup = to_points3(&points);
    dup.extend_from_within(..);
    dup.extend_from_within(..50);
    check("duplicates", &mesh, &dup);
    // All seeds at the same point.
    check("all coincident", &mesh, &[[0.3, 0.2, 0.1]; 7]);
    // Cospherical: the eight corners of a cube as seeds on the cube.
    let corners: Vec<Point<3>> = cube(1).positions().iter().map(|p| p.to_array()).collect();
    check("cube corners", &cube(1), &corners);
    // The cube's face centres and centre: equidistant from many corners.
    let mut centres = vec![[0.5, 0.5, 0.5]];
    centres.extend([
        [0.5, 0.5, 0.0],
        [0.5, 0.5, 1.0],
        [0.5, 0.0, 0.5],
        [0.5, 1.0, 0.5],
        [0.0, 0.5, 0.5],
        [1.0, 0.5, 0.5],
    ]);
    check("cube centres", &cube(1), &centres);
    // A seed far from the surface, with others on it; a lone far seed.
    let mut far = to_points3(&points);
    far.push([1e6, -3e5, 2e5]);
    check("far seed", &mesh, &far);
    check("single far seed", &mesh, &[[1e6, 0.0, 0.0]]);
    check("single seed", &mesh, &[[0.0, 0.0, 0.0]]);
    // Degenerate triangles in a soup: repeated vertices, collinear corners, a repeated
    // triangle, a zero-area sliver.
    let (mut positions, mut triangles) = mesh.clone().into_parts();
    let n = positions.len() as u32;
    positions.push(DVec3::new(2.0, 0.0, 0.0));
    positions.push(DVec3::new(3.0, 0.0, 0.0));
    positions.push(DVec3::new(4.0, 0.0, 0.0));
    triangles.push([n, n + 1, n + 2]);
    triangles.push([0, 0, 1]);
    triangles.push([5, 5, 5]);
    triangles.push(triangles[0]);
    let soup = TriMesh::new_unchecked(positions, triangles);
    check("degenerate triangles", &soup, &to_points3(&points));
    check("degenerate triangles, seeds on vertices", &soup, &verts);
}

#[test]
fn invalid_seeds_are_typed_errors() {
    let mesh = sphere(2);
    let surface = Surface::from_mesh(&mesh).unwrap();
    let config = RvdConfig::default();
    assert_eq!(
        RestrictedVoronoi::new(&surface, &[], &config).err(),
        Some(RvdError::NoSeeds)
    );
    let bad = [[0.0, 0.0, 0.0], [1.0, f64::NAN, 0.0]];
    assert_eq!(
        RestrictedVoronoi::new(&surface, &bad, &config).err(),
        Some(RvdError::NonFiniteSeed { seed: 1 })
    );
    let huge = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1e300, 0.0, 0.0]];
    assert_eq!(
        RestrictedVoronoi::new(&surface, &huge, &config).err(),
        Some(RvdError::SeedOutOfRange { seed: 2 })
    );
    let soup = Surface::<3>::try_new(vec![[0.0; 3]], vec![[0, 0, 1]]);
    assert_eq!(
        soup.err(),
        Some(RvdError::BadTriangle {
            triangle: 0,
            vertex: 1
        })
    );
    let short = [1.0; 3];
    assert!(matches!(
        meniscus_rvd::DensityCvtIntegrator::try_new(&surface, &short),
        Err(RvdError::LengthMismatch { .. })
    ));
    let mut negative = vec![1.0; mesh.vertex_count()];
    negative[4] = -1.0;
    assert_eq!(
        meniscus_rvd::DensityCvtIntegrator::try_new(&surface, &negative).err(),
        Some(RvdError::BadDensity { vertex: 4 })
    );
    // A vertex with a NaN coordinate is refused by name.
    let bad_surface = Surface::<3>::try_new(
        vec![[0.0; 3], [f64::NAN, 0.0, 0.0], [0.0; 3]],
        vec![[0, 1, 2]],
    );
    assert_eq!(bad_surface.err(), Some(RvdError::BadVertex { vertex: 1 }));
    let config = RvdConfig {
        neighbours: 0,
        ..RvdConfig::default()
    };
    assert!(matches!(
        RestrictedVoronoi::new(&surface, &[[0.0; 3]], &config),
        Err(RvdError::BadConfig { .. })
    ));
}

#[test]
fn many_cells_in_one_triangle() {
    // One big triangle crossed by hundreds of cells (the propagation's reached set grows
    // large) and a fan of seeds around one seed (a polygon with many vertices).
    let mesh = TriMesh::new_unchecked(
        vec![
            DVec3::new(-10.0, -10.0, 0.0),
            DVec3::new(10.0, -10.0, 0.0),
            DVec3::new(0.0, 10.0, 0.0),
        ],
        vec![[0, 1, 2]],
    );
    let mut seeds: Vec<Point<3>> = Vec::new();
    for i in 0..20 {
        for j in 0..20 {
            seeds.push([
                -5.0 + 0.5 * i as f64 + 0.01 * j as f64,
                -5.0 + 0.5 * j as f64,
                0.1,
            ]);
        }
    }
    check("grid in one triangle", &mesh, &seeds);
    let mut fan: Vec<Point<3>> = vec![[0.0, 0.0, 0.0]];
    for k in 0..100 {
        let a = k as f64 * std::f64::consts::TAU / 100.0;
        fan.push([a.cos(), a.sin(), 0.0]);
    }
    check("fan around one seed", &mesh, &fan);
}

#[test]
fn empty_surface_gives_empty_cells() {
    let surface = Surface::<3>::try_new(Vec::new(), Vec::new()).unwrap();
    let rvd = RestrictedVoronoi::new(
        &surface,
        &[[0.0; 3], [1.0, 0.0, 0.0]],
        &RvdConfig::default(),
    )
    .unwrap();
    let cvt = rvd.cvt();
    assert!(cvt.cells.iter().all(|c| c.mass == 0.0));
    assert_eq!(cvt.centroids[1], [1.0, 0.0, 0.0]);
    let comb = rvd.diagram().combinatorics();
    assert!(comb.components.is_empty() && comb.edges.is_empty() && comb.dual_triangles.is_empty());
}
