//! Frame files read back into a sequence (`GltfSequenceWriter::push_frame_glb`): the sequence
//! is the one `push_frame` makes with the same meshes and frame infos, bit for bit; files that
//! are not single-frame GLBs as `frame_glb` writes them are typed errors that leave the
//! sequence as it was.

use glam::DVec3;
use meniscus_io::gltf::{frame_glb, write_frame_glb};
use meniscus_io::{FrameInfo, GltfConfig, GltfError, GltfSequenceWriter, SurfaceMaterial, TriMesh};
use meniscus_mesh::generators::{TorusParams, icosphere, torus};
use serde_json::{Value, json};

/// Frames of different meshes (icospheres of several frequencies, a torus) at uneven times,
/// with the extras a run gives them. Some times and extras are floats whose shortest text
/// serde_json's default parser reads one unit in the last place off (`388.40000000000003`
/// reads as `388.4`): they must come back bit for bit all the same.
fn frames() -> Vec<(TriMesh, FrameInfo)> {
    let torus = torus(&TorusParams {
        center: DVec3::new(0.1, -0.2, 0.3),
        axis: DVec3::new(1.0, 1.0, 0.0),
        major_radius: 0.6,
        minor_radius: 0.2,
        target_edge: 0.15,
    })
    .unwrap();
    let meshes = [
        icosphere(DVec3::new(0.35, 0.35, 0.35), 0.15, 3),
        icosphere(DVec3::new(0.3, 0.4, 0.35), 0.2, 2),
        torus,
        icosphere(DVec3::new(-1.0, 2.0, 0.5), 1.0 / 3.0, 5),
        icosphere(DVec3::ZERO, 1.0, 1),
    ];
    let times = [0.0, 0.0011026033507970379, 0.030366074329203574, 0.5, 1.25];
    let changes = [
        0.0,
        388.40000000000003,
        -1.0e-5,
        101.99000000000001,
        0.1 + 0.2,
    ];
    meshes
        .into_iter()
        .zip(times)
        .zip(changes)
        .enumerate()
        .map(|(i, ((mesh, time), change))| {
            let mut info = FrameInfo::new(10 * i as u64, time)
                .with_extra("volume_change_pct", change)
                .with_extra("vertices", mesh.vertex_count() as u64);
            if i == 2 {
                info = info
                    .with_extra("scenario", "torus \"twisted\"\n")
                    .with_extra(
                        "nested",
                        json!([0.30000000000000004, [1, -2], {"b": null, "a": true}]),
                    );
            }
            (mesh, info)
        })
        .collect()
}

fn config() -> GltfConfig {
    GltfConfig {
        name: "resumed".to_owned(),
        ..GltfConfig::default()
    }
}

fn frame_bytes(mesh: &TriMesh, info: &FrameInfo) -> Vec<u8> {
    frame_glb(mesh, info, &config()).unwrap()
}

/// The JSON chunk's document and the BIN chunk of a GLB that passed the writer.
fn split(glb: &[u8]) -> (Value, Vec<u8>) {
    let word = |at: usize| u32::from_le_bytes(glb[at..at + 4].try_into().unwrap()) as usize;
    let json_len = word(12);
    let json = serde_json::from_slice(&glb[20..20 + json_len]).unwrap();
    let bin_start = 20 + json_len + 8;
    (
        json,
        glb[bin_start..bin_start + word(20 + json_len)].to_vec(),
    )
}

/// A GLB container around `json` (padded with spaces) and `bin` (padded with zeros).
fn join(json: &[u8], bin: &[u8]) -> Vec<u8> {
    let pad = |n: usize| n.div_ceil(4) * 4;
    let total = 12 + 8 + pad(json.len()) + 8 + pad(bin.len());
    let mut glb = Vec::with_capacity(total);
    glb.extend_from_slice(b"glTF");
    glb.extend_from_slice(&2u32.to_le_bytes());
    glb.extend_from_slice(&(total as u32).to_le_bytes());
    glb.extend_from_slice(&(pad(json.len()) as u32).to_le_bytes());
    glb.extend_from_slice(b"JSON");
    glb.extend_from_slice(json);
    glb.resize(20 + pad(json.len()), b' ');
    glb.extend_from_slice(&(pad(bin.len()) as u32).to_le_bytes());
    glb.extend_from_slice(b"BIN\0");
    glb.extend_from_slice(bin);
    glb.resize(total, 0);
    glb
}

