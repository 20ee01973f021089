//! The lifting scale of an anisotropic CVT, capped where the surface bends sharply.
//!
//! The 6-D lifting `(x, s·n)` stretches a bend of curvature `κ` by `√(1 + s²κ²)` across.
//! Where `s·κ` reaches several units (near the rim of the Enright sheet, where the normal
//! turned by 0.1–0.3 rad over one to three thousandths and `s` was 0.04 of a box diagonal near
//! 1: `s·κ` from about 1 to 10) the restricted Voronoi cells break into pieces faster than the
//! ball-property repair can insert seeds: the violations doubled with each repair round, and
//! half the steps from 107 to 191 fell back to an isotropic remeshing. Capping `s·κ` per
//! vertex keeps the lifting where it helps (long cells along gentle bends) and makes it
//! nearly isotropic at sharp ones.

use meniscus_mesh::TriMesh;

/// The lifting scale of every vertex of `mesh` for a global scale `scale` (finite, at least
/// 0) capped at `max_scaled_curvature / κ_v` (positive): `κ_v` is the largest rate
/// `|n_u − n_v| / |x_u − x_v|` at which the unit vertex normal turns along an edge of `v`
/// (zero-length edges skipped), and the capped value is then lowered to the smallest over
/// `v` and its edge neighbours, so that a sharp vertex also caps the triangles around it. Any
/// triangle soup works (edges are read from the triangles). Every value is in `[0, scale]`.
pub fn capped_lift_scales(mesh: &TriMesh, scale: f64, max_scaled_curvature: f64) -> Vec<f64> {
    let positions = mesh.positions();
    let normals = mesh.vertex_normals();
    let edges = || {
        mesh.triangles()
            .iter()
            .flat_map(|&[a, b, c]| [(a, b), (b, c), (c, a)])
            .map(|(a, b)| (a as usize, b as usize))
            .filter(|&(a, b)| a < positions.len() && b < positions.len())
    };
    let mut turn_rate = vec![0.0f64; positions.len()];
    for (a, b) in edges() {
        let length = positions[a].distance(positions[b]);
        if length > 0.0 {
            let rate = normals[a].distance(normals[b]) / length;
            turn_rate[a] = turn_rate[a].max(rate);
            turn_rate[b] = turn_rate[b].max(rate);
        }
    }
    let own: Vec<f64> = turn_rate
        .iter()
        .map(|&k| {
            if scale * k > max_scaled_curvature {
                max_scaled_curvature / k
            } else {
                scale
            }
        })
        .collect();
    let mut capped = own.clone();
    for (a, b) in edges() {
        capped[a] = capped[a].min(own[b]);
        capped[b] = capped[b].min(own[a]);
    }
    capped
}
