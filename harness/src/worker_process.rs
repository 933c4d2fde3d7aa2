//! Workers as processes (`run --worker-mode processes`, the default on several workers without --record).
//!
//! Rendering is serialised within a process (`scenes::Sim::render`: concurrent software-GL renders on two
//! threads of one process gave a different image now and then), so a camera-heavy run on worker threads
//! scales poorly; and even without cameras, worker threads queue for the GIL, which every control tick's
//! crossings into Python hold (only `mj_step` itself releases it). A worker process has its own
//! interpreter, MuJoCo and GL context, and steps and renders while the others do. The parent stays the only
//! writer of the run directory: it hands each child episode indices one at a time over the child's stdin
//! and appends the records the child sends back on its stdout, so a child that dies loses at most the
//! episode it was running, and nothing written.
//!
//! The protocol, one JSON object per line: the parent's first line is the `Job`; then each line is an
//! episode index; the child answers each with a `Reply`. The child exits when its stdin closes.

use crate::episode::Worker;
use anyhow::{anyhow, bail, Context, Result};
use records::{EpisodeRecord, RunConfig};
use serde::{Deserialize, Serialize};
use std::io::{BufRead, BufReader, Write};
use std::path::PathBuf;
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::time::Duration;

/// What a worker process needs to build its worker: the task and the run's configuration (which names the
/// policy, its arguments and its timeout: `policy_spec`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Job {
    pub task: String,
    pub config: RunConfig,
    /// The worker's index (with several policy servers it picks the first one, as a worker thread does).
    pub worker: usize,
    pub servers: usize,
    /// The run's `--python-path` directories: appended to the child's sys.path before its policy loads, as
    /// the parent appends them to its own (a worker thread's interpreter is the parent's).
    #[serde(default)]
    pub python_path: Vec<PathBuf>,
}

/// A worker process's answer for one episode. The record comes as the line the run directory gets, exactly
/// as a worker thread's record is written (a record parsed back leaves out its timings and keypose log, and
/// a NaN is written as null, which does not parse back as a number).
#[derive(Debug, Serialize, Deserialize)]
pub struct Reply {
    pub record_line: Option<String>,
    pub metadata: Option<String>,
    pub stages: Vec<String>,
    /// A harness failure (not a policy's): the run stops, keeping what is written.
    pub error: Option<String>,
}

impl Reply {
    fn none() -> Reply {
        Reply {
            record_line: None,
            metadata: None,
            stages: Vec::new(),
            error: None,
        }
    }
}

/// The policy a run's configuration names, as the adapters build it: what a worker process loads.
pub fn policy_spec(config: &RunConfig) -> adapters::PolicySpec {
    adapters::PolicySpec {
        spec: config.policy.clone(),
        args: config.policy_args.clone(),
        timeout: Duration::from_secs_f64(config.policy_timeout_s),
    }
}

/// How the parent starts its worker processes: this executable's `worker-process` subcommand, with the
/// run's extra sys.path directories (`--python-path`) handed to each child in its `Job`.
#[derive(Clone, Debug)]
pub struct Spawner {
    pub exe: PathBuf,
    pub python_path: Vec<PathBuf>,
}

impl Spawner {
    /// The running harness binary as the worker process.
    pub fn current() -> Result<Spawner> {
        Ok(Spawner {
            exe: std::env::current_exe()
                .context("cannot find the harness executable to start worker processes")?,
            python_path: Vec::new(),
        })
    }

    /// The same, with `dirs` on every child's sys.path (`--python-path`).
    pub fn with_python_path(self, dirs: &[PathBuf]) -> Spawner {
        Spawner {
            python_path: dirs.to_vec(),
            ..self
        }
    }
}

/// The parent's end of one worker process.
pub struct WorkerProcess {
    child: Child,
    /// None once closed (`Drop`).
    stdin: Option<ChildStdin>,
    stdout: BufReader<ChildStdout>,
}

impl WorkerProcess {
    pub fn spawn(
        spawner: &Spawner,
        task: &str,
        config: &RunConfig,
        worker: usize,
        servers: usize,
    ) -> Result<WorkerProcess> {
        let mut child = Command::new(&spawner.exe)
            .arg("worker-process")
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .with_context(|| format!("cannot start worker process {}", spawner.exe.display()))?;
        let stdin = child.stdin.take().expect("piped");
        let stdout = BufReader::new(child.stdout.take().expect("piped"));
        let mut p = WorkerProcess {
            child,
            stdin: Some(stdin),
            stdout,
        };
        let job = Job {
            task: task.to_string(),
            config: config.clone(),
            worker,
            servers,
            python_path: spawner.python_path.clone(),
        };
        p.send(&serde_json::to_string(&job)?)?;
        Ok(p)
    }

    fn send(&mut self, line: &str) -> Result<()> {
        let id = self.child.id();
        let stdin = self
            .stdin
            .as_mut()
            .ok_or_else(|| anyhow!("worker process {id} is closed"))?;
        writeln!(stdin, "{line}")
            .and_then(|_| stdin.flush())
            .map_err(|e| anyhow!("worker process {id} is gone ({e}); its error, if any, is above"))
    }

