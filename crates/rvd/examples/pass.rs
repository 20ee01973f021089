//! Times one RVD + centroid pass on the benchmark sphere: `cargo run --release --example pass
//! -p meniscus-rvd -- SEEDS [THREADS]`.
#![allow(clippy::print_stdout)]

use std::time::Instant;

use glam::DVec3;
use meniscus_mesh::rng::SplitMix64;
use meniscus_rvd::{RestrictedVoronoi, RvdConfig, Surface};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).map_or(10_000, |s| s.parse().unwrap());
    let threads: usize = args.get(2).map_or(1, |s| s.parse().unwrap());
    let reps: usize = args.get(3).map_or(5, |s| s.parse().unwrap());
    let freq: u32 = std::env::var("FREQ").map_or(128, |s| s.parse().unwrap());
    let mesh = meniscus_mesh::generators::icosphere(DVec3::ZERO, 1.0, freq);
    let surface = Surface::from_mesh(&mesh).unwrap();
    let mut rng = SplitMix64::new(42);
    let seeds: Vec<[f64; 3]> = (0..n).map(|_| rng.unit_vector().to_array()).collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        for _ in 0..reps {
            let t0 = Instant::now();
            let rvd = RestrictedVoronoi::new(&surface, &seeds, &RvdConfig::default()).unwrap();
            let t1 = Instant::now();
            let cvt = rvd.cvt();
            let t2 = Instant::now();
            println!(
                "seeds {n} threads {threads}: neighbours {:.1} ms, pass {:.1} ms, total {:.1} ms (area {:.12})",
                (t1 - t0).as_secs_f64() * 1e3,
                (t2 - t1).as_secs_f64() * 1e3,
                (t2 - t0).as_secs_f64() * 1e3,
                cvt.total_mass()
            );
        }
    });
}
