//! `harness report`: a static HTML site of run and sweep directories.

use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct ReportArgs {
    /// Run directories (one task, or a `run --task all` directory) and sweep directories.
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Output directory of the site (index.html and its assets).
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(_a: ReportArgs) -> Result<()> {
    anyhow::bail!("not yet")
}
