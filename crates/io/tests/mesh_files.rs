//! OBJ and PLY: bit-exact round trips, fan triangulation, and typed errors that name the file,
//! the line or the offending element.

use std::fs;
use std::path::{Path, PathBuf};

use glam::DVec3;
use meniscus_io::{
    FaceProblem, FileOperation, IoError, IoErrorKind, MeshError, PlyEncoding, ReadOptions,
    SurfaceKind, TriMesh, obj, ply, read_mesh, write_mesh,
};
use meniscus_mesh::generators::icosphere;
use meniscus_mesh::rng::SplitMix64;

/// The file formats under test.
#[derive(Clone, Copy, Debug)]
enum Format {
    Obj,
    PlyAscii,
    PlyBinary,
}

const FORMATS: [Format; 3] = [Format::Obj, Format::PlyAscii, Format::PlyBinary];

fn file_name(format: Format) -> &'static str {
    match format {
        Format::Obj => "mesh.obj",
        Format::PlyAscii => "ascii.ply",
        Format::PlyBinary => "binary.ply",
    }
}

fn write(format: Format, path: &Path, mesh: &TriMesh) -> Result<(), IoError> {
    match format {
        Format::Obj => obj::write_obj(path, mesh),
        Format::PlyAscii => ply::write_ply(path, mesh, PlyEncoding::Ascii),
        Format::PlyBinary => ply::write_ply(path, mesh, PlyEncoding::BinaryLittleEndian),
    }
}

fn read(path: &Path, surface: SurfaceKind) -> Result<TriMesh, IoError> {
    read_mesh(path, &ReadOptions::new(surface))
}

fn bits(p: DVec3) -> [u64; 3] {
    [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]
}

/// A closed sphere whose coordinates use every mantissa bit (random radial jitter).
fn jittered_sphere() -> TriMesh {
    let mut rng = SplitMix64::new(7);
    let sphere = icosphere(DVec3::new(0.3, -0.2, 0.1), 0.15, 6);
    let center = DVec3::new(0.3, -0.2, 0.1);
    let (mut positions, triangles) = sphere.into_parts();
    for p in &mut positions {
        *p = center + (*p - center) * (1.0 + 1e-3 * rng.uniform(-1.0, 1.0));
    }
    TriMesh::try_new(positions, triangles).expect("a jittered sphere is still closed")
}

/// A soup whose coordinates are the hard cases of decimal round trips.
fn awkward_soup() -> TriMesh {
    let values = [
        0.1 + 0.2,
        -0.0,
        f64::MIN_POSITIVE / 8.0, // subnormal
        1e300,
        -1.0 / 3.0,
        f64::EPSILON,
        123_456_789.123_456_79,
        f64::MAX,
        -f64::MIN_POSITIVE,
    ];
    let positions = values
        .chunks(3)
        .map(|c| DVec3::new(c[0], c[1], c[2]))
        .chain([DVec3::X, DVec3::Y, DVec3::Z])
        .collect();
    TriMesh::new_unchecked(positions, vec![[0, 1, 2], [3, 4, 5], [0, 4, 5]])
}

/// Writes `mesh`, reads it back as `surface`, and checks the positions bit for bit. OBJ
/// renumbers vertices in first-use order (tobj), so it is checked corner by corner, for a
/// one-to-one renumbering, and for being a fixed point of a second round trip; PLY keeps the
/// order, so it is checked whole.
fn check_round_trip(format: Format, mesh: &TriMesh, surface: SurfaceKind) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(file_name(format));
    write(format, &path, mesh).unwrap();
    let back = read(&path, surface).unwrap_or_else(|e| panic!("{format:?}: {e}"));
    assert_eq!(back.triangle_count(), mesh.triangle_count(), "{format:?}");
    assert_eq!(back.vertex_count(), mesh.vertex_count(), "{format:?}");
    match format {
        Format::Obj => {
            let mut renumbered = vec![None; mesh.vertex_count()];
            for (t, (old, new)) in mesh.triangles().iter().zip(back.triangles()).enumerate() {
                for (&o, &n) in old.iter().zip(new) {
                    let o = o as usize;
                    let n = n as usize;
                    assert_eq!(
                        bits(back.positions()[n]),
                        bits(mesh.positions()[o]),
                        "corner of triangle {t}"
                    );
                    assert_eq!(*renumbered[o].get_or_insert(n), n, "vertex {o} read as two");
                }
            }
            let again = dir.path().join("again.obj");
            write(format, &again, &back).unwrap();
            let twice = read(&again, surface).unwrap();
            assert_eq!(twice.triangles(), back.triangles());
            let twice_bits: Vec<_> = twice.positions().iter().copied().map(bits).collect();
            let back_bits: Vec<_> = back.positions().iter().copied().map(bits).collect();
            assert_eq!(twice_bits, back_bits);
        }
        Format::PlyAscii | Format::PlyBinary => {
            assert_eq!(back.triangles(), mesh.triangles(), "{format:?}");
            let back_bits: Vec<_> = back.positions().iter().copied().map(bits).collect();
            let mesh_bits: Vec<_> = mesh.positions().iter().copied().map(bits).collect();
            assert_eq!(back_bits, mesh_bits, "{format:?}");
        }
    }
}

