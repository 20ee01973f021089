//! Scenario files: RON descriptions of a run (initial surface, field, time stepping, tracker
//! settings, outputs), read with `deny_unknown_fields` and errors that quote line and column.

use std::fmt;
use std::path::{Path, PathBuf};

use glam::DVec3;
use meniscus_fields::FieldSpec;
use meniscus_mesh::TriMesh;
use meniscus_mesh::generators;
use meniscus_pipeline::TrackerConfig;
use serde::{Deserialize, Serialize};

/// One run of the tracker, as written in `fixtures/scenarios/<name>.ron`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name, used for the default output folder.
    pub name: String,
    /// One line saying what the scenario shows.
    #[serde(default)]
    pub description: String,
    /// The initial surface.
    pub surface: SurfaceSpec,
    /// The velocity field.
    pub field: FieldSpec,
    /// Simulation time of the initial surface.
    #[serde(default)]
    pub start_time: f64,
    /// Time step.
    pub dt: f64,
    /// Number of steps.
    pub steps: u64,
    /// Tracker parameters (integrator, remeshing).
    #[serde(default)]
    pub tracker: TrackerConfig,
    /// What the runner writes.
    #[serde(default)]
    pub output: OutputConfig,
    /// The El Topo reference curve to plot beside ours, a file name under
    /// `../shared/reference/` (skipped without failing when absent).
    #[serde(default)]
    pub reference: Option<String>,
}

/// Output options of a run.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputConfig {
    /// Write `frames/frame_NNNN.glb` and a frame of `sequence.glb` every this many steps
    /// (the initial and final states are always written). 0 writes no frames.
    pub frame_every: u64,
}

impl Default for OutputConfig {
    fn default() -> Self {
        Self { frame_every: 10 }
    }
}

/// The initial surface: a generator with its parameters, or a mesh file.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum SurfaceSpec {
    /// A geodesic sphere whose mean edge is closest to `mean_edge`.
    Sphere {
        /// Centre.
        center: (f64, f64, f64),
        /// Radius.
        radius: f64,
        /// Target mean edge length.
        mean_edge: f64,
    },
    /// A torus ([`generators::TorusParams`]).
    Torus(generators::TorusParams),
    /// An ellipsoid ([`generators::EllipsoidParams`]).
    Ellipsoid(generators::EllipsoidParams),
    /// A capsule ([`generators::CapsuleParams`]).
    Capsule(generators::CapsuleParams),
    /// Two spheres joined by a thin neck ([`generators::DumbbellParams`]).
    Dumbbell(generators::DumbbellParams),
    /// A sphere with smooth bumps and optional noise ([`generators::BumpyBlobParams`]).
    BumpyBlob(generators::BumpyBlobParams),
    /// Two disjoint spheres.
    TwoSpheres {
        /// Centre of the first sphere.
        first: (f64, f64, f64),
        /// Centre of the second sphere.
        second: (f64, f64, f64),
        /// Radius of both.
        radius: f64,
        /// Target mean edge length.
        mean_edge: f64,
    },
    /// A mesh file (OBJ or PLY), relative to the scenario file.
    File {
        /// Path of the mesh.
        path: PathBuf,
    },
}

/// Why a scenario could not be read or built.
#[derive(Debug)]
pub enum ScenarioError {
    /// The file could not be read.
    Read {
        /// The scenario file.
        path: PathBuf,
        /// The system's reason.
        source: std::io::Error,
    },
    /// The RON text is malformed or does not match the schema.
    Parse {
        /// The scenario file.
        path: PathBuf,
        /// Line, from 1.
        line: usize,
        /// Column, from 1.
        column: usize,
        /// What is wrong.
        message: String,
    },
    /// The values are out of range.
    Invalid {
        /// The scenario file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The initial surface could not be built.
    Surface {
        /// The scenario file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ScenarioError::Read { path, source } => write!(f, "{}: {source}", path.display()),
            ScenarioError::Parse {
                path,
                line,
                column,
                message,
            } => {
                write!(f, "{}:{line}:{column}: {message}", path.display())
            }
            ScenarioError::Invalid { path, message } | ScenarioError::Surface { path, message } => {
                write!(f, "{}: {message}", path.display())
            }
        }
    }
}

