//! The built-in policies: `oracle` (the task's expert, an upper bound), `noop` (holds still, a lower bound)
//! and `perception` (the task's expert on what the cameras show, `crate::perception`), the reference rows of
//! the tables; and `learned` (the keypose network, `keypose_net`), a learned policy like any other.

use contract::*;
use std::path::Path;
use std::sync::Arc;

/// The reference policies' names, for CLI help and error messages: defined in `contract`, so the tables
/// (which mark these as reference rows) and the adapters (whose errors name them) need not link this crate.
/// `learned` is not among them: its rows are ranked with the other learned policies'.
pub use contract::BUILTIN_POLICIES;

/// Every form `build_builtin` takes, for CLI help and error messages.
pub fn builtin_forms() -> String {
    format!(
        "{}, learned (the committed keypose network), learned:PATH.safetensors (one `harness train-policy` wrote)",
        BUILTIN_POLICIES.join(", ")
    )
}

/// Builds a built-in policy from its spec: None for a spec that names none; an error for one that cannot be
/// built (`learned` in a build without a committed model; `learned:PATH` of a file that is missing, corrupt
/// or of another network, named in the error).
pub fn build_builtin(spec: &str) -> Option<Result<Box<dyn Policy>, String>> {
    let learned = |net: anyhow::Result<Arc<keypose_net::KeyposeNet>>| -> Result<Box<dyn Policy>, String> {
        let net = net.map_err(|e| format!("--policy {spec}: {e:#}"))?;
        Ok(Box::new(keypose_net::LearnedPolicy::new(net, spec)))
    };
    match spec {
        "oracle" => Some(Ok(Box::new(Oracle))),
        "noop" => Some(Ok(Box::new(Noop))),
        // Unbound: the harness binds it to each worker's scene (`Policy::bind_scene`).
        "perception" => Some(Ok(Box::new(crate::perception::Perception::new()))),
        "learned" => Some(learned(keypose_net::committed_model())),
        _ => {
            let path = spec.strip_prefix("learned:")?;
            if path.is_empty() {
                return Some(Err(
                    "`learned:` needs a weights file: learned:PATH.safetensors".into()
                ));
            }
            Some(learned(
                keypose_net::KeyposeNet::load(Path::new(path)).map(Arc::new),
            ))
        }
    }
}

/// Builds a built-in policy by name; None for an unknown name or one that cannot be built
/// (`build_builtin` says why).
pub fn make_builtin(name: &str) -> Option<Box<dyn Policy>> {
    build_builtin(name).and_then(Result::ok)
}

/// Replays the task expert's keyposes, which the harness computes from the true simulator state.
pub struct Oracle;

impl Policy for Oracle {
    fn name(&self) -> String {
        "oracle".into()
    }
    fn needs(&self) -> ObservationNeeds {
        ObservationNeeds {
            cameras: false,
            expert: true,
            segmentation: false,
        }
    }
    fn reset(&mut self, _: &EpisodeInfo) -> Result<(), PolicyError> {
        Ok(())
    }
    fn act(&mut self, obs: &Observation) -> Result<Action, PolicyError> {
        obs.expert
            .ok_or_else(|| PolicyError::Stop("expert plan complete".into()))
    }
}

/// Commands both arms to stay where they are, grippers unchanged.
pub struct Noop;

impl Policy for Noop {
    fn name(&self) -> String {
        "noop".into()
    }
    fn needs(&self) -> ObservationNeeds {
        ObservationNeeds {
            cameras: false,
            expert: false,
            segmentation: false,
        }
    }
    fn reset(&mut self, _: &EpisodeInfo) -> Result<(), PolicyError> {
        Ok(())
    }
    fn act(&mut self, obs: &Observation) -> Result<Action, PolicyError> {
        let now = obs.proprio[2];
        let hold = |s: &ArmState| ArmKeypose {
            position: s.position,
            quat_xyzw: s.quat_xyzw,
            gripper_open: s.gripper_open,
            ignore_collisions: true,
        };
        Ok(Action {
            left: hold(&now[0]),
            right: hold(&now[1]),
        })
    }
}
