//! `harness bench`: per-episode time split into physics, rendering, IK/control, policy and records, and the
//! harness's overhead as a ratio against the very same mj_step and render calls issued bare from Python
//! (measured in the same process, right after each episode, so machine noise hits both alike).

use crate::episode::{EpisodeObserver, FirstObservation, Worker};
use crate::records::RunConfig;
use crate::runner::ObserverFactory;
use anyhow::Result;
use robot::{TickObserver, Timings};
use scenes::bare::{bare_replay, StepLog};
use std::io::Write;
use std::sync::{Arc, Mutex};
use std::time::Instant;
use tasks::TaskSpec;

pub struct BenchReport {
    pub episodes: usize,
    pub successes: usize,
    pub wall_s: f64,
    pub stages: Timings,
    pub bare_physics_s: f64,
    pub bare_render_s: f64,
    pub mj_steps: usize,
    pub render_calls: usize,
    pub views: usize,
    /// With `--record`: the same episodes run again with a recording written.
    pub recording: Option<RecordingCost>,
}

/// Recording cost: per-episode wall time of the same episodes (same seeds, alternating) without and with a
/// recording, the process's CPU time of each (every thread: the renderer's and the SDK's writer threads
/// too; unlike wall time it does not move when other processes share the cores), and the bytes written.
pub struct RecordingCost {
    pub off_s: f64,
    pub on_s: f64,
    pub off_cpu_s: f64,
    pub on_cpu_s: f64,
    pub bytes: u64,
    pub files: usize,
}

/// CPU time of this process so far (user + system, all threads), from /proc/self/stat; None where that is
/// not readable. Linux reports it in USER_HZ ticks, 100 per second on every architecture it exports them on.
fn process_cpu_s() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the command name (which may hold spaces, so split after its closing parenthesis):
    // state is field 3, utime 14 and stime 15.
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

impl BenchReport {
    pub fn overhead_ratio(&self) -> f64 {
        self.wall_s / (self.bare_physics_s + self.bare_render_s)
    }
    pub fn print(&self, task: &str) {
        let n = self.episodes as f64;
        let per = |x: f64| 1000.0 * x / n;
        let s = &self.stages;
        let other =
            self.wall_s - (s.physics_s + s.render_s + s.control_s + s.success_s + s.policy_s + s.records_s);
        println!(
            "bench: {task}, {} episodes (oracle, {} views RGB-D rendered at every keypose), {} successes",
            self.episodes, self.views, self.successes
        );
        println!("  per episode            ms");
        println!(
            "  physics (mj_step)  {:>9.1}   ({} steps/episode, {:.1} µs/step)",
            per(s.physics_s),
            self.mj_steps / self.episodes,
            1e6 * s.physics_s / self.mj_steps as f64
        );
        println!(
            "  rendering+pcd      {:>9.1}   ({} render calls/episode)",
            per(s.render_s),
            self.render_calls / self.episodes
        );
        println!("  IK/control         {:>9.1}", per(s.control_s));
        println!(
            "  success checks     {:>9.1}   (a state read and the condition after every control tick)",
            per(s.success_s)
        );
        println!("  policy             {:>9.1}", per(s.policy_s));
        println!("  records            {:>9.1}", per(s.records_s));
        println!("  other (state, setup) {:>7.1}", per(other));
        println!("  total              {:>9.1}", per(self.wall_s));
        println!("  bare mj_step       {:>9.1}", per(self.bare_physics_s));
        println!("  bare render        {:>9.1}", per(self.bare_render_s));
        println!(
            "  overhead ratio (harness episode / same calls bare): {:.3}",
            self.overhead_ratio()
        );
        if let Some(r) = &self.recording {
            println!(
                "  recording (each episode run again with a Rerun recording, alternating with the plain run)"
            );
            println!("  episode, not recorded {:>6.1}", per(r.off_s));
            println!(
                "  episode, recorded     {:>6.1}   ({} files, {:.1} MB per episode)",
                per(r.on_s),
                r.files,
                r.bytes as f64 / 1e6 / n
            );
            println!(
                "  recording cost: {:+.1}% of episode time (wall)",
                100.0 * (r.on_s / r.off_s - 1.0)
            );
            if r.off_cpu_s > 0.0 {
                println!(
                    "  CPU per episode, not recorded {:>6.1} ms, recorded {:>6.1} ms (all threads)",
                    per(r.off_cpu_s),
                    per(r.on_cpu_s)
                );
                println!(
                    "  recording cost: {:+.1}% of episode CPU time",
                    100.0 * (r.on_cpu_s / r.off_cpu_s - 1.0)
                );
            }
        }
    }
}

