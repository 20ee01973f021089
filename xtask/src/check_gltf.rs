//! `cargo xtask check-gltf DIR`: runs the Khronos glTF-Validator on every `.glb` and `.gltf`
//! under `DIR` and fails on any error or warning.
//!
//! The validator is the npm package `gltf-validator`, pinned by `tools/gltf-validator/`
//! (`package.json` and its lock file) and run by that folder's `validate.mjs` under Node.js.
//! When `tools/gltf-validator/node_modules` lacks it, it is installed there first with `npm ci`
//! (`npm install` if there is no lock file). Files are validated in sorted path order, in
//! batches, and each file's counts and error and warning messages are printed, then the totals.

use std::fmt;
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use serde_json::Value;

/// Files given to one run of the validator script (keeps command lines short).
const FILES_PER_RUN: usize = 200;

/// The validator's findings for one file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FileReport {
    /// The file validated.
    pub path: PathBuf,
    /// Number of errors.
    pub errors: u64,
    /// Number of warnings.
    pub warnings: u64,
    /// Number of infos.
    pub infos: u64,
    /// Number of hints.
    pub hints: u64,
    /// The errors and warnings, as `severity CODE at POINTER: message` lines.
    pub messages: Vec<String>,
}

/// The validator's findings for every file checked, and their totals.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct CheckSummary {
    /// The validator's version.
    pub validator: String,
    /// One report per file, in sorted path order.
    pub files: Vec<FileReport>,
    /// Total errors.
    pub errors: u64,
    /// Total warnings.
    pub warnings: u64,
    /// Total infos.
    pub infos: u64,
    /// Total hints.
    pub hints: u64,
}

impl CheckSummary {
    /// Whether no file has an error or a warning.
    pub fn passed(&self) -> bool {
        self.errors == 0 && self.warnings == 0
    }

    fn add(&mut self, report: FileReport) {
        self.errors += report.errors;
        self.warnings += report.warnings;
        self.infos += report.infos;
        self.hints += report.hints;
        self.files.push(report);
    }
}

/// Why `check-gltf` failed.
#[derive(Debug)]
pub enum CheckGltfError {
    /// The directory holds no `.glb` or `.gltf` file.
    NoFiles {
        /// The directory searched.
        dir: PathBuf,
    },
    /// A directory could not be listed.
    ReadDir {
        /// The directory.
        path: PathBuf,
        /// The system's error.
        source: io::Error,
    },
    /// A program (`node` or `npm`) could not be started, or failed.
    Tool {
        /// The command line, for the message.
        command: String,
        /// What happened.
        problem: String,
    },
    /// The validator script's output is not the report it should be.
    BadReport {
        /// What is wrong with it.
        problem: String,
    },
    /// Some file has errors or warnings (the summary lists them).
    Issues(CheckSummary),
}

impl fmt::Display for CheckGltfError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NoFiles { dir } => write!(f, "no .glb or .gltf file under {}", dir.display()),
            Self::ReadDir { path, source } => {
                write!(f, "cannot list {}: {source}", path.display())
            }
            Self::Tool { command, problem } => write!(f, "`{command}`: {problem}"),
            Self::BadReport { problem } => {
                write!(f, "the validator script gave no usable report: {problem}")
            }
            Self::Issues(summary) => write!(
                f,
                "glTF-Validator found {} errors and {} warnings in {} files",
                summary.errors,
                summary.warnings,
                summary.files.len()
            ),
        }
    }
}

impl std::error::Error for CheckGltfError {}

/// The folder that pins and runs the validator: `tools/gltf-validator` in this repository.
pub fn validator_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join("tools")
        .join("gltf-validator")
}

/// Validates every `.glb`/`.gltf` under `dir` (see the module documentation), printing each
/// file's findings and the totals. `Ok` only when there is at least one file and no file has
/// an error or a warning.
pub fn check_gltf(dir: &Path) -> Result<CheckSummary, CheckGltfError> {
    check_gltf_with(dir, &validator_dir())
}

/// [`check_gltf`] with the validator folder given (it must hold `package.json` and
/// `validate.mjs`).
pub fn check_gltf_with(dir: &Path, tool_dir: &Path) -> Result<CheckSummary, CheckGltfError> {
    let files = find_gltf_files(dir)?;
    if files.is_empty() {
        return Err(CheckGltfError::NoFiles {
            dir: dir.to_path_buf(),
        });
    }
    install_validator(tool_dir)?;
    let mut summary = CheckSummary::default();
    for batch in files.chunks(FILES_PER_RUN) {
        let (validator, reports) = run_validator(tool_dir, batch)?;
        summary.validator = validator;
        for report in reports {
            summary.add(report);
        }
    }
    let mut out = io::stdout().lock();
    // Printing is best effort: a closed stdout must not turn a pass into a failure.
    let _ = print_summary(&mut out, &summary);
    if summary.passed() {
        Ok(summary)
    } else {
        Err(CheckGltfError::Issues(summary))
    }
}

