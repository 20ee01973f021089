//! Integration traversals (geogram's design): an objective implements [`PolygonIntegrator`]
//! to integrate its own function over every piece, and the kernel sums the per-seed values
//! in a fixed order. The built-in [`CvtIntegrator`] gives mass, first moment and CVT energy
//! in one pass, [`DensityCvtIntegrator`] the same with a density interpolated linearly from
//! the surface vertices.

use crate::piece::Piece;
use crate::{Point, RvdError};

/// A function integrated over the restricted cells, piece by piece.
///
/// The kernel calls [`integrate`](Self::integrate) for every piece of seed `i`, in a fixed
/// order, on a value that started as [`zero`](Self::zero), then [`merge`](Self::merge)s the
/// partial values of fixed blocks of triangles in block order. The result is therefore the
/// same bits whatever the number of threads.
pub trait PolygonIntegrator<const D: usize>: Sync {
    /// What is accumulated per seed.
    type Value: Clone + Send + Sync;

    /// The value of a seed with no piece yet.
    fn zero(&self) -> Self::Value;

    /// Adds the integral over `piece` to `value`.
    fn integrate(&self, piece: &Piece<'_, D>, value: &mut Self::Value);

    /// Adds a partial sum `part` into `total`.
    fn merge(&self, total: &mut Self::Value, part: &Self::Value);
}

/// The moments of one restricted cell about its seed `p`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellMoments<const D: usize> {
    /// `m = ∫ ρ dA` (the area when there is no density).
    pub mass: f64,
    /// `∫ ρ (x − p) dA`; the centroid is `p + moment / m`.
    pub moment: Point<D>,
    /// `∫ ρ ‖x − p‖² dA`.
    pub energy: f64,
}

impl<const D: usize> CellMoments<D> {
    /// All zero.
    pub const ZERO: Self = Self {
        mass: 0.0,
        moment: [0.0; D],
        energy: 0.0,
    };

    fn add(&mut self, o: &Self) {
        self.mass += o.mass;
        for d in 0..D {
            self.moment[d] += o.moment[d];
        }
        self.energy += o.energy;
    }
}

/// The per-seed results of one CVT pass: what Lloyd and quasi-Newton both need.
#[derive(Clone, Debug, PartialEq)]
pub struct CvtMoments<const D: usize> {
    /// Moments per seed (input order).
    pub cells: Vec<CellMoments<D>>,
    /// Centroid per seed, `c_i = p_i + moment_i / m_i`; the seed itself for an empty cell.
    pub centroids: Vec<Point<D>>,
    /// `∂F/∂p_i = 2 m_i (p_i − c_i) = −2 moment_i`.
    pub gradient: Vec<Point<D>>,
    /// `F = Σ_i ∫ ρ ‖x − p_i‖² dA`, summed in seed order.
    pub energy: f64,
}

impl<const D: usize> CvtMoments<D> {
    /// Builds centroids, gradient and total energy from per-seed moments.
    pub fn from_cells(seeds: &[Point<D>], cells: Vec<CellMoments<D>>) -> Self {
        let centroids = cells
            .iter()
            .zip(seeds)
            .map(|(c, p)| {
                let mut q = *p;
                if c.mass > 0.0 {
                    for d in 0..D {
                        q[d] += c.moment[d] / c.mass;
                    }
                }
                q
            })
            .collect();
        let gradient = cells.iter().map(|c| c.moment.map(|m| -2.0 * m)).collect();
        let energy = cells.iter().map(|c| c.energy).sum();
        Self {
            cells,
            centroids,
            gradient,
            energy,
        }
    }

    /// Total mass (the surface area without density).
    pub fn total_mass(&self) -> f64 {
        self.cells.iter().map(|c| c.mass).sum()
    }
}

