//! `harness run`: episodes of a task (or all tasks) against a policy, into a run directory.

use super::{recorder_factory, stopped, worker_processes, ExternalPolicyArgs, RecordArgs, WorkerMode};
use anyhow::{bail, Result};
use clap::Args;
use harness::config::{default_label, find_tasks, make_config, SimArgs};
use harness::policies::policy_factory;
use harness::records::{DirLock, RunAllSummary, Shard};
use harness::runner::{self, RunRequest};
use std::path::PathBuf;

#[derive(Args)]
pub struct RunArgs {
    /// Task name (see `harness list`), several comma-separated, or `all`.
    #[arg(long)]
    pub task: String,
    #[arg(long, default_value_t = 100)]
    pub episodes: u64,
    /// Policy: oracle (the task expert), noop, perception (the task expert on what the cameras show:
    /// estimated from segmented depth, never from simulator state; renders segmentation), learned (the
    /// committed keypose network, docs/learned-policy.md), learned:PATH.safetensors (a network
    /// `harness train-policy` wrote), python:PATH.py:ClassName, python:module.path:ClassName,
    /// ws://HOST:PORT (an openpi-protocol policy server), or ws://HOST1:PORT,ws://HOST2:PORT (several servers
    /// of one policy: worker w uses server w mod S; a lost server's episodes are run again on another).
    #[arg(long, default_value = "oracle")]
    pub policy: String,
    #[command(flatten)]
    pub ext: ExternalPolicyArgs,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Fixed variation for every episode (default: drawn per episode from its seed).
    #[arg(long)]
    pub variation: Option<u32>,
    /// Workers (default: number of cores).
    #[arg(long)]
    pub workers: Option<usize>,
    /// Workers as threads or processes (auto: processes on several workers, threads with --record).
    #[arg(long, value_enum, default_value_t = WorkerMode::Auto)]
    pub worker_mode: WorkerMode,
    /// Output directory (default: results/runs/<task>-<policy>-seed<S>[-shard<K>of<N>]).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Run only shard K of N (counted from 1): the episodes i with i mod N = K − 1, into a directory of its
    /// own; `harness merge` joins the N directories.
    #[arg(long, value_parser = Shard::parse)]
    pub shard: Option<Shard>,
    /// Row label in tables (default: the policy name).
    #[arg(long)]
    pub label: Option<String>,
    #[arg(long)]
    pub no_progress: bool,
    /// Depth corruption of what the policy sees: a preset (none, paper, d405, d435, realsense), paper:N (N ×
    /// the paper preset: the sweep's `--severity paper` cell at level N) or a spec such as
    /// "holes:0.05,blocks:4x(20-48px),axial:d405" (docs/depth.md).
    #[arg(long, default_value = "none")]
    pub depth_corruption: String,
    /// Depth repair of each view after the corruption, before the policy sees it: none, nearest, ipbasic, rgb,
    /// learned (the committed network) or learned:PATH (weights from `harness train-repair`) (docs/depth.md);
    /// the point cloud is back-projected from the repair.
    #[arg(long, default_value = "none")]
    pub depth_repair: String,
    #[command(flatten)]
    pub record: RecordArgs,
    /// After the run, write its HTML report to DIR/report (`harness report`: per-task pages, filmstrips of
    /// failed episodes made by replay).
    #[arg(long)]
    pub report: bool,
    #[command(flatten)]
    pub sim: SimArgs,
}

