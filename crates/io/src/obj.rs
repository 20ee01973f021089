//! Wavefront OBJ: read with the `tobj` crate, written as plain `v` and `f` lines.
//!
//! Reading keeps what a surface needs and follows tobj's conventions:
//! - positions are parsed straight into f64 (tobj's `use_f64`), so a file this module wrote
//!   reads back bit for bit; `v x y z w` is divided by `w`, vertex colours are dropped;
//! - polygons with more than three vertices are **triangulated as fans** around their first
//!   vertex (`a b c d` becomes `a b c`, `a c d`); point (`p`) and line (`l`, two-vertex `f`)
//!   elements are ignored; texture coordinates, normals, groups' materials and `mtllib` files
//!   are ignored (no other file is opened);
//! - vertices come in the order in which faces first use them (tobj's order), and vertices no
//!   face uses are dropped, so vertex indices (and those a [`MeshError`] names) may differ from
//!   the file's numbering; triangles keep the file's order;
//! - each `o`/`g` object becomes its own set of vertices (tobj indexes objects separately), and
//!   the objects are concatenated: a closed surface split into several objects reads as open.
//!
//! A malformed line fails with [`IoErrorKind::Parse`] and its line number. tobj reports no
//! positions, so the line is found by reading ever shorter prefixes of the file with tobj
//! itself (a bisection, only on the error path): it is the first line up to which the prefix
//! already fails with the error of the whole file. tobj gives no column.
//!
//! Writing puts one `v` line per vertex (the shortest decimal text that reads back to the same
//! f64) and one `f` line per triangle, in the mesh's order, 1-based.

use std::fs::File;
use std::io::{self, Read, Write};
use std::path::Path;

use glam::DVec3;
use meniscus_mesh::{MeshError, TriMesh};

use crate::surface::{build_mesh, check_soup};
use crate::{FileOperation, IoError, IoErrorKind, MeshFormat, ReadOptions, write_atomic_with};

/// Reads a closed surface from an OBJ file (see the module documentation for the conventions).
pub fn read_obj(path: impl AsRef<Path>) -> Result<TriMesh, IoError> {
    read_obj_with(path, &ReadOptions::default())
}

/// Reads an OBJ file, accepting the surfaces `options` allows.
///
/// Fails if the file cannot be read ([`IoErrorKind::Io`]), does not parse
/// ([`IoErrorKind::Parse`] with the line), or is not the surface asked for
/// ([`IoErrorKind::Mesh`]).
pub fn read_obj_with(path: impl AsRef<Path>, options: &ReadOptions) -> Result<TriMesh, IoError> {
    let path = path.as_ref();
    let bytes = read_file(path)?;
    let (positions, triangles) = parse_obj(&bytes).map_err(|kind| IoError::new(path, kind))?;
    build_mesh(positions, triangles, options.surface)
        .map_err(|error| IoError::new(path, IoErrorKind::Mesh(error)))
}

/// Writes `mesh` as OBJ, atomically.
///
/// Fails with [`IoErrorKind::Mesh`] (and writes nothing) if the mesh has an index out of range
/// or a non-finite coordinate, which no reader could make sense of.
pub fn write_obj(path: impl AsRef<Path>, mesh: &TriMesh) -> Result<(), IoError> {
    let path = path.as_ref();
    check_soup(mesh.positions(), mesh.triangles())
        .map_err(|error| IoError::new(path, IoErrorKind::Mesh(error)))?;
    write_atomic_with(path, |out| write_obj_text(out, mesh))
}

pub(crate) fn read_file(path: &Path) -> Result<Vec<u8>, IoError> {
    let mut file = File::open(path).map_err(|e| IoError::io(path, FileOperation::Open, e))?;
    let mut bytes = Vec::new();
    file.read_to_end(&mut bytes)
        .map_err(|e| IoError::io(path, FileOperation::Read, e))?;
    Ok(bytes)
}

