//! `harness snapshot`: a task's camera views at the start of an episode, as PNGs.

use anyhow::Result;
use clap::Args;
use harness::config::find_task;
use harness::observe::ALL_CAMERAS;
use scenes::RenderSettings;
use std::path::PathBuf;

#[derive(Args)]
pub struct SnapshotArgs {
    #[arg(long)]
    pub task: String,
    /// Cameras to write (default: all six).
    #[arg(long, value_delimiter = ',', default_values_t = ALL_CAMERAS.iter().map(|s| s.to_string()).collect::<Vec<_>>())]
    pub cameras: Vec<String>,
    #[arg(long, default_value_t = 256)]
    pub image_size: usize,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[arg(long, default_value_t = 0)]
    pub episode: u64,
    #[arg(long)]
    pub variation: Option<u32>,
    /// Output directory (default: results/snapshots/<task>).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub fn run(a: SnapshotArgs) -> Result<()> {
    let spec = find_task(&a.task)?;
    let mut config = harness::config::run_config(spec.name, "noop")?;
    config.cameras = a.cameras.clone();
    config.render = RenderSettings {
        width: a.image_size,
        height: a.image_size,
        ..RenderSettings::default()
    };
    config.seed = a.seed;
    config.variation = a.variation;
    config.validate()?;
    let out = a
        .out
        .unwrap_or_else(|| PathBuf::from("results/snapshots").join(spec.name));
    let files = harness::snapshot::snapshot(spec, &config, a.episode, &out)?;
    println!("{}: {} images in {}", spec.name, files.len(), out.display());
    Ok(())
}
