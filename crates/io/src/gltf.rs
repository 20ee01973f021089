//! Binary glTF 2.0 (`.glb`) export of surfaces: one frame, or a whole run as one animated
//! sequence. Built on `gltf-json`; the GLB container (a 12-byte header, a JSON chunk and a
//! binary chunk) is assembled here. A frame file can be read back into a sequence
//! ([`GltfSequenceWriter::push_frame_glb`], its stored f32 data and extras taken as they are),
//! so that a run resumed from its frame files writes the sequence an uninterrupted one does.
//!
//! Every frame becomes one mesh with one triangle primitive: f32 `POSITION` (glTF only has
//! float positions: the f64 coordinates are rounded to the nearest f32, about seven
//! significant digits, and the accessor's `min`/`max` are those of the rounded values),
//! area-weighted unit `NORMAL`s ([`crate::vertex_normals`]), u32 indices, and one shared
//! material ([`SurfaceMaterial`]). Its node carries `extras` with `step`, `time` and `volume`
//! (the mesh's signed volume, f64) and whatever else the caller put in [`FrameInfo::extras`].
//!
//! A **sequence** ([`GltfSequenceWriter`]) puts one node per frame under one root node, and one
//! animation whose STEP-interpolated `scale` channels show each frame in turn: node `i` has
//! scale 1 from its time `t_i` until `t_{i+1}` and 0 otherwise; every channel's first keyframe
//! is at the first frame's time. Nodes other than the first are also given a static scale of 0,
//! so that a viewer that ignores animations shows the first frame alone. Times are written as
//! f32 seconds, must be non-negative and strictly increasing after that rounding.
//!
//! Memory: the writer keeps, per frame, 24 bytes per vertex (f32 position and normal) and 12
//! per triangle (u32 indices) in one buffer, plus a few hundred bytes of metadata; the mesh
//! itself is not kept. A GLB file cannot exceed 4 GiB ([`GltfError::TooLarge`]).

use std::collections::BTreeMap;
use std::fmt;
use std::io::{self, Write};
use std::path::Path;

use glam::DVec3;
use gltf_json as json;
use json::validation::{Checked, USize64};
use meniscus_mesh::{MeshError, TriMesh};
use serde_json::Value;

use crate::surface::check_soup;
use crate::{IoError, IoErrorKind, vertex_normals, write_atomic_with};

/// Extras keys the writer fills itself.
const RESERVED_EXTRAS: [&str; 3] = ["step", "time", "volume"];

/// GLB magic `glTF`, container version 2, chunk types `JSON` and `BIN\0` (glTF 2.0, section 4.4).
const GLB_MAGIC: &[u8; 4] = b"glTF";
const GLB_VERSION: u32 = 2;
const CHUNK_JSON: &[u8; 4] = b"JSON";
const CHUNK_BIN: &[u8; 4] = b"BIN\0";
/// Bytes of the file header, and of each chunk header.
const GLB_HEADER_BYTES: usize = 12;
const CHUNK_HEADER_BYTES: usize = 8;

/// What a frame is: its simulation step and time, and any further key/values for its node's
/// `extras` (next to the `step`, `time` and `volume` the writer adds).
#[derive(Clone, Debug, PartialEq)]
pub struct FrameInfo {
    /// Simulation step number.
    pub step: u64,
    /// Simulation time (seconds in the animation).
    pub time: f64,
    /// More extras; the keys `step`, `time` and `volume` are reserved.
    pub extras: BTreeMap<String, Value>,
}

impl FrameInfo {
    /// A frame at `step` and `time` with no further extras.
    pub fn new(step: u64, time: f64) -> Self {
        Self {
            step,
            time,
            extras: BTreeMap::new(),
        }
    }

    /// Adds (or replaces) one extra key/value.
    pub fn with_extra(mut self, key: impl Into<String>, value: impl Into<Value>) -> Self {
        self.extras.insert(key.into(), value.into());
        self
    }
}

/// The one material of every frame (glTF metallic-roughness model).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceMaterial {
    /// Linear RGBA base colour, each component in `[0, 1]`.
    pub base_color: [f32; 4],
    /// Metalness in `[0, 1]`.
    pub metallic: f32,
    /// Roughness in `[0, 1]`.
    pub roughness: f32,
    /// Whether back faces are drawn (open surfaces want it; closed ones do not need it).
    pub double_sided: bool,
}

impl Default for SurfaceMaterial {
    /// An opaque, slightly glossy water blue.
    fn default() -> Self {
        Self {
            base_color: [0.10, 0.35, 0.80, 1.0],
            metallic: 0.0,
            roughness: 0.35,
            double_sided: false,
        }
    }
}

/// Options of the glTF writers.
#[derive(Clone, Debug, PartialEq)]
pub struct GltfConfig {
    /// The material of every frame.
    pub material: SurfaceMaterial,
    /// Name of the sequence's root node, scene and animation.
    pub name: String,
}

impl Default for GltfConfig {
    fn default() -> Self {
        Self {
            material: SurfaceMaterial::default(),
            name: "meniscus".to_owned(),
        }
    }
}

