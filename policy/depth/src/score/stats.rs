//! Error sums by region, per method and camera, and what the corruption did to each camera's views.

use contract::CameraObservation;
use serde::Serialize;

/// Scored regions, in column order of the CSV.
pub const REGIONS: [&str; 5] = ["all", "miss", "obs", "hole", "removed"];
pub(super) const ALL: usize = 0;
pub(super) const MISS: usize = 1;
pub(super) const OBS: usize = 2;
const HOLE: usize = 3;
const REMOVED: usize = 4;

/// Absolute-error thresholds of the "within" columns, metres (δ < 1.25 saturates at tabletop range).
pub const WITHIN_M: [f64; 3] = [0.005, 0.010, 0.020];

/// Error sums over one region.
#[derive(Clone, Debug, Default, Serialize)]
pub struct RegionStats {
    pub pixels: u64,
    pub sum_abs: f64,
    pub sum_sq: f64,
    pub sum_rel: f64,
    pub within: [u64; 3],
}

impl RegionStats {
    fn add(&mut self, err: f64, truth: f64) {
        self.pixels += 1;
        self.sum_abs += err;
        self.sum_sq += err * err;
        self.sum_rel += err / truth;
        for (w, t) in self.within.iter_mut().zip(WITHIN_M) {
            *w += (err <= t) as u64;
        }
    }
    pub fn merge(&mut self, o: &RegionStats) {
        self.pixels += o.pixels;
        self.sum_abs += o.sum_abs;
        self.sum_sq += o.sum_sq;
        self.sum_rel += o.sum_rel;
        for (a, b) in self.within.iter_mut().zip(o.within) {
            *a += b;
        }
    }
    fn per_pixel(&self, x: f64) -> Option<f64> {
        (self.pixels > 0).then(|| x / self.pixels as f64)
    }
    pub fn mae(&self) -> Option<f64> {
        self.per_pixel(self.sum_abs)
    }
    pub fn rmse(&self) -> Option<f64> {
        self.per_pixel(self.sum_sq).map(f64::sqrt)
    }
    pub fn absrel(&self) -> Option<f64> {
        self.per_pixel(self.sum_rel)
    }
    /// Percentage of pixels within `WITHIN_M[k]`.
    pub fn within_pct(&self, k: usize) -> Option<f64> {
        self.per_pixel(100.0 * self.within[k] as f64)
    }
}

/// One method on one camera (or pooled).
#[derive(Clone, Debug, Default, Serialize)]
pub struct MethodStats {
    pub regions: [RegionStats; 5],
    /// Thread CPU time spent repairing.
    pub cpu_seconds: f64,
    pub views: u64,
}

impl MethodStats {
    pub fn merge(&mut self, o: &MethodStats) {
        for (a, b) in self.regions.iter_mut().zip(&o.regions) {
            a.merge(b);
        }
        self.cpu_seconds += o.cpu_seconds;
        self.views += o.views;
    }
    pub fn ms_per_view(&self) -> Option<f64> {
        (self.views > 0).then(|| 1000.0 * self.cpu_seconds / self.views as f64)
    }
}

/// Scores one repaired view against the clean one.
pub fn score_view(clean: &[f32], corrupted: &CameraObservation, repaired: &[f32], stats: &mut MethodStats) {
    let block = corrupted.mask("block");
    let hole = corrupted.mask("hole");
    for i in 0..clean.len() {
        let truth = clean[i] as f64;
        if truth.is_nan() || truth <= 0.0 {
            continue;
        }
        let err = (repaired[i] as f64 - truth).abs();
        let in_block = block.is_some_and(|m| m[i]);
        stats.regions[ALL].add(err, truth);
        if in_block {
            stats.regions[MISS].add(err, truth);
        }
        if corrupted.depth[i] > 0.0 {
            stats.regions[OBS].add(err, truth);
        } else {
            stats.regions[REMOVED].add(err, truth);
        }
        if hole.is_some_and(|m| m[i]) && !in_block {
            stats.regions[HOLE].add(err, truth);
        }
    }
}

/// What the corruption did to one camera's views.
#[derive(Clone, Debug, Default, Serialize)]
pub struct CameraTruth {
    pub views: u64,
    pub pixels: u64,
    /// Pixels with a true surface, and the sum of their true depth.
    pub surface_pixels: u64,
    pub depth_sum: f64,
    /// Pixels per mask name.
    pub mask_pixels: std::collections::BTreeMap<String, u64>,
    pub removed_pixels: u64,
}

impl CameraTruth {
    pub fn merge(&mut self, o: &CameraTruth) {
        self.views += o.views;
        self.pixels += o.pixels;
        self.surface_pixels += o.surface_pixels;
        self.depth_sum += o.depth_sum;
        for (k, v) in &o.mask_pixels {
            *self.mask_pixels.entry(k.clone()).or_insert(0) += v;
        }
        self.removed_pixels += o.removed_pixels;
    }
    pub fn mean_depth(&self) -> f64 {
        self.depth_sum / self.surface_pixels.max(1) as f64
    }
    pub fn share(&self, n: u64) -> f64 {
        100.0 * n as f64 / self.pixels.max(1) as f64
    }
}