    /// Runs episode `ep` in the child: its record (parsed, and the line to write), the policy's metadata and
    /// the task's stage names.
    pub fn run_episode(&mut self, ep: u64) -> Result<(EpisodeRecord, String, Option<String>, Vec<String>)> {
        self.send(&ep.to_string())?;
        let mut line = String::new();
        let n = self
            .stdout
            .read_line(&mut line)
            .with_context(|| format!("reading worker process {}", self.child.id()))?;
        if n == 0 {
            let status = self
                .child
                .wait()
                .map(|s| s.to_string())
                .unwrap_or_else(|e| e.to_string());
            bail!(
                "worker process {} exited ({status}) while running episode {ep}; its error, if any, is above",
                self.child.id()
            );
        }
        let reply: Reply = serde_json::from_str(&line).with_context(|| {
            format!(
                "worker process {} sent a line that is not a reply: {}",
                self.child.id(),
                line.trim()
            )
        })?;
        match (reply.record_line, reply.error) {
            (_, Some(e)) => Err(anyhow!("{e}")),
            (Some(line), None) => {
                let r: EpisodeRecord = serde_json::from_str(&line).with_context(|| {
                    format!(
                        "worker process {} sent a record that does not parse",
                        self.child.id()
                    )
                })?;
                anyhow::ensure!(
                    r.episode == ep,
                    "worker process {} answered episode {ep} with episode {}",
                    self.child.id(),
                    r.episode
                );
                Ok((r, line, reply.metadata, reply.stages))
            }
            (None, None) => bail!(
                "worker process {} sent neither a record nor an error for episode {ep}",
                self.child.id()
            ),
        }
    }
}

impl WorkerProcess {
    /// Whether the child has ended on SIGTERM: by its own handler after answering its episode in flight
    /// (`stop::CHILD_STOPPED_STATUS`), or killed by the signal.
    pub fn stopped_on_sigterm(&mut self) -> bool {
        use std::os::unix::process::ExitStatusExt;
        match self.child.try_wait() {
            Ok(Some(s)) => {
                s.code() == Some(crate::stop::CHILD_STOPPED_STATUS) || s.signal() == Some(libc::SIGTERM)
            }
            _ => false,
        }
    }
}

impl Drop for WorkerProcess {
    /// Closing its stdin ends the child; one that does not end within a few seconds is killed.
    fn drop(&mut self) {
        drop(self.stdin.take());
        for _ in 0..50 {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(100));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The child's side (`harness worker-process`): reads the job, builds the worker, then runs each episode
/// index it reads and answers with a `Reply`, until its stdin closes (the parent's way to stop it). SIGINT
/// is ignored (a terminal's Ctrl-C reaches the parent too, which stops the run); after SIGTERM the child
/// answers its episode in flight and exits with status 143. A parent gone (its stdout pipe closed) ends the
/// child quietly: nobody is left to read an error.
pub fn serve() -> Result<()> {
    crate::stop::install_worker_process();
    match serve_episodes() {
        Err(e) if parent_gone(&e) => Ok(()),
        r => r,
    }?;
    if crate::stop::requested().is_some() {
        std::process::exit(crate::stop::CHILD_STOPPED_STATUS);
    }
    Ok(())
}

/// Whether `e` is a write to the parent's closed pipe.
fn parent_gone(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

fn serve_episodes() -> Result<()> {
    let stdin = std::io::stdin();
    let mut lines = stdin.lock().lines();
    let first = lines.next().ok_or_else(|| {
        anyhow!("worker-process: no job on stdin (it is started by `harness run`, not by hand)")
    })??;
    let job: Job = serde_json::from_str(&first).context("worker-process: the first line is not a job")?;
    let spec = tasks::find(&job.task).ok_or_else(|| anyhow!("worker-process: unknown task {}", job.task))?;
    scenes::init_python()?;
    scenes::extend_sys_path(&job.python_path)?;
    let pspec = policy_spec(&job.config);
    let mut out = std::io::stdout().lock();
    let mut answer = |reply: &Reply| -> Result<()> {
        writeln!(out, "{}", serde_json::to_string(reply)?)?;
        out.flush()?;
        Ok(())
    };
    let policy = crate::policies::make_for_worker(&pspec, job.worker).map_err(anyhow::Error::msg);
    let mut worker = match policy.and_then(|p| Worker::new(spec, p, &job.config)) {
        Ok(w) => w,
        Err(e) => {
            // Answered at the first episode, so the parent reports it as a worker thread's would be.
            let error = format!("{e:#}");
            for line in lines {
                line?;
                answer(&Reply {
                    error: Some(error.clone()),
                    ..Reply::none()
                })?;
            }
            return Ok(());
        }
    };
    for line in lines {
        if crate::stop::requested().is_some() {
            return Ok(());
        }
        let line = line?;
        let ep: u64 = line
            .trim()
            .parse()
            .with_context(|| format!("worker-process: `{}` is not an episode index", line.trim()))?;
        let reply = match crate::episode::run_with_retries(&mut worker, ep, job.servers) {
            Ok(r) => Reply {
                record_line: Some(serde_json::to_string(&r)?),
                metadata: worker.policy().metadata(),
                stages: worker.stage_names().iter().map(|s| s.to_string()).collect(),
                error: None,
            },
            Err(e) => Reply {
                error: Some(format!("{e:#}")),
                ..Reply::none()
            },
        };
        answer(&reply)?;
        if crate::stop::requested().is_some() {
            return Ok(());
        }
    }
    Ok(())
}
