//! The surface an RVD is restricted to, in dimension `D` (3, or 6 for the lifted anisotropic
//! space), and the helpers that lift a 3-D mesh and its seeds to `(x, s·n)`.

use glam::DVec3;
use meniscus_mesh::TriMesh;

use crate::{MAX_COORDINATE, Point, RvdError};

/// A triangle soup in `R^D`, prepared once for many diagrams (the surface of an RCVT does not
/// change while its seeds move, so build this once per optimisation, not once per pass).
///
/// No topological assumption: triangles may be degenerate, repeated, open or non-manifold.
/// Connectivity, where the kernel reports it (cell components, arcs), is by shared vertex
/// indices, so two triangles touching only through duplicated vertices are not neighbours.
#[derive(Clone, Debug)]
pub struct Surface<const D: usize> {
    points: Vec<Point<D>>,
    triangles: Vec<[u32; 3]>,
    /// Per triangle: its area in `R^D`.
    areas: Vec<f64>,
}

impl<const D: usize> Surface<D> {
    /// A surface from points in `R^D` and index triangles. Fails on a non-finite coordinate or
    /// one beyond [`MAX_COORDINATE`] ([`RvdError::BadVertex`]) and on an index out of range
    /// ([`RvdError::BadTriangle`]).
    pub fn try_new(points: Vec<Point<D>>, triangles: Vec<[u32; 3]>) -> Result<Self, RvdError> {
        if let Some(vertex) = points
            .iter()
            .position(|p| p.iter().any(|c| !c.is_finite() || c.abs() > MAX_COORDINATE))
        {
            return Err(RvdError::BadVertex { vertex });
        }
        for (triangle, tri) in triangles.iter().enumerate() {
            if let Some(&vertex) = tri.iter().find(|&&v| v as usize >= points.len()) {
                return Err(RvdError::BadTriangle { triangle, vertex });
            }
        }
        let areas = triangles
            .iter()
            .map(|&[a, b, c]| {
                let [a, b, c] = [a, b, c].map(|v| &points[v as usize]);
                simplex_area(a, b, c)
            })
            .collect();
        Ok(Self {
            points,
            triangles,
            areas,
        })
    }

    /// The vertex positions.
    pub fn points(&self) -> &[Point<D>] {
        &self.points
    }

    /// The triangles (vertex index triples, in the input order and orientation).
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// Area of triangle `t` measured in `R^D`.
    pub fn triangle_area(&self, t: usize) -> f64 {
        self.areas[t]
    }

    /// Total area in `R^D`, summed in triangle order. The cell masses of a diagram sum to it
    /// (the partition identity).
    pub fn area(&self) -> f64 {
        self.areas.iter().sum()
    }
}

impl Surface<3> {
    /// The mesh itself (a soup built with [`TriMesh::new_unchecked`] is accepted).
    pub fn from_mesh(mesh: &TriMesh) -> Result<Self, RvdError> {
        let points = mesh.positions().iter().map(|p| p.to_array()).collect();
        Self::try_new(points, mesh.triangles().to_vec())
    }
}

impl Surface<6> {
    /// The mesh lifted to `R^6`: vertex `x` becomes `(x, s·n)` with `n` its area-weighted unit
    /// normal ([`TriMesh::vertex_normals`]) and `s = scale`. With `scale = 0` this is the isotropic
    /// diagram embedded in `R^6`.
    pub fn lifted(mesh: &TriMesh, scale: f64) -> Result<Self, RvdError> {
        if !scale.is_finite() {
            return Err(RvdError::BadConfig { field: "scale" });
        }
        Self::lifted_with_scales(mesh, &vec![scale; mesh.positions().len()])
    }

    /// The mesh lifted with a scale per vertex: vertex `v` becomes `(x_v, s_v·n_v)`, `n_v`
    /// as in [`Surface::lifted`] (which is this with every `s_v` equal). Fails if `scales`
    /// is not one finite value per vertex.
    pub fn lifted_with_scales(mesh: &TriMesh, scales: &[f64]) -> Result<Self, RvdError> {
        if scales.len() != mesh.positions().len() {
            return Err(RvdError::LengthMismatch {
                what: "vertex lift scales",
                expected: mesh.positions().len(),
                found: scales.len(),
            });
        }
        if !scales.iter().all(|s| s.is_finite()) {
            return Err(RvdError::BadConfig { field: "scales" });
        }
        let normals = mesh.vertex_normals();
        let points = mesh
            .positions()
            .iter()
            .zip(&normals)
            .zip(scales)
            .map(|((&x, &n), &s)| lift_point(x, n, s))
            .collect();
        Self::try_new(points, mesh.triangles().to_vec())
    }
}

/// The lifted point `(x, s·n)` of `R^6`.
pub fn lift_point(x: DVec3, normal: DVec3, scale: f64) -> Point<6> {
    let n = normal * scale;
    [x.x, x.y, x.z, n.x, n.y, n.z]
}

/// Lifts seeds given their unit normals (for instance the normal of the surface point each
/// seed was projected on): seed `i` becomes `(x_i, s·n_i)`. Fails if the lengths differ.
pub fn lift_seeds(
    seeds: &[DVec3],
    normals: &[DVec3],
    scale: f64,
) -> Result<Vec<Point<6>>, RvdError> {
    if seeds.len() != normals.len() {
        return Err(RvdError::LengthMismatch {
            what: "seed normals",
            expected: seeds.len(),
            found: normals.len(),
        });
    }
    Ok(seeds
        .iter()
        .zip(normals)
        .map(|(&x, &n)| lift_point(x, n, scale))
        .collect())
}

/// The 3-D part `x` of a point of `R^D` (its first three coordinates).
pub fn spatial_part<const D: usize>(p: &Point<D>) -> DVec3 {
    DVec3::new(p[0], p[1], p[2])
}

/// `‖a − b‖²`, summed in coordinate order. Every squared distance between a surface vertex
/// and a seed that a combinatorial decision depends on is computed by this one function, so
/// the same pair always gives the same bits whichever triangle asks.
#[inline(always)]
pub(crate) fn squared_distance<const D: usize>(a: &Point<D>, b: &Point<D>) -> f64 {
    let mut s = 0.0;
    for k in 0..D {
        let d = a[k] - b[k];
        s += d * d;
    }
    s
}

/// Area of the triangle `abc` in `R^D` by Lagrange's identity (the sum of the squared 2×2
/// minors of its edge vectors), which stays accurate for needles.
fn simplex_area<const D: usize>(a: &Point<D>, b: &Point<D>, c: &Point<D>) -> f64 {
    let mut u = [0.0; D];
    let mut v = [0.0; D];
    for k in 0..D {
        u[k] = b[k] - a[k];
        v[k] = c[k] - a[k];
    }
    let mut s = 0.0;
    for k in 0..D {
        for l in k + 1..D {
            let m = u[k] * v[l] - u[l] * v[k];
            s += m * m;
        }
    }
    0.5 * s.sqrt()
}
