//! `harness sweep`: success against depth corruption × repair, one run directory per grid cell.

use super::{stopped, worker_processes, ExternalPolicyArgs, WorkerMode};
use anyhow::{bail, Result};
use clap::Args;
use harness::config::{default_label, find_tasks, make_config, SimArgs};
use harness::policies::policy_factory;
use harness::records::DirLock;
use std::path::PathBuf;

#[derive(Args)]
pub struct SweepArgs {
    /// Task name, several comma-separated, or `all`.
    #[arg(long)]
    pub task: String,
    /// A camera policy (as `run --policy`; the oracle and noop see no cameras).
    #[arg(long)]
    pub policy: String,
    #[command(flatten)]
    pub ext: ExternalPolicyArgs,
    /// Corruption specs, comma-separated (a spec with commas of its own in braces:
    /// `none,paper,{holes:0.1,blocks:4}`); repeatable. Or use --severity.
    #[arg(long)]
    pub depth_corruption: Vec<String>,
    /// A ladder of specs: holes (rates 0, 0.1, 0.2, 0.3), blocks (0, 4, 8, 12 blocks of 28-60 px), paper
    /// (0, 1, 2, 3 × the paper preset); levels of your own as e.g. holes:0,0.05,0.1.
    #[arg(long)]
    pub severity: Option<String>,
    /// Repair methods, comma-separated (none, nearest, ipbasic, rgb, learned, learned:PATH).
    #[arg(long, value_delimiter = ',', default_value = "none")]
    pub depth_repair: Vec<String>,
    /// Episodes per task and cell.
    #[arg(long, default_value_t = 10)]
    pub episodes: u64,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[arg(long)]
    pub workers: Option<usize>,
    /// Workers as threads or processes (auto: processes on several workers, threads with --record).
    #[arg(long, value_enum, default_value_t = WorkerMode::Auto)]
    pub worker_mode: WorkerMode,
    /// The sweep's directory: DIR/<cell>/<task>/ run directories and DIR/robustness.{md,csv,json,png,svg}.
    #[arg(long)]
    pub out: PathBuf,
    /// Row label before the depth part (default: the policy name).
    #[arg(long)]
    pub label: Option<String>,
    #[arg(long)]
    pub no_progress: bool,
    #[command(flatten)]
    pub sim: SimArgs,
}

pub fn run(a: SweepArgs) -> Result<()> {
    use harness::sweep::{run_sweep, split_specs, Ladder, SweepRequest};
    if a.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let specs = find_tasks(&a.task)?;
    let ladder = match (&a.severity, a.depth_corruption.is_empty()) {
        (Some(s), true) => Ladder::severity(s)?,
        (None, false) => Ladder::specs(&split_specs(&a.depth_corruption)?),
        (Some(_), false) => bail!("give --severity or --depth-corruption, not both"),
        (None, true) => {
            bail!("a sweep needs --severity (holes, blocks, paper) or --depth-corruption SPEC1,SPEC2,...")
        }
    };
    // Specs and repairs are checked before the policy loads or anything is written.
    for (_, s) in &ladder.levels {
        harness::corruption::parse_for_run(s, &a.sim.cameras, a.sim.image_size, a.sim.image_size)?;
    }
    for r in &a.depth_repair {
        harness::corruption::repair_for_run(r)?;
    }
    let mut base = make_config(specs[0].name, &a.policy, a.seed, None, &a.sim)?;
    base.policy_args = a.ext.policy_args.clone();
    base.policy_timeout_s = a.ext.policy_timeout;
    DirLock::check_free(&a.out)?;
    if policy::make_builtin(&a.policy).is_some_and(|p| !p.needs().cameras) {
        eprintln!("harness: note: policy {} sees no cameras, so every cell of this sweep measures the same thing (use a camera policy such as python:policy/examples/lift_ball_pointcloud.py)", a.policy);
    }
    let pspec = a.ext.spec(&a.policy)?;
    let make_policy = policy_factory(&pspec)?;
    let servers = adapters::servers(&a.policy)
        .map_err(anyhow::Error::msg)?
        .map_or(1, |s| s.len());
    let workers = a
        .workers
        .unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1))
        .max(1);
    let label = a
        .label
        .clone()
        .unwrap_or_else(|| default_label(&a.policy, a.sim.grasp, "none", "none"));
    let extra = serde_json::json!({ "episodes": a.episodes, "workers": workers });
    let out = a.out.clone();
    let processes = worker_processes(a.worker_mode, workers, false, &a.ext.python_path)?;
    let rep = match run_sweep(SweepRequest {
        processes,
        tasks: specs,
        base,
        make_policy,
        servers,
        ladder,
        repairs: a.depth_repair.clone(),
        episodes: a.episodes,
        workers,
        out: a.out,
        progress: !a.no_progress,
        label,
        extra,
    }) {
        Ok(rep) => rep,
        Err(e) => return Err(stopped(e, "sweep", &out)),
    };
    print!("{}", harness::sweep::to_markdown(&rep));
    eprintln!(
        "wrote robustness.md, .csv, .json, .png, .svg to {}",
        out.display()
    );
    Ok(())
}
