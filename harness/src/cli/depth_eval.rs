//! `harness depth-eval`: the depth-repair error table on expert episodes with corrupted depth.

use anyhow::{bail, Context, Result};
use clap::Args;
use harness::config::{find_tasks, make_config, SimArgs};
use std::path::PathBuf;

#[derive(Args)]
pub struct DepthEvalArgs {
    /// Task name, several comma-separated, or `all` (the 13 tasks; the tasks are pooled into one table).
    #[arg(long)]
    pub task: String,
    /// Expert episodes per task.
    #[arg(long, default_value_t = 10)]
    pub episodes: u64,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Corruption spec or preset (see `run --depth-corruption`).
    #[arg(long, default_value = "paper")]
    pub depth_corruption: String,
    /// Repair methods to score (comma-separated; `learned` is the committed model, `learned:PATH` a weights
    /// file).
    #[arg(long, value_delimiter = ',', default_values_t = ["none", "nearest", "ipbasic", "rgb", "learned"].map(String::from))]
    pub repair: Vec<String>,
    /// Where depth_eval.{md,tex,csv,json} go (default: results/depth-eval/<task>-seed<S>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[command(flatten)]
    pub sim: SimArgs,
}

pub fn run(a: DepthEvalArgs) -> Result<()> {
    let specs = find_tasks(&a.task)?;
    if a.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let corruption = harness::corruption::parse_for_run(
        &a.depth_corruption,
        &a.sim.cameras,
        a.sim.image_size,
        a.sim.image_size,
    )?;
    let repairs = a
        .repair
        .iter()
        .map(|r| policy::repair::parse(r).map_err(anyhow::Error::msg))
        .collect::<Result<Vec<_>>>()?;
    let config = make_config(specs[0].name, "oracle", a.seed, None, &a.sim)?;
    let out = a.out.unwrap_or_else(|| {
        PathBuf::from("results/depth-eval").join(format!("{}-seed{}", a.task.replace(',', "+"), a.seed))
    });
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    let rep = harness::depth_eval::run_depth_eval(harness::depth_eval::DepthEvalRequest {
        specs,
        config,
        corruption,
        repairs,
        episodes: a.episodes,
    })?;
    let md = harness::depth_eval::write_report(&rep, &out)?;
    print!("{md}");
    eprintln!("wrote depth_eval.md, .tex, .csv, .json to {}", out.display());
    Ok(())
}