/// `glb` with its JSON document changed by `edit` (and written back compact).
fn edit_json(glb: &[u8], edit: impl FnOnce(&mut Value)) -> Vec<u8> {
    let (mut json, bin) = split(glb);
    edit(&mut json);
    join(&serde_json::to_vec(&json).unwrap(), &bin)
}

/// `glb` with `from` replaced by `to` in its JSON text (which must hold `from`).
fn edit_text(glb: &[u8], from: &str, to: &str) -> Vec<u8> {
    let word = |at: usize| u32::from_le_bytes(glb[at..at + 4].try_into().unwrap()) as usize;
    let json_len = word(12);
    let text = std::str::from_utf8(&glb[20..20 + json_len]).unwrap();
    assert!(text.contains(from), "{from} is not in {text}");
    let (_, bin) = split(glb);
    join(text.trim_end().replacen(from, to, 1).as_bytes(), &bin)
}

/// Byte offset in the file of accessor `accessor`'s data (the BIN chunk follows the JSON one).
fn accessor_offset(glb: &[u8], accessor: &str) -> usize {
    let (json, _) = split(glb);
    let primitive = &json["meshes"][0]["primitives"][0];
    let index = if accessor == "indices" {
        &primitive["indices"]
    } else {
        &primitive["attributes"][accessor]
    };
    let accessor = &json["accessors"][index.as_u64().unwrap() as usize];
    let view = &json["bufferViews"][accessor["bufferView"].as_u64().unwrap() as usize];
    let json_len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    20 + json_len
        + 8
        + view["byteOffset"].as_u64().unwrap_or(0) as usize
        + accessor["byteOffset"].as_u64().unwrap_or(0) as usize
}

/// The node's extras in a frame file's document.
fn node_extras(json: &mut Value) -> &mut serde_json::Map<String, Value> {
    json["nodes"][0]["extras"].as_object_mut().unwrap()
}

/// The one primitive in a frame file's document.
fn primitive(json: &mut Value) -> &mut Value {
    &mut json["meshes"][0]["primitives"][0]
}

#[test]
fn frames_read_back_make_the_same_sequence_bit_for_bit() {
    let frames = frames();
    let mut pushed = GltfSequenceWriter::new(config()).unwrap();
    for (mesh, info) in &frames {
        pushed.push_frame(mesh, info.clone()).unwrap();
    }
    let expected = pushed.to_glb().unwrap();

    // Every frame read back, the frames written with another material and name (the
    // writer's own are used) and one of them through a file.
    let other = GltfConfig {
        material: SurfaceMaterial {
            base_color: [1.0, 0.0, 0.0, 1.0],
            double_sided: true,
            ..SurfaceMaterial::default()
        },
        name: "frame".to_owned(),
    };
    let dir = tempfile::tempdir().unwrap();
    let mut read = GltfSequenceWriter::new(config()).unwrap();
    for (i, (mesh, info)) in frames.iter().enumerate() {
        let bytes = if i == 3 {
            let path = dir.path().join("frame_0030.glb");
            write_frame_glb(&path, mesh, info, &other).unwrap();
            std::fs::read(&path).unwrap()
        } else {
            frame_glb(mesh, info, &other).unwrap()
        };
        read.push_frame_glb(&bytes).unwrap();
        assert_eq!(read.frame_count(), i + 1);
    }
    assert_eq!(read.buffer_bytes(), pushed.buffer_bytes());
    assert_eq!(read.to_glb().unwrap(), expected);

    // A resumed run: the first frames pushed, the later ones read back.
    for first in 1..frames.len() {
        let mut mixed = GltfSequenceWriter::new(config()).unwrap();
        for (i, (mesh, info)) in frames.iter().enumerate() {
            if i < first {
                mixed.push_frame(mesh, info.clone()).unwrap();
            } else {
                mixed.push_frame_glb(&frame_bytes(mesh, info)).unwrap();
            }
        }
        assert_eq!(
            mixed.to_glb().unwrap(),
            expected,
            "read back from frame {first}"
        );
    }

    // The previous time is the one given, exactly: the same error as after `push_frame`.
    let (mesh, info) = &frames[1];
    let mut after_push = GltfSequenceWriter::new(config()).unwrap();
    after_push.push_frame(mesh, info.clone()).unwrap();
    let mut after_read = GltfSequenceWriter::new(config()).unwrap();
    after_read.push_frame_glb(&frame_bytes(mesh, info)).unwrap();
    let again = FrameInfo::new(11, info.time);
    let error = after_push.push_frame(mesh, again.clone()).unwrap_err();
    assert_eq!(
        error,
        GltfError::TimeNotIncreasing {
            frame: 1,
            time: info.time,
            previous: info.time,
        }
    );
    assert_eq!(after_read.push_frame(mesh, again).unwrap_err(), error);
}

