//! Local signed volumes: the entry points [`local_volumes`], [`local_volumes_about`] and
//! [`local_volumes_with_jacobian`], and the evaluator the optimiser reuses (the `S_adv` side
//! is computed once, the `S_new` side each time its vertices move).

use std::sync::Mutex;

use glam::DVec3;
use meniscus_mesh::TriMesh;
use meniscus_rvd::{Diagram, RestrictedVoronoi, RvdConfig, Surface, VoronoiSeeds};
use rayon::prelude::*;

use crate::cells::{CellIntegrator, CellSides, GatherScratch, JacobianInput, gather};
use crate::sparse::SparseRows;
use crate::walls::{
    BetweenFace, ClosingCounts, SurfaceView, WallInput, between_face_volume, wall_volume,
};
use crate::{SurfaceRole, VolumeError};

/// The local signed volumes of a pair of surfaces (see the crate documentation for the exact
/// definition).
#[derive(Clone, Debug, PartialEq)]
pub struct LocalVolumes {
    /// `V_i` per seed, in seed order.
    pub volumes: Vec<f64>,
    /// The common origin `o` of the cone volumes.
    pub origin: DVec3,
    /// `V(S_new)` by [`TriMesh::signed_volume`] (independent of the diagram).
    pub volume_new: f64,
    /// `V(S_adv)` by [`TriMesh::signed_volume`].
    pub volume_adv: f64,
    /// Number of walls (seed pairs whose arcs appear on either surface).
    pub walls: usize,
    /// The closing paths used, summed over all walls.
    pub closings: ClosingCounts,
    /// Seeds with a wall closed by an approximate path (rule 3 or an unpaired end), in
    /// increasing order: their `V_i` is not exactly the volume between the surfaces in the
    /// cell (the sum over all cells still is).
    pub inexact_cells: Vec<u32>,
}

impl LocalVolumes {
    /// `Σ_i V_i`, summed in seed order.
    pub fn sum(&self) -> f64 {
        self.volumes.iter().sum()
    }

    /// `Σ_i V_i²`, summed in seed order.
    pub fn sum_of_squares(&self) -> f64 {
        self.volumes.iter().map(|v| v * v).sum()
    }

    /// Root mean square of the `V_i` (0 without seeds).
    pub fn rms(&self) -> f64 {
        if self.volumes.is_empty() {
            0.0
        } else {
            (self.sum_of_squares() / self.volumes.len() as f64).sqrt()
        }
    }

    /// `V(S_new) − V(S_adv)`, which [`LocalVolumes::sum`] equals up to rounding.
    pub fn volume_difference(&self) -> f64 {
        self.volume_new - self.volume_adv
    }
}

/// `∂V_i/∂d_k`: how the local volume of seed `i` changes when vertex `k` of `S_new` moves by
/// `d_k` along its direction `n_k` (cells held fixed). Row `i` holds the vertices whose hat
/// function meets the cell of seed `i` on `S_new`.
#[derive(Clone, Debug, PartialEq)]
pub struct VolumeJacobian {
    pub(crate) rows: SparseRows,
}

impl VolumeJacobian {
    /// Number of rows (seeds).
    pub fn row_count(&self) -> usize {
        self.rows.row_count()
    }

    /// Number of columns (vertices of `S_new`).
    pub fn column_count(&self) -> usize {
        self.rows.column_count()
    }

    /// Row `i`: `(vertex, ∂V_i/∂d_vertex)`, sorted by vertex.
    pub fn row(&self, i: usize) -> impl Iterator<Item = (u32, f64)> + '_ {
        self.rows.row(i)
    }

    /// The entry `∂V_i/∂d_k` (zero when not stored).
    pub fn get(&self, i: usize, k: usize) -> f64 {
        self.rows.get(i, k)
    }
}

