//! `harness bench-policy`: per-step cost of the external-policy adapters against a direct call; with
//! --policy, the cost of given policies' `act` per keypose and per episode on the expert's observations.

use anyhow::Result;
use clap::Args;
use harness::config::{find_task, make_config, SimArgs};

#[derive(Args)]
pub struct BenchPolicyArgs {
    /// A running openpi-protocol server to include, e.g. one started with
    /// `python policy/examples/serve_policy.py --policy policy/examples/hold_policy.py:Hold --port 8765`.
    #[arg(long)]
    pub ws: Option<String>,
    #[arg(long, default_value_t = 200)]
    pub iters: usize,
    /// Time these policies instead (as `run --policy`, comma-separated, e.g. learned:MODEL.safetensors):
    /// each one's `act` on every keypose's observation of --episodes expert episodes of --task, per keypose
    /// and per episode.
    #[arg(long, value_delimiter = ',')]
    pub policy: Vec<String>,
    /// With --policy: the task whose expert episodes give the observations.
    #[arg(long, default_value = "lift_ball")]
    pub task: String,
    /// With --policy: expert episodes whose observations are timed.
    #[arg(long, default_value_t = 2)]
    pub episodes: usize,
    #[command(flatten)]
    pub sim: SimArgs,
}

pub fn run(a: BenchPolicyArgs) -> Result<()> {
    let views = a.sim.cameras.len();
    if !a.policy.is_empty() {
        let spec = find_task(&a.task)?;
        let config = make_config(spec.name, "oracle", 0, None, &a.sim)?;
        let rows = harness::bench::bench_policies(spec, &config, &a.policy, a.episodes.max(1))?;
        println!(
            "bench-policy: {} views of {}×{} per observation, the observations of {} expert episode(s) of {}",
            views,
            a.sim.image_size,
            a.sim.image_size,
            a.episodes.max(1),
            spec.name
        );
        for r in rows {
            let (mean, min, max) = r.per_keypose_s;
            println!(
                "  {:<40} {:>7.2} ms per keypose (min {:.2}, max {:.2}; {} keyposes; {:.2} ms CPU) · {:>7.1} ms \
                 per episode",
                r.policy,
                1e3 * mean,
                1e3 * min,
                1e3 * max,
                r.keyposes,
                1e3 * r.per_keypose_cpu_s,
                1e3 * r.per_episode_s
            );
        }
        return Ok(());
    }
    let config = make_config("lift_ball", "noop", 0, None, &a.sim)?;
    let r = harness::bench::bench_adapters(&config, a.ws.as_deref(), a.iters.max(1))?;
    println!(
        "bench-policy: {} views of {}×{} RGB-D + point clouds per observation, {} calls each",
        views, a.sim.image_size, a.sim.image_size, a.iters
    );
    for (name, s, bytes) in &r.rows {
        let b = if *bytes > 0 {
            format!("  ({:.2} MB per request)", *bytes as f64 / 1e6)
        } else {
            String::new()
        };
        println!("  {name:<72} {:>8.3} ms per step{b}", 1e3 * s);
    }
    Ok(())
}
