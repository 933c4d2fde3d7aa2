//! `harness train-policy`: trains the learned keypose policy on a 3dfa export (`harness collect --format
//! 3dfa`).

use super::training::{finish, stopped, Bar};
use anyhow::{bail, Result};
use clap::Args;
use harness::keypose_data::{is_held_out, read_samples, Samples};
use harness::records::DirLock;
use keypose_net::train::{work_dir, EpochLog, TrainConfig};
use keypose_net::{Arch, InputSpec};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[derive(Args)]
pub struct TrainPolicyArgs {
    /// A directory `harness collect --format 3dfa` wrote.
    #[arg(long)]
    pub dataset: PathBuf,
    /// The weights file to write (safetensors), with its training log beside it (<out> with the extension
    /// .json). The checkpoint, written after every epoch and on a stop (SIGINT, SIGTERM), is in
    /// `<out>.train/`; a rerun with the same options resumes from it.
    #[arg(long)]
    pub out: PathBuf,
    /// Train on these tasks' demos only (comma-separated; default: all of the dataset's).
    #[arg(long, value_delimiter = ',')]
    pub tasks: Vec<String>,
    /// Validate on every K-th demo of each task (the task's demos i with i mod K = K − 1, in demos.jsonl
    /// order), trained on the others.
    #[arg(long, default_value_t = 10)]
    pub val_every: usize,
    /// Validate on this 3dfa export instead (all its demos of the trained tasks); every demo of --dataset
    /// trains.
    #[arg(long, conflicts_with = "val_every")]
    pub val_dataset: Option<PathBuf>,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[arg(long, default_value_t = 20)]
    pub epochs: usize,
    #[arg(long, default_value_t = 1000)]
    pub steps_per_epoch: usize,
    /// Samples (keyframe rows) per step.
    #[arg(long, default_value_t = 16)]
    pub batch: usize,
    /// Peak learning rate (AdamW; linear warm-up, then cosine decay to --lr-final).
    #[arg(long, default_value_t = 1e-3)]
    pub lr: f64,
    #[arg(long, default_value_t = 1e-5)]
    pub lr_final: f64,
    #[arg(long, default_value_t = 200)]
    pub warmup_steps: usize,
    #[arg(long, default_value_t = 1e-4)]
    pub weight_decay: f64,
    /// Points per observation (the voxel grid's cells kept).
    #[arg(long, default_value_t = 1024)]
    pub points: usize,
    /// Side of the voxel grid's cells, m.
    #[arg(long, default_value_t = 0.01)]
    pub voxel: f32,
    /// Width of the per-point features.
    #[arg(long, default_value_t = 128)]
    pub width: usize,
    /// Global-feature blocks.
    #[arg(long, default_value_t = 2)]
    pub blocks: usize,
    /// σ of the position labels (m): a point's label ∝ exp(−d²/2σ²) of its distance d to the target.
    #[arg(long, default_value_t = 0.025)]
    pub sigma: f32,
    /// Augmentation: a yaw uniform in ±this (degrees) about the vertical axis through the workspace's centre.
    #[arg(long, default_value_t = 5.0)]
    pub yaw: f32,
    /// Augmentation: a shift uniform in ±this (m) along each axis.
    #[arg(long, default_value_t = 0.025)]
    pub shift: f32,
    #[arg(long)]
    pub no_progress: bool,
}

/// The samples of `dir` that `keep` accepts, read with a line of progress per 10% of the demos.
fn read(
    dir: &Path,
    spec: &InputSpec,
    tasks: &[String],
    keep: &dyn Fn(&harness::dataset::DemoRecord, usize) -> bool,
    what: &str,
) -> Result<Samples> {
    let t0 = std::time::Instant::now();
    let mut shown = usize::MAX;
    let s = read_samples(dir, spec, tasks, keep, &mut |k, n| {
        let tenth = 10 * k / n.max(1);
        if tenth != shown {
            shown = tenth;
            eprintln!("train-policy: {what}: {k}/{n} demos of {} read", dir.display());
        }
    })?;
    eprintln!(
        "train-policy: {what}: {} samples of {} demos in {:.0} s",
        s.samples.len(),
        s.demos.len(),
        t0.elapsed().as_secs_f64()
    );
    Ok(s)
}