#[test]
fn frame_extras_are_the_text_push_frame_stores() {
    // The extras text in a frame file is serde_json's text of the map the writer builds, which
    // `push_frame_glb` keeps verbatim.
    for (mesh, info) in &frames() {
        let bytes = frame_bytes(mesh, info);
        let gltf = gltf::Gltf::from_slice(&bytes).unwrap();
        let node = gltf.document.nodes().next().unwrap();
        let raw = node.extras().as_ref().unwrap().get();
        let mut map = serde_json::Map::new();
        map.insert("step".to_owned(), json!(info.step));
        map.insert("time".to_owned(), json!(info.time));
        map.insert("volume".to_owned(), json!(mesh.signed_volume()));
        map.extend(info.extras.clone());
        assert_eq!(raw, Value::Object(map).to_string());
    }
}

/// Pushes `glb` after a first frame at time 1 and checks that it is refused with `expected`,
/// the writer left with its one frame, byte for byte.
fn check_refused(glb: &[u8], expected: impl Fn(&GltfError) -> bool) {
    let mut writer = GltfSequenceWriter::new(config()).unwrap();
    let good = icosphere(DVec3::ZERO, 1.0, 1);
    writer.push_frame(&good, FrameInfo::new(0, 1.0)).unwrap();
    let before = writer.to_glb().unwrap();
    let error = writer.push_frame_glb(glb).unwrap_err();
    assert!(expected(&error), "unexpected {error:?}");
    assert_eq!(writer.frame_count(), 1);
    assert_eq!(writer.to_glb().unwrap(), before);
}

/// Checks that `glb` is refused as an invalid frame file whose reason contains `words`.
fn check_invalid(glb: &[u8], words: &str) {
    check_refused(glb, |error| {
        let GltfError::InvalidFrameGlb { frame, reason } = error else {
            return false;
        };
        let message = error.to_string();
        *frame == 1
            && reason.contains(words)
            && message.starts_with("frame 1: not a single-frame GLB")
            && message.ends_with(reason)
    });
}

#[test]
fn bad_containers_are_typed_errors() {
    let mesh = icosphere(DVec3::ZERO, 0.5, 2);
    let good = frame_bytes(&mesh, &FrameInfo::new(1, 2.0));
    let mut writer = GltfSequenceWriter::new(config()).unwrap();
    writer.push_frame(&mesh, FrameInfo::new(0, 1.0)).unwrap();
    writer.push_frame_glb(&good).unwrap();
    assert_eq!(writer.frame_count(), 2);

    check_invalid(&[], "shorter than a GLB header");
    check_invalid(&good[..11], "shorter than a GLB header");
    let mut magic = good.clone();
    magic[0] = b'x';
    check_invalid(&magic, "magic");
    let mut version = good.clone();
    version[4] = 1;
    check_invalid(&version, "version");
    check_invalid(&good[..good.len() - 4], "header's length");
    check_invalid(&good[..good.len() / 2], "header's length");

    // Truncated, with the header's length made to match: the chunk is found short.
    let with_length = |mut bytes: Vec<u8>| {
        let length = bytes.len() as u32;
        bytes[8..12].copy_from_slice(&length.to_le_bytes());
        bytes
    };
    check_invalid(&with_length(good[..good.len() - 4].to_vec()), "truncated");
    let json_len = u32::from_le_bytes(good[12..16].try_into().unwrap()) as usize;
    check_invalid(&with_length(good[..20 + json_len].to_vec()), "BIN chunk");
    check_invalid(
        &with_length(good[..20 + json_len + 4].to_vec()),
        "BIN chunk",
    );
    let mut trailing = good.clone();
    trailing.extend_from_slice(&[0; 4]);
    check_invalid(&with_length(trailing), "follow the BIN chunk");
    let mut chunk_type = good.clone();
    chunk_type[16..20].copy_from_slice(b"BIN\0");
    check_invalid(&chunk_type, "JSON chunk first");
    let mut odd = good.clone();
    odd[12..16].copy_from_slice(&(json_len as u32 - 1).to_le_bytes());
    check_invalid(&odd, "multiple of 4");
    let mut huge = good.clone();
    huge[12..16].copy_from_slice(&(u32::MAX - 3).to_le_bytes());
    check_invalid(&huge, "truncated");

    check_invalid(&join(b"{}", &[]), "not a glTF document");
    check_invalid(
        &join(b"{\"asset\":{\"version\":\"2.0\"}", &[]),
        "not a glTF document",
    );
}

