//! Check + fix + dual after 5 Lloyd steps from random seeds, on the icosphere and the torus
//! at 10k seeds: `cargo bench -p meniscus-topology --bench conform_dual`. The Lloyd steps are
//! set-up, not measured; `conform` on a conforming diagram is one diagram pass, its
//! combinatorics and the check.

#[path = "../tests/common/mod.rs"]
mod common;

use std::time::Duration;

use common::*;
use criterion::{Criterion, criterion_group, criterion_main};
use meniscus_rvd::{RvdConfig, Surface};
use meniscus_topology::{ConformationConfig, conform, dual_surface};

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("conform_dual_10k");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(10));
    for (name, mesh, _) in shapes(true).into_iter().take(2) {
        let seeds = to_points(&lloyd(&mesh, random_points_on(&mesh, 10_000, 11), 5));
        let surface = Surface::from_mesh(&mesh).expect("surface");
        let rvd_config = RvdConfig::default();
        let config = ConformationConfig::default();
        group.bench_function(format!("{name}/check+fix"), |b| {
            b.iter(|| conform(&surface, &seeds, &rvd_config, &config).expect("conform"))
        });
        let fixed = conform(&surface, &seeds, &rvd_config, &config).expect("conform");
        group.bench_function(format!("{name}/dual"), |b| {
            b.iter(|| dual_surface(&fixed.combinatorics, &fixed.seeds, &|p| p).expect("dual"))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