impl std::error::Error for ScenarioError {}

/// Builds a surface from its RON description (a [`SurfaceSpec`]; files relative to the
/// working directory).
pub fn surface_from_ron(text: &str) -> Result<TriMesh, String> {
    let spec: SurfaceSpec = ron::from_str(text).map_err(|e| format!("surface: {e}"))?;
    let scenario = Scenario {
        name: "generate".into(),
        description: String::new(),
        surface: spec,
        field: FieldSpec::Enright(Default::default()),
        start_time: 0.0,
        dt: 1.0,
        steps: 1,
        tracker: TrackerConfig::default(),
        output: OutputConfig::default(),
        reference: None,
    };
    scenario
        .initial_surface(Path::new("./generate.ron"))
        .map_err(|e| e.to_string())
}

/// Resolves a scenario name (`enright`) or a path (`my/run.ron`) to a file.
pub fn resolve(name_or_path: &str, scenarios_dir: &Path) -> PathBuf {
    let as_path = PathBuf::from(name_or_path);
    if name_or_path.ends_with(".ron") || as_path.components().count() > 1 {
        as_path
    } else {
        scenarios_dir.join(format!("{name_or_path}.ron"))
    }
}

impl Scenario {
    /// Reads and checks a scenario file.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// Parses scenario text; `path` only names the source in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Self, ScenarioError> {
        let scenario: Scenario = ron::from_str(text).map_err(|e| ScenarioError::Parse {
            path: path.to_path_buf(),
            line: e.span.start.line,
            column: e.span.start.col,
            message: e.code.to_string(),
        })?;
        let invalid = |message: String| ScenarioError::Invalid {
            path: path.to_path_buf(),
            message,
        };
        if !(scenario.dt.is_finite() && scenario.dt > 0.0) {
            return Err(invalid(format!(
                "dt must be a finite positive number, found {}",
                scenario.dt
            )));
        }
        if !scenario.start_time.is_finite() {
            return Err(invalid(format!(
                "start_time must be finite, found {}",
                scenario.start_time
            )));
        }
        if scenario.steps == 0 {
            return Err(invalid("steps must be at least 1".into()));
        }
        Ok(scenario)
    }

    /// Builds the initial surface; mesh files are looked up relative to `scenario_path`.
    pub fn initial_surface(&self, scenario_path: &Path) -> Result<TriMesh, ScenarioError> {
        let fail = |message: String| ScenarioError::Surface {
            path: scenario_path.to_path_buf(),
            message,
        };
        let v = |(x, y, z): (f64, f64, f64)| DVec3::new(x, y, z);
        let positive = |what: &str, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(fail(format!(
                    "{what} must be a finite positive number, found {value}"
                )))
            }
        };
        match &self.surface {
            SurfaceSpec::Sphere {
                center,
                radius,
                mean_edge,
            } => {
                positive("radius", *radius)?;
                positive("mean_edge", *mean_edge)?;
                Ok(generators::icosphere_with_edge(
                    v(*center),
                    *radius,
                    *mean_edge,
                ))
            }
            SurfaceSpec::Torus(params) => {
                generators::torus(params).map_err(|e| fail(e.to_string()))
            }
            SurfaceSpec::Ellipsoid(params) => {
                generators::ellipsoid(params).map_err(|e| fail(e.to_string()))
            }
            SurfaceSpec::Capsule(params) => {
                generators::capsule(params).map_err(|e| fail(e.to_string()))
            }
            SurfaceSpec::Dumbbell(params) => {
                generators::dumbbell(params).map_err(|e| fail(e.to_string()))
            }
            SurfaceSpec::BumpyBlob(params) => {
                generators::bumpy_blob(params).map_err(|e| fail(e.to_string()))
            }
            SurfaceSpec::TwoSpheres {
                first,
                second,
                radius,
                mean_edge,
            } => {
                positive("radius", *radius)?;
                positive("mean_edge", *mean_edge)?;
                if v(*first).distance(v(*second)) <= 2.0 * radius {
                    return Err(fail("the two spheres overlap".into()));
                }
                let a = generators::icosphere_with_edge(v(*first), *radius, *mean_edge);
                let b = generators::icosphere_with_edge(v(*second), *radius, *mean_edge);
                Ok(disjoint_union(a, b))
            }
            SurfaceSpec::File { path } => {
                let full = scenario_path.parent().unwrap_or(Path::new(".")).join(path);
                meniscus_io::read_mesh(&full, &meniscus_io::ReadOptions::default())
                    .map_err(|e| fail(e.to_string()))
            }
        }
    }
}

