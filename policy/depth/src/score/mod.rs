//! Scoring depth repair against the clean render, in the layout of the MV-Actor paper's Table 4 (MAE over
//! all / miss / obs pixels) plus RMSE, AbsRel and the share of pixels within 5, 10 and 20 mm, per camera and
//! pooled. `Scorer` takes clean views one at a time, corrupts each as a run would (with the seeds it is
//! given), repairs it with every method and accumulates the errors; `DepthEvalReport` is what `harness
//! depth-eval` writes (`report`: Markdown, LaTeX, CSV; JSON through serde). Regions, over pixels with a true
//! surface (clean depth > 0):
//! - `all`: every such pixel;
//! - `miss`: inside the block-missing mask (the paper's "miss");
//! - `obs`: valid in the corrupted input, i.e. outside every removal mask (the paper's "obs");
//! - `hole`: sparse holes outside the blocks; `removed`: every pixel the corruption removed.
//!
//! Pooled numbers pool pixels, not per-view means. A repair keeps observed pixels bit-for-bit (the repair
//! contract), so its error on `obs` is the corruption's own (noise, quantization, flying pixels).

mod report;
mod stats;

pub use report::{cited_rows, Cited, CitedRow, DepthEvalReport, Markup, HEADER};
pub use stats::{score_view, CameraTruth, MethodStats, RegionStats, REGIONS, WITHIN_M};

use crate::bench::timed_process;
use crate::corrupt::{corrupt_view, MaterialTags, Seeds, Spec};
use crate::repair::{Repair, RepairInput};
use anyhow::{bail, Result};
use contract::CameraObservation;

/// Accumulates the scores of every repair method on every camera, one clean view at a time.
pub struct Scorer {
    corruption: Spec,
    repairs: Vec<Repair>,
    cameras: Vec<String>,
    /// [camera]
    pub truth: Vec<CameraTruth>,
    /// [method][camera]
    pub stats: Vec<Vec<MethodStats>>,
}

impl Scorer {
    pub fn new(corruption: Spec, repairs: Vec<Repair>, cameras: Vec<String>) -> Scorer {
        let n = cameras.len();
        Scorer {
            truth: vec![CameraTruth::default(); n],
            stats: vec![vec![MethodStats::default(); n]; repairs.len()],
            corruption,
            repairs,
            cameras,
        }
    }

    /// Corrupts one clean view with its camera's models (streams seeded by `seeds`, as in a run), records
    /// what
    /// the corruption did, repairs it with every method (timed on the process CPU clock: a learned repair runs on a thread of its own) and scores each
    /// repair against the clean depth.
    pub fn add_view(
        &mut self,
        clean: &CameraObservation,
        seeds: &Seeds<'_>,
        tags: &MaterialTags,
    ) -> Result<()> {
        let Some(ci) = self.cameras.iter().position(|c| *c == clean.name) else {
            bail!("unexpected camera {}", clean.name)
        };
        let mut cor = clean.clone();
        corrupt_view(&mut cor, self.corruption.models_for(&clean.name), seeds, tags)?;
        let t = &mut self.truth[ci];
        t.views += 1;
        t.pixels += clean.depth.len() as u64;
        for &z in &clean.depth {
            if z > 0.0 {
                t.surface_pixels += 1;
                t.depth_sum += z as f64;
            }
        }
        for m in &cor.masks {
            *t.mask_pixels.entry(m.name.clone()).or_insert(0) +=
                m.pixels.iter().filter(|&&b| b).count() as u64;
        }
        let invalid: Vec<bool> = cor.depth.iter().map(|&z| z <= 0.0).collect();
        t.removed_pixels += invalid
            .iter()
            .zip(&clean.depth)
            .filter(|(&inv, &z)| inv && z > 0.0)
            .count() as u64;
        let input = RepairInput {
            width: cor.width,
            height: cor.height,
            depth: &cor.depth,
            rgb: &cor.rgb,
            invalid: &invalid,
        };
        for (mi, method) in self.repairs.iter().enumerate() {
            let (repaired, _, cpu) = timed_process(|| method.repair(&input));
            let s = &mut self.stats[mi][ci];
            s.cpu_seconds += cpu;
            s.views += 1;
            score_view(&clean.depth, &cor, &repaired, s);
        }
        Ok(())
    }

    pub fn cameras(&self) -> &[String] {
        &self.cameras
    }

    pub fn method_names(&self) -> Vec<String> {
        self.repairs.iter().map(|r| r.name().to_string()).collect()
    }
}
