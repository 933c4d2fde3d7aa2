//! PerAct2 `bimanual_pick_plate` (PP): a plate lying flat cannot be grasped, so the left gripper presses
//! its −x rim down, the plate pivots about its foot and the +x rim rises; the right gripper takes the raised
//! rim and lifts the plate until its centre is at world z ≥ 1.0.

use crate::conditions::LiftedAbove;
use crate::geometry::{keypose, place_root, tool_orientation, TABLE_TOP};
use crate::{Episode, Task, TaskSpec};
use anyhow::Result;
use contract::Action;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use rand_chacha::ChaCha8Rng;
use robot::Robot;
use scenes::{ModelInfo, ObjKind, SceneWriter, SimState};

pub const SPEC: TaskSpec = TaskSpec { name: "pick_plate", abbr: "PP", scene: "pick_plate.xml", variations: 1, graspables: &["plate"], build };

/// Plate centre relative to the task root ([TTM]); the plate's origin is this high above its bottom.
const PLATE_OFFSET: [f64; 2] = [-0.03, -0.31];
const ORIGIN_HEIGHT: f64 = 0.008;
const SUCCESS_Z: f64 = 1.0;
/// The task's model bounding box in the root frame (x, y), from PerAct2's model (reference/peract2_audit.md §1).
const BBOX_MIN: [f64; 2] = [-0.19, -0.38];
const BBOX_MAX: [f64; 2] = [0.13, 0.13];
/// The rim (see pick_plate.xml): its mid-surface rises at RIM_SLOPE from the foot to the edge at radius
/// RIM_EDGE, where it is RIM_EDGE_Z above the plate's origin; it is 3 mm thick.
const RIM_SLOPE: f64 = 0.4241; // 24.3°
const RIM_EDGE: f64 = 0.075;
const RIM_EDGE_Z: f64 = 0.0085;
const RIM_HALF_THICKNESS: f64 = 0.0015;
/// The foot's edge (radius), the pivot the plate tilts about.
const FOOT_EDGE: f64 = 0.046;
/// Where the left gripper presses: on the −x rim at this radius.
const PRESS_RADIUS: f64 = 0.062;
/// How far the fingertips reach beyond the tool centre point.
const FINGERTIP: f64 = 0.01;
/// Left fingertips: first this far above the rim, then pressed down to this height above the table (the
/// rim's underside reaches the table at a tilt equal to the rim's slope, with its 3 mm top just below).
const PRESS_HOVER: f64 = 0.04;
const PRESS_DOWN_Z: f64 = 0.005;
/// Right gripper: the tcp sits this far in from the rim's edge along the rim, so the pads (which reach
/// 1 cm past the tcp and 1.1 cm behind it) lie wholly on the rim; it comes in along the rim from these
/// distances back.
const GRASP_DEPTH: f64 = 0.013;
const PRE_GRASP_FAR: f64 = 0.07;
const PRE_GRASP_NEAR: f64 = 0.04;
/// Where the right hand carries the plate, relative to the grasp: 0.34 m up leaves the plate's centre
/// near z 1.11, 0.11 m above the success height, and the small move back toward the robot keeps far
/// plates in reach of the pitched-down hand (PerAct2 lifts to task (0.10, −0.18, 0.40)).
const LIFT: [f64; 3] = [-0.07, 0.0, 0.34];
/// The left hand withdraws from the pressed rim up and toward its own side, out of the path the plate
/// takes as the right hand lifts it.
const LEFT_RETREAT: [f64; 3] = [0.0, 0.2, 0.15];

struct PickPlate {
    plate_body: usize,
    plate_joint: usize,
    /// Where the left fingertips press (world), fixed once the press starts.
    press_at: Vector3<f64>,
    /// The right tcp's grasp pose, fixed when the grasp is made.
    grasp: (Vector3<f64>, UnitQuaternion<f64>),
}

fn build(m: &ModelInfo, _robot: &Robot) -> Result<Box<dyn Task>> {
    Ok(Box::new(PickPlate {
        plate_body: m.id(ObjKind::Body, "plate")?,
        plate_joint: m.id(ObjKind::Joint, "plate_joint")?,
        press_at: Vector3::zeros(),
        grasp: (Vector3::zeros(), UnitQuaternion::identity()),
    }))
}

