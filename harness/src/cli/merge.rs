//! `harness merge`: joins the run directories of `run --shard K/N` runs into one.

use anyhow::Result;
use clap::Args;
use harness::records::merge::{merge, MergeOptions};
use std::path::PathBuf;

#[derive(Args)]
pub struct MergeArgs {
    /// The run directories to join (one task's shards, or the directories of `run --task all` shards).
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// The merged run directory (new, or an earlier merge of the same run).
    #[arg(long)]
    pub out: PathBuf,
    /// The run's episode count (default: the inputs' summaries say it).
    #[arg(long)]
    pub episodes: Option<u64>,
    /// Row label in tables (default: the inputs').
    #[arg(long)]
    pub label: Option<String>,
}

pub fn run(a: MergeArgs) -> Result<()> {
    let merged = merge(
        &a.dirs,
        &a.out,
        &MergeOptions {
            episodes: a.episodes,
            label: a.label,
            versions: harness::config::versions,
        },
    )?;
    for m in &merged {
        let s = &m.summary;
        println!(
            "{}: {}/{} successes ({:.1}%) merged from {} directories into {}",
            s.task,
            s.successes,
            s.episodes,
            100.0 * s.success_rate,
            m.inputs,
            m.out.display()
        );
    }
    Ok(())
}
