//! Training: AdamW with a linear warm-up and a cosine decay on seeded batches of augmented samples,
//! validation (the loss and 3DFA's offline metrics) after every epoch, a checkpoint after every epoch and on
//! a stop, and resume from it.
//!
//! **Augmentation.** Every sample of a batch is turned about the vertical line through the workspace box's
//! centre by a yaw uniform in ±`yaw_deg` and shifted by a uniform ±`shift` (m) along each axis: its points,
//! its proprioception (positions and orientations) and its targets alike (`geometry::YawShift`).
//!
//! **Determinism.** The initial weights come from ChaCha8(seed); step s's samples and their augmentation
//! from ChaCha8 seeded by (seed, s), so a resumed run draws exactly what an uninterrupted one would, and the
//! optimizer's moments are in the checkpoint: same data, options and seed give the same weights, stopped and
//! resumed or not, on the same build and CPU.

use crate::arch::{init_values, Arch};
use crate::geometry::YawShift;
use crate::input::{Input, Sample};
use crate::net::{batch, keyposes, loss, targets, LossWeights, Params};
use anyhow::{bail, Result};
use burn_tensor::Device;
use contract::metrics::{Metrics, Sums};
pub use nn::train::{checkpoint_path, work_dir, Progress, Stopped};
use nn::Session;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// What a training run is; a checkpoint resumes only a run of the same options.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    pub arch: Arch,
    /// Seed, length, batch, learning rate and weight decay.
    #[serde(flatten)]
    pub schedule: nn::Schedule,
    /// σ of the position labels (m).
    pub sigma: f32,
    /// Weights of the offset (per cm), rotation and gripper terms; the score cross-entropy's is 1.
    pub offset_weight: f32,
    pub rotation_weight: f32,
    pub gripper_weight: f32,
    /// Augmentation: yaw (degrees) and shift (m) ranges.
    pub yaw_deg: f32,
    pub shift: f32,
}

impl Default for TrainConfig {
    fn default() -> TrainConfig {
        TrainConfig {
            arch: Arch::default(),
            schedule: nn::Schedule {
                seed: 0,
                epochs: 20,
                steps_per_epoch: 1000,
                batch: 16,
                lr: 1e-3,
                lr_final: 1e-5,
                warmup_steps: 200,
                weight_decay: 1e-4,
            },
            sigma: 0.025,
            offset_weight: 1.0,
            rotation_weight: 1.0,
            gripper_weight: 1.0,
            yaw_deg: 5.0,
            shift: 0.025,
        }
    }
}

impl TrainConfig {
    pub fn check(&self) -> Result<()> {
        self.schedule.check()?;
        let i = &self.arch.input;
        let positive = |x: f32| x > 0.0;
        if i.points == 0
            || !positive(i.voxel)
            || !positive(i.floor_voxel)
            || (0..3).any(|k| !positive(i.bounds[1][k] - i.bounds[0][k]))
        {
            bail!(
                "the input needs at least one point, positive voxels and a non-empty box (got {} points, voxels \
                 {} and {}, bounds {:?})",
                i.points,
                i.voxel,
                i.floor_voxel,
                i.bounds
            );
        }
        if !positive(self.sigma) {
            bail!("--sigma must be positive");
        }
        Ok(())
    }

    fn loss_weights(&self) -> LossWeights {
        LossWeights {
            sigma: self.sigma,
            offset: self.offset_weight,
            rotation: self.rotation_weight,
            gripper: self.gripper_weight,
        }
    }
}

/// One epoch's record.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpochLog {
    pub epoch: usize,
    pub step: usize,
    /// Mean training loss over the epoch's steps.
    pub train_loss: f64,
    /// The loss on the validation samples (not augmented), and its four terms (score cross-entropy, offset
    /// L1 in cm, rotation L1, gripper BCE), unweighted.
    pub val_loss: f64,
    pub val_terms: [f64; 4],
    /// 3DFA's offline metrics of the predicted keyposes against the validation targets (`contract::metrics`).
    pub val: Metrics,
    /// Wall time of the epoch (after a resume, of its part run since), its validation included.
    pub seconds: f64,
}

/// Step s's samples, drawn from (seed, s) with their augmentation.
fn batch_at(data: &[Sample], cfg: &TrainConfig, step: usize) -> Vec<Sample> {
    let mut rng = cfg.schedule.step_rng(step);
    let [lo, hi] = cfg.arch.input.bounds;
    let centre = [0.5 * (lo[0] + hi[0]) as f64, 0.5 * (lo[1] + hi[1]) as f64];
    let yaw = cfg.yaw_deg.to_radians() as f64;
    let shift = cfg.shift as f64;
    (0..cfg.schedule.batch)
        .map(|_| {
            let i = rng.random_range(0..data.len());
            let t = YawShift {
                yaw: symmetric(&mut rng, yaw),
                centre,
                shift: std::array::from_fn(|_| symmetric(&mut rng, shift)),
            };
            data[i].transformed(&t)
        })
        .collect()
}

/// Uniform in ±r (0 for r = 0).
fn symmetric(rng: &mut ChaCha8Rng, r: f64) -> f64 {
    if r > 0.0 {
        rng.random_range(-r..r)
    } else {
        0.0
    }
}

