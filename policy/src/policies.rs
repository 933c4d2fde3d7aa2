//! The built-in policies: `oracle` (the task's expert, an upper bound), `noop` (holds still, a lower bound)
//! and `perception` (the task's expert on what the cameras show, `crate::perception`).

use contract::*;

/// Names accepted by `make_builtin`, for CLI help and error messages: defined in `contract`, so the tables
/// (which mark these as reference rows) and the adapters (whose errors name them) need not link this crate.
pub use contract::BUILTIN_POLICIES;

/// Builds a built-in policy by name; None for an unknown name.
pub fn make_builtin(name: &str) -> Option<Box<dyn Policy>> {
    match name {
        "oracle" => Some(Box::new(Oracle)),
        "noop" => Some(Box::new(Noop)),
        // Unbound: the harness binds it to each worker's scene (`Policy::bind_scene`).
        "perception" => Some(Box::new(crate::perception::Perception::new())),
        _ => None,
    }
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
