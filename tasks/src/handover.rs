//! What PerAct2's two handover tasks (`handover_item`, `handover_item_easy`) share: the left arm picks an
//! item from the table and holds it out at a fixed handover point, the right arm takes it, the left lets
//! go. Success (both tasks): the item held by the right gripper, not by the left, centre at world
//! z ≥ 0.8. The tasks differ only in what stands on the table (`ItemLayout`) and in the item's shape
//! (`Handover`).

use crate::conditions::{All, Condition, GraspedBy, LiftedAbove, Not};
use crate::geometry::{keypose, nearest_half_turn, tool_orientation};
use crate::{EpisodeSetup, Task};
use anyhow::Result;
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use policy::Action;
use rand_chacha::ChaCha8Rng;
use scenes::{ArmIds, Robot, Sim, SimState};

/// RLBench's `LiftedCondition(item, 0.8)` of both handover tasks (world z of the item's origin).
const SUCCESS_Z: f64 = 0.8;
/// How far the grippers stand off their grasp along the approach axis before moving in (and the left
/// gripper's retreat after letting go).
const STANDOFF: f64 = 0.12;
/// Height of the pre-grasp pose above the pick, and how high the left lifts the item straight up before
/// carrying it to the handover point (clear of the other items).
const ABOVE_PICK: f64 = 0.10;
const LIFT: f64 = 0.20;
/// The left gripper faces −y at the handover (toward the right arm), the right gripper +y (PerAct2's
/// approach axes for this pair of arms).
const LEFT_APPROACH: Vector3<f64> = Vector3::new(0.0, -1.0, 0.0);
const RIGHT_APPROACH: Vector3<f64> = Vector3::new(0.0, 1.0, 0.0);
/// Finger footprint of an open gripper around its tcp, for choosing the pick axis with the fewest
/// neighbours under the fingers: fingers reach this far along the opening axis (open pad at 0.04 plus
/// the finger's thickness) and this far across it (the finger's half width) …
const FINGER_REACH: f64 = 0.06;
const FINGER_HALF_WIDTH: f64 = 0.01;
/// … and a neighbour counts when its circumscribed circle (a 0.04 cube's: 0.02·√2) enters that footprint.
const NEIGHBOUR_RADIUS: f64 = 0.0283;

/// A tool pose: tcp position and orientation (world).
type Pose = (Vector3<f64>, UnitQuaternion<f64>);

/// Geometry of one handover: where it happens and where the two grippers take hold of the item.
pub(crate) struct Handover {
    /// Where the item's centre is held out for the handover (world; both tasks keep it fixed).
    pub point: Vector3<f64>,
    /// Height of the left tcp above the item's centre when picking it from the top.
    pub pick_above_center: f64,
    /// Where the right tcp takes the item: this far from its centre toward its free end (the end that
    /// points away from the left gripper).
    pub take_beyond_center: f64,
}

/// What stands on the table and how it is placed: the part of a handover task that differs between the
/// two PerAct2 variants.
pub(crate) trait ItemLayout: Send {
    /// Places the items for a new episode (the handover item is `HandoverTask::item`) and says which
    /// variation and instruction it drew.
    fn place(&mut self, sim: &mut Sim, rng: &mut ChaCha8Rng, variation: u32) -> Result<EpisodeSetup>;
}

/// A handover task: a layout, the item to hand over, and the shared expert and success condition.
pub(crate) struct HandoverTask<L: ItemLayout> {
    layout: L,
    geometry: Handover,
    item: usize,
    /// Bodies of the other objects on the table (the pick avoids putting fingers on them).
    neighbours: Vec<usize>,
    /// Left then right.
    arms: [ArmIds; 2],
    success: All,
    /// The left gripper's pick pose and the right gripper's take pose, fixed when first computed so that
    /// later keyposes hold them.
    pick: Option<Pose>,
    take: Option<Pose>,
}

impl<L: ItemLayout> HandoverTask<L> {
    pub fn new(layout: L, geometry: Handover, robot: &Robot, item: usize, item_geoms: Vec<usize>, neighbours: Vec<usize>) -> Self {
        let [left, right] = robot.arms.clone();
        let success = All(vec![
            Box::new(GraspedBy { arm: right.clone(), object_geoms: item_geoms.clone() }) as Box<dyn Condition>,
            Box::new(Not(Box::new(GraspedBy { arm: left.clone(), object_geoms: item_geoms }))),
            Box::new(LiftedAbove { body: item, z: SUCCESS_Z }),
        ]);
        HandoverTask { layout, geometry, item, neighbours, arms: [left, right], success, pick: None, take: None }
    }

