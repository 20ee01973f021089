//! Seeds on a mesh, uniform by area, from a [`SplitMix64`] seed: independent
//! ([`random_surface_points`]) or in equal-area strata along a Hilbert curve
//! ([`stratified_surface_points`], the better start for remeshing from scratch).

use glam::DVec3;
use meniscus_mesh::TriMesh;
use meniscus_mesh::rng::SplitMix64;

use crate::CvtError;

/// `count` points drawn uniformly by area on `mesh` (a triangle with probability
/// proportional to its area, then a uniform point in it), the same for the same `seed`.
/// Fails on a mesh with no triangle, a bad index or a zero or non-finite area.
pub fn random_surface_points(
    mesh: &TriMesh,
    count: usize,
    seed: u64,
) -> Result<Vec<DVec3>, CvtError> {
    check_triangles(mesh)?;
    let triangles = mesh.triangles();
    let (cumulative, total) = cumulative_areas(mesh, 0..triangles.len())?;
    let mut rng = SplitMix64::new(seed);
    let last = triangles.len() - 1;
    Ok((0..count)
        .map(|_| {
            let r = rng.next_f64() * total;
            // First triangle whose cumulative area exceeds r (zero-area ones never do).
            let t = cumulative.partition_point(|&c| c <= r).min(last);
            point_in_triangle(mesh, t, &mut rng)
        })
        .collect())
}

/// Fails on a mesh with no triangle or with an index past its vertices.
fn check_triangles(mesh: &TriMesh) -> Result<(), CvtError> {
    let positions = mesh.positions();
    let triangles = mesh.triangles();
    if triangles.is_empty() {
        return Err(CvtError::EmptyMesh);
    }
    for (triangle, tri) in triangles.iter().enumerate() {
        if let Some(&vertex) = tri.iter().find(|&&v| v as usize >= positions.len()) {
            return Err(CvtError::BadTriangle { triangle, vertex });
        }
    }
    Ok(())
}

/// Cumulative triangle areas in the order `order` gives, and their total; fails on a zero or
/// non-finite total.
fn cumulative_areas(
    mesh: &TriMesh,
    order: impl Iterator<Item = usize>,
) -> Result<(Vec<f64>, f64), CvtError> {
    let mut cumulative = Vec::with_capacity(mesh.triangle_count());
    let mut total = 0.0;
    for t in order {
        let [a, b, c] = mesh.triangle_corners(t);
        total += 0.5 * (b - a).cross(c - a).length();
        cumulative.push(total);
    }
    if !(total > 0.0 && total.is_finite()) {
        return Err(CvtError::DegenerateMesh { area: total });
    }
    Ok((cumulative, total))
}

/// A uniform point in triangle `t` (two draws: the square root of one picks the distance
/// from the first corner).
fn point_in_triangle(mesh: &TriMesh, t: usize, rng: &mut SplitMix64) -> DVec3 {
    let [a, b, c] = mesh.triangle_corners(t);
    let s = rng.next_f64().sqrt();
    let u = rng.next_f64();
    a * (1.0 - s) + b * (s * (1.0 - u)) + c * (s * u)
}

/// Bits per axis of the Hilbert keys of [`stratified_surface_points`] (3 × 21 = 63 bits).
const HILBERT_BITS: u32 = 21;

