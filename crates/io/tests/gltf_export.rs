//! glTF export read back with the `gltf` crate: counts, f32 data, bounds, unit normals, extras,
//! and the sequence's STEP scale animation showing exactly one frame at a time.

use glam::DVec3;
use gltf::animation::util::ReadOutputs;
use gltf::animation::{Interpolation, Property};
use meniscus_io::gltf::{frame_glb, write_frame_glb};
use meniscus_io::{
    FrameInfo, GltfConfig, GltfError, GltfSequenceWriter, IoErrorKind, MeshError, TriMesh,
    vertex_normals,
};
use meniscus_mesh::generators::icosphere;
use serde_json::{Value, json};

/// Parses (and so validates the JSON of) a GLB with the gltf crate.
fn parse(bytes: &[u8]) -> gltf::Gltf {
    gltf::Gltf::from_slice(bytes).expect("the gltf crate accepts the file")
}

fn extras(node: &gltf::Node) -> Value {
    let raw = node.extras().as_ref().expect("the node has extras");
    serde_json::from_str(raw.get()).unwrap()
}

fn to_f32(p: DVec3) -> [f32; 3] {
    [p.x as f32, p.y as f32, p.z as f32]
}

/// Checks that glTF mesh `mesh` holds `expected`: f32 positions equal to the rounded f64
/// ones, min/max equal to the exact bounds of those, unit normals within 1e-6 of the f64
/// area-weighted ones, and the same triangles.
fn check_mesh(mesh: gltf::Mesh, blob: &[u8], expected: &TriMesh) {
    let primitives: Vec<_> = mesh.primitives().collect();
    assert_eq!(primitives.len(), 1);
    let primitive = &primitives[0];
    assert_eq!(primitive.mode(), gltf::mesh::Mode::Triangles);
    assert!(primitive.material().index().is_some());
    let reader = primitive.reader(|buffer| (buffer.index() == 0).then_some(blob));

    let positions: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
    let wanted: Vec<[f32; 3]> = expected.positions().iter().copied().map(to_f32).collect();
    assert_eq!(positions, wanted);

    let accessor = primitive.get(&gltf::Semantic::Positions).unwrap();
    let mut min = [f32::INFINITY; 3];
    let mut max = [f32::NEG_INFINITY; 3];
    for p in &wanted {
        for axis in 0..3 {
            min[axis] = min[axis].min(p[axis]);
            max[axis] = max[axis].max(p[axis]);
        }
    }
    assert_eq!(accessor.min(), Some(json!(min)));
    assert_eq!(accessor.max(), Some(json!(max)));

    let normals: Vec<[f32; 3]> = reader.read_normals().unwrap().collect();
    assert_eq!(normals.len(), expected.vertex_count());
    for (n, exact) in normals.iter().zip(vertex_normals(expected)) {
        let n = DVec3::new(f64::from(n[0]), f64::from(n[1]), f64::from(n[2]));
        assert!(
            (n.length() - 1.0).abs() < 1e-6,
            "normal length {}",
            n.length()
        );
        assert!((n - exact).length() < 1e-6);
    }

    let indices: Vec<u32> = reader.read_indices().unwrap().into_u32().collect();
    let wanted: Vec<u32> = expected.triangles().iter().flatten().copied().collect();
    assert_eq!(indices, wanted);
}

#[test]
fn frame_file_reads_back() {
    let mesh = icosphere(DVec3::new(0.35, 0.35, 0.35), 0.15, 3);
    let info = FrameInfo::new(30, 0.3)
        .with_extra("scenario", "enright")
        .with_extra("vertices", mesh.vertex_count());
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("frame_0030.glb");
    write_frame_glb(&path, &mesh, &info, &GltfConfig::default()).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(&bytes[..4], b"glTF");
    assert_eq!(bytes.len() % 4, 0);
    assert_eq!(
        bytes,
        frame_glb(&mesh, &info, &GltfConfig::default()).unwrap()
    );

    let gltf = parse(&bytes);
    let document = &gltf.document;
    let blob = gltf.blob.as_deref().unwrap();
    assert_eq!(document.meshes().count(), 1);
    assert_eq!(document.nodes().count(), 1);
    assert_eq!(document.animations().count(), 0);
    assert_eq!(document.materials().count(), 1);
    let scene = document.default_scene().unwrap();
    let nodes: Vec<_> = scene.nodes().collect();
    assert_eq!(nodes.len(), 1);
    let node = &nodes[0];
    assert_eq!(node.transform().decomposed().2, [1.0; 3]);
    assert_eq!(
        extras(node),
        json!({
            "step": 30,
            "time": 0.3,
            "volume": mesh.signed_volume(),
            "scenario": "enright",
            "vertices": mesh.vertex_count(),
        })
    );
    check_mesh(node.mesh().unwrap(), blob, &mesh);
}