#[test]
fn closed_sphere_round_trips_bit_exact() {
    let mesh = jittered_sphere();
    for format in FORMATS {
        check_round_trip(format, &mesh, SurfaceKind::Closed);
    }
}

#[test]
fn awkward_coordinates_round_trip_bit_exact() {
    let mesh = awkward_soup();
    for format in FORMATS {
        check_round_trip(format, &mesh, SurfaceKind::Soup);
    }
}

#[test]
fn write_mesh_picks_the_format_from_the_extension() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = icosphere(DVec3::ZERO, 1.0, 2);
    let path = dir.path().join("sphere.PLY");
    write_mesh(&path, &mesh).unwrap();
    let bytes = fs::read(&path).unwrap();
    assert!(bytes.starts_with(b"ply\nformat binary_little_endian 1.0\n"));
    assert_eq!(read(&path, SurfaceKind::Closed).unwrap(), mesh);

    let unknown = dir.path().join("sphere.stl");
    let error = write_mesh(&unknown, &mesh).unwrap_err();
    assert!(matches!(error.kind(), IoErrorKind::UnknownFormat));
    assert_eq!(error.path(), unknown);
    assert!(!unknown.exists());
}

/// The unit cube as six quads, outward.
const CUBE_QUADS: [[u32; 4]; 6] = [
    [0, 3, 2, 1],
    [4, 5, 6, 7],
    [0, 1, 5, 4],
    [1, 2, 6, 5],
    [2, 3, 7, 6],
    [3, 0, 4, 7],
];
const CUBE_CORNERS: [[f64; 3]; 8] = [
    [0.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [1.0, 1.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
    [1.0, 0.0, 1.0],
    [1.0, 1.0, 1.0],
    [0.0, 1.0, 1.0],
];

fn cube_obj() -> String {
    let mut text = String::new();
    for [x, y, z] in CUBE_CORNERS {
        text += &format!("v {x} {y} {z}\n");
    }
    for [a, b, c, d] in CUBE_QUADS {
        text += &format!("f {} {} {} {}\n", a + 1, b + 1, c + 1, d + 1);
    }
    text
}

fn cube_ply() -> String {
    let mut text = String::from(
        "ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\n\
         property float z\nelement face 6\nproperty list uchar int vertex_indices\nend_header\n",
    );
    for [x, y, z] in CUBE_CORNERS {
        text += &format!("{x} {y} {z}\n");
    }
    for [a, b, c, d] in CUBE_QUADS {
        text += &format!("4 {a} {b} {c} {d}\n");
    }
    text
}

#[test]
fn quads_are_fan_triangulated_into_a_closed_cube() {
    let dir = tempfile::tempdir().unwrap();
    for (name, text) in [("cube.obj", cube_obj()), ("cube.ply", cube_ply())] {
        let path = dir.path().join(name);
        fs::write(&path, text).unwrap();
        let cube = read(&path, SurfaceKind::Closed).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(cube.triangle_count(), 12, "{name}");
        // Exact: the corners are small integers.
        assert_eq!(cube.signed_volume(), 1.0, "{name}");
        // The fan of quad (a, b, c, d) is (a, b, c), (a, c, d).
        let [a, b, c, d] = CUBE_QUADS[0];
        let corner = |i: u32| DVec3::from_array(CUBE_CORNERS[i as usize]);
        let first = [corner(a), corner(b), corner(c)];
        let second = [corner(a), corner(c), corner(d)];
        assert_eq!(cube.triangle_corners(0), first, "{name}");
        assert_eq!(cube.triangle_corners(1), second, "{name}");
    }
}

/// What a read must fail with.
#[derive(Debug)]
enum Expected {
    /// A parse error at this 1-based line (or with no line).
    ParseAt(Option<usize>),
    /// A parse error at this 1-based line and column.
    ParseAtColumn(usize, usize),
    /// This mesh validation error.
    Mesh(MeshError),
    /// This face problem.
    Face(usize, FaceProblem),
    /// Missing data about this element property.
    Missing(&'static str),
}

/// Writes `content` to a file called `name`, reads it as `surface`, and checks the error: its
/// kind, and that it carries the file's path.
fn check_read_error(name: &str, content: &[u8], surface: SurfaceKind, expected: Expected) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    fs::write(&path, content).unwrap();
    let error = read(&path, surface).expect_err(name);
    assert_eq!(error.path(), path, "{name}");
    assert!(
        error.to_string().contains(&path.display().to_string()),
        "{name}: {error}"
    );
    match (&expected, error.kind()) {
        (Expected::ParseAt(line), IoErrorKind::Parse { line: got, .. }) => {
            assert_eq!(got, line, "{name}: {error}");
            if let Some(line) = line {
                let located = format!("{}:{line}:", path.display());
                assert!(error.to_string().starts_with(&located), "{name}: {error}");
            }
        }
        (
            Expected::ParseAtColumn(line, column),
            IoErrorKind::Parse {
                line: l, column: c, ..
            },
        ) => {
            assert_eq!((*l, *c), (Some(*line), Some(*column)), "{name}: {error}");
            let located = format!("{}:{line}:{column}:", path.display());
            assert!(error.to_string().starts_with(&located), "{name}: {error}");
        }
        (Expected::Mesh(mesh_error), IoErrorKind::Mesh(got)) => {
            assert_eq!(got, mesh_error, "{name}")
        }
        (
            Expected::Face(face, problem),
            IoErrorKind::InvalidFace {
                face: f,
                problem: p,
            },
        ) => {
            assert_eq!((f, p), (face, problem), "{name}");
        }
        (Expected::Missing(what), IoErrorKind::MissingData { what: got, .. }) => {
            assert_eq!(got, what, "{name}");
        }
        _ => panic!("{name}: expected {expected:?}, got {error:?}"),
    }
}

const TRIANGLE_OBJ: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";

#[test]
fn malformed_obj_lines_are_located() {
    use Expected::ParseAt;
    let cases: [(&str, &str, Option<usize>); 6] = [
        (
            "bad_number.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 zero\nf 1 2 3\n",
            Some(3),
        ),
        ("short_vertex.obj", "# comment\n\nv 0 0\nv 1 0 0\n", Some(3)),
        (
            "bad_face.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 q\n",
            Some(4),
        ),
        (
            "crlf.obj",
            "v 0 0 0\r\nv 1 0 0\r\nv 0 1 0\r\nf 1 2 3\r\nvn 0 0\r\n",
            Some(5),
        ),
        // tobj checks indices when it closes the object; the line is still found.
        (
            "index_beyond.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 9\nv 1 1 1\n",
            Some(5),
        ),
        (
            "zero_index.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n",
            Some(4),
        ),
    ];
    for (name, content, line) in cases {
        check_read_error(name, content.as_bytes(), SurfaceKind::Soup, ParseAt(line));
    }
}

#[test]
fn malformed_ply_lines_are_located() {
    use Expected::{ParseAt, ParseAtColumn};
    let header = "ply\nformat ascii 1.0\nelement vertex 3\nproperty double x\nproperty double y\n\
                  property double z\nelement face 1\nproperty list uchar uint vertex_indices\n\
                  end_header\n";
    let bad_header = header.replace("property double y", "property doubel y");
    let bad_value = format!("{header}0 0 0\n1 0 0\n0 one 0\n3 0 1 2\n");
    let short_list = format!("{header}0 0 0\n1 0 0\n0 1 0\n3 0 1\n");
    let truncated = format!("{header}0 0 0\n1 0 0\n");
    // ply-rs-bw's grammar also tells the column: the `d` of `doubel`, the `o` of `one`.
    check_read_error(
        "bad_header.ply",
        bad_header.as_bytes(),
        SurfaceKind::Soup,
        ParseAtColumn(5, 10),
    );
    check_read_error(
        "bad_value.ply",
        bad_value.as_bytes(),
        SurfaceKind::Soup,
        ParseAtColumn(12, 3),
    );
    let cases = [
        ("short_list.ply", short_list, Some(13)),
        ("truncated.ply", truncated, Some(12)),
        ("no_magic.ply", "plyx\n".to_owned(), Some(1)),
    ];
    for (name, content, line) in cases {
        check_read_error(name, content.as_bytes(), SurfaceKind::Soup, ParseAt(line));
    }

    // A binary file cut short: the error has no line (lines mean nothing in binary data).
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("whole.ply");
    ply::write_ply(
        &path,
        &icosphere(DVec3::ZERO, 1.0, 1),
        PlyEncoding::BinaryLittleEndian,
    )
    .unwrap();
    let bytes = fs::read(&path).unwrap();
    check_read_error(
        "cut.ply",
        &bytes[..bytes.len() - 5],
        SurfaceKind::Soup,
        ParseAt(None),
    );
}

#[test]
fn bad_indices_are_named_by_triangle() {
    // PLY does not check indices while parsing: validation names the triangle. The quad is
    // fanned first, so the bad index sits in triangle 2.
    let ply = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n\
               property float z\nelement face 2\nproperty list uchar int vertex_indices\n\
               end_header\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n4 0 1 2 3\n3 0 3 7\n";
    let bad = MeshError::IndexOutOfRange {
        triangle: 2,
        vertex: 7,
        vertex_count: 4,
    };
    for surface in [SurfaceKind::Closed, SurfaceKind::Open, SurfaceKind::Soup] {
        check_read_error(
            "bad_index.ply",
            ply.as_bytes(),
            surface,
            Expected::Mesh(bad.clone()),
        );
    }
}

#[test]
fn surface_defects_are_named_by_element() {
    // One triangle: open, so rejected as closed, accepted as open.
    let open = MeshError::OpenBoundary {
        a: 0,
        b: 1,
        triangle: 0,
    };
    check_read_error(
        "open.obj",
        TRIANGLE_OBJ.as_bytes(),
        SurfaceKind::Closed,
        Expected::Mesh(open),
    );
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("open.obj");
    fs::write(&path, TRIANGLE_OBJ).unwrap();
    assert_eq!(read(&path, SurfaceKind::Open).unwrap().triangle_count(), 1);

    // A degenerate second triangle, even in an open surface.
    let degenerate = format!("{TRIANGLE_OBJ}v 2 0 0\nf 1 2 4\n");
    check_read_error(
        "degenerate.obj",
        degenerate.as_bytes(),
        SurfaceKind::Open,
        Expected::Mesh(MeshError::DegenerateTriangle { triangle: 1 }),
    );
    // A non-finite coordinate, even in a soup.
    let infinite = "v 0 0 0\nv 1 0 0\nv 0 inf 0\nf 1 2 3\n";
    check_read_error(
        "infinite.obj",
        infinite.as_bytes(),
        SurfaceKind::Soup,
        Expected::Mesh(MeshError::NonFiniteCoordinate { vertex: 2 }),
    );
}

#[test]
fn unusable_ply_faces_and_properties_are_named() {
    let header = |x: &str, list: &str| {
        format!(
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty {x} x\nproperty float y\n\
             property float z\nelement face 2\nproperty {list} vertex_indices\nend_header\n"
        )
    };
    let data = "0 0 0\n1 0 0\n0 1 0\n";
    let two_vertices = format!(
        "{}{data}3 0 1 2\n2 0 1\n",
        header("float", "list uchar int")
    );
    check_read_error(
        "two.ply",
        two_vertices.as_bytes(),
        SurfaceKind::Soup,
        Expected::Face(1, FaceProblem::TooFewVertices { count: 2 }),
    );
    let negative = format!(
        "{}{data}3 0 1 2\n3 0 -1 2\n",
        header("float", "list uchar int")
    );
    check_read_error(
        "negative.ply",
        negative.as_bytes(),
        SurfaceKind::Soup,
        Expected::Face(1, FaceProblem::NegativeIndex { index: -1 }),
    );
    let int_x = format!(
        "{}{data}3 0 1 2\n3 0 1 2\n",
        header("int", "list uchar int")
    );
    check_read_error(
        "int.ply",
        int_x.as_bytes(),
        SurfaceKind::Soup,
        Expected::Missing("vertex.x"),
    );
    let float_list = format!(
        "{}{data}3 0 1 2\n3 0 1 2\n",
        header("float", "list uchar float")
    );
    check_read_error(
        "float_list.ply",
        float_list.as_bytes(),
        SurfaceKind::Soup,
        Expected::Missing("face.vertex_indices"),
    );
}

#[test]
fn ply_with_extra_elements_and_properties_reads() {
    // Extra vertex properties, an element before the faces, one after, and ushort lists.
    let ply = "ply\nformat ascii 1.0\ncomment made by hand\nelement vertex 3\n\
               property float y\nproperty double x\nproperty uchar red\nproperty float z\n\
               element material 1\nproperty float shine\nelement face 1\n\
               property uchar flags\nproperty list uchar ushort vertex_index\n\
               element edge 1\nproperty int a\nproperty int b\nend_header\n\
               0 0 9 0\n0 1 9 0\n1 0 9 0.5\n0.25\n7 3 0 1 2\n0 1\n";
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("extra.ply");
    fs::write(&path, ply).unwrap();
    let mesh = read(&path, SurfaceKind::Open).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        mesh.positions(),
        &[DVec3::ZERO, DVec3::X, DVec3::new(0.0, 1.0, 0.5)]
    );
    assert_eq!(mesh.triangles(), &[[0, 1, 2]]);
}

#[test]
fn missing_file_names_the_path() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["absent.obj", "absent.ply"] {
        let path: PathBuf = dir.path().join(name);
        let error = read(&path, SurfaceKind::Closed).unwrap_err();
        assert_eq!(error.path(), path);
        match error.kind() {
            IoErrorKind::Io { operation, source } => {
                assert_eq!(*operation, FileOperation::Open);
                assert_eq!(source.kind(), std::io::ErrorKind::NotFound);
            }
            other => panic!("{name}: {other:?}"),
        }
        assert!(error.to_string().contains(name), "{error}");
    }
}

