//! `harness bench`: per-episode time split by stage, and the overhead against bare MuJoCo calls.

use super::{recorder_factory, RecordArgs};
use anyhow::Result;
use clap::Args;
use harness::config::{find_task, make_config, SimArgs};
use std::path::PathBuf;

#[derive(Args)]
pub struct BenchArgs {
    #[arg(long, default_value = "lift_ball")]
    pub task: String,
    #[arg(long, default_value_t = 10)]
    pub episodes: usize,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Also run every episode with a Rerun recording written to DIR (needs `--features rerun`) and report
    /// the recording's cost against the same episode unrecorded.
    #[arg(long, value_name = "DIR")]
    pub record: Option<PathBuf>,
    /// Depth corruption of the views (see `run --depth-corruption`); recorded with its clean depth and masks.
    #[arg(long, default_value = "none")]
    pub depth_corruption: String,
    #[command(flatten)]
    pub sim: SimArgs,
}

pub fn run(a: BenchArgs) -> Result<()> {
    let spec = find_task(&a.task)?;
    let mut config = make_config(spec.name, "oracle", a.seed, None, &a.sim)?;
    config.depth_corruption = harness::corruption::parse_for_run(
        &a.depth_corruption,
        &a.sim.cameras,
        a.sim.image_size,
        a.sim.image_size,
    )?
    .text;
    let record = RecordArgs {
        record: a.record.clone(),
        record_episodes: None,
    }
    .options()?;
    let observe = record.map(recorder_factory);
    let mut rep = harness::bench::run_bench(spec, &config, a.episodes.max(1), observe)?;
    if let (Some(cost), Some(dir)) = (&mut rep.recording, &a.record) {
        for e in 0..rep.episodes as u64 {
            if let Ok(m) = std::fs::metadata(harness::recording::episode_path(dir, spec.name, e)) {
                cost.files += 1;
                cost.bytes += m.len();
            }
        }
    }
    rep.print(spec.name);
    Ok(())
}