/// Frames of different sizes and vertex counts, at uneven times.
fn frames() -> Vec<(TriMesh, FrameInfo)> {
    let times = [0.0, 0.25, 0.5, 1.25, 1.5];
    times
        .iter()
        .enumerate()
        .map(|(i, &t)| {
            let mesh = icosphere(
                DVec3::new(0.1 * i as f64, 0.0, 0.0),
                1.0 + 0.5 * i as f64,
                1 + i as u32,
            );
            (
                mesh,
                FrameInfo::new(10 * i as u64, t).with_extra("frame", i),
            )
        })
        .collect()
}

/// The value a STEP sampler holds at `time`: that of the last keyframe at or before it.
fn step_value(times: &[f32], values: &[[f32; 3]], time: f32) -> [f32; 3] {
    let k = times
        .iter()
        .rposition(|&t| t <= time)
        .expect("time after the first keyframe");
    values[k]
}

#[test]
fn sequence_file_reads_back_and_shows_one_frame_at_a_time() {
    let frames = frames();
    let mut writer = GltfSequenceWriter::new(GltfConfig::default()).unwrap();
    for (mesh, info) in &frames {
        writer.push_frame(mesh, info.clone()).unwrap();
    }
    assert_eq!(writer.frame_count(), frames.len());
    let stored: usize = frames
        .iter()
        .map(|(m, _)| 24 * m.vertex_count() + 12 * m.triangle_count())
        .sum();
    assert_eq!(writer.buffer_bytes(), stored);
    let bytes = writer.to_glb().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sequence.glb");
    writer.finish(&path).unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), bytes);

    let gltf = parse(&bytes);
    let document = &gltf.document;
    let blob = gltf.blob.as_deref().unwrap();
    assert_eq!(document.meshes().count(), frames.len());
    assert_eq!(document.materials().count(), 1);
    let scene = document.default_scene().unwrap();
    let roots: Vec<_> = scene.nodes().collect();
    assert_eq!(roots.len(), 1);
    let children: Vec<_> = roots[0].children().collect();
    assert_eq!(children.len(), frames.len());
    assert_eq!(document.nodes().count(), frames.len() + 1);

    for (i, (node, (mesh, info))) in children.iter().zip(&frames).enumerate() {
        let expected = json!({
            "step": info.step,
            "time": info.time,
            "volume": mesh.signed_volume(),
            "frame": i,
        });
        assert_eq!(extras(node), expected, "frame {i}");
        check_mesh(node.mesh().unwrap(), blob, mesh);
        // Static scale: only the first frame shows without animation.
        let static_scale = if i == 0 { [1.0; 3] } else { [0.0; 3] };
        assert_eq!(node.transform().decomposed().2, static_scale, "frame {i}");
    }

    let animations: Vec<_> = document.animations().collect();
    assert_eq!(animations.len(), 1);
    let channels: Vec<_> = animations[0].channels().collect();
    assert_eq!(channels.len(), frames.len());
    let times: Vec<f32> = frames.iter().map(|(_, info)| info.time as f32).collect();
    // Sample at every frame time and between them.
    let mut probes = times.clone();
    probes.extend(times.windows(2).map(|w| 0.5 * (w[0] + w[1])));
    probes.push(times[times.len() - 1] + 1.0);
    for channel in &channels {
        let target = channel.target();
        assert_eq!(target.property(), Property::Scale);
        assert_eq!(channel.sampler().interpolation(), Interpolation::Step);
        let node = children
            .iter()
            .position(|c| c.index() == target.node().index())
            .expect("the channel targets a frame node");
        let reader = channel.reader(|buffer| (buffer.index() == 0).then_some(blob));
        let inputs: Vec<f32> = reader.read_inputs().unwrap().collect();
        let Some(ReadOutputs::Scales(outputs)) = reader.read_outputs() else {
            panic!("scale outputs");
        };
        let outputs: Vec<[f32; 3]> = outputs.collect();
        assert_eq!(inputs[0], times[0], "first keyframe at the first time");
        assert!(inputs.windows(2).all(|w| w[0] < w[1]));
        assert!(inputs.iter().all(|t| times.contains(t)));
        for &probe in &probes {
            let current = times.iter().rposition(|&t| t <= probe).unwrap();
            let shown = if current == node { [1.0; 3] } else { [0.0; 3] };
            assert_eq!(
                step_value(&inputs, &outputs, probe),
                shown,
                "node {node} at {probe}"
            );
        }
    }
}

#[test]
fn single_frame_sequence_is_valid() {
    let mesh = icosphere(DVec3::ZERO, 1.0, 1);
    let mut writer = GltfSequenceWriter::new(GltfConfig::default()).unwrap();
    writer.push_frame(&mesh, FrameInfo::new(0, 0.0)).unwrap();
    let gltf = parse(&writer.to_glb().unwrap());
    let animation = gltf.document.animations().next().unwrap();
    let channel = animation.channels().next().unwrap();
    let reader = channel.reader(|_| gltf.blob.as_deref());
    assert_eq!(reader.read_inputs().unwrap().collect::<Vec<_>>(), [0.0]);
}

