//! [`CvtDomain`]: a surface prepared for CVT in `R^D` (3 or 6), with its projector, lifting
//! scale and density; one RVD evaluation, seed placement on the surface, and the Lloyd step.

use std::time::Instant;

use glam::DVec3;
use meniscus_mesh::TriMesh;
use std::sync::Mutex;

use meniscus_rvd::{
    CvtMoments, DensityCvtIntegrator, Point, RestrictedVoronoi, RvdConfig, Surface, VoronoiSeeds,
    spatial_part,
};

use crate::{CvtError, Density, Projection, SurfaceProjector, capped_lift_scales};

/// A mesh prepared for CVT in `R^D`: its RVD surface (the mesh itself for `D = 3`, the mesh
/// lifted to `(x, s·n)` for `D = 6`), a [`SurfaceProjector`] on the 3-D mesh, the lifting
/// scale `s` and an optional per-vertex density. Build it once per optimisation: the surface
/// does not change while the seeds move.
///
/// A point of `R^D` is on the surface when its spatial part is a point of the mesh and, for
/// `D = 6`, its last three coordinates are `s` times the interpolated normal there
/// ([`SurfaceProjector::normal`]).
pub struct CvtDomain<const D: usize> {
    surface: Surface<D>,
    projector: SurfaceProjector,
    lift_scale: f64,
    /// Per-vertex lifting scales when capped ([`crate::capped_lift_scales`]); `None`: every
    /// vertex and seed is lifted with `lift_scale`.
    vertex_scales: Option<Vec<f64>>,
    density: Option<Vec<f64>>,
    rvd: RvdConfig,
    area: f64,
    /// The last evaluation's seeds, prepared for the kernel, and the seed each surface
    /// vertex was found nearest to: the next evaluation moves them ([`VoronoiSeeds::moved`])
    /// instead of preparing its seeds from scratch, and starts each vertex's search from that
    /// seed ([`RestrictedVoronoi::with_nearest_hints`]). Only a speed-up: the results are the
    /// same bits either way.
    last: Mutex<Option<LastEvaluation<D>>>,
}

/// What [`CvtDomain::evaluate`] keeps of its last diagram.
struct LastEvaluation<const D: usize> {
    seeds: VoronoiSeeds<D>,
    nearest: Vec<u32>,
}

/// Spare neighbours the CVT keeps per seed ([`RvdConfig::spare_neighbours`]): the seeds
/// move by a fraction of their spacing per iteration, which 12 more than the 20 listed
/// cover for several iterations.
const CVT_SPARE_NEIGHBOURS: usize = 12;

impl CvtDomain<3> {
    /// The isotropic domain of `mesh`. Fails on an empty mesh, a non-finite vertex, a bad
    /// index or a zero area.
    pub fn isotropic(mesh: &TriMesh) -> Result<Self, CvtError> {
        let projector = SurfaceProjector::new(mesh)?;
        Self::build(Surface::from_mesh(mesh)?, projector, 0.0)
    }
}

impl CvtDomain<6> {
    /// The anisotropic domain of `mesh` lifted with scale `s = lift_scale` (a length; see
    /// [`crate::Dimension::Anisotropic`] for the usual choice). Fails like
    /// [`CvtDomain::isotropic`], and on a negative or non-finite scale.
    pub fn anisotropic(mesh: &TriMesh, lift_scale: f64) -> Result<Self, CvtError> {
        Self::anisotropic_capped(mesh, lift_scale, None)
    }

    /// [`CvtDomain::anisotropic`] with the scale capped per vertex where the surface bends
    /// sharply ([`crate::capped_lift_scales`] with `max_scaled_curvature`, positive and
    /// finite); `None` is [`CvtDomain::anisotropic`]. A seed on a triangle is lifted with
    /// the barycentric blend of its corners' scales. Fails like [`CvtDomain::anisotropic`],
    /// and on a cap that is not positive and finite.
    pub fn anisotropic_capped(
        mesh: &TriMesh,
        lift_scale: f64,
        max_scaled_curvature: Option<f64>,
    ) -> Result<Self, CvtError> {
        if !(lift_scale.is_finite() && lift_scale >= 0.0) {
            return Err(CvtError::BadConfig {
                field: "lift_scale",
            });
        }
        if max_scaled_curvature.is_some_and(|c| !(c.is_finite() && c > 0.0)) {
            return Err(CvtError::BadConfig {
                field: "max_scaled_curvature",
            });
        }
        let projector = SurfaceProjector::new(mesh)?;
        match max_scaled_curvature {
            None => Self::build(Surface::lifted(mesh, lift_scale)?, projector, lift_scale),
            Some(cap) => {
                let scales = capped_lift_scales(mesh, lift_scale, cap);
                let surface = Surface::lifted_with_scales(mesh, &scales)?;
                let mut domain = Self::build(surface, projector, lift_scale)?;
                domain.vertex_scales = Some(scales);
                Ok(domain)
            }
        }
    }
}

