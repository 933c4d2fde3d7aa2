//! The trained network as a policy: `KeyposeNet` loads weights (a file, or the bytes of a committed model)
//! and gives the keyposes of observations; `LearnedPolicy` is the `contract::Policy` around it.

use crate::arch::Arch;
use crate::input::Input;
use crate::net::{batch, keyposes, Keypose, Params};
use anyhow::Result;
use burn_tensor::Device;
use contract::{Action, ArmKeypose, EpisodeInfo, Observation, ObservationNeeds, Policy, PolicyError};
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;

/// A loaded network; its forward pass runs on the calling thread's rayon pool (a policy's is a one-thread
/// pool of its own: `LearnedPolicy`).
#[derive(Debug)]
pub struct KeyposeNet {
    params: Params,
    device: Device,
    /// Where the weights came from (the path, or the committed model's name).
    pub source: String,
    /// `nn::Weights::digest` of the network.
    pub digest: String,
    pub metadata: BTreeMap<String, String>,
}

impl KeyposeNet {
    pub fn from_weights(w: &nn::Weights<Arch>, source: &str) -> KeyposeNet {
        let device = nn::cpu();
        KeyposeNet {
            params: Params::from_weights(w, &device),
            device,
            source: source.to_string(),
            digest: w.digest(),
            metadata: w.metadata.clone(),
        }
    }

    /// Loads a weights file; every error names it.
    pub fn load(path: &Path) -> Result<KeyposeNet> {
        let file = nn::TensorFile::read(path)?;
        let what = format!("{}", path.display());
        Ok(KeyposeNet::from_weights(
            &nn::Weights::from_file(&file, &what)?,
            &what,
        ))
    }

    /// Loads weights from bytes (a committed model is compiled in); `source` names them in errors.
    pub fn from_bytes(bytes: &[u8], source: &str) -> Result<KeyposeNet> {
        let file = nn::TensorFile::from_bytes(bytes, source)?;
        Ok(KeyposeNet::from_weights(
            &nn::Weights::from_file(&file, source)?,
            source,
        ))
    }

    pub fn arch(&self) -> &Arch {
        &self.params.arch
    }

    /// The keyposes of inputs, per input (left, right).
    pub fn predict(&self, inputs: &[&Input]) -> Vec<[Keypose; 2]> {
        let x = batch(&self.params.arch, inputs, &self.device);
        keyposes(inputs, &self.params.forward(&x))
    }

    /// The action for an observation: each arm's keypose, its quaternion normalised, the gripper open when
    /// its probability is at least ½; `ignore_collisions` true, as every task expert sets it (the export
    /// carries no such flag to learn, and the executor does not plan around collisions).
    pub fn act(&self, obs: &Observation) -> Result<Action, String> {
        let input = Input::of_observation(obs, &self.params.arch.input)?;
        let [l, r] = self.predict(&[&input])[0];
        let arm = |k: Keypose| ArmKeypose {
            position: [k[0], k[1], k[2]],
            quat_xyzw: [k[3], k[4], k[5], k[6]],
            gripper_open: k[7] >= 0.5,
            ignore_collisions: true,
        };
        Ok(Action {
            left: arm(l),
            right: arm(r),
        })
    }
}

/// The learned keypose policy: stateless across episodes (each keypose from its observation alone). Its
/// forward pass runs on a thread of its own (a one-thread pool): an observation costs one core, whatever
/// else runs, worker processes do not oversubscribe the cores, and worker threads sharing one network do
/// not wait for each other.
pub struct LearnedPolicy {
    net: Arc<KeyposeNet>,
    pool: rayon::ThreadPool,
    name: String,
}

impl LearnedPolicy {
    /// `name` is what the run calls it (`learned`, `learned:PATH`).
    pub fn new(net: Arc<KeyposeNet>, name: &str) -> LearnedPolicy {
        LearnedPolicy {
            net,
            pool: rayon::ThreadPoolBuilder::new()
                .num_threads(1)
                .thread_name(|_| "keypose-net".into())
                .build()
                .expect("a one-thread pool starts"),
            name: name.to_string(),
        }
    }
    pub fn net(&self) -> &KeyposeNet {
        &self.net
    }
}

impl Policy for LearnedPolicy {
    fn name(&self) -> String {
        self.name.clone()
    }
    fn needs(&self) -> ObservationNeeds {
        ObservationNeeds {
            cameras: true,
            expert: false,
            segmentation: false,
        }
    }
    fn reset(&mut self, _: &EpisodeInfo) -> Result<(), PolicyError> {
        Ok(())
    }
    fn act(&mut self, obs: &Observation) -> Result<Action, PolicyError> {
        self.pool
            .install(|| self.net.act(obs))
            .map_err(PolicyError::Failed)
    }
    /// The weights' source, architecture, training config and command, for the run summary.
    fn metadata(&self) -> Option<String> {
        let m = &self.net.metadata;
        let json = |k: &str| {
            m.get(k)
                .and_then(|v| serde_json::from_str::<serde_json::Value>(v).ok())
                .unwrap_or(serde_json::Value::Null)
        };
        Some(
            serde_json::json!({
                "weights": self.net.source,
                "format": m.get("format"),
                "arch": json("arch"),
                "train_config": json("train_config"),
                "step": m.get("step"),
                "command": m.get("command"),
            })
            .to_string(),
        )
    }
}
