//! Runs the episodes of one task over workers: threads of this process, or worker processes
//! (`worker_process`). Each worker owns its own MuJoCo data and renderer; mujoco releases the GIL inside
//! mj_step, so physics runs in parallel on threads, while rendering is serialised by a process-wide lock
//! (see `scenes::Sim::render`) and each tick's crossings into Python hold the GIL, so runs scale better on
//! processes. Episode outcomes depend only on (run seed, task, episode), so worker count and scheduling
//! order do not change any result; a `--shard K/N` run evaluates only the episodes i with i mod N = K − 1
//! (`records::Shard`).
//!
//! Over several policy servers (`--policy ws://A,ws://B`), worker w starts on server w mod S; an episode
//! that its server's loss ended is run again from its start (same seed) on the worker's next server, at most
//! once per server, and the record keeps the lost attempts (`lost_attempts`) and the server that ran it.

use crate::episode::{run_with_retries, EpisodeObserver, Worker};
use crate::records::{DirLock, EpisodeRecord, Provenance, RunConfig, RunDir, Summary};
use crate::worker_process::{Spawner, WorkerProcess};
use anyhow::{anyhow, Result};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{mpsc, Arc};
use tasks::TaskSpec;

// The factory's type is the policies module's (which makes them), so that module does not depend on this one.
pub use crate::policies::PolicyFactory;

/// Makes the episode observer of a worker (`run --record`), from the run's configuration.
pub type ObserverFactory = Arc<dyn Fn(&RunConfig) -> Box<dyn EpisodeObserver> + Send + Sync>;

pub struct RunRequest {
    pub spec: &'static TaskSpec,
    pub config: RunConfig,
    pub make_policy: PolicyFactory,
    pub episodes: u64,
    pub workers: usize,
    pub out: PathBuf,
    /// The lock of `out`, when the caller took it already (`run --task all` locks every directory first).
    pub lock: Option<DirLock>,
    /// Policy servers the workers are spread over (1 for any other policy): a lost server's episode is tried
    /// on up to this many servers.
    pub servers: usize,
    pub progress: bool,
    /// Row name in tables.
    pub label: String,
    /// Extra facts for the summary's `config` (episodes, workers, command line).
    pub extra: serde_json::Value,
    /// Watches every worker's episodes (`run --record`); None for a plain run.
    pub observe: Option<ObserverFactory>,
    /// Run the workers as processes started this way (`worker_process`) instead of threads; not with
    /// `observe` (an observer lives in this process).
    pub processes: Option<Spawner>,
}

pub struct RunResult {
    pub summary: Summary,
    pub newly_run: u64,
    pub resumed: u64,
    pub out: PathBuf,
}

