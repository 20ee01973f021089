//! Exact signs of small determinants by floating-point expansions (Shewchuk 1997), used when
//! the fast floating-point filter of a clipping decision cannot certify its sign.
//!
//! Every entry of the determinants the kernel needs is either 0, 1, or the difference of two
//! `f64` numbers (`ĝ_j(v) − ĝ_i(v)`, see the crate docs); such a difference is exactly a
//! two-term expansion, so products and sums of them are computed without any rounding and the
//! sign of the result is exact. These routines run only on the rare uncertain decisions; they
//! never allocate (fixed-capacity stack buffers).

/// Capacity of an expansion: a 3×3 determinant of two-term entries has at most
/// 6 · 2³ · 2 = 96 non-zero components before zero elimination; 128 leaves headroom.
const CAPACITY: usize = 128;

/// A non-overlapping expansion: the exact value is the sum of its components, stored from
/// smallest to largest magnitude, zeros eliminated.
#[derive(Clone, Copy)]
pub(crate) struct Expansion {
    len: usize,
    terms: [f64; CAPACITY],
}

impl Expansion {
    pub(crate) const ZERO: Expansion = Expansion {
        len: 0,
        terms: [0.0; CAPACITY],
    };

    /// The exact value `x`.
    pub(crate) fn from_f64(x: f64) -> Self {
        let mut e = Self::ZERO;
        if x != 0.0 {
            e.terms[0] = x;
            e.len = 1;
        }
        e
    }

    /// The exact difference `a − b`.
    pub(crate) fn difference(a: f64, b: f64) -> Self {
        let (hi, lo) = two_diff(a, b);
        let mut e = Self::ZERO;
        if lo != 0.0 {
            e.terms[e.len] = lo;
            e.len += 1;
        }
        if hi != 0.0 {
            e.terms[e.len] = hi;
            e.len += 1;
        }
        e
    }

    fn components(&self) -> &[f64] {
        &self.terms[..self.len]
    }

    pub(crate) fn is_zero(&self) -> bool {
        self.len == 0
    }

    /// The sign (−1, 0, +1) of the exact value: the sign of its largest component.
    pub(crate) fn sign(&self) -> i32 {
        match self.len {
            0 => 0,
            n if self.terms[n - 1] > 0.0 => 1,
            _ => -1,
        }
    }

    /// An approximation of the value (the sum of the components, largest last).
    pub(crate) fn estimate(&self) -> f64 {
        self.components().iter().sum()
    }

    pub(crate) fn negated(&self) -> Self {
        let mut e = *self;
        for t in &mut e.terms[..e.len] {
            *t = -*t;
        }
        e
    }

    /// The exact sum `self + other`.
    pub(crate) fn add(&self, other: &Self) -> Self {
        let mut out = Self::ZERO;
        out.len = sum_zeroelim(self.components(), other.components(), &mut out.terms);
        out
    }

    /// The exact difference `self − other`.
    pub(crate) fn sub(&self, other: &Self) -> Self {
        self.add(&other.negated())
    }

    /// The exact product `self · other`.
    pub(crate) fn mul(&self, other: &Self) -> Self {
        let (short, long) = if self.len <= other.len {
            (self, other)
        } else {
            (other, self)
        };
        let mut acc = Self::ZERO;
        let mut partial = Self::ZERO;
        for &b in short.components() {
            partial.len = scale_zeroelim(long.components(), b, &mut partial.terms);
            acc = acc.add(&partial);
        }
        acc
    }
}

#[inline]
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let x = a + b;
    let bv = x - a;
    let av = x - bv;
    (x, (a - av) + (b - bv))
}

#[inline]
fn fast_two_sum(a: f64, b: f64) -> (f64, f64) {
    let x = a + b;
    (x, b - (x - a))
}

#[inline]
pub(crate) fn two_diff(a: f64, b: f64) -> (f64, f64) {
    let x = a - b;
    let bv = a - x;
    let av = x + bv;
    (x, (a - av) + (bv - b))
}

/// Dekker's splitting constant 2^27 + 1.
const SPLITTER: f64 = 134_217_729.0;

#[inline]
fn split(a: f64) -> (f64, f64) {
    let c = SPLITTER * a;
    let big = c - a;
    let hi = c - big;
    (hi, a - hi)
}

#[cfg(test)]
fn two_product(a: f64, b: f64) -> (f64, f64) {
    let x = a * b;
    let (ahi, alo) = split(a);
    let (bhi, blo) = split(b);
    let err = x - ahi * bhi - alo * bhi - ahi * blo;
    (x, alo * blo - err)
}

