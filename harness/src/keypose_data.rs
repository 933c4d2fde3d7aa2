//! The learned keypose policy's training data: a 3DFA export (`harness collect --format 3dfa`) read as it
//! is written, each keyframe row made the observation `offline-eval` hands a policy (cameras with their
//! point clouds, proprioception, the demo's instruction, the keyframe index) and then the network's input
//! (`keypose_net::Input::of_observation`, the function a run's observations go through), with the keypose
//! the expert commanded as its target (`action_commanded`; in an export made before that array existed,
//! `action`, which then held the commanded keypose).
//!
//! The zarr is read one demo at a time (its rows), so a large export never sits in memory as images: only
//! the samples' points are kept.

use crate::dataset::{read_info, CollectInfo, DemoRecord, Format, Zarr3dfaData};
use crate::offline::{rows_of, Arrays};
use anyhow::{bail, Context, Result};
use contract::Observation;
use keypose_net::{Input, InputSpec, Sample};
use rayon::prelude::*;
use std::path::Path;

/// A dataset's samples and where they came from.
pub struct Samples {
    pub samples: Vec<Sample>,
    /// The demos read, in `demos.jsonl` order.
    pub demos: Vec<DemoRecord>,
    pub info: CollectInfo,
    /// The targets are `action_commanded` (false: the export predates it, and `action` is the commanded
    /// keypose).
    pub commanded: bool,
}

/// Reads the 3dfa export in `dir`: the demos of `tasks` (all of the export's when empty) that `keep`
/// accepts (given the demo and its index among its task's demos), each row a sample of `spec`'s input.
/// `progress` is told each demo read.
pub fn read_samples(
    dir: &Path,
    spec: &InputSpec,
    tasks: &[String],
    keep: &dyn Fn(&DemoRecord, usize) -> bool,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Samples> {
    let (info, demos) = read_info(dir)?;
    if info.format != Format::Dfa3 {
        bail!(
            "{} holds a {:?} dataset; the learned policy trains on a 3dfa one (harness collect --format 3dfa)",
            dir.display(),
            info.format
        );
    }
    for t in tasks {
        if !info.tasks.iter().any(|c| &c.task == t) {
            bail!(
                "{} has no demos of {t} (its tasks: {})",
                dir.display(),
                info.tasks
                    .iter()
                    .map(|c| c.task.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
    }
    for c in &spec.cameras {
        if !info.cameras.contains(c) {
            bail!(
                "{} was collected with the cameras {}, not {c} (the input needs {})",
                dir.display(),
                info.cameras.join(", "),
                spec.cameras.join(", ")
            );
        }
    }
    let zarr = dir.join(format!("{}.zarr", info.split));
    let mut index = std::collections::BTreeMap::<&str, usize>::new();
    let chosen: Vec<&DemoRecord> = demos
        .iter()
        .filter(|d| {
            let i = index.entry(&d.task).or_default();
            *i += 1;
            (tasks.is_empty() || tasks.contains(&d.task)) && keep(d, *i - 1)
        })
        .collect();
    let mut samples = Vec::new();
    let mut commanded = true;
    for (k, demo) in chosen.iter().enumerate() {
        progress(k, chosen.len());
        let (first, rows) = (demo.first_row, demo.rows);
        let data = Zarr3dfaData::read_rows(&zarr, first, first + rows)
            .with_context(|| format!("reading rows {first}…{} of {}", first + rows, zarr.display()))?;
        if data.shape("rgb").first() != Some(&(rows as usize)) {
            bail!(
                "{}: demo {} of {} claims rows {first}…{} the zarr does not hold",
                zarr.display(),
                demo.episode,
                demo.task,
                first + rows
            );
        }
        let arrays = Arrays::new(&data);
        commanded &= arrays.has_commanded;
        let local = DemoRecord {
            first_row: 0,
            ..(*demo).clone()
        };
        let rows = rows_of(&arrays, &local, &info.cameras, true);
        let made: Vec<Result<Sample, String>> = rows
            .into_par_iter()
            .enumerate()
            .map(|(step, row)| {
                let obs = Observation {
                    task: demo.task.clone(),
                    variation: demo.variation,
                    episode: demo.episode,
                    step: step as u32,
                    instruction: demo.instruction.clone(),
                    cameras: row.cameras,
                    proprio: row.proprio,
                    expert: None,
                };
                let input = Input::of_observation(&obs, spec)?;
                let c = &row.commanded;
                Ok(Sample {
                    task: demo.task.clone(),
                    input,
                    target: [c[..8].try_into().unwrap(), c[8..].try_into().unwrap()],
                })
            })
            .collect();
        for (step, s) in made.into_iter().enumerate() {
            samples
                .push(s.map_err(|e| anyhow::anyhow!("{} demo {} row {step}: {e}", demo.task, demo.episode))?);
        }
    }
    progress(chosen.len(), chosen.len());
    Ok(Samples {
        samples,
        demos: chosen.into_iter().cloned().collect(),
        info,
        commanded,
    })
}

/// The held-out rule of `--val-every K`: a task's demo i (0-based, in `demos.jsonl` order) validates when
/// i mod K = K − 1, so every K-th demo of each task does.
pub fn is_held_out(index: usize, every: usize) -> bool {
    every > 0 && index % every == every - 1
}
