//! The error of every file operation in this crate: the file's path and what went wrong.

use std::fmt;
use std::path::{Path, PathBuf};

use meniscus_mesh::MeshError;

use crate::MeshFormat;
use crate::gltf::GltfError;

/// Why reading or writing a file failed, with the path of the file.
///
/// Displayed compiler-style: `path:line:column: message` when the position is known.
#[derive(Debug)]
pub struct IoError {
    path: PathBuf,
    kind: IoErrorKind,
}

/// The operating-system call that failed, as named in an [`IoErrorKind::Io`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FileOperation {
    /// Opening an existing file for reading.
    Open,
    /// Reading from a file.
    Read,
    /// Creating the temporary file of an atomic write.
    Create,
    /// Writing to the temporary file.
    Write,
    /// Flushing and syncing the temporary file (or the directory after the rename).
    Sync,
    /// Renaming the temporary file over the target.
    Rename,
}

/// What is wrong with one face of a mesh file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum FaceProblem {
    /// The face has fewer than three vertices (`count` of them).
    TooFewVertices {
        /// Number of vertex indices the face lists.
        count: usize,
    },
    /// The face lists a negative vertex index.
    NegativeIndex {
        /// The index as written in the file.
        index: i64,
    },
}

/// What went wrong, without the path (see [`IoError::kind`]).
#[derive(Debug)]
pub enum IoErrorKind {
    /// An operating-system call failed.
    Io {
        /// Which call.
        operation: FileOperation,
        /// The system's error.
        source: std::io::Error,
    },
    /// The content does not parse as the format. `line` and `column` are 1-based and present
    /// where the parser tells them (text formats; never inside binary PLY payloads).
    Parse {
        /// The format the file was read as.
        format: MeshFormat,
        /// The offending line, if known.
        line: Option<usize>,
        /// The offending column, if known.
        column: Option<usize>,
        /// The parser's explanation.
        message: String,
    },
    /// The file lacks an element or property a surface needs (PLY: `vertex` with `x`, `y`, `z`;
    /// `face` with `vertex_indices`), or declares it with a type this crate does not read.
    MissingData {
        /// The element and property, such as `vertex.x`.
        what: String,
        /// What is wrong with it.
        message: String,
    },
    /// Face `face` (0-based, in file order) cannot become triangles.
    InvalidFace {
        /// Index of the face in the file.
        face: usize,
        /// What is wrong with it.
        problem: FaceProblem,
    },
    /// The triangles do not form the kind of surface asked for (or, when writing, the mesh has
    /// an index out of range or a non-finite coordinate). The [`MeshError`] names the vertex,
    /// triangle or edge; triangle indices count triangles after fan triangulation, in file order.
    Mesh(MeshError),
    /// The extension names no format this function handles.
    UnknownFormat,
    /// A glTF file cannot be made from the frames given.
    Gltf(GltfError),
}

impl IoError {
    /// An error about the file at `path`.
    pub fn new(path: impl Into<PathBuf>, kind: IoErrorKind) -> Self {
        Self {
            path: path.into(),
            kind,
        }
    }

    pub(crate) fn io(path: &Path, operation: FileOperation, source: std::io::Error) -> Self {
        Self::new(path, IoErrorKind::Io { operation, source })
    }

    pub(crate) fn unknown_format(path: &Path) -> Self {
        Self::new(path, IoErrorKind::UnknownFormat)
    }

    /// The file the error is about.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// What went wrong.
    pub fn kind(&self) -> &IoErrorKind {
        &self.kind
    }

    /// Gives back what went wrong.
    pub fn into_kind(self) -> IoErrorKind {
        self.kind
    }

    /// The 1-based line of a parse error, if known.
    pub fn line(&self) -> Option<usize> {
        match self.kind {
            IoErrorKind::Parse { line, .. } => line,
            _ => None,
        }
    }

    /// The mesh validation error, if that is what this is.
    pub fn mesh_error(&self) -> Option<&MeshError> {
        match &self.kind {
            IoErrorKind::Mesh(error) => Some(error),
            _ => None,
        }
    }
}

impl fmt::Display for FileOperation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Open => "cannot open",
            Self::Read => "cannot read",
            Self::Create => "cannot create a temporary file for",
            Self::Write => "cannot write",
            Self::Sync => "cannot sync",
            Self::Rename => "cannot rename the temporary file over",
        })
    }
}

impl fmt::Display for IoError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let path = self.path.display();
        match &self.kind {
            IoErrorKind::Io { operation, source } => write!(f, "{operation} {path}: {source}"),
            IoErrorKind::Parse {
                format,
                line,
                column,
                message,
            } => {
                write!(f, "{path}")?;
                if let Some(line) = line {
                    write!(f, ":{line}")?;
                    if let Some(column) = column {
                        write!(f, ":{column}")?;
                    }
                }
                write!(f, ": not valid {format}: {message}")
            }
            IoErrorKind::MissingData { what, message } => write!(f, "{path}: {what}: {message}"),
            IoErrorKind::InvalidFace { face, problem } => match problem {
                FaceProblem::TooFewVertices { count } => write!(
                    f,
                    "{path}: face {face} has {count} vertices; a face needs at least three"
                ),
                FaceProblem::NegativeIndex { index } => {
                    write!(
                        f,
                        "{path}: face {face} has the negative vertex index {index}"
                    )
                }
            },
            IoErrorKind::Mesh(error) => write!(f, "{path}: {error}"),
            IoErrorKind::UnknownFormat => write!(
                f,
                "{path}: unknown mesh format (the extension must be .obj or .ply)"
            ),
            IoErrorKind::Gltf(error) => write!(f, "{path}: {error}"),
        }
    }
}

impl std::error::Error for IoError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match &self.kind {
            IoErrorKind::Io { source, .. } => Some(source),
            IoErrorKind::Mesh(error) => Some(error),
            IoErrorKind::Gltf(error) => Some(error),
            _ => None,
        }
    }
}
