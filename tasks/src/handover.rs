//! What PerAct2's two handover tasks (`handover_item`, `handover_item_easy`) share: the left arm picks an
//! item from the table and holds it out at a fixed handover point, the right arm takes it, the left lets
//! go. Success (both tasks): the item held by the right gripper, not by the left, centre at world
//! z ≥ 0.8. The tasks differ only in what stands on the table (`ItemLayout`) and in the item's shape
//! (`Handover`).
//!
//! The expert of both (`HandoverExpert`) reads the item's pose and the other items' (`Inputs`), the arms'
//! tool frames and the left arm's base (fixed in the model).

use crate::conditions::{held_by, not_held_by, All, Condition, LiftedAbove};
use crate::expert::{oracle_keypose, Arms, Estimate, Expert, ExpertInputs, Field, Unknown, Value};
use crate::geometry::{keypose, nearest_half_turn, tool_orientation, world_fixed_position};
use crate::{Episode, Stage, Task};
use anyhow::Result;
use contract::Action;
use nalgebra::{Isometry3, Matrix3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rand_chacha::ChaCha8Rng;
use robot::{ArmIds, Robot};
use scenes::{ModelInfo, ObjKind, SceneWriter, SimState};

/// RLBench's `LiftedCondition(item, 0.8)` of both handover tasks (world z of the item's origin).
const SUCCESS_Z: f64 = 0.8;
/// How far the pre-grasp stands back from the pick along the approach, how high the left lifts the item
/// straight up before carrying it to the handover point (clear of the other items), and how far the right
/// waits back from its take (and the left retreats after letting go).
const ABOVE_PICK: f64 = 0.10;
const LIFT: f64 = 0.20;
const STANDOFF: f64 = 0.12;
/// The left gripper faces −y at the handover (toward the right arm), the right gripper +y (PerAct2's
/// approach axes for this pair of arms).
const LEFT_APPROACH: Vector3<f64> = Vector3::new(0.0, -1.0, 0.0);
const RIGHT_APPROACH: Vector3<f64> = Vector3::new(0.0, 1.0, 0.0);
/// Footprint of one open finger around the pick, for keeping fingers off the other items: centred this
/// far out along the opening axis (open pad at 0.04 plus the finger's thickness), with these half extents
/// along and across that axis.
const FINGER_OUT: f64 = 0.0485;
const FINGER_HALF: [f64; 2] = [0.0085, 0.01];
/// The other items on the table are HO's 0.04 m cubes; a finger closer to one than this margin is in
/// its way.
const NEIGHBOUR_HALF: f64 = 0.02;
const CLEARANCE: f64 = 0.008;
/// The right's waiting gripper, from its tcp back along its approach to the end of its hand (horizontally),
/// and how far the item must stand from it for the left's pick to pass it: the left's open hand reaches
/// 0.10 to either side of the item along its opening axis, the right's hand 0.045 across its own, and a
/// 1.5 cm margin. An item nearer than that (on the right's side of the table, where RLBench's placement
/// about the workspace centre puts HE's item in about half the episodes) is picked with the right still at
/// home; the right moves to its wait once the item is presented.
const WAIT_HAND_LENGTH: f64 = 0.15;
const WAIT_CLEARANCE: f64 = 0.16;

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
    fn place(&mut self, scene: &mut SceneWriter<'_>, rng: &mut ChaCha8Rng, variation: u32) -> Result<Placed>;
}

/// What the expert of both handover tasks reads: the item's pose (its centre and axes: the plan's pick at
/// keyposes 0 and 1, the right's take when it closes) and the other items' (HO's four other cubes, none in
/// HE; their centres and yaws, which the pick keeps its fingers off, at keyposes 0 and 1), in the model's
/// order. The expert reads neither at the other keyposes (it holds the plan and the take it fixed), so an
/// estimator may leave them unknown there.
#[derive(Clone, Debug, PartialEq)]
pub struct Inputs {
    pub item: Estimate<Isometry3<f64>>,
    pub others: Vec<Estimate<Isometry3<f64>>>,
}

/// Both tasks' items look the same after a quarter turn about their own z (HO's cube, HE's upright square
/// cuboid); the expert chooses among their side faces itself.
const ITEM_Z_PERIOD: f64 = std::f64::consts::FRAC_PI_2;

impl ExpertInputs for Inputs {
    fn fields(&self) -> Vec<Field> {
        let pose = |p: Isometry3<f64>| Value::Pose {
            pose: p,
            z_period: Some(ITEM_Z_PERIOD),
        };
        std::iter::once(Field::new("item", self.item.value(pose)))
            .chain(
                self.others
                    .iter()
                    .enumerate()
                    .map(|(k, o)| Field::new(format!("other item {k}"), o.value(pose))),
            )
            .collect()
    }
}

/// What a layout drew for an episode.
pub(crate) struct Placed {
    pub variation: u32,
    pub instruction: String,
}

/// The expert's plan, fixed when the left closes on the item: its pick, how it presents the item, where the
/// right waits, and whether it waits there from the start (PerAct2's order) or only once the item is
/// presented (`late`: the item stands where the left's pick would meet the waiting right).
#[derive(Clone, Copy)]
struct Plan {
    pick: Pose,
    present: Pose,
    wait: Pose,
    late: bool,
}

/// The expert of both handover tasks: the handover's geometry (the task's), the left arm's base (where the
/// model fixes it), and what it fixes during an episode.
pub struct HandoverExpert {
    geometry: Handover,
    left_base: Vector3<f64>,
    plan: Option<Plan>,
    /// The right gripper's take, fixed when it closes so that later keyposes hold it.
    take: Option<Pose>,
    /// The right's tool pose at the start, which a late plan holds until the item is presented.
    start_right: Option<Pose>,
}

impl HandoverExpert {
    pub(crate) fn new(geometry: Handover, m: &ModelInfo) -> Result<HandoverExpert> {
        Ok(HandoverExpert {
            geometry,
            left_base: world_fixed_position(m, m.id(ObjKind::Body, "left_link0")?)?,
            plan: None,
            take: None,
            start_right: None,
        })
    }
}

/// A handover task: a layout, the item to hand over, and the shared expert and success condition.
pub(crate) struct HandoverTask<L: ItemLayout> {
    layout: L,
    item: usize,
    item_geoms: Vec<usize>,
    /// Bodies of the other items on the table (the pick keeps its fingers off them).
    neighbours: Vec<usize>,
    /// Left then right.
    arms: [ArmIds; 2],
    expert: HandoverExpert,
    robot: Robot,
}

impl<L: ItemLayout> HandoverTask<L> {
    pub fn new(
        layout: L,
        geometry: Handover,
        m: &ModelInfo,
        robot: &Robot,
        item: usize,
        item_geoms: Vec<usize>,
        neighbours: Vec<usize>,
    ) -> Result<Self> {
        Ok(HandoverTask {
            layout,
            item,
            item_geoms,
            neighbours,
            arms: robot.arms.clone(),
            expert: HandoverExpert::new(geometry, m)?,
            robot: robot.clone(),
        })
    }

    /// The oracle's reading of the expert's inputs: the item's and the other items' poses.
    fn read(&self, state: &SimState) -> Inputs {
        Inputs {
            item: Estimate::Known(body_pose(state, self.item)),
            others: self
                .neighbours
                .iter()
                .map(|&b| Estimate::Known(body_pose(state, b)))
                .collect(),
        }
    }
}

/// A body's pose in the world (its frame: position and orientation).
fn body_pose(s: &SimState, body: usize) -> Isometry3<f64> {
    let [w, x, y, z] = s.xquat[body];
    Isometry3::from_parts(
        Translation3::from(Vector3::from(s.xpos[body])),
        UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
    )
}

impl HandoverExpert {
    /// The plan for the item as it stands now.
    ///
    /// The pick comes straight down (PerAct2's) and closes the fingers on a pair of side faces: the pair
    /// whose fingers stay clear of the other items, of two clear pairs the one facing most nearly across
    /// the line to the left arm's base (the wrist turns least from the arm's own heading; the left reaches
    /// straight down everywhere in both tasks' boundaries, which start 0.26 m out from its base). The
    /// presentation turns the left gripper to face −y by the smaller of the two ways (fingers opening
    /// along x or along z), and the right waits with its fingers across the left's.
    fn plan(&self, inputs: &Inputs) -> Result<Plan, Unknown> {
        let item = inputs.item.need("the item")?;
        let others = inputs
            .others
            .iter()
            .enumerate()
            .map(|(k, o)| o.need(&format!("other item {k}")))
            .collect::<Result<Vec<_>, _>>()?;
        let center = item.translation.vector;
        let axes = body_axes(item);
        let base = self.left_base;
        let to_base = Vector3::new(base.x - center.x, base.y - center.y, 0.0);
        let clearance = |u: &Vector3<f64>| {
            let fingers = [-1.0, 1.0].map(|side| Rect {
                center: center + u * side * FINGER_OUT,
                axis: *u,
                half: FINGER_HALF,
            });
            others
                .iter()
                .flat_map(|&b| {
                    let cube = Rect {
                        center: b.translation.vector,
                        axis: body_axes(b).column(0).into_owned(),
                        half: [NEIGHBOUR_HALF; 2],
                    };
                    fingers.each_ref().map(|f| f.gap(&cube))
                })
                .fold(f64::INFINITY, f64::min)
        };
        let across_base = |u: &Vector3<f64>| u.dot(&to_base.normalize()).abs();
        let [a, b] = [0, 1].map(|i| {
            let c = axes.column(i);
            Vector3::new(c.x, c.y, 0.0).normalize()
        });
        let (ca, cb) = (clearance(&a), clearance(&b));
        let opening = if ca.min(cb) >= CLEARANCE {
            if across_base(&a) <= across_base(&b) {
                a
            } else {
                b
            }
        } else if ca >= cb {
            a
        } else {
            b
        };
        let pick = (
            center + Vector3::z() * self.geometry.pick_above_center,
            tool_orientation(-Vector3::z(), opening),
        );
        let [present, wait] = [(Vector3::x(), Vector3::z()), (Vector3::z(), Vector3::x())]
            .map(|(left_opening, right_opening)| {
                let present = (
                    self.geometry.point - LEFT_APPROACH * self.geometry.pick_above_center,
                    tool_orientation(LEFT_APPROACH, left_opening),
                );
                let take = self.geometry.point + LEFT_APPROACH * self.geometry.take_beyond_center;
                [
                    present,
                    (
                        take - RIGHT_APPROACH * STANDOFF,
                        tool_orientation(RIGHT_APPROACH, right_opening),
                    ),
                ]
            })
            .into_iter()
            .min_by(|x, y| turn_from(&pick.1, &x[0].1).total_cmp(&turn_from(&pick.1, &y[0].1)))
            .expect("two ways to present");
        // The item's horizontal distance from the waiting right gripper (the segment from its tcp to the end
        // of its hand).
        let back = -(wait.1 * Vector3::z()) * WAIT_HAND_LENGTH;
        let along = ((center - wait.0).dot(&back) / back.norm_squared()).clamp(0.0, 1.0);
        let gap = center - (wait.0 + back * along);
        let late = Vector3::new(gap.x, gap.y, 0.0).norm() < WAIT_CLEARANCE;
        Ok(Plan {
            pick,
            present,
            wait,
            late,
        })
    }

    /// The right gripper's grasp of the item as the left holds it now: along the item's axis that points
    /// most nearly away from the left gripper, fingers on the pair of faces the left's fingers leave free.
    fn take_pose(&self, inputs: &Inputs, arms: &Arms) -> Result<Pose, Unknown> {
        let item = inputs.item.need("the item")?;
        let center = item.translation.vector;
        let axes = body_axes(item);
        let nearest = |dir: Vector3<f64>, skip: Option<usize>| {
            (0..3)
                .filter(|&a| Some(a) != skip)
                .max_by(|&a, &b| {
                    axes.column(a)
                        .dot(&dir)
                        .abs()
                        .total_cmp(&axes.column(b).dot(&dir).abs())
                })
                .unwrap()
        };
        let along = nearest(LEFT_APPROACH, None);
        let free_end = axes.column(along).into_owned() * axes.column(along).dot(&LEFT_APPROACH).signum();
        // The left's finger opening: its tool frame's y axis.
        let left_squeeze = nearest(arms.tips[0].rotation * Vector3::y(), Some(along));
        let opening = axes.column(3 - along - left_squeeze).into_owned();
        Ok((
            center + free_end * self.geometry.take_beyond_center,
            tool_orientation(-free_end, opening),
        ))
    }
}

/// How far a gripper must turn from `from` to `to`, counting a half turn about the approach as no turn.
fn turn_from(from: &UnitQuaternion<f64>, to: &UnitQuaternion<f64>) -> f64 {
    nearest_half_turn(to, from).angle_to(from)
}

/// A rectangle in the horizontal plane (z ignored): centre, the direction of its first side, half extents.
struct Rect {
    center: Vector3<f64>,
    axis: Vector3<f64>,
    half: [f64; 2],
}

impl Rect {
    /// The gap between two rectangles by the separating-axis test: the largest separation along any of
    /// their side normals, negative when they overlap.
    fn gap(&self, other: &Rect) -> f64 {
        let sides = |r: &Rect| {
            let u = Vector3::new(r.axis.x, r.axis.y, 0.0).normalize();
            [u, Vector3::z().cross(&u)]
        };
        let (sa, sb) = (sides(self), sides(other));
        let radius = |r: &Rect, s: &[Vector3<f64>; 2], n: &Vector3<f64>| {
            r.half[0] * s[0].dot(n).abs() + r.half[1] * s[1].dot(n).abs()
        };
        let d = other.center - self.center;
        sa.iter()
            .chain(sb.iter())
            .map(|n| (d.x * n.x + d.y * n.y).abs() - radius(self, &sa, n) - radius(other, &sb, n))
            .fold(f64::NEG_INFINITY, f64::max)
    }
}

/// A body's rotation matrix (columns = its axes in the world).
fn body_axes(pose: &Isometry3<f64>) -> Matrix3<f64> {
    *pose.rotation.to_rotation_matrix().matrix()
}

impl<L: ItemLayout> HandoverTask<L> {
    /// RLBench's success of both handover tasks.
    fn success(&self) -> All {
        let [left, right] = self.arms.clone();
        All(vec![
            // RLBench: the item inside the right gripper's attach volume and out of the left's (the left must
            // let go and withdraw), centre above SUCCESS_Z.
            Box::new(held_by(&right, self.item_geoms.clone())) as Box<dyn Condition>,
            Box::new(not_held_by(&left, self.item_geoms.clone())),
            Box::new(LiftedAbove {
                body: self.item,
                z: SUCCESS_Z,
            }),
        ])
    }
}

impl<L: ItemLayout> Task for HandoverTask<L> {
    /// Three stages: the left holds the item, the right has taken it from the left (held by the right, out
    /// of the left's attach volume), then the success condition (also lifted).
    fn stages(&self) -> Vec<Stage> {
        let [left, right] = &self.arms;
        let item = || self.item_geoms.clone();
        vec![
            (
                "the left holds the item",
                Box::new(held_by(left, item())) as Box<dyn Condition>,
            ),
            (
                "the right has taken it from the left",
                Box::new(All(vec![
                    Box::new(held_by(right, item())),
                    Box::new(not_held_by(left, item())),
                ])),
            ),
            ("the item lifted by the right", Box::new(self.success())),
        ]
    }

    fn setup(
        &mut self,
        scene: &mut SceneWriter<'_>,
        rng: &mut ChaCha8Rng,
        variation: u32,
    ) -> Result<Episode> {
        let Placed {
            variation,
            instruction,
        } = self.layout.place(scene, rng, variation)?;
        self.expert.reset();
        let success = self.success();
        Ok(Episode {
            variation,
            instruction,
            success: Box::new(success),
        })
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

impl Expert for HandoverExpert {
    type Inputs = Inputs;

    /// The start of an episode: the plan, the take and the right's start pose are the episode's.
    fn reset(&mut self) {
        self.plan = None;
        self.take = None;
        self.start_right = None;
    }

    /// PerAct2's six zipped steps, with the right's close and the left's release as two keyposes:
    /// 0 left above the item, right waiting; 1 left down and closes; 2 left lifts; 3 left presents the item
    /// at the handover point; 4 right moves in and closes; 5 left opens; 6 left retreats. With a `late`
    /// plan the right holds its start pose through 0–3 and moves to its wait in a keypose of its own
    /// before 4.
    fn keypose(&mut self, inputs: &Inputs, arms: &Arms, step: u32) -> Result<Option<Action>, Unknown> {
        let tip = |arm: usize| (arms.tips[arm].translation.vector, arms.tips[arm].rotation);
        if step == 0 {
            self.start_right = Some(tip(1));
        }
        // The plan follows the item until the left closes on it (a nudge by the descending fingers is
        // followed), then stays fixed.
        if step <= 1 {
            let late = self.plan.map(|p| p.late);
            let mut plan = self.plan(inputs)?;
            // Whether the right waits late is decided once, at the first keypose.
            plan.late = late.unwrap_or(plan.late);
            self.plan = Some(plan);
        }
        let Some(Plan {
            pick,
            present,
            wait,
            late,
        }) = self.plan
        else {
            return Ok(None);
        };
        // The late plan's extra keypose, then the rest as PerAct2's.
        let phase = match (late, step) {
            (true, 4) => None,
            (true, k) if k > 4 => Some(k - 1),
            (_, k) => Some(k),
        };
        if phase == Some(4) {
            self.take = Some(self.take_pose(inputs, arms)?);
        }
        // Each arm is asked for the half turn of its grasp nearest its present orientation, so that no
        // keypose rolls a wrist that holds the item.
        let pose =
            |arm: usize, (p, r): Pose, open: bool| keypose(p, &nearest_half_turn(&r, &tip(arm).1), open);
        let approach = pick.1 * Vector3::z();
        let above = (pick.0 - approach * ABOVE_PICK, pick.1);
        let lifted = (pick.0 + Vector3::z() * LIFT, pick.1);
        let retreat = (present.0 - LEFT_APPROACH * STANDOFF, present.1);
        let waiting = if late {
            let Some(start) = self.start_right else {
                return Ok(None);
            };
            pose(1, start, true)
        } else {
            pose(1, wait, true)
        };
        // The right's take, from phase 4 on (fixed there).
        let taking = self.take.map(|t| pose(1, t, false));
        let (left, right) = match (phase, taking) {
            (None, _) => (pose(0, present, false), pose(1, wait, true)),
            (Some(0), _) => (pose(0, above, true), waiting),
            (Some(1), _) => (pose(0, pick, false), waiting),
            (Some(2), _) => (pose(0, lifted, false), waiting),
            (Some(3), _) => (pose(0, present, false), waiting),
            (Some(4), Some(take)) => (pose(0, present, false), take),
            (Some(5), Some(take)) => (pose(0, present, true), take),
            (Some(6), Some(take)) => (pose(0, retreat, true), take),
            _ => return Ok(None),
        };
        Ok(Some(Action { left, right }))
    }
}