/// Every `.glb` and `.gltf` (any letter case) under `dir`, recursively, sorted. Symbolic links
/// to directories are not followed.
pub fn find_gltf_files(dir: &Path) -> Result<Vec<PathBuf>, CheckGltfError> {
    let mut files = Vec::new();
    let mut pending = vec![dir.to_path_buf()];
    while let Some(current) = pending.pop() {
        let read_error = |source| CheckGltfError::ReadDir {
            path: current.clone(),
            source,
        };
        for entry in std::fs::read_dir(&current).map_err(read_error)? {
            let entry = entry.map_err(read_error)?;
            let kind = entry.file_type().map_err(read_error)?;
            let path = entry.path();
            if kind.is_dir() {
                pending.push(path);
            } else if is_gltf(&path) {
                files.push(path);
            }
        }
    }
    files.sort();
    Ok(files)
}

fn is_gltf(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("glb") || e.eq_ignore_ascii_case("gltf"))
}

/// Installs the pinned validator into `tool_dir/node_modules` unless it is there.
fn install_validator(tool_dir: &Path) -> Result<(), CheckGltfError> {
    let installed = tool_dir
        .join("node_modules")
        .join("gltf-validator")
        .join("package.json");
    if installed.is_file() {
        return Ok(());
    }
    let subcommand = if tool_dir.join("package-lock.json").is_file() {
        "ci"
    } else {
        "install"
    };
    let command = format!(
        "npm {subcommand} --no-audit --no-fund (in {})",
        tool_dir.display()
    );
    let mut err = io::stderr().lock();
    let _ = writeln!(err, "installing glTF-Validator: {command}");
    let status = Command::new("npm")
        .args([subcommand, "--no-audit", "--no-fund"])
        .current_dir(tool_dir)
        .stdout(Stdio::inherit())
        .stderr(Stdio::inherit())
        .status()
        .map_err(|e| CheckGltfError::Tool {
            command: command.clone(),
            problem: format!("cannot start npm ({e}); install Node.js and npm"),
        })?;
    if !status.success() {
        return Err(CheckGltfError::Tool {
            command,
            problem: format!("failed ({status})"),
        });
    }
    if !installed.is_file() {
        return Err(CheckGltfError::Tool {
            command,
            problem: format!("ran, but {} is still missing", installed.display()),
        });
    }
    Ok(())
}

/// Runs `node validate.mjs --json FILES` and parses its report. The script exits 0 (clean) or
/// 1 (errors or warnings) with a report; anything else is a failure of the tool.
fn run_validator(
    tool_dir: &Path,
    files: &[PathBuf],
) -> Result<(String, Vec<FileReport>), CheckGltfError> {
    let script = tool_dir.join("validate.mjs");
    let command = format!("node {} --json FILE...", script.display());
    let output = Command::new("node")
        .arg(&script)
        .arg("--json")
        .args(files)
        .stderr(Stdio::inherit())
        .output()
        .map_err(|e| CheckGltfError::Tool {
            command: command.clone(),
            problem: format!("cannot start node ({e}); install Node.js"),
        })?;
    match output.status.code() {
        Some(0 | 1) => {}
        _ => {
            return Err(CheckGltfError::Tool {
                command,
                problem: format!("failed ({})", output.status),
            });
        }
    }
    let text = String::from_utf8_lossy(&output.stdout);
    parse_report(&text)
}

/// Parses the JSON report of `validate.mjs --json`.
pub fn parse_report(text: &str) -> Result<(String, Vec<FileReport>), CheckGltfError> {
    let bad = |problem: &str| CheckGltfError::BadReport {
        problem: problem.to_owned(),
    };
    let report: Value =
        serde_json::from_str(text.trim()).map_err(|e| CheckGltfError::BadReport {
            problem: e.to_string(),
        })?;
    let validator = report["validator"]
        .as_str()
        .unwrap_or("unknown version")
        .to_owned();
    let files = report["files"]
        .as_array()
        .ok_or_else(|| bad("no `files` array"))?;
    let count = |file: &Value, key: &str| {
        file[key]
            .as_u64()
            .ok_or_else(|| bad(&format!("a file has no count of {key}")))
    };
    let mut reports = Vec::with_capacity(files.len());
    for file in files {
        let path = file["path"]
            .as_str()
            .ok_or_else(|| bad("a file has no path"))?;
        let messages = file["messages"]
            .as_array()
            .map(|messages| messages.iter().map(message_line).collect())
            .unwrap_or_default();
        reports.push(FileReport {
            path: PathBuf::from(path),
            errors: count(file, "errors")?,
            warnings: count(file, "warnings")?,
            infos: count(file, "infos")?,
            hints: count(file, "hints")?,
            messages,
        });
    }
    Ok((validator, reports))
}

