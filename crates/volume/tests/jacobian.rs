//! The Jacobian of the local volumes against central finite differences, and its column
//! sums against the exact gradient of the enclosed volume.

mod common;

use common::*;
use glam::DVec3;
use meniscus_mesh::TriMesh;
use meniscus_volume::{local_volumes_about, local_volumes_with_jacobian};

struct Case {
    name: &'static str,
    s_new: TriMesh,
    s_adv: TriMesh,
    seeds: Vec<DVec3>,
    /// Vertices whose columns are checked by finite differences.
    vertex_step: usize,
}

/// Finite-difference step, relative to the mean edge length.
const RELATIVE_STEP: f64 = 1e-5;

fn check(case: &Case) {
    let normals = case.s_new.vertex_normals();
    let (local, jacobian) =
        local_volumes_with_jacobian(&case.s_new, &case.s_adv, &case.seeds, &normals).unwrap();
    assert!(local.closings.is_exact(), "{}", case.name);
    assert_eq!(jacobian.row_count(), case.seeds.len());
    assert_eq!(jacobian.column_count(), case.s_new.vertex_count());
    let origin = local.origin;
    let h = RELATIVE_STEP * case.s_new.mean_edge_length();
    let moved = |k: usize, d: f64| {
        let mut m = case.s_new.clone();
        m.positions_mut()[k] += d * normals[k];
        local_volumes_about(&m, &case.s_adv, &case.seeds, origin).unwrap()
    };
    // Column sums: the whole volume's derivative, n_k · ∂V/∂x_k = n_k · Σ (1/6) x_b × x_c.
    let mut gradient = vec![DVec3::ZERO; case.s_new.vertex_count()];
    for &[a, b, c] in case.s_new.triangles() {
        let p = case.s_new.positions();
        let (pa, pb, pc) = (
            p[a as usize] - origin,
            p[b as usize] - origin,
            p[c as usize] - origin,
        );
        gradient[a as usize] += pb.cross(pc) / 6.0;
        gradient[b as usize] += pc.cross(pa) / 6.0;
        gradient[c as usize] += pa.cross(pb) / 6.0;
    }
    let mut column_sums = vec![0.0; case.s_new.vertex_count()];
    for i in 0..jacobian.row_count() {
        for (k, v) in jacobian.row(i) {
            column_sums[k as usize] += v;
        }
    }
    for (k, sum) in column_sums.iter().enumerate() {
        let exact = normals[k].dot(gradient[k]);
        assert!(
            (sum - exact).abs() <= 1e-12 * exact.abs(),
            "{}: column {k} sums to {sum:e}, dV/dd = {exact:e}",
            case.name
        );
    }
    for k in (0..case.s_new.vertex_count()).step_by(case.vertex_step) {
        let plus = moved(k, h);
        let minus = moved(k, -h);
        let scale = column_sums[k].abs();
        for i in 0..case.seeds.len() {
            let fd = (plus.volumes[i] - minus.volumes[i]) / (2.0 * h);
            let j = jacobian.get(i, k);
            assert!(
                (fd - j).abs() <= 1e-7 * scale,
                "{}: ∂V_{i}/∂d_{k}: Jacobian {j:e}, finite difference {fd:e}",
                case.name
            );
        }
    }
}

#[test]
fn jacobian_matches_finite_differences() {
    let torus = ring_torus(0.15);
    let cases = [
        Case {
            name: "perturbed coarse sphere, seeds near its vertices",
            s_new: perturbed(&sphere(1.0, 6), 0.01, 31),
            s_adv: sphere(1.0, 12),
            seeds: jittered(sphere(1.0, 6).positions(), 0.01, 32),
            vertex_step: 23,
        },
        Case {
            name: "perturbed torus, random seeds (mismatched arcs)",
            s_new: perturbed(&torus, 0.02, 33),
            s_adv: torus.clone(),
            seeds: in_box(
                CENTRE - DVec3::splat(1.4),
                CENTRE + DVec3::splat(1.4),
                200,
                34,
            ),
            vertex_step: 29,
        },
    ];
    for case in &cases {
        check(case);
    }
}