/// The local volumes of `s_new` against `s_adv` in the Voronoi cells of `seeds`, with the
/// origin at the centre of the bounding box of both surfaces' vertices.
///
/// Both surfaces should be closed and outward oriented for the volumes to mean what the crate
/// documentation says; soups are accepted (their walls may need approximate closings, which
/// [`LocalVolumes::closings`] counts). Fails on an empty seed set, a non-finite seed or
/// vertex, a surface without triangles, a triangle with a missing vertex, or a failure of the
/// diagram (naming the surface).
pub fn local_volumes(
    s_new: &TriMesh,
    s_adv: &TriMesh,
    seeds: &[DVec3],
) -> Result<LocalVolumes, VolumeError> {
    check_inputs(s_new, s_adv, seeds)?;
    local_volumes_about(s_new, s_adv, seeds, default_origin(s_new, s_adv))
}

/// Like [`local_volumes`] with the origin `o` of the cone volumes given. The volumes do not
/// depend on `o` except in [`LocalVolumes::inexact_cells`] (and by rounding); the sum over
/// cells never does. Also fails on a non-finite origin.
pub fn local_volumes_about(
    s_new: &TriMesh,
    s_adv: &TriMesh,
    seeds: &[DVec3],
    origin: DVec3,
) -> Result<LocalVolumes, VolumeError> {
    check_inputs(s_new, s_adv, seeds)?;
    if !origin.is_finite() {
        return Err(VolumeError::NonFiniteOrigin);
    }
    let evaluator = Evaluator::new(s_adv, seeds, origin, None)?;
    Ok(evaluator.evaluate(s_new, None, &[])?.volumes)
}

/// Like [`local_volumes`], with the Jacobian of the volumes with respect to moving each
/// vertex `k` of `s_new` along `directions[k]` (for instance its unit normal). Also fails if
/// `directions` does not have one entry per vertex of `s_new`, or one is not finite.
pub fn local_volumes_with_jacobian(
    s_new: &TriMesh,
    s_adv: &TriMesh,
    seeds: &[DVec3],
    directions: &[DVec3],
) -> Result<(LocalVolumes, VolumeJacobian), VolumeError> {
    check_inputs(s_new, s_adv, seeds)?;
    check_directions(s_new, directions)?;
    let evaluator = Evaluator::new(s_adv, seeds, default_origin(s_new, s_adv), None)?;
    let evaluation = evaluator.evaluate(s_new, Some(directions), &[])?;
    let jacobian = evaluation
        .jacobian
        .expect("asked for the Jacobian, so it is there");
    Ok((evaluation.volumes, jacobian))
}

pub(crate) fn check_directions(s_new: &TriMesh, directions: &[DVec3]) -> Result<(), VolumeError> {
    VolumeError::check_length(
        "directions (one per vertex of S_new)",
        s_new.vertex_count(),
        directions.len(),
    )?;
    if directions.iter().any(|d| !d.is_finite()) {
        return Err(VolumeError::BadConfig {
            field: "directions",
            expected: "finite vectors",
        });
    }
    Ok(())
}

/// The centre of the bounding box of both surfaces' vertices.
pub(crate) fn default_origin(s_new: &TriMesh, s_adv: &TriMesh) -> DVec3 {
    match (s_new.bounding_box(), s_adv.bounding_box()) {
        (Some((a, b)), Some((c, d))) => 0.5 * (a.min(c) + b.max(d)),
        (Some((a, b)), None) | (None, Some((a, b))) => 0.5 * (a + b),
        (None, None) => DVec3::ZERO,
    }
}

/// Validates what both entry points need, naming the first problem.
pub(crate) fn check_inputs(
    s_new: &TriMesh,
    s_adv: &TriMesh,
    seeds: &[DVec3],
) -> Result<(), VolumeError> {
    if seeds.is_empty() {
        return Err(VolumeError::NoSeeds);
    }
    if let Some(seed) = seeds.iter().position(|p| !p.is_finite()) {
        return Err(VolumeError::NonFiniteSeed { seed });
    }
    for (mesh, surface) in [(s_new, SurfaceRole::New), (s_adv, SurfaceRole::Advected)] {
        check_mesh(mesh, surface)?;
    }
    Ok(())
}

