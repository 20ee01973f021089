//! Improved Perlin gradient noise (Perlin 2002) in 3 and 4 dimensions, with its analytic
//! gradient and Hessian.
//!
//! The noise is a sum over the `2^D` corners of the lattice cell holding the point: each
//! corner contributes the dot product of a pseudo-random gradient vector with the offset from
//! the corner, weighted by the product of quintic fades `6f⁵ − 15f⁴ + 10f³` of the cell
//! fractions. The fade's first and second derivatives vanish at 0 and 1, so the noise is C²
//! across lattice planes (its third derivative jumps there). Curl noise built from it has a C¹
//! velocity, and the velocity Jacobian (from the Hessian) is continuous.
//!
//! Gradient vectors are the `D · 2^(D−1)` vectors with one zero coordinate and the others ±1
//! (the 12 cube edge midpoints in 3D, as in Perlin 2002; 32 vectors in 4D), selected by hashing
//! the corner through a permutation table of 0..255 that is shuffled by a fixed-seed
//! generator: the same seed gives the same noise on every platform. The lattice repeats with
//! period 256 along every axis.

#![allow(
    clippy::needless_range_loop,
    reason = "per-axis tensor loops read best with indices"
)]

use glam::{DMat3, DVec3};

use crate::rng::SplitMix64;

/// Length of the permutation table before it is doubled.
const TABLE_SIZE: usize = 256;

/// A Perlin gradient-noise generator: a permutation table fixed by a seed.
#[derive(Clone)]
pub struct PerlinNoise {
    /// The permutation of 0..255, stored twice so that `perm[h + i]` never wraps.
    perm: [u8; 2 * TABLE_SIZE],
}

impl std::fmt::Debug for PerlinNoise {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PerlinNoise")
            .field("perm[..8]", &&self.perm[..8])
            .finish_non_exhaustive()
    }
}

/// The noise value and its gradient at a point of `D`-dimensional noise space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NoiseGradient<const D: usize> {
    /// The noise value (roughly within [−1, 1]).
    pub value: f64,
    /// `∂N/∂p_a`.
    pub gradient: [f64; D],
}

/// The noise value, gradient and (symmetric) Hessian at a point of `D`-dimensional noise space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NoiseHessian<const D: usize> {
    /// The noise value.
    pub value: f64,
    /// `∂N/∂p_a`.
    pub gradient: [f64; D],
    /// `∂²N/∂p_a∂p_b`, exactly symmetric.
    pub hessian: [[f64; D]; D],
}

impl PerlinNoise {
    /// The noise whose permutation table is a Fisher–Yates shuffle of 0..255 driven by a
    /// SplitMix64 stream seeded with `seed`.
    pub fn new(seed: u64) -> Self {
        let mut table = [0u8; TABLE_SIZE];
        for (i, entry) in table.iter_mut().enumerate() {
            *entry = i as u8;
        }
        let mut rng = SplitMix64::new(seed);
        for i in (1..TABLE_SIZE).rev() {
            let j = (rng.next_u64() % (i as u64 + 1)) as usize;
            table.swap(i, j);
        }
        let mut perm = [0u8; 2 * TABLE_SIZE];
        for (i, entry) in perm.iter_mut().enumerate() {
            *entry = table[i % TABLE_SIZE];
        }
        Self { perm }
    }

    /// The 3D noise value at `p`.
    pub fn value3(&self, p: DVec3) -> f64 {
        self.eval_gradient::<3>(p.to_array()).0
    }

    /// The 3D noise value and gradient at `p`.
    pub fn gradient3(&self, p: DVec3) -> (f64, DVec3) {
        let (value, gradient) = self.eval_gradient::<3>(p.to_array());
        (value, DVec3::from_array(gradient))
    }

    /// The 3D noise value, gradient and Hessian at `p` (the matrix is symmetric).
    pub fn hessian3(&self, p: DVec3) -> (f64, DVec3, DMat3) {
        let (value, gradient, h) = self.eval_hessian::<3>(p.to_array());
        (
            value,
            DVec3::from_array(gradient),
            DMat3::from_cols_array_2d(&h),
        )
    }

    /// The 4D noise value and gradient at `p`.
    pub fn gradient4(&self, p: [f64; 4]) -> NoiseGradient<4> {
        let (value, gradient) = self.eval_gradient::<4>(p);
        NoiseGradient { value, gradient }
    }

    /// The 4D noise value, gradient and Hessian at `p`.
    pub fn hessian4(&self, p: [f64; 4]) -> NoiseHessian<4> {
        let (value, gradient, hessian) = self.eval_hessian::<4>(p);
        NoiseHessian {
            value,
            gradient,
            hessian,
        }
    }

    /// Cell index, fraction, fade and fade derivatives of one coordinate.
    ///
    /// A non-finite coordinate gives a NaN fraction (`as i64` saturates, NaN gives 0; the mask
    /// keeps the lattice period 256): the noise is then NaN, never a panic.
    #[inline]
    fn lattice(x: f64) -> (usize, f64, f64, f64, f64) {
        let floor = x.floor();
        let f = x - floor;
        let cell = ((floor as i64) & (TABLE_SIZE as i64 - 1)) as usize;
        let fade = f * f * f * (f * (f * 6.0 - 15.0) + 10.0);
        let fade_d1 = 30.0 * f * f * (f - 1.0) * (f - 1.0);
        let fade_d2 = 60.0 * f * (f - 1.0) * (2.0 * f - 1.0);
        (cell, f, fade, fade_d1, fade_d2)
    }

