//! What every training here shares of its options (`Schedule`): the seed, the length, the batch, the
//! learning-rate schedule and the weight decay. A network's training config holds it flattened
//! (`#[serde(flatten)]`), so the config's JSON keeps these keys at its top level.

use anyhow::{bail, Result};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Schedule {
    pub seed: u64,
    pub epochs: usize,
    pub steps_per_epoch: usize,
    /// Samples (crops, keyframe rows) per step.
    pub batch: usize,
    /// Peak learning rate (after a linear warm-up, cosine decay to `lr_final`).
    pub lr: f64,
    pub lr_final: f64,
    pub warmup_steps: usize,
    /// AdamW's decoupled weight decay (of the parameters the network decays).
    pub weight_decay: f64,
}

impl Schedule {
    pub fn total_steps(&self) -> usize {
        self.epochs * self.steps_per_epoch
    }

    /// The learning rate at step s (0-based).
    pub fn lr_at(&self, s: usize) -> f64 {
        crate::lr_at(self.lr, self.lr_final, self.warmup_steps, self.total_steps(), s)
    }

    pub fn check(&self) -> Result<()> {
        if self.epochs == 0 || self.steps_per_epoch == 0 || self.batch == 0 {
            bail!("--epochs, --steps-per-epoch and --batch must be at least 1");
        }
        Ok(())
    }

    /// Step s's random source, ChaCha8 seeded by (seed, s): a resumed training draws exactly what an
    /// uninterrupted one would.
    pub fn step_rng(&self, step: usize) -> ChaCha8Rng {
        ChaCha8Rng::seed_from_u64(self.seed ^ (step as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15))
    }
}
