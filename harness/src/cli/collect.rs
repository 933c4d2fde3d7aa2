//! `harness collect`: the expert's successful demonstrations written as a dataset (3DFA zarr or LeRobot).

use anyhow::{bail, Context, Result};
use clap::Args;
use harness::config::{find_tasks, make_config, SimArgs};
use std::path::PathBuf;

#[derive(Args)]
pub struct CollectArgs {
    /// Task name, several comma-separated, or `all`.
    #[arg(long)]
    pub task: String,
    /// Successful demonstrations per task.
    #[arg(long, default_value_t = 10)]
    pub episodes: u64,
    /// Episodes tried per task at most (default: 4 × --episodes).
    #[arg(long)]
    pub max_attempts: Option<u64>,
    /// 3dfa (3DFA's PerAct2 zarr) or lerobot (LeRobot v2.1).
    #[arg(long)]
    pub format: String,
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// LeRobot frames per second (a divisor of the 50 Hz control rate).
    #[arg(long, default_value_t = 10)]
    pub fps: u32,
    /// 3DFA split name: the zarr is <out>/<split>.zarr.
    #[arg(long, default_value = "train")]
    pub split: String,
    #[arg(long)]
    pub no_progress: bool,
    #[command(flatten)]
    pub sim: SimArgs,
}

pub fn run(a: CollectArgs) -> Result<()> {
    let format = harness::dataset::Format::parse(&a.format)
        .with_context(|| format!("--format must be 3dfa or lerobot, not `{}`", a.format))?;
    if a.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let specs = find_tasks(&a.task)?;
    let tasks = specs
        .iter()
        .map(|s| Ok((*s, make_config(s.name, "oracle", a.seed, None, &a.sim)?)))
        .collect::<Result<Vec<_>>>()?;
    let info = harness::dataset::collect(harness::dataset::CollectRequest {
        tasks,
        demos: a.episodes,
        max_attempts: a.max_attempts.unwrap_or(4 * a.episodes),
        format,
        out: a.out.clone(),
        fps: a.fps,
        split: a.split.clone(),
        progress: !a.no_progress,
    })?;
    for t in &info.tasks {
        println!(
            "{}: {} demos of {} tried ({} failed)",
            t.task, t.demos, t.attempts, t.failed
        );
    }
    println!("dataset ({}) in {}", a.format, a.out.display());
    Ok(())
}