#[test]
fn bad_data_is_a_typed_error() {
    let mesh = icosphere(DVec3::ZERO, 0.5, 2);
    let good = frame_bytes(&mesh, &FrameInfo::new(1, 2.0));

    // An index past the vertex count, patched into a real frame.
    let mut index = good.clone();
    let at = accessor_offset(&good, "indices") + 4 * 5;
    index[at..at + 4].copy_from_slice(&(mesh.vertex_count() as u32).to_le_bytes());
    check_invalid(&index, "index is out of range");
    index[at..at + 4].copy_from_slice(&(mesh.vertex_count() as u32 - 1).to_le_bytes());
    assert!(
        GltfSequenceWriter::new(config())
            .unwrap()
            .push_frame_glb(&index)
            .is_ok()
    );

    for (value, what) in [(f32::NAN, "POSITION"), (f32::INFINITY, "NORMAL")] {
        let mut patched = good.clone();
        let at = accessor_offset(&good, what) + 4 * 7;
        patched[at..at + 4].copy_from_slice(&value.to_le_bytes());
        let name = if what == "POSITION" {
            "position"
        } else {
            "normal"
        };
        check_invalid(&patched, &format!("a {name} is not finite"));
    }
}

#[test]
fn bad_documents_are_typed_errors() {
    let mesh = icosphere(DVec3::ZERO, 0.5, 2);
    let info = FrameInfo::new(1, 2.0).with_extra("volume_change_pct", 388.40000000000003);
    let good = frame_bytes(&mesh, &info);

    // A sequence is not a frame.
    let mut sequence = GltfSequenceWriter::new(config()).unwrap();
    sequence.push_frame(&mesh, FrameInfo::new(0, 0.0)).unwrap();
    sequence.push_frame(&mesh, FrameInfo::new(1, 0.5)).unwrap();
    let sequence = sequence.to_glb().unwrap();
    check_invalid(&sequence, "one node");
    check_invalid(
        &edit_json(&sequence, |json| {
            json.as_object_mut().unwrap().remove("animations");
        }),
        "one node",
    );
    let mut single = GltfSequenceWriter::new(config()).unwrap();
    single.push_frame(&mesh, FrameInfo::new(0, 0.0)).unwrap();
    let single = single.to_glb().unwrap();
    check_invalid(&single, "one node");
    let (animated, _) = split(&single);
    check_invalid(
        &edit_json(&good, |json| {
            json["animations"] = animated["animations"].clone()
        }),
        "animation",
    );

    // The node's extras: the time, step and volume are required, as the writer writes them.
    let without = |key: &'static str| {
        edit_json(&good, move |json| {
            node_extras(json).remove(key);
        })
    };
    check_invalid(&without("time"), "no time");
    check_invalid(&without("step"), "no step");
    check_invalid(&without("volume"), "no volume");
    let with_time = |time: Value| {
        edit_json(&good, |json| {
            _ = node_extras(json).insert("time".into(), time)
        })
    };
    check_invalid(&with_time(json!("2.0")), "no time");
    check_invalid(&with_time(json!(2)), "no time");
    check_invalid(&with_time(json!(null)), "no time");
    check_invalid(&with_time(json!([2.0])), "no time");
    check_invalid(
        &edit_json(&good, |json| {
            _ = node_extras(json).insert("step".into(), json!(-1))
        }),
        "no step",
    );
    check_invalid(
        &edit_json(&good, |json| {
            json["nodes"][0].as_object_mut().unwrap().remove("extras");
        }),
        "no extras",
    );
    check_invalid(
        &edit_json(&good, |json| json["nodes"][0]["extras"] = json!([1, 2])),
        "not an object",
    );
    check_invalid(&edit_text(&good, "\"step\":1", "\"step\":1.0"), "no step");
    // A well-formed edit passes, and changes nothing else.
    let edited = edit_text(&good, "\"step\":1", "\"step\":2");
    let mut writer = GltfSequenceWriter::new(config()).unwrap();
    writer.push_frame_glb(&edited).unwrap();

    // The mesh and its accessors.
    check_invalid(
        &edit_json(&good, |json| {
            let mesh = json["meshes"][0].clone();
            json["meshes"].as_array_mut().unwrap().push(mesh);
        }),
        "one mesh",
    );
    check_invalid(
        &edit_json(&good, |json| {
            let p = primitive(json).clone();
            json["meshes"][0]["primitives"]
                .as_array_mut()
                .unwrap()
                .push(p);
        }),
        "one primitive",
    );
    check_invalid(
        &edit_json(&good, |json| primitive(json)["mode"] = json!(0)),
        "triangle",
    );
    check_invalid(
        &edit_json(&good, |json| {
            primitive(json)["attributes"]
                .as_object_mut()
                .unwrap()
                .remove("NORMAL");
        }),
        "POSITION and NORMAL",
    );
    check_invalid(
        &edit_json(&good, |json| {
            let positions = primitive(json)["attributes"]["POSITION"].clone();
            primitive(json)["attributes"]["TEXCOORD_0"] = positions;
        }),
        "POSITION and NORMAL",
    );
    check_invalid(
        &edit_json(&good, |json| {
            primitive(json).as_object_mut().unwrap().remove("indices");
        }),
        "no indices",
    );
    let accessor = |json: &mut Value, what: &str| -> usize {
        let primitive = primitive(json);
        let index = if what == "indices" {
            &primitive["indices"]
        } else {
            &primitive["attributes"][what]
        };
        index.as_u64().unwrap() as usize
    };
    let edit_accessor = |what: &'static str, key: &'static str, value: Value| {
        edit_json(&good, move |json| {
            let i = accessor(json, what);
            json["accessors"][i][key] = value;
        })
    };
    check_invalid(
        &edit_accessor("indices", "componentType", json!(5123)),
        "u32 SCALAR",
    );
    check_invalid(
        &edit_accessor("indices", "type", json!("VEC3")),
        "u32 SCALAR",
    );
    check_invalid(
        &edit_accessor("POSITION", "componentType", json!(5125)),
        "f32 VEC3",
    );
    check_invalid(&edit_accessor("NORMAL", "type", json!("VEC4")), "f32 VEC3");
    check_invalid(
        &edit_accessor("NORMAL", "normalized", json!(true)),
        "f32 VEC3",
    );
    check_invalid(
        &edit_accessor("NORMAL", "count", json!(3)),
        "different counts",
    );
    let indices = 3 * mesh.triangle_count() as u64;
    check_invalid(
        &edit_accessor("indices", "count", json!(indices - 1)),
        "multiple of 3",
    );
    check_invalid(&edit_accessor("indices", "count", json!(0)), "no triangle");
    check_invalid(
        &edit_accessor("indices", "count", json!(indices + 3)),
        "past its buffer view",
    );
    check_invalid(
        &edit_accessor("POSITION", "byteOffset", json!(12)),
        "past its buffer view",
    );
    check_invalid(
        &edit_accessor("POSITION", "count", json!(u64::MAX / 2)),
        "past its buffer view",
    );
    check_invalid(
        &edit_accessor("POSITION", "bufferView", json!(99)),
        "no buffer view",
    );
    check_invalid(
        &edit_json(&good, |json| {
            let i = accessor(json, "POSITION");
            json["accessors"][i]
                .as_object_mut()
                .unwrap()
                .remove("bufferView");
        }),
        "no buffer view",
    );
    let edit_view = |what: &'static str, key: &'static str, value: Value| {
        edit_json(&good, move |json| {
            let i = accessor(json, what);
            let view = json["accessors"][i]["bufferView"].as_u64().unwrap() as usize;
            json["bufferViews"][view][key] = value;
        })
    };
    check_invalid(
        &edit_view("indices", "byteOffset", json!(u64::MAX)),
        "past the buffer",
    );
    check_invalid(
        &edit_view("NORMAL", "byteLength", json!(1u64 << 40)),
        "past the buffer",
    );
    check_invalid(
        &edit_view("POSITION", "byteStride", json!(16)),
        "tightly packed",
    );
    check_invalid(
        &edit_view("POSITION", "buffer", json!(1)),
        "not in the buffer",
    );
    check_invalid(
        &edit_json(&good, |json| {
            json["buffers"][0]["byteLength"] = json!(1u64 << 40)
        }),
        "longer than the BIN chunk",
    );
    check_invalid(
        &edit_json(&good, |json| json["buffers"][0]["uri"] = json!("frame.bin")),
        "not the BIN chunk",
    );
    check_invalid(
        &edit_json(&good, |json| {
            json["nodes"][0]["scale"] = json!([0.0, 0.0, 0.0])
        }),
        "transform",
    );
    check_invalid(
        &edit_json(&good, |json| {
            json["nodes"][0].as_object_mut().unwrap().remove("mesh");
        }),
        "does not show the mesh",
    );
}

