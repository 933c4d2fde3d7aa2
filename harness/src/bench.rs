//! `harness bench`: per-episode time split into physics, rendering, IK/control, policy and records, and the
//! harness's overhead as a ratio against the very same mj_step and render calls issued bare from Python
//! (measured in the same process, right after each episode, so machine noise hits both alike).

use crate::episode::Worker;
use crate::records::RunConfig;
use crate::timing::Timings;
use anyhow::Result;
use std::io::Write;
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
}

impl BenchReport {
    pub fn overhead_ratio(&self) -> f64 {
        self.wall_s / (self.bare_physics_s + self.bare_render_s)
    }
    pub fn print(&self, task: &str) {
        let n = self.episodes as f64;
        let per = |x: f64| 1000.0 * x / n;
        let s = &self.stages;
        let other = self.wall_s - (s.physics_s + s.render_s + s.control_s + s.policy_s + s.records_s);
        println!("bench: {task}, {} episodes (oracle, {} views RGB-D rendered at every keypose), {} successes", self.episodes, self.views, self.successes);
        println!("  per episode            ms");
        println!("  physics (mj_step)  {:>9.1}   ({} steps/episode, {:.1} µs/step)", per(s.physics_s), self.mj_steps / self.episodes, 1e6 * s.physics_s / self.mj_steps as f64);
        println!("  rendering+pcd      {:>9.1}   ({} render calls/episode)", per(s.render_s), self.render_calls / self.episodes);
        println!("  IK/control         {:>9.1}", per(s.control_s));
        println!("  policy             {:>9.1}", per(s.policy_s));
        println!("  records            {:>9.1}", per(s.records_s));
        println!("  other (state, setup) {:>7.1}", per(other));
        println!("  total              {:>9.1}", per(self.wall_s));
        println!("  bare mj_step       {:>9.1}", per(self.bare_physics_s));
        println!("  bare render        {:>9.1}", per(self.bare_render_s));
        println!("  overhead ratio (harness episode / same calls bare): {:.3}", self.overhead_ratio());
    }
}

pub fn run_bench(spec: &'static TaskSpec, config: &RunConfig, episodes: usize) -> Result<BenchReport> {
    let policy = policy::make_builtin("oracle").expect("oracle is built in");
    let mut w = Worker::new(spec, policy, config, true)?;
    let views = w.cameras.len();
    let mut rep = BenchReport { episodes, successes: 0, wall_s: 0.0, stages: Timings::default(), bare_physics_s: 0.0, bare_render_s: 0.0, mj_steps: 0, render_calls: 0, views };
    let mut sink = tempfile_sink()?;
    for ep in 0..episodes as u64 {
        w.exec.step_log = Some(Default::default());
        let t0 = Instant::now();
        let rec = w.run_episode(ep)?;
        let t_rec = Instant::now();
        let mut line = serde_json::to_string(&rec)?;
        line.push('\n');
        sink.write_all(line.as_bytes())?;
        sink.flush()?;
        let records_s = t_rec.elapsed().as_secs_f64();
        rep.wall_s += t0.elapsed().as_secs_f64();
        rep.stages.add(&rec.timings);
        rep.stages.records_s += records_s;
        rep.successes += rec.success as usize;
        let log = w.exec.step_log.take().unwrap_or_default();
        rep.mj_steps += log.chunks.iter().sum::<usize>();
        rep.render_calls += rec.keyposes as usize;
        let (p, r) = w.sim.bare_replay(&log.qpos, &log.qvel, &log.ctrls, &log.chunks, rec.keyposes as usize, &w.cameras)?;
        rep.bare_physics_s += p;
        rep.bare_render_s += r;
    }
    Ok(rep)
}

fn tempfile_sink() -> Result<std::fs::File> {
    let path = std::env::temp_dir().join(format!("harness-bench-{}.jsonl", std::process::id()));
    let f = std::fs::OpenOptions::new().create(true).truncate(true).write(true).open(&path)?;
    let _ = std::fs::remove_file(&path);
    Ok(f)
}
