//! The timing behind `harness bench-depth`: the per-view cost of each corruption model, each preset and
//! each repair method over a set of views (the harness feeds real renders along expert episodes; any views
//! do), one thread. A model is timed through `corrupt_view`, so its cost includes the stage's fixed work
//! (copying the clean depth, recording masks, recomputing the point cloud); the `(stage overhead)` row is
//! that fixed work alone (an empty model list is skipped, so it is measured with a hole rate of 0). Costs are
//! reported as wall time and as CPU time (this thread's; the process's for the repairs, since a learned
//! repair's network runs on a thread of its own): on a shared machine the wall time includes waiting for a
//! core, the CPU time is the one-core cost.

use crate::corrupt::{corrupt_view, MaterialTags, Spec};
use crate::repair::{Repair, RepairInput};
use anyhow::Result;
use contract::CameraObservation;
use std::time::Instant;

/// One model per row, with the parameters of the presets.
pub const BENCH_MODELS: &[&str] = &[
    "holes:0",
    "range:d435",
    "material:reflective=0.5:transparent=1",
    "shadow:d435",
    "edge:0.02:drop=0.5:fly=0.1",
    "axial:d435",
    "quant:d435",
    "holes:0.01",
    "blocks:5x(28-60px)",
];
pub const BENCH_PRESETS: &[&str] = &["paper", "d405", "d435", "realsense"];

/// The CPU time of a clock (`CLOCK_THREAD_CPUTIME_ID`, `CLOCK_PROCESS_CPUTIME_ID`), seconds.
fn cpu_clock_s(clock: libc::clockid_t) -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime only writes the timespec it is given.
    let rc = unsafe { libc::clock_gettime(clock, &mut ts) };
    if rc != 0 {
        return f64::NAN;
    }
    ts.tv_sec as f64 + 1e-9 * ts.tv_nsec as f64
}

/// CPU time consumed by the calling thread, seconds.
pub fn thread_cpu_s() -> f64 {
    cpu_clock_s(libc::CLOCK_THREAD_CPUTIME_ID)
}

/// CPU time consumed by the whole process (every thread), seconds.
pub fn process_cpu_s() -> f64 {
    cpu_clock_s(libc::CLOCK_PROCESS_CPUTIME_ID)
}

/// Wall and process-CPU time of one call (a learned repair runs on a thread of its own; nothing else runs
/// while a repair is timed).
pub fn timed_process<T>(f: impl FnOnce() -> T) -> (T, f64, f64) {
    let (t0, c0) = (Instant::now(), process_cpu_s());
    let r = f();
    (r, t0.elapsed().as_secs_f64(), process_cpu_s() - c0)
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
    /// Where the views come from, for the report (e.g. "real renders along expert episodes").
    pub source: String,
    pub views: usize,
    pub reps: usize,
    pub width: usize,
    pub height: usize,
    pub repair_input: String,
    pub rows: Vec<BenchRow>,
}

/// Mean wall and CPU milliseconds of `f` over every view, `reps` times.
fn per_view(
    views: &[CameraObservation],
    reps: usize,
    mut f: impl FnMut(usize, usize, &CameraObservation) -> Result<(f64, f64)>,
) -> Result<(f64, f64)> {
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

/// The seed of a model's stream when view `view` is corrupted in repetition `rep`: `seeds(rep, view,
/// camera, model)`. The repairs run on the views as corrupted with `rep` 0.
pub type BenchSeeds<'a> = dyn Fn(u64, u64, &str, &str) -> u64 + 'a;

fn time_corruption(
    views: &[CameraObservation],
    spec: &Spec,
    tags: &MaterialTags,
    reps: usize,
    seeds: &BenchSeeds<'_>,
) -> Result<(f64, f64)> {
    per_view(views, reps, |r, i, v| {
        let mut view = v.clone();
        let (res, w, c) = timed(|| {
            corrupt_view(
                &mut view,
                spec.models_for(&v.name),
                &|cam, model| seeds(r as u64, i as u64, cam, model),
                tags,
            )
        });
        res.map(|_| (w, c))
    })
}

/// Times every model of `BENCH_MODELS`, every preset of `BENCH_PRESETS` and every repair of `repairs` over
/// `views` (clean renders with segmentation, for the material model), `reps` times; the repairs run on the
/// views corrupted by `repair_input`, timed as process CPU time (a learned repair's forward pass runs on a
/// thread of its own). `valid_cameras` are the names a spec's camera patterns may use.
pub fn run_depth_bench(
    views: &[CameraObservation],
    tags: &MaterialTags,
    valid_cameras: &[&str],
    reps: usize,
    repair_input: &Spec,
    repairs: &[Repair],
    seeds: &BenchSeeds<'_>,
) -> Result<DepthBench> {
    anyhow::ensure!(!views.is_empty(), "no views were rendered");
    let mut rows = Vec::new();
    for (kind, list) in [("model", BENCH_MODELS), ("preset", BENCH_PRESETS)] {
        for text in list.iter() {
            let spec = Spec::parse(text, valid_cameras)?;
            let name = if *text == "holes:0" {
                "(stage overhead)".to_string()
            } else {
                text.to_string()
            };
            let (wall_ms_per_view, cpu_ms_per_view) = time_corruption(views, &spec, tags, reps, seeds)?;
            rows.push(BenchRow {
                kind,
                name,
                wall_ms_per_view,
                cpu_ms_per_view,
            });
        }
    }
    // Repairs run on corrupted views, as a policy would get them.
    let mut corrupted = views.to_vec();
    for (i, v) in corrupted.iter_mut().enumerate() {
        let models = repair_input.models_for(&v.name);
        corrupt_view(v, models, &|cam, model| seeds(0, i as u64, cam, model), tags)?;
    }
    for method in repairs {
        let (wall_ms_per_view, cpu_ms_per_view) = per_view(&corrupted, reps, |_, _, v| {
            let invalid: Vec<bool> = v.depth.iter().map(|&z| z <= 0.0).collect();
            let input = RepairInput {
                width: v.width,
                height: v.height,
                depth: &v.depth,
                rgb: &v.rgb,
                invalid: &invalid,
            };
            let (out, w, c) = timed_process(|| method.repair(&input));
            std::hint::black_box(out);
            Ok((w, c))
        })?;
        rows.push(BenchRow {
            kind: "repair",
            name: method.name(),
            wall_ms_per_view,
            cpu_ms_per_view,
        });
    }
    Ok(DepthBench {
        source: String::new(),
        views: views.len(),
        reps,
        width: views[0].width,
        height: views[0].height,
        repair_input: repair_input.text.clone(),
        rows,
    })
}

impl DepthBench {
    pub fn print(&self) {
        println!(
            "bench-depth: {} views of {}×{} px ({}), {} repetitions, one thread; repairs on `{}`-corrupted views",
            self.views, self.width, self.height, self.source, self.reps, self.repair_input
        );
        println!(
            "  {:<8} {:<44} {:>12} {:>12}",
            "kind", "name", "CPU ms/view", "wall ms/view"
        );
        for r in &self.rows {
            println!(
                "  {:<8} {:<44} {:>12.3} {:>12.3}",
                r.kind, r.name, r.cpu_ms_per_view, r.wall_ms_per_view
            );
        }
    }
}
