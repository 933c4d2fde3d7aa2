//! PerAct2 `bimanual_push_box` (PB): a heavy box pushed along the task's +y by both grippers, side by side,
//! until it covers the red target area's centre.

use crate::conditions::Condition;
use crate::geometry::{keypose, place_root, tool_orientation, yaw, TABLE_Z};
use crate::{EpisodeSetup, Task, TaskSpec};
use anyhow::Result;
use nalgebra::{UnitQuaternion, Vector3};
use contract::Action;
use rand_chacha::ChaCha8Rng;
use scenes::{ModelInfo, ObjKind, Robot, Sim, SimState};

pub const SPEC: TaskSpec = TaskSpec { name: "push_box", abbr: "PB", scene: "push_box.xml", variations: 1, build };

/// Box half extents (0.384 × 0.192 × 0.128 m).
const BOX_HALF: [f64; 3] = [0.192, 0.096, 0.064];
/// Box and target centres relative to the task root ([TTM]).
const BOX_OFFSET: [f64; 2] = [-0.008, -0.22];
const TARGET_OFFSET: [f64; 2] = [0.013, 0.296];
/// The target marker's half thickness (it lies on the table).
const TARGET_HALF_Z: f64 = 0.0005;
const MAX_YAW: f64 = 10.0 * std::f64::consts::PI / 180.0;
/// Where along the box's long side each arm pushes, in the task frame relative to the box centre.
/// PerAct2 pushes at task x +0.13 (R) and −0.15 (L), but at the end of the push that puts the left hand
/// 0.2 m in front of its own base, where pointing down needs the elbow at its limit and the next IK
/// solution swings the arm through the box; 9 cm further out the left arm keeps a margin.
const RIGHT_PUSH_X: f64 = 0.14;
const LEFT_PUSH_X: f64 = -0.06;
/// Tool centre height above the table while pushing: the fingertips (1 cm beyond the tcp) clear the
/// table by 2 cm and the hand, 4.5 cm above the tcp, meets the box face below its top edge.
const PUSH_Z: f64 = 0.03;
/// How far ahead of the tcp the hand's front face is, along the push (the hand body's half depth): the
/// hand, not the fingers, meets the box.
const HAND_HALF_DEPTH: f64 = 0.0315;
/// Clearance behind the box face before the push, and the height of the approach above the box.
const APPROACH_GAP: f64 = 0.04;
const APPROACH_Z: f64 = 0.22;
/// The push is split into short keyposes: the executor moves in joint space, so a long move would let the
/// hand drift off its straight line (into the table or over the box); each one is re-aimed at the box's
/// current pose.
const PUSH_STEP: f64 = 0.12;
/// The hand's target lies this far inside the box face, so that the servos press rather than just touch.
const PRESS: f64 = 0.005;
/// Remaining push (metres) below which the expert stops.
const DONE_TOL: f64 = 0.01;
/// Push keyposes at most (0.52 m of push in PUSH_STEP pieces leaves room for slip).
const MAX_PUSHES: u32 = 8;

/// The target's centre lies under the box's bottom face: RLBench's success sensor is a thin volume at the
/// target centre on the table, which detects the box only when the box stands over it.
struct CoversTargetCentre {
    box_body: usize,
    target_body: usize,
}

impl Condition for CoversTargetCentre {
    fn check(&mut self, s: &SimState) -> bool {
        let [w, x, y, z] = s.xquat[self.box_body];
        let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
        let local = q.inverse() * (Vector3::from(s.xpos[self.target_body]) - Vector3::from(s.xpos[self.box_body]));
        // The box's bottom is on the target (within 1 cm): a box tipped onto its side does not count.
        let on_bottom = (local.z + BOX_HALF[2]).abs() <= 0.01;
        local.x.abs() <= BOX_HALF[0] && local.y.abs() <= BOX_HALF[1] && on_bottom
    }
}

struct PushBox {
    box_body: usize,
    box_joint: usize,
    target_body: usize,
    target_joint: usize,
    success: CoversTargetCentre,
    /// The task root's yaw rotation: the push runs along its y axis.
    root_rot: UnitQuaternion<f64>,
}

fn build(m: &ModelInfo, _robot: &Robot) -> Result<Box<dyn Task>> {
    let box_body = m.id(ObjKind::Body, "box")?;
    let target_body = m.id(ObjKind::Body, "target")?;
    Ok(Box::new(PushBox {
        box_body,
        box_joint: m.id(ObjKind::Joint, "box_joint")?,
        target_body,
        target_joint: m.id(ObjKind::Joint, "target_joint")?,
        success: CoversTargetCentre { box_body, target_body },
        root_rot: UnitQuaternion::identity(),
    }))
}

fn wxyz(q: &UnitQuaternion<f64>) -> [f64; 4] {
    [q.w, q.i, q.j, q.k]
}

impl Task for PushBox {
    fn setup(&mut self, sim: &mut Sim, rng: &mut ChaCha8Rng, _variation: u32) -> Result<EpisodeSetup> {
        let (root, a) = place_root(rng, MAX_YAW);
        self.root_rot = yaw(a);
        let at = |off: [f64; 2], z: f64| root + self.root_rot * Vector3::new(off[0], off[1], 0.0) + Vector3::new(0.0, 0.0, z);
        let q = wxyz(&self.root_rot);
        sim.set_free_pose(self.box_joint, at(BOX_OFFSET, BOX_HALF[2]).into(), q)?;
        sim.set_free_pose(self.target_joint, at(TARGET_OFFSET, TARGET_HALF_Z).into(), q)?;
        sim.forward()?;
        self.success.reset();
        Ok(EpisodeSetup { variation: 0, instruction: "push the box to the red area".into() })
    }

    fn success(&mut self, state: &SimState) -> bool {
        self.success.check(state)
    }

    fn expert(&mut self, state: &SimState, step: u32) -> Option<Action> {
        let box_pos = Vector3::from(state.xpos[self.box_body]);
        let target = Vector3::from(state.xpos[self.target_body]);
        let push_axis = self.root_rot * Vector3::y();
        let remaining = (target - box_pos).dot(&push_axis);
        // Where the box should be after this keypose: the approach poses sit behind the box as it is, each
        // push moves it one step on toward the target.
        let advance = match step {
            0 | 1 => -APPROACH_GAP - PRESS,
            _ if step - 2 < MAX_PUSHES && remaining > DONE_TOL => remaining.min(PUSH_STEP),
            _ => return None,
        };
        let z = if step == 0 { APPROACH_Z } else { PUSH_Z };
        // The hands are placed in the task frame around the box's goal for this keypose, so a box that
        // yawed during a push is turned back square by the arm that lags.
        let goal = box_pos + push_axis * advance;
        let behind = -(BOX_HALF[1] + HAND_HALF_DEPTH - PRESS);
        let hand = |x: f64| {
            let mut p = goal + self.root_rot * Vector3::new(x, behind, 0.0);
            p.z = TABLE_Z + z;
            p
        };
        // Pointing down, fingers opening along the box's long side.
        let rot = tool_orientation(-Vector3::z(), self.root_rot * Vector3::x());
        Some(Action { right: keypose(hand(RIGHT_PUSH_X), &rot, true), left: keypose(hand(LEFT_PUSH_X), &rot, true) })
    }
}
