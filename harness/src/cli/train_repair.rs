//! `harness train-repair`: trains the learned depth repair on `harness repair-data`'s views.

use super::training::{finish, stopped, Bar};
use anyhow::Result;
use clap::Args;
use harness::records::DirLock;
use repair_net::data::load_split;
use repair_net::train::{work_dir, EpochLog, TrainConfig};
use std::collections::BTreeMap;
use std::path::PathBuf;

#[derive(Args)]
pub struct TrainRepairArgs {
    /// A directory `harness repair-data` wrote (its train and val splits are used).
    #[arg(long)]
    pub data: PathBuf,
    /// The weights file to write (safetensors). The checkpoint, written after every epoch and on a stop
    /// (SIGINT, SIGTERM), is in `<out>.train/`; a rerun with the same options resumes from it.
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[arg(long, default_value_t = 30)]
    pub epochs: usize,
    #[arg(long, default_value_t = 500)]
    pub steps_per_epoch: usize,
    /// Crops per step.
    #[arg(long, default_value_t = 8)]
    pub batch: usize,
    /// Side of the square training crops, pixels (a multiple of 64).
    #[arg(long, default_value_t = 128)]
    pub crop: usize,
    /// Peak learning rate (AdamW; linear warm-up, then cosine decay to --lr-final).
    #[arg(long, default_value_t = 1e-3)]
    pub lr: f64,
    #[arg(long, default_value_t = 2e-5)]
    pub lr_final: f64,
    #[arg(long, default_value_t = 200)]
    pub warmup_steps: usize,
    #[arg(long, default_value_t = 1e-4)]
    pub weight_decay: f64,
    /// λ of the loss mean((1 + λ·removed)·|pred − truth|): the extra weight of pixels the corruption removed.
    #[arg(long, default_value_t = 4.0)]
    pub corrupted_weight: f32,
    /// Train on every k-th training view (1: all; training holds about 1.6 MB per 256² view with two
    /// corruptions).
    #[arg(long, default_value_t = 1)]
    pub train_stride: usize,
    /// Validate on every k-th validation view after each epoch.
    #[arg(long, default_value_t = 8)]
    pub val_stride: usize,
    /// Train and validate on these corruptions of the data's pool only (their names in its meta.json, e.g.
    /// paper:1,paper:4; default: all of them).
    #[arg(long, value_delimiter = ',')]
    pub corruptions: Vec<String>,
    /// Encoder widths of the five scales (the paper's: 24,48,48,96,96).
    #[arg(long, value_delimiter = ',', default_values_t = [24, 48, 48, 96, 96])]
    pub widths: Vec<usize>,
    /// Start from these weights (a fine-tune) instead of the seed's initialisation; they must be of the
    /// architecture --widths names. Their training config and command are kept in the output's metadata.
    #[arg(long)]
    pub init: Option<PathBuf>,
    #[arg(long)]
    pub no_progress: bool,
}

pub fn run(a: TrainRepairArgs) -> Result<()> {
    let widths: [usize; 5] = a
        .widths
        .clone()
        .try_into()
        .map_err(|_| anyhow::anyhow!("--widths takes five widths, e.g. 24,48,48,96,96"))?;
    let cfg = TrainConfig {
        arch: repair_net::Arch {
            widths,
            ..Default::default()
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
        crop: a.crop,
        corrupted_weight: a.corrupted_weight,
        train_stride: a.train_stride,
        val_stride: a.val_stride,
        corruptions: a.corruptions.clone(),
        init: a.init.clone(),
    };
    cfg.check()?;
    // Two trainings of one output would overwrite each other's checkpoint: the lock refuses the second.
    let _lock = DirLock::acquire(&work_dir(&a.out))?;
    // Read (and refuse) the --init weights before the data, which takes minutes to load.
    let start = repair_net::train::initial_weights(&cfg)?;
    let t0 = std::time::Instant::now();
    eprintln!("train-repair: loading {} …", a.data.display());
    let keep = repair_net::data::corruption_ids(&repair_net::data::read_meta(&a.data)?, &a.corruptions)?;
    let train = load_split(&a.data, "train", cfg.train_stride, &keep)?;
    let val = load_split(&a.data, "val", cfg.val_stride, &keep)?;
    eprintln!(
        "train-repair: {} training and {} validation views of {}×{} loaded and pre-filled in {:.0} s; {} \
         parameters; {} steps of {} crops of {}²",
        train.views.len(),
        val.views.len(),
        train.width,
        train.height,
        t0.elapsed().as_secs_f64(),
        cfg.arch.n_params(),
        cfg.schedule.total_steps(),
        cfg.schedule.batch,
        cfg.crop
    );
    let meta = &train.meta;
    let mut extra = BTreeMap::new();
    extra.insert("command".into(), std::env::args().collect::<Vec<_>>().join(" "));
    extra.insert("data_command".into(), meta["command"].to_string());
    extra.insert("data_format".into(), meta["format"].to_string());
    extra.insert("data_split_rule".into(), meta["split_rule"].to_string());
    extra.insert("data_corruptions".into(), meta["corruptions"].to_string());
    extra.insert("harness_version".into(), env!("CARGO_PKG_VERSION").into());
    // A fine-tune's provenance: the start's own training, so its weights can be remade too.
    for key in ["command", "data_command", "train_config", "train_log"] {
        if let (Some(_), Some(v)) = (&cfg.init, start.metadata.get(key)) {
            extra.insert(format!("init_{key}"), v.clone());
        }
    }
    let epoch_line = |l: &EpochLog| {
        format!(
            "epoch {:>3} (step {}): train loss {:.4} · val loss {:.4} · val MAE on removed pixels {:.4} m \
             (its RGB-guided pre-fill {:.4} m) · {:.0} s",
            l.epoch,
            l.step,
            l.train_loss,
            l.val_loss,
            l.val_mae_removed,
            l.val_mae_removed_prefill,
            l.seconds
        )
    };
    let mut progress = Bar::new(
        "train-repair",
        cfg.schedule.total_steps(),
        a.no_progress,
        epoch_line,
    );
    let trained = repair_net::train(&cfg, &train, &val, &a.out, &extra, &mut progress).map_err(stopped)?;
    progress.finish();
    let doc = serde_json::json!({
        "weights": a.out.display().to_string(),
        "config": cfg,
        "epochs": trained.log,
        "metadata": trained.weights.metadata,
        "seconds": t0.elapsed().as_secs_f64(),
    });
    finish("train-repair", &a.out, cfg.arch.n_params(), doc, t0)
}
