//! `cargo xtask remesh-table [--quick] [--out DIR] [--only SHAPE[:COUNT],...]`: the
//! remeshing acceptance table of
//! issue 4. An icosphere, a torus, a dumbbell and a bumpy noisy blob, each a fine input of
//! about 300,000 triangles, are remeshed to 1k, 10k and 100k vertices (5 Lloyd + 30 L-BFGS,
//! isotropic, seeds drawn stratified by area). Every output is checked (closed, oriented,
//! manifold, the input's genus, every vertex on the input surface to
//! [`ON_SURFACE_RELATIVE`] of its bounding-box diagonal) and measured (angles, radius ratios,
//! valence-6 share, normalised CVT energy, Hausdorff distance, RVD evaluations, time). A
//! second table compares anisotropic (6-D) with isotropic remeshing on a long thin ellipsoid
//! and the dumbbell: the vertex count at which anisotropic remeshing reaches the Hausdorff
//! distance of isotropic remeshing at a given count, found by bisection.
//!
//! Writes `DIR/remeshing.md` and `DIR/remeshing.json` atomically (default DIR
//! `out/remesh-table`); fails after writing them if any check failed. `--quick` uses coarse
//! inputs and a few hundred vertices, for tests and CI; `--only` keeps the rows it names
//! ([`RowFilter`]), to rerun one or two rows while tuning.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use glam::DVec3;
use meniscus_cvt::{CvtConfig, Dimension, SurfaceProjector};
use meniscus_mesh::generators::{
    BumpyBlobParams, DumbbellParams, EllipsoidParams, TorusParams, bumpy_blob, dumbbell, ellipsoid,
    icosphere, torus,
};
use meniscus_mesh::measures::SurfaceMeasures;
use meniscus_mesh::{Openness, QualityReport, TriMesh};
use meniscus_pipeline::measure::hausdorff_distance;
use meniscus_pipeline::{RemeshConfig, remesh};
use serde::Serialize;

use crate::remesh::{GEOGRAM_ANISOTROPY_SCALE, Sampling};
use crate::{Args, workspace_root};

/// A remeshed vertex counts as on the input surface when its distance to it is at most this
/// times the input's bounding-box diagonal (issue 4).
pub const ON_SURFACE_RELATIVE: f64 = 1e-9;

/// geogram's figures after 5 Lloyd + 30 Newton iterations on the sphere and the torus at
/// 10k–200k vertices (issue 4): the bar the smooth shapes are judged against.
const GEOGRAM_MAX_NORMALISED_ENERGY: f64 = 0.1624;
const GEOGRAM_MIN_MEAN_RADIUS_RATIO: f64 = 0.979;
const GEOGRAM_MIN_PERCENT_VALENCE_6: f64 = 82.0;
/// The smallest vertex count geogram's figures were measured at.
const GEOGRAM_MIN_VERTICES: usize = 10_000;

/// geogram's `anisotropy` option of the anisotropic comparison (its documented example):
/// `s = 0.02 × 2 = 0.04` times the bounding-box diagonal.
const ANISOTROPY_OPTION: f64 = 2.0;

/// Never fewer seeds than this in the search.
const SEARCH_MIN_SEEDS: usize = 40;

/// Random seed of the initial sampling (the same for every case).
const SAMPLING_SEED: u64 = 1;

/// How big the table is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Scale {
    /// Inputs of about 300,000 triangles, 1k, 10k and 100k vertices.
    Full,
    /// Inputs of a few thousand triangles, a few hundred vertices (seconds).
    Quick,
}

impl Scale {
    fn vertex_counts(self) -> &'static [usize] {
        match self {
            Scale::Full => &[1_000, 10_000, 100_000],
            Scale::Quick => &[100, 400],
        }
    }

    /// Isotropic vertex counts of the anisotropic comparison.
    fn anisotropic_counts(self) -> &'static [usize] {
        match self {
            Scale::Full => &[2_000, 10_000],
            Scale::Quick => &[250],
        }
    }

    /// The bisection of the anisotropic count stops when its bracket `[lo, hi]` has
    /// `hi / lo` at most this.
    fn search_bracket(self) -> f64 {
        match self {
            Scale::Full => 1.1,
            Scale::Quick => 1.3,
        }
    }

    /// The bisection's lowest count, as a fraction of the isotropic count (`1 / this`).
    fn search_lowest_divisor(self) -> f64 {
        match self {
            Scale::Full => 32.0,
            Scale::Quick => 8.0,
        }
    }
}

