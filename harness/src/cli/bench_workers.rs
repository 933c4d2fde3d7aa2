//! `harness bench-workers`: wall time of the same episodes on 1 worker, N threads and N processes.

use anyhow::{bail, Result};
use clap::Args;
use harness::config::{find_task, make_config, SimArgs};
use harness::policies::policy_factory;
use harness::runner::{self, RunRequest};

#[derive(Args)]
pub struct BenchWorkersArgs {
    #[arg(long, default_value = "lift_ball")]
    pub task: String,
    #[arg(long, default_value = "perception")]
    pub policy: String,
    #[arg(long, default_value_t = 20)]
    pub episodes: u64,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Workers of the parallel runs (default: number of cores).
    #[arg(long)]
    pub workers: Option<usize>,
    #[command(flatten)]
    pub sim: SimArgs,
}

/// Runs the same episodes three times into fresh temporary run directories (removed afterwards): 1 worker,
/// N worker threads, N worker processes. Checks the three agree on every outcome.
pub fn run(a: BenchWorkersArgs) -> Result<()> {
    let spec = find_task(&a.task)?;
    let workers = a
        .workers
        .unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1))
        .max(2);
    let config = make_config(spec.name, &a.policy, a.seed, None, &a.sim)?;
    let make_policy = policy_factory(&harness::worker_process::policy_spec(&config))?;
    let tmp = std::env::temp_dir().join(format!("harness-bench-workers-{}", std::process::id()));
    let mut rows = Vec::new();
    for (name, n, processes) in [
        ("1 worker", 1, false),
        ("threads", workers, false),
        ("processes", workers, true),
    ] {
        let out = tmp.join(name.replace(' ', "-"));
        let processes = if processes {
            Some(harness::worker_process::Spawner::current()?)
        } else {
            None
        };
        let t0 = std::time::Instant::now();
        let res = runner::run(RunRequest {
            spec,
            config: config.clone(),
            make_policy: make_policy.clone(),
            episodes: a.episodes,
            workers: n,
            out,
            lock: None,
            servers: 1,
            progress: false,
            label: a.policy.clone(),
            extra: serde_json::Value::Null,
            observe: None,
            processes,
        });
        let wall = t0.elapsed().as_secs_f64();
        let res = res?;
        rows.push((name, n, wall, res.summary.successes));
    }
    let _ = std::fs::remove_dir_all(&tmp);
    println!(
        "bench-workers: {} × {} episodes with {}, {} views of {}²",
        spec.name,
        a.episodes,
        a.policy,
        a.sim.cameras.len(),
        a.sim.image_size
    );
    let base = rows[0].2;
    for (name, n, wall, successes) in &rows {
        println!(
            "  {name:<10} {n} worker(s)  {wall:>8.2} s wall  {:>6.3} s/episode  speed-up {:.2}×  ({successes}/{} successes)",
            wall / a.episodes as f64,
            base / wall,
            a.episodes
        );
    }
    if rows.iter().any(|r| r.3 != rows[0].3) {
        bail!("the three runs disagree on the successes: a worker mode changed an outcome");
    }
    Ok(())
}