/// Records an episode's physics calls for the bare replay: the state after setup, then every tick.
#[derive(Clone, Default)]
struct Recorder(Arc<Mutex<StepLog>>);

impl EpisodeObserver for Recorder {
    fn wants_views(&self) -> bool {
        true
    }
    fn on_start(&mut self, sim: &scenes::Sim) -> Result<()> {
        let mut log = self.0.lock().unwrap();
        *log = StepLog {
            qpos: sim.qpos()?,
            qvel: sim.qvel()?,
            ..Default::default()
        };
        Ok(())
    }
}

impl TickObserver for Recorder {
    fn on_tick(&mut self, ctrl: &[f64], steps: usize) {
        let mut log = self.0.lock().unwrap();
        log.chunks.push(steps);
        log.ctrls.extend_from_slice(ctrl);
    }
}

/// With `record`, every episode runs a second time right after its plain run, on the same worker with the
/// recorder as its observer in place of the bench's (same seeds, same simulator and GL context: a second
/// worker alternating with the first measured 2-8% slower with a recorder that wrote nothing); the plain
/// run's episode time (without the bare replay) is the baseline.
pub fn run_bench(
    spec: &'static TaskSpec,
    config: &RunConfig,
    episodes: usize,
    record: Option<ObserverFactory>,
) -> Result<BenchReport> {
    let policy = policy::make_builtin("oracle").expect("oracle is built in");
    let recorder = Recorder::default();
    let mut w = Worker::with_observer(spec, policy, config, Some(Box::new(recorder.clone())))?;
    w.set_tick_observer(Some(Box::new(recorder.clone())));
    let views = w.cameras().len();
    let mut recording = record.as_ref().map(|f| f(config));
    let mut cost = RecordingCost {
        off_s: 0.0,
        on_s: 0.0,
        off_cpu_s: 0.0,
        on_cpu_s: 0.0,
        bytes: 0,
        files: 0,
    };
    let mut rep = BenchReport {
        episodes,
        successes: 0,
        wall_s: 0.0,
        stages: Timings::default(),
        bare_physics_s: 0.0,
        bare_render_s: 0.0,
        mj_steps: 0,
        render_calls: 0,
        views,
        recording: None,
    };
    let mut sink = tempfile_sink()?;
    for ep in 0..episodes as u64 {
        let (t0, cpu0) = (Instant::now(), process_cpu_s());
        let rec = w.run_episode(ep)?;
        let (t_rec, cpu1) = (Instant::now(), process_cpu_s());
        cost.off_s += (t_rec - t0).as_secs_f64();
        let mut line = serde_json::to_string(&rec)?;
        line.push('\n');
        sink.write_all(line.as_bytes())?;
        sink.flush()?;
        let records_s = t_rec.elapsed().as_secs_f64();
        rep.wall_s += t0.elapsed().as_secs_f64();
        rep.stages.add(&rec.timings);
        rep.stages.records_s += records_s;
        rep.successes += rec.success as usize;
        let log = std::mem::take(&mut *recorder.0.lock().unwrap());
        if let Some(observer) = recording.take() {
            let plain = w.set_observer(Some(observer));
            let (t, cpu2) = (Instant::now(), process_cpu_s());
            let again = w.run_episode(ep);
            cost.on_s += t.elapsed().as_secs_f64();
            if let (Some(a), Some(b), Some(c), Some(d)) = (cpu0, cpu1, cpu2, process_cpu_s()) {
                cost.off_cpu_s += b - a;
                cost.on_cpu_s += d - c;
            }
            recording = w.set_observer(plain);
            // The bench's tick log is the plain run's; the recorded run's ticks are not replayed.
            *recorder.0.lock().unwrap() = StepLog::default();
            let again = again?;
            anyhow::ensure!(
                again.success == rec.success && again.keyposes == rec.keyposes,
                "episode {ep} ran differently when recorded"
            );
        }
        rep.mj_steps += log.chunks.iter().sum::<usize>();
        rep.render_calls += rec.keyposes as usize;
        let cameras = w.cameras().to_vec();
        let (p, r) = bare_replay(w.sim_mut(), &log, rec.keyposes as usize, &cameras)?;
        rep.bare_physics_s += p;
        rep.bare_render_s += r;
    }
    if recording.is_some() {
        rep.recording = Some(cost);
    }
    Ok(rep)
}