/// The right grasp on the +x rim for a plate at `pos` with orientation `rot`: the tcp on the rim's
/// mid-surface GRASP_DEPTH in from the edge, approaching inward along the rim, fingers opening across it
/// (so the squeeze is normal to the rim, whatever the tilt).
fn rim_grasp(pos: Vector3<f64>, rot: &UnitQuaternion<f64>) -> (Vector3<f64>, UnitQuaternion<f64>) {
    let along = rot * Vector3::new(1.0, 0.0, RIM_SLOPE.tan()).normalize();
    let normal = rot * Vector3::new(-RIM_SLOPE.sin(), 0.0, RIM_SLOPE.cos());
    let edge = pos + rot * Vector3::new(RIM_EDGE, 0.0, RIM_EDGE_Z);
    (edge - along * GRASP_DEPTH, tool_orientation(-along, normal))
}

/// The plate as it will be once pressed: pivoted about the foot's −x edge until the rim's underside lies
/// on the table (a tilt equal to the rim's slope).
fn tilted(pos: Vector3<f64>) -> (Vector3<f64>, UnitQuaternion<f64>) {
    let rot = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -RIM_SLOPE);
    let pivot = pos + Vector3::new(-FOOT_EDGE, 0.0, -ORIGIN_HEIGHT);
    (pivot + rot * (pos - pivot), rot)
}

impl Task for PickPlate {
    fn setup(&mut self, scene: &mut SceneWriter<'_>, rng: &mut ChaCha8Rng, _variation: u32) -> Result<Episode> {
        // PerAct2 places this task's root without rotation.
        let (root, _) = place_root(rng, BBOX_MIN, BBOX_MAX, 0.0);
        let pos = root + Vector3::new(PLATE_OFFSET[0], PLATE_OFFSET[1], ORIGIN_HEIGHT);
        scene.place_free(self.plate_joint, pos, &UnitQuaternion::identity())?;
        Ok(Episode { variation: 0, instruction: "pick up the plate".into(), success: Box::new(LiftedAbove { body: self.plate_body, z: SUCCESS_Z }) })
    }

    /// PerAct2's four zipped steps, the last split in two: (0) left above the −x rim, closing, right far
    /// back from where the raised rim will be; (1) left presses the rim down, right closer; (2) right takes
    /// the rim and closes, left holds; (3) left withdraws up and to its side while the right holds the rim;
    /// (4) right lifts. Withdrawing first keeps the left hand out of the plate's path as it is lifted.
    fn expert(&mut self, state: &SimState, step: u32) -> Option<Action> {
        let pos = Vector3::from(state.xpos[self.plate_body]);
        let [w, x, y, z] = state.xquat[self.plate_body];
        let rot = UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z));
        if step == 0 {
            let rim_top = RIM_EDGE_Z - (RIM_EDGE - PRESS_RADIUS) * RIM_SLOPE.tan() + RIM_HALF_THICKNESS / RIM_SLOPE.cos();
            self.press_at = pos + rot * Vector3::new(-PRESS_RADIUS, 0.0, rim_top);
        }
        // Left pointing down with the fingers opening along x: about the world y axis the left wrist
        // works at its j7 limit, so raising the hand afterwards would take the IK to the flipped wrist,
        // a half-turn sweep of the fingers past the plate.
        let down = tool_orientation(-Vector3::z(), Vector3::x());
        let left = |fingertips: Vector3<f64>| keypose(fingertips + Vector3::new(0.0, 0.0, FINGERTIP), &down, false);
        let pressed = Vector3::new(self.press_at.x, self.press_at.y, TABLE_TOP + PRESS_DOWN_Z);
        // Before the press the right hand lines up with where the raised rim will be.
        let pre_grasp = |back: f64| {
            let (p, r) = tilted(pos);
            let (g, gr) = rim_grasp(p, &r);
            keypose(g + gr * Vector3::new(0.0, 0.0, -back), &gr, true)
        };
        let (left, right) = match step {
            0 => (left(self.press_at + Vector3::new(0.0, 0.0, PRESS_HOVER)), pre_grasp(PRE_GRASP_FAR)),
            1 => (left(pressed), pre_grasp(PRE_GRASP_NEAR)),
            2 => {
                // The grasp follows the plate as it actually tilted.
                self.grasp = rim_grasp(pos, &rot);
                (left(pressed), keypose(self.grasp.0, &self.grasp.1, false))
            }
            3 | 4 => {
                let lift = if step == 4 { Vector3::from(LIFT) } else { Vector3::zeros() };
                (left(pressed + Vector3::from(LEFT_RETREAT)), keypose(self.grasp.0 + lift, &self.grasp.1, false))
            }
            _ => return None,
        };
        Some(Action { left, right })
    }
}