pub(crate) fn check_mesh(mesh: &TriMesh, surface: SurfaceRole) -> Result<(), VolumeError> {
    if mesh.triangle_count() == 0 {
        return Err(VolumeError::EmptySurface { surface });
    }
    if let Some(vertex) = mesh.positions().iter().position(|p| !p.is_finite()) {
        return Err(VolumeError::NonFiniteVertex { surface, vertex });
    }
    let n = mesh.vertex_count();
    for (triangle, tri) in mesh.triangles().iter().enumerate() {
        if let Some(&vertex) = tri.iter().find(|&&v| v as usize >= n) {
            return Err(VolumeError::BadTriangle {
                surface,
                triangle,
                vertex,
            });
        }
    }
    Ok(())
}

/// One evaluation of the local volumes of some `S_new` (less the cells' sources when the
/// evaluator has them).
#[derive(Clone)]
pub(crate) struct Evaluation {
    pub volumes: LocalVolumes,
    pub jacobian: Option<VolumeJacobian>,
    /// Per vertex of `S_new`, the seed found nearest
    /// ([`meniscus_rvd::RestrictedVoronoi::nearest_seeds`]): the guesses for the diagrams
    /// of the same surface moved a little.
    pub nearest_seeds: Vec<u32>,
}

/// The fixed side of the computation: seeds, origin and the `S_adv` contributions.
pub(crate) struct Evaluator<'a> {
    seeds: Vec<DVec3>,
    /// The seeds prepared once for the diagrams on `S_adv` and on every moved `S_new`.
    prepared: Prepared<'a>,
    origin: DVec3,
    adv: CellSides,
    adv_mesh: &'a TriMesh,
    volume_adv: f64,
    /// Whether the evaluations subtract the cells' sources (`source` of `adv`'s cells).
    with_sources: bool,
    /// The gathering's large lists, kept from evaluation to evaluation (only the speed
    /// depends on them).
    scratch: Mutex<GatherScratch>,
}

impl<'a> Evaluator<'a> {
    /// Computes the diagram of the seeds on `s_adv` once (inputs already checked), with the
    /// cells' shares of `sources` (one per triangle of `s_adv`, checked) when given: every
    /// evaluation then gives `V_i − σ_i`.
    pub fn new(
        s_adv: &'a TriMesh,
        seeds: &[DVec3],
        origin: DVec3,
        sources: Option<&[f64]>,
    ) -> Result<Self, VolumeError> {
        let seed_points: Vec<[f64; 3]> = seeds.iter().map(|p| p.to_array()).collect();
        // A bad seed is reported against S_adv, the first surface it meets.
        let prepared =
            VoronoiSeeds::new(&seed_points, &RvdConfig::default()).map_err(|source| {
                VolumeError::Rvd {
                    surface: SurfaceRole::Advected,
                    source,
                }
            })?;
        Self::with_prepared(
            s_adv,
            seeds,
            Prepared::Owned(Box::new(prepared)),
            None,
            origin,
            sources,
        )
    }

    /// [`Self::new`] with `seeds` already prepared (`prepared`, whose points they are) and,
    /// when the caller has it, their stored diagram on `s_adv` (`stored_adv`, read instead of
    /// computed; [`VolumeError::ForeignDiagram`] if it is not that one).
    pub fn with_prepared(
        s_adv: &'a TriMesh,
        seeds: &[DVec3],
        prepared: Prepared<'a>,
        stored_adv: Option<&Diagram<'_, 3>>,
        origin: DVec3,
        sources: Option<&[f64]>,
    ) -> Result<Self, VolumeError> {
        let pieces = match stored_adv {
            Some(diagram) => PiecesFrom::Stored(prepared.get(), diagram),
            None => PiecesFrom::Kernel(prepared.get(), &[]),
        };
        let mut scratch = GatherScratch::default();
        let (adv, _) = surface_cells(
            s_adv,
            SurfaceRole::Advected,
            seeds,
            pieces,
            &CellIntegrator {
                origin,
                jacobian: None,
                sources,
            },
            &mut scratch,
        )?;
        Ok(Self {
            seeds: seeds.to_vec(),
            prepared,
            origin,
            adv,
            adv_mesh: s_adv,
            volume_adv: s_adv.signed_volume(),
            with_sources: sources.is_some(),
            scratch: Mutex::new(scratch),
        })
    }

