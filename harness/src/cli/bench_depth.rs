//! `harness bench-depth`: per-view cost of each depth-corruption model, preset and repair method.

use anyhow::Result;
use clap::Args;
use harness::config::{find_task, make_config, SimArgs};

#[derive(Args)]
pub struct BenchDepthArgs {
    #[arg(long, default_value = "lift_ball")]
    pub task: String,
    /// Expert episodes whose views are timed.
    #[arg(long, default_value_t = 2)]
    pub episodes: u64,
    #[arg(long, default_value_t = 5)]
    pub reps: usize,
    /// Corruption of the views the repairs are timed on.
    #[arg(long, default_value = "paper")]
    pub depth_corruption: String,
    /// Repair methods timed (comma-separated; `learned:PATH` for a weights file).
    #[arg(long = "repair", value_delimiter = ',', default_values_t = ["none", "nearest", "ipbasic", "rgb", "learned"].map(String::from))]
    pub repairs: Vec<String>,
    #[command(flatten)]
    pub sim: SimArgs,
}

pub fn run(a: BenchDepthArgs) -> Result<()> {
    let spec = find_task(&a.task)?;
    let corruption = harness::corruption::parse_for_run(
        &a.depth_corruption,
        &a.sim.cameras,
        a.sim.image_size,
        a.sim.image_size,
    )?;
    let repairs = a
        .repairs
        .iter()
        .map(|r| harness::corruption::repair_for_run(r))
        .collect::<Result<Vec<_>>>()?;
    let config = make_config(spec.name, "oracle", 0, None, &a.sim)?;
    harness::depth_bench::run_depth_bench(
        spec,
        &config,
        a.episodes.max(1),
        a.reps.max(1),
        &corruption,
        &repairs,
    )?
    .print();
    Ok(())
}