/// A named input surface.
struct Shape {
    name: &'static str,
    /// Whether geogram's quality figures apply (the sphere and the torus).
    geogram_reference: bool,
    mesh: TriMesh,
}

fn generated(name: &str, mesh: Result<TriMesh, impl ToString>) -> Result<TriMesh, String> {
    mesh.map_err(|e| format!("{name}: {}", e.to_string()))
}

/// The four shapes of the quality table.
fn quality_shapes(scale: Scale) -> Result<Vec<Shape>, String> {
    // Edge lengths giving about 300,000 triangles (full) or 2,500–4,000 (quick).
    let (frequency, edge, dumbbell_edge) = match scale {
        Scale::Full => (120, 0.0105, 0.0035),
        Scale::Quick => (12, 0.1, 0.03),
    };
    Ok(vec![
        Shape {
            name: "icosphere",
            geogram_reference: true,
            mesh: icosphere(DVec3::ZERO, 1.0, frequency),
        },
        Shape {
            name: "torus",
            geogram_reference: true,
            mesh: generated(
                "torus",
                torus(&TorusParams {
                    minor_radius: 0.35,
                    target_edge: edge,
                    ..TorusParams::default()
                }),
            )?,
        },
        Shape {
            name: "dumbbell",
            geogram_reference: false,
            mesh: generated("dumbbell", dumbbell(&dumbbell_params(dumbbell_edge)))?,
        },
        Shape {
            name: "bumpy noisy blob",
            geogram_reference: false,
            mesh: generated(
                "blob",
                bumpy_blob(&BumpyBlobParams {
                    target_edge: edge,
                    radial_noise: 0.2,
                    tangential_noise: 0.2,
                    ..BumpyBlobParams::default()
                }),
            )?,
        },
    ])
}

fn dumbbell_params(target_edge: f64) -> DumbbellParams {
    DumbbellParams {
        target_edge,
        ..DumbbellParams::default()
    }
}

/// The two shapes of the anisotropic comparison.
fn anisotropic_shapes(scale: Scale) -> Result<Vec<Shape>, String> {
    let (ellipsoid_edge, dumbbell_edge) = match scale {
        Scale::Full => (0.006, 0.0035),
        Scale::Quick => (0.04, 0.03),
    };
    Ok(vec![
        Shape {
            name: "ellipsoid 1 × 0.1 × 0.1",
            geogram_reference: false,
            mesh: generated(
                "ellipsoid",
                ellipsoid(&EllipsoidParams {
                    center: DVec3::ZERO,
                    semi_axes: DVec3::new(1.0, 0.1, 0.1),
                    target_edge: ellipsoid_edge,
                }),
            )?,
        },
        Shape {
            name: "dumbbell",
            geogram_reference: false,
            mesh: generated("dumbbell", dumbbell(&dumbbell_params(dumbbell_edge)))?,
        },
    ])
}

/// What was checked on one output.
#[derive(Clone, Debug, Serialize)]
pub struct Checks {
    /// `None` if the output is a closed, oriented, edge- and vertex-manifold mesh, else why not.
    pub manifold_error: Option<String>,
    /// Whether its signed volume has the input's sign (both outward).
    pub same_orientation: bool,
    /// Components and total genus of the input.
    pub input_topology: (usize, i64),
    /// Components and total genus of the output.
    pub output_topology: (usize, i64),
    /// Largest distance of an output vertex to the input surface, over the input's diagonal.
    pub max_vertex_distance_relative: f64,
}

impl Checks {
    /// Whether every check passed.
    pub fn passed(&self) -> bool {
        self.manifold_error.is_none()
            && self.same_orientation
            && self.input_topology == self.output_topology
            && self.max_vertex_distance_relative <= ON_SURFACE_RELATIVE
    }

    fn summary(&self) -> String {
        if self.passed() {
            return "ok".into();
        }
        let mut failed = Vec::new();
        if let Some(e) = &self.manifold_error {
            failed.push(format!("not manifold: {e}"));
        }
        if !self.same_orientation {
            failed.push("orientation flipped".into());
        }
        if self.input_topology != self.output_topology {
            failed.push(format!(
                "(components, genus) {:?}, input {:?}",
                self.output_topology, self.input_topology
            ));
        }
        if self.max_vertex_distance_relative > ON_SURFACE_RELATIVE {
            failed.push(format!(
                "vertex off the surface by {:.2e} diag",
                self.max_vertex_distance_relative
            ));
        }
        failed.join("; ")
    }
}