/// Why a frame or a file cannot be written as glTF. `frame` counts the frames pushed, from 0.
#[derive(Clone, Debug, PartialEq)]
pub enum GltfError {
    /// The mesh has no triangle.
    EmptyMesh {
        /// Index of the frame.
        frame: usize,
    },
    /// The mesh has an index out of range, a non-finite coordinate or too many vertices.
    Mesh {
        /// Index of the frame.
        frame: usize,
        /// The defect, naming the element.
        error: MeshError,
    },
    /// A coordinate of vertex `vertex` is too large for an f32.
    PositionOutOfRange {
        /// Index of the frame.
        frame: usize,
        /// Index of the vertex.
        vertex: usize,
    },
    /// The frame's time is NaN or infinite.
    NonFiniteTime {
        /// Index of the frame.
        frame: usize,
        /// The time given.
        time: f64,
    },
    /// A sequence frame's time is negative (glTF animation times start at 0 or later).
    NegativeTime {
        /// Index of the frame.
        frame: usize,
        /// The time given.
        time: f64,
    },
    /// A sequence frame's time, rounded to f32, is not after the previous frame's.
    TimeNotIncreasing {
        /// Index of the frame.
        frame: usize,
        /// The time given.
        time: f64,
        /// The previous frame's time.
        previous: f64,
    },
    /// The caller's extras use a key the writer fills itself.
    ReservedExtra {
        /// Index of the frame.
        frame: usize,
        /// The key (`step`, `time` or `volume`).
        key: String,
    },
    /// A material factor is outside `[0, 1]` (or NaN).
    InvalidMaterial {
        /// Which factor.
        what: &'static str,
        /// Its value.
        value: f32,
    },
    /// The bytes given to [`GltfSequenceWriter::push_frame_glb`] are not a single-frame GLB
    /// as [`frame_glb`] writes it.
    InvalidFrameGlb {
        /// Index the frame would have had.
        frame: usize,
        /// What is wrong with the file.
        reason: &'static str,
    },
    /// A sequence with no frame cannot be written.
    NoFrames,
    /// The file would exceed the 4 GiB a GLB can hold, or a count exceeds `u32`.
    TooLarge {
        /// Bytes the file would take.
        bytes: u64,
    },
}

impl fmt::Display for GltfError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::EmptyMesh { frame } => write!(f, "frame {frame}: the mesh has no triangle"),
            Self::Mesh { frame, error } => write!(f, "frame {frame}: {error}"),
            Self::PositionOutOfRange { frame, vertex } => write!(
                f,
                "frame {frame}: vertex {vertex} has a coordinate beyond the f32 range"
            ),
            Self::NonFiniteTime { frame, time } => {
                write!(f, "frame {frame}: time {time} is not finite")
            }
            Self::NegativeTime { frame, time } => write!(
                f,
                "frame {frame}: time {time} is negative; animation times start at 0"
            ),
            Self::TimeNotIncreasing {
                frame,
                time,
                previous,
            } => write!(
                f,
                "frame {frame}: time {time} is not after the previous frame's {previous} (as f32)"
            ),
            Self::ReservedExtra { frame, key } => write!(
                f,
                "frame {frame}: the extras key {key:?} is reserved for the writer"
            ),
            Self::InvalidMaterial { what, value } => {
                write!(f, "material {what} {value} is outside [0, 1]")
            }
            Self::InvalidFrameGlb { frame, reason } => write!(
                f,
                "frame {frame}: not a single-frame GLB as frame_glb writes it: {reason}"
            ),
            Self::NoFrames => write!(f, "the sequence has no frame"),
            Self::TooLarge { bytes } => {
                write!(f, "{bytes} bytes exceed the 4 GiB limit of a GLB file")
            }
        }
    }
}

impl std::error::Error for GltfError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Mesh { error, .. } => Some(error),
            _ => None,
        }
    }
}

/// The binary glTF of one frame: one mesh, one node (with the extras), one scene, no animation.
/// The time may be any finite number.
pub fn frame_glb(
    mesh: &TriMesh,
    info: &FrameInfo,
    config: &GltfConfig,
) -> Result<Vec<u8>, GltfError> {
    check_material(&config.material)?;
    let mut store = FrameStore::default();
    store.push(mesh, info.clone(), Layout::Single)?;
    let assembled = store.assemble(config, Layout::Single)?;
    let mut bytes = Vec::with_capacity(assembled.total_bytes);
    assembled
        .write(&mut bytes, &store.buffer)
        .map_err(|_| GltfError::TooLarge {
            bytes: assembled.total_bytes as u64,
        })?;
    Ok(bytes)
}

/// Writes [`frame_glb`] to `path`, atomically.
pub fn write_frame_glb(
    path: impl AsRef<Path>,
    mesh: &TriMesh,
    info: &FrameInfo,
    config: &GltfConfig,
) -> Result<(), IoError> {
    let path = path.as_ref();
    let bytes =
        frame_glb(mesh, info, config).map_err(|e| IoError::new(path, IoErrorKind::Gltf(e)))?;
    crate::write_atomic(path, &bytes)
}

/// Collects frames as a simulation runs and writes them as one animated `.glb` at the end.
///
/// ```no_run
/// # use meniscus_io::{FrameInfo, GltfConfig, GltfSequenceWriter};
/// # fn frames() -> Vec<meniscus_mesh::TriMesh> { Vec::new() }
/// let mut writer = GltfSequenceWriter::new(GltfConfig::default())?;
/// for (step, mesh) in frames().iter().enumerate() {
///     writer.push_frame(mesh, FrameInfo::new(step as u64, 0.01 * step as f64))?;
/// }
/// writer.finish("out/sequence.glb")?;
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug)]
pub struct GltfSequenceWriter {
    config: GltfConfig,
    store: FrameStore,
}

