//! `harness replay`: re-executes recorded episodes from their records and checks them against the records.

use anyhow::{bail, Result};
use clap::Args;
use harness::recording::RecordWhich;
use harness::replay::{replay_dir, FrameOptions, RecordedRun, ReplayReport};
use std::path::PathBuf;

#[derive(Args)]
pub struct ReplayArgs {
    /// A run directory of one task (for `run --task all`, one task's subdirectory).
    pub dir: PathBuf,
    /// Which episodes: an index, indices such as 0,3,7, `failures` or `all`.
    #[arg(long, value_parser = RecordWhich::parse)]
    pub episode: RecordWhich,
    /// Cameras whose views are written at every keypose (comma-separated).
    #[arg(long, value_delimiter = ',', default_value = "front")]
    pub cameras: Vec<String>,
    /// Size of the written views in pixels (default: the run's image size; with --record, always the run's).
    #[arg(long)]
    pub image_size: Option<usize>,
    /// Where the views and replay.json go (default: DIR/replay); one subdirectory epNNNN per episode.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Only check the replay against the record: render and write no views (faster).
    #[arg(long)]
    pub no_frames: bool,
    /// Also write a Rerun recording of each replayed episode to DIR/<task>/epNNNN.rrd (needs `--features
    /// rerun`).
    #[arg(long, value_name = "DIR")]
    pub record: Option<PathBuf>,
}

/// One line per episode: whether the replay reproduces the record, and where it parts if not.
pub fn describe(r: &ReplayReport) -> String {
    let outcome = if r.recorded_success { "success" } else { "failure" };
    match &r.divergence {
        None => format!(
            "{} episode {}: reproduces the record ({outcome}, {} keyposes; position errors within {:.1e} m)",
            r.task, r.episode, r.keyposes, r.max_pos_err_diff_m
        ),
        Some(d) => format!("{} episode {}: {d}", r.task, r.episode),
    }
}

pub fn run(a: ReplayArgs) -> Result<()> {
    let recorder = super::RecordArgs {
        record: a.record.clone(),
        record_episodes: None,
    }
    .options()?
    .map(super::recorder_factory);
    run_with(a, recorder)
}

/// The replay with the observer factory of its recordings (`--record`), if any.
pub fn run_with(a: ReplayArgs, recorder: Option<harness::runner::ObserverFactory>) -> Result<()> {
    let out = a.out.clone().unwrap_or_else(|| a.dir.join("replay"));
    let run = RecordedRun::load(&a.dir)?;
    let size = a.image_size.unwrap_or(run.config.render.width);
    if a.record.is_some() && size != run.config.render.width {
        bail!("--image-size {size} with --record: a recording keeps the run's views ({} px); drop one of the two", run.config.render.width);
    }
    let frames = (!a.no_frames).then(|| FrameOptions {
        dir: out.clone(),
        cameras: a.cameras.clone(),
        size,
    });
    let recorder = match (&a.record, recorder) {
        (Some(dir), Some(make)) => Some((make(&run.config), dir.clone())),
        _ => None,
    };
    let reports = replay_dir(&run, &a.episode, frames, recorder, &mut |r| {
        println!("{}", describe(r))
    })?;
    if reports.is_empty() {
        println!("{}: no episode matches --episode", a.dir.display());
        return Ok(());
    }
    let diverged = reports.iter().filter(|r| !r.reproduces()).count();
    if !a.no_frames || a.record.is_some() {
        std::fs::create_dir_all(&out)?;
        std::fs::write(out.join("replay.json"), serde_json::to_string_pretty(&reports)?)?;
    }
    let frames = reports.iter().map(|r| r.frames.len()).sum::<usize>();
    println!(
        "{}/{} episodes reproduce their records{}",
        reports.len() - diverged,
        reports.len(),
        if a.no_frames {
            String::new()
        } else {
            format!("; {frames} views and replay.json in {}", out.display())
        }
    );
    if diverged > 0 {
        bail!(
            "{diverged} of {} replayed episodes part from their records (see above)",
            reports.len()
        );
    }
    Ok(())
}
