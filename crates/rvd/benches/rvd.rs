//! One RVD + centroid pass (neighbour search included) on the 327,680-triangle icosphere,
//! 10k to 200k uniform random seeds, 1 and 2 threads.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use meniscus_rvd::RvdConfig;
use meniscus_rvd::bench::{benchmark_surface, sphere_seeds, time_cvt_pass};

fn rvd_pass(c: &mut Criterion) {
    let surface = benchmark_surface();
    let mut group = c.benchmark_group("rvd_centroid_pass");
    group.sample_size(10);
    group.measurement_time(std::time::Duration::from_secs(3));
    group.warm_up_time(std::time::Duration::from_millis(500));
    for seeds in [10_000, 50_000, 100_000, 200_000] {
        let points = sphere_seeds(seeds, 42);
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            group.bench_with_input(
                BenchmarkId::new(format!("{threads}t"), seeds),
                &points,
                |b, points| {
                    b.iter(|| {
                        pool.install(|| {
                            time_cvt_pass(&surface, points, &RvdConfig::default()).unwrap()
                        })
                    })
                },
            );
        }
    }
    group.finish();
}

criterion_group!(benches, rvd_pass);
criterion_main!(benches);