impl GltfSequenceWriter {
    /// An empty sequence. Fails if a material factor is outside `[0, 1]`.
    pub fn new(config: GltfConfig) -> Result<Self, GltfError> {
        check_material(&config.material)?;
        Ok(Self {
            config,
            store: FrameStore::default(),
        })
    }

    /// Appends a frame: its f32 positions, normals and indices go into the buffer, the mesh is
    /// not kept. Fails, leaving the sequence as it was, if the mesh is empty or unsafe (index
    /// out of range, non-finite or f32-overflowing coordinate), the time is not finite, negative
    /// or not after the previous frame's (as f32), or the extras use a reserved key.
    pub fn push_frame(&mut self, mesh: &TriMesh, info: FrameInfo) -> Result<(), GltfError> {
        self.store.push(mesh, info, Layout::Sequence)
    }

    /// Appends the frame held by `glb`, a single-frame GLB that [`frame_glb`] or
    /// [`write_frame_glb`] wrote: the sequence is then exactly the one [`push_frame`] with
    /// that frame's mesh and [`FrameInfo`] makes, bit for bit, so that a run resumed from a
    /// checkpoint can rebuild its sequence from the frame files on disk.
    ///
    /// The f32 positions, normals and indices are taken as stored (the normals are not
    /// recomputed), the node's extras text verbatim, and the time from its `time`; the file's
    /// material and names are ignored (the writer's own are used). Fails with
    /// [`GltfError::InvalidFrameGlb`], leaving the sequence as it was, if the bytes are not such
    /// a file (container, chunks, one node with one mesh of one triangle primitive, accessor
    /// types and ranges, indices in range, finite data, extras an object with `step`, `time`
    /// and `volume`), and like [`push_frame`] if the time is not after the previous frame's
    /// (as f32) or negative.
    ///
    /// [`push_frame`]: Self::push_frame
    pub fn push_frame_glb(&mut self, glb: &[u8]) -> Result<(), GltfError> {
        self.store.push_glb(glb)
    }

    /// Number of frames pushed.
    pub fn frame_count(&self) -> usize {
        self.store.frames.len()
    }

    /// Bytes of vertex and index data held so far.
    pub fn buffer_bytes(&self) -> usize {
        self.store.buffer.len()
    }

    /// The whole sequence as GLB bytes (a copy of the buffer; [`finish`](Self::finish) streams
    /// to the file instead).
    pub fn to_glb(&self) -> Result<Vec<u8>, GltfError> {
        let assembled = self.store.assemble(&self.config, Layout::Sequence)?;
        let mut bytes = Vec::with_capacity(assembled.total_bytes);
        assembled
            .write(&mut bytes, &self.store.buffer)
            .map_err(|_| GltfError::TooLarge {
                bytes: assembled.total_bytes as u64,
            })?;
        Ok(bytes)
    }

    /// Writes the sequence to `path`, atomically.
    pub fn finish(self, path: impl AsRef<Path>) -> Result<(), IoError> {
        let path = path.as_ref();
        let assembled = self
            .store
            .assemble(&self.config, Layout::Sequence)
            .map_err(|e| IoError::new(path, IoErrorKind::Gltf(e)))?;
        write_atomic_with(path, |out| assembled.write(out, &self.store.buffer))
    }
}

fn check_material(material: &SurfaceMaterial) -> Result<(), GltfError> {
    let factors = [
        ("base colour red", material.base_color[0]),
        ("base colour green", material.base_color[1]),
        ("base colour blue", material.base_color[2]),
        ("base colour alpha", material.base_color[3]),
        ("metallic", material.metallic),
        ("roughness", material.roughness),
    ];
    match factors.iter().find(|(_, v)| !(0.0..=1.0).contains(v)) {
        Some(&(what, value)) => Err(GltfError::InvalidMaterial { what, value }),
        None => Ok(()),
    }
}

/// Whether frames make one still file or an animated sequence (their time rules differ).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Layout {
    Single,
    Sequence,
}

/// Where one frame's data sits in the buffer, and what its node says.
#[derive(Clone, Debug)]
struct FrameRecord {
    time: f32,
    extras: String,
    vertex_count: usize,
    triangle_count: usize,
    /// Byte offset of the positions; normals and indices follow.
    offset: usize,
    min: [f32; 3],
    max: [f32; 3],
}

impl FrameRecord {
    fn normals_offset(&self) -> usize {
        self.offset + 12 * self.vertex_count
    }

    fn indices_offset(&self) -> usize {
        self.offset + 24 * self.vertex_count
    }
}

/// The frames' data in one little-endian buffer, and their records.
#[derive(Debug, Default)]
struct FrameStore {
    buffer: Vec<u8>,
    frames: Vec<FrameRecord>,
    /// The last frame's time as given, for error messages.
    last_time: f64,
}