pub fn run(a: RunArgs) -> Result<()> {
    // Validate everything before touching the output directory.
    if a.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let specs = find_tasks(&a.task)?;
    a.ext.check()?;
    // The simulation flags are checked before a policy is loaded or a server is reached.
    make_config(specs[0].name, &a.policy, a.seed, a.variation, &a.sim)?;
    let workers = a
        .workers
        .unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1));
    if workers == 0 {
        bail!("--workers must be at least 1");
    }
    // Before the recording's own checks: a build without the rerun feature still names the worker-mode clash.
    let processes = worker_processes(
        a.worker_mode,
        workers,
        a.record.record.is_some(),
        &a.ext.python_path,
    )?;
    let record = a.record.options()?;
    let repair = harness::corruption::repair_for_run(&a.depth_repair)?;
    let servers = adapters::servers(&a.policy)
        .map_err(anyhow::Error::msg)?
        .map_or(1, |s| s.len());
    let policy_slug: String = a
        .policy
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect();
    let shard_slug = a
        .shard
        .map(|s| format!("-shard{}of{}", s.index, s.count))
        .unwrap_or_default();
    let out = a.out.clone().unwrap_or_else(|| {
        PathBuf::from("results/runs").join(format!(
            "{}-{}-seed{}{shard_slug}",
            a.task.replace(',', "+"),
            policy_slug,
            a.seed
        ))
    });
    let dirs: Vec<PathBuf> = if specs.len() > 1 {
        specs.iter().map(|s| out.join(s.name)).collect()
    } else {
        vec![out.clone()]
    };
    // A directory another run holds is refused before the policy loads (and before anything is written).
    for d in std::iter::once(&out).chain(&dirs) {
        DirLock::check_free(d)?;
    }
    let pspec = a.ext.spec(&a.policy)?;
    let make_policy = policy_factory(&pspec)?;
    if let Some(v) = a.variation {
        for s in &specs {
            if v >= s.variations {
                bail!(
                    "--variation {v} is out of range for {} (it has {} variation(s): 0..{})",
                    s.name,
                    s.variations,
                    s.variations - 1
                );
            }
        }
    }
    let depth_spec = harness::corruption::parse_for_run(
        &a.depth_corruption,
        &a.sim.cameras,
        a.sim.image_size,
        a.sim.image_size,
    )?;
    // Only a built-in policy is asked (an external one may be a server to connect to).
    if !(depth_spec.is_none() && repair == policy::repair::Repair::None)
        && policy::make_builtin(&a.policy).is_some_and(|p| !p.needs().cameras)
    {
        eprintln!("harness: note: policy {} sees no cameras, so --depth-corruption and --depth-repair change nothing it sees (recorded all the same)", a.policy);
    }
    if depth_spec.is_none() && repair != policy::repair::Repair::None {
        eprintln!(
            "harness: note: --depth-repair {} without --depth-corruption fills only the pixels the clean render leaves invalid (no surface within the camera's range)",
            repair.name()
        );
    }
    if servers > 1 && workers < servers {
        eprintln!("harness: note: {workers} worker(s) for {servers} policy servers: only the first {workers} are used until one is lost (--workers {servers} uses them all)");
    }
    // One owner per directory: the combined summary's directory and every task's, all taken before any runs.
    let top_lock = if specs.len() > 1 {
        Some(DirLock::acquire(&out)?)
    } else {
        None
    };
    let mut locks = dirs
        .iter()
        .map(|d| DirLock::acquire(d).map(Some))
        .collect::<Result<Vec<_>>>()?;
    let mut summaries = Vec::new();
    for (k, spec) in specs.iter().enumerate() {
        let mut config = make_config(spec.name, &a.policy, a.seed, a.variation, &a.sim)?;
        config.policy_args = a.ext.policy_args.clone();
        config.policy_timeout_s = a.ext.policy_timeout;
        config.depth_corruption = depth_spec.text.clone();
        config.depth_repair = repair.name().to_string();
        config.shard = a.shard;
        let extra = serde_json::json!({ "episodes": a.episodes, "workers": workers, "depth_corruption_expanded": depth_spec.canonical() });
        let label = a
            .label
            .clone()
            .unwrap_or_else(|| default_label(&a.policy, a.sim.grasp, &depth_spec.text, &repair.name()));
        let (make_policy, dir, lock) = (make_policy.clone(), dirs[k].clone(), locks[k].take());
        let observe = record.clone().map(recorder_factory);
        let processes = processes.clone();
        let res = runner::run(RunRequest {
            spec,
            config,
            make_policy,
            episodes: a.episodes,
            workers,
            out: dir,
            lock,
            servers,
            progress: !a.no_progress,
            label,
            extra,
            observe,
            processes,
        })
        .map_err(|e| stopped(e, "run", &out))?;
        let w = &res.summary.wilson95;
        let shard = a
            .shard
            .map(|s| format!(" (shard {s} of episodes 0..{})", a.episodes))
            .unwrap_or_default();
        println!(
            "{}{shard}: {}/{} successes ({:.1}%, Wilson 95% [{:.1}, {:.1}]) with {}; {} run now, {} resumed; results in {}",
            spec.name,
            res.summary.successes,
            res.summary.episodes,
            100.0 * res.summary.success_rate,
            100.0 * w[0],
            100.0 * w[1],
            a.policy,
            res.newly_run,
            res.resumed,
            res.out.display()
        );
        summaries.push(res.summary);
    }
    if let Some(_held) = top_lock {
        let all = RunAllSummary {
            policy: a.policy.clone(),
            label: a
                .label
                .clone()
                .unwrap_or_else(|| default_label(&a.policy, a.sim.grasp, &depth_spec.text, &repair.name())),
            tasks: summaries,
        };
        std::fs::write(out.join("summary.json"), serde_json::to_string_pretty(&all)?)?;
        println!(
            "per-task summaries combined in {}",
            out.join("summary.json").display()
        );
    }
    let report_dir = out.join("report");
    if a.report {
        let stats = harness::report::write_report(
            std::slice::from_ref(&out),
            &harness::report::ReportOptions::new(report_dir.clone()),
            &mut |_| {},
        )?;
        println!("{}", super::report::describe(&report_dir, &stats));
    } else {
        println!(
            "report: harness report {} --out {} (or run with --report)",
            out.display(),
            report_dir.display()
        );
    }
    Ok(())
}
