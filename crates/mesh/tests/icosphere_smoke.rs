//! The geodesic sphere is a valid closed mesh with the advertised counts.

use glam::DVec3;
use meniscus_mesh::{TriMesh, generators::icosphere};

#[test]
fn icosphere_counts_and_validity() {
    for f in [1u32, 2, 3, 7, 18] {
        let m = icosphere(DVec3::new(0.35, 0.35, 0.35), 0.15, f);
        assert_eq!(m.vertex_count(), (10 * f * f + 2) as usize);
        assert_eq!(m.triangle_count(), (20 * f * f) as usize);
        let (p, t) = m.clone().into_parts();
        TriMesh::try_new(p, t).expect("valid closed mesh");
        assert!(m.signed_volume() > 0.0);
    }
}
