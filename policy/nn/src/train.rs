//! What a training loop shares: the caller's view of it (`Progress`), its working directory and
//! checkpoint beside the output, and the checkpoint itself: the weights, the optimizer's moments, the step,
//! the epoch log and the exact bits of the running epoch loss, with the training's config, so that a stopped
//! training resumes to what an uninterrupted one gives and a checkpoint of other options is refused.

use crate::optim::AdamW;
use crate::params::{Architecture, Weights};
use crate::safetensors::TensorFile;
use anyhow::{bail, Context, Result};
use burn_tensor::Device;
use serde::{de::DeserializeOwned, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// What a caller sees of training; `L` is the network's per-epoch record.
pub trait Progress<L> {
    /// After every step, with the loss of that step.
    fn step(&mut self, step: usize, total: usize, loss: f64, lr: f64);
    fn epoch(&mut self, log: &L);
    fn resumed(&mut self, step: usize);
    /// Asked after every step: true stops the training after a checkpoint of that step (a signal, a test).
    fn stop(&mut self) -> bool {
        false
    }
}

/// A `Progress` without a terminal (scripts, tests): keeps the epoch logs and the step a resume started
/// from, and stops after step `stop_at` when that is set.
#[derive(Debug)]
pub struct Collect<L> {
    pub epochs: Vec<L>,
    pub resumed_at: Option<usize>,
    pub stop_at: Option<usize>,
    step: usize,
}

impl<L> Default for Collect<L> {
    fn default() -> Self {
        Collect {
            epochs: Vec::new(),
            resumed_at: None,
            stop_at: None,
            step: 0,
        }
    }
}

impl<L> Collect<L> {
    /// One that stops after step `step` (with its checkpoint, as a signal would).
    pub fn stopping_at(step: usize) -> Self {
        Collect {
            stop_at: Some(step),
            ..Collect::default()
        }
    }
}

impl<L: Clone> Progress<L> for Collect<L> {
    fn step(&mut self, step: usize, _: usize, _: f64, _: f64) {
        self.step = step;
    }
    fn epoch(&mut self, log: &L) {
        self.epochs.push(log.clone());
    }
    fn resumed(&mut self, step: usize) {
        self.resumed_at = Some(step);
    }
    fn stop(&mut self) -> bool {
        self.stop_at == Some(self.step)
    }
}

/// The training's working directory beside the output, `<out>.train/` (its checkpoint and lock).
pub fn work_dir(out: &Path) -> PathBuf {
    let mut s = out.as_os_str().to_owned();
    s.push(".train");
    PathBuf::from(s)
}

/// The checkpoint: `<out>.train/checkpoint.safetensors`.
pub fn checkpoint_path(out: &Path) -> PathBuf {
    work_dir(out).join("checkpoint.safetensors")
}

/// A stop after a step (`Progress::stop`): the checkpoint is written and the same command resumes it.
#[derive(Debug)]
pub struct Stopped {
    pub step: usize,
    pub checkpoint: PathBuf,
}

impl std::fmt::Display for Stopped {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "training stopped at step {}; {} holds it and the same command resumes from there",
            self.step,
            self.checkpoint.display()
        )
    }
}

impl std::error::Error for Stopped {}

/// Metadata of a checkpoint or weights file besides the format and architecture: the config, the log and
/// the step, over `extra` (the provenance the caller adds).
pub fn metadata<C: Serialize, L: Serialize>(
    cfg: &C,
    log: &[L],
    step: usize,
    extra: &BTreeMap<String, String>,
) -> BTreeMap<String, String> {
    let mut m = extra.clone();
    m.insert("train_config".into(), serde_json::to_string(cfg).unwrap());
    m.insert("train_log".into(), serde_json::to_string(log).unwrap());
    m.insert("step".into(), step.to_string());
    m
}

/// A training's state at a step: what a checkpoint holds.
pub struct Checkpoint<A, L> {
    pub weights: Weights<A>,
    pub adam: AdamW,
    pub step: usize,
    pub log: Vec<L>,
    /// The current epoch's summed training loss (a checkpoint within an epoch keeps it).
    pub epoch_loss: f64,
}

