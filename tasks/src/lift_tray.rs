//! PerAct2 `bimanual_lift_tray` (LT): a 0.21 × 0.36 m tray (0.45 kg) on posts, long axis along the task
//! root's y, with a 0.04 m cube at its centre. The right gripper comes from −y, the left from +y; each
//! pinches one short end of the tray between its pads (held by friction alone, as RLBench does not
//! register the tray as graspable) and both lift it. Success: tray and item at world z ≥ 1.2, the tray
//! held by both grippers.

use crate::conditions::{All, Condition, GraspedBy, LiftedAbove};
use crate::geometry::{keypose, nearest_half_turn, place_root, tool_orientation, yaw};
use crate::{EpisodeSetup, Task, TaskSpec};
use anyhow::Result;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use contract::{Action, ArmKeypose};
use rand_chacha::ChaCha8Rng;
use scenes::{ArmIds, ModelInfo, ObjKind, Robot, Sim, SimState};

pub const SPEC: TaskSpec = TaskSpec { name: "lift_tray", abbr: "LT", scene: "lift_tray.xml", variations: 1, build };

const MAX_YAW: f64 = 22.5 * std::f64::consts::PI / 180.0;
const SUCCESS_Z: f64 = 1.2;
/// Tray centre above the table [TTM: raised about 0.11], half length along its long axis, half thickness.
const TRAY_HEIGHT: f64 = 0.11;
const TRAY_HALF_LENGTH: f64 = 0.18;
const TRAY_HALF_THICKNESS: f64 = 0.003;
const ITEM_HALF_SIZE: f64 = 0.02;
/// Expert geometry. The tcp pinches the tray this far in from its end (the 2.1 cm long pads then cover
/// 1–3 cm of the end, as PerAct2's grasps 1.7 cm in); the pre-grasp stands this far further out; the lift
/// takes the tray centre to 0.51 above the table (PerAct2 lifts to task z 0.50), 1.262 in the world.
const PINCH_INSET: f64 = 0.02;
const STANDOFF: f64 = 0.10;
const LIFT: f64 = 0.40;

/// A tool pose: tcp position and orientation (world).
type Pose = (Vector3<f64>, UnitQuaternion<f64>);

struct LiftTray {
    stand_joint: usize,
    tray_joint: usize,
    item_joint: usize,
    tray_body: usize,
    /// Right then left.
    arms: [ArmIds; 2],
    success: All,
    /// The pinch poses (right, left), fixed when the grippers close so that the lift raises exactly them.
    pinch: Option<[Pose; 2]>,
}

fn build(m: &ModelInfo, robot: &Robot) -> Result<Box<dyn Task>> {
    let tray_body = m.id(ObjKind::Body, "tray")?;
    let item_body = m.id(ObjKind::Body, "item")?;
    let tray_geoms = vec![m.id(ObjKind::Geom, "tray")?];
    let [left, right] = robot.arms.clone();
    let success = All(vec![
        Box::new(LiftedAbove { body: tray_body, z: SUCCESS_Z }) as Box<dyn Condition>,
        Box::new(LiftedAbove { body: item_body, z: SUCCESS_Z }),
        Box::new(GraspedBy { arm: right.clone(), object_geoms: tray_geoms.clone() }),
        Box::new(GraspedBy { arm: left.clone(), object_geoms: tray_geoms }),
    ]);
    Ok(Box::new(LiftTray {
        stand_joint: m.id(ObjKind::Joint, "stand_joint")?,
        tray_joint: m.id(ObjKind::Joint, "tray_joint")?,
        item_joint: m.id(ObjKind::Joint, "item_joint")?,
        tray_body,
        arms: [right, left],
        success,
        pinch: None,
    }))
}

impl LiftTray {
    /// Pinch poses on the tray as it lies now, right then left: on the tray's long axis, `PINCH_INSET` in
    /// from each end, fingers opening across the plate. The grippers approach along world ±y whatever the
    /// tray's yaw (the pads, rotated by at most 22.5° against the end edge, still lie wholly on the plate):
    /// PerAct2's approach turns with the tray, and at the far corner of the placement area that points the
    /// far gripper back toward its base, out of reach.
    fn pinch_poses(&self, s: &SimState) -> [Pose; 2] {
        let [w, x, y, z] = s.xquat[self.tray_body];
        let rot = UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z));
        let center = Vector3::from(s.xpos[self.tray_body]);
        let (long, normal) = (rot * Vector3::y(), rot * Vector3::z());
        // The right end is at −y (the right arm's half), the left at +y.
        [1.0, -1.0].map(|inward| {
            let approach = Vector3::y() * inward;
            (center - long * inward * (TRAY_HALF_LENGTH - PINCH_INSET), tool_orientation(approach, normal))
        })
    }
}

impl Task for LiftTray {
    fn setup(&mut self, sim: &mut Sim, rng: &mut ChaCha8Rng, _variation: u32) -> Result<EpisodeSetup> {
        let (root, angle) = place_root(rng, MAX_YAW);
        let q = yaw(angle).into_inner();
        let quat = [q.w, q.i, q.j, q.k];
        let tray = root + Vector3::z() * TRAY_HEIGHT;
        sim.set_free_pose(self.stand_joint, root.into(), quat)?;
        sim.set_free_pose(self.tray_joint, tray.into(), quat)?;
        // RLBench resets the item onto the tray's centre every episode.
        let item = tray + Vector3::z() * (TRAY_HALF_THICKNESS + ITEM_HALF_SIZE);
        sim.set_free_pose(self.item_joint, item.into(), quat)?;
        sim.forward()?;
        self.success.reset();
        self.pinch = None;
        Ok(EpisodeSetup { variation: 0, instruction: "Lift the tray".into() })
    }

    fn success(&mut self, state: &SimState) -> bool {
        self.success.check(state)
    }

    /// PerAct2's three zipped steps: both grippers to their pre-grasp outside the tray's ends; in to the
    /// ends, close; lift.
    fn expert(&mut self, s: &SimState, step: u32) -> Option<Action> {
        if step <= 1 {
            self.pinch = Some(self.pinch_poses(s));
        }
        // Each arm is asked for the half turn of its grasp nearest its present orientation (the tray is
        // pinched the same either way), so that no keypose rolls a wrist that holds the tray.
        let [right, left] = self.pinch?;
        let near = |i: usize, (p, r): Pose| (p, nearest_half_turn(&r, &self.arms[i].tcp_quat(s)));
        let (right, left) = (near(0, right), near(1, left));
        let standoff = |(p, r): Pose| keypose(p - (r * Vector3::z()) * STANDOFF, &r, true);
        let pinched = |(p, r): Pose| keypose(p, &r, false);
        let lifted = |(p, r): Pose| keypose(p + Vector3::z() * LIFT, &r, false);
        let both = |f: &dyn Fn(Pose) -> ArmKeypose| Some(Action { right: f(right), left: f(left) });
        match step {
            0 => both(&standoff),
            1 => both(&pinched),
            2 => both(&lifted),
            _ => None,
        }
    }
}