/// One remeshing of the quality table.
#[derive(Clone, Debug, Serialize)]
pub struct QualityRow {
    /// Input shape.
    pub shape: String,
    /// Input triangles.
    pub input_triangles: usize,
    /// Seeds asked for.
    pub seeds: usize,
    /// Output vertices (seeds plus any the ball-property repair inserted).
    pub vertices: usize,
    /// Output triangles.
    pub triangles: usize,
    /// Smallest angle, degrees.
    pub min_angle_deg: f64,
    /// Mean radius ratio.
    pub mean_radius_ratio: f64,
    /// Smallest radius ratio.
    pub min_radius_ratio: f64,
    /// Share of vertices of valence 6, percent.
    pub percent_valence_6: f64,
    /// `F · N / A²` of the final seeds.
    pub normalised_energy: f64,
    /// Hausdorff distance between input and output over the input's diagonal.
    pub hausdorff_relative: f64,
    /// RVD evaluations of the CVT.
    pub rvd_evaluations: usize,
    /// Seconds in the CVT (Lloyd and L-BFGS).
    pub cvt_seconds: f64,
    /// Seconds of the whole remeshing (preparation, CVT, repair, dual).
    pub seconds: f64,
    /// Whether the row is held to geogram's figures, and whether it meets them.
    pub meets_geogram: Option<bool>,
    /// The checks.
    pub checks: Checks,
}

/// One remeshing of the anisotropic search.
#[derive(Clone, Debug, Serialize)]
pub struct SearchStep {
    /// Seeds.
    pub seeds: usize,
    /// Hausdorff distance over the diagonal (`None` if the remeshing failed).
    pub hausdorff_relative: Option<f64>,
}

/// The anisotropic count matching an isotropic remeshing's Hausdorff distance.
#[derive(Clone, Debug, Serialize)]
pub struct AnisotropicRow {
    /// Input shape.
    pub shape: String,
    /// Input triangles.
    pub input_triangles: usize,
    /// `s / diagonal` of the anisotropic runs.
    pub lift_factor: f64,
    /// Isotropic seeds.
    pub isotropic_seeds: usize,
    /// Isotropic Hausdorff distance over the diagonal.
    pub isotropic_hausdorff_relative: f64,
    /// The smallest count found at which anisotropic remeshing is at least as close
    /// (`None` if not even at the isotropic count).
    pub anisotropic_seeds: Option<usize>,
    /// Its Hausdorff distance over the diagonal.
    pub anisotropic_hausdorff_relative: Option<f64>,
    /// The largest count tried that was not as close (the bracket's other end).
    pub bracket_low: Option<usize>,
    /// `anisotropic_seeds / isotropic_seeds`.
    pub ratio: Option<f64>,
    /// Every anisotropic remeshing of the search, in order.
    pub steps: Vec<SearchStep>,
}

/// The whole table.
#[derive(Clone, Debug, Serialize)]
pub struct RemeshTable {
    /// Full or quick.
    pub scale: Scale,
    /// Initial sampling.
    pub sampling: Sampling,
    /// Lloyd iterations.
    pub lloyd_iterations: usize,
    /// L-BFGS iterations.
    pub lbfgs_iterations: usize,
    /// The quality table.
    pub quality: Vec<QualityRow>,
    /// The anisotropic comparison.
    pub anisotropic: Vec<AnisotropicRow>,
    /// Wall time of the whole table.
    pub seconds: f64,
}

impl RemeshTable {
    /// Whether every output passed its checks.
    pub fn passed(&self) -> bool {
        self.quality.iter().all(|r| r.checks.passed())
    }
}

/// One entry of `--only`: rows whose shape name starts with `shape` and, if given, whose
/// (isotropic) vertex count is `count`. `icosphere:100000` is one row, `bumpy` three.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RowFilter {
    shape: String,
    count: Option<usize>,
}

impl RowFilter {
    /// Reads a comma-separated list of `SHAPE` or `SHAPE:COUNT`.
    pub fn parse_list(list: &str) -> Result<Vec<Self>, String> {
        list.split(',')
            .map(|entry| {
                let (shape, count) = match entry.split_once(':') {
                    Some((shape, count)) => {
                        let count = count
                            .parse::<usize>()
                            .map_err(|_| format!("--only: {count:?} in {entry:?} is no count"))?;
                        (shape, Some(count))
                    }
                    None => (entry, None),
                };
                if shape.is_empty() {
                    return Err(format!("--only: {entry:?} names no shape"));
                }
                Ok(Self {
                    shape: shape.to_string(),
                    count,
                })
            })
            .collect()
    }

