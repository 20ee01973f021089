//! Stanford PLY, ASCII or binary little-endian: read and written with the `ply-rs-bw` crate.
//!
//! Reading takes the `vertex` element's `x`, `y`, `z` (float or double) and the `face`
//! element's `vertex_indices` (or `vertex_index`) list of any integer type; every other element
//! and property is skipped. Faces with more than three vertices are **triangulated as fans**
//! around their first vertex; a face with fewer than three vertices, or a negative index, is
//! an [`IoErrorKind::InvalidFace`] naming the face. Vertex order is the file's. Indices out of
//! range, and every other surface defect, surface as [`IoErrorKind::Mesh`] from the validation
//! that [`ReadOptions::surface`] chooses, naming the triangle (triangles count after
//! triangulation, in file order). Parse errors carry the line for the header and ASCII data
//! (ply-rs-bw's count), never for binary data. Big-endian files are read too.
//!
//! Writing puts `x`, `y`, `z` as `double` (so files read back bit for bit) and faces as
//! `list uchar uint vertex_indices`, in the mesh's order.

use std::fs::File;
use std::io::{self, BufReader, Write};
use std::path::Path;

use glam::DVec3;
use meniscus_mesh::TriMesh;
use ply_rs_bw::parser::{ParseError, Parser, Reader};
use ply_rs_bw::ply::{
    BeginList, ElementDef, Encoding, Header, PropertyAccess, PropertyAccessResult, PropertyDef,
    PropertyType, ScalarType,
};
use ply_rs_bw::writer::Writer;

use crate::surface::{build_mesh, check_soup};
use crate::{
    FaceProblem, FileOperation, IoError, IoErrorKind, MeshFormat, ReadOptions, write_atomic_with,
};

/// How a PLY file stores its data.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlyEncoding {
    /// Text, one element per line.
    Ascii,
    /// Binary, little-endian (the compact choice).
    BinaryLittleEndian,
}

/// The face list property names this reader recognises (the first is what it writes).
const FACE_INDEX_NAMES: [&str; 2] = ["vertex_indices", "vertex_index"];

/// Reads a closed surface from a PLY file (see the module documentation).
pub fn read_ply(path: impl AsRef<Path>) -> Result<TriMesh, IoError> {
    read_ply_with(path, &ReadOptions::default())
}

/// Reads a PLY file, accepting the surfaces `options` allows.
///
/// Fails if the file cannot be opened ([`IoErrorKind::Io`]), does not parse
/// ([`IoErrorKind::Parse`]), lacks vertex coordinates or face indices
/// ([`IoErrorKind::MissingData`]), has a face that cannot be triangulated
/// ([`IoErrorKind::InvalidFace`]), or is not the surface asked for ([`IoErrorKind::Mesh`]).
pub fn read_ply_with(path: impl AsRef<Path>, options: &ReadOptions) -> Result<TriMesh, IoError> {
    let path = path.as_ref();
    let file = File::open(path).map_err(|e| IoError::io(path, FileOperation::Open, e))?;
    let (positions, faces) =
        read_elements(BufReader::new(file)).map_err(|kind| IoError::new(path, kind))?;
    let triangles = triangulate(&faces).map_err(|kind| IoError::new(path, kind))?;
    build_mesh(positions, triangles, options.surface)
        .map_err(|error| IoError::new(path, IoErrorKind::Mesh(error)))
}

/// Writes `mesh` as PLY with the given encoding, atomically.
///
/// Fails with [`IoErrorKind::Mesh`] (and writes nothing) if the mesh has an index out of range
/// or a non-finite coordinate.
pub fn write_ply(
    path: impl AsRef<Path>,
    mesh: &TriMesh,
    encoding: PlyEncoding,
) -> Result<(), IoError> {
    let path = path.as_ref();
    check_soup(mesh.positions(), mesh.triangles())
        .map_err(|error| IoError::new(path, IoErrorKind::Mesh(error)))?;
    write_atomic_with(path, |out| write_ply_data(out, mesh, encoding))
}

