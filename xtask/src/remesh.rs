//! `cargo xtask remesh IN OUT --vertices N`: a surface remeshed by restricted CVT, with a
//! table of input and output quality, the Hausdorff distance between them and the time of
//! each phase. The N seeds are drawn on the input stratified by area (`--sampling random`
//! for independent points, geogram's start).

use std::path::Path;
use std::time::Instant;

use glam::DVec3;
use meniscus_cvt::{CvtConfig, Dimension, random_surface_points, stratified_surface_points};
use meniscus_io::gltf::write_frame_glb;
use meniscus_io::{FrameInfo, GltfConfig, ReadOptions};
use meniscus_mesh::measures::SurfaceMeasures;
use meniscus_mesh::{QualityReport, TriMesh};
use meniscus_pipeline::measure::hausdorff_distance;
use meniscus_pipeline::{RemeshConfig, remesh};

use crate::Args;

/// geogram's `anisotropy` option is scaled by this to give `s / diagonal`.
pub const GEOGRAM_ANISOTROPY_SCALE: f64 = 0.02;

/// How the initial seeds are drawn on the input surface.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum Sampling {
    /// Independent uniform points ([`random_surface_points`]): geogram's start.
    Random,
    /// Uniform points in equal-area strata along a Hilbert curve
    /// ([`stratified_surface_points`]): no clumps, a lower energy after the same iterations.
    Stratified,
}

impl Sampling {
    /// Reads `random` or `stratified`.
    pub fn parse(name: &str) -> Result<Self, String> {
        match name {
            "random" => Ok(Self::Random),
            "stratified" => Ok(Self::Stratified),
            other => Err(format!(
                "--sampling: {other:?} is neither random nor stratified"
            )),
        }
    }

    /// The name [`Sampling::parse`] reads.
    pub fn name(self) -> &'static str {
        match self {
            Self::Random => "random",
            Self::Stratified => "stratified",
        }
    }

    /// `count` seeds on `mesh` drawn from `seed`.
    pub fn draw(self, mesh: &TriMesh, count: usize, seed: u64) -> Result<Vec<DVec3>, String> {
        match self {
            Self::Random => random_surface_points(mesh, count, seed),
            Self::Stratified => stratified_surface_points(mesh, count, seed),
        }
        .map_err(|e| e.to_string())
    }
}

/// Entry point of `cargo xtask remesh`.
pub fn command(args: &Args) -> Result<(), String> {
    args.only(&[
        "vertices",
        "lloyd",
        "newton",
        "anisotropy",
        "seed",
        "sampling",
    ])?;
    let [input, output] = [0, 1].map(|k| args.positional.get(k).map(Path::new));
    let (Some(input), Some(output)) = (input, output) else {
        return Err("remesh needs IN and OUT paths".into());
    };
    let vertices: usize = args
        .parsed("vertices")?
        .ok_or("remesh needs --vertices N")?;
    let mut cvt = CvtConfig::default();
    if let Some(k) = args.parsed("lloyd")? {
        cvt.lloyd_iterations = k;
    }
    if let Some(m) = args.parsed("newton")? {
        cvt.lbfgs_iterations = m;
    }
    if let Some(s) = args.parsed::<f64>("anisotropy")? {
        if s > 0.0 {
            cvt.dimension = Dimension::Anisotropic {
                factor: GEOGRAM_ANISOTROPY_SCALE * s,
                max_scaled_curvature: None,
            };
        }
    }
    let seed = args.parsed::<u64>("seed")?.unwrap_or(1);
    let sampling = args
        .value("sampling")
        .map_or(Ok(Sampling::Stratified), Sampling::parse)?;
    let config = RemeshConfig {
        cvt,
        ..RemeshConfig::default()
    };

    let started = Instant::now();
    let mesh = meniscus_io::read_mesh(input, &ReadOptions::default()).map_err(|e| e.to_string())?;
    let read_seconds = started.elapsed().as_secs_f64();
    let seeds = sampling.draw(&mesh, vertices, seed)?;
    let remeshed = remesh(&mesh, &seeds, &config).map_err(|e| e.to_string())?;
    let t = Instant::now();
    let hausdorff = hausdorff_distance(&mesh, &remeshed.mesh).map_err(|e| e.to_string())?;
    let hausdorff_seconds = t.elapsed().as_secs_f64();
    let t = Instant::now();
    write_output(output, &remeshed.mesh)?;
    let write_seconds = t.elapsed().as_secs_f64();

    let diagonal = mesh
        .bounding_box()
        .map_or(1.0, |(lo, hi)| (hi - lo).length());
    print_table(&mesh, &remeshed.mesh);
    let r = &remeshed.report;
    println!();
    println!(
        "Hausdorff distance: {:.3e} ({:.4} % of the bounding-box diagonal)",
        hausdorff,
        100.0 * hausdorff / diagonal
    );
    if let Some(e) = r.cvt.final_normalised_energy {
        println!(
            "normalised CVT energy F N / A^2: {e:.5} ({} RVD evaluations)",
            r.cvt.rvd_evaluations
        );
    }
    println!(
        "ball property: {} violation(s) first, {} seed(s) inserted in {} round(s), {}",
        r.conformation.initial.total(),
        r.conformation.inserted.total(),
        r.conformation.rounds.len(),
        if r.conformation.conforming {
            "conforming"
        } else {
            "NOT conforming"
        }
    );
    println!();
    println!(
        "time (s): read {:.3}, prepare {:.3}, Lloyd {:.3}, L-BFGS {:.3}, conformation {:.3}, dual {:.3}, Hausdorff {:.3}, write {:.3}",
        read_seconds,
        r.timings.prepare,
        r.cvt.lloyd.seconds,
        r.cvt.lbfgs.seconds,
        r.timings.conformation,
        r.timings.dual,
        hausdorff_seconds,
        write_seconds
    );
    println!("wrote {}", output.display());
    Ok(())
}

