//! The global identity `Σ_i V_i = V(S_new) − V(S_adv)`, to 1e-12 relative to `V(S_adv)`, on
//! pairs of surfaces with matching and with mismatched cell combinatorics, and its independence
//! of the origin of the cone volumes.

mod common;

use common::*;
use glam::DVec3;
use meniscus_mesh::TriMesh;
use meniscus_volume::{local_volumes, local_volumes_about};

/// Relative tolerance of the identity.
const IDENTITY_TOLERANCE: f64 = 1e-12;

struct Case {
    name: &'static str,
    s_new: TriMesh,
    s_adv: TriMesh,
    seeds: Vec<DVec3>,
    /// Whether the two surfaces' arcs differ somewhere (walls closed around their face).
    mismatched: bool,
}

fn check(case: &Case) {
    let local = local_volumes(&case.s_new, &case.s_adv, &case.seeds).unwrap();
    assert_eq!(local.volumes.len(), case.seeds.len(), "{}", case.name);
    let difference = case.s_new.signed_volume() - case.s_adv.signed_volume();
    assert_eq!(local.volume_difference(), difference, "{}", case.name);
    let error = (local.sum() - difference).abs() / case.s_adv.signed_volume().abs();
    assert!(
        error <= IDENTITY_TOLERANCE,
        "{}: |Σ V_i − ΔV| / V(S_adv) = {error:e} (Σ V_i = {:e}, ΔV = {difference:e}, {:?})",
        case.name,
        local.sum(),
        local.closings
    );
    assert_eq!(
        local.walls > 0,
        case.seeds.len() > 1,
        "{}: walls",
        case.name
    );
    // Every wall closed exactly, and around a face exactly where the arcs do not match.
    assert!(
        local.closings.is_exact() && local.inexact_cells.is_empty(),
        "{}: {:?}",
        case.name,
        local.closings
    );
    assert_eq!(
        local.closings.around_face > 0,
        case.mismatched,
        "{}: {:?}",
        case.name,
        local.closings
    );
    // The identity holds about any origin, the walls cancelling whatever closed them.
    for shift in [DVec3::new(0.7, -0.4, 0.2), DVec3::new(-3.0, 2.0, 5.0)] {
        let about =
            local_volumes_about(&case.s_new, &case.s_adv, &case.seeds, CENTRE + shift).unwrap();
        let error = (about.sum() - difference).abs() / case.s_adv.signed_volume().abs();
        assert!(
            error <= IDENTITY_TOLERANCE,
            "{}: origin shifted by {shift}: relative error {error:e}",
            case.name
        );
    }
}

#[test]
fn sum_of_local_volumes_is_the_volume_difference() {
    let fine = sphere(1.0, 16);
    let coarse = sphere(1.0, 4);
    let torus = ring_torus(0.12);
    let cases = [
        // S_new's vertices are vertices of S_adv; seeds on the sphere: cone cells, arcs match.
        Case {
            name: "icosphere 16 remeshed to icosphere 4",
            seeds: coarse.positions().to_vec(),
            s_new: coarse.clone(),
            s_adv: fine.clone(),
            mismatched: false,
        },
        Case {
            name: "sphere vs a shrunk sphere, jittered seeds",
            s_new: scaled(&sphere(1.0, 10), CENTRE, 0.97),
            s_adv: sphere(1.0, 10),
            seeds: jittered(sphere(1.0, 6).positions(), 0.03, 1),
            mismatched: false,
        },
        Case {
            name: "torus vs a perturbed torus, seeds on every third vertex",
            s_new: perturbed(&torus, 0.01, 2),
            s_adv: torus.clone(),
            seeds: jittered(&every(&torus, 3), 0.01, 3),
            mismatched: true,
        },
        Case {
            name: "coarse sphere vs fine sphere, random seeds in the box",
            s_new: scaled(&sphere(1.0, 5), CENTRE, 0.98),
            s_adv: sphere(1.0, 9),
            seeds: in_box(
                CENTRE - DVec3::splat(1.2),
                CENTRE + DVec3::splat(1.2),
                300,
                4,
            ),
            mismatched: true,
        },
        Case {
            name: "torus vs a perturbed torus, random seeds in the box",
            s_new: perturbed(&torus, 0.02, 5),
            s_adv: torus.clone(),
            seeds: in_box(
                CENTRE - DVec3::splat(1.4),
                CENTRE + DVec3::splat(1.4),
                400,
                6,
            ),
            mismatched: true,
        },
        Case {
            name: "seeds far outside the surfaces",
            s_new: perturbed(&sphere(1.0, 8), 0.02, 7),
            s_adv: sphere(1.0, 12),
            seeds: on_sphere(CENTRE, 4.0, 60, 8),
            mismatched: false,
        },
        Case {
            name: "a single seed",
            s_new: coarse.clone(),
            s_adv: fine.clone(),
            seeds: vec![CENTRE + DVec3::X],
            mismatched: false,
        },
    ];
    for case in &cases {
        check(case);
    }
}