fn write_ply_data(
    mut out: &mut dyn Write,
    mesh: &TriMesh,
    encoding: PlyEncoding,
) -> io::Result<()> {
    let mut header = Header::new();
    header.encoding = match encoding {
        PlyEncoding::Ascii => Encoding::Ascii,
        PlyEncoding::BinaryLittleEndian => Encoding::BinaryLittleEndian,
    };
    header.comments.push(format!(
        "meniscus: {} vertices, {} triangles",
        mesh.vertex_count(),
        mesh.triangle_count()
    ));
    let mut vertex = ElementDef::new("vertex".to_owned());
    vertex.count = mesh.vertex_count();
    for name in ["x", "y", "z"] {
        let property = PropertyDef::new(name.to_owned(), PropertyType::Scalar(ScalarType::Double));
        vertex.properties.insert(name.to_owned(), property);
    }
    let mut face = ElementDef::new("face".to_owned());
    face.count = mesh.triangle_count();
    let list = PropertyType::List(ScalarType::UChar, ScalarType::UInt);
    face.properties.insert(
        FACE_INDEX_NAMES[0].to_owned(),
        PropertyDef::new(FACE_INDEX_NAMES[0].to_owned(), list),
    );
    header.elements.insert(vertex.name.clone(), vertex.clone());
    header.elements.insert(face.name.clone(), face.clone());

    let vertex_writer = Writer::<PlyVertex>::new();
    let face_writer = Writer::<PlyFace>::new();
    vertex_writer.write_header(&mut out, &header)?;
    for p in mesh.positions() {
        let element = PlyVertex { xyz: p.to_array() };
        match encoding {
            PlyEncoding::Ascii => vertex_writer.write_ascii_element(&mut out, &element, &vertex)?,
            PlyEncoding::BinaryLittleEndian => {
                vertex_writer.write_little_endian_element(&mut out, &element, &vertex)?
            }
        };
    }
    let mut element = PlyFace::default();
    for triangle in mesh.triangles() {
        element.unsigned.clear();
        element.unsigned.extend_from_slice(triangle);
        match encoding {
            PlyEncoding::Ascii => face_writer.write_ascii_element(&mut out, &element, &face)?,
            PlyEncoding::BinaryLittleEndian => {
                face_writer.write_little_endian_element(&mut out, &element, &face)?
            }
        };
    }
    Ok(())
}

/// One `vertex` element: only the coordinates are kept.
#[derive(Clone, Copy, Debug, Default)]
struct PlyVertex {
    xyz: [f64; 3],
}

impl PlyVertex {
    fn set(&mut self, name: &str, value: f64) -> PropertyAccessResult {
        let axis = match name {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            _ => return PropertyAccessResult::Ignored,
        };
        self.xyz[axis] = value;
        PropertyAccessResult::Set
    }
}

impl PropertyAccess for PlyVertex {
    fn new() -> Self {
        Self::default()
    }

    fn set_float(&mut self, name: &str, value: f32) -> PropertyAccessResult {
        self.set(name, f64::from(value))
    }

    fn set_double(&mut self, name: &str, value: f64) -> PropertyAccessResult {
        self.set(name, value)
    }

    fn get_double(&self, name: &str) -> Option<f64> {
        match name {
            "x" => Some(self.xyz[0]),
            "y" => Some(self.xyz[1]),
            "z" => Some(self.xyz[2]),
            _ => None,
        }
    }
}

/// One `face` element: its vertex indices, as read (`uint` lists land in `unsigned`, every
/// other integer list in `signed`).
#[derive(Clone, Debug, Default)]
struct PlyFace {
    unsigned: Vec<u32>,
    signed: Vec<i32>,
}

fn is_face_index(name: &str) -> bool {
    FACE_INDEX_NAMES.contains(&name)
}