    /// The origin of the cone volumes.
    pub fn origin(&self) -> DVec3 {
        self.origin
    }

    /// The local volumes of `s_new` (checked by the caller), with the Jacobian along
    /// `directions` when given; each vertex's cell is searched from its seed in `hints` (see
    /// [`meniscus_rvd::RestrictedVoronoi::with_nearest_hints`]: only the speed depends on
    /// them).
    pub fn evaluate(
        &self,
        s_new: &TriMesh,
        directions: Option<&[DVec3]>,
        hints: &[u32],
    ) -> Result<Evaluation, VolumeError> {
        let area_vectors: Vec<DVec3>;
        let jacobian_input = match directions {
            Some(directions) => {
                area_vectors = (0..s_new.triangle_count())
                    .map(|t| {
                        let [a, b, c] = s_new.triangle_corners(t);
                        0.5 * (b - a).cross(c - a)
                    })
                    .collect();
                Some(JacobianInput {
                    directions,
                    area_vectors: &area_vectors,
                })
            }
            None => None,
        };
        // A poisoned lock only means another evaluation panicked: buffers hold no results.
        let (new, nearest_seeds) = surface_cells(
            s_new,
            SurfaceRole::New,
            &self.seeds,
            PiecesFrom::Kernel(self.prepared.get(), hints),
            &CellIntegrator {
                origin: self.origin,
                jacobian: jacobian_input.as_ref(),
                sources: None,
            },
            &mut self
                .scratch
                .lock()
                .unwrap_or_else(|poisoned| poisoned.into_inner()),
        )?;
        let n = self.seeds.len();
        let input = WallInput {
            seeds: &self.seeds,
            origin: self.origin,
            new: SurfaceView {
                cells: &new,
                mesh: s_new,
            },
            adv: SurfaceView {
                cells: &self.adv,
                mesh: self.adv_mesh,
            },
        };
        // Per seed: its cone difference plus its walls with larger neighbours, in runs of
        // seeds whose walls are listed end to end (a list per seed cost an allocation each).
        let runs: Vec<WallRun> = (0..n.div_ceil(SEEDS_PER_WALL_RUN))
            .into_par_iter()
            .map(|r| {
                let seeds = r * SEEDS_PER_WALL_RUN..n.min((r + 1) * SEEDS_PER_WALL_RUN);
                let mut run = WallRun::with_capacity(seeds.len());
                for i in seeds {
                    self.cell_walls(&input, i, &mut run);
                }
                run
            })
            .collect();
        let mut volumes: Vec<f64> = runs.iter().flat_map(|r| r.values.iter().copied()).collect();
        let mut closings = ClosingCounts::default();
        let mut inexact = vec![false; n];
        let mut walls = 0;
        let mut between: Vec<BetweenFace> = Vec::new();
        let mut i = 0;
        for run in &runs {
            between.extend_from_slice(&run.between);
            walls += run.walls.len();
            closings.add(&run.closings);
            let mut first = 0;
            for &end in &run.wall_ends {
                for wall in &run.walls[first..end as usize] {
                    volumes[wall.neighbour as usize] -= wall.volume;
                    if !wall.exact {
                        inexact[i] = true;
                        inexact[wall.neighbour as usize] = true;
                    }
                }
                first = end as usize;
                i += 1;
            }
        }
        // Faces between the surfaces, each once (the first finding in seed order decides).
        between.sort_by_key(|f| f.seeds);
        between.dedup_by_key(|f| f.seeds);
        for face in &between {
            let [a, b] = face.seeds.map(|s| s as usize);
            match between_face_volume(&input, face) {
                Some(w) => {
                    volumes[a] += w;
                    volumes[b] -= w;
                    walls += 1;
                    closings.between_faces += 1;
                }
                None => {
                    closings.direct += 1;
                    inexact[a] = true;
                    inexact[b] = true;
                }
            }
        }
        if self.with_sources {
            for (v, cell) in volumes.iter_mut().zip(self.adv.iter()) {
                *v -= cell.source;
            }
        }
        let jacobian = jacobian_input.map(|_| VolumeJacobian {
            rows: SparseRows::from_rows(s_new.vertex_count(), new.iter().map(|c| c.jacobian)),
        });
        self.scratch
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
            .recycle(new);
        Ok(Evaluation {
            volumes: LocalVolumes {
                volumes,
                origin: self.origin,
                volume_new: s_new.signed_volume(),
                volume_adv: self.volume_adv,
                walls,
                closings,
                inexact_cells: (0..n as u32).filter(|&i| inexact[i as usize]).collect(),
            },
            jacobian,
            nearest_seeds,
        })
    }

