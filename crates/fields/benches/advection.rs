//! Advection throughput in vertex-steps per second: one RK4 step of the vertices of a geodesic
//! sphere (Enright's sphere, centre (0.35, 0.35, 0.35), radius 0.15) in the Enright field, at
//! about 10k and 100k vertices, in rayon pools of 1 and 2 threads. One El Topo curl-noise case
//! (10k vertices on its unit sphere at (0, 1, 0)) shows the cost of the noise fields.
//!
//! Run: `cargo bench -p meniscus-fields --bench advection` (add `-- --quick` for a short run).

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use glam::DVec3;
use meniscus_fields::{ElTopoCurlNoiseField, EnrightField, Integrator, VelocityField, advect};
use meniscus_mesh::generators::icosphere;

/// Icosphere frequencies giving 10,242 and 100,002 vertices (10 f² + 2).
const FREQUENCIES: [u32; 2] = [32, 100];

/// Thread counts to compare.
const THREADS: [usize; 2] = [1, 2];

/// Enright's time step.
const DT: f64 = 0.01;

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool")
}

/// One benchmark: `points` advanced in place, step after step (both fields keep them bounded).
fn bench_case(
    c: &mut Criterion,
    group_name: &str,
    field: &dyn VelocityField,
    centre: DVec3,
    radius: f64,
    frequencies: &[u32],
) {
    let mut group = c.benchmark_group(group_name);
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3));
    for &frequency in frequencies {
        let start = icosphere(centre, radius, frequency).positions().to_vec();
        group.throughput(Throughput::Elements(start.len() as u64));
        for threads in THREADS {
            let pool = pool(threads);
            let mut points = start.clone();
            let mut step = 0u64;
            let id = BenchmarkId::new(format!("{threads}-thread"), start.len());
            group.bench_with_input(id, &threads, |b, _| {
                b.iter(|| {
                    // Times cycle through one Enright period so the field stays generic.
                    let t = (step % 300) as f64 * DT;
                    step += 1;
                    pool.install(|| advect(&mut points, field, Integrator::Rk4, t, DT))
                        .expect("finite field");
                    black_box(&points);
                });
            });
        }
    }
    group.finish();
}

fn advection(c: &mut Criterion) {
    bench_case(
        c,
        "advect_rk4_enright",
        &EnrightField::default(),
        DVec3::splat(0.35),
        0.15,
        &FREQUENCIES,
    );
    bench_case(
        c,
        "advect_rk4_eltopo_curl_noise",
        &ElTopoCurlNoiseField::default(),
        DVec3::new(0.0, 1.0, 0.0),
        1.0,
        &FREQUENCIES[..1],
    );
}

criterion_group!(benches, advection);
criterion_main!(benches);
