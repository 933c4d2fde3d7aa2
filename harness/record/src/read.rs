//! Reading a recording back with the decoder of the same Rerun version: which entities it holds, which
//! components each has, on which timelines and in how many rows, and the pinholes' matrices.

use anyhow::{Context, Result};
use re_chunk::external::arrow::array::Array as _;
use re_chunk::Chunk;
use re_log_encoding::DecoderApp;
use re_log_types::LogMsg;
use re_sdk_types::components::{ImageBuffer, ImageFormat, PinholeProjection, Scalar, Text, Translation3D};
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// What one entity path holds.
#[derive(Clone, Debug, Default)]
pub struct EntitySummary {
    /// Component identifiers, e.g. `Image:buffer`, `Pinhole:image_from_camera`, `Transform3D:translation`.
    pub components: BTreeSet<String>,
    /// Archetype names, e.g. `rerun.archetypes.Image`.
    pub archetypes: BTreeSet<String>,
    /// Rows logged on a timeline (temporal), per component identifier.
    pub rows: BTreeMap<String, usize>,
    /// Rows logged statically.
    pub static_rows: usize,
    pub timelines: BTreeSet<String>,
}

/// A recording's contents by entity path.
#[derive(Clone, Debug, Default)]
pub struct RecordingSummary {
    pub entities: BTreeMap<String, EntitySummary>,
    /// The store's application id.
    pub application_id: Option<String>,
    /// `image_from_camera` (column-major 3×3, flat) of every logged pinhole, by entity path, in log order.
    pub pinholes: BTreeMap<String, Vec<[f32; 9]>>,
    /// Every `Transform3D` translation, by entity path, in log order.
    pub translations: BTreeMap<String, Vec<[f32; 3]>>,
    /// Every scalar (`Scalars`), by entity path, in log order.
    pub scalars: BTreeMap<String, Vec<f64>>,
    /// Every text (`TextLog`, `TextDocument`), by entity path, in log order.
    pub texts: BTreeMap<String, Vec<String>>,
    /// Every image's (`Image`, `DepthImage`, `SegmentationImage`) width and height, by entity path, in log
    /// order.
    pub image_sizes: BTreeMap<String, Vec<[u32; 2]>>,
    /// The first image buffer (raw bytes: RGB8, little-endian f32 depth, u8 masks) of every image entity.
    pub first_image: BTreeMap<String, Vec<u8>>,
}

impl RecordingSummary {
    pub fn entity(&self, path: &str) -> Option<&EntitySummary> {
        self.entities.get(path)
    }
    /// Temporal rows of `component` at `path` (0 when absent).
    pub fn rows(&self, path: &str, component: &str) -> usize {
        self.entities
            .get(path)
            .and_then(|e| e.rows.get(component))
            .copied()
            .unwrap_or(0)
    }
}

/// Decodes every message of an `.rrd` file.
pub fn read(path: &Path) -> Result<RecordingSummary> {
    let file = std::fs::File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    let mut out = RecordingSummary::default();
    for msg in DecoderApp::decode_lazy(std::io::BufReader::new(file)) {
        let msg = msg.with_context(|| format!("decoding {}", path.display()))?;
        match msg {
            LogMsg::SetStoreInfo(info) => out.application_id = Some(info.info.application_id().to_string()),
            LogMsg::ArrowMsg(_, arrow) => {
                let chunk = Chunk::from_arrow_msg(&arrow)
                    .with_context(|| format!("a chunk of {}", path.display()))?;
                // Rerun prints entity paths with a leading `/`; the writer's paths (and this crate's
                // constants) have none.
                let entity = chunk
                    .entity_path()
                    .to_string()
                    .trim_start_matches('/')
                    .to_string();
                let e = out.entities.entry(entity.clone()).or_default();
                e.timelines
                    .extend(chunk.timelines().keys().map(|t| t.to_string()));
                for d in chunk.component_descriptors() {
                    e.components.insert(d.component.to_string());
                    if let Some(a) = &d.archetype {
                        e.archetypes.insert(a.to_string());
                    }
                    if !chunk.is_static() {
                        // Rows that hold this component (a batched chunk may leave it null in some).
                        let held = chunk
                            .components()
                            .get_array(d.component)
                            .map_or(0, |a| a.len() - a.null_count());
                        *e.rows.entry(d.component.to_string()).or_default() += held;
                    }
                }
                if chunk.is_static() {
                    e.static_rows += chunk.num_rows();
                }
                let has = |c: &'static str| chunk.components().get_array(c.into()).is_some();
                if has("Pinhole:image_from_camera") {
                    let list = out.pinholes.entry(entity.clone()).or_default();
                    chunk
                        .iter_component::<PinholeProjection>("Pinhole:image_from_camera".into())
                        .for_each(|row| list.extend(row.iter().map(|p| p.0 .0)));
                }
                if has("Transform3D:translation") {
                    let list = out.translations.entry(entity.clone()).or_default();
                    chunk
                        .iter_component::<Translation3D>("Transform3D:translation".into())
                        .for_each(|row| list.extend(row.iter().map(|t| t.0 .0)));
                }
                if has("Scalars:scalars") {
                    let list = out.scalars.entry(entity.clone()).or_default();
                    chunk
                        .iter_component::<Scalar>("Scalars:scalars".into())
                        .for_each(|row| list.extend(row.iter().map(|v| v.0 .0)));
                }
                for kind in ["Image", "DepthImage", "SegmentationImage"] {
                    let (format, buffer): (&'static str, &'static str) = match kind {
                        "Image" => ("Image:format", "Image:buffer"),
                        "DepthImage" => ("DepthImage:format", "DepthImage:buffer"),
                        _ => ("SegmentationImage:format", "SegmentationImage:buffer"),
                    };
                    if has(format) {
                        let list = out.image_sizes.entry(entity.clone()).or_default();
                        chunk
                            .iter_component::<ImageFormat>(format.into())
                            .for_each(|row| list.extend(row.iter().map(|f| [f.0.width, f.0.height])));
                    }
                    if has(buffer) && !out.first_image.contains_key(&entity) {
                        if let Some(b) = chunk
                            .iter_component::<ImageBuffer>(buffer.into())
                            .find_map(|row| row.iter().next().map(|b| b.0.to_vec()))
                        {
                            out.first_image.insert(entity.clone(), b);
                        }
                    }
                }
                for c in ["TextLog:text", "TextDocument:text"] {
                    if has(c) {
                        let list = out.texts.entry(entity.clone()).or_default();
                        chunk
                            .iter_component::<Text>(c.into())
                            .for_each(|row| list.extend(row.iter().map(|t| t.as_str().to_string())));
                    }
                }
            }
            LogMsg::BlueprintActivationCommand(_) => {}
        }
    }
    Ok(out)
}
