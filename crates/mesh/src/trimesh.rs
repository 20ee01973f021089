//! The `TriMesh` type, its validating constructors and its basic measures.

use glam::DVec3;

use crate::MeshError;
use crate::adjacency::Adjacency;

/// Whether a validating constructor accepts boundary edges.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Openness {
    /// Every edge must have exactly two triangles (a closed surface).
    Closed,
    /// Edges with a single triangle are accepted (a surface with boundary); everything else
    /// (orientation, edge and vertex manifoldness) is still checked.
    AllowBoundary,
}

/// A triangle surface: f64 positions and counter-clockwise (outward-facing) index triangles.
///
/// Built by [`TriMesh::try_new`] it is closed, consistently oriented, edge- and
/// vertex-manifold, with finite coordinates, no degenerate or repeated triangle and no unused
/// vertex. [`TriMesh::new_unchecked`] builds a triangle soup without any of these guarantees
/// (the RVD kernel, for one, accepts soups); algorithms that need the guarantees say so.
#[derive(Clone, Debug, PartialEq)]
pub struct TriMesh {
    positions: Vec<DVec3>,
    triangles: Vec<[u32; 3]>,
}

impl TriMesh {
    /// A triangle is degenerate when twice its area is at most this fraction of the square of
    /// its longest edge (a scale-free test: it does not depend on the mesh's units).
    pub const DEGENERACY_TOLERANCE: f64 = 1e-14;

    /// A closed, oriented, manifold surface, or the first reason it is not one.
    pub fn try_new(positions: Vec<DVec3>, triangles: Vec<[u32; 3]>) -> Result<Self, MeshError> {
        Self::try_new_with(positions, triangles, Openness::Closed)
    }

    /// Like [`TriMesh::try_new`], with the boundary rule chosen by `openness`.
    pub fn try_new_with(
        positions: Vec<DVec3>,
        triangles: Vec<[u32; 3]>,
        openness: Openness,
    ) -> Result<Self, MeshError> {
        validate(&positions, &triangles, openness)?;
        Ok(Self {
            positions,
            triangles,
        })
    }

    /// A triangle soup: no check at all. Indices may be out of range, triangles degenerate,
    /// the surface open or non-manifold. Only use the result with algorithms documented to
    /// accept soups; [`TriMesh::validate`] tells afterwards what the soup violates.
    pub fn new_unchecked(positions: Vec<DVec3>, triangles: Vec<[u32; 3]>) -> Self {
        Self {
            positions,
            triangles,
        }
    }