impl FrameStore {
    fn push(&mut self, mesh: &TriMesh, info: FrameInfo, layout: Layout) -> Result<(), GltfError> {
        let frame = self.frames.len();
        if mesh.triangle_count() == 0 {
            return Err(GltfError::EmptyMesh { frame });
        }
        check_soup(mesh.positions(), mesh.triangles())
            .map_err(|error| GltfError::Mesh { frame, error })?;
        let time = frame_time(frame, info.time, layout, self.frames.last(), self.last_time)?;
        if let Some(key) = RESERVED_EXTRAS
            .iter()
            .find(|k| info.extras.contains_key(**k))
        {
            return Err(GltfError::ReservedExtra {
                frame,
                key: (*key).to_owned(),
            });
        }
        let positions: Vec<[f32; 3]> = mesh.positions().iter().map(to_f32).collect();
        if let Some(vertex) = positions
            .iter()
            .position(|p| p.iter().any(|c| !c.is_finite()))
        {
            return Err(GltfError::PositionOutOfRange { frame, vertex });
        }
        let too_large = || GltfError::TooLarge {
            bytes: (self.buffer.len() + 24 * positions.len() + 12 * mesh.triangle_count()) as u64,
        };
        u32::try_from(3 * mesh.triangle_count()).map_err(|_| too_large())?;

        let mut extras = serde_json::Map::new();
        extras.insert("step".to_owned(), Value::from(info.step));
        extras.insert("time".to_owned(), Value::from(info.time));
        extras.insert("volume".to_owned(), Value::from(mesh.signed_volume()));
        extras.extend(info.extras);

        let (mut min, mut max) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
        for p in &positions {
            for axis in 0..3 {
                min[axis] = min[axis].min(p[axis]);
                max[axis] = max[axis].max(p[axis]);
            }
        }
        let offset = self.buffer.len();
        self.buffer
            .reserve(24 * positions.len() + 12 * mesh.triangle_count());
        for p in &positions {
            extend_f32(&mut self.buffer, p);
        }
        for n in vertex_normals(mesh) {
            extend_f32(&mut self.buffer, &to_f32(&n));
        }
        for triangle in mesh.triangles() {
            for index in triangle {
                self.buffer.extend_from_slice(&index.to_le_bytes());
            }
        }
        self.frames.push(FrameRecord {
            time,
            extras: Value::Object(extras).to_string(),
            vertex_count: positions.len(),
            triangle_count: mesh.triangle_count(),
            offset,
            min,
            max,
        });
        self.last_time = info.time;
        Ok(())
    }

    /// Appends the frame of a single-frame GLB (see [`GltfSequenceWriter::push_frame_glb`]), in
    /// a sequence.
    fn push_glb(&mut self, glb: &[u8]) -> Result<(), GltfError> {
        let frame = self.frames.len();
        let read =
            read_frame_glb(glb).map_err(|reason| GltfError::InvalidFrameGlb { frame, reason })?;
        let time = frame_time(
            frame,
            read.time,
            Layout::Sequence,
            self.frames.last(),
            self.last_time,
        )?;
        let offset = self.buffer.len();
        self.buffer
            .reserve(read.positions.len() + read.normals.len() + read.indices.len());
        self.buffer.extend_from_slice(read.positions);
        self.buffer.extend_from_slice(read.normals);
        self.buffer.extend_from_slice(read.indices);
        self.frames.push(FrameRecord {
            time,
            extras: read.extras,
            vertex_count: read.vertex_count,
            triangle_count: read.indices.len() / 12,
            offset,
            min: read.min,
            max: read.max,
        });
        self.last_time = read.time;
        Ok(())
    }

    /// The JSON document and the animation data for these frames.
    fn assemble(&self, config: &GltfConfig, layout: Layout) -> Result<Assembled, GltfError> {
        if self.frames.is_empty() {
            return Err(GltfError::NoFrames);
        }
        let mut root = json::Root {
            asset: json::Asset {
                generator: Some(format!("meniscus-io {}", env!("CARGO_PKG_VERSION"))),
                ..json::Asset::default()
            },
            ..json::Root::default()
        };
        let buffer = json::Index::new(0);
        let material = root.push(material_json(&config.material));

        let mut nodes = Vec::with_capacity(self.frames.len());
        for (i, frame) in self.frames.iter().enumerate() {
            let name = format!("frame_{i:04}");
            let positions = push_accessor(
                &mut root,
                buffer,
                AccessorData {
                    offset: frame.offset,
                    count: frame.vertex_count,
                    component: json::accessor::ComponentType::F32,
                    kind: json::accessor::Type::Vec3,
                    target: Some(json::buffer::Target::ArrayBuffer),
                    bounds: Some((frame.min.to_vec(), frame.max.to_vec())),
                },
            );
            let normals = push_accessor(
                &mut root,
                buffer,
                AccessorData {
                    offset: frame.normals_offset(),
                    count: frame.vertex_count,
                    component: json::accessor::ComponentType::F32,
                    kind: json::accessor::Type::Vec3,
                    target: Some(json::buffer::Target::ArrayBuffer),
                    bounds: None,
                },
            );
            let indices = push_accessor(
                &mut root,
                buffer,
                AccessorData {
                    offset: frame.indices_offset(),
                    count: 3 * frame.triangle_count,
                    component: json::accessor::ComponentType::U32,
                    kind: json::accessor::Type::Scalar,
                    target: Some(json::buffer::Target::ElementArrayBuffer),
                    bounds: None,
                },
            );
            let primitive = json::mesh::Primitive {
                attributes: [
                    (Checked::Valid(json::mesh::Semantic::Positions), positions),
                    (Checked::Valid(json::mesh::Semantic::Normals), normals),
                ]
                .into_iter()
                .collect(),
                extensions: None,
                extras: None,
                indices: Some(indices),
                material: Some(material),
                mode: Checked::Valid(json::mesh::Mode::Triangles),
                targets: None,
            };
            let mesh = root.push(json::Mesh {
                extensions: None,
                extras: None,
                name: Some(name.clone()),
                primitives: vec![primitive],
                weights: None,
            });
            let extras = json::extras::RawValue::from_string(frame.extras.clone()).ok();
            let hidden = layout == Layout::Sequence && i > 0;
            nodes.push(root.push(json::Node {
                mesh: Some(mesh),
                name: Some(name),
                extras,
                scale: hidden.then_some([0.0; 3]),
                ..json::Node::default()
            }));
        }

        let mut animation_data = Vec::new();
        let scene_nodes = match layout {
            Layout::Single => nodes,
            Layout::Sequence => {
                let offset = self.buffer.len();
                push_animation(
                    &mut root,
                    buffer,
                    &self.frames,
                    &nodes,
                    offset,
                    &mut animation_data,
                    &config.name,
                );
                vec![root.push(json::Node {
                    children: Some(nodes),
                    name: Some(config.name.clone()),
                    ..json::Node::default()
                })]
            }
        };
        let scene = root.push(json::Scene {
            extensions: None,
            extras: None,
            name: Some(config.name.clone()),
            nodes: scene_nodes,
        });
        root.scene = Some(scene);

        let bin_bytes = self.buffer.len() + animation_data.len();
        root.push(json::Buffer {
            byte_length: USize64::from(bin_bytes),
            name: None,
            uri: None,
            extensions: None,
            extras: None,
        });
        let json_text = root.to_vec().map_err(|_| GltfError::TooLarge {
            bytes: bin_bytes as u64,
        })?;
        let total_bytes = GLB_HEADER_BYTES
            + CHUNK_HEADER_BYTES
            + padded(json_text.len())
            + CHUNK_HEADER_BYTES
            + padded(bin_bytes);
        if u32::try_from(total_bytes).is_err() {
            return Err(GltfError::TooLarge {
                bytes: total_bytes as u64,
            });
        }
        Ok(Assembled {
            json: json_text,
            animation: animation_data,
            total_bytes,
        })
    }
}