/// Polygon integrals in the barycentric chart `(u, v) = (λ1, λ2)`, about the polygon's first
/// vertex `o`: `[A, ∫x, ∫y, ∫x², ∫xy, ∫y²]` with `(x, y) = (u, v) − o`, each multiplied by 2
/// (so that the whole triangle has `A = 1`). Green's theorem over the edges.
#[inline]
pub(crate) fn chart_moments<const D: usize>(piece: &Piece<'_, D>) -> [f64; 6] {
    let v = piece.verts;
    let o = v[0].lam;
    let (mut a, mut sx, mut sy, mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    // The two edges at `o` contribute exact zeros (`c = ±0` against sums that start at +0
    // and so are never −0): the fan starts at the edge from vertex 1 to vertex 2 and stops
    // before the edge back to `o`, with no branch for the wrap.
    let mut x0 = v[1].lam[1] - o[1];
    let mut y0 = v[1].lam[2] - o[2];
    for vk in &v[2..] {
        let l = vk.lam;
        let x1 = l[1] - o[1];
        let y1 = l[2] - o[2];
        let c = x0 * y1 - x1 * y0;
        a += c;
        sx += (x0 + x1) * c;
        sy += (y0 + y1) * c;
        sxx += (x0 * x0 + x0 * x1 + x1 * x1) * c;
        syy += (y0 * y0 + y0 * y1 + y1 * y1) * c;
        sxy += (x0 * y1 + 2.0 * (x0 * y0 + x1 * y1) + x1 * y0) * c;
        x0 = x1;
        y0 = y1;
    }
    // Chart integrals are a/2, sx/6, ..., scaled by 2 (the triangle's chart area is 1/2).
    [a, sx / 3.0, sy / 3.0, sxx / 6.0, sxy / 12.0, syy / 6.0]
}

/// Mass, first moment and CVT energy of every cell, in one pass (no density).
#[derive(Clone, Copy, Debug, Default)]
pub struct CvtIntegrator;

impl<const D: usize> PolygonIntegrator<D> for CvtIntegrator {
    type Value = CellMoments<D>;

    fn zero(&self) -> CellMoments<D> {
        CellMoments::ZERO
    }

    #[inline]
    fn integrate(&self, piece: &Piece<'_, D>, value: &mut CellMoments<D>) {
        if piece.is_whole_triangle() {
            // The whole triangle: closed forms with d_m = corner_m − p.
            let area = piece.tri.area;
            let p = piece.seed_point;
            let [a, b, c] = piece.tri.corners;
            let mut sq = 0.0;
            let mut sum2 = 0.0;
            for d in 0..D {
                let (da, db, dc) = (a[d] - p[d], b[d] - p[d], c[d] - p[d]);
                let s = da + db + dc;
                value.moment[d] += area * s / 3.0;
                sq += da * da + db * db + dc * dc;
                sum2 += s * s;
            }
            value.mass += area;
            value.energy += area * (sq + sum2) / 12.0;
            return;
        }
        let [m0, mx, my, mxx, mxy, myy] = chart_moments(piece);
        let scale = piece.tri.area;
        let [a, b, c] = piece.tri.corners;
        let p = piece.seed_point;
        let o = piece.verts[0].lam;
        // x(u, v) − p = h + x e1 + y e2 about the first vertex.
        let mut h = [0.0; D];
        let mut e1 = [0.0; D];
        let mut e2 = [0.0; D];
        for d in 0..D {
            e1[d] = b[d] - a[d];
            e2[d] = c[d] - a[d];
            h[d] = (a[d] - p[d]) + o[1] * e1[d] + o[2] * e2[d];
        }
        let (mut hh, mut h1, mut h2, mut e11, mut e12, mut e22) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        for d in 0..D {
            hh += h[d] * h[d];
            h1 += h[d] * e1[d];
            h2 += h[d] * e2[d];
            e11 += e1[d] * e1[d];
            e12 += e1[d] * e2[d];
            e22 += e2[d] * e2[d];
        }
        value.mass += scale * m0;
        for d in 0..D {
            value.moment[d] += scale * (h[d] * m0 + e1[d] * mx + e2[d] * my);
        }
        value.energy +=
            scale * (hh * m0 + 2.0 * (h1 * mx + h2 * my) + e11 * mxx + 2.0 * e12 * mxy + e22 * myy);
    }

    fn merge(&self, total: &mut CellMoments<D>, part: &CellMoments<D>) {
        total.add(part);
    }
}

/// Like [`CvtIntegrator`] with a density `ρ` given per surface vertex and interpolated
/// linearly over each triangle (for curvature-adaptive sizing). Integrated exactly: the
/// integrands are polynomials of degree at most 3 on each fan sub-triangle.
/// Built for one surface (the length is checked there); use it with diagrams on that surface.
#[derive(Clone, Copy, Debug)]
pub struct DensityCvtIntegrator<'a> {
    density: &'a [f64],
}