impl<A: Architecture, L: Serialize + DeserializeOwned> Checkpoint<A, L> {
    /// Writes the checkpoint of a training of config `cfg` (its weights' metadata is replaced by `metadata`
    /// of the config, log and step over `extra`).
    pub fn save<C: Serialize>(&self, path: &Path, cfg: &C, extra: &BTreeMap<String, String>) -> Result<()> {
        let mut w = self.weights.clone();
        w.metadata = metadata(cfg, &self.log, self.step, extra);
        // `to_file` adds the format and the architecture.
        let mut file = w.to_file();
        // The exact bits of the running sum, so that a resumed epoch logs what an uninterrupted one would.
        file.metadata
            .insert("epoch_loss_bits".into(), self.epoch_loss.to_bits().to_string());
        self.adam.write_into(&mut file);
        file.write(path)
    }

    /// Reads a checkpoint; one of a training of another config than `cfg` is refused.
    pub fn load<C: Serialize + DeserializeOwned + PartialEq>(
        path: &Path,
        cfg: &C,
        device: &Device,
    ) -> Result<Checkpoint<A, L>> {
        let file = TensorFile::read(path)?;
        let what = format!("the checkpoint {}", path.display());
        let saved: C = file
            .metadata
            .get("train_config")
            .and_then(|t| serde_json::from_str(t).ok())
            .with_context(|| format!("{what} has no training config"))?;
        if saved != *cfg {
            bail!(
                "{what} is of another training run (its options: {}); give the same options to resume it, or \
                 delete it to start over",
                serde_json::to_string(&saved).unwrap()
            );
        }
        let weights = Weights::<A>::from_file(&file, &what)?;
        let names: Vec<(String, usize)> = weights
            .values
            .iter()
            .map(|(n, _, v)| (n.clone(), v.len()))
            .collect();
        let adam = AdamW::read_from(&file, &names, &what, device)?;
        let get = |key: &str| file.metadata.get(key);
        Ok(Checkpoint {
            weights,
            adam,
            step: get("step").and_then(|s| s.parse().ok()).unwrap_or(0),
            log: get("train_log")
                .and_then(|t| serde_json::from_str(t).ok())
                .unwrap_or_default(),
            epoch_loss: get("epoch_loss_bits")
                .and_then(|b| b.parse().ok())
                .map_or(0.0, f64::from_bits),
        })
    }
}

/// A network's parameters as tensors, made from and back into checked weights.
pub trait Parameters: Clone {
    type Arch: Architecture;
    fn to_weights(&self) -> Weights<Self::Arch>;
    fn from_weights(w: &Weights<Self::Arch>, device: &Device) -> Self;
}

/// What a training run is, for its session: its config `C` (a checkpoint of another is refused), its
/// length, and the metadata its files get besides the config and log.
pub struct Plan<'a, C> {
    /// The weights file the training writes; its checkpoint is `checkpoint_path(out)`.
    pub out: &'a Path,
    pub cfg: &'a C,
    pub schedule: &'a crate::Schedule,
    pub extra: &'a BTreeMap<String, String>,
}

/// What an epoch's record is made from (besides the network's own validation).
#[derive(Clone, Copy, Debug)]
pub struct EpochEnd {
    pub epoch: usize,
    pub step: usize,
    /// Mean training loss over the epoch's steps.
    pub train_loss: f64,
    /// Wall time since the epoch (or the resumed part of it) began, its validation included.
    pub seconds: f64,
}

/// A training in progress: the parameters, the optimizer, the step and the log, with the checkpoint after
/// every epoch and on a stop (`Progress::stop`) and the resume from it. The caller runs each step (its batch,
/// loss and `AdamW::update`s on `params`) and then `finish_step`.
pub struct Session<P: Parameters, L, C> {
    pub params: P,
    pub adam: AdamW,
    /// Steps done.
    pub step: usize,
    pub log: Vec<L>,
    epoch_loss: f64,
    epoch_start: std::time::Instant,
    checkpoint: PathBuf,
    cfg: C,
    total_steps: usize,
    steps_per_epoch: usize,
    extra: BTreeMap<String, String>,
}

