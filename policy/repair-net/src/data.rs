//! The training data `harness repair-data` writes (docs/depth.md, "Training data for a learned repair"),
//! read into memory as the network's inputs: per view its RGB and clean depth, and per corruption the
//! pre-filled depth and the validity mask the network is given at run time (`model::prefill`).

use crate::model::prefill;
use anyhow::{anyhow, bail, Context, Result};
use depth::repair::RepairInput;
use nn::RawFile;
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// The data format this reader takes (`harness repair-data`'s).
pub const DATA_FORMAT: &str = "harness-repair-data/1";

/// One corrupted input of a view.
#[derive(Clone, Debug)]
pub struct Input {
    pub prefill: Vec<f32>,
    /// 1 where the corrupted depth is valid.
    pub valid: Vec<u8>,
}

/// One view in memory.
#[derive(Clone, Debug)]
pub struct View {
    /// H×W×3.
    pub rgb: Vec<u8>,
    /// Clean depth, 0 where there is no surface (no loss there).
    pub truth: Vec<f32>,
    pub inputs: Vec<Input>,
}

/// A split's views.
#[derive(Clone, Debug)]
pub struct Split {
    pub width: usize,
    pub height: usize,
    pub views: Vec<View>,
    /// The data directory's `meta.json`.
    pub meta: serde_json::Value,
}

/// The split's shard files in order.
fn shards(dir: &Path, split: &str) -> Result<Vec<PathBuf>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("cannot read the data directory {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with(&format!("{split}-")) && n.ends_with(".safetensors"))
        })
        .collect();
    files.sort();
    Ok(files)
}

/// Reads `meta.json` and checks the format.
pub fn read_meta(dir: &Path) -> Result<serde_json::Value> {
    let path = dir.join("meta.json");
    let text = std::fs::read_to_string(&path).with_context(|| {
        format!(
            "{} has no meta.json: is it a directory `harness repair-data` wrote (and finished)?",
            dir.display()
        )
    })?;
    let meta: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{} is not valid JSON", path.display()))?;
    if meta["format"] != DATA_FORMAT {
        bail!(
            "{}: format {} is not `{DATA_FORMAT}` (write the data with `harness repair-data`)",
            path.display(),
            meta["format"]
        );
    }
    Ok(meta)
}

/// The ids of the data's corruptions named in `only` (their `spec` in meta.json, e.g. `paper:4`, `d435`);
/// every id when `only` is empty. An unknown name is an error listing the data's corruptions.
pub fn corruption_ids(meta: &serde_json::Value, only: &[String]) -> Result<Vec<i32>> {
    let pool: Vec<(i32, String)> = meta["corruptions"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|c| Some((c["id"].as_i64()? as i32, c["spec"].as_str()?.to_string())))
                .collect()
        })
        .unwrap_or_default();
    if only.is_empty() {
        return Ok(pool.iter().map(|(id, _)| *id).collect());
    }
    only.iter()
        .map(|name| {
            pool.iter()
                .find(|(_, s)| s == name.trim())
                .map(|(id, _)| *id)
                .ok_or_else(|| {
                    anyhow!(
                        "the data has no corruption `{name}` (its corruptions: {})",
                        pool.iter()
                            .map(|(_, s)| s.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    )
                })
        })
        .collect()
}

/// Loads a split: every `stride`-th view (1: all), of each view the corruptions whose id is in `keep` (a
/// view with none left is skipped), their inputs pre-filled on all cores.
pub fn load_split(dir: &Path, split: &str, stride: usize, keep: &[i32]) -> Result<Split> {
    let meta = read_meta(dir)?;
    let files = shards(dir, split)?;
    if files.is_empty() {
        bail!(
            "{} has no {split} shards ({split}-00000.safetensors …): write more episodes per task, or lower \
             --val-every (harness repair-data)",
            dir.display()
        );
    }
    let (mut width, mut height) = (0, 0);
    // (RGB, clean depth, each corruption's depth) of every view kept, pre-filled below on all cores.
    type Raw = (Vec<u8>, Vec<f32>, Vec<Vec<f32>>);
    let mut raw_views: Vec<Raw> = Vec::new();
    let mut index = 0usize;
    for f in &files {
        let bytes = std::fs::read(f).with_context(|| format!("cannot read {}", f.display()))?;
        let what = format!("{}", f.display());
        let raw = RawFile::parse(&bytes, &what)?;
        let get = |name: &str, dtype: &str| {
            let t = raw
                .tensors
                .get(name)
                .ok_or_else(|| anyhow!("{what} has no tensor `{name}`"))?;
            if t.dtype != dtype {
                bail!("{what}: tensor `{name}` is {}, want {dtype}", t.dtype);
            }
            Ok(t)
        };
        let (rgb, truth, corrupted) = (get("rgb", "U8")?, get("depth", "F32")?, get("corrupted", "F32")?);
        let ids: Vec<i32> = get("corruption", "I32")?
            .bytes
            .chunks_exact(4)
            .map(|b| i32::from_le_bytes(b.try_into().unwrap()))
            .collect();
        let [n, h, w] = truth.shape[..] else {
            bail!("{what}: `depth` is not [N, H, W]")
        };
        let c = corrupted.shape.get(1).copied().unwrap_or(0);
        if rgb.shape != [n, h, w, 3] || corrupted.shape != [n, c, h, w] {
            bail!(
                "{what}: `rgb` {:?} or `corrupted` {:?} does not match `depth` {:?}",
                rgb.shape,
                corrupted.shape,
                truth.shape
            );
        }
        (width, height) = (w, h);
        let (truth, corrupted) = (truth.f32s(), corrupted.f32s());
        if ids.len() != n * c {
            bail!(
                "{what}: `corruption` has {} ids for {n} views of {c} corruptions",
                ids.len()
            );
        }
        for v in 0..n {
            let kept: Vec<usize> = (0..c).filter(|&k| keep.contains(&ids[v * c + k])).collect();
            if index.is_multiple_of(stride) && !kept.is_empty() {
                let hw = h * w;
                raw_views.push((
                    rgb.bytes[v * 3 * hw..(v + 1) * 3 * hw].to_vec(),
                    truth[v * hw..(v + 1) * hw].to_vec(),
                    kept.iter()
                        .map(|&k| corrupted[(v * c + k) * hw..(v * c + k + 1) * hw].to_vec())
                        .collect(),
                ));
            }
            index += 1;
        }
    }
    let views = raw_views
        .into_par_iter()
        .map(|(rgb, truth, corrupted)| {
            let inputs = corrupted
                .iter()
                .map(|d| input_of(d, &rgb, width, height))
                .collect();
            View { rgb, truth, inputs }
        })
        .collect();
    Ok(Split {
        width,
        height,
        views,
        meta,
    })
}

/// The network's input for one corrupted depth image (invalid = no positive finite depth, as a run sees it).
pub fn input_of(corrupted: &[f32], rgb: &[u8], width: usize, height: usize) -> Input {
    let invalid: Vec<bool> = corrupted.iter().map(|&z| !(z > 0.0 && z.is_finite())).collect();
    let (prefill, valid) = prefill(&RepairInput {
        width,
        height,
        depth: corrupted,
        rgb,
        invalid: &invalid,
    });
    Input {
        prefill,
        valid: valid.iter().map(|&v| v as u8).collect(),
    }
}