    /// The disjoint union of `parts`: their vertices and triangles one after the other, the
    /// indices of each part shifted past the vertices before it. If every part passes
    /// [`TriMesh::validate`], so does the union (the parts become its components; nothing
    /// checks that they do not intersect in space). Fails with [`MeshError::TooManyVertices`]
    /// when the vertices exceed the `u32` index range.
    pub fn concatenate<'a>(
        parts: impl IntoIterator<Item = &'a TriMesh>,
    ) -> Result<Self, MeshError> {
        let mut positions = Vec::new();
        let mut triangles = Vec::new();
        for part in parts {
            let offset = positions.len();
            positions.extend_from_slice(&part.positions);
            if positions.len() > u32::MAX as usize {
                return Err(MeshError::TooManyVertices {
                    count: positions.len(),
                });
            }
            let offset = offset as u32;
            // Saturating: an out-of-range index of a soup part stays out of range (or at u32::MAX).
            triangles.extend(
                part.triangles
                    .iter()
                    .map(|t| t.map(|v| v.saturating_add(offset))),
            );
        }
        Ok(Self {
            positions,
            triangles,
        })
    }

    /// Checks this mesh against the rules of [`TriMesh::try_new_with`].
    pub fn validate(&self, openness: Openness) -> Result<(), MeshError> {
        validate(&self.positions, &self.triangles, openness)
    }

    /// The vertex positions.
    pub fn positions(&self) -> &[DVec3] {
        &self.positions
    }

    /// The vertex positions, to be moved in place (advection). Moving vertices keeps every
    /// combinatorial guarantee (closed, oriented, manifold) but may create degenerate or
    /// intersecting triangles: that is for the caller to check.
    pub fn positions_mut(&mut self) -> &mut [DVec3] {
        &mut self.positions
    }

    /// The triangles, as counter-clockwise vertex index triples seen from outside.
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// The three corners of triangle `t`. Panics if `t` or its indices are out of range.
    pub fn triangle_corners(&self, t: usize) -> [DVec3; 3] {
        let [a, b, c] = self.triangles[t];
        [
            self.positions[a as usize],
            self.positions[b as usize],
            self.positions[c as usize],
        ]
    }

    /// Gives back the positions and triangles.
    pub fn into_parts(self) -> (Vec<DVec3>, Vec<[u32; 3]>) {
        (self.positions, self.triangles)
    }

    /// Signed enclosed volume `Σ (1/6) a · (b × c)` (positive for an outward-oriented closed
    /// surface). Summed in triangle order, so the result is deterministic.
    pub fn signed_volume(&self) -> f64 {
        self.triangles
            .iter()
            .map(|&[a, b, c]| {
                let (a, b, c) = (
                    self.positions[a as usize],
                    self.positions[b as usize],
                    self.positions[c as usize],
                );
                a.dot(b.cross(c))
            })
            .sum::<f64>()
            / 6.0
    }

    /// Total surface area.
    pub fn area(&self) -> f64 {
        (0..self.triangles.len())
            .map(|t| triangle_area(self.triangle_corners(t)))
            .sum()
    }

    /// Mean edge length, each undirected edge counted once (for a closed mesh; on a soup an
    /// edge shared by k triangles counts k/2 times).
    pub fn mean_edge_length(&self) -> f64 {
        if self.triangles.is_empty() {
            return 0.0;
        }
        let total: f64 = (0..self.triangles.len())
            .map(|t| {
                let [a, b, c] = self.triangle_corners(t);
                a.distance(b) + b.distance(c) + c.distance(a)
            })
            .sum();
        total / (3 * self.triangles.len()) as f64
    }

    /// Area-weighted unit vertex normals: each vertex gets the normalised sum of
    /// `(b − a) × (c − a)` (twice the area times the unit normal) over its triangles, summed in
    /// triangle order so the result is deterministic. A vertex whose sum vanishes (unused, or
    /// its triangles cancel) gets the zero vector. Triangles with an out-of-range index are
    /// skipped, so soups are accepted.
    pub fn vertex_normals(&self) -> Vec<DVec3> {
        let positions = &self.positions;
        let mut sums = vec![DVec3::ZERO; positions.len()];
        for &[a, b, c] in &self.triangles {
            let (a, b, c) = (a as usize, b as usize, c as usize);
            if a >= positions.len() || b >= positions.len() || c >= positions.len() {
                continue;
            }
            let weighted = (positions[b] - positions[a]).cross(positions[c] - positions[a]);
            sums[a] += weighted;
            sums[b] += weighted;
            sums[c] += weighted;
        }
        sums.into_iter().map(DVec3::normalize_or_zero).collect()
    }

    /// Axis-aligned bounding box `(min, max)` of the vertices; `None` without vertices.
    pub fn bounding_box(&self) -> Option<(DVec3, DVec3)> {
        let first = *self.positions.first()?;
        Some(
            self.positions
                .iter()
                .fold((first, first), |(lo, hi), &p| (lo.min(p), hi.max(p))),
        )
    }
}

/// Area of the triangle with corners `[a, b, c]`.
pub fn triangle_area([a, b, c]: [DVec3; 3]) -> f64 {
    0.5 * (b - a).cross(c - a).length()
}

fn validate(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    openness: Openness,
) -> Result<(), MeshError> {
    if positions.len() > u32::MAX as usize {
        return Err(MeshError::TooManyVertices {
            count: positions.len(),
        });
    }
    if triangles.is_empty() {
        return Err(MeshError::Empty);
    }
    if let Some(vertex) = positions.iter().position(|p| !p.is_finite()) {
        return Err(MeshError::NonFiniteCoordinate { vertex });
    }
    for (t, tri) in triangles.iter().enumerate() {
        if let Some(&vertex) = tri.iter().find(|&&v| v as usize >= positions.len()) {
            return Err(MeshError::IndexOutOfRange {
                triangle: t,
                vertex,
                vertex_count: positions.len(),
            });
        }
        let [a, b, c] = *tri;
        if a == b || b == c || c == a {
            return Err(MeshError::DegenerateTriangle { triangle: t });
        }
        let (pa, pb, pc) = (
            positions[a as usize],
            positions[b as usize],
            positions[c as usize],
        );
        let longest = (pb - pa)
            .length_squared()
            .max((pc - pb).length_squared())
            .max((pa - pc).length_squared());
        if (pb - pa).cross(pc - pa).length() <= TriMesh::DEGENERACY_TOLERANCE * longest {
            return Err(MeshError::DegenerateTriangle { triangle: t });
        }
    }
    if connectivity_is_valid(positions.len(), triangles, openness) {
        return Ok(());
    }
    first_connectivity_error(positions.len(), triangles, openness)
}