fn disjoint_union(a: TriMesh, b: TriMesh) -> TriMesh {
    let (mut positions, mut triangles) = a.into_parts();
    let offset = positions.len() as u32;
    let (pb, tb) = b.into_parts();
    positions.extend(pb);
    triangles.extend(tb.into_iter().map(|t| t.map(|i| i + offset)));
    TriMesh::new_unchecked(positions, triangles)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every shipped scenario parses and builds its initial surface as a closed mesh.
    #[test]
    fn every_fixture_parses_and_builds() {
        let dir = crate::workspace_root().join("fixtures/scenarios");
        let mut count = 0;
        for entry in std::fs::read_dir(&dir).expect("fixtures/scenarios") {
            let path = entry.expect("entry").path();
            if path.extension().and_then(|e| e.to_str()) != Some("ron") {
                continue;
            }
            let scenario = Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
            let stem = path
                .file_stem()
                .and_then(|s| s.to_str())
                .unwrap_or_default();
            assert_eq!(
                scenario.name,
                stem,
                "{}: name and file name differ",
                path.display()
            );
            let surface = scenario
                .initial_surface(&path)
                .unwrap_or_else(|e| panic!("{e}"));
            surface
                .validate(meniscus_mesh::Openness::Closed)
                .expect("closed surface");
            scenario.field.build().expect("field");
            count += 1;
        }
        assert!(count >= 3, "found {count} scenarios");
    }

    /// Parses `text` and returns the error's line, column and message.
    fn check_error(text: &str, line: usize, column: usize, needle: &str) {
        match Scenario::parse(text, Path::new("test.ron")) {
            Err(ScenarioError::Parse {
                line: l,
                column: c,
                message,
                ..
            }) => {
                assert_eq!((l, c), (line, column), "{message}");
                assert!(message.contains(needle), "{message:?} lacks {needle:?}");
            }
            other => panic!("expected a parse error, got {other:?}"),
        }
    }

    const VALID: &str = "(
    name: \"t\",
    surface: Sphere(center: (0.5, 0.5, 0.5), radius: 0.2, mean_edge: 0.05),
    field: Enright(()),
    dt: 0.01,
    steps: 3,
)";

    #[test]
    fn errors_quote_line_and_column() {
        Scenario::parse(VALID, Path::new("t.ron")).expect("valid");
        check_error(&VALID.replace("dt: 0.01", "dtt: 0.01"), 5, 5, "dtt");
        check_error(
            &VALID.replace("Enright(())", "Enright((periodd: 3.0))"),
            4,
            21,
            "periodd",
        );
        check_error(
            &VALID.replace("steps: 3", "steps: \"three\""),
            6,
            11,
            "integer",
        );
    }

    #[test]
    fn out_of_range_values_are_named() {
        for (from, to, needle) in [
            ("dt: 0.01", "dt: -1.0", "dt"),
            ("steps: 3", "steps: 0", "steps"),
        ] {
            match Scenario::parse(&VALID.replace(from, to), Path::new("t.ron")) {
                Err(ScenarioError::Invalid { message, .. }) => {
                    assert!(message.contains(needle), "{message}")
                }
                other => panic!("expected an invalid-value error, got {other:?}"),
            }
        }
        let bad_radius = Scenario::parse(
            &VALID.replace("radius: 0.2", "radius: -0.2"),
            Path::new("t.ron"),
        )
        .expect("parses");
        let error = bad_radius
            .initial_surface(Path::new("t.ron"))
            .expect_err("negative radius");
        assert!(error.to_string().contains("radius"), "{error}");
    }
}
