//! `harness bench-policy`: per-step cost of the external-policy adapters against a direct call.

use anyhow::Result;
use clap::Args;
use harness::config::{make_config, SimArgs};

#[derive(Args)]
pub struct BenchPolicyArgs {
    /// A running openpi-protocol server to include, e.g. one started with
    /// `python policy/examples/serve_policy.py --policy policy/examples/hold_policy.py:Hold --port 8765`.
    #[arg(long)]
    pub ws: Option<String>,
    #[arg(long, default_value_t = 200)]
    pub iters: usize,
    #[command(flatten)]
    pub sim: SimArgs,
}

pub fn run(a: BenchPolicyArgs) -> Result<()> {
    let config = make_config("lift_ball", "noop", 0, None, &a.sim)?;
    let r = harness::bench::bench_adapters(&config, a.ws.as_deref(), a.iters.max(1))?;
    let views = a.sim.cameras.len();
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
