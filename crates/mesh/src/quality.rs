//! Triangle quality metrics, defined once for the whole project, and the [`QualityReport`]
//! that step reports and plots carry.
//!
//! For a triangle with edge lengths `a, b, c`, perimeter `p = a + b + c`, semi-perimeter
//! `s = p / 2`, area `A`, longest edge `h_max`:
//!
//! - radius ratio `q = 2 r_in / R_circ` with `r_in = A / s` and `R_circ = a b c / (4 A)`, so
//!   `q = 16 A² / (a b c p)`: 1 for the equilateral triangle, 0 for a degenerate one;
//! - Frey–Borouchaki `Q = (6 / √3) A / (s h_max) = 2√3 · 2A / (p h_max)` (the figure El Topo
//!   reports): 1 for the equilateral triangle, 0 for a degenerate one;
//! - the corner angles, in degrees, each from `atan2(|u × v|, u · v)` of the two edges at the
//!   corner (accurate for small and for near-flat angles alike).
//!
//! A triangle with a zero-length edge gets `q = Q = 0` and zero angles at the coincident
//! corners, never NaN.

use glam::DVec3;
use serde::Serialize;

use crate::TriMesh;
use crate::adjacency::Adjacency;

/// The per-triangle minimum angle below which [`QualityReport::percent_min_angle_below_30`]
/// counts a triangle, in degrees.
pub const SMALL_ANGLE_DEG: f64 = 30.0;

/// The per-triangle maximum angle above which [`QualityReport::percent_max_angle_above_90`]
/// counts a triangle, in degrees.
pub const LARGE_ANGLE_DEG: f64 = 90.0;

/// The valence of a vertex in a regular triangulation of the plane.
pub const REGULAR_VALENCE: usize = 6;

/// The shape measures of one triangle.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TriangleQuality {
    /// Angles at corners 0, 1, 2, in degrees.
    pub angles_deg: [f64; 3],
    /// `q = 2 r_in / R_circ`.
    pub radius_ratio: f64,
    /// `Q = (6 / √3) A / (s h_max)`.
    pub frey_borouchaki: f64,
}

impl TriangleQuality {
    /// The measures of the triangle with corners `[a, b, c]`.
    pub fn of([a, b, c]: [DVec3; 3]) -> Self {
        let (ab, bc, ca) = (b - a, c - b, a - c);
        let twice_area = ab.cross(-ca).length();
        let (la, lb, lc) = (ab.length(), bc.length(), ca.length());
        let perimeter = la + lb + lc;
        let longest = la.max(lb).max(lc);
        // A corner with a zero-length edge has no angle; call it 0 (atan2 would give 0 or
        // 180 depending on the sign of a zero dot product).
        let angle = |u: DVec3, v: DVec3| {
            if u == DVec3::ZERO || v == DVec3::ZERO {
                0.0
            } else {
                twice_area.atan2(u.dot(v)).to_degrees()
            }
        };
        let radius_ratio = ratio_or_zero(4.0 * twice_area * twice_area, la * lb * lc * perimeter);
        let frey_borouchaki = ratio_or_zero(2.0 * 3f64.sqrt() * twice_area, perimeter * longest);
        Self {
            angles_deg: [angle(ab, -ca), angle(bc, -ab), angle(ca, -bc)],
            radius_ratio,
            frey_borouchaki,
        }
    }

    /// The smallest angle, in degrees.
    pub fn min_angle_deg(&self) -> f64 {
        self.angles_deg[0]
            .min(self.angles_deg[1])
            .min(self.angles_deg[2])
    }

    /// The largest angle, in degrees.
    pub fn max_angle_deg(&self) -> f64 {
        self.angles_deg[0]
            .max(self.angles_deg[1])
            .max(self.angles_deg[2])
    }
}

fn ratio_or_zero(numerator: f64, denominator: f64) -> f64 {
    if denominator > 0.0 {
        numerator / denominator
    } else {
        0.0
    }
}

/// Radius ratio `q = 2 r_in / R_circ` of the triangle `[a, b, c]` (see the module docs).
pub fn radius_ratio(corners: [DVec3; 3]) -> f64 {
    TriangleQuality::of(corners).radius_ratio
}