#[test]
fn frame_times_follow_the_sequence_rules() {
    let mesh = icosphere(DVec3::ZERO, 0.5, 2);
    let at = |time: f64| frame_bytes(&mesh, &FrameInfo::new(1, time));
    check_refused(&at(1.0), |error| {
        *error
            == GltfError::TimeNotIncreasing {
                frame: 1,
                time: 1.0,
                previous: 1.0,
            }
    });
    // Distinct in f64, equal once rounded to f32.
    check_refused(&at(1.0 + 1e-12), |error| {
        *error
            == GltfError::TimeNotIncreasing {
                frame: 1,
                time: 1.0 + 1e-12,
                previous: 1.0,
            }
    });
    check_refused(&at(0.5), |error| {
        matches!(error, GltfError::TimeNotIncreasing { .. })
    });
    // A still frame may have a negative time; a sequence frame may not.
    let mut writer = GltfSequenceWriter::new(config()).unwrap();
    assert_eq!(
        writer.push_frame_glb(&at(-0.5)),
        Err(GltfError::NegativeTime {
            frame: 0,
            time: -0.5
        })
    );
    assert_eq!(writer.frame_count(), 0);
    assert_eq!(writer.buffer_bytes(), 0);
    // A time beyond the f32 range: as `push_frame` says.
    let far = at(1e300);
    let mut pushed = GltfSequenceWriter::new(config()).unwrap();
    let error = pushed
        .push_frame(&mesh, FrameInfo::new(1, 1e300))
        .unwrap_err();
    assert_eq!(writer.push_frame_glb(&far), Err(error));
}

#[test]
fn corrupted_files_never_panic() {
    // Every prefix, and every byte flipped three ways: an error or a frame, never a panic, and
    // an error leaves the sequence as it was.
    let mesh = icosphere(DVec3::ZERO, 1.0, 1);
    let good = frame_bytes(&mesh, &FrameInfo::new(3, 0.75).with_extra("vertices", 12));
    let mut writer = GltfSequenceWriter::new(config()).unwrap();
    let mut try_push = |bytes: &[u8]| {
        let (count, buffer) = (writer.frame_count(), writer.buffer_bytes());
        match writer.push_frame_glb(bytes) {
            Ok(()) => {
                assert_eq!(writer.frame_count(), count + 1);
                // Start again, so that the next frame's time is not refused.
                writer = GltfSequenceWriter::new(config()).unwrap();
            }
            Err(_) => assert_eq!(
                (writer.frame_count(), writer.buffer_bytes()),
                (count, buffer)
            ),
        }
    };
    for length in 0..good.len() {
        try_push(&good[..length]);
    }
    for at in 0..good.len() {
        for mask in [0x01, 0x80, 0xff] {
            let mut bytes = good.clone();
            bytes[at] ^= mask;
            try_push(&bytes);
        }
    }
}
