//! Bit-identical results with 1 and 2 threads (explicit pools), for every traversal, and
//! whether a diagram prepares its own seeds or shares prepared ones.

mod common;

use common::*;
use meniscus_rvd::{
    EdgeSupport, Piece, PieceBlocks, Point, RestrictedVoronoi, RvdConfig, Surface, VertexLabel,
    VoronoiSeeds,
};

/// A pool of `threads` workers.
fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
}

fn run<const D: usize>(
    surface: &Surface<D>,
    seeds: &[Point<D>],
    threads: usize,
) -> (Vec<u64>, usize, usize) {
    let pool = pool(threads);
    pool.install(|| {
        fingerprint(&RestrictedVoronoi::new(surface, seeds, &RvdConfig::default()).unwrap())
    })
}

/// The bits of every traversal's results: CVT moments, component areas, dual triangles,
/// piece and edge counts.
fn fingerprint<const D: usize>(rvd: &RestrictedVoronoi<'_, D>) -> (Vec<u64>, usize, usize) {
    {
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
        bits.extend(pieces_by_block(rvd).into_iter().flatten());
        let diagram = rvd.diagram();
        let comb = diagram.combinatorics();
        bits.extend(comb.components.iter().map(|c| c.area.to_bits()));
        bits.extend(
            comb.dual_triangles
                .iter()
                .flat_map(|d| d.seeds.map(u64::from)),
        );
        (bits, diagram.piece_count(), comb.edges.len())
    }
}

/// `(triangle, seed, area bits)` of every piece through [`RestrictedVoronoi::fold_blocks`],
/// block after block.
fn pieces_by_block<const D: usize>(rvd: &RestrictedVoronoi<'_, D>) -> Vec<[u64; 3]> {
    rvd.fold_blocks(Vec::new, |list: &mut Vec<[u64; 3]>, piece| {
        list.push([
            piece.triangle() as u64,
            piece.seed() as u64,
            piece.area().to_bits(),
        ])
    })
    .into_iter()
    .flatten()
    .collect()
}

