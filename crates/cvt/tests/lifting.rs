//! The capped lifting of an anisotropic CVT: per-vertex scales against their definition on
//! shapes whose curvature is known, and the domain built on them.

mod common;

use common::shape;
use glam::DVec3;
use meniscus_cvt::{CvtDomain, capped_lift_scales};
use meniscus_mesh::generators::icosphere;

/// On a sphere of radius `R` the unit normals are nearly radial, so the normal turns at
/// about `1/R` along every edge: a cap `c` with `s·(1/R)` above it gives every vertex
/// about `c·R`; a scale below the cap everywhere is left exactly as it is.
#[test]
fn a_sphere_is_capped_at_the_cap_times_its_radius() {
    let radius = 0.5;
    let mesh = icosphere(DVec3::new(0.1, 0.2, 0.3), radius, 12);
    let cap = 1.0;
    let scales = capped_lift_scales(&mesh, 10.0 * radius, cap);
    assert_eq!(scales.len(), mesh.positions().len());
    for (v, &s) in scales.iter().enumerate() {
        assert!(
            (s / (cap * radius) - 1.0).abs() < 0.05,
            "vertex {v}: {s} against {}",
            cap * radius
        );
    }
    let gentle = 0.5 * cap * radius;
    assert!(
        capped_lift_scales(&mesh, gentle, cap)
            .iter()
            .all(|&s| s == gentle)
    );
}

/// On a bumpy noisy blob every scale lies in `[0, s]`, some capped and some not.
#[test]
fn scales_stay_within_the_global_scale() {
    let mesh = shape("blob");
    let s = 0.5;
    let scales = capped_lift_scales(&mesh, s, 1.0);
    assert!(scales.iter().all(|&x| (0.0..=s).contains(&x)));
    assert!(scales.iter().any(|&x| x < s), "the blob bends somewhere");
    assert!(scales.contains(&s), "and is gentle somewhere");
}

/// A seed placed on a mesh vertex lands on that vertex of the lifted surface (the seed's
/// scale is the blend of its corners', the lifted surface the mesh lifted with them), and a
/// domain without a cap is the uncapped one.
#[test]
fn seeds_are_lifted_onto_the_capped_surface() {
    let mesh = shape("blob");
    let (lo, hi) = mesh.bounding_box().expect("box");
    let s = 0.3 * (hi - lo).length();
    let domain = CvtDomain::anisotropic_capped(&mesh, s, Some(1.0)).expect("domain");
    let points = domain.surface().points();
    for v in (0..mesh.positions().len()).step_by(7) {
        let (lifted, _) = domain.place(mesh.positions()[v], None).expect("placed");
        let d2: f64 = (0..6).map(|k| (lifted[k] - points[v][k]).powi(2)).sum();
        assert!(
            d2.sqrt() < 1e-12 * s,
            "vertex {v}: {lifted:?} against {:?}",
            points[v]
        );
    }
    let plain = CvtDomain::anisotropic(&mesh, s).expect("domain");
    let uncapped = CvtDomain::anisotropic_capped(&mesh, s, None).expect("domain");
    assert_eq!(plain.surface().points(), uncapped.surface().points());
    assert!(CvtDomain::anisotropic_capped(&mesh, s, Some(0.0)).is_err());
    assert!(CvtDomain::anisotropic_capped(&mesh, s, Some(f64::INFINITY)).is_err());
}