impl PlyFace {
    fn set_signed(
        &mut self,
        name: &str,
        values: impl Iterator<Item = i32>,
    ) -> PropertyAccessResult {
        if !is_face_index(name) {
            return PropertyAccessResult::Ignored;
        }
        self.signed.clear();
        self.signed.extend(values);
        PropertyAccessResult::Set
    }

    /// The indices as written, whichever list type held them.
    fn indices(&self) -> impl Iterator<Item = i64> + '_ {
        let unsigned = self.unsigned.iter().map(|&i| i64::from(i));
        let signed = self.signed.iter().map(|&i| i64::from(i));
        unsigned.chain(signed)
    }
}

impl PropertyAccess for PlyFace {
    fn new() -> Self {
        Self::default()
    }

    fn begin_list_uint(&mut self, name: &str, _len: usize) -> BeginList<'_, u32> {
        if is_face_index(name) {
            BeginList::Fill(&mut self.unsigned)
        } else {
            BeginList::UseSetter
        }
    }

    fn begin_list_int(&mut self, name: &str, _len: usize) -> BeginList<'_, i32> {
        if is_face_index(name) {
            BeginList::Fill(&mut self.signed)
        } else {
            BeginList::UseSetter
        }
    }

    fn set_list_char(&mut self, name: &str, value: Vec<i8>) -> PropertyAccessResult {
        self.set_signed(name, value.into_iter().map(i32::from))
    }

    fn set_list_uchar(&mut self, name: &str, value: Vec<u8>) -> PropertyAccessResult {
        self.set_signed(name, value.into_iter().map(i32::from))
    }

    fn set_list_short(&mut self, name: &str, value: Vec<i16>) -> PropertyAccessResult {
        self.set_signed(name, value.into_iter().map(i32::from))
    }

    fn set_list_ushort(&mut self, name: &str, value: Vec<u16>) -> PropertyAccessResult {
        self.set_signed(name, value.into_iter().map(i32::from))
    }

    fn get_list_uint(&self, name: &str) -> Option<&[u32]> {
        is_face_index(name).then_some(self.unsigned.as_slice())
    }
}

/// An element this reader does not use: every property is read and dropped.
#[derive(Clone, Copy, Debug, Default)]
struct Skipped;

impl PropertyAccess for Skipped {
    fn new() -> Self {
        Self
    }
}

fn read_elements(source: impl io::BufRead) -> Result<(Vec<DVec3>, Vec<PlyFace>), IoErrorKind> {
    let mut reader = Reader::new(source);
    let header = Parser::<Skipped>::new()
        .read_header(&mut reader)
        .map_err(|e| parse_error(&e, true))?;
    check_header(&header)?;
    let text = header.encoding == Encoding::Ascii;
    let mut positions = None;
    let mut faces = None;
    for (name, element) in &header.elements {
        if positions.is_some() && faces.is_some() {
            // Everything needed is read; later elements are of no interest.
            break;
        }
        match name.as_str() {
            "vertex" => {
                let vertices = Parser::<PlyVertex>::new()
                    .read_payload_for_element(&mut reader, element, &header)
                    .map_err(|e| parse_error(&e, text))?;
                positions = Some(vertices.iter().map(|v| DVec3::from_array(v.xyz)).collect());
            }
            "face" => {
                let read = Parser::<PlyFace>::new()
                    .read_payload_for_element(&mut reader, element, &header)
                    .map_err(|e| parse_error(&e, text))?;
                faces = Some(read);
            }
            _ => {
                Parser::<Skipped>::new()
                    .read_payload_for_element(&mut reader, element, &header)
                    .map_err(|e| parse_error(&e, text))?;
            }
        }
    }
    // `check_header` made sure both elements exist.
    Ok((positions.unwrap_or_default(), faces.unwrap_or_default()))
}

