//! What PerAct2's two handover tasks (`handover_item`, `handover_item_easy`) share: the left arm picks an
//! item from the table and holds it out at a fixed handover point, the right arm takes it, the left lets
//! go. Success (both tasks): the item held by the right gripper, not by the left, centre at world
//! z ≥ 0.8. The tasks differ only in what stands on the table (`ItemLayout`) and in the item's shape
//! (`Handover`).

use crate::conditions::{held_by, not_held_by, All, Condition, LiftedAbove};
use crate::geometry::{keypose, nearest_half_turn, tool_orientation};
use crate::perceive::{fit_best, fit_shape, require_points, set_body_pose, upright_inits, Dof, Seen, Shape};
use crate::{Episode, Stage, Task};
use anyhow::Result;
use contract::Action;
use nalgebra::{Isometry3, Matrix3, Quaternion, UnitQuaternion, Vector3};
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
    /// For the perception policy, at the episode's start: which geom seen is the item to hand over, and
    /// which are the other items (as many as `HandoverTask::neighbours`), told apart by what the cameras
    /// and the instruction show.
    fn seen_items(&self, seen: &Seen<'_>) -> Result<(usize, Vec<usize>)>;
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

/// A handover task: a layout, the item to hand over, and the shared expert and success condition.
pub(crate) struct HandoverTask<L: ItemLayout> {
    layout: L,
    geometry: Handover,
    item: usize,
    item_geoms: Vec<usize>,
    /// Bodies of the other items on the table (the pick keeps its fingers off them).
    neighbours: Vec<usize>,
    /// Left then right.
    arms: [ArmIds; 2],
    left_base: usize,
    plan: Option<Plan>,
    /// The right gripper's take, fixed when it closes so that later keyposes hold it.
    take: Option<Pose>,
    /// The right's tool pose at the start, which a late plan holds until the item is presented.
    start_right: Option<Pose>,
    /// The perception policy's model of the items (all alike, from the MJCF), their height when resting,
    /// the geoms it took for the item and the others at the start, and its last estimate of the item (with
    /// the left's tool pose then, when the left held it).
    item_shape: Shape,
    rest_z: f64,
    seen_ids: Option<(usize, Vec<usize>)>,
    seen_item: Option<(Isometry3<f64>, Option<Isometry3<f64>>)>,
    seen_others: Vec<Isometry3<f64>>,
}

/// Fewer of an item's points than this and the perception policy says it cannot see it (resting; a held
/// item follows the left's hand when the fingers hide it).
const MIN_POINTS: usize = 20;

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
        let left_base = m.id(ObjKind::Body, "left_link0")?;
        let item_shape = Shape::of_geoms(m, &item_geoms)?;
        let rest_z = crate::geometry::TABLE_TOP + m.geom_size[item_geoms[0]][2];
        Ok(HandoverTask {
            layout,
            geometry,
            item,
            item_geoms,
            neighbours,
            arms: robot.arms.clone(),
            left_base,
            plan: None,
            take: None,
            start_right: None,
            item_shape,
            rest_z,
            seen_ids: None,
            seen_item: None,
            seen_others: Vec::new(),
        })
    }

    /// The plan for the item as it stands now.
    ///
    /// The pick comes straight down (PerAct2's) and closes the fingers on a pair of side faces: the pair
    /// whose fingers stay clear of the other items, of two clear pairs the one facing most nearly across
    /// the line to the left arm's base (the wrist turns least from the arm's own heading; the left reaches
    /// straight down everywhere in both tasks' boundaries, which start 0.26 m out from its base). The
    /// presentation turns the left gripper to face −y by the smaller of the two ways (fingers opening
    /// along x or along z), and the right waits with its fingers across the left's.
    fn plan(&self, s: &SimState) -> Plan {
        let center = Vector3::from(s.xpos[self.item]);
        let axes = body_axes(s, self.item);
        let base = Vector3::from(s.xpos[self.left_base]);
        let to_base = Vector3::new(base.x - center.x, base.y - center.y, 0.0);
        let clearance = |u: &Vector3<f64>| {
            let fingers = [-1.0, 1.0].map(|side| Rect {
                center: center + u * side * FINGER_OUT,
                axis: *u,
                half: FINGER_HALF,
            });
            self.neighbours
                .iter()
                .flat_map(|&b| {
                    let cube = Rect {
                        center: Vector3::from(s.xpos[b]),
                        axis: body_axes(s, b).column(0).into_owned(),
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
        Plan {
            pick,
            present,
            wait,
            late,
        }
    }

    /// The right gripper's grasp of the item as the left holds it now: along the item's axis that points
    /// most nearly away from the left gripper, fingers on the pair of faces the left's fingers leave free.
    fn take_pose(&self, s: &SimState) -> Pose {
        let center = Vector3::from(s.xpos[self.item]);
        let axes = body_axes(s, self.item);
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
        let left_squeeze = nearest(self.arms[0].tip_rot(s).column(1).into_owned(), Some(along));
        let opening = axes.column(3 - along - left_squeeze).into_owned();
        (
            center + free_end * self.geometry.take_beyond_center,
            tool_orientation(-free_end, opening),
        )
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
fn body_axes(s: &SimState, body: usize) -> Matrix3<f64> {
    let [w, x, y, z] = s.xquat[body];
    *UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z))
        .to_rotation_matrix()
        .matrix()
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
        self.plan = None;
        self.take = None;
        self.start_right = None;
        let success = self.success();
        Ok(Episode {
            variation,
            instruction,
            success: Box::new(success),
        })
    }

    /// `setup` clears the expert's plan and take; so does the perception policy's episode start, which also
    /// tells the item from the others (`ItemLayout::seen_items`) and keeps their geoms (the detector's
    /// instance ids) for the rest of the episode.
    fn perceive_episode(&mut self, seen: &Seen<'_>) -> Result<()> {
        self.plan = None;
        self.take = None;
        self.start_right = None;
        self.seen_item = None;
        self.seen_others.clear();
        let ids = self.layout.seen_items(seen)?;
        anyhow::ensure!(
            ids.1.len() == self.neighbours.len(),
            "{} other items seen, {} expected",
            ids.1.len(),
            self.neighbours.len()
        );
        self.seen_ids = Some(ids);
        Ok(())
    }

    /// The expert reads the item's pose and the others' (keyposes 0 and 1: the plan, while they rest on the
    /// table) and the item's pose when the right takes it from the left. Resting items (the left open): the
    /// model box fitted upright from four starting yaws over its quarter-turn symmetry. The item once the
    /// left has closed on it: the full pose, fitted from the last estimate carried along by the left hand's
    /// motion since (a held item moves with the hand); when the fingers hide it, that carried estimate
    /// stands. Once the left has let go nothing is estimated (the expert holds the take it fixed).
    fn perceive(&mut self, seen: &Seen<'_>, step: u32, belief: &mut SimState) -> Result<()> {
        let (item_geom, others) = self
            .seen_ids
            .clone()
            .ok_or_else(|| anyhow::anyhow!("the items were not told apart at the start"))?;
        let left_closed = !seen.proprio[2][0].gripper_open;
        let upright = |geom: usize, what: &str| -> Result<Isometry3<f64>> {
            let pts = require_points(seen, &[geom], MIN_POINTS, what)?;
            let inits = upright_inits(&pts, Some(self.rest_z), std::f64::consts::FRAC_PI_2, 4);
            Ok(fit_best(&self.item_shape, &pts, &inits, Dof::Upright)
                .expect("four starts")
                .pose)
        };
        let item = match self.seen_item {
            Some((prev, then)) if left_closed && step > 1 => {
                let tip = seen.tip(0);
                let carried = match then {
                    Some(then) => tip * then.inverse() * prev,
                    None => prev,
                };
                let pts = seen.points(&[item_geom]);
                if pts.len() >= MIN_POINTS {
                    fit_shape(&self.item_shape, &pts, carried, Dof::Full).pose
                } else {
                    carried
                }
            }
            _ if step <= 1 => upright(item_geom, "the item")?,
            // The left has let go (the right holds the item, or it is on its way): the expert reads its
            // take, fixed when the right closed, not the item.
            _ => return Ok(()),
        };
        self.seen_item = Some((item, left_closed.then(|| seen.tip(0))));
        set_body_pose(belief, self.item, &item);
        if step <= 1 {
            for (k, (&body, &geom)) in self.neighbours.iter().zip(&others).enumerate() {
                // An item the descending hand hides at keypose 1 is where it was seen at keypose 0 (nothing
                // has touched it yet).
                let pose = match self.seen_others.get(k) {
                    Some(&last) if step == 1 && seen.points(&[geom]).len() < MIN_POINTS => last,
                    _ => upright(geom, &format!("other item {k}"))?,
                };
                if self.seen_others.len() <= k {
                    self.seen_others.push(pose);
                }
                self.seen_others[k] = pose;
                set_body_pose(belief, body, &pose);
            }
        }
        Ok(())
    }

    /// PerAct2's six zipped steps, with the right's close and the left's release as two keyposes:
    /// 0 left above the item, right waiting; 1 left down and closes; 2 left lifts; 3 left presents the item
    /// at the handover point; 4 right moves in and closes; 5 left opens; 6 left retreats. With a `late`
    /// plan the right holds its start pose through 0–3 and moves to its wait in a keypose of its own
    /// before 4.
    fn expert(&mut self, s: &SimState, step: u32) -> Option<Action> {
        if step == 0 {
            self.start_right = Some((self.arms[1].tip_pos(s), self.arms[1].tip_quat(s)));
        }
        // The plan follows the item until the left closes on it (a nudge by the descending fingers is
        // followed), then stays fixed.
        if step <= 1 {
            let late = self.plan.map(|p| p.late);
            let mut plan = self.plan(s);
            // Whether the right waits late is decided once, at the first keypose.
            plan.late = late.unwrap_or(plan.late);
            self.plan = Some(plan);
        }
        let Plan {
            pick,
            present,
            wait,
            late,
        } = self.plan?;
        // The late plan's extra keypose, then the rest as PerAct2's.
        let phase = match (late, step) {
            (true, 4) => None,
            (true, k) if k > 4 => Some(k - 1),
            (_, k) => Some(k),
        };
        if phase == Some(4) {
            self.take = Some(self.take_pose(s));
        }
        // Each arm is asked for the half turn of its grasp nearest its present orientation, so that no
        // keypose rolls a wrist that holds the item.
        let pose = |arm: usize, (p, r): Pose, open: bool| {
            keypose(p, &nearest_half_turn(&r, &self.arms[arm].tip_quat(s)), open)
        };
        let approach = pick.1 * Vector3::z();
        let above = (pick.0 - approach * ABOVE_PICK, pick.1);
        let lifted = (pick.0 + Vector3::z() * LIFT, pick.1);
        let retreat = (present.0 - LEFT_APPROACH * STANDOFF, present.1);
        let waiting = if late {
            pose(1, self.start_right?, true)
        } else {
            pose(1, wait, true)
        };
        let (left, right) = match phase {
            None => (pose(0, present, false), pose(1, wait, true)),
            Some(0) => (pose(0, above, true), waiting),
            Some(1) => (pose(0, pick, false), waiting),
            Some(2) => (pose(0, lifted, false), waiting),
            Some(3) => (pose(0, present, false), waiting),
            Some(4) => (pose(0, present, false), pose(1, self.take?, false)),
            Some(5) => (pose(0, present, true), pose(1, self.take?, false)),
            Some(6) => (pose(0, retreat, true), pose(1, self.take?, false)),
            _ => return None,
        };
        Some(Action { left, right })
    }
}
