//! The perception policy's rig for the estimator tests: the views a camera policy gets, and one
//! perception step of a second task instance that is never set up from the scene.

use super::{rendering_rig, Rig};
use contract::{Action, ArmState, CameraObservation};
use scenes::{ObjKind, RenderWhat, SimState};
use tasks::perceive::Seen;
use tasks::Task;

/// The harness's default cameras.
pub const CAMERAS: [&str; 3] = ["front", "wrist_left", "wrist_right"];

/// The views a camera policy gets (clean depth, its point cloud, segmentation).
pub fn views(r: &mut Rig) -> Vec<CameraObservation> {
    let cams: Vec<usize> = CAMERAS.iter().map(|c| r.id(ObjKind::Camera, c)).collect();
    let mut v = r
        .sim
        .render(
            &cams,
            RenderWhat {
                rgb: true,
                depth: true,
                segmentation: true,
            },
        )
        .unwrap();
    v.iter_mut().for_each(CameraObservation::compute_point_cloud);
    v
}

/// A rig that renders, and a second instance of its task: the perception policy's.
pub fn perceiving(task: &str) -> (Rig, Box<dyn Task>) {
    let r = rendering_rig(task);
    let robot = robot::Robot::from_model(&r.sim.model).unwrap();
    let p = (r.spec.build)(&r.sim.model, &robot).unwrap();
    (r, p)
}

/// One perception step: the estimate of step `step` from what the rig's scene looks like now.
pub struct Perceived {
    pub belief: SimState,
    pub action: Result<Option<Action>, String>,
}

pub fn perceive_step(
    r: &mut Rig,
    p: &mut dyn Task,
    history: &[[ArmState; 2]; 3],
    variation: u32,
    instruction: &str,
    step: u32,
) -> Perceived {
    let v = views(r);
    let seen = Seen {
        views: &v,
        proprio: history,
        variation,
        instruction,
    };
    if step == 0 {
        if let Err(e) = p.perceive_episode(&seen) {
            return Perceived {
                belief: SimState::default(),
                action: Err(format!("{e:#}")),
            };
        }
    }
    let mut belief = seen.belief(&r.sim.model, &r.exec.robot);
    match p.perceive(&seen, step, &mut belief) {
        Ok(()) => {
            let action = p.expert(&belief, step);
            Perceived {
                belief,
                action: Ok(action),
            }
        }
        Err(e) => Perceived {
            belief,
            action: Err(format!("{e:#}")),
        },
    }
}