/// The time a frame is written with, checked against the layout's rules.
fn frame_time(
    frame: usize,
    time: f64,
    layout: Layout,
    previous: Option<&FrameRecord>,
    previous_time: f64,
) -> Result<f32, GltfError> {
    if !time.is_finite() {
        return Err(GltfError::NonFiniteTime { frame, time });
    }
    // Rounded to the nearest f32; glTF times are floats.
    let rounded = time as f32;
    if layout == Layout::Sequence {
        if time < 0.0 {
            return Err(GltfError::NegativeTime { frame, time });
        }
        if let Some(previous) = previous {
            if rounded <= previous.time {
                return Err(GltfError::TimeNotIncreasing {
                    frame,
                    time,
                    previous: previous_time,
                });
            }
        }
    }
    if layout == Layout::Sequence && !rounded.is_finite() {
        // Beyond the f32 range: it cannot be an animation time.
        return Err(GltfError::NonFiniteTime { frame, time });
    }
    Ok(rounded)
}

/// A frame read from a single-frame GLB: its data as stored in the BIN chunk (little-endian
/// f32 positions and normals, u32 indices), the bounds of its positions, its node's extras text
/// and the time in them.
struct FrameGlb<'a> {
    positions: &'a [u8],
    normals: &'a [u8],
    indices: &'a [u8],
    vertex_count: usize,
    min: [f32; 3],
    max: [f32; 3],
    extras: String,
    time: f64,
}

