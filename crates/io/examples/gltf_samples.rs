//! Writes a sample frame `.glb` and a sample sequence `.glb` into a directory, for checking the
//! writer with an external validator:
//!
//! ```text
//! cargo run -p meniscus-io --example gltf_samples -- DIR
//! node tools/gltf-validator/validate.mjs DIR/*.glb
//! ```

use std::io::Write;
use std::path::PathBuf;

use glam::DVec3;
use meniscus_io::gltf::write_frame_glb;
use meniscus_io::{FrameInfo, GltfConfig, GltfSequenceWriter};
use meniscus_mesh::generators::icosphere;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = PathBuf::from(std::env::args().nth(1).ok_or("usage: gltf_samples DIR")?);
    std::fs::create_dir_all(&dir)?;
    let config = GltfConfig::default();

    let sphere = icosphere(DVec3::splat(0.35), 0.15, 8);
    let frame = dir.join("frame.glb");
    write_frame_glb(&frame, &sphere, &FrameInfo::new(0, 0.0), &config)?;

    // A growing, drifting sphere whose resolution changes between frames.
    let mut writer = GltfSequenceWriter::new(config)?;
    for step in 0..12_u32 {
        let t = 0.1 * f64::from(step);
        let mesh = icosphere(
            DVec3::new(0.35 + 0.02 * t, 0.35, 0.35),
            0.15 + 0.01 * t,
            2 + step / 3,
        );
        writer.push_frame(
            &mesh,
            FrameInfo::new(u64::from(step), t).with_extra("sample", true),
        )?;
    }
    let sequence = dir.join("sequence.glb");
    writer.finish(&sequence)?;

    let mut out = std::io::stdout().lock();
    writeln!(out, "{}\n{}", frame.display(), sequence.display())?;
    Ok(())
}
