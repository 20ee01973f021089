//! Bit-identical results with 1 and 2 threads (explicit pools), for every traversal.

mod common;

use common::*;
use meniscus_rvd::{Point, RestrictedVoronoi, RvdConfig, Surface};

fn run<const D: usize>(
    surface: &Surface<D>,
    seeds: &[Point<D>],
    threads: usize,
) -> (Vec<u64>, usize, usize) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let rvd = RestrictedVoronoi::new(surface, seeds, &RvdConfig::default()).unwrap();
        let cvt = rvd.cvt();
        let mut bits: Vec<u64> = cvt
            .cells
            .iter()
            .flat_map(|c| {
                let mut v = vec![c.mass.to_bits(), c.energy.to_bits()];
                v.extend(c.moment.iter().map(|m| m.to_bits()));
                v
            })
            .collect();
        bits.push(cvt.energy.to_bits());
        let diagram = rvd.diagram();
        let comb = diagram.combinatorics();
        bits.extend(comb.components.iter().map(|c| c.area.to_bits()));
        bits.extend(
            comb.dual_triangles
                .iter()
                .flat_map(|d| d.seeds.map(u64::from)),
        );
        (bits, diagram.piece_count(), comb.edges.len())
    })
}

fn check<const D: usize>(name: &str, surface: &Surface<D>, seeds: &[Point<D>]) {
    let one = run(surface, seeds, 1);
    let two = run(surface, seeds, 2);
    assert!(one == two, "{name}: 1 and 2 threads differ");
}

#[test]
fn thread_count_does_not_change_results() {
    // Enough triangles for many blocks.
    let mesh = sphere(40);
    let surface = Surface::from_mesh(&mesh).unwrap();
    let (points, normals) = surface_points(&mesh, 3000, 0.01, 17);
    check("sphere 3d", &surface, &to_points3(&points));
    let lifted = Surface::lifted(&mesh, 0.1).unwrap();
    check(
        "sphere 6d",
        &lifted,
        &meniscus_rvd::lift_seeds(&points, &normals, 0.1).unwrap(),
    );
}
