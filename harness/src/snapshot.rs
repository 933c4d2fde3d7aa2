//! `harness snapshot`: a task's scene as the cameras see it at the start of an episode, written as PNGs so
//! that anyone can look at a scene: `<camera>.png` (RGB) and `<camera>_depth.png` (16-bit, millimetres,
//! 0 = no surface) per camera.

use crate::episode::{FirstObservation, Worker};
use anyhow::{Context, Result};
use contract::CameraObservation;
use records::RunConfig;
use std::path::{Path, PathBuf};
use tasks::TaskSpec;

/// Sets up episode `episode` of a run of `config` and writes every configured camera's first view to `out`.
/// Returns the files written.
pub fn snapshot(
    spec: &'static TaskSpec,
    config: &RunConfig,
    episode: u64,
    out: &Path,
) -> Result<Vec<PathBuf>> {
    let first = FirstObservation::default();
    let mut config = config.clone();
    config.max_keyposes = 1;
    let mut w = Worker::with_observer(
        spec,
        policy::make_builtin("noop").expect("noop is built in"),
        &config,
        Some(Box::new(first.clone())),
    )?;
    w.run_episode(episode)?;
    let obs = first
        .0
        .lock()
        .unwrap()
        .take()
        .context("the episode showed no observation")?;
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let mut written = Vec::new();
    for view in &obs.cameras {
        let rgb = out.join(format!("{}.png", view.name));
        write_png(&rgb, view, false)?;
        let depth = out.join(format!("{}_depth.png", view.name));
        write_png(&depth, view, true)?;
        written.extend([rgb, depth]);
    }
    Ok(written)
}

/// Writes a view as a PNG: its RGB (8-bit), or with `depth` its depth in millimetres (16-bit, 0 = none).
pub fn write_png(path: &Path, view: &CameraObservation, depth: bool) -> Result<()> {
    let file = std::fs::File::create(path).with_context(|| format!("cannot write {}", path.display()))?;
    let mut enc = png::Encoder::new(
        std::io::BufWriter::new(file),
        view.width as u32,
        view.height as u32,
    );
    if depth {
        enc.set_color(png::ColorType::Grayscale);
        enc.set_depth(png::BitDepth::Sixteen);
        let mm: Vec<u8> = view
            .depth
            .iter()
            .flat_map(|&z| ((z * 1000.0).round().clamp(0.0, 65535.0) as u16).to_be_bytes())
            .collect();
        enc.write_header()?.write_image_data(&mm)?;
    } else {
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.write_header()?.write_image_data(&view.rgb)?;
    }
    Ok(())
}
