//! Remeshing-scale CVT: the 327,680-triangle icosphere, 100k random seeds, 5 Lloyd + 30
//! L-BFGS iterations, with 1 and 2 threads. Long (tens of seconds a run): criterion's
//! minimum of 10 samples, one run each.
//!
//! Reference (issue 4): geogram's vorpalite on this kind of machine, median, 2.7 s in 5 Lloyd
//! and 19.5 s in 30 Newton iterations with one thread; 1.7 s and 11.3 s with two.

use std::time::Duration;

use criterion::{Criterion, SamplingMode, criterion_group, criterion_main};
use glam::DVec3;
use meniscus_cvt::{CvtConfig, CvtDomain, optimise_on, random_surface_points};
use meniscus_mesh::generators::icosphere;

fn remesh_scale(c: &mut Criterion) {
    let mesh = icosphere(DVec3::ZERO, 1.0, 128);
    let seeds = random_surface_points(&mesh, 100_000, 1).expect("seeds");
    let domain = CvtDomain::isotropic(&mesh).expect("domain");
    let config = CvtConfig {
        evaluate_final: false,
        ..CvtConfig::default()
    };
    let mut group = c.benchmark_group("cvt_sphere_327k_100k_seeds_5_lloyd_30_lbfgs");
    group
        .sample_size(10)
        .sampling_mode(SamplingMode::Flat)
        .warm_up_time(Duration::from_millis(1))
        .measurement_time(Duration::from_secs(1));
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        group.bench_function(format!("{threads}_threads"), |b| {
            b.iter(|| pool.install(|| optimise_on(&domain, &seeds, &config).expect("optimise")))
        });
    }
    group.finish();
}

criterion_group!(benches, remesh_scale);
criterion_main!(benches);
