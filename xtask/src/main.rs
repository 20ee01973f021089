//! The meniscus runner: `cargo xtask <command>`.
//!
//! - `run <scenario|file.ron> [--out DIR] [--steps N] [--threads N] [--resume]`: runs a
//!   scenario, writing glTF frames and sequence, `metrics.csv`, volume plots and
//!   `summary.json`, and a checkpoint with every frame to resume from.
//! - `check-gltf DIR`: runs the Khronos glTF-Validator on every `.glb` under DIR.
//! - `validate [--quick] [--resume]`: the validation suite against its thresholds, with its
//!   report; resumable case by case from checkpoints.
//! - `remesh IN OUT --vertices N`: remeshes a surface file and prints its quality.
//! - `remesh-table [--quick] [--out DIR] [--only SHAPE[:COUNT],...]`: the remeshing quality
//!   table of issue 4.
//! - `generate SURFACE OUT`: writes a generated surface.
//! - `bench <advection|rvd|remesh|step>`: throughput figures, written as JSON (module
//!   `bench`).
//!
//! This is the one place that prints, reads the environment and writes files; the library
//! crates return values and reports.

#![allow(clippy::print_stdout, clippy::print_stderr)]

mod bench;
mod check_gltf;
mod plot;
mod remesh;
mod remesh_table;
mod render;
mod run;
mod scenario;
mod validate;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

const USAGE: &str = "usage: cargo xtask <command>

commands:
  run <scenario|file.ron> [--out DIR] [--steps N] [--threads N] [--quiet] [--resume]
      run a scenario of fixtures/scenarios (enright, curl-noise, rotation, ...) or a RON file;
      writes DIR (default out/<scenario>/): sequence.glb, frames/, metrics.csv,
      volume.svg, volume.png, summary.json, and with every frame metrics.csv and
      checkpoint.ron. --resume goes on from DIR's checkpoint (same scenario settings; a
      larger --steps extends a finished run) and writes what an uninterrupted run writes
  validate [--quick] [--out DIR] [--only NAME,...] [--resume] [--pause-after N]
      run the validation suite (Enright isotropic with and without volume optimisation,
      Enright anisotropic, both curl-noise flows, rigid rotation) against thresholds, checking
      every frame for manifoldness and self-intersections; writes DIR (default
      out/validate/): report.md, a folder of metrics, plots and checkpoint.ron per case, the
      Enright render strip. --quick runs coarse, short versions (CI) judged on the invariants
      only. --resume goes on from each case's checkpoint (a finished case is reported from it);
      --pause-after N stops each case after N more steps, to go on later with --resume
  check-gltf DIR
      validate every .glb under DIR with the Khronos glTF-Validator (installed on first use
      into tools/gltf-validator/node_modules); fails on any error or warning
  remesh IN OUT --vertices N [--lloyd K] [--newton M] [--anisotropy S] [--seed N]
         [--sampling random|stratified]
      remesh a surface (OBJ, PLY; OUT also .glb) by restricted CVT from N seeds drawn
      stratified (default) or random by area: K Lloyd (default 5) and
      M L-BFGS (default 30) iterations, isotropic or, with S > 0, anisotropic (geogram's
      anisotropy option: s = 0.02 S times the bounding-box diagonal); prints quality, the
      Hausdorff distance and the time of each phase
  remesh-table [--quick] [--out DIR] [--sampling random|stratified] [--only SHAPE[:COUNT],...]
      remesh an icosphere, a torus, a dumbbell and a bumpy noisy blob (about 300,000
      triangles) to 1k, 10k and 100k vertices (5 Lloyd + 30 L-BFGS), check each output
      (closed, oriented, manifold, genus, vertices on the input) and compare anisotropic with
      isotropic remeshing on a thin ellipsoid and the dumbbell; writes DIR (default
      out/remesh-table/): remeshing.md, remeshing.json. --quick: coarse and small (CI).
      --only: just the rows whose shape name starts with SHAPE (and whose vertex count is
      COUNT), e.g. --only icosphere:100000,torus:100000
  generate SURFACE OUT
      write a generated surface (OBJ or PLY), SURFACE written as in a scenario file, e.g.
      'Sphere(center: (0, 0, 0), radius: 1, mean_edge: 0.01)' or 'Torus((center: (0, 0, 0),
      axis: (0, 0, 1), major_radius: 1, minor_radius: 0.3, target_edge: 0.02))'
  bench <advection|rvd|remesh|step> [--out FILE] [--threads N,...] [--seeds N,...]
        [--frequency F,...] [--steps N]
      throughput figures as JSON (default target/bench/<what>.json) for every thread count
      (default 1,2) in one run, advection and rvd the median of repeated runs: advection, RK4
      vertex-steps per second in the Enright field; rvd, one RVD + centroid pass on the
      327,680-triangle sphere (--seeds, default 10000,50000,100000,200000; --frequency
      for other icospheres of 20·F² triangles, default 128) with its peak memory, the
      stored diagram and its combinatorics; remesh, that sphere remeshed to
      100k vertices (5 Lloyd + 30 L-BFGS) by phase; step, Enright tracking steps by phase
      (--steps, default 20)