/// The fast path: true when the adjacency builds and shows every remaining rule (no repeated
/// triangle, closed if asked, no unreferenced vertex) holds. False when anything is amiss or
/// the adjacency cannot be built; the slow path then finds the canonical first error.
fn connectivity_is_valid(vertex_count: usize, triangles: &[[u32; 3]], openness: Openness) -> bool {
    let mut adjacency = Adjacency::default();
    if adjacency.fill_parts(vertex_count, triangles).is_err() {
        return false;
    }
    if openness == Openness::Closed && !adjacency.is_closed() {
        return false;
    }
    if (0..vertex_count).any(|v| adjacency.vertex_triangles(v).is_empty()) {
        return false;
    }
    // A repeat of the same orientation already broke the adjacency; one of the opposite
    // orientation is the triangle across all three edges.
    !adjacency
        .triangle_neighbors()
        .iter()
        .any(|n| n[0] != Adjacency::NONE && n[0] == n[1] && n[1] == n[2])
}

/// The slow path: the first rule broken in the documented order (repeated triangles, then
/// edges in lexicographic order, then unreferenced vertices, then vertex fans).
fn first_connectivity_error(
    vertex_count: usize,
    triangles: &[[u32; 3]],
    openness: Openness,
) -> Result<(), MeshError> {
    if let Some((first, triangle)) = repeated_triangle(triangles) {
        return Err(MeshError::RepeatedTriangle { first, triangle });
    }
    // Edges: (min, max, triangle, forward) sorted, scanned in groups of equal (min, max).
    let mut edges: Vec<(u32, u32, usize, bool)> = Vec::with_capacity(3 * triangles.len());
    for (t, tri) in triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            edges.push((a.min(b), a.max(b), t, a < b));
        }
    }
    edges.sort_unstable();
    let mut start = 0;
    while start < edges.len() {
        let (a, b) = (edges[start].0, edges[start].1);
        let mut end = start + 1;
        while end < edges.len() && edges[end].0 == a && edges[end].1 == b {
            end += 1;
        }
        let group = &edges[start..end];
        match group.len() {
            1 => {
                if openness == Openness::Closed {
                    let (t, forward) = (group[0].2, group[0].3);
                    let (a, b) = if forward { (a, b) } else { (b, a) };
                    return Err(MeshError::OpenBoundary { a, b, triangle: t });
                }
            }
            2 => {
                if group[0].3 == group[1].3 {
                    let (a, b) = if group[0].3 { (a, b) } else { (b, a) };
                    return Err(MeshError::InconsistentOrientation {
                        a,
                        b,
                        first: group[0].2,
                        second: group[1].2,
                    });
                }
            }
            _ => {
                return Err(MeshError::NonManifoldEdge {
                    a,
                    b,
                    triangles: [group[0].2, group[1].2, group[2].2],
                });
            }
        }
        start = end;
    }
    // Vertex fans: the link of each vertex (edges opposite to it) must be one cycle (closed)
    // or one cycle or path (with boundary).
    let n = vertex_count;
    let mut incident_count = vec![0u32; n + 1];
    for tri in triangles {
        for &v in tri {
            incident_count[v as usize + 1] += 1;
        }
    }
    if let Some(vertex) = (0..n).find(|&v| incident_count[v + 1] == 0) {
        return Err(MeshError::UnreferencedVertex { vertex });
    }
    for v in 0..n {
        incident_count[v + 1] += incident_count[v];
    }
    let offsets = incident_count;
    let mut fill = offsets.clone();
    // link[k] = (from, to): the link edge of one incident triangle, in the triangle's order.
    let mut link = vec![(0u32, 0u32); offsets[n] as usize];
    for tri in triangles {
        for k in 0..3 {
            let v = tri[k] as usize;
            link[fill[v] as usize] = (tri[(k + 1) % 3], tri[(k + 2) % 3]);
            fill[v] += 1;
        }
    }
    for v in 0..n {
        let edges = &mut link[offsets[v] as usize..offsets[v + 1] as usize];
        if !link_is_single_fan(edges) {
            return Err(MeshError::NonManifoldVertex { vertex: v });
        }
    }
    Ok(())
}