/// Frey–Borouchaki `Q = (6 / √3) A / (s h_max)` of the triangle `[a, b, c]`.
pub fn frey_borouchaki(corners: [DVec3; 3]) -> f64 {
    TriangleQuality::of(corners).frey_borouchaki
}

/// The corner angles of the triangle `[a, b, c]`, in degrees.
pub fn angles_deg(corners: [DVec3; 3]) -> [f64; 3] {
    TriangleQuality::of(corners).angles_deg
}

/// The smallest corner angle of any triangle of `mesh`, in degrees: what a check against an
/// angle bound needs, without a whole [`QualityReport`]. Triangles with an out-of-range
/// index are left out, as there; NaN when any angle is NaN (non-finite positions); infinity
/// for a mesh without (measurable) triangles.
pub fn smallest_angle_deg(mesh: &TriMesh) -> f64 {
    let positions = mesh.positions();
    mesh.triangles()
        .iter()
        .filter_map(|tri| {
            let corner = |k: usize| positions.get(tri[k] as usize).copied();
            Some([corner(0)?, corner(1)?, corner(2)?])
        })
        .flat_map(angles_deg)
        .fold(
            f64::INFINITY,
            |lo, a| if a.is_nan() || a < lo { a } else { lo },
        )
}

/// The quality of a whole mesh: angle, radius-ratio, Frey–Borouchaki, edge-length and valence
/// statistics. Means are over triangles (edges, vertices), each counted once, summed in index
/// order. Angles in degrees, shares in percent.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct QualityReport {
    /// Number of triangles measured.
    pub triangle_count: usize,
    /// Smallest angle of any triangle.
    pub min_angle_deg: f64,
    /// Largest angle of any triangle.
    pub max_angle_deg: f64,
    /// Mean over triangles of each triangle's smallest angle.
    pub mean_min_angle_deg: f64,
    /// Share of triangles whose smallest angle is below [`SMALL_ANGLE_DEG`], in percent.
    pub percent_min_angle_below_30: f64,
    /// Share of triangles whose largest angle is above [`LARGE_ANGLE_DEG`], in percent.
    pub percent_max_angle_above_90: f64,
    /// Smallest radius ratio.
    pub min_radius_ratio: f64,
    /// Mean radius ratio.
    pub mean_radius_ratio: f64,
    /// Smallest Frey–Borouchaki Q.
    pub min_frey_borouchaki: f64,
    /// Mean Frey–Borouchaki Q.
    pub mean_frey_borouchaki: f64,
    /// Shortest edge.
    pub min_edge_length: f64,
    /// Mean edge length, each undirected edge counted once.
    pub mean_edge_length: f64,
    /// Longest edge.
    pub max_edge_length: f64,
    /// Share of vertices (all of them, unreferenced ones included) with
    /// [`REGULAR_VALENCE`] neighbours, in percent.
    pub percent_valence_6: f64,
}

impl QualityReport {
    /// The report of any mesh, soups included: edges and valences come from the triangle list
    /// (a sort of its `3 F` edge keys). Triangles with an out-of-range index are left out and
    /// not counted in [`QualityReport::triangle_count`]. Without any triangle every statistic
    /// is NaN (`null` once serialized). Use [`QualityReport::with_adjacency`] when an
    /// [`Adjacency`] is at hand: it skips the sort.
    pub fn of(mesh: &TriMesh) -> Self {
        let n = mesh.vertex_count();
        let mut keys: Vec<u64> = mesh
            .triangles()
            .iter()
            .filter(|tri| tri.iter().all(|&v| (v as usize) < n))
            .flat_map(|&[a, b, c]| [(a, b), (b, c), (c, a)])
            .filter(|(a, b)| a != b)
            .map(|(a, b)| (u64::from(a.min(b)) << 32) | u64::from(a.max(b)))
            .collect();
        keys.sort_unstable();
        keys.dedup();
        let edges: Vec<[u32; 2]> = keys.iter().map(|&k| [(k >> 32) as u32, k as u32]).collect();
        let mut valence = vec![0usize; n];
        for &[a, b] in &edges {
            valence[a as usize] += 1;
            valence[b as usize] += 1;
        }
        let regular = valence.iter().filter(|&&d| d == REGULAR_VALENCE).count();
        Self::measure(mesh, &edges, regular)
    }