fn tempfile_sink() -> Result<std::fs::File> {
    let path = std::env::temp_dir().join(format!("harness-bench-{}.jsonl", std::process::id()));
    let f = std::fs::OpenOptions::new()
        .create(true)
        .truncate(true)
        .write(true)
        .open(&path)?;
    let _ = std::fs::remove_file(&path);
    Ok(f)
}

/// Per-step cost of the external-policy adapters against calling a policy directly, on a real 3-view
/// observation of the lift_ball scene.
pub struct AdapterBench {
    pub rows: Vec<(String, f64, usize)>,
}

pub fn bench_adapters(config: &RunConfig, ws_url: Option<&str>, iters: usize) -> Result<AdapterBench> {
    use adapters::PolicySpec;
    use contract::Policy;
    let spec = tasks::find("lift_ball").expect("lift_ball is registered");
    let first = FirstObservation::default();
    let mut config = config.clone();
    config.max_keyposes = 1;
    let mut w = Worker::with_observer(
        spec,
        policy::make_builtin("noop").unwrap(),
        &config,
        Some(Box::new(first.clone())),
    )?;
    w.run_episode(0)?;
    let obs = first
        .0
        .lock()
        .unwrap()
        .take()
        .expect("an episode shows its first observation");
    let per_call = |f: &dyn Fn()| {
        let t0 = Instant::now();
        for _ in 0..iters {
            f();
        }
        t0.elapsed().as_secs_f64() / iters as f64
    };
    let encode_s = per_call(&|| drop(std::hint::black_box(adapters::wire::encode_observation(&obs))));
    let msgpack_s = per_call(&|| drop(std::hint::black_box(adapters::websocket::encode_request(&obs))));
    let request_bytes = adapters::websocket::encode_request(&obs).len();
    let time = |p: &mut dyn Policy| -> Result<f64> {
        p.act(&obs).map_err(|e| anyhow::anyhow!("{e}"))?;
        let t0 = Instant::now();
        for _ in 0..iters {
            p.act(&obs).map_err(|e| anyhow::anyhow!("{e}"))?;
        }
        Ok(t0.elapsed().as_secs_f64() / iters as f64)
    };
    let hold = "python:policy/examples/hold_policy.py:Hold";
    let mk = |s: &str| {
        crate::policies::make(&PolicySpec {
            spec: s.into(),
            args: vec![],
            timeout: std::time::Duration::from_secs(60),
        })
        .map_err(anyhow::Error::msg)
    };
    let mut rows = vec![
        ("direct (Rust noop)".to_string(), time(&mut *mk("noop")?)?, 0),
        (
            "encode observation as named arrays (inside both adapters)".to_string(),
            encode_s,
            0,
        ),
        (
            "encode it as an openpi msgpack request (inside websocket)".to_string(),
            msgpack_s,
            request_bytes,
        ),
    ];
    rows.push((format!("in-process Python ({hold})"), time(&mut *mk(hold)?)?, 0));
    if let Some(url) = ws_url {
        rows.push((
            format!("openpi websocket ({url})"),
            time(&mut *mk(url)?)?,
            request_bytes,
        ));
    }
    Ok(AdapterBench { rows })
}