/// `count` points spread evenly over `mesh` by area: the triangles are ordered along a 3-D
/// Hilbert curve through their centroids (in the mesh's bounding cube), the cumulative area
/// along that order is cut into `count` equal strata, and each point is drawn uniformly in
/// its stratum (a random position along it, then a uniform point in the triangle there).
/// Consecutive strata are neighbours on the surface, so no region gets many more or fewer
/// points than its area asks, while each point is still uniform by area.
///
/// The clumps and holes of independent points are what 5 Lloyd and 30 L-BFGS iterations
/// cannot fully undo: on meshes whose triangles are smaller than the points' spacing (the
/// remeshing case) the normalised CVT energy `F · N / A²` starts near 0.24 instead of 0.318
/// and, at 10k–100k seeds, ends about 2e-4 lower (0.16222–0.16231 instead of 0.16243 on a
/// 288,000-triangle sphere), with more regular vertices. Inside a triangle holding several
/// points they are independent. The same for the same `seed`. Fails like
/// [`random_surface_points`].
pub fn stratified_surface_points(
    mesh: &TriMesh,
    count: usize,
    seed: u64,
) -> Result<Vec<DVec3>, CvtError> {
    check_triangles(mesh)?;
    let triangles = mesh.triangles();
    let (lo, hi) = mesh.bounding_box().ok_or(CvtError::EmptyMesh)?;
    let extent = (hi - lo).max_element();
    let cells = f64::from((1u32 << HILBERT_BITS) - 1);
    let quantise = |x: f64, lo: f64| {
        let q = if extent > 0.0 {
            ((x - lo) / extent * cells).round()
        } else {
            0.0
        };
        q.clamp(0.0, cells) as u32
    };
    let mut order: Vec<(u64, u32)> = (0..triangles.len())
        .map(|t| {
            let [a, b, c] = mesh.triangle_corners(t);
            let g = (a + b + c) / 3.0;
            let key = hilbert_key([
                quantise(g.x, lo.x),
                quantise(g.y, lo.y),
                quantise(g.z, lo.z),
            ]);
            (key, t as u32)
        })
        .collect();
    order.sort_unstable();
    let (cumulative, total) = cumulative_areas(mesh, order.iter().map(|&(_, t)| t as usize))?;
    let mut rng = SplitMix64::new(seed);
    let last = order.len() - 1;
    let stratum = total / count.max(1) as f64;
    Ok((0..count)
        .map(|k| {
            let r = (k as f64 + rng.next_f64()) * stratum;
            let slot = cumulative.partition_point(|&c| c <= r).min(last);
            point_in_triangle(mesh, order[slot].1 as usize, &mut rng)
        })
        .collect())
}

/// The position of a lattice point along the 3-D Hilbert curve of [`HILBERT_BITS`] bits per
/// axis (Skilling's transpose form, 2004: undo the excess work of each level, Gray-code, then
/// interleave the axes' bits from the most significant).
fn hilbert_key(mut x: [u32; 3]) -> u64 {
    let top = 1u32 << (HILBERT_BITS - 1);
    let mut q = top;
    while q > 1 {
        let p = q - 1;
        for i in 0..3 {
            if x[i] & q != 0 {
                x[0] ^= p;
            } else {
                let t = (x[0] ^ x[i]) & p;
                x[0] ^= t;
                x[i] ^= t;
            }
        }
        q >>= 1;
    }
    for i in 1..3 {
        x[i] ^= x[i - 1];
    }
    let mut t = 0;
    q = top;
    while q > 1 {
        if x[2] & q != 0 {
            t ^= q - 1;
        }
        q >>= 1;
    }
    for xi in &mut x {
        *xi ^= t;
    }
    let mut key = 0u64;
    for bit in (0..HILBERT_BITS).rev() {
        for xi in x {
            key = (key << 1) | u64::from((xi >> bit) & 1);
        }
    }
    key
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Hilbert curve visits every aligned dyadic cube in one run of consecutive keys, one
    /// lattice step at a time: the 8³ cells of the corner cube and of an inner cube sorted by
    /// key are 512 consecutive keys, each cell a unit step from the previous one.
    #[test]
    fn hilbert_keys_walk_dyadic_cubes_cell_by_cell() {
        for origin in [[0u32; 3], [8 << 10, 24 << 12, 5 << 3]] {
            let mut cells: Vec<(u64, [u32; 3])> = (0..512u32)
                .map(|i| {
                    let c = [
                        origin[0] + (i & 7),
                        origin[1] + ((i >> 3) & 7),
                        origin[2] + (i >> 6),
                    ];
                    (hilbert_key(c), c)
                })
                .collect();
            cells.sort_unstable();
            assert_eq!(cells[511].0 - cells[0].0, 511, "origin {origin:?}");
            for pair in cells.windows(2) {
                let step: u32 = (0..3).map(|k| pair[0].1[k].abs_diff(pair[1].1[k])).sum();
                assert_eq!(step, 1, "{:?} → {:?}", pair[0].1, pair[1].1);
            }
        }
    }
}
