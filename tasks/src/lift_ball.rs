//! PerAct2 `bimanual_lift_ball` (LB): a 0.30 m ball, mass 1 kg, squeezed from ±y between the two grippers
//! (held by contact alone, it is not graspable) and lifted until its centre is at world z ≥ 0.95.

use crate::conditions::{body_geoms, gripper_geoms, All, Condition, LiftedAbove, TouchedBy};
use crate::expert::{oracle_keypose, Arms, Expert, ExpertInputs, Field, Unknown, Value};
use crate::geometry::{keypose, place_root, tool_orientation, TABLE_TOP};
use crate::{Episode, Stage, Task, TaskSpec};
use anyhow::Result;
use contract::Action;
use nalgebra::Vector3;
use rand_chacha::ChaCha8Rng;
use robot::Robot;
use scenes::{ModelInfo, ObjKind, SceneWriter, SimState};

pub const SPEC: TaskSpec = TaskSpec {
    name: "lift_ball",
    abbr: "LB",
    scene: "lift_ball.xml",
    variations: 1,
    graspables: &[],
    build,
};

/// Ball centre relative to the task root ([TTM]: (−0.025, −0.05)).
const BALL_OFFSET: [f64; 2] = [-0.025, -0.05];
/// The task's model bounding box in the root frame (x, y), from PerAct2's model (RLBench's
/// `rlbench/task_ttms/bimanual_lift_ball.ttm`;
/// scenes/mjcf/README.md, "Decoded model facts").
const BBOX_MIN: [f64; 2] = [-0.18, -0.35];
const BBOX_MAX: [f64; 2] = [0.13, 0.25];
const MAX_YAW: f64 = 22.5 * std::f64::consts::PI / 180.0;
const SUCCESS_Z: f64 = 0.95;
/// Expert geometry: how far outside the surface the approach starts, how deep the squeeze presses, how
/// high the ball is lifted. The squeeze target lies inside the ball so that the position controllers press
/// (the fingertips reach 3.5 mm past the tcp); it is shallow because the two arms are not equally strong:
/// with the ball near one base the far arm's wrist (12 N·m servos) gives way under the near arm's push,
/// and at 2.5 cm the ball was shoved off the far gripper in 5% of the episodes (8 mm: about 1%).
const APPROACH_GAP: f64 = 0.10;
const SQUEEZE_DEPTH: f64 = 0.008;
const LIFT: f64 = 0.20;
/// The squeeze axis: PerAct2's task y (right from −y, left from +y) turned this far toward the line between
/// the two bases (which face each other along x, the right one at −y): each arm's wrist then stays nearer
/// its own base, so that the far side of the placement area (a ball 0.6 m out, toward the other arm's
/// half) is still in reach of both; the right squeezes from −y and +x, the left from +y and −x.
const SQUEEZE_TURN: f64 = 20.0 * std::f64::consts::PI / 180.0;
/// Contact height below the ball centre: squeezing slightly below the equator lets the grippers carry the
/// ball from underneath as well as by friction.
const CONTACT_BELOW_CENTER: f64 = 0.01;

/// What the expert reads: the ball's centre (of which it uses x and y; heights are from the table).
#[derive(Clone, Debug, PartialEq)]
pub struct Inputs {
    pub ball_centre: Vector3<f64>,
}

impl ExpertInputs for Inputs {
    fn fields(&self) -> Vec<Field> {
        vec![Field::new("ball", Value::Horizontal(self.ball_centre))]
    }
}

/// The expert: PerAct2's squeeze and lift, placed around the ball.
pub struct LiftBallExpert {
    /// The ball's radius (from the MJCF).
    radius: f64,
}

impl LiftBallExpert {
    pub fn new(m: &ModelInfo) -> Result<LiftBallExpert> {
        Ok(LiftBallExpert {
            radius: m.geom_size_of("ball")?[0],
        })
    }
}

impl Expert for LiftBallExpert {
    type Inputs = Inputs;
    fn keypose(&mut self, inputs: &Inputs, _arms: &Arms, step: u32) -> Result<Option<Action>, Unknown> {
        // Each keypose is placed around where the ball is now, so a ball nudged by the approach is still
        // squeezed evenly from both sides.
        Ok(expert_keypose(
            inputs.ball_centre,
            squeeze_axis(),
            self.radius,
            step,
        ))
    }
}

struct LiftBall {
    ball_body: usize,
    ball_joint: usize,
    /// The ball's radius (from the MJCF).
    radius: f64,
    expert: LiftBallExpert,
    robot: Robot,
    /// Geoms of the two grippers (left, right) and of the ball, for the staged score.
    grippers: [Vec<usize>; 2],
    ball_geoms: Vec<usize>,
}

