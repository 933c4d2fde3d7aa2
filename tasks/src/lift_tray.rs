//! PerAct2 `bimanual_lift_tray` (LT): a 0.21 × 0.36 m tray (0.45 kg) on posts, long axis along the task
//! root's y, with a 0.04 m cube at its centre. The right gripper comes from −y, the left from +y; each
//! pinches one short end of the tray between its pads (held by friction alone, as RLBench does not
//! register the tray as graspable) and both lift it. Success: tray and item at world z ≥ 1.2, the tray
//! held by both grippers.

use crate::conditions::{held_by, All, Condition, LiftedAbove};
use crate::geometry::{keypose, nearest_half_turn, place_root, tool_orientation, yaw, TABLE_TOP};
use crate::{Episode, Task, TaskSpec};
use anyhow::Result;
use contract::{Action, ArmKeypose};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use rand_chacha::ChaCha8Rng;
use robot::{ArmIds, Robot};
use scenes::{ModelInfo, ObjKind, SceneWriter, SimState};

pub const SPEC: TaskSpec = TaskSpec { name: "lift_tray", abbr: "LT", scene: "lift_tray.xml", variations: 1, graspables: &["item"], build };

/// The task's model bounding box in the root frame (x, y), from PerAct2's model (reference/peract2_audit.md §1).
const BBOX_MIN: [f64; 2] = [-0.11, -0.20];
const BBOX_MAX: [f64; 2] = [0.11, 0.30];
const MAX_YAW: f64 = 22.5 * std::f64::consts::PI / 180.0;
const SUCCESS_Z: f64 = 1.2;
/// Tray centre above the table [TTM: raised about 0.11].
const TRAY_HEIGHT: f64 = 0.11;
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
    item_body: usize,
    tray_geoms: Vec<usize>,
    /// Half extents of the tray (long axis y) and of the item (from the MJCF).
    tray_half: [f64; 3],
    item_half: [f64; 3],
    /// Left then right.
    arms: [ArmIds; 2],
    /// The pinch poses (left, right), fixed when the grippers close so that the lift raises exactly them.
    pinch: Option<[Pose; 2]>,
}

fn build(m: &ModelInfo, robot: &Robot) -> Result<Box<dyn Task>> {
    Ok(Box::new(LiftTray {
        stand_joint: m.id(ObjKind::Joint, "stand_joint")?,
        tray_joint: m.id(ObjKind::Joint, "tray_joint")?,
        item_joint: m.id(ObjKind::Joint, "item_joint")?,
        tray_body: m.id(ObjKind::Body, "tray")?,
        item_body: m.id(ObjKind::Body, "item")?,
        tray_geoms: vec![m.id(ObjKind::Geom, "tray")?],
        tray_half: m.geom_size_of("tray")?,
        item_half: m.geom_size_of("item")?,
        arms: robot.arms.clone(),
        pinch: None,
    }))
}

impl LiftTray {
    /// Pinch poses on the tray as it lies now, left then right: on the tray's long axis, `PINCH_INSET` in
    /// from each end, fingers opening across the plate. The grippers approach along world ±y whatever the
    /// tray's yaw (the pads, rotated by at most 22.5° against the end edge, still lie wholly on the plate):
    /// PerAct2's approach turns with the tray, and at the far corner of the placement area that points the
    /// far gripper back toward its base, out of reach.
    fn pinch_poses(&self, s: &SimState) -> [Pose; 2] {
        let [w, x, y, z] = s.xquat[self.tray_body];
        let rot = UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z));
        let center = Vector3::from(s.xpos[self.tray_body]);
        let (long, normal) = (rot * Vector3::y(), rot * Vector3::z());
        // The left end is at +y (the left arm's half), the right at −y.
        [-1.0, 1.0].map(|inward| {
            let approach = Vector3::y() * inward;
            (center - long * inward * (self.tray_half[1] - PINCH_INSET), tool_orientation(approach, normal))
        })
    }
}

impl Task for LiftTray {
    fn setup(&mut self, scene: &mut SceneWriter<'_>, rng: &mut ChaCha8Rng, _variation: u32) -> Result<Episode> {
        let (root, angle) = place_root(rng, BBOX_MIN, BBOX_MAX, MAX_YAW);
        let rot = yaw(angle);
        // The stand rests on the table top; the tray on the stand's posts.
        let stand = Vector3::new(root.x, root.y, TABLE_TOP);
        let tray = stand + Vector3::z() * TRAY_HEIGHT;
        scene.place_free(self.stand_joint, stand, &rot)?;
        scene.place_free(self.tray_joint, tray, &rot)?;
        // RLBench resets the item onto the tray's centre every episode.
        let item = tray + Vector3::z() * (self.tray_half[2] + self.item_half[2]);
        scene.place_free(self.item_joint, item, &rot)?;
        self.pinch = None;
        let [left, right] = self.arms.clone();
        let success = All(vec![
            Box::new(LiftedAbove { body: self.tray_body, z: SUCCESS_Z }) as Box<dyn Condition>,
            Box::new(LiftedAbove { body: self.item_body, z: SUCCESS_Z }),
            // RLBench: the tray detected by both grippers' attach volumes (between the fingers).
            Box::new(held_by(&left, self.tray_geoms.clone())),
            Box::new(held_by(&right, self.tray_geoms.clone())),
        ]);
        Ok(Episode { variation: 0, instruction: "Lift the tray".into(), success: Box::new(success) })
    }

    /// PerAct2's three zipped steps: both grippers to their pre-grasp outside the tray's ends; in to the
    /// ends, close; lift.
    fn expert(&mut self, s: &SimState, step: u32) -> Option<Action> {
        if step <= 1 {
            self.pinch = Some(self.pinch_poses(s));
        }
        // Each arm is asked for the half turn of its grasp nearest its present orientation (the tray is
        // pinched the same either way), so that no keypose rolls a wrist that holds the tray.
        let [left, right] = self.pinch?;
        let near = |i: usize, (p, r): Pose| (p, nearest_half_turn(&r, &self.arms[i].tip_quat(s)));
        let (left, right) = (near(0, left), near(1, right));
        let standoff = |(p, r): Pose| keypose(p - (r * Vector3::z()) * STANDOFF, &r, true);
        let pinched = |(p, r): Pose| keypose(p, &r, false);
        let lifted = |(p, r): Pose| keypose(p + Vector3::z() * LIFT, &r, false);
        let both = |f: &dyn Fn(Pose) -> ArmKeypose| Some(Action { left: f(left), right: f(right) });
        match step {
            0 => both(&standoff),
            1 => both(&pinched),
            2 => both(&lifted),
            _ => None,
        }
    }
}
