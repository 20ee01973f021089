//! Support for the RVD benchmark (criterion's `benches/rvd.rs` and `cargo xtask bench rvd`):
//! the benchmark surface and seeds, and one timed RVD + centroid pass.
//!
//! The pass is what a Lloyd iteration costs: the neighbour search (seed BVH and neighbour
//! lists) plus the diagram with mass, centroid, energy and gradient of every cell, on a
//! prepared [`Surface`] (prepared once per optimisation, as the surface does not change while
//! the seeds move). It runs on the current rayon pool: install a pool to choose the threads.

use std::time::{Duration, Instant};

use glam::DVec3;
use meniscus_mesh::rng::SplitMix64;

use crate::{CvtMoments, Point, RestrictedVoronoi, RvdConfig, RvdError, Surface};

/// Frequency of the benchmark icosphere: `20 · 128² = 327,680` triangles.
pub const BENCHMARK_FREQUENCY: u32 = 128;

/// The benchmark surface: the unit icosphere of frequency [`BENCHMARK_FREQUENCY`] at the
/// origin.
pub fn benchmark_surface() -> Surface<3> {
    icosphere_surface(BENCHMARK_FREQUENCY)
}

/// The unit icosphere of `frequency` at the origin, `20 · frequency²` triangles: the
/// benchmark surface at other resolutions, for the pass's scaling with the triangle count.
pub fn icosphere_surface(frequency: u32) -> Surface<3> {
    let mesh = meniscus_mesh::generators::icosphere(DVec3::ZERO, 1.0, frequency);
    Surface::from_mesh(&mesh).expect("the icosphere is a valid surface")
}

/// `count` seeds uniformly distributed on the unit sphere (uniform directions from
/// [`SplitMix64`] seeded with `rng_seed`).
pub fn sphere_seeds(count: usize, rng_seed: u64) -> Vec<Point<3>> {
    let mut rng = SplitMix64::new(rng_seed);
    (0..count).map(|_| rng.unit_vector().to_array()).collect()
}

/// Wall-clock times of one pass.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PassTiming {
    /// Seed BVH and neighbour lists.
    pub neighbour_search: Duration,
    /// Clipping and integration.
    pub diagram: Duration,
}

impl PassTiming {
    /// The whole pass.
    pub fn total(&self) -> Duration {
        self.neighbour_search + self.diagram
    }
}

/// One RVD + centroid pass of `seeds` on `surface`, timed; on the current rayon pool.
pub fn time_cvt_pass<const D: usize>(
    surface: &Surface<D>,
    seeds: &[Point<D>],
    config: &RvdConfig,
) -> Result<(CvtMoments<D>, PassTiming), RvdError> {
    let start = Instant::now();
    let rvd = RestrictedVoronoi::new(surface, seeds, config)?;
    let built = Instant::now();
    let cvt = rvd.cvt();
    let done = Instant::now();
    Ok((
        cvt,
        PassTiming {
            neighbour_search: built - start,
            diagram: done - built,
        },
    ))
}
