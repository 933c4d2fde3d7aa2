//! The learned depth repair: an RGB-guided U-Net after the MV-Actor paper's guided metric depth repair
//! (`net`: the architecture and its choices), trained here on the harness's own views (`data`, `train`),
//! with weights in safetensors by name (`nn`'s weights files) and used as a depth-repair method
//! (`model::RepairNet`, `depth::repair::Repair::Learned`). Pure Rust on burn's `flex` CPU backend: no
//! libtorch, no download.
pub mod arch;
pub mod data;
pub mod model;
pub mod net;
pub mod train;

pub use arch::{Arch, FORMAT};
pub use model::RepairNet;
pub use nn::TensorFile;
pub use train::{train, EpochLog, Progress, TrainConfig};

/// The network's weights by name, checked against the architecture their file declares.
pub type Weights = nn::Weights<Arch>;

/// The committed default model (`--depth-repair learned`), compiled in so that it works from any directory:
/// its training command, data and log are in `weights/default.json` and README.md, "Learned depth repair".
pub static DEFAULT_WEIGHTS: &[u8] = include_bytes!("../weights/default.safetensors");

/// The committed model, loaded once per process.
pub fn default_model() -> anyhow::Result<std::sync::Arc<RepairNet>> {
    static MODEL: std::sync::OnceLock<std::sync::Arc<RepairNet>> = std::sync::OnceLock::new();
    if let Some(m) = MODEL.get() {
        return Ok(m.clone());
    }
    let m = std::sync::Arc::new(RepairNet::from_bytes(DEFAULT_WEIGHTS, "learned")?);
    Ok(MODEL.get_or_init(|| m).clone())
}