    fn keeps(&self, shape: &str, count: usize) -> bool {
        shape.starts_with(&self.shape) && self.count.is_none_or(|c| c == count)
    }
}

/// What a table is made of.
#[derive(Clone, Debug)]
pub struct TableConfig {
    /// Input and vertex counts.
    pub scale: Scale,
    /// Initial sampling.
    pub sampling: Sampling,
    /// The rows to run (every row if empty).
    pub only: Vec<RowFilter>,
}

impl TableConfig {
    fn keeps(&self, shape: &str, count: usize) -> bool {
        self.only.is_empty() || self.only.iter().any(|f| f.keeps(shape, count))
    }
}

fn bounding_diagonal(mesh: &TriMesh) -> f64 {
    mesh.bounding_box()
        .map_or(0.0, |(lo, hi)| (hi - lo).length())
}

fn topology(mesh: &TriMesh) -> Result<(usize, i64), String> {
    let m = SurfaceMeasures::compute(mesh).map_err(|e| e.to_string())?;
    Ok((m.component_count, m.total_genus))
}

/// One isotropic or anisotropic remeshing of `shape` from `seeds` stratified seeds.
fn remesh_shape(
    shape: &Shape,
    seeds: usize,
    dimension: Dimension,
    sampling: Sampling,
) -> Result<meniscus_pipeline::Remeshed, String> {
    let points = sampling.draw(&shape.mesh, seeds, SAMPLING_SEED)?;
    let config = RemeshConfig {
        cvt: CvtConfig {
            dimension,
            ..CvtConfig::default()
        },
        ..RemeshConfig::default()
    };
    remesh(&shape.mesh, &points, &config).map_err(|e| format!("{}: {e}", shape.name))
}

fn quality_row(
    shape: &Shape,
    seeds: usize,
    sampling: Sampling,
    projector: &SurfaceProjector,
) -> Result<QualityRow, String> {
    let t = Instant::now();
    let out = remesh_shape(shape, seeds, Dimension::Isotropic, sampling)?;
    let seconds = t.elapsed().as_secs_f64();
    let diagonal = bounding_diagonal(&shape.mesh);
    let mesh = &out.mesh;
    let max_distance = mesh
        .positions()
        .iter()
        .map(|&p| {
            projector
                .project(p)
                .map_or(f64::INFINITY, |q| q.distance_squared.sqrt())
        })
        .fold(0.0, f64::max);
    let checks = Checks {
        manifold_error: mesh.validate(Openness::Closed).err().map(|e| e.to_string()),
        same_orientation: mesh.signed_volume().signum() == shape.mesh.signed_volume().signum(),
        input_topology: topology(&shape.mesh)?,
        output_topology: topology(mesh)?,
        max_vertex_distance_relative: max_distance / diagonal,
    };
    let quality = QualityReport::of(mesh);
    let hausdorff = hausdorff_distance(&shape.mesh, mesh).map_err(|e| e.to_string())?;
    let cvt = &out.report.cvt;
    let normalised_energy = cvt.final_normalised_energy.unwrap_or(f64::NAN);
    let meets_geogram = (shape.geogram_reference && seeds >= GEOGRAM_MIN_VERTICES).then_some(
        normalised_energy <= GEOGRAM_MAX_NORMALISED_ENERGY
            && quality.mean_radius_ratio >= GEOGRAM_MIN_MEAN_RADIUS_RATIO
            && quality.percent_valence_6 >= GEOGRAM_MIN_PERCENT_VALENCE_6,
    );
    Ok(QualityRow {
        shape: shape.name.into(),
        input_triangles: shape.mesh.triangle_count(),
        seeds,
        vertices: mesh.vertex_count(),
        triangles: mesh.triangle_count(),
        min_angle_deg: quality.min_angle_deg,
        mean_radius_ratio: quality.mean_radius_ratio,
        min_radius_ratio: quality.min_radius_ratio,
        percent_valence_6: quality.percent_valence_6,
        normalised_energy,
        hausdorff_relative: hausdorff / diagonal,
        rvd_evaluations: cvt.rvd_evaluations,
        cvt_seconds: cvt.seconds,
        seconds,
        meets_geogram,
        checks,
    })
}