";

/// The workspace root (the parent of this crate's folder).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."))
}

/// Command-line arguments after the command name: positionals and `--flag value` pairs.
pub struct Args {
    positional: Vec<String>,
    options: Vec<(String, Option<String>)>,
}

impl Args {
    fn parse(raw: &[String], flags_without_value: &[&str]) -> Result<Self, String> {
        let mut positional = Vec::new();
        let mut options = Vec::new();
        let mut iter = raw.iter();
        while let Some(arg) = iter.next() {
            if let Some(name) = arg.strip_prefix("--") {
                if flags_without_value.contains(&name) {
                    options.push((name.to_string(), None));
                } else {
                    let value = iter
                        .next()
                        .ok_or_else(|| format!("--{name} needs a value"))?;
                    options.push((name.to_string(), Some(value.clone())));
                }
            } else {
                positional.push(arg.clone());
            }
        }
        Ok(Self {
            positional,
            options,
        })
    }

    /// The value of `--name`, if given.
    pub fn value(&self, name: &str) -> Option<&str> {
        self.options
            .iter()
            .rev()
            .find(|(n, _)| n == name)
            .and_then(|(_, v)| v.as_deref())
    }

    /// Whether the flag `--name` is present.
    pub fn flag(&self, name: &str) -> bool {
        self.options.iter().any(|(n, _)| n == name)
    }

    /// The value of `--name` parsed, if given.
    pub fn parsed<T: std::str::FromStr>(&self, name: &str) -> Result<Option<T>, String> {
        self.value(name)
            .map(|v| {
                v.parse::<T>()
                    .map_err(|_| format!("--{name}: cannot read {v:?}"))
            })
            .transpose()
    }

    /// Rejects options outside `known`.
    fn only(&self, known: &[&str]) -> Result<(), String> {
        match self
            .options
            .iter()
            .find(|(n, _)| !known.contains(&n.as_str()))
        {
            Some((n, _)) => Err(format!("unknown option --{n}")),
            None => Ok(()),
        }
    }
}

fn main() -> ExitCode {
    let raw: Vec<String> = std::env::args().skip(1).collect();
    let Some((command, rest)) = raw.split_first() else {
        eprint!("{USAGE}");
        return ExitCode::from(2);
    };
    let result = match command.as_str() {
        "run" => Args::parse(rest, &["quiet", "resume"]).and_then(|args| {
            args.only(&["out", "steps", "threads", "quiet", "resume"])?;
            run::command(&args)
        }),
        "check-gltf" => Args::parse(rest, &[]).and_then(|args| {
            args.only(&[])?;
            let dir = args.positional.first().ok_or("check-gltf needs a folder")?;
            check_gltf::check_gltf(Path::new(dir))
                .map(|_| ())
                .map_err(|e| e.to_string())
        }),
        "bench" => Args::parse(rest, &[]).and_then(|args| bench::command(&args)),
        "remesh" => Args::parse(rest, &[]).and_then(|args| remesh::command(&args)),
        "remesh-table" => {
            Args::parse(rest, &["quick"]).and_then(|args| remesh_table::command(&args))
        }
        "validate" => {
            Args::parse(rest, &["quick", "resume"]).and_then(|args| validate::command(&args))
        }
        "generate" => Args::parse(rest, &[]).and_then(|args| {
            args.only(&[])?;
            let [Some(spec), Some(out)] = [0, 1].map(|k| args.positional.get(k)) else {
                return Err("generate needs a surface (RON) and an output path".into());
            };
            let mesh = scenario::surface_from_ron(spec)?;
            meniscus_io::write_mesh(out, &mesh).map_err(|e| e.to_string())?;
            println!(
                "wrote {} ({} vertices, {} triangles)",
                out,
                mesh.vertex_count(),
                mesh.triangle_count()
            );
            Ok(())
        }),
        "help" | "--help" | "-h" => {
            print!("{USAGE}");
            Ok(())
        }
        other => Err(format!("unknown command {other:?}\n\n{USAGE}")),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::FAILURE
        }
    }
}
