//! The dual surface of a restricted Voronoi diagram: the restricted Delaunay triangulation,
//! one triangle per point where three cells meet (the kernel's dual triangles, already
//! oriented counter-clockwise with the surface), its vertices the seeds (their spatial part in
//! `R^6`) placed by a caller-given projection onto the surface.
//!
//! The result is a closed, oriented, edge- and vertex-manifold [`TriMesh`] checked by
//! [`TriMesh::try_new`], or a [`DualError`] naming the seeds where it is not one. When the
//! diagram has the topological ball property ([`crate::conformation`]) the dual is a closed
//! manifold homeomorphic to the surface (Edelsbrunner & Shah 1997); without it, the error
//! says what broke.
//!
//! Seeds with an empty cell are not vertices: the vertices are the seeds that appear in some
//! dual triangle, numbered in increasing seed order ([`DualSurface::vertex_of_seed`],
//! [`DualSurface::seed_of_vertex`]). Four or more cells never meet at one point in the
//! kernel's diagram: its symbolic perturbation makes every such point several triple points
//! joined by zero-length Voronoi edges, whose dual triangles tile the cospherical polygon (for
//! seeds at the corners of a cube, two triangles per face).

use std::fmt;

use glam::DVec3;
use meniscus_mesh::{MeshError, TriMesh};
use meniscus_rvd::{Combinatorics, Point, spatial_part};

use crate::conformation::seeds_named;

/// Why the dual of a diagram is not a closed, oriented, manifold surface. Seeds are input
/// indices; an edge is given by its two seeds, a triangle by its three.
#[derive(Clone, Debug, PartialEq)]
pub enum DualError {
    /// The combinatorics name seed `seed`, but only `seed_count` seeds were given.
    SeedCountMismatch {
        /// A seed the combinatorics name.
        seed: u32,
        /// Seeds given.
        seed_count: usize,
    },
    /// No three cells meet anywhere (fewer than three non-empty cells, or a cell covering a
    /// whole surface).
    NoTriangles,
    /// The cell of `seed` is not empty but meets no two other cells at a point: the seed
    /// would be missing from the surface (a cell covering a whole surface component, or one
    /// with a single neighbour).
    SeedWithoutTriangle {
        /// The seed.
        seed: u32,
    },
    /// The seeds of a triangle project to collinear or coincident points.
    DegenerateTriangle {
        /// The triangle's seeds, in its orientation.
        seeds: [u32; 3],
    },
    /// Two triple points have the same three seeds (with either orientation).
    RepeatedTriangle {
        /// The triangle's seeds, in the orientation of the second one.
        seeds: [u32; 3],
    },
    /// More than two triangles share the edge between two seeds (two cells sharing several
    /// arcs).
    NonManifoldEdge {
        /// The edge's seeds, smaller first.
        seeds: [u32; 2],
    },
    /// Only one triangle has the edge between two seeds.
    OpenEdge {
        /// The edge's seeds, as the triangle traverses it.
        seeds: [u32; 2],
    },
    /// Two triangles traverse the edge between two seeds in the same direction.
    InconsistentOrientation {
        /// The directed edge's seeds.
        seeds: [u32; 2],
    },
    /// The triangles around a seed form more than one fan (its cell is not a disc).
    NonManifoldVertex {
        /// The seed.
        seed: u32,
    },
    /// The projection put the vertex of seed `seed` at a non-finite position.
    NonFinitePosition {
        /// The seed.
        seed: u32,
    },
    /// Any other reason the mesh check gave (vertex indices are the dual's).
    Mesh(MeshError),
}

