//! `harness bench-depth`: the per-view cost of each corruption model, each preset and each repair method,
//! on real renders (views along expert episodes), one thread. A model is timed through `corrupt_view`, so
//! its cost includes the stage's fixed work (copying the clean depth, recording masks, recomputing the
//! point cloud); the `(stage overhead)` row is that fixed work alone (an empty model list is skipped, so it
//! is measured with a hole rate of 0). Costs are reported as wall time and as this thread's CPU time: on a
//! shared machine the wall time includes waiting for a core, the CPU time is the one-core cost.

use super::{corrupt_view, view_seed, MaterialTags, Spec};
use crate::depth_eval::for_each_expert_observation;
use crate::observe::ALL_CAMERAS;
use crate::records::RunConfig;
use anyhow::Result;
use policy::repair::{Repair, RepairInput, REPAIR_METHODS};
use contract::CameraObservation;
use std::sync::{Arc, Mutex};
use std::time::Instant;
use tasks::TaskSpec;

/// One model per row, with the parameters of the presets.
pub const BENCH_MODELS: &[&str] = &["holes:0", "range:d435", "material:reflective=0.5:transparent=1", "shadow:d435", "edge:0.02:drop=0.5:fly=0.1", "axial:d435", "quant:d435", "holes:0.01", "blocks:5x(28-60px)"];
pub const BENCH_PRESETS: &[&str] = &["paper", "d405", "d435", "realsense"];

/// CPU time consumed by the calling thread, seconds.
pub fn thread_cpu_s() -> f64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime only writes the timespec it is given.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if rc != 0 {
        return f64::NAN;
    }
    ts.tv_sec as f64 + 1e-9 * ts.tv_nsec as f64
}

/// Wall and thread-CPU time of one call.
pub fn timed<T>(f: impl FnOnce() -> T) -> (T, f64, f64) {
    let (t0, c0) = (Instant::now(), thread_cpu_s());
    let r = f();
    (r, t0.elapsed().as_secs_f64(), thread_cpu_s() - c0)
}

pub struct BenchRow {
    pub kind: &'static str,
    pub name: String,
    pub wall_ms_per_view: f64,
    pub cpu_ms_per_view: f64,
}

pub struct DepthBench {
    pub views: usize,
    pub reps: usize,
    pub width: usize,
    pub height: usize,
    pub repair_input: String,
    pub rows: Vec<BenchRow>,
}

/// Mean wall and CPU milliseconds of `f` over every view, `reps` times.
fn per_view(views: &[CameraObservation], reps: usize, mut f: impl FnMut(usize, usize, &CameraObservation) -> Result<(f64, f64)>) -> Result<(f64, f64)> {
    let (mut wall, mut cpu) = (0.0, 0.0);
    for r in 0..reps {
        for (i, v) in views.iter().enumerate() {
            let (w, c) = f(r, i, v)?;
            wall += w;
            cpu += c;
        }
    }
    let n = (reps * views.len()) as f64;
    Ok((1000.0 * wall / n, 1000.0 * cpu / n))
}

fn time_corruption(views: &[CameraObservation], spec: &Spec, tags: &MaterialTags, reps: usize) -> Result<(f64, f64)> {
    per_view(views, reps, |r, i, v| {
        let mut view = v.clone();
        let seed = view_seed(r as u64, "bench", i as u64, &v.name, 0);
        let (res, w, c) = timed(|| corrupt_view(&mut view, spec.models_for(&v.name), seed, tags));
        res.map(|_| (w, c))
    })
}

/// Renders views along `episodes` expert episodes, then times everything `reps` times over them.
pub fn run_depth_bench(task: &'static TaskSpec, config: &RunConfig, episodes: u64, reps: usize, repair_input: &Spec) -> Result<DepthBench> {
    let mut config = config.clone();
    config.segmentation = true;
    let collected: Arc<Mutex<(Vec<CameraObservation>, MaterialTags)>> = Arc::default();
    let sink = collected.clone();
    for_each_expert_observation(
        task,
        &config,
        episodes,
        Box::new(move |obs, tags| {
            let mut c = sink.lock().unwrap();
            c.0.extend(obs.cameras.iter().cloned());
            c.1 = tags.clone();
            Ok(())
        }),
    )?;
    let (views, tags) = std::mem::take(&mut *collected.lock().unwrap());
    anyhow::ensure!(!views.is_empty(), "no views were rendered");
    let mut rows = Vec::new();
    for (kind, list) in [("model", BENCH_MODELS), ("preset", BENCH_PRESETS)] {
        for text in list.iter() {
            let spec = Spec::parse(text, ALL_CAMERAS)?;
            let name = if *text == "holes:0" { "(stage overhead)".to_string() } else { text.to_string() };
            let (wall_ms_per_view, cpu_ms_per_view) = time_corruption(&views, &spec, &tags, reps)?;
            rows.push(BenchRow { kind, name, wall_ms_per_view, cpu_ms_per_view });
        }
    }
    // Repairs run on corrupted views, as a policy would get them.
    let mut corrupted = views.clone();
    for (i, v) in corrupted.iter_mut().enumerate() {
        corrupt_view(v, repair_input.models_for(&v.name.clone()), view_seed(0, "bench", i as u64, &v.name.clone(), 0), &tags)?;
    }
    for name in REPAIR_METHODS {
        let method = Repair::parse(name).map_err(anyhow::Error::msg)?;
        let (wall_ms_per_view, cpu_ms_per_view) = per_view(&corrupted, reps, |_, _, v| {
            let invalid: Vec<bool> = v.depth.iter().map(|&z| z <= 0.0).collect();
            let input = RepairInput { width: v.width, height: v.height, depth: &v.depth, rgb: &v.rgb, invalid: &invalid };
            let (out, w, c) = timed(|| method.repair(&input));
            std::hint::black_box(out);
            Ok((w, c))
        })?;
        rows.push(BenchRow { kind: "repair", name: name.to_string(), wall_ms_per_view, cpu_ms_per_view });
    }
    Ok(DepthBench { views: views.len(), reps, width: config.render.width, height: config.render.height, repair_input: repair_input.text.clone(), rows })
}

impl DepthBench {
    pub fn print(&self) {
        println!(
            "bench-depth: {} real views of {}×{} px (expert episodes), {} repetitions, one thread; repairs on `{}`-corrupted views",
            self.views, self.width, self.height, self.reps, self.repair_input
        );
        println!("  {:<8} {:<44} {:>12} {:>12}", "kind", "name", "CPU ms/view", "wall ms/view");
        for r in &self.rows {
            println!("  {:<8} {:<44} {:>12.3} {:>12.3}", r.kind, r.name, r.cpu_ms_per_view, r.wall_ms_per_view);
        }
    }
}