impl<P, L, C> Session<P, L, C>
where
    P: Parameters,
    L: Serialize + DeserializeOwned + Clone,
    C: Serialize + DeserializeOwned + PartialEq + Clone,
{
    /// Resumes from the output's checkpoint (one of another config is refused) or starts from `initial`.
    pub fn open(
        plan: Plan<'_, C>,
        initial: impl FnOnce() -> Result<Weights<P::Arch>>,
        device: &Device,
        progress: &mut dyn Progress<L>,
    ) -> Result<Session<P, L, C>> {
        let checkpoint = checkpoint_path(plan.out);
        let (weights, adam, step, log, epoch_loss) = if checkpoint.exists() {
            let c = Checkpoint::<P::Arch, L>::load(&checkpoint, plan.cfg, device)?;
            progress.resumed(c.step);
            (c.weights, c.adam, c.step, c.log, c.epoch_loss)
        } else {
            (initial()?, AdamW::new(), 0, Vec::new(), 0.0)
        };
        Ok(Session {
            params: P::from_weights(&weights, device),
            adam,
            step,
            log,
            epoch_loss,
            epoch_start: std::time::Instant::now(),
            checkpoint,
            cfg: plan.cfg.clone(),
            total_steps: plan.schedule.total_steps(),
            steps_per_epoch: plan.schedule.steps_per_epoch,
            extra: plan.extra.clone(),
        })
    }

    pub fn done(&self) -> bool {
        self.step >= self.total_steps
    }

    fn save(&self) -> Result<()> {
        Checkpoint {
            weights: self.params.to_weights(),
            adam: self.adam.clone(),
            step: self.step,
            log: self.log.clone(),
            epoch_loss: self.epoch_loss,
        }
        .save(&self.checkpoint, &self.cfg, &self.extra)
    }

    /// After a step whose loss was `loss` at learning rate `lr` (`params` already updated): tells `progress`;
    /// at an epoch's end makes its record (`epoch_log`: the network's validation of `params`), logs it and
    /// writes the checkpoint; on a stop writes the checkpoint and returns `Stopped`.
    pub fn finish_step(
        &mut self,
        loss: f64,
        lr: f64,
        progress: &mut dyn Progress<L>,
        epoch_log: impl FnOnce(&P, EpochEnd) -> L,
    ) -> Result<()> {
        self.step += 1;
        self.epoch_loss += loss;
        progress.step(self.step, self.total_steps, loss, lr);
        if self.step.is_multiple_of(self.steps_per_epoch) {
            let end = EpochEnd {
                epoch: self.step / self.steps_per_epoch,
                step: self.step,
                train_loss: self.epoch_loss / self.steps_per_epoch as f64,
                seconds: self.epoch_start.elapsed().as_secs_f64(),
            };
            let log = epoch_log(&self.params, end);
            progress.epoch(&log);
            self.log.push(log);
            self.epoch_loss = 0.0;
            self.save()?;
            self.epoch_start = std::time::Instant::now();
        }
        if !self.done() && progress.stop() {
            self.save()?;
            return Err(Stopped {
                step: self.step,
                checkpoint: self.checkpoint.clone(),
            }
            .into());
        }
        Ok(())
    }

    /// Writes the weights to the output with the config, log and extra metadata, and deletes the checkpoint.
    pub fn finish(self, out: &Path) -> Result<(Weights<P::Arch>, Vec<L>)> {
        let mut weights = self.params.to_weights();
        weights.metadata = metadata(&self.cfg, &self.log, self.step, &self.extra);
        weights.to_file().write(out)?;
        let _ = std::fs::remove_file(&self.checkpoint);
        Ok((weights, self.log))
    }
}