impl<const D: usize> CvtDomain<D> {
    fn build(
        surface: Surface<D>,
        projector: SurfaceProjector,
        lift_scale: f64,
    ) -> Result<Self, CvtError> {
        let area = surface.area();
        if !(area > 0.0 && area.is_finite()) {
            return Err(CvtError::DegenerateMesh { area });
        }
        Ok(Self {
            surface,
            projector,
            lift_scale,
            vertex_scales: None,
            density: None,
            rvd: RvdConfig {
                spare_neighbours: CVT_SPARE_NEIGHBOURS,
                ..RvdConfig::default()
            },
            area,
            last: Mutex::new(None),
        })
    }

    /// Adds the density a [`crate::CvtConfig`] names: nothing for [`Density::Uniform`], the
    /// per-vertex values otherwise (see [`Self::with_density`]).
    pub fn with_density_of(self, density: &Density) -> Result<Self, CvtError> {
        match density {
            Density::Uniform => Ok(self),
            Density::PerVertex(values) => self.with_density(values.clone()),
        }
    }

    /// Adds a density, one value per mesh vertex (finite, at least 0).
    pub fn with_density(mut self, density: Vec<f64>) -> Result<Self, CvtError> {
        let expected = self.surface.points().len();
        if density.len() != expected {
            return Err(CvtError::DensityLength {
                expected,
                found: density.len(),
            });
        }
        DensityCvtIntegrator::try_new(&self.surface, &density)?;
        self.density = Some(density);
        Ok(self)
    }

    /// Replaces the RVD kernel's tuning (speed only, not results).
    pub fn with_rvd_config(mut self, rvd: RvdConfig) -> Self {
        self.rvd = rvd;
        self
    }

    /// The RVD surface in `R^D`.
    pub fn surface(&self) -> &Surface<D> {
        &self.surface
    }

    /// The projector on the 3-D mesh.
    pub fn projector(&self) -> &SurfaceProjector {
        &self.projector
    }

    /// The lifting scale `s` (0 for `D = 3`; with a cap, the scale where the surface does
    /// not bend sharply, the largest of the vertex scales).
    pub fn lift_scale(&self) -> f64 {
        self.lift_scale
    }

    /// Area of the surface in `R^D` (the `A` of the normalised energy `F · N / A²`).
    pub fn area(&self) -> f64 {
        self.area
    }

    /// `F · N / A²` for `seeds` seeds of energy `energy`.
    pub fn normalised_energy(&self, energy: f64, seeds: usize) -> f64 {
        energy * seeds as f64 / (self.area * self.area)
    }

    /// `seeds` prepared for the kernel with the domain's configuration, moved from the last
    /// evaluation's when it had as many ([`VoronoiSeeds::moved`]: the same bits as a fresh
    /// preparation, cheaper when they moved little), for diagrams of seeds near the
    /// optimiser's result (the conformation check's). The domain keeps its own.
    pub fn prepared_seeds(&self, seeds: &[Point<D>]) -> Result<VoronoiSeeds<D>, CvtError> {
        let last = self
            .last
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        Ok(match last.as_ref() {
            Some(previous) if previous.seeds.len() == seeds.len() => {
                previous.seeds.moved(seeds, &self.rvd)?
            }
            _ => VoronoiSeeds::new(seeds, &self.rvd)?,
        })
    }

    /// One RVD evaluation: mass, centroid, energy and gradient of every cell (with the
    /// density if there is one).
    pub fn evaluate(&self, seeds: &[Point<D>]) -> Result<CvtMoments<D>, CvtError> {
        // A poisoned lock only means another evaluation panicked: its cache is still sound.
        let mut last = self
            .last
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        let (prepared, hints) = match last.take() {
            Some(previous) if previous.seeds.len() == seeds.len() => {
                (previous.seeds.moved(seeds, &self.rvd)?, previous.nearest)
            }
            _ => (VoronoiSeeds::new(seeds, &self.rvd)?, Vec::new()),
        };
        let (moments, nearest) = {
            let rvd =
                RestrictedVoronoi::with_seeds(&self.surface, &prepared).with_nearest_hints(&hints);
            let moments = match &self.density {
                None => rvd.cvt(),
                Some(rho) => {
                    rvd.cvt_with_density(&DensityCvtIntegrator::try_new(&self.surface, rho)?)
                }
            };
            (moments, rvd.nearest_seeds())
        };
        *last = Some(LastEvaluation {
            seeds: prepared,
            nearest,
        });
        Ok(moments)
    }

    /// The point of the surface in `R^D` over the mesh point nearest to the spatial part `x`,
    /// with that projection; the search starts from triangle `hint` when given. `None` if
    /// `x` is not finite.
    pub fn place(&self, x: DVec3, hint: Option<u32>) -> Option<(Point<D>, Projection)> {
        let p = match hint {
            Some(h) => self.projector.project_from(x, h)?,
            None => self.projector.project(x)?,
        };
        Some((self.lift(&p), p))
    }