    /// `cone_new − cone_adv + Σ_{j>i} W_ij` for seed `i`, its walls and their closing
    /// counts, appended to `run` as its next seed.
    fn cell_walls(&self, input: &WallInput<'_>, i: usize, run: &mut WallRun) {
        let (new, adv) = (input.new.cells.cell(i), input.adv.cells.cell(i));
        let mut value = new.cone - adv.cone;
        // Every neighbour j > i with an arc on either surface, in increasing order: the
        // union of the two surfaces' pair lists, each sorted by neighbour.
        let (mut a, mut b) = (new.pairs.iter().peekable(), adv.pairs.iter().peekable());
        while let Some(j) = match (a.peek(), b.peek()) {
            (Some(p), Some(q)) => Some(p.neighbour.min(q.neighbour)),
            (Some(p), None) => Some(p.neighbour),
            (None, Some(q)) => Some(q.neighbour),
            (None, None) => None,
        } {
            a.next_if(|p| p.neighbour == j);
            b.next_if(|q| q.neighbour == j);
            let (w, c) = wall_volume(input, i, j as usize, &mut run.between);
            value += w;
            run.closings.add(&c);
            run.walls.push(Wall {
                neighbour: j,
                volume: w,
                exact: c.is_exact(),
            });
        }
        run.values.push(value);
        run.wall_ends.push(run.walls.len() as u32);
    }
}

/// Seeds per parallel work item of the walls.
const SEEDS_PER_WALL_RUN: usize = 256;

/// The walls of a run of consecutive seeds, in seed order.
struct WallRun {
    /// Per seed: `cone_new − cone_adv + Σ_{j>i} W_ij`.
    values: Vec<f64>,
    /// Every seed's walls, end to end.
    walls: Vec<Wall>,
    /// Per seed: where its walls end in `walls`.
    wall_ends: Vec<u32>,
    closings: ClosingCounts,
    /// Faces between the surfaces, as the walls found them (in seed order).
    between: Vec<BetweenFace>,
}

impl WallRun {
    /// Room for `seeds` seeds of a few walls each.
    fn with_capacity(seeds: usize) -> Self {
        WallRun {
            values: Vec::with_capacity(seeds),
            walls: Vec::with_capacity(WALLS_PER_SEED * seeds),
            wall_ends: Vec::with_capacity(seeds),
            closings: ClosingCounts::default(),
            between: Vec::new(),
        }
    }
}

/// Walls per seed a [`WallRun`] is first sized for (a cell of a remeshed surface has about
/// six neighbours, half of them larger).
const WALLS_PER_SEED: usize = 4;

/// The seeds of an [`Evaluator`], prepared for the kernel: its own, or a caller's.
pub(crate) enum Prepared<'a> {
    Owned(Box<VoronoiSeeds<3>>),
    Borrowed(&'a VoronoiSeeds<3>),
}