#[test]
fn unsafe_meshes_are_not_written() {
    let dir = tempfile::tempdir().unwrap();
    let bad_index = TriMesh::new_unchecked(vec![DVec3::ZERO, DVec3::X, DVec3::Y], vec![[0, 1, 3]]);
    let bad_coordinate = TriMesh::new_unchecked(
        vec![DVec3::ZERO, DVec3::new(f64::NAN, 0.0, 0.0), DVec3::Y],
        vec![[0, 1, 2]],
    );
    let cases = [
        (
            &bad_index,
            MeshError::IndexOutOfRange {
                triangle: 0,
                vertex: 3,
                vertex_count: 3,
            },
        ),
        (
            &bad_coordinate,
            MeshError::NonFiniteCoordinate { vertex: 1 },
        ),
    ];
    for (mesh, expected) in cases {
        for format in FORMATS {
            let path = dir.path().join(file_name(format));
            let error = write(format, &path, mesh).unwrap_err();
            assert_eq!(error.mesh_error(), Some(&expected), "{format:?}");
            assert!(!path.exists(), "{format:?}");
        }
    }
    assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn blender_style_obj_with_uvs_normals_and_materials_reads_closed() {
    // Texture coordinates differ per face at the same position (UV seams), as Blender writes
    // them; the surface must still read as one closed cube, and the `mtllib` is not opened.
    let mut text = String::from("# Blender\nmtllib cube.mtl\no Cube\n");
    for [x, y, z] in CUBE_CORNERS {
        text += &format!("v {x} {y} {z}\n");
    }
    for (i, _) in CUBE_QUADS.iter().enumerate() {
        text += &format!(
            "vt {} 0\nvt {} 1\nvt 1 {}\nvt 0 {}\nvn 0 0 {}\n",
            i, i, i, i, i
        );
    }
    text += "s off\nusemtl Material\n";
    for (i, quad) in CUBE_QUADS.iter().enumerate() {
        text += "f";
        for (corner, v) in quad.iter().enumerate() {
            text += &format!(" {}/{}/{}", v + 1, 4 * i + corner + 1, i + 1);
        }
        text += "\n";
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cube.obj");
    fs::write(&path, text).unwrap();
    let cube = read(&path, SurfaceKind::Closed).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!((cube.vertex_count(), cube.triangle_count()), (8, 12));
    assert_eq!(cube.signed_volume(), 1.0);
}

#[test]
fn big_endian_ply_reads() {
    let mut bytes = b"ply\nformat binary_big_endian 1.0\nelement vertex 3\nproperty double x\n\
        property double y\nproperty double z\nelement face 1\n\
        property list uchar uint vertex_indices\nend_header\n"
        .to_vec();
    let positions = [
        DVec3::new(0.1, -2.5, 3.0),
        DVec3::new(1.0, 0.0, 1e-9),
        DVec3::Y,
    ];
    for p in positions {
        for c in p.to_array() {
            bytes.extend_from_slice(&c.to_be_bytes());
        }
    }
    bytes.push(3);
    for i in [0_u32, 1, 2] {
        bytes.extend_from_slice(&i.to_be_bytes());
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("big.ply");
    fs::write(&path, bytes).unwrap();
    let mesh = read(&path, SurfaceKind::Open).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(mesh.positions(), &positions);
    assert_eq!(mesh.triangles(), &[[0, 1, 2]]);
}
