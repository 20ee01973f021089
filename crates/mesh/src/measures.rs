//! Global measures of a surface: connected components, Euler characteristic, genus, volume and
//! area, per component and in total.
//!
//! Components are the classes of triangles connected through shared edges ([`Components`]).
//! On a vertex-manifold surface (which [`Adjacency`] guarantees) every referenced vertex
//! belongs to exactly one of them. For each component [`ComponentMeasures`] holds
//! `χ = V − E + F` and the genus `g = (2 − χ − b) / 2`, with `b` the number of boundary loops:
//! for a closed component `g = (2 − χ) / 2`. The formula is exact for the connected,
//! orientable surfaces an [`Adjacency`] describes.
//!
//! Sums run over triangles in increasing index order, so every figure is deterministic; the
//! volume of a single-component mesh equals [`TriMesh::signed_volume`] bit for bit.

use serde::Serialize;

use crate::adjacency::Adjacency;
use crate::trimesh::triangle_area;
use crate::{MeshError, TriMesh};

/// The connected components of a mesh's triangles (through shared edges), numbered in the
/// order of their smallest triangle index.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Components {
    triangle_labels: Vec<u32>,
    vertex_labels: Vec<u32>,
    triangle_offsets: Vec<u32>,
    triangles: Vec<u32>,
    vertex_offsets: Vec<u32>,
    vertices: Vec<u32>,
}

impl Components {
    /// The label of an unreferenced vertex in [`Components::vertex_labels`].
    pub const UNREFERENCED: u32 = u32::MAX;

    /// The components of the mesh `adjacency` was built from (a depth-first flood through
    /// [`Adjacency::triangle_neighbors`]).
    pub fn new(adjacency: &Adjacency) -> Self {
        let none = Adjacency::NONE;
        let neighbors = adjacency.triangle_neighbors();
        let mut triangle_labels = vec![none; neighbors.len()];
        let mut count = 0u32;
        let mut stack = Vec::new();
        for seed in 0..neighbors.len() {
            if triangle_labels[seed] != none {
                continue;
            }
            triangle_labels[seed] = count;
            stack.push(seed as u32);
            while let Some(t) = stack.pop() {
                for &n in &neighbors[t as usize] {
                    if n != none && triangle_labels[n as usize] == none {
                        triangle_labels[n as usize] = count;
                        stack.push(n);
                    }
                }
            }
            count += 1;
        }
        let vertex_labels: Vec<u32> = (0..adjacency.vertex_count())
            .map(|v| {
                adjacency
                    .vertex_triangles(v)
                    .first()
                    .map_or(Self::UNREFERENCED, |&t| triangle_labels[t as usize])
            })
            .collect();
        let (triangle_offsets, triangles) = group_by_label(&triangle_labels, count as usize);
        let (vertex_offsets, vertices) = group_by_label(&vertex_labels, count as usize);
        Self {
            triangle_labels,
            vertex_labels,
            triangle_offsets,
            triangles,
            vertex_offsets,
            vertices,
        }
    }

    /// Number of components.
    pub fn count(&self) -> usize {
        self.triangle_offsets.len() - 1
    }

    /// The component of each triangle.
    pub fn triangle_labels(&self) -> &[u32] {
        &self.triangle_labels
    }

    /// The component of each vertex ([`Components::UNREFERENCED`] for a vertex no triangle
    /// uses).
    pub fn vertex_labels(&self) -> &[u32] {
        &self.vertex_labels
    }

    /// The triangles of component `c`, in increasing order.
    pub fn triangles(&self, c: usize) -> &[u32] {
        &self.triangles[self.triangle_offsets[c] as usize..self.triangle_offsets[c + 1] as usize]
    }

    /// The vertices of component `c`, in increasing order.
    pub fn vertices(&self, c: usize) -> &[u32] {
        &self.vertices[self.vertex_offsets[c] as usize..self.vertex_offsets[c + 1] as usize]
    }
}