/// Pushes `mesh` with `info` after a first frame at time 1 and checks the error; the writer
/// must be left with the one frame.
fn check_push_error(mesh: &TriMesh, info: FrameInfo, expected: GltfError) {
    let mut writer = GltfSequenceWriter::new(GltfConfig::default()).unwrap();
    let good = icosphere(DVec3::ZERO, 1.0, 1);
    writer.push_frame(&good, FrameInfo::new(0, 1.0)).unwrap();
    let bytes = writer.buffer_bytes();
    assert_eq!(writer.push_frame(mesh, info), Err(expected));
    assert_eq!((writer.frame_count(), writer.buffer_bytes()), (1, bytes));
}

#[test]
fn bad_frames_are_typed_errors() {
    let sphere = icosphere(DVec3::ZERO, 1.0, 1);
    let at = |time| FrameInfo::new(1, time);
    check_push_error(
        &sphere,
        at(1.0),
        GltfError::TimeNotIncreasing {
            frame: 1,
            time: 1.0,
            previous: 1.0,
        },
    );
    // Distinct in f64, equal once rounded to f32.
    check_push_error(
        &sphere,
        at(1.0 + 1e-12),
        GltfError::TimeNotIncreasing {
            frame: 1,
            time: 1.0 + 1e-12,
            previous: 1.0,
        },
    );
    check_push_error(
        &sphere,
        at(f64::INFINITY),
        GltfError::NonFiniteTime {
            frame: 1,
            time: f64::INFINITY,
        },
    );
    check_push_error(
        &sphere,
        at(2.0).with_extra("volume", 1.0),
        GltfError::ReservedExtra {
            frame: 1,
            key: "volume".to_owned(),
        },
    );
    let empty = TriMesh::new_unchecked(vec![DVec3::ZERO], vec![]);
    check_push_error(&empty, at(2.0), GltfError::EmptyMesh { frame: 1 });
    let bad_index = TriMesh::new_unchecked(vec![DVec3::ZERO, DVec3::X, DVec3::Y], vec![[0, 1, 5]]);
    check_push_error(
        &bad_index,
        at(2.0),
        GltfError::Mesh {
            frame: 1,
            error: MeshError::IndexOutOfRange {
                triangle: 0,
                vertex: 5,
                vertex_count: 3,
            },
        },
    );
    let huge = TriMesh::new_unchecked(
        vec![DVec3::ZERO, DVec3::X, DVec3::new(0.0, 1e39, 0.0)],
        vec![[0, 1, 2]],
    );
    check_push_error(
        &huge,
        at(2.0),
        GltfError::PositionOutOfRange {
            frame: 1,
            vertex: 2,
        },
    );

    let mut writer = GltfSequenceWriter::new(GltfConfig::default()).unwrap();
    assert_eq!(
        writer.push_frame(&sphere, FrameInfo::new(0, -0.5)),
        Err(GltfError::NegativeTime {
            frame: 0,
            time: -0.5
        })
    );
    // A still frame may have any finite time.
    assert!(frame_glb(&sphere, &FrameInfo::new(0, -0.5), &GltfConfig::default()).is_ok());

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("empty.glb");
    let error = writer.finish(&path).unwrap_err();
    assert_eq!(error.path(), path);
    assert!(matches!(
        error.kind(),
        IoErrorKind::Gltf(GltfError::NoFrames)
    ));
    assert!(!path.exists());

    let mut config = GltfConfig::default();
    config.material.roughness = 1.5;
    assert_eq!(
        GltfSequenceWriter::new(config).err(),
        Some(GltfError::InvalidMaterial {
            what: "roughness",
            value: 1.5
        })
    );
}

#[test]
fn octahedron_normals_are_the_axes() {
    // By symmetry the area-weighted normal at each corner of a regular octahedron is its axis.
    let positions = vec![
        DVec3::X,
        DVec3::NEG_X,
        DVec3::Y,
        DVec3::NEG_Y,
        DVec3::Z,
        DVec3::NEG_Z,
    ];
    let triangles = vec![
        [0, 2, 4],
        [2, 1, 4],
        [1, 3, 4],
        [3, 0, 4],
        [2, 0, 5],
        [1, 2, 5],
        [3, 1, 5],
        [0, 3, 5],
    ];
    let octahedron = TriMesh::try_new(positions.clone(), triangles).unwrap();
    assert!(octahedron.signed_volume() > 0.0);
    assert_eq!(vertex_normals(&octahedron), positions);

    // An unused vertex gets +Z rather than a zero vector.
    let soup = TriMesh::new_unchecked(
        vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::ONE],
        vec![[0, 1, 2]],
    );
    assert_eq!(vertex_normals(&soup), [DVec3::Z; 4]);
}