/// Reads a single-frame GLB as [`frame_glb`] writes it, or says what is wrong with it.
fn read_frame_glb(glb: &[u8]) -> Result<FrameGlb<'_>, &'static str> {
    let (json_chunk, bin_chunk) = glb_chunks(glb)?;
    let root =
        json::Root::from_slice(json_chunk).map_err(|_| "the JSON chunk is not a glTF document")?;
    let [node] = root.nodes.as_slice() else {
        return Err("the file does not have exactly one node (a sequence has one per frame)");
    };
    let [mesh] = root.meshes.as_slice() else {
        return Err("the file does not have exactly one mesh");
    };
    if !root.animations.is_empty() {
        return Err("the file has an animation (a sequence, not a frame)");
    }
    if node.mesh.map(|m| m.value()) != Some(0) {
        return Err("the node does not show the mesh");
    }
    let transformed = node.matrix.is_some()
        || node.rotation.is_some()
        || node.scale.is_some()
        || node.translation.is_some();
    if transformed || node.children.as_ref().is_some_and(|c| !c.is_empty()) {
        return Err("the node has a transform or children");
    }
    let [primitive] = mesh.primitives.as_slice() else {
        return Err("the mesh does not have exactly one primitive");
    };
    if primitive.mode != Checked::Valid(json::mesh::Mode::Triangles) {
        return Err("the primitive is not a triangle list");
    }
    if primitive.targets.as_ref().is_some_and(|t| !t.is_empty()) {
        return Err("the primitive has morph targets");
    }
    let [buffer] = root.buffers.as_slice() else {
        return Err("the file does not have exactly one buffer");
    };
    if buffer.uri.is_some() {
        return Err("the buffer is not the BIN chunk");
    }
    let bin = usize::try_from(buffer.byte_length.0)
        .ok()
        .and_then(|length| bin_chunk.get(..length))
        .ok_or("the buffer is longer than the BIN chunk")?;

    let attribute = |semantic| primitive.attributes.get(&Checked::Valid(semantic)).copied();
    let (Some(positions), Some(normals), 2) = (
        attribute(json::mesh::Semantic::Positions),
        attribute(json::mesh::Semantic::Normals),
        primitive.attributes.len(),
    ) else {
        return Err("the primitive's attributes are not POSITION and NORMAL");
    };
    let vec3 = (
        json::accessor::ComponentType::F32,
        json::accessor::Type::Vec3,
    );
    let (positions, vertex_count) = accessor_bytes(
        &root,
        bin,
        positions,
        vec3,
        "POSITION is not an f32 VEC3 accessor",
    )?;
    let (normals, normal_count) = accessor_bytes(
        &root,
        bin,
        normals,
        vec3,
        "NORMAL is not an f32 VEC3 accessor",
    )?;
    if normal_count != vertex_count {
        return Err("POSITION and NORMAL have different counts");
    }
    let indices = primitive.indices.ok_or("the primitive has no indices")?;
    let (indices, index_count) = accessor_bytes(
        &root,
        bin,
        indices,
        (
            json::accessor::ComponentType::U32,
            json::accessor::Type::Scalar,
        ),
        "the indices are not a u32 SCALAR accessor",
    )?;
    if index_count % 3 != 0 {
        return Err("the index count is not a multiple of 3");
    }
    if index_count == 0 {
        return Err("the mesh has no triangle");
    }
    if u32_words(indices).any(|i| i as usize >= vertex_count) {
        return Err("an index is out of range of the vertex count");
    }
    if u32_words(normals).any(|n| !f32::from_bits(n).is_finite()) {
        return Err("a normal is not finite");
    }
    // As `FrameStore::push` computes them, from the f32 positions.
    let (mut min, mut max) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    for (k, bits) in u32_words(positions).enumerate() {
        let c = f32::from_bits(bits);
        if !c.is_finite() {
            return Err("a position is not finite");
        }
        let axis = k % 3;
        min[axis] = min[axis].min(c);
        max[axis] = max[axis].max(c);
    }

    let extras = node.extras.as_ref().ok_or("the node has no extras")?.get();
    let time = extras_time(extras)?;
    Ok(FrameGlb {
        positions,
        normals,
        indices,
        vertex_count,
        min,
        max,
        extras: extras.to_owned(),
        time,
    })
}

/// The JSON and BIN chunks of a GLB container, each exactly as long as its header says, the
/// BIN chunk ending the file.
fn glb_chunks(glb: &[u8]) -> Result<(&[u8], &[u8]), &'static str> {
    let word = |at: usize| -> Option<usize> {
        let bytes = glb.get(at..at.checked_add(4)?)?;
        let bytes: [u8; 4] = bytes.try_into().ok()?;
        usize::try_from(u32::from_le_bytes(bytes)).ok()
    };
    if glb.len() < GLB_HEADER_BYTES {
        return Err("the file is shorter than a GLB header");
    }
    if &glb[..4] != GLB_MAGIC {
        return Err("the file does not start with the GLB magic glTF");
    }
    if word(4) != Some(GLB_VERSION as usize) {
        return Err("the GLB container version is not 2");
    }
    if word(8) != Some(glb.len()) {
        return Err("the header's length is not the file's length");
    }
    // One chunk at `start`: its type and its data.
    let chunk = |start: usize, kind: &[u8; 4], name: &'static str| {
        let data_start = start
            .checked_add(CHUNK_HEADER_BYTES)
            .filter(|&end| end <= glb.len())
            .ok_or(name)?;
        if &glb[start + 4..data_start] != kind {
            return Err(name);
        }
        let length = word(start).ok_or(name)?;
        if length % 4 != 0 {
            return Err("a chunk's length is not a multiple of 4");
        }
        let data_end = data_start
            .checked_add(length)
            .filter(|&end| end <= glb.len())
            .ok_or("a chunk is truncated")?;
        Ok((&glb[data_start..data_end], data_end))
    };
    let (json_chunk, json_end) = chunk(
        GLB_HEADER_BYTES,
        CHUNK_JSON,
        "the file does not have a JSON chunk first",
    )?;
    let (bin_chunk, bin_end) = chunk(
        json_end,
        CHUNK_BIN,
        "the file does not have a BIN chunk second",
    )?;
    if bin_end != glb.len() {
        return Err("bytes follow the BIN chunk");
    }
    Ok((json_chunk, bin_chunk))
}