/// Counting sort of indices by label: CSR offsets and the indices of each label in increasing
/// order. Labels `>= count` (unreferenced vertices) are left out.
fn group_by_label(labels: &[u32], count: usize) -> (Vec<u32>, Vec<u32>) {
    let mut offsets = vec![0u32; count + 1];
    for &l in labels {
        if (l as usize) < count {
            offsets[l as usize + 1] += 1;
        }
    }
    for c in 0..count {
        offsets[c + 1] += offsets[c];
    }
    let mut fill = offsets[..count].to_vec();
    let mut members = vec![0u32; offsets[count] as usize];
    for (i, &l) in labels.iter().enumerate() {
        if (l as usize) < count {
            members[fill[l as usize] as usize] = i as u32;
            fill[l as usize] += 1;
        }
    }
    (offsets, members)
}

/// Counts and measures of one connected component.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ComponentMeasures {
    /// Number of vertices `V`.
    pub vertex_count: usize,
    /// Number of undirected edges `E`.
    pub edge_count: usize,
    /// Number of triangles `F`.
    pub triangle_count: usize,
    /// Number of edges with a single triangle.
    pub boundary_edge_count: usize,
    /// Number of closed loops the boundary edges form (`b`; 0 for a closed component).
    pub boundary_loop_count: usize,
    /// `χ = V − E + F`.
    pub euler_characteristic: i64,
    /// `g = (2 − χ − b) / 2`: 0 for a sphere or a disc, 1 for a torus.
    pub genus: i64,
    /// `Σ (1/6) a · (b × c)` over the component's triangles (the enclosed volume for a closed
    /// component; origin-dependent for an open one).
    pub signed_volume: f64,
    /// Surface area.
    pub area: f64,
}

impl ComponentMeasures {
    /// True when the component has no boundary edge.
    pub fn is_closed(&self) -> bool {
        self.boundary_edge_count == 0
    }
}

/// The measures of each component of `mesh`, in component order.
///
/// # Panics
///
/// If `adjacency` and `components` were not built from a mesh with `mesh`'s vertex and
/// triangle counts.
pub fn component_measures(
    mesh: &TriMesh,
    adjacency: &Adjacency,
    components: &Components,
) -> Vec<ComponentMeasures> {
    assert_same_mesh(mesh, adjacency);
    assert_eq!(
        components.triangle_labels().len(),
        mesh.triangle_count(),
        "components built from another mesh"
    );
    let count = components.count();
    let labels = components.triangle_labels();
    let mut edge_counts = vec![0usize; count];
    let mut boundary_edge_counts = vec![0usize; count];
    for (e, pair) in adjacency.edge_triangles_raw().iter().enumerate() {
        let t = if pair[0] != Adjacency::NONE {
            pair[0]
        } else {
            pair[1]
        };
        let c = labels[t as usize] as usize;
        edge_counts[c] += 1;
        if adjacency.is_boundary_edge(e) {
            boundary_edge_counts[c] += 1;
        }
    }
    let boundary_loop_counts = boundary_loops_per_component(adjacency, components);
    (0..count)
        .map(|c| {
            let triangles = components.triangles(c);
            let vertex_count = components.vertices(c).len();
            let euler_characteristic =
                vertex_count as i64 - edge_counts[c] as i64 + triangles.len() as i64;
            let genus = (2 - euler_characteristic - boundary_loop_counts[c] as i64) / 2;
            ComponentMeasures {
                vertex_count,
                edge_count: edge_counts[c],
                triangle_count: triangles.len(),
                boundary_edge_count: boundary_edge_counts[c],
                boundary_loop_count: boundary_loop_counts[c],
                euler_characteristic,
                genus,
                signed_volume: triangles
                    .iter()
                    .map(|&t| {
                        let [a, b, c] = mesh.triangle_corners(t as usize);
                        a.dot(b.cross(c))
                    })
                    .sum::<f64>()
                    / 6.0,
                area: triangles
                    .iter()
                    .map(|&t| triangle_area(mesh.triangle_corners(t as usize)))
                    .sum(),
            }
        })
        .collect()
}