    /// The point of the surface in `R^D` over a mesh point.
    pub fn lift(&self, p: &Projection) -> Point<D> {
        let mut out = [0.0; D];
        out[..3].copy_from_slice(&p.point.to_array());
        if D >= 6 {
            let scale = match &self.vertex_scales {
                None => self.lift_scale,
                Some(scales) => self.projector.interpolate(p, scales),
            };
            let n = self.projector.normal(p) * scale;
            out[3..6].copy_from_slice(&n.to_array());
        }
        out
    }

    /// Places every point's spatial part on the surface ([`Self::place`]), in parallel.
    /// `hints` holds one triangle per point (any value, `u32::MAX` for none) and receives the
    /// triangles found. Fails on a non-finite point, naming it.
    pub fn place_all(
        &self,
        points: &[Point<D>],
        hints: &mut [u32],
    ) -> Result<Vec<Point<D>>, CvtError> {
        let spatial: Vec<DVec3> = points.iter().map(spatial_part).collect();
        let found = self.projector.project_all_from(&spatial, hints);
        let mut out = Vec::with_capacity(points.len());
        for (seed, (slot, hint)) in found.into_iter().zip(hints.iter_mut()).enumerate() {
            let p = slot.ok_or(CvtError::NonFiniteSeed { seed })?;
            *hint = p.triangle;
            out.push(self.lift(&p));
        }
        Ok(out)
    }

    /// One Lloyd step: evaluates the RVD of `seeds`, moves every seed to its cell's centroid
    /// and places that on the surface ([`Self::place_all`], spatial part projected, re-lifted
    /// in 6-D). An empty cell keeps its seed (placed on the surface). In 3-D the energy never
    /// increases: the centroid minimises the energy of its cell, and the nearest surface point
    /// to the centroid is at least as good as any other surface point, the old seed included.
    pub fn lloyd_step(
        &self,
        seeds: &[Point<D>],
        hints: &mut [u32],
    ) -> Result<LloydStep<D>, CvtError> {
        self.lloyd_step_relaxed(seeds, hints, 1.0)
    }

    /// An over-relaxed Lloyd step: each seed `p` moves to the surface point nearest to
    /// `p + omega (c − p)`, `c` its cell's centroid (`omega = 1` is [`CvtDomain::lloyd_step`]).
    /// Over-relaxation (`1 < omega < 2`) speeds up the slow, long-wavelength modes of Lloyd's
    /// iteration, but may raise the energy of one step. Fails like [`CvtDomain::lloyd_step`].
    pub fn lloyd_step_relaxed(
        &self,
        seeds: &[Point<D>],
        hints: &mut [u32],
        omega: f64,
    ) -> Result<LloydStep<D>, CvtError> {
        let t0 = Instant::now();
        let moments = self.evaluate(seeds)?;
        let t1 = Instant::now();
        let seeds = self.place_all(&relaxed_targets(seeds, &moments.centroids, omega), hints)?;
        let t2 = Instant::now();
        Ok(LloydStep {
            seeds,
            centroids: moments.centroids,
            energy: moments.energy,
            gradient_norm: gradient_norm(&moments.gradient),
            rvd_seconds: (t1 - t0).as_secs_f64(),
            projection_seconds: (t2 - t1).as_secs_f64(),
        })
    }
}

/// The outcome of [`CvtDomain::lloyd_step`].
#[derive(Clone, Debug, PartialEq)]
pub struct LloydStep<const D: usize> {
    /// The moved seeds, on the surface.
    pub seeds: Vec<Point<D>>,
    /// The cell centroids they moved towards (an empty cell's centroid is its seed); the
    /// seeds are their projections in a plain step. A centroid is the minimiser of its cell's energy over all of `R^D`, so these
    /// have a lower energy than [`LloydStep::seeds`] for the same cells: [`crate::optimise`]
    /// starts L-BFGS from them.
    pub centroids: Vec<Point<D>>,
    /// Energy of the seeds before the step.
    pub energy: f64,
    /// Gradient norm before the step.
    pub gradient_norm: f64,
    /// Seconds in the RVD.
    pub rvd_seconds: f64,
    /// Seconds projecting.
    pub projection_seconds: f64,
}

/// Where an over-relaxed Lloyd step sends each seed `p` before placing it on the surface:
/// `p + omega (c − p)`, `c` its cell's centroid.
pub(crate) fn relaxed_targets<const D: usize>(
    seeds: &[Point<D>],
    centroids: &[Point<D>],
    omega: f64,
) -> Vec<Point<D>> {
    seeds
        .iter()
        .zip(centroids)
        .map(|(p, c)| std::array::from_fn(|k| p[k] + omega * (c[k] - p[k])))
        .collect()
}

/// `‖g‖` over all coordinates, summed in seed order.
pub(crate) fn gradient_norm<const D: usize>(g: &[Point<D>]) -> f64 {
    g.iter()
        .flat_map(|p| p.iter())
        .map(|x| x * x)
        .sum::<f64>()
        .sqrt()
}