/// Hausdorff distance over the diagonal of one remeshing, `None` if it failed.
fn hausdorff_of(
    shape: &Shape,
    seeds: usize,
    dimension: Dimension,
    sampling: Sampling,
) -> Result<Option<f64>, String> {
    match remesh_shape(shape, seeds, dimension, sampling) {
        Ok(out) => {
            let h = hausdorff_distance(&shape.mesh, &out.mesh).map_err(|e| e.to_string())?;
            Ok(Some(h / bounding_diagonal(&shape.mesh)))
        }
        Err(_) => Ok(None),
    }
}

/// Bisects (geometrically) for the smallest anisotropic count whose Hausdorff distance is at
/// most the isotropic one at `isotropic_seeds`. The distance is not exactly monotone in the
/// count, so the answer is a count that reaches it with a smaller one that did not.
fn anisotropic_row(
    shape: &Shape,
    isotropic_seeds: usize,
    config: &TableConfig,
    progress: &mut dyn FnMut(&str),
) -> Result<AnisotropicRow, String> {
    let sampling = config.sampling;
    let bracket = config.scale.search_bracket();
    let factor = GEOGRAM_ANISOTROPY_SCALE * ANISOTROPY_OPTION;
    let anisotropic = Dimension::Anisotropic {
        factor,
        max_scaled_curvature: None,
    };
    let target = hausdorff_of(shape, isotropic_seeds, Dimension::Isotropic, sampling)?
        .ok_or_else(|| format!("{}: isotropic remeshing failed", shape.name))?;
    let mut steps = Vec::new();
    let mut probe = |seeds: usize, steps: &mut Vec<SearchStep>| -> Result<bool, String> {
        let h = hausdorff_of(shape, seeds, anisotropic, sampling)?;
        progress(&format!(
            "  anisotropic {}: {seeds} seeds, Hausdorff {} (isotropic {target:.3e} at {isotropic_seeds})",
            shape.name,
            h.map_or("failed".into(), |h| format!("{h:.3e}"))
        ));
        steps.push(SearchStep {
            seeds,
            hausdorff_relative: h,
        });
        Ok(h.is_some_and(|h| h <= target))
    };
    let (found, low) = if !probe(isotropic_seeds, &mut steps)? {
        (None, Some(isotropic_seeds))
    } else {
        let mut hi = isotropic_seeds;
        let mut lo = ((isotropic_seeds as f64 / config.scale.search_lowest_divisor()).round()
            as usize)
            .max(SEARCH_MIN_SEEDS)
            .min(hi);
        if probe(lo, &mut steps)? {
            (Some(lo), None)
        } else {
            while hi as f64 > bracket * lo as f64 {
                let mid = ((lo as f64 * hi as f64).sqrt().round() as usize).clamp(lo + 1, hi - 1);
                if probe(mid, &mut steps)? {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            (Some(hi), Some(lo))
        }
    };
    let at = |n: usize| {
        steps
            .iter()
            .find(|s| s.seeds == n)
            .and_then(|s| s.hausdorff_relative)
    };
    Ok(AnisotropicRow {
        shape: shape.name.into(),
        input_triangles: shape.mesh.triangle_count(),
        lift_factor: factor,
        isotropic_seeds,
        isotropic_hausdorff_relative: target,
        anisotropic_seeds: found,
        anisotropic_hausdorff_relative: found.and_then(at),
        bracket_low: low,
        ratio: found.map(|n| n as f64 / isotropic_seeds as f64),
        steps,
    })
}

/// Builds the whole table, reporting each row to `progress` as it is done.
pub fn build_table(
    config: &TableConfig,
    progress: &mut dyn FnMut(&str),
) -> Result<RemeshTable, String> {
    let started = Instant::now();
    let mut quality = Vec::new();
    for shape in quality_shapes(config.scale)? {
        let counts: Vec<usize> = (config.scale.vertex_counts().iter().copied())
            .filter(|&n| config.keeps(shape.name, n))
            .collect();
        if counts.is_empty() {
            continue;
        }
        let projector = SurfaceProjector::new(&shape.mesh).map_err(|e| e.to_string())?;
        for seeds in counts {
            let row = quality_row(&shape, seeds, config.sampling, &projector)?;
            progress(&format!(
                "{} ({} triangles) → {} vertices: min angle {:.2}°, radius ratio {:.4} mean \
                 {:.4} min, valence 6 {:.2} %, F·N/A² {:.5}, Hausdorff {:.2e}, {:.1} s, {}",
                row.shape,
                row.input_triangles,
                row.vertices,
                row.min_angle_deg,
                row.mean_radius_ratio,
                row.min_radius_ratio,
                row.percent_valence_6,
                row.normalised_energy,
                row.hausdorff_relative,
                row.seconds,
                row.checks.summary()
            ));
            quality.push(row);
        }
    }
    let mut anisotropic = Vec::new();
    for shape in anisotropic_shapes(config.scale)? {
        for &seeds in config.scale.anisotropic_counts() {
            if !config.keeps(shape.name, seeds) {
                continue;
            }
            let row = anisotropic_row(&shape, seeds, config, progress)?;
            progress(&format!(
                "{}: anisotropic reaches isotropic's {:.3e} at {} seeds of {} (ratio {})",
                row.shape,
                row.isotropic_hausdorff_relative,
                row.anisotropic_seeds
                    .map_or("-".to_string(), |n| n.to_string()),
                row.isotropic_seeds,
                row.ratio.map_or("-".to_string(), |r| format!("{r:.3}"))
            ));
            anisotropic.push(row);
        }
    }
    let cvt = CvtConfig::default();
    Ok(RemeshTable {
        scale: config.scale,
        sampling: config.sampling,
        lloyd_iterations: cvt.lloyd_iterations,
        lbfgs_iterations: cvt.lbfgs_iterations,
        quality,
        anisotropic,
        seconds: started.elapsed().as_secs_f64(),
    })
}

/// The markdown report.
pub fn markdown(table: &RemeshTable) -> String {
    let mut md = String::new();
    let quick = if table.scale == Scale::Quick {
        " (quick: coarse inputs, small counts)"
    } else {
        ""
    };
    let _ = writeln!(md, "# Remeshing quality{quick}\n");
    let _ = writeln!(
        md,
        "Written by `cargo xtask remesh-table{}`. Each input is remeshed by restricted CVT \
         ({} Lloyd + {} L-BFGS iterations, isotropic, seeds drawn {} by area with seed {}), \
         ball-property repair and the restricted Delaunay dual. Hausdorff distances are \
         relative to the input's bounding-box diagonal; F·N/A² is the normalised CVT energy \
         of the final seeds; seconds are wall time on a 2-core machine shared with other \
         work (CVT / whole remeshing). All figures but the seconds are deterministic.\n",
        if table.scale == Scale::Quick {
            " --quick"
        } else {
            ""
        },
        table.lloyd_iterations,
        table.lbfgs_iterations,
        table.sampling.name(),
        SAMPLING_SEED
    );
    let _ = writeln!(
        md,
        "Checks: closed, oriented, edge- and vertex-manifold; outward like the input; the \
         input's components and genus; every vertex within {ON_SURFACE_RELATIVE:.0e} of the \
         diagonal from the input surface. geogram (issue 4, 5 Lloyd + 30 Newton, sphere and \
         torus at 10k–200k vertices): min angle 36–39°, mean radius ratio 0.979–0.980, min \
         radius ratio 0.70–0.74, 82 % valence 6, F·N/A² 0.1624; the last column says whether \
         a sphere or torus row at 10k or more reaches F·N/A² ≤ {GEOGRAM_MAX_NORMALISED_ENERGY}, \
         mean radius ratio ≥ {GEOGRAM_MIN_MEAN_RADIUS_RATIO} and valence 6 ≥ \
         {GEOGRAM_MIN_PERCENT_VALENCE_6} %.\n"
    );
    let _ = writeln!(
        md,
        "| shape | input triangles | vertices | min angle (°) | mean radius ratio | min radius ratio | valence 6 (%) | F·N/A² | Hausdorff / diag | RVD evaluations | seconds | checks | ≥ geogram |"
    );
    let _ = writeln!(md, "|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|---|---|");
    for r in &table.quality {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:.2} | {:.4} | {:.4} | {:.2} | {:.5} | {:.2e} | {} | {:.1} / {:.1} | {} | {} |",
            r.shape,
            r.input_triangles,
            r.vertices,
            r.min_angle_deg,
            r.mean_radius_ratio,
            r.min_radius_ratio,
            r.percent_valence_6,
            r.normalised_energy,
            r.hausdorff_relative,
            r.rvd_evaluations,
            r.cvt_seconds,
            r.seconds,
            r.checks.summary(),
            match r.meets_geogram {
                None => "–",
                Some(true) => "yes",
                Some(false) => "no",
            }
        );
    }
    let factor = GEOGRAM_ANISOTROPY_SCALE * ANISOTROPY_OPTION;
    let _ = writeln!(md, "\n## Anisotropic against isotropic\n");
    let _ = writeln!(
        md,
        "Anisotropic remeshing in the 6-D space `(x, s·n)` with s = {factor} × the diagonal \
         (geogram's `anisotropy={ANISOTROPY_OPTION}`), same iterations and sampling. For each \
         isotropic count, a geometric bisection between {} of it and \
         the count itself (stopping at a bracket ratio of {}) finds the \
         smallest anisotropic count whose Hausdorff distance is at most the isotropic one; \
         the distance is not exactly monotone in the count, so the answer is a count that \
         reaches it above one that did not. Ratio = anisotropic count / isotropic count.\n",
        format_args!("1/{}", table.scale.search_lowest_divisor()),
        table.scale.search_bracket()
    );
    let _ = writeln!(
        md,
        "| shape | input triangles | isotropic vertices | isotropic Hausdorff / diag | anisotropic vertices | its Hausdorff / diag | bracket low | ratio | search (seeds: Hausdorff / diag) |"
    );
    let _ = writeln!(md, "|---|--:|--:|--:|--:|--:|--:|--:|---|");
    let dash = || "–".to_string();
    for r in &table.anisotropic {
        let steps: Vec<String> = r
            .steps
            .iter()
            .map(|s| {
                format!(
                    "{}: {}",
                    s.seeds,
                    s.hausdorff_relative
                        .map_or("failed".into(), |h| format!("{h:.2e}"))
                )
            })
            .collect();
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:.2e} | {} | {} | {} | {} | {} |",
            r.shape,
            r.input_triangles,
            r.isotropic_seeds,
            r.isotropic_hausdorff_relative,
            r.anisotropic_seeds.map_or_else(dash, |n| n.to_string()),
            r.anisotropic_hausdorff_relative
                .map_or_else(dash, |h| format!("{h:.2e}")),
            r.bracket_low.map_or_else(dash, |n| n.to_string()),
            r.ratio.map_or_else(dash, |x| format!("{x:.3}")),
            steps.join(", ")
        );
    }
    let _ = writeln!(md, "\nTotal time: {:.0} s.", table.seconds);
    md
}