fn message_line(message: &Value) -> String {
    let text = |key: &str| message[key].as_str().map(str::to_owned);
    let severity = text("severity").unwrap_or_else(|| "issue".to_owned());
    let code = text("code").unwrap_or_default();
    let pointer = match &message["pointer"] {
        Value::Null => String::new(),
        Value::String(s) => format!(" at {s}"),
        other => format!(" at {other}"),
    };
    let body = text("message").unwrap_or_default();
    format!("{severity} {code}{pointer}: {body}")
}

/// Prints each file's counts and messages, then the totals.
pub fn print_summary(out: &mut dyn Write, summary: &CheckSummary) -> io::Result<()> {
    for file in &summary.files {
        writeln!(
            out,
            "{}: {} errors, {} warnings, {} infos, {} hints",
            file.path.display(),
            file.errors,
            file.warnings,
            file.infos,
            file.hints
        )?;
        for message in &file.messages {
            writeln!(out, "  {message}")?;
        }
    }
    writeln!(
        out,
        "glTF-Validator {}: {} files, {} errors, {} warnings, {} infos, {} hints",
        summary.validator,
        summary.files.len(),
        summary.errors,
        summary.warnings,
        summary.infos,
        summary.hints
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_gltf_files_recursively_in_sorted_order() {
        let dir = std::env::temp_dir().join(format!("check-gltf-find-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("frames")).unwrap();
        for name in [
            "sequence.glb",
            "frames/frame_0002.glb",
            "frames/frame_0001.GLB",
            "a.gltf",
        ] {
            std::fs::write(dir.join(name), b"").unwrap();
        }
        for name in ["metrics.csv", "frames/frame.glb.tmp", "volume.png"] {
            std::fs::write(dir.join(name), b"").unwrap();
        }
        let found = find_gltf_files(&dir).unwrap();
        let expected: Vec<PathBuf> = [
            "a.gltf",
            "frames/frame_0001.GLB",
            "frames/frame_0002.glb",
            "sequence.glb",
        ]
        .iter()
        .map(|name| dir.join(name))
        .collect();
        std::fs::remove_dir_all(&dir).unwrap();
        assert_eq!(found, expected);
    }

    #[test]
    fn parses_the_script_report_and_sums_it() {
        let text = r#"{"validator":"2.0.0-dev.3.10","files":[
            {"path":"a.glb","errors":0,"warnings":1,"infos":2,"hints":3,"messages":[
                {"severity":"warning","code":"NODE_EMPTY","pointer":"/nodes/1","message":"Empty node."}]},
            {"path":"b.glb","errors":2,"warnings":0,"infos":0,"hints":0,"messages":[
                {"severity":"error","code":"GLB_UNEXPECTED_END_OF_HEADER","pointer":7,"message":"Unexpected end of header."},
                {"severity":"error","code":"X","pointer":null,"message":"m"}]}],
            "totals":{"files":2,"errors":2,"warnings":1,"infos":2,"hints":3}}"#;
        let (validator, reports) = parse_report(text).unwrap();
        assert_eq!(validator, "2.0.0-dev.3.10");
        assert_eq!(
            reports[0].messages,
            ["warning NODE_EMPTY at /nodes/1: Empty node."]
        );
        assert_eq!(
            reports[1].messages,
            [
                "error GLB_UNEXPECTED_END_OF_HEADER at 7: Unexpected end of header.",
                "error X: m"
            ]
        );
        let mut summary = CheckSummary::default();
        for report in reports {
            summary.add(report);
        }
        assert_eq!(
            (
                summary.errors,
                summary.warnings,
                summary.infos,
                summary.hints
            ),
            (2, 1, 2, 3)
        );
        assert!(!summary.passed());
        assert!(matches!(
            parse_report("not json"),
            Err(CheckGltfError::BadReport { .. })
        ));
    }
}