#[test]
fn blocks_come_back_in_piece_order() {
    let mesh = sphere(40);
    let surface = Surface::from_mesh(&mesh).unwrap();
    let (points, _) = surface_points(&mesh, 2000, 0.01, 3);
    let rvd =
        RestrictedVoronoi::new(&surface, &to_points3(&points), &RvdConfig::default()).unwrap();
    let mut sequential = Vec::new();
    rvd.for_each_piece(|piece| {
        sequential.push([
            piece.triangle() as u64,
            piece.seed() as u64,
            piece.area().to_bits(),
        ])
    });
    let pool = pool(2);
    let by_block = pool.install(|| pieces_by_block(&rvd));
    assert!(sequential.len() > mesh.triangle_count());
    assert!(
        by_block == sequential,
        "fold_blocks' pieces differ from for_each_piece's"
    );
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

#[test]
fn shared_seeds_give_the_same_diagrams() {
    // One seed set on a sphere and on a moved copy of it (scaled and sheared), prepared once.
    let mesh = sphere(30);
    let (points, _) = surface_points(&mesh, 1500, 0.01, 5);
    let seeds = to_points3(&points);
    let moved_positions: Vec<_> = mesh
        .positions()
        .iter()
        .map(|p| glam::DVec3::new(1.02 * p.x + 0.03 * p.y, 0.99 * p.y, p.z + 0.01))
        .collect();
    let moved = meniscus_mesh::TriMesh::new_unchecked(moved_positions, mesh.triangles().to_vec());
    let prepared = VoronoiSeeds::new(&seeds, &RvdConfig::default()).unwrap();
    assert_eq!(prepared.points(), &seeds[..]);
    for (name, m) in [("sphere", &mesh), ("moved sphere", &moved)] {
        let surface = Surface::from_mesh(m).unwrap();
        let own =
            fingerprint(&RestrictedVoronoi::new(&surface, &seeds, &RvdConfig::default()).unwrap());
        let shared = fingerprint(&RestrictedVoronoi::with_seeds(&surface, &prepared));
        assert!(own.1 > 0 && own.2 > 0, "{name}: an empty diagram");
        assert!(own == shared, "{name}: shared seeds change the diagram");
    }
}

/// Everything a piece tells, as bits: what an integrator could read of it.
#[derive(Debug, PartialEq)]
struct PieceRecord {
    triangle: usize,
    seed: usize,
    seed_point: Vec<u64>,
    corners: Vec<u64>,
    corner_vertices: [u32; 3],
    triangle_area: u64,
    whole: bool,
    points: Vec<u64>,
    barycentric: Vec<u64>,
    labels: Vec<VertexLabel>,
    supports: Vec<EdgeSupport>,
    area: u64,
}

fn record<const D: usize>(piece: &Piece<'_, D>) -> PieceRecord {
    let bits = |p: &[f64]| p.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let n = piece.len();
    PieceRecord {
        triangle: piece.triangle(),
        seed: piece.seed(),
        seed_point: bits(piece.seed_point()),
        corners: piece.corners().iter().flat_map(|c| bits(&c[..])).collect(),
        corner_vertices: piece.corner_vertices(),
        triangle_area: piece.triangle_area().to_bits(),
        whole: piece.is_whole_triangle(),
        points: (0..n).flat_map(|k| bits(&piece.point(k))).collect(),
        barycentric: (0..n).flat_map(|k| bits(&piece.barycentric(k))).collect(),
        labels: (0..n).map(|k| piece.label(k)).collect(),
        supports: (0..n).map(|k| piece.edge_support(k)).collect(),
        area: piece.area().to_bits(),
    }
}

/// The records of every piece, block by block, and the block size hint.
fn blocks_of<const D: usize>(source: &impl PieceBlocks<D>) -> (Vec<Vec<PieceRecord>>, usize) {
    let blocks = source.fold_blocks(Vec::new, |list: &mut Vec<PieceRecord>, piece| {
        list.push(record(piece))
    });
    (blocks, source.block_triangles())
}

fn check_replay<const D: usize>(name: &str, surface: &Surface<D>, seeds: &[Point<D>]) {
    let rvd = RestrictedVoronoi::new(surface, seeds, &RvdConfig::default()).unwrap();
    let computed = blocks_of(&rvd);
    assert!(computed.0.len() > 1, "{name}: one block only");
    assert!(
        computed.0.iter().flatten().any(|p| p.whole)
            && computed.0.iter().flatten().any(|p| !p.whole),
        "{name}: whole and cut pieces both wanted"
    );
    let stored = rvd.diagram();
    let owned = rvd.diagram().into_owned();
    for threads in [1, 2] {
        let pool = pool(threads);
        let (from_stored, from_owned) = pool.install(|| (blocks_of(&stored), blocks_of(&owned)));
        assert!(
            from_stored == computed,
            "{name}: the stored diagram's pieces differ ({threads} threads)"
        );
        assert!(
            from_owned == computed,
            "{name}: the owned diagram's pieces differ ({threads} threads)"
        );
    }
}

#[test]
fn stored_diagrams_replay_the_kernels_pieces() {
    let mesh = sphere(30);
    let surface = Surface::from_mesh(&mesh).unwrap();
    let (points, normals) = surface_points(&mesh, 1500, 0.01, 11);
    check_replay("sphere 3d", &surface, &to_points3(&points));
    let lifted = Surface::lifted(&mesh, 0.1).unwrap();
    check_replay(
        "sphere 6d",
        &lifted,
        &meniscus_rvd::lift_seeds(&points, &normals, 0.1).unwrap(),
    );
    // Fewer seeds than triangles: most pieces are whole triangles.
    let (few, _) = surface_points(&mesh, 200, 0.01, 12);
    check_replay("sphere, 200 seeds", &surface, &to_points3(&few));
}

/// The input index of the seed nearest to `x` by brute force (ties to the smaller index).
fn brute_nearest<const D: usize>(x: &Point<D>, seeds: &[Point<D>]) -> u32 {
    let distance = |p: &Point<D>| {
        let mut s = 0.0;
        for d in 0..D {
            s += (x[d] - p[d]) * (x[d] - p[d]);
        }
        s
    };
    let mut best = 0;
    for (j, p) in seeds.iter().enumerate() {
        if distance(p) < distance(&seeds[best]) {
            best = j;
        }
    }
    best as u32
}

fn check_hints<const D: usize>(name: &str, surface: &Surface<D>, seeds: &[Point<D>]) {
    let prepared = VoronoiSeeds::new(seeds, &RvdConfig::default()).unwrap();
    let plain = RestrictedVoronoi::with_seeds(surface, &prepared);
    let expected = fingerprint(&plain);
    let nearest = plain.nearest_seeds();
    for (v, x) in surface.points().iter().enumerate() {
        assert_eq!(
            nearest[v],
            brute_nearest(x, seeds),
            "{name}: vertex {v}'s nearest seed"
        );
    }
    let n = seeds.len() as u32;
    let vertices = surface.points().len() as u32;
    let hint_sets: [(&str, Vec<u32>); 5] = [
        ("the found cells", nearest.clone()),
        // Seeds anywhere: most guesses far from their vertex.
        (
            "scattered",
            (0..vertices).map(|v| v.wrapping_mul(7919) % n).collect(),
        ),
        ("one seed for all", vec![n - 1; vertices as usize]),
        ("out of range", vec![n; vertices as usize]),
        ("too few", nearest[..nearest.len() / 2].to_vec()),
    ];
    for (what, hints) in hint_sets {
        let hinted = RestrictedVoronoi::with_seeds(surface, &prepared).with_nearest_hints(&hints);
        assert!(
            fingerprint(&hinted) == expected,
            "{name}: hints ({what}) change the diagram"
        );
        assert_eq!(hinted.nearest_seeds(), nearest, "{name}: hints ({what})");
    }
}

#[test]
fn nearest_hints_change_nothing_but_the_speed() {
    let mesh = sphere(30);
    let surface = Surface::from_mesh(&mesh).unwrap();
    let (points, normals) = surface_points(&mesh, 1500, 0.01, 7);
    let seeds = to_points3(&points);
    check_hints("sphere 3d", &surface, &seeds);
    // Duplicates: a guess of the larger of two equal seeds must still give the smaller.
    let mut doubled = seeds.clone();
    doubled.extend_from_slice(&seeds[..500]);
    check_hints("sphere, duplicate seeds", &surface, &doubled);
    // Seeds on the surface's own vertices: ties everywhere along the bisectors.
    let on_vertices: Vec<Point<3>> = surface.points().iter().step_by(3).copied().collect();
    check_hints("sphere, seeds on vertices", &surface, &on_vertices);
    let lifted = Surface::lifted(&mesh, 0.1).unwrap();
    check_hints(
        "sphere 6d",
        &lifted,
        &meniscus_rvd::lift_seeds(&points, &normals, 0.1).unwrap(),
    );
}