fn build(m: &ModelInfo, robot: &Robot) -> Result<Box<dyn Task>> {
    let ball_body = m.id(ObjKind::Body, "ball")?;
    Ok(Box::new(LiftBall {
        grippers: robot.arms.each_ref().map(|a| gripper_geoms(m, a)),
        ball_geoms: body_geoms(m, ball_body),
        ball_body,
        ball_joint: m.id(ObjKind::Joint, "ball_joint")?,
        radius: m.geom_size_of("ball")?[0],
        expert: LiftBallExpert::new(m)?,
        robot: robot.clone(),
    }))
}

impl Task for LiftBall {
    fn setup(
        &mut self,
        scene: &mut SceneWriter<'_>,
        rng: &mut ChaCha8Rng,
        _variation: u32,
    ) -> Result<Episode> {
        let (root, yaw) = place_root(rng, BBOX_MIN, BBOX_MAX, MAX_YAW);
        let rot = crate::geometry::yaw(yaw);
        let center = Vector3::new(root.x, root.y, TABLE_TOP + self.radius)
            + rot * Vector3::new(BALL_OFFSET[0], BALL_OFFSET[1], 0.0);
        // The ball's own yaw follows the task root (a sphere looks the same, but the state is recorded).
        scene.place_free(self.ball_joint, center, &rot)?;
        Ok(Episode {
            variation: 0,
            instruction: "Lift the ball".into(),
            success: Box::new(LiftedAbove {
                body: self.ball_body,
                z: SUCCESS_Z,
            }),
        })
    }

    /// Two stages: both grippers on the ball, then the ball lifted (the success condition).
    fn stages(&self) -> Vec<Stage> {
        let touch = |a: usize| {
            Box::new(TouchedBy {
                gripper_geoms: self.grippers[a].clone(),
                object_geoms: self.ball_geoms.clone(),
            }) as Box<dyn Condition>
        };
        vec![
            (
                "both grippers squeeze the ball",
                Box::new(All(vec![touch(0), touch(1)])),
            ),
            (
                "the ball lifted",
                Box::new(LiftedAbove {
                    body: self.ball_body,
                    z: SUCCESS_Z,
                }),
            ),
        ]
    }

    fn expert(&mut self, state: &SimState, step: u32) -> Option<Action> {
        let inputs = self.read(state);
        oracle_keypose(
            &mut self.expert,
            &inputs,
            &Arms::from_state(state, &self.robot),
            step,
        )
    }

    fn expert_fields(&self, state: &SimState) -> Vec<Field> {
        self.read(state).fields()
    }
}

impl LiftBall {
    /// The oracle's reading of the expert's inputs.
    fn read(&self, state: &SimState) -> Inputs {
        Inputs {
            ball_centre: Vector3::from(state.xpos[self.ball_body]),
        }
    }
}

/// A sphere looks the same at every yaw, so the expert squeezes along one world axis whatever the root's
/// yaw (PerAct2's waypoints turn with the root; at ±22.5° that pushes an arm out of reach).
fn squeeze_axis() -> Vector3<f64> {
    crate::geometry::yaw(SQUEEZE_TURN) * Vector3::y()
}

/// PerAct2's four zipped steps: approach from ±y (task frame), close in on the surface, squeeze, lift.
/// `y_axis` is the squeeze axis in the world (horizontal); the right arm comes from its − end, the left
/// from its + end. The
/// grippers close at the approach pose so that the fingers press on the ball as one flat pad (open fingers
/// would straddle the sphere).
fn expert_keypose(center: Vector3<f64>, y_axis: Vector3<f64>, radius: f64, index: u32) -> Option<Action> {
    // Heights are relative to the resting ball, so the lift is LIFT whatever the squeeze did to the ball.
    let contact_z = TABLE_TOP + radius - CONTACT_BELOW_CENTER;
    let at = |side: f64, dist: f64, lift: f64| {
        let mut p = center - y_axis * side * dist;
        p.z = contact_z + lift;
        p
    };
    let up = Vector3::z();
    let right_rot = tool_orientation(y_axis, up);
    let left_rot = tool_orientation(-y_axis, up);
    let surface = (radius * radius - CONTACT_BELOW_CENTER * CONTACT_BELOW_CENTER).sqrt();
    let step = |dist: f64, lift: f64| Action {
        right: keypose(at(1.0, dist, lift), &right_rot, false),
        left: keypose(at(-1.0, dist, lift), &left_rot, false),
    };
    match index {
        0 => Some(step(surface + APPROACH_GAP, 0.0)),
        1 => Some(step(surface + 0.01, 0.0)),
        2 => Some(step(surface - SQUEEZE_DEPTH, 0.0)),
        3 => Some(step(surface - SQUEEZE_DEPTH, LIFT)),
        _ => None,
    }
}
