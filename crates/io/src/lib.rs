//! Mesh files and glTF 2.0 exports for meniscus, every one written atomically.
//!
//! - [`obj`] and [`ply`] read and write [`TriMesh`] surfaces as Wavefront OBJ and PLY (ASCII
//!   and binary little-endian), parsing with the `tobj` and `ply-rs-bw` crates. Reading checks
//!   the surface as [`ReadOptions::surface`] asks (closed by default) and fails with an
//!   [`IoError`] that names the file and, where the parser knows it, the line.
//! - [`gltf`] writes binary glTF (`.glb`): one frame, or a whole simulation as one animated
//!   sequence that Blender or any glTF viewer plays.
//! - [`atomic`] writes every file through a temporary file in the target's directory that is
//!   flushed, synced and renamed over the target, so an interrupted run leaves the old file or
//!   nothing, never a truncated one. [`write_atomic`] is there for any other output (CSV, JSON,
//!   SVG, PNG).
//!
//! [`read_mesh`] and [`write_mesh`] pick the format from the file extension.

pub mod atomic;
mod error;
pub mod gltf;
mod normals;
pub mod obj;
pub mod ply;
mod surface;

use std::path::Path;

pub use atomic::{AtomicFile, write_atomic, write_atomic_with};
pub use error::{FaceProblem, FileOperation, IoError, IoErrorKind};
pub use gltf::{FrameInfo, GltfConfig, GltfError, GltfSequenceWriter, SurfaceMaterial};
pub use meniscus_mesh::{MeshError, TriMesh};
pub use normals::vertex_normals;
pub use ply::PlyEncoding;
pub use surface::{ReadOptions, SurfaceKind};

/// A mesh file format this crate reads or writes, as named by a file extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeshFormat {
    /// Wavefront OBJ (`.obj`), text.
    Obj,
    /// Stanford PLY (`.ply`), ASCII or binary.
    Ply,
}

impl MeshFormat {
    /// The format named by `path`'s extension (case-insensitive), if any.
    pub fn from_path(path: &Path) -> Option<Self> {
        let extension = path.extension()?.to_str()?.to_ascii_lowercase();
        match extension.as_str() {
            "obj" => Some(Self::Obj),
            "ply" => Some(Self::Ply),
            _ => None,
        }
    }
}

impl std::fmt::Display for MeshFormat {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Obj => "OBJ",
            Self::Ply => "PLY",
        })
    }
}

/// Reads an OBJ or PLY file, the format chosen by the extension, checked as `options` says.
///
/// Fails with [`IoErrorKind::UnknownFormat`] for any other extension; see [`obj::read_obj_with`]
/// and [`ply::read_ply_with`] for the rest.
pub fn read_mesh(path: impl AsRef<Path>, options: &ReadOptions) -> Result<TriMesh, IoError> {
    let path = path.as_ref();
    match MeshFormat::from_path(path) {
        Some(MeshFormat::Obj) => obj::read_obj_with(path, options),
        Some(MeshFormat::Ply) => ply::read_ply_with(path, options),
        None => Err(IoError::unknown_format(path)),
    }
}

/// Writes `mesh` as OBJ or PLY (binary little-endian), the format chosen by the extension.
///
/// Fails with [`IoErrorKind::UnknownFormat`] for any other extension.
pub fn write_mesh(path: impl AsRef<Path>, mesh: &TriMesh) -> Result<(), IoError> {
    let path = path.as_ref();
    match MeshFormat::from_path(path) {
        Some(MeshFormat::Obj) => obj::write_obj(path, mesh),
        Some(MeshFormat::Ply) => ply::write_ply(path, mesh, PlyEncoding::BinaryLittleEndian),
        None => Err(IoError::unknown_format(path)),
    }
}