impl fmt::Display for DualError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DualError::SeedCountMismatch { seed, seed_count } => write!(
                f,
                "the combinatorics name seed {seed}, but {seed_count} seeds were given"
            ),
            DualError::NoTriangles => write!(f, "no three cells meet: the dual has no triangle"),
            DualError::SeedWithoutTriangle { seed } => {
                write!(f, "seed {seed} has a non-empty cell but no dual triangle")
            }
            DualError::DegenerateTriangle { seeds: [a, b, c] } => {
                write!(f, "dual triangle of seeds ({a}, {b}, {c}) is degenerate")
            }
            DualError::RepeatedTriangle { seeds: [a, b, c] } => write!(
                f,
                "seeds ({a}, {b}, {c}) meet at more than one point: repeated dual triangle"
            ),
            DualError::NonManifoldEdge { seeds: [a, b] } => write!(
                f,
                "non-manifold dual edge at seeds ({a}, {b}): more than two triangles"
            ),
            DualError::OpenEdge { seeds: [a, b] } => {
                write!(f, "dual edge at seeds ({a}, {b}) has a single triangle")
            }
            DualError::InconsistentOrientation { seeds: [a, b] } => write!(
                f,
                "two dual triangles traverse seeds {a} -> {b} in the same direction"
            ),
            DualError::NonManifoldVertex { seed } => {
                write!(f, "the dual triangles around seed {seed} form several fans")
            }
            DualError::NonFinitePosition { seed } => {
                write!(f, "the projection of seed {seed} is not finite")
            }
            DualError::Mesh(e) => write!(f, "dual mesh: {e}"),
        }
    }
}

impl std::error::Error for DualError {}

/// A dual surface with its seed ↔ vertex maps.
#[derive(Clone, Debug)]
pub struct DualSurface {
    mesh: TriMesh,
    vertex_of_seed: Vec<Option<u32>>,
    seed_of_vertex: Vec<u32>,
}

impl DualSurface {
    /// The closed, oriented, manifold mesh.
    pub fn mesh(&self) -> &TriMesh {
        &self.mesh
    }

    /// The mesh, taken out.
    pub fn into_mesh(self) -> TriMesh {
        self.mesh
    }

    /// Per input seed, its vertex (`None` for a seed with an empty cell).
    pub fn vertex_of_seed(&self) -> &[Option<u32>] {
        &self.vertex_of_seed
    }

    /// Per vertex, its seed (increasing).
    pub fn seed_of_vertex(&self) -> &[u32] {
        &self.seed_of_vertex
    }
}

