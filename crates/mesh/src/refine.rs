//! Refinement by edge splitting: a mutating filter that leaves the geometry as it is.
//!
//! [`split_long_edges`] halves every edge longer than a bound at its midpoint, and the
//! triangles on either side with it, until none is left. A midpoint lies on its edge, so the
//! surface is the same point set: no triangle moves, none can start to intersect another, and
//! the connectivity stays closed, oriented and manifold. It is for surfaces a flow has
//! stretched and that are advected further as they are: the new vertices follow the flow, so
//! the piecewise-linear surface keeps the resolution the bound asks for.

use crate::filter::FilterError;
use crate::{Adjacency, MeshError, TriMesh};

/// Passes at most: each halves the longest edges, so this bounds the ratio of the longest
/// edge to the bound by `2^MAX_PASSES`.
const MAX_PASSES: usize = 64;

/// What [`split_long_edges`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SplitReport {
    /// Edges split (each adds one vertex and two triangles on a closed surface).
    pub splits: usize,
    /// Passes over the edges (the last finds none left to split, or the limit is reached).
    pub passes: usize,
}

/// `mesh` with every edge longer than `max_length` split at its midpoint, repeatedly, until
/// every edge is at most `max_length` long (or after [`MAX_PASSES`] passes, each halving the
/// longest edges). Within a pass the edges are split longest first, each only if neither of
/// its triangles was split already in the pass; ties go to the smaller edge index, so the
/// result depends on the input alone. Fails when `max_length` is not a positive finite number
/// or when `mesh` has no edge adjacency (a non-manifold edge, [`Adjacency::try_new`]).
pub fn split_long_edges(
    mesh: &TriMesh,
    max_length: f64,
) -> Result<(TriMesh, SplitReport), FilterError> {
    if !(max_length.is_finite() && max_length > 0.0) {
        return Err(FilterError::InvalidMaxLength { value: max_length });
    }
    let (mut positions, mut triangles) = mesh.clone().into_parts();
    let mut report = SplitReport::default();
    let max2 = max_length * max_length;
    while report.passes < MAX_PASSES {
        report.passes += 1;
        let current = TriMesh::new_unchecked(positions, triangles);
        let adjacency = Adjacency::try_new(&current)?;
        (positions, triangles) = current.into_parts();
        let mut long: Vec<(f64, usize)> = adjacency
            .edges()
            .iter()
            .enumerate()
            .filter_map(|(e, &[a, b])| {
                let l2 = positions[a as usize].distance_squared(positions[b as usize]);
                (l2 > max2).then_some((l2, e))
            })
            .collect();
        if long.is_empty() {
            break;
        }
        long.sort_by(|x, y| y.0.total_cmp(&x.0).then(x.1.cmp(&y.1)));
        let mut touched = vec![false; triangles.len()];
        for &(_, e) in &long {
            let sides = adjacency.edge_triangles(e);
            if sides.iter().flatten().any(|&t| touched[t as usize]) {
                continue;
            }
            let [a, b] = adjacency.edges()[e];
            let m = u32::try_from(positions.len()).map_err(|_| MeshError::TooManyVertices {
                count: positions.len() + 1,
            })?;
            positions.push(0.5 * (positions[a as usize] + positions[b as usize]));
            for t in sides.into_iter().flatten() {
                touched[t as usize] = true;
                let tri = triangles[t as usize];
                // Rotate so that the split edge is the triangle's first, in its own direction.
                let Some(k) = (0..3).find(|&k| {
                    let (p, q) = (tri[k], tri[(k + 1) % 3]);
                    (p == a && q == b) || (p == b && q == a)
                }) else {
                    // The adjacency's triangles hold their edges: not reached.
                    continue;
                };
                let (p, q, r) = (tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]);
                triangles[t as usize] = [p, m, r];
                triangles.push([m, q, r]);
            }
            report.splits += 1;
        }
    }
    Ok((TriMesh::new_unchecked(positions, triangles), report))
}