/// Every observation of an episode, in order.
#[derive(Clone, Default)]
struct AllObservations(Arc<Mutex<Vec<contract::Observation>>>);

impl EpisodeObserver for AllObservations {
    fn wants_views(&self) -> bool {
        true
    }
    fn on_observation(&mut self, obs: &contract::Observation) -> Result<()> {
        self.0.lock().unwrap().push(obs.clone());
        Ok(())
    }
}

/// A policy's cost on the observations of the expert's episodes: per keypose (its `act`) and per episode
/// (the sum over the episode's keyposes).
pub struct PolicyCost {
    pub policy: String,
    pub episodes: usize,
    pub keyposes: usize,
    /// Mean, min and max of one `act`, seconds.
    pub per_keypose_s: (f64, f64, f64),
    /// The process's CPU time of one `act` (every thread's: a policy's own pool too), mean, seconds.
    pub per_keypose_cpu_s: f64,
    /// Mean over the episodes of the sum of their keyposes' `act`, seconds.
    pub per_episode_s: f64,
}

/// Runs `episodes` expert (oracle) episodes of `spec` with `config`'s cameras, keeps every keypose's
/// observation, then times each policy's `act` on them (after one untimed call, which loads what it loads
/// lazily). The policies see the views clean, as rendered.
pub fn bench_policies(
    spec: &'static TaskSpec,
    config: &RunConfig,
    policies: &[String],
    episodes: usize,
) -> Result<Vec<PolicyCost>> {
    let seen = AllObservations::default();
    let mut oracle_config = config.clone();
    oracle_config.policy = "oracle".into();
    let mut w = Worker::with_observer(
        spec,
        policy::make_builtin("oracle").expect("oracle is built in"),
        &oracle_config,
        Some(Box::new(seen.clone())),
    )?;
    let mut runs: Vec<Vec<contract::Observation>> = Vec::new();
    for ep in 0..episodes as u64 {
        w.run_episode(ep)?;
        runs.push(std::mem::take(&mut *seen.0.lock().unwrap()));
    }
    let mut out = Vec::new();
    for name in policies {
        let mut p = crate::policies::make(&adapters::PolicySpec {
            spec: name.clone(),
            args: vec![],
            timeout: std::time::Duration::from_secs(300),
        })
        .map_err(anyhow::Error::msg)?;
        let info = |o: &contract::Observation| contract::EpisodeInfo {
            task: o.task.clone(),
            variation: o.variation,
            episode: o.episode,
            instruction: o.instruction.clone(),
        };
        if let Some(o) = runs.iter().flatten().next() {
            p.reset(&info(o)).map_err(|e| anyhow::anyhow!("{e}"))?;
            p.act(o).map_err(|e| anyhow::anyhow!("{name}: {e}"))?;
        }
        let (mut times, mut per_episode, mut cpu) = (Vec::new(), Vec::new(), 0.0);
        for run in &runs {
            let mut sum = 0.0;
            for (k, o) in run.iter().enumerate() {
                if k == 0 {
                    p.reset(&info(o)).map_err(|e| anyhow::anyhow!("{e}"))?;
                }
                let (t0, c0) = (Instant::now(), depth::bench::process_cpu_s());
                // A policy's failure (an action refused) is timed like any other answer.
                let _ = std::hint::black_box(p.act(o));
                let s = t0.elapsed().as_secs_f64();
                cpu += depth::bench::process_cpu_s() - c0;
                times.push(s);
                sum += s;
            }
            per_episode.push(sum);
        }
        let n = times.len().max(1) as f64;
        out.push(PolicyCost {
            policy: name.clone(),
            episodes: runs.len(),
            keyposes: times.len(),
            per_keypose_s: (
                times.iter().sum::<f64>() / n,
                times.iter().cloned().fold(f64::INFINITY, f64::min),
                times.iter().cloned().fold(0.0, f64::max),
            ),
            per_keypose_cpu_s: cpu / n,
            per_episode_s: per_episode.iter().sum::<f64>() / per_episode.len().max(1) as f64,
        });
    }
    Ok(out)
}