impl Prepared<'_> {
    fn get(&self) -> &VoronoiSeeds<3> {
        match self {
            Prepared::Owned(seeds) => seeds,
            Prepared::Borrowed(seeds) => seeds,
        }
    }
}

/// The wall of a seed `i` with a neighbour `j > i`.
struct Wall {
    neighbour: u32,
    /// `W_ij`, seen from cell `i`.
    volume: f64,
    /// Whether every closing path was exact.
    exact: bool,
}

/// The per-cell contributions of one surface, from a diagram computed here or a stored one
/// (see [`PiecesFrom`]): the same bits either way; with the seed found nearest to each vertex
/// when the diagram was computed here (empty otherwise).
fn surface_cells(
    mesh: &TriMesh,
    role: SurfaceRole,
    seeds: &[DVec3],
    pieces: PiecesFrom<'_>,
    integrator: &CellIntegrator<'_>,
    scratch: &mut GatherScratch,
) -> Result<(CellSides, Vec<u32>), VolumeError> {
    let rvd_error = |source| VolumeError::Rvd {
        surface: role,
        source,
    };
    match pieces {
        PiecesFrom::Stored(prepared, diagram) => {
            // Checked against the mesh itself: the same bits as the diagram's surface make
            // the same surface, validated when the diagram was computed.
            check_stored(diagram, mesh, prepared, role)?;
            Ok((gather(diagram, seeds, integrator, scratch), Vec::new()))
        }
        PiecesFrom::Kernel(prepared, hints) => {
            let surface = Surface::from_mesh(mesh).map_err(rvd_error)?;
            let rvd = RestrictedVoronoi::with_seeds(&surface, prepared).with_nearest_hints(hints);
            let cells = gather(&rvd, seeds, integrator, scratch);
            Ok((cells, rvd.nearest_seeds()))
        }
    }
}

/// Where a surface's pieces come from.
#[derive(Clone, Copy)]
enum PiecesFrom<'p> {
    /// A diagram of the prepared seeds computed on the surface, each vertex's cell searched
    /// from its seed in the hints.
    Kernel(&'p VoronoiSeeds<3>, &'p [u32]),
    /// A stored diagram of the prepared seeds, said to be on the surface (checked).
    Stored(&'p VoronoiSeeds<3>, &'p Diagram<'p, 3>),
}

/// `Ok` when `diagram` is that of `prepared`'s points on `mesh` (the same bits), else
/// [`VolumeError::ForeignDiagram`] naming the first difference.
fn check_stored(
    diagram: &Diagram<'_, 3>,
    mesh: &TriMesh,
    prepared: &VoronoiSeeds<3>,
    role: SurfaceRole,
) -> Result<(), VolumeError> {
    let bits = |p: [f64; 3]| p.map(f64::to_bits);
    let theirs = diagram.surface();
    let difference = first_mismatch("seed", diagram.seeds(), prepared.points(), |a, b| {
        bits(*a) == bits(*b)
    })
    .or_else(|| {
        first_mismatch("vertex", theirs.points(), mesh.positions(), |a, b| {
            bits(*a) == bits(b.to_array())
        })
    })
    .or_else(|| {
        first_mismatch("triangle", theirs.triangles(), mesh.triangles(), |a, b| {
            a == b
        })
    });
    match difference {
        None => Ok(()),
        Some((what, index)) => Err(VolumeError::ForeignDiagram {
            surface: role,
            what,
            index,
        }),
    }
}

/// `(what, None)` when `a` and `b` differ in length, `(what, Some(k))` for the first `k`
/// where they differ, `None` when they agree.
fn first_mismatch<A, B>(
    what: &'static str,
    a: &[A],
    b: &[B],
    same: impl Fn(&A, &B) -> bool,
) -> Option<(&'static str, Option<usize>)> {
    if a.len() != b.len() {
        return Some((what, None));
    }
    a.iter()
        .zip(b)
        .position(|(x, y)| !same(x, y))
        .map(|k| (what, Some(k)))
}