/// True when the directed link edges of one vertex chain into a single cycle or path. Assumes
/// edge-manifoldness and consistent orientation (each link vertex starts and ends at most one
/// edge).
fn link_is_single_fan(edges: &mut [(u32, u32)]) -> bool {
    edges.sort_unstable();
    let next = |from: u32, edges: &[(u32, u32)]| -> Option<u32> {
        edges
            .binary_search_by_key(&from, |e| e.0)
            .ok()
            .map(|i| edges[i].1)
    };
    // Start at a link vertex with no incoming edge (path), or anywhere (cycle).
    let start = edges
        .iter()
        .map(|e| e.0)
        .find(|&from| !edges.iter().any(|e| e.1 == from))
        .unwrap_or(edges[0].0);
    let mut visited = 0;
    let mut current = start;
    while let Some(to) = next(current, edges) {
        visited += 1;
        current = to;
        if current == start || visited > edges.len() {
            break;
        }
    }
    visited == edges.len()
}

/// The first repeat among `triangles` (the same three vertices in any order): the pair
/// `(first, repeat)` with the smallest repeating index, or `None`. Sort-based, deterministic.
pub fn repeated_triangle(triangles: &[[u32; 3]]) -> Option<(usize, usize)> {
    let mut sets: Vec<([u32; 3], usize)> = triangles
        .iter()
        .enumerate()
        .map(|(t, tri)| {
            let mut s = *tri;
            s.sort_unstable();
            (s, t)
        })
        .collect();
    sets.sort_unstable();
    sets.windows(2)
        .filter(|w| w[0].0 == w[1].0)
        .min_by_key(|w| w[1].1)
        .map(|w| (w[0].1, w[1].1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generators::icosphere;
    use crate::rng::SplitMix64;

    /// The fast path accepts exactly what the slow path accepts, on random damage of a small
    /// sphere (removed, flipped, repeated and extra triangles, merged vertices, loose vertices).
    #[test]
    fn fast_and_slow_connectivity_checks_agree() {
        let sphere = icosphere(DVec3::ZERO, 1.0, 2);
        let mut rng = SplitMix64::new(42);
        let mut accepted = [0usize; 2];
        for _ in 0..2000 {
            let mut triangles = sphere.triangles().to_vec();
            let mut vertex_count = sphere.vertex_count();
            for _ in 0..1 + rng.next_u64() % 2 {
                let t = (rng.next_u64() % triangles.len() as u64) as usize;
                let v = (rng.next_u64() % vertex_count as u64) as u32;
                match rng.next_u64() % 7 {
                    0 => {
                        triangles.remove(t);
                    }
                    1 => triangles[t].swap(0, 1),
                    2 => triangles.push(triangles[t]),
                    3 => triangles.push([triangles[t][0], triangles[t][2], triangles[t][1]]),
                    4 => triangles.push([triangles[t][1], triangles[t][0], v]),
                    5 => vertex_count += 1,
                    _ => triangles[t][0] = v,
                }
            }
            let has_repeated_index = triangles
                .iter()
                .any(|&[a, b, c]| a == b || b == c || c == a);
            if has_repeated_index {
                continue;
            }
            for openness in [Openness::Closed, Openness::AllowBoundary] {
                let fast = connectivity_is_valid(vertex_count, &triangles, openness);
                let slow = first_connectivity_error(vertex_count, &triangles, openness);
                assert_eq!(fast, slow.is_ok(), "{slow:?}");
                accepted[usize::from(fast)] += 1;
            }
        }
        // Both outcomes occur, so the comparison is not vacuous.
        assert!(accepted[0] > 100 && accepted[1] > 100, "{accepted:?}");
    }
}