/// The bytes of accessor `index` in `bin`, the buffer, if it holds tightly packed `kind`
/// elements of `component`s (else `wrong_type`) and lies in its buffer view, which lies in the
/// buffer; with its element count.
fn accessor_bytes<'a>(
    root: &json::Root,
    bin: &'a [u8],
    index: json::Index<json::Accessor>,
    (component, kind): (json::accessor::ComponentType, json::accessor::Type),
    wrong_type: &'static str,
) -> Result<(&'a [u8], usize), &'static str> {
    let accessor = root.get(index).ok_or("an accessor index is out of range")?;
    let same_type = matches!(
        accessor.component_type,
        Checked::Valid(json::accessor::GenericComponentType(c)) if c == component
    ) && accessor.type_ == Checked::Valid(kind)
        && !accessor.normalized;
    if !same_type {
        return Err(wrong_type);
    }
    if accessor.sparse.is_some() {
        return Err("an accessor is sparse");
    }
    let view = accessor
        .buffer_view
        .and_then(|view| root.get(view))
        .ok_or("an accessor has no buffer view")?;
    if view.buffer.value() != 0 {
        return Err("a buffer view is not in the buffer");
    }
    let element = match kind {
        json::accessor::Type::Vec3 => 12,
        _ => 4,
    };
    if view.byte_stride.is_some_and(|stride| stride.0 != element) {
        return Err("a buffer view is not tightly packed");
    }
    let range = |offset: u64, length: u64| -> Option<(usize, usize)> {
        let start = usize::try_from(offset).ok()?;
        let end = start.checked_add(usize::try_from(length).ok()?)?;
        Some((start, end))
    };
    let view_bytes = range(view.byte_offset.map_or(0, |o| o.0), view.byte_length.0)
        .and_then(|(start, end)| bin.get(start..end))
        .ok_or("a buffer view reaches past the buffer")?;
    let count = usize::try_from(accessor.count.0).map_err(|_| "an accessor is too large")?;
    let bytes = count
        .checked_mul(element)
        .and_then(|length| range(accessor.byte_offset.map_or(0, |o| o.0), length as u64))
        .and_then(|(start, end)| view_bytes.get(start..end))
        .ok_or("an accessor reaches past its buffer view")?;
    Ok((bytes, count))
}

/// The little-endian u32 words of `bytes` (whose length is a multiple of 4).
fn u32_words(bytes: &[u8]) -> impl Iterator<Item = u32> + '_ {
    bytes
        .chunks_exact(4)
        .map(|w| u32::from_le_bytes([w[0], w[1], w[2], w[3]]))
}

/// The time in a frame node's extras: a JSON object holding `step` (an unsigned integer),
/// `time` and `volume` (floats, as [`FrameStore::push`] writes them), and the caller's extras.
/// The time is read by the standard library's correctly rounded parser, so it is the f64
/// that was written (serde_json's own parser, without its `float_roundtrip` feature, may be
/// one unit in the last place off).
fn extras_time(extras: &str) -> Result<f64, &'static str> {
    let map: BTreeMap<String, Box<json::extras::RawValue>> =
        serde_json::from_str(extras).map_err(|_| "the node's extras are not an object")?;
    let text = |key: &str| map.get(key).map(|raw| raw.get());
    if text("step")
        .and_then(|step| step.parse::<u64>().ok())
        .is_none()
    {
        return Err("the node's extras have no step (an unsigned integer)");
    }
    if text("volume").and_then(json_float).is_none() {
        return Err("the node's extras have no volume (a float)");
    }
    text("time")
        .and_then(json_float)
        .ok_or("the node's extras have no time (a float)")
}

/// The finite f64 a JSON number's text holds, if it is written as a float (with a fraction or
/// an exponent).
fn json_float(text: &str) -> Option<f64> {
    let is_number = text.starts_with(|c: char| c == '-' || c.is_ascii_digit());
    let value: f64 = text.parse().ok()?;
    (is_number && text.contains(['.', 'e', 'E']) && value.is_finite()).then_some(value)
}

/// The scale animation showing each node from its frame's time to the next's (see the module
/// documentation): keyframe times go to one buffer view, scales to another, both appended to
/// `data`, which starts at byte `offset` of the buffer.
fn push_animation(
    root: &mut json::Root,
    buffer: json::Index<json::Buffer>,
    frames: &[FrameRecord],
    nodes: &[json::Index<json::Node>],
    offset: usize,
    data: &mut Vec<u8>,
    name: &str,
) {
    let first = frames[0].time;
    // Per node: (keyframe times, scale at each).
    let keys: Vec<(Vec<f32>, Vec<f32>)> = (0..frames.len())
        .map(|i| {
            let mut times = vec![first];
            let mut scales = vec![if i == 0 { 1.0 } else { 0.0 }];
            if i > 0 {
                times.push(frames[i].time);
                scales.push(1.0);
            }
            if let Some(next) = frames.get(i + 1) {
                times.push(next.time);
                scales.push(0.0);
            }
            (times, scales)
        })
        .collect();
    let times_len: usize = keys.iter().map(|(t, _)| 4 * t.len()).sum();
    let scales_len: usize = keys.iter().map(|(_, s)| 12 * s.len()).sum();
    let times_view = root.push(json::buffer::View {
        buffer,
        byte_length: USize64::from(times_len),
        byte_offset: Some(USize64::from(offset)),
        byte_stride: None,
        name: Some("animation times".to_owned()),
        target: None,
        extensions: None,
        extras: None,
    });
    let scales_view = root.push(json::buffer::View {
        buffer,
        byte_length: USize64::from(scales_len),
        byte_offset: Some(USize64::from(offset + times_len)),
        byte_stride: None,
        name: Some("animation scales".to_owned()),
        target: None,
        extensions: None,
        extras: None,
    });
    let mut scale_bytes = Vec::with_capacity(scales_len);
    let mut samplers = Vec::with_capacity(frames.len());
    let mut channels = Vec::with_capacity(frames.len());
    for ((times, scales), &node) in keys.iter().zip(nodes) {
        let input = root.push(view_accessor(
            times_view,
            data.len(),
            times.len(),
            json::accessor::Type::Scalar,
            Some((vec![times[0]], vec![times[times.len() - 1]])),
        ));
        for &t in times {
            data.extend_from_slice(&t.to_le_bytes());
        }
        let output = root.push(view_accessor(
            scales_view,
            scale_bytes.len(),
            scales.len(),
            json::accessor::Type::Vec3,
            None,
        ));
        for &s in scales {
            extend_f32(&mut scale_bytes, &[s; 3]);
        }
        let sampler = json::Index::push(
            &mut samplers,
            json::animation::Sampler {
                extensions: None,
                extras: None,
                input,
                interpolation: Checked::Valid(json::animation::Interpolation::Step),
                output,
            },
        );
        channels.push(json::animation::Channel {
            sampler,
            target: json::animation::Target {
                extensions: None,
                extras: None,
                node,
                path: Checked::Valid(json::animation::Property::Scale),
            },
            extensions: None,
            extras: None,
        });
    }
    data.extend_from_slice(&scale_bytes);
    root.push(json::Animation {
        extensions: None,
        extras: None,
        channels,
        name: Some(name.to_owned()),
        samplers,
    });
}

