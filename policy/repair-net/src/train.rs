//! Training: AdamW on random crops of the training views, the paper's loss (L1, a higher weight on
//! corrupted pixels), validation after every epoch, a checkpoint after every epoch and resume from it.
//!
//! **Loss.** Over pixels with a true surface (clean depth > 0): `mean((1 + λ·removed) · |pred − truth|)`,
//! `removed` = the pixel is invalid in the corrupted input, λ = `corrupted_weight` (default 4: a removed
//! pixel weighs 5 times an observed one). The paper gives the form, not the weight.
//!
//! **Determinism.** The initial weights come from ChaCha8(seed); step s's crops from ChaCha8 seeded by
//! (seed, s), so a resumed run draws exactly what an uninterrupted one would, and the optimizer's moments are
//! in the checkpoint: same data, options and seed give the same weights, killed and resumed or not, on the
//! same build and CPU (burn's CPU kernels give the same result on 1 or 2 threads).

use crate::arch::{init_values, Arch};
use crate::data::{Split, View};
use crate::model::cpu;
use crate::net::Params;
use crate::{TensorFile, Weights};
use anyhow::{bail, Result};
use burn_tensor::{Device, Tensor, TensorData};
pub use nn::train::{checkpoint_path, work_dir, Progress, Stopped};
use nn::Session;
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// What a training run is; a checkpoint resumes only a run of the same options.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    pub arch: Arch,
    /// Seed, length, batch, learning rate and weight decay.
    #[serde(flatten)]
    pub schedule: nn::Schedule,
    /// Side of the square training crops (a multiple of 64).
    pub crop: usize,
    /// λ of the loss.
    pub corrupted_weight: f32,
    /// Every k-th training view is used (1: all).
    pub train_stride: usize,
    /// Every k-th validation view is scored after each epoch.
    pub val_stride: usize,
    /// The data's corruptions trained and validated on (their names; empty: all).
    #[serde(default)]
    pub corruptions: Vec<String>,
    /// Start from these weights instead of the seed's initialisation (a fine-tune); the file's own
    /// training config and command are kept in the output's metadata (`init_*`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub init: Option<PathBuf>,
}

impl Default for TrainConfig {
    fn default() -> TrainConfig {
        TrainConfig {
            arch: Arch::default(),
            schedule: nn::Schedule {
                seed: 0,
                epochs: 30,
                steps_per_epoch: 500,
                batch: 8,
                lr: 1e-3,
                lr_final: 2e-5,
                warmup_steps: 200,
                weight_decay: 1e-4,
            },
            crop: 128,
            corrupted_weight: 4.0,
            train_stride: 1,
            val_stride: 8,
            corruptions: Vec::new(),
            init: None,
        }
    }
}

impl TrainConfig {
    pub fn check(&self) -> Result<()> {
        if self.crop == 0 || !self.crop.is_multiple_of(crate::arch::SIDE_MULTIPLE) {
            bail!(
                "--crop {} is not a positive multiple of {}",
                self.crop,
                crate::arch::SIDE_MULTIPLE
            );
        }
        self.schedule.check()?;
        if self.train_stride == 0 || self.val_stride == 0 {
            bail!("the view strides must be at least 1");
        }
        Ok(())
    }
}

/// One epoch's record.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpochLog {
    pub epoch: usize,
    pub step: usize,
    /// Mean training loss over the epoch's steps.
    pub train_loss: f64,
    /// The loss on the validation views (full views, each view's first corruption).
    pub val_loss: f64,
    /// Mean absolute error (m) on the validation views' removed pixels: the network's, and the
    /// RGB-guided pre-fill's (the network's input) on the same pixels.
    pub val_mae_removed: f64,
    pub val_mae_removed_prefill: f64,
    pub seconds: f64,
}

/// One batch of crops: inputs [B,3,S,S], [B,1,S,S] ×2, the truth and the per-pixel loss weight.
struct Batch {
    rgb: Tensor<4>,
    prefill: Tensor<4>,
    valid: Tensor<4>,
    truth: Tensor<4>,
    weight: Tensor<4>,
    /// Pixels with a true surface.
    surface: f64,
}

