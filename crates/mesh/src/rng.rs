//! A small deterministic pseudo-random generator (SplitMix64) for generators, tests and
//! benchmarks: the same seed gives the same stream on every platform and thread count.

use glam::DVec3;

/// SplitMix64 (Steele, Lea, Flood 2014): 64-bit state, full period, passes BigCrush when used
/// as a stream. Not cryptographic.
#[derive(Clone, Debug)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// A generator whose stream is fixed by `seed`.
    pub fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A uniform number in `[0, 1)` with 53 random bits.
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// A uniform number in `[lo, hi)`.
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_f64()
    }

    /// A uniform point in the axis-aligned box `[lo, hi)`.
    pub fn point_in_box(&mut self, lo: DVec3, hi: DVec3) -> DVec3 {
        DVec3::new(
            self.uniform(lo.x, hi.x),
            self.uniform(lo.y, hi.y),
            self.uniform(lo.z, hi.z),
        )
    }

    /// A uniform direction on the unit sphere (Marsaglia's rejection method).
    pub fn unit_vector(&mut self) -> DVec3 {
        loop {
            let a = self.uniform(-1.0, 1.0);
            let b = self.uniform(-1.0, 1.0);
            let s = a * a + b * b;
            if s < 1.0 && s > 0.0 {
                let r = 2.0 * (1.0 - s).sqrt();
                return DVec3::new(a * r, b * r, 1.0 - 2.0 * s);
            }
        }
    }
}
