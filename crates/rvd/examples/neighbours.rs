//! Times the neighbour search alone (profiling aid).
#![allow(clippy::print_stdout)]
use meniscus_mesh::rng::SplitMix64;
use meniscus_rvd::{RestrictedVoronoi, RvdConfig, Surface};

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .map_or(10_000, |s| s.parse().unwrap());
    let surface = Surface::<3>::try_new(
        vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        vec![[0, 1, 2]],
    )
    .unwrap();
    let mut rng = SplitMix64::new(42);
    let seeds: Vec<[f64; 3]> = (0..n).map(|_| rng.unit_vector().to_array()).collect();
    let t = std::time::Instant::now();
    let rvd = RestrictedVoronoi::new(&surface, &seeds, &RvdConfig::default()).unwrap();
    println!("{:?} {}", t.elapsed(), rvd.seeds().len());
}
