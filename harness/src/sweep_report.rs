//! The data of a sweep's report (`robustness.json`): one result per task and cell, the means over tasks.
//! Apart from `sweep`, which makes it, so that the plot (`sweep_plot`) and the sweep both depend on it and
//! not on each other.

use serde::Serialize;

/// One task in one cell.
#[derive(Clone, Debug, Serialize)]
pub struct CellResult {
    pub task: String,
    pub task_abbr: String,
    pub cell: String,
    pub depth_corruption: String,
    pub severity: f64,
    pub depth_repair: String,
    pub episodes: u64,
    pub successes: u64,
    pub success_rate: f64,
    pub wilson95: [f64; 2],
    /// Mean absolute error (m) of the depth the policy saw against the clean render, pixels pooled over the
    /// cell's views: all surface pixels, those the corruption left missing, those it left observed.
    pub mae_all_m: Option<f64>,
    pub mae_miss_m: Option<f64>,
    pub mae_obs_m: Option<f64>,
    /// Share of the surface pixels the corruption removed.
    pub missing_share: Option<f64>,
    pub views: u64,
    /// The run directory.
    pub dir: String,
}

/// The mean over tasks of one cell (tasks weighted equally).
#[derive(Clone, Debug, Serialize)]
pub struct MeanResult {
    pub depth_corruption: String,
    pub severity: f64,
    pub depth_repair: String,
    pub tasks: usize,
    pub mean_success_rate: f64,
    pub mean_mae_all_m: Option<f64>,
}

#[derive(Clone, Debug, Serialize)]
pub struct SweepReport {
    pub policy: String,
    pub label: String,
    pub seed: u64,
    pub episodes: u64,
    pub severity_axis: String,
    pub depth_corruptions: Vec<(f64, String)>,
    pub depth_repairs: Vec<String>,
    pub cells: Vec<CellResult>,
    pub mean_over_tasks: Vec<MeanResult>,
}