fn write_output(path: &Path, mesh: &TriMesh) -> Result<(), String> {
    if path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("glb"))
    {
        let info = FrameInfo::new(0, 0.0);
        write_frame_glb(path, mesh, &info, &GltfConfig::default()).map_err(|e| e.to_string())
    } else {
        meniscus_io::write_mesh(path, mesh).map_err(|e| e.to_string())
    }
}

/// Input and output side by side: counts, topology and the quality of DESIGN.md section 8.
fn print_table(input: &TriMesh, output: &TriMesh) {
    let rows: Vec<(String, [String; 2])> = {
        let [qi, qo] = [input, output].map(QualityReport::of);
        let [mi, mo] = [input, output].map(|m| SurfaceMeasures::compute(m).ok());
        let genus = |m: &Option<SurfaceMeasures>| {
            m.as_ref().map_or("-".to_string(), |m| {
                m.components
                    .iter()
                    .map(|c| c.genus.to_string())
                    .collect::<Vec<_>>()
                    .join(",")
            })
        };
        let f = |x: f64, d: usize| format!("{x:.d$}");
        vec![
            (
                "vertices".into(),
                [
                    input.vertex_count().to_string(),
                    output.vertex_count().to_string(),
                ],
            ),
            (
                "triangles".into(),
                [
                    input.triangle_count().to_string(),
                    output.triangle_count().to_string(),
                ],
            ),
            ("genus per component".into(), [genus(&mi), genus(&mo)]),
            (
                "min angle (deg)".into(),
                [f(qi.min_angle_deg, 2), f(qo.min_angle_deg, 2)],
            ),
            (
                "max angle (deg)".into(),
                [f(qi.max_angle_deg, 2), f(qo.max_angle_deg, 2)],
            ),
            (
                "mean min angle (deg)".into(),
                [f(qi.mean_min_angle_deg, 2), f(qo.mean_min_angle_deg, 2)],
            ),
            (
                "% min angle < 30".into(),
                [
                    f(qi.percent_min_angle_below_30, 3),
                    f(qo.percent_min_angle_below_30, 3),
                ],
            ),
            (
                "% max angle > 90".into(),
                [
                    f(qi.percent_max_angle_above_90, 3),
                    f(qo.percent_max_angle_above_90, 3),
                ],
            ),
            (
                "min radius ratio".into(),
                [f(qi.min_radius_ratio, 4), f(qo.min_radius_ratio, 4)],
            ),
            (
                "mean radius ratio".into(),
                [f(qi.mean_radius_ratio, 4), f(qo.mean_radius_ratio, 4)],
            ),
            (
                "mean Frey-Borouchaki Q".into(),
                [f(qi.mean_frey_borouchaki, 4), f(qo.mean_frey_borouchaki, 4)],
            ),
            (
                "% valence 6".into(),
                [f(qi.percent_valence_6, 2), f(qo.percent_valence_6, 2)],
            ),
            (
                "mean edge".into(),
                [
                    format!("{:.4e}", qi.mean_edge_length),
                    format!("{:.4e}", qo.mean_edge_length),
                ],
            ),
        ]
    };
    println!("| {:<22} | {:>14} | {:>14} |", "", "input", "output");
    println!("|{:-<24}|{:->16}|{:->16}|", "", "", "");
    for (name, [a, b]) in rows {
        println!("| {name:<22} | {a:>14} | {b:>14} |");
    }
}