/// Counts the boundary loops of each component. On a vertex-manifold surface each boundary
/// vertex has one outgoing boundary edge, to the first vertex of its (open) one-ring, so the
/// boundary edges form disjoint cycles.
fn boundary_loops_per_component(adjacency: &Adjacency, components: &Components) -> Vec<usize> {
    let mut loops = vec![0usize; components.count()];
    let mut visited = vec![false; adjacency.vertex_count()];
    for v in 0..adjacency.vertex_count() {
        if visited[v] || !adjacency.is_boundary_vertex(v) {
            continue;
        }
        loops[components.vertex_labels()[v] as usize] += 1;
        let mut current = v;
        // Bounded by the vertex count, whatever the input.
        for _ in 0..adjacency.vertex_count() {
            visited[current] = true;
            current = adjacency.vertex_neighbors(current)[0] as usize;
            if visited[current] || !adjacency.is_boundary_vertex(current) {
                break;
            }
        }
    }
    loops
}

fn assert_same_mesh(mesh: &TriMesh, adjacency: &Adjacency) {
    assert!(
        adjacency.vertex_count() == mesh.vertex_count()
            && adjacency.triangle_count() == mesh.triangle_count(),
        "adjacency built from another mesh"
    );
}

/// Counts and measures of a whole surface, with the per-component breakdown (for step
/// reports).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SurfaceMeasures {
    /// Number of vertices (including unreferenced ones).
    pub vertex_count: usize,
    /// Number of undirected edges.
    pub edge_count: usize,
    /// Number of triangles.
    pub triangle_count: usize,
    /// Number of edges with a single triangle.
    pub boundary_edge_count: usize,
    /// Number of connected components.
    pub component_count: usize,
    /// `V − E + F` of the whole mesh (unreferenced vertices count 1 each).
    pub euler_characteristic: i64,
    /// Sum of the components' genera.
    pub total_genus: i64,
    /// Sum of the components' signed volumes.
    pub signed_volume: f64,
    /// Total area.
    pub area: f64,
    /// The measures of each component, in component order.
    pub components: Vec<ComponentMeasures>,
}

impl SurfaceMeasures {
    /// The measures of `mesh`, whose connectivity `adjacency` describes.
    ///
    /// # Panics
    ///
    /// If `adjacency` was built from a mesh with other vertex or triangle counts.
    pub fn new(mesh: &TriMesh, adjacency: &Adjacency) -> Self {
        let components = Components::new(adjacency);
        let per_component = component_measures(mesh, adjacency, &components);
        Self {
            vertex_count: mesh.vertex_count(),
            edge_count: adjacency.edge_count(),
            triangle_count: mesh.triangle_count(),
            boundary_edge_count: adjacency.boundary_edge_count(),
            component_count: components.count(),
            euler_characteristic: mesh.vertex_count() as i64 - adjacency.edge_count() as i64
                + mesh.triangle_count() as i64,
            total_genus: per_component.iter().map(|c| c.genus).sum(),
            signed_volume: per_component.iter().map(|c| c.signed_volume).sum(),
            area: per_component.iter().map(|c| c.area).sum(),
            components: per_component,
        }
    }

    /// Builds the adjacency of `mesh`, then its measures; fails where [`Adjacency::try_new`]
    /// does.
    pub fn compute(mesh: &TriMesh) -> Result<Self, MeshError> {
        Ok(Self::new(mesh, &Adjacency::try_new(mesh)?))
    }
}

/// `V − E + F` of the mesh `adjacency` describes (unreferenced vertices count 1 each).
pub fn euler_characteristic(adjacency: &Adjacency) -> i64 {
    adjacency.vertex_count() as i64 - adjacency.edge_count() as i64
        + adjacency.triangle_count() as i64
}
