//! Prints the counts, mean edge and quality of Enright's initial sphere as `meniscus` meshes
//! it: `icosphere_with_edge((0.35, 0.35, 0.35), 0.15, 0.010)` (El Topo's initial mesh has 3292
//! vertices and a mean edge of 0.00999).
//!
//! Run with `cargo run --release -p meniscus-mesh --example enright_sphere`.

#![allow(clippy::print_stdout)]

use glam::DVec3;
use meniscus_mesh::generators::icosphere_with_edge;
use meniscus_mesh::{Adjacency, QualityReport, SurfaceMeasures};

fn main() {
    let (center, radius, target_edge) = (DVec3::splat(0.35), 0.15, 0.010);
    let sphere = icosphere_with_edge(center, radius, target_edge);
    let adjacency = match Adjacency::try_new(&sphere) {
        Ok(adjacency) => adjacency,
        Err(error) => {
            println!("invalid sphere: {error}");
            return;
        }
    };
    let measures = SurfaceMeasures::new(&sphere, &adjacency);
    let quality = QualityReport::with_adjacency(&sphere, &adjacency);
    let exact_volume = 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3);
    println!(
        "vertices {}, triangles {}, edges {}",
        sphere.vertex_count(),
        sphere.triangle_count(),
        adjacency.edge_count()
    );
    println!(
        "mean edge {:.6} (each edge once; TriMesh::mean_edge_length {:.6})",
        quality.mean_edge_length,
        sphere.mean_edge_length()
    );
    println!(
        "volume {:.9} (exact ball {:.9}, relative {:+.4e})",
        measures.signed_volume,
        exact_volume,
        measures.signed_volume / exact_volume - 1.0
    );
    println!(
        "min angle {:.2} deg, mean radius ratio {:.4}, mean Q {:.4}, valence 6: {:.1} %",
        quality.min_angle_deg,
        quality.mean_radius_ratio,
        quality.mean_frey_borouchaki,
        quality.percent_valence_6
    );
}