pub fn run(a: TrainPolicyArgs) -> Result<()> {
    let mut cfg = TrainConfig {
        arch: Arch {
            width: a.width,
            blocks: a.blocks,
            input: InputSpec {
                points: a.points,
                voxel: a.voxel,
                ..InputSpec::default()
            },
            ..Arch::default()
        },
        schedule: nn::Schedule {
            seed: a.seed,
            epochs: a.epochs,
            steps_per_epoch: a.steps_per_epoch,
            batch: a.batch,
            lr: a.lr,
            lr_final: a.lr_final,
            warmup_steps: a.warmup_steps,
            weight_decay: a.weight_decay,
        },
        sigma: a.sigma,
        yaw_deg: a.yaw,
        shift: a.shift,
        ..TrainConfig::default()
    };
    cfg.check()?;
    if a.val_every < 2 && a.val_dataset.is_none() {
        bail!("--val-every must be at least 2 (1 would hold out every demo)");
    }
    // Two trainings of one output would overwrite each other's checkpoint: the lock refuses the second.
    let _lock = DirLock::acquire(&work_dir(&a.out))?;
    let t0 = std::time::Instant::now();
    let spec = cfg.arch.input.clone();
    let every = a.val_every;
    let (train, val, split_rule) = match &a.val_dataset {
        None => (
            read(
                &a.dataset,
                &spec,
                &a.tasks,
                &|_, i| !is_held_out(i, every),
                "training",
            )?,
            read(
                &a.dataset,
                &spec,
                &a.tasks,
                &|_, i| is_held_out(i, every),
                "validation",
            )?,
            format!(
                "the demos i of each task of {} with i mod {every} = {} (demos.jsonl order) validate",
                a.dataset.display(),
                every - 1
            ),
        ),
        Some(v) => (
            read(&a.dataset, &spec, &a.tasks, &|_, _| true, "training")?,
            read(v, &spec, &a.tasks, &|_, _| true, "validation")?,
            format!(
                "every demo of {} trains, every demo of {} validates",
                a.dataset.display(),
                v.display()
            ),
        ),
    };
    if val.samples.is_empty() {
        bail!(
            "no validation demos ({split_rule}; the dataset has {} demos of the trained tasks): collect more \
             episodes, lower --val-every or give --val-dataset",
            train.demos.len()
        );
    }
    cfg.arch.vocabulary =
        keypose_net::input::vocabulary(train.samples.iter().map(|s| s.input.instruction.as_str()));
    let targets = if train.commanded {
        "action_commanded: the keypose the expert commanded"
    } else {
        "action: the keypose the expert commanded (an export made before action_commanded existed)"
    };
    eprintln!(
        "train-policy: {} training and {} validation samples; {} parameters; {} steps of {} samples; \
         targets: {targets}",
        train.samples.len(),
        val.samples.len(),
        nn::Architecture::n_params(&cfg.arch),
        cfg.schedule.total_steps(),
        cfg.schedule.batch
    );
    let command = std::env::args().collect::<Vec<_>>().join(" ");
    let collect = serde_json::to_string(&train.info)?;
    let mut extra = BTreeMap::new();
    extra.insert("command".into(), command.clone());
    extra.insert("dataset".into(), a.dataset.display().to_string());
    extra.insert("dataset_collect".into(), collect);
    extra.insert("split_rule".into(), split_rule.clone());
    extra.insert("targets".into(), targets.into());
    extra.insert("harness_version".into(), env!("CARGO_PKG_VERSION").into());
    let epoch_line = |l: &EpochLog| {
        format!(
            "epoch {:>3} (step {}): train loss {:.4} · val loss {:.4} · val pos_l2 {:.4} m, pos_acc {:.1}%, \
             rot_l1 {:.4}, rot_acc {:.1}%, gripper {:.1}% · {:.0} s",
            l.epoch,
            l.step,
            l.train_loss,
            l.val_loss,
            l.val.pos_l2,
            100.0 * l.val.pos_acc,
            l.val.rot_l1,
            100.0 * l.val.rot_acc,
            100.0 * l.val.gripper_acc,
            l.seconds
        )
    };
    let mut progress = Bar::new(
        "train-policy",
        cfg.schedule.total_steps(),
        a.no_progress,
        epoch_line,
    );
    let trained = keypose_net::train(&cfg, &train.samples, &val.samples, &a.out, &extra, &mut progress)
        .map_err(stopped)?;
    progress.finish();
    let doc = serde_json::json!({
        "weights": a.out.display().to_string(),
        "command": command,
        "config": cfg,
        "epochs": trained.log,
        "dataset": a.dataset.display().to_string(),
        "collect": train.info,
        "split_rule": split_rule,
        "targets": targets,
        "samples": {"train": train.samples.len(), "val": val.samples.len()},
        "demos": {"train": train.demos.len(), "val": val.demos.len()},
        "seconds": t0.elapsed().as_secs_f64(),
    });
    finish(
        "train-policy",
        &a.out,
        nn::Architecture::n_params(&cfg.arch),
        doc,
        t0,
    )
}