/// Writes `dir/remeshing.md` and `dir/remeshing.json` atomically; returns the markdown's path.
pub fn write_table(table: &RemeshTable, dir: &Path) -> Result<PathBuf, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let json = serde_json::to_string_pretty(table).map_err(|e| e.to_string())?;
    meniscus_io::write_atomic(dir.join("remeshing.json"), json.as_bytes())
        .map_err(|e| e.to_string())?;
    let path = dir.join("remeshing.md");
    meniscus_io::write_atomic(&path, markdown(table).as_bytes()).map_err(|e| e.to_string())?;
    Ok(path)
}

/// Entry point of `cargo xtask remesh-table`.
pub fn command(args: &Args) -> Result<(), String> {
    args.only(&["quick", "out", "sampling", "only"])?;
    let scale = if args.flag("quick") {
        Scale::Quick
    } else {
        Scale::Full
    };
    let sampling = args
        .value("sampling")
        .map_or(Ok(Sampling::Stratified), Sampling::parse)?;
    let out = args
        .value("out")
        .map_or_else(|| workspace_root().join("out/remesh-table"), PathBuf::from);
    let only = args
        .value("only")
        .map_or(Ok(Vec::new()), RowFilter::parse_list)?;
    let config = TableConfig {
        scale,
        sampling,
        only,
    };
    let table = build_table(&config, &mut |line| eprintln!("{line}"))?;
    let path = write_table(&table, &out)?;
    println!("wrote {}", path.display());
    if table.passed() {
        Ok(())
    } else {
        Err("some remeshed surfaces failed their checks (see the report)".into())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The quick table runs in-process: every output passes its checks, the figures are in
    /// their plausible ranges, the anisotropic search brackets its answer, and both files are
    /// written and agree with the table.
    #[test]
    fn quick_table_passes_its_checks_and_is_written() {
        let table = build_table(
            &TableConfig {
                scale: Scale::Quick,
                sampling: Sampling::Stratified,
                only: Vec::new(),
            },
            &mut |_| {},
        )
        .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(table.quality.len(), 4 * Scale::Quick.vertex_counts().len());
        for r in &table.quality {
            assert!(
                r.checks.passed(),
                "{} at {}: {:?}",
                r.shape,
                r.seeds,
                r.checks
            );
            assert!(r.vertices >= r.seeds, "{}: vertices lost", r.shape);
            // Every closed genus-g triangle mesh has F = 2 (V − χ), χ = 2 c − 2 g.
            let (c, g) = r.checks.output_topology;
            assert_eq!(
                r.triangles as i64,
                2 * (r.vertices as i64 - (2 * c as i64 - 2 * g)),
                "{}",
                r.shape
            );
            // Near regular hexagons' 0.1604, far below random seeds' 0.318 (with a few
            // hundred seeds on a curved surface it can fall below 0.1604: the seeds sit
            // inside the surface, nearer their cells than a plane allows).
            assert!(
                (0.155..0.17).contains(&r.normalised_energy),
                "{}: F·N/A² {}",
                r.shape,
                r.normalised_energy
            );
            assert!(r.min_angle_deg > 0.0 && r.mean_radius_ratio > 0.9, "{r:?}");
            assert!(
                r.hausdorff_relative > 0.0 && r.hausdorff_relative < 0.05,
                "{r:?}"
            );
            // 5 Lloyd, L-BFGS's start and 30 iterations (line searches may add some), final.
            assert!(r.rvd_evaluations >= 37, "{r:?}");
            assert_eq!(
                r.meets_geogram, None,
                "quick rows are below geogram's counts"
            );
        }
        assert_eq!(table.anisotropic.len(), 2);
        for r in &table.anisotropic {
            let found = r.anisotropic_seeds.expect("anisotropic reaches isotropic");
            let h = r.anisotropic_hausdorff_relative.expect("measured");
            assert!(h <= r.isotropic_hausdorff_relative, "{r:?}");
            assert!(found <= r.isotropic_seeds, "{r:?}");
            if let Some(low) = r.bracket_low {
                let bracket = Scale::Quick.search_bracket();
                assert!(low < found && found as f64 <= bracket * low as f64 + 1.0);
                let at_low = r.steps.iter().find(|s| s.seeds == low).expect("probed");
                assert!(
                    at_low
                        .hausdorff_relative
                        .is_none_or(|h| h > r.isotropic_hausdorff_relative),
                    "{r:?}"
                );
            }
        }
        let dir = std::env::temp_dir().join(format!("remesh-table-{}", std::process::id()));
        let path = write_table(&table, &dir).expect("written");
        let md = std::fs::read_to_string(&path).expect("markdown");
        let json: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.join("remeshing.json")).expect("json"),
        )
        .expect("valid JSON");
        std::fs::remove_dir_all(&dir).expect("cleanup");
        for shape in [
            "icosphere",
            "torus",
            "dumbbell",
            "bumpy noisy blob",
            "ellipsoid",
        ] {
            assert!(md.contains(&format!("| {shape}")), "{shape} missing");
        }
        assert_eq!(
            md.lines().filter(|l| l.ends_with("| ok | – |")).count(),
            table.quality.len()
        );
        assert_eq!(
            json["quality"].as_array().map(Vec::len),
            Some(table.quality.len())
        );
        assert_eq!(
            json["anisotropic"][0]["isotropic_seeds"].as_u64(),
            Some(table.anisotropic[0].isotropic_seeds as u64)
        );
    }

    /// `--only` entries keep rows by shape-name prefix and count; malformed entries are named.
    #[test]
    fn row_filters_keep_the_rows_they_name() {
        let config = TableConfig {
            scale: Scale::Full,
            sampling: Sampling::Stratified,
            only: RowFilter::parse_list("icosphere:100000,bumpy").expect("valid"),
        };
        assert!(config.keeps("icosphere", 100_000));
        assert!(!config.keeps("icosphere", 10_000));
        assert!(!config.keeps("torus", 100_000));
        assert!(config.keeps("bumpy noisy blob", 1_000));
        let all = TableConfig {
            only: Vec::new(),
            ..config
        };
        assert!(all.keeps("torus", 10_000));
        for bad in ["torus:many", ":1000", "icosphere,"] {
            let err = RowFilter::parse_list(bad).expect_err(bad);
            assert!(err.starts_with("--only"), "{bad}: {err}");
        }
    }

    #[test]
    fn failed_checks_are_named() {
        let checks = Checks {
            manifold_error: None,
            same_orientation: true,
            input_topology: (1, 1),
            output_topology: (1, 0),
            max_vertex_distance_relative: 2e-9,
        };
        assert!(!checks.passed());
        let summary = checks.summary();
        assert!(
            summary.contains("genus") && summary.contains("off the surface"),
            "{summary}"
        );
        let ok = Checks {
            output_topology: (1, 1),
            max_vertex_distance_relative: 1e-12,
            ..checks
        };
        assert!(ok.passed());
        assert_eq!(ok.summary(), "ok");
    }
}
