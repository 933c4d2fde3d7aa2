//! What the project's networks (the learned depth repair, the learned keypose policy) share, on burn's
//! tensor crate alone: safetensors weights files by name, byte-deterministic, whose every error names the
//! file (`safetensors`); the parameters of an architecture, checked by name and shape (`params`); AdamW and
//! the warm-up + cosine learning rate (`optim`); a training's shared options (`schedule`); and the checkpoint a stopped training resumes from
//! exactly (`train`).
pub mod optim;
pub mod params;
pub mod safetensors;
pub mod schedule;
pub mod train;

pub use optim::{lr_at, AdamW};
pub use params::{Architecture, ParamSpec, Weights};
pub use safetensors::{RawFile, RawTensor, TensorFile};
pub use schedule::Schedule;
pub use train::{
    checkpoint_path, work_dir, Checkpoint, Collect, EpochEnd, Parameters, Plan, Progress, Session, Stopped,
};

/// The CPU device every tensor lives on: burn's pure-Rust `flex` backend.
pub fn cpu() -> burn_tensor::Device {
    burn_tensor::Device::flex()
}