    /// The hash of a lattice corner and the dot product of its gradient vector with the
    /// offset from the corner; the gradient vector goes into `gvec`.
    #[inline]
    fn corner<const D: usize>(
        &self,
        cell: &[usize; D],
        frac: &[f64; D],
        corner: usize,
        gvec: &mut [f64; D],
    ) -> f64 {
        let mut hash = 0usize;
        for d in 0..D {
            let bit = (corner >> d) & 1;
            hash = self.perm[hash + ((cell[d] + bit) & (TABLE_SIZE - 1))] as usize;
        }
        // Coordinate `zero_axis` is 0, the others ±1 by successive sign bits.
        let g = hash % (D << (D - 1));
        let zero_axis = g >> (D - 1);
        let signs = g & ((1usize << (D - 1)) - 1);
        let mut sign_bit = 0;
        let mut dot = 0.0;
        for d in 0..D {
            if d == zero_axis {
                gvec[d] = 0.0;
            } else {
                gvec[d] = if (signs >> sign_bit) & 1 == 1 {
                    -1.0
                } else {
                    1.0
                };
                sign_bit += 1;
                let offset = frac[d] - ((corner >> d) & 1) as f64;
                dot += gvec[d] * offset;
            }
        }
        dot
    }

    /// Value and gradient of the `D`-dimensional noise, `2 <= D <= 4`, by interpolating the
    /// corner values (and the corner gradient vectors) one axis at a time.
    fn eval_gradient<const D: usize>(&self, p: [f64; D]) -> (f64, [f64; D]) {
        const { assert!(D >= 2 && D <= 4) };
        let mut cell = [0usize; D];
        let mut frac = [0.0f64; D];
        let mut fade = [0.0f64; D];
        let mut fade_d1 = [0.0f64; D];
        for d in 0..D {
            (cell[d], frac[d], fade[d], fade_d1[d], _) = Self::lattice(p[d]);
        }
        let mut value = [0.0f64; 16];
        let mut grad = [[0.0f64; D]; 16];
        for corner in 0..(1usize << D) {
            value[corner] = self.corner(&cell, &frac, corner, &mut grad[corner]);
        }
        // Pairs (2i, 2i+1) differ in the lowest remaining corner bit, i.e. axis d.
        let mut count = 1usize << D;
        for d in 0..D {
            count /= 2;
            for i in 0..count {
                let (v0, v1) = (value[2 * i], value[2 * i + 1]);
                let (g0, g1) = (grad[2 * i], grad[2 * i + 1]);
                let mut g = [0.0f64; D];
                for a in 0..D {
                    g[a] = g0[a] + fade[d] * (g1[a] - g0[a]);
                }
                g[d] += fade_d1[d] * (v1 - v0);
                value[i] = v0 + fade[d] * (v1 - v0);
                grad[i] = g;
            }
        }
        (value[0], grad[0])
    }

    /// Value, gradient and Hessian of the `D`-dimensional noise, `D >= 2`, as a sum over corners
    /// of weight × dot product, differentiated term by term.
    fn eval_hessian<const D: usize>(&self, p: [f64; D]) -> (f64, [f64; D], [[f64; D]; D]) {
        let mut cell = [0usize; D];
        let mut frac = [0.0f64; D];
        let mut fade = [0.0f64; D];
        let mut fade_d1 = [0.0f64; D];
        let mut fade_d2 = [0.0f64; D];
        for d in 0..D {
            (cell[d], frac[d], fade[d], fade_d1[d], fade_d2[d]) = Self::lattice(p[d]);
        }

        let mut value = 0.0;
        let mut grad = [0.0f64; D];
        let mut hess = [[0.0f64; D]; D];
        for corner in 0..(1usize << D) {
            let mut gvec = [0.0f64; D];
            let dot = self.corner(&cell, &frac, corner, &mut gvec);
            // Weights: fade on the axes where the corner is the upper one, 1 − fade elsewhere.
            let mut w = [0.0f64; D];
            let mut dw = [0.0f64; D];
            let mut ddw = [0.0f64; D];
            for d in 0..D {
                if (corner >> d) & 1 == 1 {
                    (w[d], dw[d], ddw[d]) = (fade[d], fade_d1[d], fade_d2[d]);
                } else {
                    (w[d], dw[d], ddw[d]) = (1.0 - fade[d], -fade_d1[d], -fade_d2[d]);
                }
            }

            let weight = product_except(&w, D, D);
            value += weight * dot;
            let mut dweight = [0.0f64; D];
            for a in 0..D {
                dweight[a] = dw[a] * product_except(&w, a, D);
                grad[a] += dweight[a] * dot + weight * gvec[a];
            }
            for a in 0..D {
                for b in a..D {
                    let ddweight = if a == b {
                        ddw[a] * product_except(&w, a, D)
                    } else {
                        dw[a] * dw[b] * product_except(&w, a, b)
                    };
                    hess[a][b] += ddweight * dot + dweight[a] * gvec[b] + dweight[b] * gvec[a];
                }
            }
        }
        // Only the upper triangle was summed: the Hessian is symmetric by construction.
        for a in 0..D {
            for b in 0..a {
                hess[a][b] = hess[b][a];
            }
        }
        (value, grad, hess)
    }
}

/// The product of `w[d]` over `d` other than `skip_a` and `skip_b` (pass `D` to skip nothing).
fn product_except<const D: usize>(w: &[f64; D], skip_a: usize, skip_b: usize) -> f64 {
    let mut product = 1.0;
    for (d, wd) in w.iter().enumerate() {
        if d != skip_a && d != skip_b {
            product *= wd;
        }
    }
    product
}