pub fn run(mut req: RunRequest) -> Result<RunResult> {
    // A stop requested before this run (or sweep cell) began: nothing starts.
    crate::stop::check()?;
    // A learned policy's or repair's name says which file, not which weights: the digests pin the models.
    req.config.policy_weights = policy::weights_digest(&req.config.policy).map_err(anyhow::Error::msg)?;
    req.config.depth_repair_weights =
        crate::corruption::repair_for_run(&req.config.depth_repair)?.weights_digest();
    let started = std::time::SystemTime::now();
    let lock = match req.lock {
        Some(l) => l,
        None => DirLock::acquire(&req.out)?,
    };
    let mut dir = RunDir::open_locked(lock, &req.config)?;
    let shard = req.config.shard;
    let ours = move |e: &u64| shard.is_none_or(|s| s.contains(*e));
    let share: Vec<u64> = (0..req.episodes).filter(ours).collect();
    let pending: Vec<u64> = share
        .iter()
        .copied()
        .filter(|e| !dir.done.contains_key(e))
        .collect();
    let resumed = (share.len() - pending.len()) as u64;
    let bar = if req.progress {
        ProgressBar::new(share.len() as u64)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{prefix} [{bar:30}] {pos}/{len} eps · {msg} · {elapsed_precise} (ETA {eta})",
        )
        .unwrap()
        .progress_chars("=> "),
    );
    bar.set_prefix(req.spec.name.to_string());
    let count = |d: &RunDir| {
        d.done
            .range(0..req.episodes)
            .filter(|(e, r)| ours(e) && r.success)
            .count()
    };
    let update = |bar: &ProgressBar, d: &RunDir| {
        let n = d.done.range(0..req.episodes).filter(|(e, _)| ours(e)).count();
        bar.set_position(n as u64);
        bar.set_message(format!(
            "success {:.1}%",
            if n == 0 {
                0.0
            } else {
                100.0 * count(d) as f64 / n as f64
            }
        ));
    };
    update(&bar, &dir);

    let mut policy_metadata = serde_json::Value::Null;
    let mut first_error: Option<anyhow::Error> = None;
    let mut stage_names: Vec<String> = Vec::new();
    if !pending.is_empty() {
        let workers = req.workers.clamp(1, pending.len());
        let next = Arc::new(AtomicUsize::new(0));
        let stop = Arc::new(AtomicBool::new(false));
        let pending = Arc::new(pending);
        // A finished episode: its record, the line to write when a worker process serialised it already,
        // the policy's metadata and the task's stage names.
        let (tx, rx) =
            mpsc::channel::<Result<(EpisodeRecord, Option<String>, Option<String>, Vec<String>)>>();
        if req.processes.is_some() && req.observe.is_some() {
            return Err(anyhow!(
                "worker processes cannot be observed (recordings): run with worker threads"
            ));
        }
        let mut handles = Vec::new();
        let servers = req.servers.max(1);
        for w in 0..workers {
            let (tx, next, stop, pending) = (tx.clone(), next.clone(), stop.clone(), pending.clone());
            let (spec, config, make_policy, observe) = (
                req.spec,
                req.config.clone(),
                req.make_policy.clone(),
                req.observe.clone(),
            );
            if let Some(spawner) = req.processes.clone() {
                // This thread feeds one worker process: episodes out, records back.
                handles.push(std::thread::spawn(move || {
                    let mut child = match WorkerProcess::spawn(&spawner, spec.name, &config, w, servers) {
                        Ok(c) => c,
                        Err(e) => {
                            let _ = tx.send(Err(e));
                            return;
                        }
                    };
                    while let Some(ep) = next_episode(&stop, &next, &pending) {
                        let r = child
                            .run_episode(ep)
                            .map(|(r, line, meta, stages)| (r, Some(line), meta, stages));
                        if r.is_err() && child.stopped_on_sigterm() {
                            // The child was sent SIGTERM (scancel signals every process of a job) and ended
                            // between episodes: no error, the run stops as on a SIGTERM of its own.
                            crate::stop::request(crate::stop::Signal::TERM);
                            break;
                        }
                        let failed = r.is_err();
                        if tx.send(r).is_err() || failed {
                            break;
                        }
                    }
                }));
                continue;
            }
            handles.push(std::thread::spawn(move || {
                let observer = observe.map(|f| f(&config));
                let mut worker =
                    match make_policy(w).and_then(|p| Worker::with_observer(spec, p, &config, observer)) {
                        Ok(w) => w,
                        Err(e) => {
                            let _ = tx.send(Err(e));
                            return;
                        }
                    };
                while let Some(ep) = next_episode(&stop, &next, &pending) {
                    let r = run_with_retries(&mut worker, ep, servers).map(|r| {
                        (
                            r,
                            None,
                            worker.policy().metadata(),
                            worker.stage_names().iter().map(|s| s.to_string()).collect(),
                        )
                    });
                    if tx.send(r).is_err() {
                        break;
                    }
                }
            }));
        }
        drop(tx);
        for msg in rx {
            match msg {
                Ok((rec, line, meta, names)) => {
                    stage_names = names;
                    let written = match &line {
                        Some(l) => dir.append_line(&rec, l),
                        None => dir.append(&rec),
                    };
                    if let Err(e) = written {
                        first_error.get_or_insert(e);
                        stop.store(true, Ordering::Relaxed);
                    }
                    policy_metadata = meta
                        .and_then(|m: String| serde_json::from_str(&m).ok())
                        .unwrap_or(serde_json::Value::Null);
                    update(&bar, &dir);
                }
                Err(e) => {
                    // A harness failure (not a policy failure): stop handing out episodes, keep what is
                    // written.
                    first_error.get_or_insert(e);
                    stop.store(true, Ordering::Relaxed);
                }
            }
        }
        for h in handles {
            h.join().map_err(|_| anyhow!("a worker thread panicked"))?;
        }
    }
    if let Some(e) = first_error {
        bar.abandon();
        return Err(e.context(format!(
            "run stopped; the {} episodes recorded so far in {} are kept",
            dir.done.len(),
            dir.path.display()
        )));
    }
    // A stop signal: the episodes in flight finished and were written; the ones not started wait for a
    // resume.
    if let Some(sig) = crate::stop::requested() {
        if share.iter().any(|e| !dir.done.contains_key(e)) {
            bar.abandon();
            return Err(crate::stop::Stopped(sig).into());
        }
    }
    bar.finish();
    let records: Vec<EpisodeRecord> = dir
        .done
        .range(0..req.episodes)
        .filter(|(e, _)| ours(e))
        .map(|(_, r)| r.clone())
        .collect();
    let mut full = serde_json::to_value(&req.config)?;
    if let (Some(obj), Some(extra)) = (full.as_object_mut(), req.extra.as_object()) {
        for (k, v) in extra {
            obj.insert(k.clone(), v.clone());
        }
    }
    let mut summary = Summary::from_records(&records, &req.config, req.spec.abbr, full, policy_metadata);
    summary.label = req.label.clone();
    let newly_run = share.len() as u64 - resumed;
    // A resumed run that ran nothing keeps what its earlier summary said of the episodes: their stage names
    // and the provenance (commit, versions, times) of the invocation that ran them.
    let previous = if newly_run == 0 {
        previous_summary(&req.out)
    } else {
        None
    };
    summary.stage_names = match (&previous, stage_names.is_empty()) {
        (Some(p), true) => p.stage_names.clone(),
        _ => stage_names,
    };
    summary.provenance = match previous.and_then(|p| p.provenance) {
        Some(p) => Some(p),
        None => Some(Provenance::collect(started, crate::config::versions()?)),
    };
    dir.write_summary(&summary)?;
    Ok(RunResult {
        summary,
        newly_run,
        resumed,
        out: req.out,
    })
}

/// The next episode a worker takes, None once the run stops (a harness failure, or a stop signal:
/// `crate::stop`) or every episode is handed out.
fn next_episode(stop: &AtomicBool, next: &AtomicUsize, pending: &[u64]) -> Option<u64> {
    if stop.load(Ordering::Relaxed) || crate::stop::requested().is_some() {
        return None;
    }
    pending.get(next.fetch_add(1, Ordering::Relaxed)).copied()
}

fn previous_summary(dir: &std::path::Path) -> Option<Summary> {
    std::fs::read_to_string(dir.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<Summary>(&t).ok())
}
