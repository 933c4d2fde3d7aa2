//! The built-in policies: `oracle` (the task's expert, an upper bound), `noop` (holds still, a lower bound)
//! and `perception` (the task's expert on what the cameras show, `crate::perception`), the reference rows of
//! the tables; and `learned` (the keypose network, `keypose_net`), a learned policy like any other.

use contract::*;
use std::path::Path;
use std::sync::Arc;

/// The reference policies' names, for CLI help and error messages: defined in `contract`, so the tables
/// (which mark these as reference rows) and the adapters (whose errors name them) need not link this crate.
/// `learned` is not among them (it is a network, not a hand-written bound), though its committed model's
/// rows are references too (`contract::REFERENCE_POLICIES`); a `learned:PATH` row is ranked.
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
    match spec {
        "oracle" => Some(Ok(Box::new(Oracle))),
        "noop" => Some(Ok(Box::new(Noop))),
        // Unbound: the harness binds it to each worker's scene (`Policy::bind_scene`).
        "perception" => Some(Ok(Box::new(crate::perception::Perception::new()))),
        _ => Some(
            learned_net(spec)?
                .map(|net| Box::new(keypose_net::LearnedPolicy::new(net, spec)) as Box<dyn Policy>),
        ),
    }
}

/// The network of a learned spec (`learned`: the committed one; `learned:PATH`); None for another spec.
fn learned_net(spec: &str) -> Option<Result<Arc<keypose_net::KeyposeNet>, String>> {
    let net = match spec {
        "learned" => keypose_net::committed_model(),
        _ => match spec.strip_prefix("learned:")? {
            "" => {
                return Some(Err(
                    "`learned:` needs a weights file: learned:PATH.safetensors".into()
                ))
            }
            path => keypose_net::KeyposeNet::load(Path::new(path)).map(Arc::new),
        },
    };
    Some(net.map_err(|e| format!("--policy {spec}: {e:#}")))
}

/// The weights digest of a learned policy's spec (None for every other policy): a run records it, so a
/// directory is pinned to the weights it ran, not to their file's name.
pub fn weights_digest(spec: &str) -> Result<Option<String>, String> {
    learned_net(spec).transpose().map(|n| n.map(|n| n.digest.clone()))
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