/// The dual surface of the diagram whose combinatorics these are, on `seeds` (the diagram's
/// seeds, in its input order, dimension `D >= 3`), each vertex placed at
/// `project(spatial_part(seed))`. Pass
/// `&|p| p` when the seeds already lie on the surface (Lloyd and L-BFGS seeds, and those
/// [`crate::conform`] inserts, do).
pub fn dual_surface<const D: usize>(
    combinatorics: &Combinatorics<D>,
    seeds: &[Point<D>],
    project: &dyn Fn(DVec3) -> DVec3,
) -> Result<DualSurface, DualError> {
    // The vertices are the first three coordinates: refuse lower dimensions at compile time.
    const {
        assert!(
            D >= 3,
            "the dual surface needs seeds of dimension 3 or more"
        )
    };
    let named = seeds_named(combinatorics);
    let beyond = combinatorics
        .dual_triangles
        .iter()
        .flat_map(|t| t.seeds)
        .chain(named.checked_sub(1).map(|s| s as u32))
        .find(|&s| s as usize >= seeds.len());
    if let Some(seed) = beyond {
        return Err(DualError::SeedCountMismatch {
            seed,
            seed_count: seeds.len(),
        });
    }
    if combinatorics.dual_triangles.is_empty() {
        return Err(DualError::NoTriangles);
    }

    let mut vertex_of_seed: Vec<Option<u32>> = vec![None; seeds.len()];
    for t in &combinatorics.dual_triangles {
        for s in t.seeds {
            vertex_of_seed[s as usize] = Some(0);
        }
    }
    for (seed, vertex) in vertex_of_seed.iter().enumerate().take(named) {
        if vertex.is_none() && !combinatorics.components_of(seed).is_empty() {
            return Err(DualError::SeedWithoutTriangle { seed: seed as u32 });
        }
    }
    let mut seed_of_vertex = Vec::new();
    for (seed, v) in vertex_of_seed.iter_mut().enumerate() {
        if v.is_some() {
            *v = Some(seed_of_vertex.len() as u32);
            seed_of_vertex.push(seed as u32);
        }
    }
    let positions: Vec<DVec3> = seed_of_vertex
        .iter()
        .map(|&s| project(spatial_part(&seeds[s as usize])))
        .collect();
    if let Some(v) = positions.iter().position(|p| !p.is_finite()) {
        return Err(DualError::NonFinitePosition {
            seed: seed_of_vertex[v],
        });
    }
    let vertex = |s: u32| vertex_of_seed[s as usize].unwrap_or(u32::MAX);
    let triangles: Vec<[u32; 3]> = combinatorics
        .dual_triangles
        .iter()
        .map(|t| t.seeds.map(vertex))
        .collect();

    // Connectivity first, named by seeds: the mesh check would report the same problems by
    // vertex index, and some of them (two opposite triangles on the same seeds) only as a
    // consequence.
    check_connectivity(&triangles, &seed_of_vertex)?;
    let to_seeds = |t: usize| triangles[t].map(|v| seed_of_vertex[v as usize]);
    let seed = |v: u32| seed_of_vertex[v as usize];
    match TriMesh::try_new(positions, triangles.clone()) {
        Ok(mesh) => Ok(DualSurface {
            mesh,
            vertex_of_seed,
            seed_of_vertex,
        }),
        Err(e) => Err(match e {
            MeshError::DegenerateTriangle { triangle } => DualError::DegenerateTriangle {
                seeds: to_seeds(triangle),
            },
            MeshError::RepeatedTriangle { triangle, .. } => DualError::RepeatedTriangle {
                seeds: to_seeds(triangle),
            },
            MeshError::NonManifoldEdge { a, b, .. } => DualError::NonManifoldEdge {
                seeds: sorted2([seed(a), seed(b)]),
            },
            MeshError::OpenBoundary { a, b, .. } => DualError::OpenEdge {
                seeds: [seed(a), seed(b)],
            },
            MeshError::InconsistentOrientation { a, b, .. } => DualError::InconsistentOrientation {
                seeds: [seed(a), seed(b)],
            },
            MeshError::NonManifoldVertex { vertex } => DualError::NonManifoldVertex {
                seed: seed(vertex as u32),
            },
            other => DualError::Mesh(other),
        }),
    }
}

/// Edge-level checks in seed terms: repeated triangles (same seed set), edges with more than
/// two triangles, with one, or traversed twice in one direction. Deterministic: the first
/// problem in sorted edge order.
fn check_connectivity(triangles: &[[u32; 3]], seed_of_vertex: &[u32]) -> Result<(), DualError> {
    let seed = |v: u32| seed_of_vertex[v as usize];
    if let Some((_, repeat)) = meniscus_mesh::repeated_triangle(triangles) {
        return Err(DualError::RepeatedTriangle {
            seeds: triangles[repeat].map(seed),
        });
    }
    // Directed edges keyed by the undirected edge: (min, max, forward?).
    let mut edges: Vec<(u32, u32, bool)> = triangles
        .iter()
        .flat_map(|&[a, b, c]| [(a, b), (b, c), (c, a)])
        .map(|(a, b)| (a.min(b), a.max(b), a < b))
        .collect();
    edges.sort_unstable();
    let mut g = 0;
    while g < edges.len() {
        let (a, b, _) = edges[g];
        let mut h = g + 1;
        while h < edges.len() && (edges[h].0, edges[h].1) == (a, b) {
            h += 1;
        }
        let (sa, sb) = (seed(a), seed(b));
        match h - g {
            1 => {
                let seeds = if edges[g].2 { [sa, sb] } else { [sb, sa] };
                return Err(DualError::OpenEdge { seeds });
            }
            2 if edges[g].2 == edges[g + 1].2 => {
                let seeds = if edges[g].2 { [sa, sb] } else { [sb, sa] };
                return Err(DualError::InconsistentOrientation { seeds });
            }
            2 => {}
            _ => {
                return Err(DualError::NonManifoldEdge {
                    seeds: sorted2([sa, sb]),
                });
            }
        }
        g = h;
    }
    Ok(())
}

fn sorted2([a, b]: [u32; 2]) -> [u32; 2] {
    [a.min(b), a.max(b)]
}
