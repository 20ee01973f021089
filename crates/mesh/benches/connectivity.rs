//! Cost of the per-step connectivity work on geodesic spheres of 20,480 and 327,680
//! triangles: building the adjacency (fresh, and rebuilt in place), full validation, components and measures, and the
//! quality report (with a ready adjacency, and from the triangles alone).
//!
//! `cargo bench -p meniscus-mesh --bench connectivity`

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use glam::DVec3;
use meniscus_mesh::generators::icosphere;
use meniscus_mesh::{Adjacency, Openness, QualityReport, SurfaceMeasures};

fn connectivity(c: &mut Criterion) {
    let mut group = c.benchmark_group("connectivity");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(3));
    for frequency in [32u32, 128] {
        let mesh = icosphere(DVec3::ZERO, 1.0, frequency);
        let triangles = mesh.triangle_count();
        let adjacency = Adjacency::try_new(&mesh).expect("valid sphere");
        group.bench_with_input(BenchmarkId::new("adjacency", triangles), &mesh, |b, m| {
            b.iter(|| Adjacency::try_new(black_box(m)))
        });
        let mut reused = adjacency.clone();
        group.bench_with_input(
            BenchmarkId::new("adjacency_rebuild", triangles),
            &mesh,
            |b, m| b.iter(|| reused.rebuild(black_box(m))),
        );
        group.bench_with_input(BenchmarkId::new("validate", triangles), &mesh, |b, m| {
            b.iter(|| black_box(m).validate(Openness::Closed))
        });
        group.bench_with_input(
            BenchmarkId::new("surface_measures", triangles),
            &mesh,
            |b, m| b.iter(|| SurfaceMeasures::new(black_box(m), &adjacency)),
        );
        group.bench_with_input(
            BenchmarkId::new("quality_with_adjacency", triangles),
            &mesh,
            |b, m| b.iter(|| QualityReport::with_adjacency(black_box(m), &adjacency)),
        );
        group.bench_with_input(BenchmarkId::new("quality_of", triangles), &mesh, |b, m| {
            b.iter(|| QualityReport::of(black_box(m)))
        });
    }
    group.finish();
}

criterion_group!(benches, connectivity);
criterion_main!(benches);