fn write_obj_text(out: &mut dyn Write, mesh: &TriMesh) -> io::Result<()> {
    writeln!(
        out,
        "# meniscus: {} vertices, {} triangles",
        mesh.vertex_count(),
        mesh.triangle_count()
    )?;
    for p in mesh.positions() {
        // `{:?}` prints the shortest text that parses back to the same f64.
        writeln!(out, "v {:?} {:?} {:?}", p.x, p.y, p.z)?;
    }
    for [a, b, c] in mesh.triangles() {
        writeln!(out, "f {} {} {}", a + 1, b + 1, c + 1)?;
    }
    Ok(())
}

/// How tobj is asked to read: one index per corner into the positions (`single_index` off, so
/// texture seams do not split vertices), fan triangulation, points and lines dropped.
fn load_options() -> tobj::LoadOptions {
    tobj::LoadOptions {
        single_index: false,
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
    }
}

fn load(bytes: &[u8]) -> Result<Vec<tobj::Model>, tobj::LoadError> {
    let mut reader = io::Cursor::new(bytes);
    // Materials are of no use here: report every `mtllib` as missing instead of opening it.
    let (models, _materials) = tobj::load_obj_buf(&mut reader, &load_options(), |_| {
        Err(tobj::LoadError::OpenFileFailed)
    })?;
    Ok(models)
}

type Parts = (Vec<DVec3>, Vec<[u32; 3]>);

fn parse_obj(bytes: &[u8]) -> Result<Parts, IoErrorKind> {
    let models = load(bytes).map_err(|error| IoErrorKind::Parse {
        format: MeshFormat::Obj,
        line: locate_error(bytes, error),
        column: None,
        message: error.to_string(),
    })?;
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    for model in models {
        let mesh = model.mesh;
        let offset = u32::try_from(positions.len()).map_err(|_| too_many(positions.len()))?;
        positions.extend(
            mesh.positions
                .chunks_exact(3)
                .map(|c| DVec3::new(c[0], c[1], c[2])),
        );
        for corners in mesh.indices.chunks_exact(3) {
            let mut triangle = [0; 3];
            for (slot, &index) in triangle.iter_mut().zip(corners) {
                *slot = index
                    .checked_add(offset)
                    .ok_or_else(|| too_many(positions.len()))?;
            }
            triangles.push(triangle);
        }
    }
    Ok((positions, triangles))
}

fn too_many(count: usize) -> IoErrorKind {
    IoErrorKind::Mesh(MeshError::TooManyVertices { count })
}

/// The 1-based line at which reading `bytes` with tobj first fails with `error`: the smallest
/// `k` such that the first `k` lines alone fail with it. tobj reads line by line and stops at
/// the first bad one, so for line-level errors this is that line; for errors tobj raises when
/// it closes an object (an index beyond the vertices defined so far) it is the offending face
/// line of an ordinary file (vertices before the faces that use them).
fn locate_error(bytes: &[u8], error: tobj::LoadError) -> Option<usize> {
    let mut line_ends: Vec<usize> = bytes
        .iter()
        .enumerate()
        .filter(|&(_, &b)| b == b'\n')
        .map(|(i, _)| i + 1)
        .collect();
    if line_ends.last().copied().unwrap_or(0) < bytes.len() {
        line_ends.push(bytes.len());
    }
    let fails = |lines: usize| matches!(load(&bytes[..line_ends[lines - 1]]), Err(e) if e == error);
    // Invariant: the first `known_good` lines read (no lines read trivially), the first
    // `known_bad` lines fail with `error`.
    let (mut known_good, mut known_bad) = (0, line_ends.len());
    if known_bad == 0 || !fails(known_bad) {
        return None;
    }
    while known_bad - known_good > 1 {
        let middle = known_good + (known_bad - known_good) / 2;
        if fails(middle) {
            known_bad = middle;
        } else {
            known_good = middle;
        }
    }
    Some(known_bad)
}
