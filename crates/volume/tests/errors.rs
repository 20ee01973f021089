//! Every error names what is wrong.

mod common;

use common::*;
use glam::DVec3;
use meniscus_mesh::TriMesh;
use meniscus_rvd::RvdError;
use meniscus_volume::{
    SurfaceRole, VolumeConfig, VolumeError, local_volumes, local_volumes_about,
    local_volumes_with_jacobian, optimise_volume,
};

fn check(name: &str, result: Result<(), VolumeError>, expected: VolumeError) {
    match result {
        Err(e) => {
            assert_eq!(e, expected, "{name}");
            assert!(!e.to_string().is_empty(), "{name}");
        }
        Ok(()) => panic!("{name}: accepted"),
    }
}

#[test]
fn bad_inputs_are_named() {
    let good = sphere(1.0, 2);
    let seeds = good.positions().to_vec();
    let mut nan_vertex = good.clone();
    nan_vertex.positions_mut()[5].y = f64::NAN;
    let bad_index = TriMesh::new_unchecked(good.positions().to_vec(), vec![[0, 1, 2], [0, 2, 99]]);
    let empty = TriMesh::new_unchecked(good.positions().to_vec(), vec![]);
    let mut nan_seeds = seeds.clone();
    nan_seeds[3].z = f64::INFINITY;
    let mut far_seeds = seeds.clone();
    far_seeds[4].x = 1e31;
    let local = |a: &TriMesh, b: &TriMesh, s: &[DVec3]| local_volumes(a, b, s).map(|_| ());
    let optimise = |a: &TriMesh, b: &TriMesh, s: &[DVec3]| {
        optimise_volume(a, b, s, &VolumeConfig::default()).map(|_| ())
    };
    let cases: Vec<(&str, Result<(), VolumeError>, VolumeError)> = vec![
        ("no seeds", local(&good, &good, &[]), VolumeError::NoSeeds),
        (
            "non-finite seed",
            local(&good, &good, &nan_seeds),
            VolumeError::NonFiniteSeed { seed: 3 },
        ),
        (
            "empty S_new",
            local(&empty, &good, &seeds),
            VolumeError::EmptySurface {
                surface: SurfaceRole::New,
            },
        ),
        (
            "non-finite vertex of S_adv",
            optimise(&good, &nan_vertex, &seeds),
            VolumeError::NonFiniteVertex {
                surface: SurfaceRole::Advected,
                vertex: 5,
            },
        ),
        (
            "missing vertex in S_new",
            optimise(&bad_index, &good, &seeds),
            VolumeError::BadTriangle {
                surface: SurfaceRole::New,
                triangle: 1,
                vertex: 99,
            },
        ),
        (
            "seed out of the kernel's range",
            local(&good, &good, &far_seeds),
            VolumeError::Rvd {
                surface: SurfaceRole::Advected,
                source: RvdError::SeedOutOfRange { seed: 4 },
            },
        ),
        (
            "non-finite origin",
            local_volumes_about(&good, &good, &seeds, DVec3::NAN).map(|_| ()),
            VolumeError::NonFiniteOrigin,
        ),
        (
            "one direction per vertex",
            local_volumes_with_jacobian(&good, &good, &seeds, &[DVec3::X; 3]).map(|_| ()),
            VolumeError::LengthMismatch {
                what: "directions (one per vertex of S_new)",
                expected: good.vertex_count(),
                found: 3,
            },
        ),
    ];
    for (name, result, expected) in cases {
        check(name, result, expected);
    }
}

#[test]
fn identical_surfaces_have_zero_local_volumes() {
    let s = ring_torus(0.1);
    let seeds = jittered(&every(&s, 2), 0.02, 51);
    let local = local_volumes(&s, &s, &seeds).unwrap();
    for (i, v) in local.volumes.iter().enumerate() {
        assert_eq!(*v, 0.0, "cell {i}");
    }
    let (mesh, report) = optimise_volume(&s, &s, &seeds, &VolumeConfig::default()).unwrap();
    assert_eq!(mesh, s);
    assert_eq!(report.after.sum_of_squares, 0.0);
}