impl<'a> DensityCvtIntegrator<'a> {
    /// A density per vertex of `surface`; fails if the length differs
    /// ([`RvdError::LengthMismatch`]) or a value is negative or not finite
    /// ([`RvdError::BadDensity`]).
    pub fn try_new<const D: usize>(
        surface: &crate::Surface<D>,
        density: &'a [f64],
    ) -> Result<Self, RvdError> {
        if density.len() != surface.points().len() {
            return Err(RvdError::LengthMismatch {
                what: "density",
                expected: surface.points().len(),
                found: density.len(),
            });
        }
        if let Some(vertex) = density.iter().position(|r| !(r.is_finite() && *r >= 0.0)) {
            return Err(RvdError::BadDensity { vertex });
        }
        Ok(Self { density })
    }
}

impl<const D: usize> PolygonIntegrator<D> for DensityCvtIntegrator<'_> {
    type Value = CellMoments<D>;

    fn zero(&self) -> CellMoments<D> {
        CellMoments::ZERO
    }

    fn integrate(&self, piece: &Piece<'_, D>, value: &mut CellMoments<D>) {
        let rho_corner = piece.tri.vertices.map(|v| self.density[v as usize]);
        let p = piece.seed_point;
        let n = piece.verts.len();
        let rel = |k: usize| -> (Point<D>, f64) {
            let x = piece.point(k);
            let lam = piece.verts[k].lam;
            let mut y = [0.0; D];
            for d in 0..D {
                y[d] = x[d] - p[d];
            }
            let r = lam[0] * rho_corner[0] + lam[1] * rho_corner[1] + lam[2] * rho_corner[2];
            (y, r)
        };
        let (y0, r0) = rel(0);
        let o = piece.verts[0].lam;
        let mut prev = rel(1);
        for k in 1..n - 1 {
            let next = rel(k + 1);
            let area = crate::piece::chart_cross(o, piece.verts[k].lam, piece.verts[k + 1].lam)
                * piece.tri.area;
            let ys = [y0, prev.0, next.0];
            let rs = [r0, prev.1, next.1];
            // With R = Σ r_a, S = Σ y_a, T = Σ r_a y_a: ∫ λa λb = A (1 + δab) / 12 gives
            // mass A R / 3 and moment A (R S + T) / 12; ∫ λa λb λc = A α! / 60 (α! the
            // product of the factorials of the monomial's exponents, 1 + [a=b] + [b=c] +
            // [a=c] + 2 [a=b=c]) summed over ordered triples gives
            // 60 ∫ ρ |y|² / A = R (|S|² + Σ |y_a|²) + 2 T·S + 2 Σ r_a |y_a|².
            let rsum = rs[0] + rs[1] + rs[2];
            value.mass += area * rsum / 3.0;
            let (mut ss, mut ts, mut qq, mut pp) = (0.0, 0.0, 0.0, 0.0);
            for d in 0..D {
                let ysum = ys[0][d] + ys[1][d] + ys[2][d];
                let diag = rs[0] * ys[0][d] + rs[1] * ys[1][d] + rs[2] * ys[2][d];
                value.moment[d] += area * (rsum * ysum + diag) / 12.0;
                let sq = [
                    ys[0][d] * ys[0][d],
                    ys[1][d] * ys[1][d],
                    ys[2][d] * ys[2][d],
                ];
                ss += ysum * ysum;
                ts += diag * ysum;
                qq += sq[0] + sq[1] + sq[2];
                pp += rs[0] * sq[0] + rs[1] * sq[1] + rs[2] * sq[2];
            }
            let e = rsum * (ss + qq) + 2.0 * (ts + pp);
            value.energy += area * e / 60.0;
            prev = next;
        }
    }

    fn merge(&self, total: &mut CellMoments<D>, part: &CellMoments<D>) {
        total.add(part);
    }
}
