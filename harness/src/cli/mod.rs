//! One module per subcommand: its arguments and the handler that turns them into library calls.
//! Here: the arguments and helpers several subcommands share.
pub mod bench;
pub mod bench_depth;
pub mod bench_policy;
pub mod bench_workers;
pub mod collect;
pub mod depth_eval;
pub mod list;
pub mod merge;
pub mod offline_eval;
pub mod repair_data;
pub mod replay;
pub mod report;
pub mod run;
pub mod snapshot;
pub mod sweep;
pub mod table;
pub mod train_policy;
pub mod train_repair;
pub mod training;

use anyhow::{bail, Result};
use clap::{Args, ValueEnum};
use harness::config::parse_key_value;
#[cfg(feature = "rerun")]
use harness::records::RunConfig;
use std::path::PathBuf;
#[cfg(feature = "rerun")]
use std::sync::Arc;

/// How a run's workers run: threads of one process, or processes (each renders on its own; a process
/// serialises its renders). `auto`: processes on more than one worker, threads on one and with --record.
/// Processes win for every policy, not only camera ones: MuJoCo releases the GIL inside `mj_step`, but each
/// control tick's crossings (the control write, the state read) hold it, and worker threads queue for it
/// (the oracle's whole `run --task all --episodes 100` on 2 cores: 221–254 s on threads, 196–211 s on
/// processes, identical records; docs/performance.md).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum WorkerMode {
    Auto,
    Threads,
    Processes,
}

/// The worker processes' spawner of a run, or None for threads. `python_path` (`--python-path`) reaches every
/// worker process's sys.path.
pub fn worker_processes(
    mode: WorkerMode,
    workers: usize,
    recording: bool,
    python_path: &[PathBuf],
) -> Result<Option<harness::worker_process::Spawner>> {
    let processes = match mode {
        WorkerMode::Threads => false,
        WorkerMode::Processes if recording => bail!("--worker-mode processes cannot record (--record): a recorder lives in the parent process; use --worker-mode threads"),
        WorkerMode::Processes => true,
        WorkerMode::Auto => workers > 1 && !recording,
    };
    Ok(processes
        .then(harness::worker_process::Spawner::current)
        .transpose()?
        .map(|s| s.with_python_path(python_path)))
}

/// How an external (python: or ws://) policy is made: the options `run`, `sweep` and `offline-eval` share.
#[derive(Args)]
pub struct ExternalPolicyArgs {
    /// Constructor argument of a python: policy, key=value (repeatable).
    #[arg(long = "policy-arg", value_parser = parse_key_value)]
    pub policy_args: Vec<(String, String)>,
    /// Seconds an external policy may take per action before the episode fails.
    #[arg(long, default_value_t = 300.0)]
    pub policy_timeout: f64,
    /// Extra directory on the embedded Python's sys.path for a python: policy's packages (repeatable;
    /// PYTHONPATH works too).
    #[arg(long = "python-path")]
    pub python_path: Vec<PathBuf>,
}

impl ExternalPolicyArgs {
    pub fn check(&self) -> Result<()> {
        if self.policy_timeout.is_nan() || self.policy_timeout <= 0.0 {
            bail!("--policy-timeout must be positive");
        }
        Ok(())
    }

    /// The policy `policy` with these options, its packages' directories on sys.path.
    pub fn spec(&self, policy: &str) -> Result<adapters::PolicySpec> {
        self.check()?;
        scenes::extend_sys_path(&self.python_path)?;
        Ok(adapters::PolicySpec {
            spec: policy.to_string(),
            args: self.policy_args.clone(),
            timeout: std::time::Duration::from_secs_f64(self.policy_timeout),
        })
    }
}

#[derive(Args, Clone)]
pub struct RecordArgs {
    /// Write a Rerun recording of each recorded episode to DIR/<task>/epNNNN.rrd (needs a build with
    /// `--features rerun`; docs/recordings.md).
    #[arg(long, value_name = "DIR")]
    pub record: Option<PathBuf>,
    /// Which episodes --record writes: all (the default), failures, or indices such as 0,3,7.
    #[arg(long, value_parser = harness::recording::RecordWhich::parse, requires = "record")]
    pub record_episodes: Option<harness::recording::RecordWhich>,
}

impl RecordArgs {
    /// The recording options, or None without --record; an error in a build without the `rerun` feature.
    pub fn options(&self) -> Result<Option<harness::recording::RecordOptions>> {
        let Some(dir) = &self.record else { return Ok(None) };
        harness::recording::check_available()?;
        Ok(Some(harness::recording::RecordOptions {
            dir: dir.clone(),
            which: self
                .record_episodes
                .clone()
                .unwrap_or(harness::recording::RecordWhich::All),
        }))
    }
}

/// The observer factory of a run with `--record`.
#[cfg(feature = "rerun")]
pub fn recorder_factory(opts: harness::recording::RecordOptions) -> harness::runner::ObserverFactory {
    Arc::new(move |config: &RunConfig| {
        Box::new(harness::recording::EpisodeRecorder::new(opts.clone(), config))
            as Box<dyn harness::episode::EpisodeObserver>
    })
}

#[cfg(not(feature = "rerun"))]
pub fn recorder_factory(_opts: harness::recording::RecordOptions) -> harness::runner::ObserverFactory {
    unreachable!("RecordArgs::options refuses --record in a build without the rerun feature")
}

/// A run or sweep a stop signal ended (`harness::stop`): the one line it prints, and its exit status.
#[derive(Debug)]
pub struct StoppedReport {
    pub line: String,
    pub status: i32,
}

impl std::fmt::Display for StoppedReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.line)
    }
}

impl std::error::Error for StoppedReport {}

/// `e`, or its report when a stop signal ended the `what` (run, sweep) writing into `dir`.
pub fn stopped(e: anyhow::Error, what: &str, dir: &std::path::Path) -> anyhow::Error {
    match e.downcast_ref::<harness::stop::Stopped>() {
        Some(s) => StoppedReport {
            line: harness::stop::report(s, what, dir),
            status: s.0.exit_status(),
        }
        .into(),
        None => e,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_runs_several_workers_as_processes_for_every_policy_and_threads_to_record_or_on_one() {
        assert!(
            worker_processes(WorkerMode::Auto, 2, false, &[])
                .unwrap()
                .is_some(),
            "several workers: processes"
        );
        assert!(
            worker_processes(WorkerMode::Auto, 1, false, &[])
                .unwrap()
                .is_none(),
            "one worker: a thread"
        );
        assert!(
            worker_processes(WorkerMode::Auto, 2, true, &[])
                .unwrap()
                .is_none(),
            "a recording: threads"
        );
        assert!(worker_processes(WorkerMode::Threads, 2, false, &[])
            .unwrap()
            .is_none());
        assert!(worker_processes(WorkerMode::Processes, 1, false, &[])
            .unwrap()
            .is_some());
        let refused = worker_processes(WorkerMode::Processes, 2, true, &[])
            .unwrap_err()
            .to_string();
        assert!(refused.contains("--worker-mode threads"), "{refused}");
    }
}