/// The validation numbers of `params` on `samples`: the mean loss, its terms, and the offline metrics.
fn validate(
    params: &Params,
    samples: &[Sample],
    cfg: &TrainConfig,
    device: &Device,
) -> (f64, [f64; 4], Metrics) {
    let (mut total, mut terms, mut sums) = (0.0, [0.0; 4], Sums::default());
    for chunk in samples.chunks(cfg.schedule.batch.max(1)) {
        let inputs: Vec<&Input> = chunk.iter().map(|s| &s.input).collect();
        let keys: Vec<[[f32; 8]; 2]> = chunk.iter().map(|s| s.target).collect();
        let out = params.forward(&batch(&params.arch, &inputs, device));
        let (l, t) = loss(
            &out,
            &targets(&inputs, &keys, cfg.sigma, device),
            &cfg.loss_weights(),
        );
        let n = chunk.len() as f64;
        total += l.into_scalar::<f32>() as f64 * n;
        for k in 0..4 {
            terms[k] += t[k] * n;
        }
        for (pred, s) in keyposes(&inputs, &out).iter().zip(chunk) {
            sums.rows += 1;
            for (p, t) in pred.iter().zip(&s.target) {
                sums.add(p, t);
            }
        }
    }
    let n = samples.len().max(1) as f64;
    (total / n, terms.map(|t| t / n), sums.metrics())
}

/// The validation numbers of `weights` on `samples` (loss, its terms, offline metrics).
pub fn evaluate(
    weights: &nn::Weights<Arch>,
    samples: &[Sample],
    cfg: &TrainConfig,
) -> (f64, [f64; 4], Metrics) {
    let device = nn::cpu();
    validate(&Params::from_weights(weights, &device), samples, cfg, &device)
}

/// The untrained network's weights of the seed (`init_values`).
pub fn initial_weights(cfg: &TrainConfig) -> nn::Weights<Arch> {
    let values = init_values(&cfg.arch, cfg.schedule.seed)
        .into_iter()
        .map(|(p, v)| (p.name, p.shape, v))
        .collect();
    nn::Weights::from_values(&cfg.arch, values)
}

/// The result of a training run.
pub struct Trained {
    pub weights: nn::Weights<Arch>,
    pub log: Vec<EpochLog>,
}

/// Trains (or resumes) and writes the weights to `out` with the config, log and `extra` metadata. The
/// samples must be inputs of `cfg.arch.input` (its number of points). The checkpoint is written after every
/// epoch and deleted once `out` is written.
pub fn train(
    cfg: &TrainConfig,
    train: &[Sample],
    val: &[Sample],
    out: &Path,
    extra: &BTreeMap<String, String>,
    progress: &mut dyn Progress<EpochLog>,
) -> Result<Trained> {
    cfg.check()?;
    if train.is_empty() || val.is_empty() {
        bail!(
            "no training or no validation samples ({} and {})",
            train.len(),
            val.len()
        );
    }
    let n = cfg.arch.input.points;
    if let Some(s) = train.iter().chain(val).find(|s| s.input.points.len() != n) {
        bail!(
            "a {} sample has {} points, the network takes {n}",
            s.task,
            s.input.points.len()
        );
    }
    let device = nn::cpu();
    let plan = nn::Plan {
        out,
        cfg,
        schedule: &cfg.schedule,
        extra,
    };
    let mut st =
        Session::<Params, EpochLog, TrainConfig>::open(plan, || Ok(initial_weights(cfg)), &device, progress)?;
    let weights = cfg.loss_weights();
    while !st.done() {
        let s = st.step;
        let samples = batch_at(train, cfg, s);
        let inputs: Vec<&Input> = samples.iter().map(|s| &s.input).collect();
        let keys: Vec<[[f32; 8]; 2]> = samples.iter().map(|s| s.target).collect();
        let x = batch(&cfg.arch, &inputs, &device);
        let t = targets(&inputs, &keys, cfg.sigma, &device);
        let tracked = st.params.tracked();
        let (l, _) = loss(&tracked.forward(&x), &t, &weights);
        let grads = l.backward();
        let loss_value = l.into_scalar::<f32>() as f64;
        if !loss_value.is_finite() {
            bail!("the loss became {loss_value} at step {s}: lower --lr");
        }
        let lr = cfg.schedule.lr_at(s);
        // No decay of the biases and the embeddings.
        let decay = |name: &str| {
            if name.starts_with("ctx.words") || name.starts_with("ctx.step") {
                0.0
            } else {
                cfg.schedule.weight_decay
            }
        };
        st.params = Params {
            arch: st.params.arch.clone(),
            matrices: st
                .adam
                .update_all(&st.params.matrices, &tracked.matrices, &grads, s, lr, decay),
            biases: st
                .adam
                .update_all(&st.params.biases, &tracked.biases, &grads, s, lr, |_| 0.0),
        };
        st.finish_step(loss_value, lr, progress, |params, end| {
            let (val_loss, val_terms, metrics) = validate(params, val, cfg, &device);
            EpochLog {
                epoch: end.epoch,
                step: end.step,
                train_loss: end.train_loss,
                val_loss,
                val_terms,
                val: metrics,
                seconds: end.seconds,
            }
        })?;
    }
    let (weights, log) = st.finish(out)?;
    Ok(Trained { weights, log })
}
