//! Time per call on the Enright sphere (radius 0.15, `S_new` the frequency-18 icosphere with
//! mean edge 0.010 and 3,242 vertices, its vertices lying on `S_adv`): `local_volumes` and
//! `optimise_volume` against `S_adv` at frequency 72 (the figure of the issue) and at
//! frequency 18 rotated (a remeshing step's proportions: both surfaces alike in size).
//! `cargo bench -p meniscus-volume`.

use criterion::{Criterion, criterion_group, criterion_main};
use glam::{DQuat, DVec3};
use meniscus_mesh::TriMesh;
use meniscus_mesh::generators::icosphere;
use meniscus_volume::{VolumeConfig, local_volumes, optimise_volume};

fn rotated(mesh: &TriMesh, centre: DVec3, angle: f64) -> TriMesh {
    let q = DQuat::from_axis_angle(DVec3::new(1.0, 2.0, 3.0).normalize(), angle);
    let mut out = mesh.clone();
    for p in out.positions_mut() {
        *p = centre + q * (*p - centre);
    }
    out
}

fn bench(c: &mut Criterion) {
    let centre = DVec3::splat(0.35);
    let s_new = icosphere(centre, 0.15, 18);
    let seeds = s_new.positions().to_vec();
    let cases = [
        ("adv 72", icosphere(centre, 0.15, 72)),
        ("adv 18 rotated", rotated(&s_new, centre, 0.01)),
    ];
    let config = VolumeConfig::default();
    let mut group = c.benchmark_group("volume");
    group.sample_size(10);
    for (name, s_adv) in &cases {
        group.bench_function(format!("local_volumes, {name}"), |b| {
            b.iter(|| local_volumes(&s_new, s_adv, &seeds).unwrap())
        });
        group.bench_function(format!("optimise_volume, {name}"), |b| {
            b.iter(|| optimise_volume(&s_new, s_adv, &seeds, &config).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
