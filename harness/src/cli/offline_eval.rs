//! `harness offline-eval`: offline action metrics of a policy on a collected 3dfa dataset.

use super::ExternalPolicyArgs;
use anyhow::{Context, Result};
use clap::Args;
use harness::policies::policy_factory;
use std::path::PathBuf;

#[derive(Args)]
pub struct OfflineEvalArgs {
    /// A directory `harness collect --format 3dfa` wrote.
    #[arg(long)]
    pub dataset: PathBuf,
    /// Score these tasks of the dataset only, comma-separated (default: all it holds; the pooled row pools
    /// these).
    #[arg(long, value_delimiter = ',')]
    pub task: Vec<String>,
    /// Policy (as `run --policy`).
    #[arg(long, default_value = "oracle")]
    pub policy: String,
    #[command(flatten)]
    pub ext: ExternalPolicyArgs,
    /// Score against `action` (the pose reached at the next keyframe, as in 3DFA's data) or `commanded`
    /// (`action_commanded`, the keypose the expert commanded).
    #[arg(long, value_enum, default_value = "action")]
    pub against: harness::offline::Against,
    /// Also write the metrics as JSON here.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub fn run(a: OfflineEvalArgs) -> Result<()> {
    let pspec = a.ext.spec(&a.policy)?;
    let make = policy_factory(&pspec)?;
    let rep = harness::offline::offline_eval(&a.dataset, &a.task, &a.policy, a.against, &|| make(0))?;
    print!("{}", rep.to_markdown());
    if let Some(out) = a.out {
        std::fs::write(&out, serde_json::to_string_pretty(&rep)?)
            .with_context(|| format!("cannot write {}", out.display()))?;
    }
    Ok(())
}