    /// The report of `mesh`, whose connectivity `adjacency` describes (the same figures as
    /// [`QualityReport::of`], faster).
    ///
    /// # Panics
    ///
    /// If `adjacency` was built from a mesh with other vertex or triangle counts.
    pub fn with_adjacency(mesh: &TriMesh, adjacency: &Adjacency) -> Self {
        assert!(
            adjacency.vertex_count() == mesh.vertex_count()
                && adjacency.triangle_count() == mesh.triangle_count(),
            "adjacency built from another mesh"
        );
        let regular = (0..adjacency.vertex_count())
            .filter(|&v| adjacency.valence(v) == REGULAR_VALENCE)
            .count();
        Self::measure(mesh, adjacency.edges(), regular)
    }

    /// The statistics over the triangles of `mesh` (those with indices in range), the given
    /// undirected `edges`, and `regular` vertices of valence 6.
    fn measure(mesh: &TriMesh, edges: &[[u32; 2]], regular: usize) -> Self {
        let n = mesh.vertex_count();
        let mut triangle_count = 0usize;
        let mut min_angle = f64::INFINITY;
        let mut max_angle = f64::NEG_INFINITY;
        let mut sum_min_angle = 0.0;
        let mut small_angle_count = 0usize;
        let mut large_angle_count = 0usize;
        let mut min_q = f64::INFINITY;
        let mut sum_q = 0.0;
        let mut min_fb = f64::INFINITY;
        let mut sum_fb = 0.0;
        for (t, tri) in mesh.triangles().iter().enumerate() {
            if tri.iter().any(|&v| v as usize >= n) {
                continue;
            }
            let quality = TriangleQuality::of(mesh.triangle_corners(t));
            let (lo, hi) = (quality.min_angle_deg(), quality.max_angle_deg());
            triangle_count += 1;
            min_angle = min_angle.min(lo);
            max_angle = max_angle.max(hi);
            sum_min_angle += lo;
            small_angle_count += usize::from(lo < SMALL_ANGLE_DEG);
            large_angle_count += usize::from(hi > LARGE_ANGLE_DEG);
            min_q = min_q.min(quality.radius_ratio);
            sum_q += quality.radius_ratio;
            min_fb = min_fb.min(quality.frey_borouchaki);
            sum_fb += quality.frey_borouchaki;
        }
        let positions = mesh.positions();
        let mut min_edge = f64::INFINITY;
        let mut max_edge = f64::NEG_INFINITY;
        let mut sum_edge = 0.0;
        for &[a, b] in edges {
            let length = positions[a as usize].distance(positions[b as usize]);
            min_edge = min_edge.min(length);
            max_edge = max_edge.max(length);
            sum_edge += length;
        }
        // Statistics of nothing are NaN, not the infinities the folds start from.
        let or_nan = |value: f64, count: usize| if count == 0 { f64::NAN } else { value };
        let triangles = triangle_count as f64;
        let percent = |count: usize, of: f64| 100.0 * count as f64 / of;
        Self {
            triangle_count,
            min_angle_deg: or_nan(min_angle, triangle_count),
            max_angle_deg: or_nan(max_angle, triangle_count),
            mean_min_angle_deg: sum_min_angle / triangles,
            percent_min_angle_below_30: percent(small_angle_count, triangles),
            percent_max_angle_above_90: percent(large_angle_count, triangles),
            min_radius_ratio: or_nan(min_q, triangle_count),
            mean_radius_ratio: sum_q / triangles,
            min_frey_borouchaki: or_nan(min_fb, triangle_count),
            mean_frey_borouchaki: sum_fb / triangles,
            min_edge_length: or_nan(min_edge, edges.len()),
            mean_edge_length: sum_edge / edges.len() as f64,
            max_edge_length: or_nan(max_edge, edges.len()),
            percent_valence_6: percent(regular, n as f64),
        }
    }
}