fn tensor(v: Vec<f32>, shape: [usize; 4], device: &Device) -> Tensor<4> {
    Tensor::<4>::from_data(TensorData::new(v, shape), device)
}

/// Step s's crops: view, corruption, position and a horizontal flip, drawn from (seed, s).
fn batch_at(data: &Split, cfg: &TrainConfig, step: usize, device: &Device) -> Batch {
    let mut rng = cfg.schedule.step_rng(step);
    let (s, b) = (cfg.crop, cfg.schedule.batch);
    let (w, h) = (data.width, data.height);
    let ss = s * s;
    let mut rgb = vec![0f32; b * 3 * ss];
    let (mut pre, mut val, mut tru, mut wei) = (
        vec![0f32; b * ss],
        vec![0f32; b * ss],
        vec![0f32; b * ss],
        vec![0f32; b * ss],
    );
    let mut surface = 0usize;
    for k in 0..b {
        let view: &View = &data.views[rng.random_range(0..data.views.len())];
        let input = &view.inputs[rng.random_range(0..view.inputs.len())];
        let x0 = rng.random_range(0..=(w - s) / 2) * 2;
        let y0 = rng.random_range(0..=(h - s) / 2) * 2;
        let flip = rng.random_bool(0.5);
        for y in 0..s {
            for x in 0..s {
                let sx = if flip { x0 + s - 1 - x } else { x0 + x };
                let i = sx + (y0 + y) * w;
                let o = k * ss + y * s + x;
                pre[o] = input.prefill[i];
                val[o] = input.valid[i] as f32;
                tru[o] = view.truth[i];
                if view.truth[i] > 0.0 {
                    surface += 1;
                    wei[o] = 1.0 + cfg.corrupted_weight * (1.0 - val[o]);
                }
                for c in 0..3 {
                    rgb[k * 3 * ss + c * ss + y * s + x] = view.rgb[3 * i + c] as f32 / 255.0;
                }
            }
        }
    }
    Batch {
        rgb: tensor(rgb, [b, 3, s, s], device),
        prefill: tensor(pre, [b, 1, s, s], device),
        valid: tensor(val, [b, 1, s, s], device),
        truth: tensor(tru, [b, 1, s, s], device),
        weight: tensor(wei, [b, 1, s, s], device),
        surface: surface.max(1) as f64,
    }
}

/// The weighted L1 of a batch (a scalar tensor).
fn loss_of(pred: Tensor<4>, b: &Batch) -> Tensor<1> {
    ((pred - b.truth.clone()).abs() * b.weight.clone())
        .sum()
        .div_scalar(b.surface as f32)
}

/// Validation: the loss and the removed pixels' MAE on full views.
fn validate(params: &Params, val: &Split, cfg: &TrainConfig, device: &Device) -> (f64, f64, f64) {
    let (w, h) = (val.width, val.height);
    let (mut loss, mut surface) = (0.0f64, 0.0f64);
    let (mut err, mut err_pre, mut removed) = (0.0f64, 0.0f64, 0usize);
    for view in &val.views {
        let input = &view.inputs[0];
        let rgb: Vec<f32> = (0..3)
            .flat_map(|c| (0..w * h).map(move |i| (c, i)))
            .map(|(c, i)| view.rgb[3 * i + c] as f32 / 255.0)
            .collect();
        let valid: Vec<f32> = input.valid.iter().map(|&v| v as f32).collect();
        let out = params.forward(
            tensor(rgb, [1, 3, h, w], device),
            tensor(input.prefill.clone(), [1, 1, h, w], device),
            tensor(valid, [1, 1, h, w], device),
        );
        let out: Vec<f32> = out.into_data().try_to_vec::<f32>().unwrap();
        for (i, &o) in out.iter().enumerate() {
            let t = view.truth[i];
            if t <= 0.0 {
                continue;
            }
            surface += 1.0;
            let e = (o - t).abs() as f64;
            if input.valid[i] == 0 {
                loss += (1.0 + cfg.corrupted_weight as f64) * e;
                err += e;
                err_pre += (input.prefill[i] - t).abs() as f64;
                removed += 1;
            } else {
                loss += e;
            }
        }
    }
    let r = removed.max(1) as f64;
    (loss / surface.max(1.0), err / r, err_pre / r)
}

