//! `harness report`: a static HTML site of run and sweep directories.

use anyhow::Result;
use clap::Args;
use harness::report::{write_report, ReportOptions, ReportStats};
use std::path::{Path, PathBuf};

#[derive(Args)]
pub struct ReportArgs {
    /// Run directories (one task's, or a `run --task all` directory) and sweep directories.
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Output directory of the site (index.html, style.css, a folder per run and sweep).
    #[arg(long)]
    pub out: PathBuf,
    /// Failed episodes per task shown with a filmstrip (the first ones by index, replayed).
    #[arg(long, default_value_t = 3)]
    pub failures_per_task: usize,
    /// Width and height of the filmstrip images in pixels.
    #[arg(long, default_value_t = 128)]
    pub thumbnail: usize,
    /// Camera of the filmstrips.
    #[arg(long, default_value = "front")]
    pub camera: String,
    /// A directory `run --record` wrote to: shown episodes with a recording there link to it (repeatable).
    #[arg(long)]
    pub recordings: Vec<PathBuf>,
}

/// The closing line of a report.
pub fn describe(out: &Path, s: &ReportStats) -> String {
    let diverged = if s.diverged > 0 {
        format!(
            "; {} replays part from their records (marked on their pages)",
            s.diverged
        )
    } else {
        String::new()
    };
    format!(
        "report: {} ({} runs, {} sweeps, {} task pages, {} filmstrips of {} images, {:.1} MB){diverged}",
        out.join("index.html").display(),
        s.runs,
        s.sweeps,
        s.task_pages,
        s.filmstrips,
        s.images,
        s.bytes as f64 / 1e6
    )
}

pub fn run(a: ReportArgs) -> Result<()> {
    let mut opts = ReportOptions::new(a.out.clone());
    opts.failures_per_task = a.failures_per_task;
    opts.thumbnail = a.thumbnail;
    opts.camera = a.camera;
    opts.recordings = a.recordings;
    let stats = write_report(&a.dirs, &opts, &mut |what| eprintln!("report: {what}"))?;
    println!("{}", describe(&a.out, &stats));
    Ok(())
}
