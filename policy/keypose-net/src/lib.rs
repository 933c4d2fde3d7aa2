//! The learned keypose policy: a point-cloud network that, per arm, scores the scene's points for the next
//! keypose's position and refines the best one by an offset (after Act3D and 3D Diffuser Actor), with a
//! rotation and gripper head (`net`: the architecture and its choices). Its input is the back-projected
//! points of the cameras, the proprioception history, the instruction and the keyframe index (`input`); it is
//! trained here on the harness's 3DFA export (`train`), with weights in safetensors by name (`nn`'s weights
//! files; the architecture, input and vocabulary in their metadata), and runs in-process as a
//! `contract::Policy` (`model::LearnedPolicy`). Pure Rust on burn's `flex` CPU backend.
pub mod arch;
pub mod geometry;
pub mod input;
pub mod model;
pub mod net;
pub mod train;

pub use arch::{Arch, InputSpec, FORMAT};
pub use input::{Input, Sample};
pub use model::{KeyposeNet, LearnedPolicy};
pub use nn::TensorFile;
pub use train::{train, EpochLog, TrainConfig};

/// The network's weights by name, checked against the architecture their file declares.
pub type Weights = nn::Weights<Arch>;

/// Where the committed model lives; once a file is there, the build compiles it in (`build.rs`) and
/// `--policy learned` runs it.
pub const COMMITTED_PATH: &str = "policy/keypose-net/weights/default.safetensors";

#[cfg(committed_model)]
static COMMITTED: Option<&[u8]> = Some(include_bytes!("../weights/default.safetensors"));
#[cfg(not(committed_model))]
static COMMITTED: Option<&[u8]> = None;

/// Whether this build has a committed model compiled in.
pub fn has_committed_model() -> bool {
    COMMITTED.is_some()
}

/// The committed model, loaded once per process; an error saying how to make one when none is committed.
pub fn committed_model() -> anyhow::Result<std::sync::Arc<KeyposeNet>> {
    static MODEL: std::sync::OnceLock<std::sync::Arc<KeyposeNet>> = std::sync::OnceLock::new();
    if let Some(m) = MODEL.get() {
        return Ok(m.clone());
    }
    let Some(bytes) = COMMITTED else {
        anyhow::bail!(
            "no committed learned policy exists yet ({COMMITTED_PATH} is absent from this build): train one with \
             `harness collect --task all --episodes N --format 3dfa --out DATA` and `harness train-policy \
             --dataset DATA --out MODEL.safetensors`, then run it with --policy learned:MODEL.safetensors"
        )
    };
    let m = std::sync::Arc::new(KeyposeNet::from_bytes(bytes, "learned")?);
    Ok(MODEL.get_or_init(|| m).clone())
}
