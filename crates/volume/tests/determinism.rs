//! Same input, same bits, on 1 and 2 threads: local volumes (with walls closed around faces)
//! and the whole optimisation.

mod common;

use common::*;
use glam::DVec3;
use meniscus_volume::{VolumeConfig, local_volumes, optimise_volume};

fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    // Enough triangles for several blocks of the kernel, and seeds off the surfaces so that
    // walls need the face walk.
    let s_adv = sphere(1.0, 30);
    let s_new = perturbed(&sphere(1.0, 10), 0.01, 41);
    let seeds = jittered(s_new.positions(), 0.05, 42);
    let run = || {
        let local = local_volumes(&s_new, &s_adv, &seeds).unwrap();
        let config = VolumeConfig {
            target_volume: Some(s_adv.signed_volume()),
            ..VolumeConfig::default()
        };
        let (mesh, report) = optimise_volume(&s_new, &s_adv, &seeds, &config).unwrap();
        (local, mesh, report)
    };
    let (a_local, a_mesh, a_report) = in_pool(1, run);
    let (b_local, b_mesh, b_report) = in_pool(2, run);
    assert!(a_local.closings.around_face > 0, "{:?}", a_local.closings);
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a_local.volumes), bits(&b_local.volumes));
    assert_eq!(a_local.closings, b_local.closings);
    let positions = |m: &meniscus_mesh::TriMesh| {
        m.positions()
            .iter()
            .flat_map(|p: &DVec3| p.to_array())
            .map(f64::to_bits)
            .collect::<Vec<_>>()
    };
    assert_eq!(positions(&a_mesh), positions(&b_mesh));
    assert_eq!(a_report.after, b_report.after);
    assert_eq!(
        a_report.global.as_ref().map(|g| g.offset.to_bits()),
        b_report.global.as_ref().map(|g| g.offset.to_bits())
    );
}