/// Checks that the header declares what a surface needs, with types this reader handles (a
/// property of another type would otherwise be skipped silently).
fn check_header(header: &Header) -> Result<(), IoErrorKind> {
    let missing = |what: &str, message: &str| IoErrorKind::MissingData {
        what: what.to_owned(),
        message: message.to_owned(),
    };
    let vertex = header
        .elements
        .get("vertex")
        .ok_or_else(|| missing("vertex", "the file declares no vertex element"))?;
    for axis in ["x", "y", "z"] {
        let what = format!("vertex.{axis}");
        match vertex.properties.get(axis).map(|p| &p.data_type) {
            Some(PropertyType::Scalar(ScalarType::Float | ScalarType::Double)) => {}
            Some(other) => {
                return Err(missing(
                    &what,
                    &format!("declared as {other:?}; coordinates must be float or double"),
                ));
            }
            None => return Err(missing(&what, "the vertex element has no such property")),
        }
    }
    let face = header
        .elements
        .get("face")
        .ok_or_else(|| missing("face", "the file declares no face element"))?;
    let index = FACE_INDEX_NAMES
        .iter()
        .find_map(|name| face.properties.get(*name).map(|p| (name, &p.data_type)));
    match index {
        Some((_, PropertyType::List(_, ScalarType::Float | ScalarType::Double))) | None => {
            Err(missing(
                "face.vertex_indices",
                "the face element has no integer list vertex_indices (or vertex_index)",
            ))
        }
        Some((_, PropertyType::Scalar(_))) => Err(missing(
            "face.vertex_indices",
            "declared as a scalar; it must be a list",
        )),
        Some(_) => Ok(()),
    }
}

fn parse_error(error: &ParseError, text: bool) -> IoErrorKind {
    // ply-rs-bw's messages span several lines (the offending text on a tab-indented one).
    let message = error
        .to_string()
        .split(['\n', '\t'])
        .map(str::trim)
        .filter(|part| !part.is_empty())
        .collect::<Vec<_>>()
        .join(" ");
    // Its own "Line N: " prefix is redundant with the line we report.
    let message = match error.line() {
        Some(line) => message
            .strip_prefix(&format!("Line {line}: "))
            .map(str::to_owned)
            .unwrap_or(message),
        None => message,
    };
    // In binary data the line count means nothing.
    let line = if text { error.line() } else { None };
    let column = line.and_then(|_| column_in(&message));
    IoErrorKind::Parse {
        format: MeshFormat::Ply,
        line,
        column,
        message,
    }
}

/// The 1-based column within the offending line, which ply-rs-bw only gives inside the text
/// of its grammar's error (`LineCol { line: 1, column: N, .. }` for header lines,
/// `error at 1:N:` for data lines); `None` when the text has neither form.
fn column_in(message: &str) -> Option<usize> {
    let digits = |rest: &str| -> Option<usize> {
        let end = rest
            .find(|c: char| !c.is_ascii_digit())
            .unwrap_or(rest.len());
        rest[..end].parse().ok()
    };
    if let Some(at) = message.find("LineCol { line: 1, column: ") {
        return digits(&message[at + "LineCol { line: 1, column: ".len()..]);
    }
    let at = message.find("error at 1:")?;
    digits(&message[at + "error at 1:".len()..])
}

/// Fan-triangulates the faces, in order.
fn triangulate(faces: &[PlyFace]) -> Result<Vec<[u32; 3]>, IoErrorKind> {
    let mut triangles = Vec::with_capacity(faces.len());
    let mut corners = Vec::new();
    for (index, face) in faces.iter().enumerate() {
        corners.clear();
        for vertex in face.indices() {
            let vertex = u32::try_from(vertex).map_err(|_| IoErrorKind::InvalidFace {
                face: index,
                problem: FaceProblem::NegativeIndex { index: vertex },
            })?;
            corners.push(vertex);
        }
        if corners.len() < 3 {
            return Err(IoErrorKind::InvalidFace {
                face: index,
                problem: FaceProblem::TooFewVertices {
                    count: corners.len(),
                },
            });
        }
        for pair in corners[1..].windows(2) {
            triangles.push([corners[0], pair[0], pair[1]]);
        }
    }
    Ok(triangles)
}