/// One accessor with a buffer view of its own.
struct AccessorData {
    offset: usize,
    count: usize,
    component: json::accessor::ComponentType,
    kind: json::accessor::Type,
    target: Option<json::buffer::Target>,
    bounds: Option<(Vec<f32>, Vec<f32>)>,
}

fn push_accessor(
    root: &mut json::Root,
    buffer: json::Index<json::Buffer>,
    data: AccessorData,
) -> json::Index<json::Accessor> {
    let components = match data.kind {
        json::accessor::Type::Vec3 => 3,
        _ => 1,
    };
    let view = root.push(json::buffer::View {
        buffer,
        byte_length: USize64::from(4 * components * data.count),
        byte_offset: Some(USize64::from(data.offset)),
        byte_stride: None,
        name: None,
        target: data.target.map(Checked::Valid),
        extensions: None,
        extras: None,
    });
    let mut accessor = view_accessor(view, 0, data.count, data.kind, data.bounds);
    accessor.component_type = Checked::Valid(json::accessor::GenericComponentType(data.component));
    root.push(accessor)
}

/// An f32 accessor of `count` elements at `offset` in `view`.
fn view_accessor(
    view: json::Index<json::buffer::View>,
    offset: usize,
    count: usize,
    kind: json::accessor::Type,
    bounds: Option<(Vec<f32>, Vec<f32>)>,
) -> json::Accessor {
    let (min, max) = match bounds {
        Some((min, max)) => (Some(Value::from(min)), Some(Value::from(max))),
        None => (None, None),
    };
    json::Accessor {
        buffer_view: Some(view),
        byte_offset: (offset > 0).then(|| USize64::from(offset)),
        count: USize64::from(count),
        component_type: Checked::Valid(json::accessor::GenericComponentType(
            json::accessor::ComponentType::F32,
        )),
        extensions: None,
        extras: None,
        type_: Checked::Valid(kind),
        min,
        max,
        name: None,
        normalized: false,
        sparse: None,
    }
}

fn material_json(material: &SurfaceMaterial) -> json::Material {
    json::Material {
        name: Some("surface".to_owned()),
        double_sided: material.double_sided,
        pbr_metallic_roughness: json::material::PbrMetallicRoughness {
            base_color_factor: json::material::PbrBaseColorFactor(material.base_color),
            metallic_factor: json::material::StrengthFactor(material.metallic),
            roughness_factor: json::material::StrengthFactor(material.roughness),
            ..json::material::PbrMetallicRoughness::default()
        },
        ..json::Material::default()
    }
}

/// The parts of a GLB file that are not the frame buffer.
struct Assembled {
    json: Vec<u8>,
    animation: Vec<u8>,
    total_bytes: usize,
}

impl Assembled {
    /// Writes the GLB container: header, JSON chunk (padded with spaces), binary chunk (the
    /// frame buffer then the animation data, padded with zeros).
    fn write(&self, out: &mut dyn Write, buffer: &[u8]) -> io::Result<()> {
        let bin_bytes = buffer.len() + self.animation.len();
        let as_u32 =
            |n: usize| u32::try_from(n).map_err(|_| io::Error::other("GLB larger than 4 GiB"));
        out.write_all(GLB_MAGIC)?;
        out.write_all(&GLB_VERSION.to_le_bytes())?;
        out.write_all(&as_u32(self.total_bytes)?.to_le_bytes())?;
        out.write_all(&as_u32(padded(self.json.len()))?.to_le_bytes())?;
        out.write_all(CHUNK_JSON)?;
        out.write_all(&self.json)?;
        out.write_all(&vec![b' '; padded(self.json.len()) - self.json.len()])?;
        out.write_all(&as_u32(padded(bin_bytes))?.to_le_bytes())?;
        out.write_all(CHUNK_BIN)?;
        out.write_all(buffer)?;
        out.write_all(&self.animation)?;
        out.write_all(&vec![0; padded(bin_bytes) - bin_bytes])?;
        Ok(())
    }
}

/// `n` rounded up to GLB's 4-byte chunk alignment.
fn padded(n: usize) -> usize {
    n.div_ceil(4) * 4
}

fn to_f32(p: &DVec3) -> [f32; 3] {
    // Nearest f32: glTF stores floats only.
    [p.x as f32, p.y as f32, p.z as f32]
}

fn extend_f32(buffer: &mut Vec<u8>, values: &[f32; 3]) {
    for v in values {
        buffer.extend_from_slice(&v.to_le_bytes());
    }
}
