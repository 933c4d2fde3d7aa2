//! `harness repair-data`: training data for a learned depth repair (clean and corrupted depth of expert
//! episodes, every camera, at and between keyposes) as safetensors shards.

use anyhow::{bail, Result};
use clap::Args;
use harness::config::{find_tasks, make_config, parse_grasp, SimArgs};
use harness::observe::ALL_CAMERAS;
use harness::repair_data::{self, RepairDataRequest, SPLITS};
use std::path::PathBuf;

#[derive(Args)]
pub struct RepairDataArgs {
    /// Task name, several comma-separated, or `all` (the 13 tasks in the paper's order).
    #[arg(long)]
    pub task: String,
    /// Expert episodes per task (indices 0..N; each episode's views are kept whether the expert succeeds or
    /// not).
    #[arg(long, default_value_t = 4)]
    pub episodes: u64,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The directory the data goes to: new (or empty), or one this command wrote with the same options
    /// (resumed).
    #[arg(long)]
    pub out: PathBuf,
    /// Cameras rendered (comma-separated; default: all six).
    #[arg(long, value_delimiter = ',', default_values_t = ALL_CAMERAS.iter().map(|s| s.to_string()).collect::<Vec<_>>())]
    pub cameras: Vec<String>,
    /// Image width and height in pixels.
    #[arg(long, default_value_t = 256)]
    pub image_size: usize,
    /// Views at K evenly spaced control ticks of each keypose's motion, besides the keypose observations
    /// and the end state (0: keyposes and the end only).
    #[arg(long, default_value_t = 2)]
    pub views_between: u32,
    /// Severities k of the paper preset in the corruption pool, each the corruption `paper:k` (holes 0.01·k,
    /// round(5·k) blocks of 28-60 px); `none` for none.
    #[arg(long, value_delimiter = ',', default_values_t = ["0.5", "1", "2", "4"].map(String::from))]
    pub severities: Vec<String>,
    /// Sensor presets in the corruption pool: d405, d435, realsense (a D405 on the wrists, D435s
    /// elsewhere); `none` for none.
    #[arg(long, value_delimiter = ',', default_values_t = ["d405", "d435", "realsense"].map(String::from))]
    pub sensors: Vec<String>,
    /// A further corruption spec in the pool (repeatable), e.g. "holes:0.05,blocks:4x(20-48px),axial:d405"
    /// (docs/depth.md).
    #[arg(long = "corruption")]
    pub corruptions: Vec<String>,
    /// Corruptions drawn per view, distinct, uniformly from the pool (C: the `corrupted` and `mask` tensors
    /// are [N, C, H, W]).
    #[arg(long, default_value_t = 2)]
    pub corruptions_per_view: usize,
    /// Splits by episode index i: val when i mod M = M-2, test when i mod M = M-1, train otherwise (0: all
    /// train).
    #[arg(long, default_value_t = 10)]
    pub val_every: u64,
    /// Views per shard (default: as many as fit in 100 MB, at most 500).
    #[arg(long)]
    pub shard_views: Option<usize>,
    /// Worker threads (default: number of cores); the data is the same for any count.
    #[arg(long)]
    pub workers: Option<usize>,
    #[arg(long)]
    pub no_progress: bool,
    /// Render shadows (slow on software GL).
    #[arg(long)]
    pub shadows: bool,
    #[arg(long)]
    pub reflections: bool,
    /// 4× multisampling.
    #[arg(long)]
    pub multisample: bool,
    /// How closed grippers hold objects: `physical` or `rlbench` (see `run --grasp`).
    #[arg(long, default_value = "physical", value_parser = parse_grasp)]
    pub grasp: robot::GraspMode,
    /// Maximum keyposes per episode.
    #[arg(long, default_value_t = 25)]
    pub max_keyposes: u32,
}

/// A list option where `none` means empty.
fn list(v: &[String]) -> Vec<String> {
    let v: Vec<String> = v.iter().map(|s| s.trim().to_string()).collect();
    if v.len() == 1 && (v[0] == "none" || v[0].is_empty()) {
        Vec::new()
    } else {
        v
    }
}

pub fn run(a: RepairDataArgs) -> Result<()> {
    let specs = find_tasks(&a.task)?;
    let workers = a
        .workers
        .unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1));
    if workers == 0 {
        bail!("--workers must be at least 1");
    }
    let sim = SimArgs {
        cameras: a.cameras.clone(),
        image_size: a.image_size,
        shadows: a.shadows,
        reflections: a.reflections,
        multisample: a.multisample,
        segmentation: false,
        grasp: a.grasp,
        ik_half_turn: false,
        max_keyposes: a.max_keyposes,
    };
    let mut base = make_config(specs[0].name, "oracle", a.seed, None, &sim)?;
    let pool = repair_data::corruption_pool(
        &list(&a.severities),
        &list(&a.sensors),
        &a.corruptions,
        &base.cameras,
        a.image_size,
    )?;
    let config = repair_data::make_config(
        &specs,
        a.episodes,
        &mut base,
        a.views_between,
        pool,
        a.corruptions_per_view,
        a.val_every,
        a.shard_views,
    )?;
    let out = a.out.clone();
    let r = repair_data::repair_data(RepairDataRequest {
        tasks: specs,
        base,
        config,
        out: out.clone(),
        workers,
        progress: !a.no_progress,
        command: std::env::args().collect(),
    })?;
    let total: u64 = r.views.iter().sum();
    let per_split = SPLITS
        .iter()
        .zip(r.views)
        .map(|(s, n)| format!("{s} {n}"))
        .collect::<Vec<_>>()
        .join(", ");
    if r.ran == 0 {
        println!(
            "repair-data: nothing to run: {total} views ({per_split}) in {} shards already in {}",
            r.shards,
            out.display()
        );
    } else {
        println!(
            "repair-data: {total} views ({per_split}) in {} shards, {:.2} GB, in {}; {} episodes run now, {} resumed; {} views in {:.1} s ({:.1} views/s)",
            r.shards,
            r.bytes as f64 / 1e9,
            out.display(),
            r.ran,
            r.resumed,
            r.new_views,
            r.wall_s,
            r.new_views as f64 / r.wall_s.max(1e-9)
        );
    }
    Ok(())
}
