//! `harness bench-depth`: real renders (views along expert episodes) fed to the depth crate's timing of
//! every corruption model, preset and repair method (`depth::bench`).

use crate::corruption::StepKey;
use crate::depth_eval::for_each_expert_observation;
use anyhow::Result;
use contract::CameraObservation;
use depth::bench::DepthBench;
use depth::{MaterialTags, Spec};
use records::{RunConfig, ALL_CAMERAS};
use std::sync::{Arc, Mutex};
use tasks::TaskSpec;

/// Renders views along `episodes` expert episodes, then times everything `reps` times over them. View i of
/// repetition r is corrupted with the seeds of run seed r, task "bench", episode i, step 0.
pub fn run_depth_bench(
    task: &'static TaskSpec,
    config: &RunConfig,
    episodes: u64,
    reps: usize,
    repair_input: &Spec,
    repairs: &[depth::repair::Repair],
) -> Result<DepthBench> {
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
    let seeds = |rep: u64, view: u64, camera: &str, model: &str| {
        StepKey {
            run_seed: rep,
            task: "bench",
            episode: view,
            step: 0,
        }
        .seed(camera, model)
    };
    let mut bench =
        depth::bench::run_depth_bench(&views, &tags, ALL_CAMERAS, reps, repair_input, repairs, &seeds)?;
    bench.source = "real renders along expert episodes".into();
    Ok(bench)
}