/// Shewchuk's `fast_expansion_sum_zeroelim`: `out = e + f`, returns the length.
fn sum_zeroelim(e: &[f64], f: &[f64], out: &mut [f64; CAPACITY]) -> usize {
    if e.is_empty() {
        out[..f.len()].copy_from_slice(f);
        return f.len();
    }
    if f.is_empty() {
        out[..e.len()].copy_from_slice(e);
        return e.len();
    }
    let (mut ei, mut fi) = (0usize, 0usize);
    let next = |ei: &mut usize, fi: &mut usize| -> f64 {
        if *fi >= f.len() || (*ei < e.len() && e[*ei].abs() < f[*fi].abs()) {
            *ei += 1;
            e[*ei - 1]
        } else {
            *fi += 1;
            f[*fi - 1]
        }
    };
    let mut q = next(&mut ei, &mut fi);
    let mut h = 0usize;
    let total = e.len() + f.len();
    if total > 1 {
        let now = next(&mut ei, &mut fi);
        let (qn, hh) = fast_two_sum(now, q);
        q = qn;
        if hh != 0.0 {
            out[h] = hh;
            h += 1;
        }
        for _ in 2..total {
            let now = next(&mut ei, &mut fi);
            let (qn, hh) = two_sum(q, now);
            q = qn;
            if hh != 0.0 {
                out[h] = hh;
                h += 1;
            }
        }
    }
    if q != 0.0 || h == 0 {
        out[h] = q;
        h += 1;
    }
    // A lone zero component means the value is zero.
    if h == 1 && out[0] == 0.0 { 0 } else { h }
}

/// Shewchuk's `scale_expansion_zeroelim`: `out = e · b`, returns the length.
fn scale_zeroelim(e: &[f64], b: f64, out: &mut [f64; CAPACITY]) -> usize {
    if e.is_empty() || b == 0.0 {
        return 0;
    }
    let (bhi, blo) = split(b);
    let product = |a: f64| -> (f64, f64) {
        let x = a * b;
        let (ahi, alo) = split(a);
        let err = x - ahi * bhi - alo * bhi - ahi * blo;
        (x, alo * blo - err)
    };
    let (mut q, hh) = product(e[0]);
    let mut h = 0usize;
    if hh != 0.0 {
        out[h] = hh;
        h += 1;
    }
    for &a in &e[1..] {
        let (p1, p0) = product(a);
        let (sum, hh) = two_sum(q, p0);
        if hh != 0.0 {
            out[h] = hh;
            h += 1;
        }
        let (qn, hh) = fast_two_sum(p1, sum);
        q = qn;
        if hh != 0.0 {
            out[h] = hh;
            h += 1;
        }
    }
    if q != 0.0 || h == 0 {
        out[h] = q;
        h += 1;
    }
    if h == 1 && out[0] == 0.0 { 0 } else { h }
}

/// The exact 3×3 determinant of rows of expansions, by cofactors along the first row.
pub(crate) fn det3(rows: &[[Expansion; 3]; 3]) -> Expansion {
    let [r0, r1, r2] = rows;
    let minor = |a: usize, b: usize| -> Expansion {
        let left = if r1[a].is_zero() || r2[b].is_zero() {
            Expansion::ZERO
        } else {
            r1[a].mul(&r2[b])
        };
        let right = if r1[b].is_zero() || r2[a].is_zero() {
            Expansion::ZERO
        } else {
            r1[b].mul(&r2[a])
        };
        left.sub(&right)
    };
    let mut acc = Expansion::ZERO;
    for (k, (a, b)) in [(1usize, 2usize), (2, 0), (0, 1)].into_iter().enumerate() {
        if r0[k].is_zero() {
            continue;
        }
        let m = minor(a, b);
        if !m.is_zero() {
            acc = acc.add(&r0[k].mul(&m));
        }
    }
    acc
}

/// The product `a · b` as an exact two-term expansion (used by tests of this module).
#[cfg(test)]
fn product_expansion(a: f64, b: f64) -> Expansion {
    let (hi, lo) = two_product(a, b);
    Expansion::from_f64(lo).add(&Expansion::from_f64(hi))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn difference_is_exact() {
        let e = Expansion::difference(1.0, 1e-30);
        assert_eq!(e.sign(), 1);
        let back = e.add(&Expansion::from_f64(1e-30));
        assert_eq!(back.sub(&Expansion::from_f64(1.0)).sign(), 0);
    }

    #[test]
    fn products_cancel_exactly() {
        // (1 + 2^-40)^2 - 1 - 2^-39 = 2^-80 exactly.
        let x = 1.0 + 2f64.powi(-40);
        let sq = product_expansion(x, x);
        let rest = sq
            .sub(&Expansion::from_f64(1.0))
            .sub(&Expansion::from_f64(2f64.powi(-39)));
        assert_eq!(rest.sign(), 1);
        assert_eq!(rest.estimate(), 2f64.powi(-80));
    }

    #[test]
    fn singular_determinant_is_zero() {
        let row = |a: f64, b: f64, c: f64| {
            [
                Expansion::from_f64(a),
                Expansion::from_f64(b),
                Expansion::from_f64(c),
            ]
        };
        let d = det3(&[row(0.1, 0.2, 0.3), row(0.4, 0.5, 0.6), row(0.7, 0.8, 0.9)]);
        // Not exactly singular in binary: compare with the exact identity r2 = 2 r1 - r0.
        let e = det3(&[row(1.0, 2.0, 3.0), row(4.0, 5.0, 6.0), row(7.0, 8.0, 9.0)]);
        assert_eq!(e.sign(), 0);
        let _ = d;
        let f = det3(&[row(2.0, 0.0, 0.0), row(0.0, 3.0, 0.0), row(0.0, 0.0, 5.0)]);
        assert_eq!(f.estimate(), 30.0);
    }
}