    /// Top-down pick of the item as it stands now: fingers on the pair of side faces with the fewest
    /// neighbours under the fingers, of equal ones the pair facing closest to ±x (from there the left
    /// wrist only pitches to present the item toward −y).
    fn pick_pose(&self, s: &SimState) -> Pose {
        let center = Vector3::from(s.xpos[self.item]);
        let axes = body_axes(s, self.item);
        let crowding = |u: &Vector3<f64>| {
            let across = Vector3::z().cross(u);
            self.neighbours
                .iter()
                .filter(|&&b| {
                    let d = Vector3::from(s.xpos[b]) - center;
                    d.dot(u).abs() < FINGER_REACH + NEIGHBOUR_RADIUS && d.dot(&across).abs() < FINGER_HALF_WIDTH + NEIGHBOUR_RADIUS
                })
                .count()
        };
        let side_axes = [0, 1].map(|i| {
            let a = axes.column(i).into_owned();
            Vector3::new(a.x, a.y, 0.0).normalize()
        });
        let opening = side_axes
            .into_iter()
            .min_by(|a, b| crowding(a).cmp(&crowding(b)).then(b.x.abs().total_cmp(&a.x.abs())))
            .expect("two side axes");
        (center + Vector3::z() * self.geometry.pick_above_center, tool_orientation(-Vector3::z(), opening))
    }

    /// Left tcp while presenting the item: the item's centre at the handover point, its top (the end the
    /// left gripper holds) toward +y.
    fn present_pose(&self) -> Pose {
        (self.geometry.point - LEFT_APPROACH * self.geometry.pick_above_center, tool_orientation(LEFT_APPROACH, Vector3::x()))
    }

    /// Where the right gripper waits: in line with its nominal take pose, `STANDOFF` back.
    fn wait_pose(&self) -> Pose {
        let take = self.geometry.point + LEFT_APPROACH * self.geometry.take_beyond_center;
        (take - RIGHT_APPROACH * STANDOFF, tool_orientation(RIGHT_APPROACH, Vector3::z()))
    }

    /// The right gripper's grasp of the item as the left holds it now: along the item's axis that points
    /// most nearly away from the left gripper, fingers on the faces that face most nearly up and down.
    fn take_pose(&self, s: &SimState) -> Pose {
        let center = Vector3::from(s.xpos[self.item]);
        let axes = body_axes(s, self.item);
        let along = (0..3).max_by(|&a, &b| axes.column(a).dot(&LEFT_APPROACH).abs().total_cmp(&axes.column(b).dot(&LEFT_APPROACH).abs())).unwrap();
        let free_end = axes.column(along).into_owned() * axes.column(along).dot(&LEFT_APPROACH).signum();
        let vertical = (0..3).filter(|&a| a != along).max_by(|&a, &b| axes.column(a).z.abs().total_cmp(&axes.column(b).z.abs())).unwrap();
        let opening = axes.column(vertical).into_owned();
        (center + free_end * self.geometry.take_beyond_center, tool_orientation(-free_end, opening))
    }
}

/// A body's rotation matrix (columns = its axes in the world).
fn body_axes(s: &SimState, body: usize) -> Matrix3<f64> {
    let [w, x, y, z] = s.xquat[body];
    *UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)).to_rotation_matrix().matrix()
}

impl<L: ItemLayout> Task for HandoverTask<L> {
    fn setup(&mut self, sim: &mut Sim, rng: &mut ChaCha8Rng, variation: u32) -> Result<EpisodeSetup> {
        let setup = self.layout.place(sim, rng, variation)?;
        sim.forward()?;
        self.success.reset();
        self.pick = None;
        self.take = None;
        Ok(setup)
    }

    fn success(&mut self, state: &SimState) -> bool {
        self.success.check(state)
    }

    /// PerAct2's six zipped steps, with the right's close and the left's release as two keyposes:
    /// 0 left above the item, right waiting; 1 left down and closes; 2 left lifts; 3 left presents the item
    /// at the handover point; 4 right moves in and closes; 5 left opens; 6 left retreats.
    fn expert(&mut self, s: &SimState, step: u32) -> Option<Action> {
        // Each arm is asked for the half turn of its grasp nearest its present orientation, so that no
        // keypose rolls a wrist that holds the item.
        let pose = |arm: usize, (p, r): Pose, open: bool| keypose(p, &nearest_half_turn(&r, &self.arms[arm].tcp_quat(s)), open);
        // The pick follows the item until the left closes on it (a nudge by the descending fingers is
        // followed), then stays fixed.
        if step <= 1 {
            self.pick = Some(self.pick_pose(s));
        }
        if step == 4 {
            self.take = Some(self.take_pose(s));
        }
        let pick = self.pick?;
        let present = self.present_pose();
        let retreat = (present.0 - LEFT_APPROACH * STANDOFF, present.1);
        let raised = |lift: f64| (pick.0 + Vector3::z() * lift, pick.1);
        let wait = pose(1, self.wait_pose(), true);
        let (left, right) = match step {
            0 => (pose(0, raised(ABOVE_PICK), true), wait),
            1 => (pose(0, pick, false), wait),
            2 => (pose(0, raised(LIFT), false), wait),
            3 => (pose(0, present, false), wait),
            4 => (pose(0, present, false), pose(1, self.take?, false)),
            5 => (pose(0, present, true), pose(1, self.take?, false)),
            6 => (pose(0, retreat, true), pose(1, self.take?, false)),
            _ => return None,
        };
        Some(Action { left, right })
    }
}