/// The validation numbers of `weights` on `split` (each view's first corruption): the loss, the network's
/// MAE on removed pixels and its pre-fill's there.
pub fn evaluate(weights: &Weights, split: &Split, cfg: &TrainConfig) -> (f64, f64, f64) {
    let device = cpu();
    validate(&Params::from_weights(weights, &device), split, cfg, &device)
}

/// The weights a training starts from: the `init` file's, or the untrained network's of the seed
/// (`init_values`).
pub fn initial_weights(cfg: &TrainConfig) -> Result<Weights> {
    if let Some(path) = &cfg.init {
        let what = format!("the --init weights {}", path.display());
        let w = Weights::from_file(&TensorFile::read(path)?, &what)?;
        if w.arch != cfg.arch {
            bail!(
                "{what} are of another architecture ({:?}) than this training's ({:?})",
                w.arch,
                cfg.arch
            );
        }
        return Ok(w);
    }
    let values = init_values(&cfg.arch, cfg.schedule.seed)
        .into_iter()
        .map(|(p, v)| (p.name, p.shape, v))
        .collect();
    Ok(Weights::from_values(&cfg.arch, values))
}

/// The result of a training run.
pub struct Trained {
    pub weights: Weights,
    pub log: Vec<EpochLog>,
}

/// Trains (or resumes) and writes the weights to `out` with the config, log and `extra` metadata. The
/// checkpoint is written after every epoch and deleted once `out` is written.
pub fn train(
    cfg: &TrainConfig,
    train: &Split,
    val: &Split,
    out: &Path,
    extra: &BTreeMap<String, String>,
    progress: &mut dyn Progress<EpochLog>,
) -> Result<Trained> {
    cfg.check()?;
    if train.views.is_empty() || val.views.is_empty() {
        bail!("no training or no validation views");
    }
    if cfg.crop > train.width || cfg.crop > train.height {
        bail!(
            "--crop {} is larger than the views ({}×{})",
            cfg.crop,
            train.width,
            train.height
        );
    }
    let device = cpu();
    let plan = nn::Plan {
        out,
        cfg,
        schedule: &cfg.schedule,
        extra,
    };
    let mut st =
        Session::<Params, EpochLog, TrainConfig>::open(plan, || initial_weights(cfg), &device, progress)?;
    while !st.done() {
        let s = st.step;
        let batch = batch_at(train, cfg, s, &device);
        let tracked = Params {
            arch: st.params.arch.clone(),
            weights: nn::params::tracked(&st.params.weights),
            biases: nn::params::tracked(&st.params.biases),
        };
        let pred = tracked.forward(batch.rgb.clone(), batch.prefill.clone(), batch.valid.clone());
        let loss = loss_of(pred, &batch);
        let grads = loss.backward();
        let loss_value = loss.into_scalar::<f32>() as f64;
        if !loss_value.is_finite() {
            bail!("the loss became {loss_value} at step {s}: lower --lr");
        }
        let lr = cfg.schedule.lr_at(s);
        st.params = Params {
            arch: st.params.arch.clone(),
            weights: st
                .adam
                .update_all(&st.params.weights, &tracked.weights, &grads, s, lr, |_| {
                    cfg.schedule.weight_decay
                }),
            biases: st
                .adam
                .update_all(&st.params.biases, &tracked.biases, &grads, s, lr, |_| 0.0),
        };
        st.finish_step(loss_value, lr, progress, |params, end| {
            let (val_loss, mae, mae_pre) = validate(params, val, cfg, &device);
            EpochLog {
                epoch: end.epoch,
                step: end.step,
                train_loss: end.train_loss,
                val_loss,
                val_mae_removed: mae,
                val_mae_removed_prefill: mae_pre,
                seconds: end.seconds,
            }
        })?;
    }
    let (weights, log) = st.finish(out)?;
    Ok(Trained { weights, log })
}
