//! PerAct2 `bimanual_straighten_rope` (SR): an 18-link rope lies on the table in a curve; two green
//! targets 0.388 m apart mark where its ends go. Success: the head link overlaps `success_head` and the
//! tail link `success_tail` (RLBench's two DetectedConditions; straightness follows from where the two
//! boxes are). Nothing is graspable in RLBench: the ends are pinched by friction. The whole task root is
//! yawed ±π. Expert (PerAct2's demonstration): each arm pinches one end, drags it onto its target,
//! releases.
//!
//! The two ends look alike (material `rope_end`), and so do the two targets (`target_green`): the expert
//! reads the ends as two (end, its target) pairs, never as a head and a tail. The oracle pairs them as
//! RLBench's success does (the head with `success_head`'s target); a camera policy pairs them by where
//! they lie (each end with the nearer target: the start lays each end nearer its own box).

use crate::conditions::{All, Any, Condition, Detected, GraspedBy, Not, Ordered};
use crate::expert::{oracle_keypose, Arms, Estimate, Expert, ExpertInputs, Field, Unknown, Value};
use crate::geometry::{
    choose_instruction, keypose, nearest_half_turn, place_root_turned, shoulder_to_wrist, tool_orientation,
    uniform, yaw, ARM_BASES, TABLE_TOP,
};
use crate::{Episode, Stage, Task, TaskSpec};
use anyhow::Result;
use contract::{Action, ArmKeypose};
use nalgebra::{Quaternion, UnitQuaternion, Vector2, Vector3};
use rand_chacha::ChaCha8Rng;
use robot::{ArmIds, Robot};
use scenes::{ModelInfo, ObjKind, SceneWriter, SimState};
use std::f64::consts::PI;

pub const SPEC: TaskSpec = TaskSpec {
    name: "straighten_rope",
    abbr: "SR",
    scene: "straighten_rope.xml",
    variations: 1,
    graspables: &[],
    build,
};

pub const INSTRUCTIONS: [&str; 6] = [
    "straighten rope",
    "pull the rope straight",
    "grasping each end of the rope in turn, leave the rope straight on the table",
    "pull each end of the rope until is is straight",
    "tighten the rope",
    "pull the rope tight",
];

/// Number of links; link 0 is `head`, link 17 `tail`; the free joint sits on link `ROOT_LINK`.
pub const LINKS: usize = 18;
const ROOT_LINK: usize = 9;
/// PerAct2's link centres in the task-root frame [TTM], head first (`head`, Cylinder1..16, `tail`).
pub const LINK_CENTRES: [[f64; 2]; LINKS] = [
    [-0.1467, -0.1661],
    [-0.1249, -0.1728],
    [-0.1022, -0.1697],
    [-0.0831, -0.1573],
    [-0.0702, -0.1386],
    [-0.0644, -0.1166],
    [-0.0666, -0.0940],
    [-0.0763, -0.0735],
    [-0.0917, -0.0570],
    [-0.1084, -0.0419],
    [-0.1224, -0.0241],
    [-0.1303, -0.0029],
    [-0.1306, 0.0198],
    [-0.1230, 0.0412],
    [-0.1092, 0.0590],
    [-0.0912, 0.0729],
    [-0.0700, 0.0806],
    [-0.0475, 0.0826],
];
/// The success boxes' centres in the root frame [TTM: success_head, success_tail].
pub const HEAD_TARGET: [f64; 2] = [-0.127, -0.293];
pub const TAIL_TARGET: [f64; 2] = [-0.127, 0.095];
/// The success boxes' half sizes in the table plane [TTM: 0.10 x 0.06 m].
pub const SUCCESS_HALF: [f64; 2] = [0.05, 0.03];
/// The model's bounding box in the root frame (x, y): the rope and the two 0.10 × 0.06 boxes [TTM].
const BBOX_MIN: [f64; 2] = [-0.177, -0.323];
const BBOX_MAX: [f64; 2] = [-0.036, 0.125];
/// The curve: PerAct2's turns between links times a scale drawn per episode, plus a small turn per joint
/// [CHOICE: the issue asks for a randomised curve; RLBench resets the rope to its model pose, scale 1].
/// Below 0.6 the ends would start within reach of their boxes' inner edges; above 1.15 the curve's ends
/// come near to crossing the rope. Within the range, a draw with an end near its box is redrawn
/// (`START_CLEARANCE`): before that, the tail started on its box in 137 of episodes 0-299.
pub const BEND_SCALE: [f64; 2] = [0.6, 1.15];
pub const TURN_NOISE: f64 = 4.0 * PI / 180.0;

/// Expert geometry. The tcp pinches the end link at its centre, 1 mm above the rope's axis (the pads span
/// 3.5 mm below the tcp to 17.5 mm above it, so they close across the rope's equator and clear the table);
/// the approach comes from `ABOVE` over it; the drag carries the end `LIFT` above the table (the
/// joint-space path between keyposes bows by a centimetre or two, which a dragged end at table height
/// would dig into the table) in pieces of at most `DRAG_STEP`.
const PINCH_ABOVE_AXIS: f64 = 0.001;
const ABOVE: f64 = 0.08;
/// The first keypose stands this high over each end: the joint-space path from home straight down to
/// `ABOVE` sweeps the hand through the table or the other arm on far reaches.
const HIGH: f64 = 0.25;
const LIFT: f64 = 0.025;
/// The retreat keypose stands this far from the arm's base (horizontally): at home each tcp stands past
/// the other's along the table (the left's at x 0.30, y +0.07, the right's at x 0.25, y -0.24, 0.72 above
/// the table), and a joint-space path from there straight to an end on the other arm's side of the table
/// (the root turned by about a half turn) drives the hands and forearms into each other.
const RETREAT: f64 = 0.30;
/// An end whose centre lies farther than this from its goal after the release (it slipped out of the pinch
/// on the drag) is taken again: both arms go back to `Above` their ends and drag once more, when the episode
/// has keyposes left for a whole second pass (`KEYPOSE_BUDGET`, PerAct2's 25 keyposes per episode).
const RETRY_TOL: f64 = 0.015;
const KEYPOSE_BUDGET: u32 = 25;
/// Keyposes after the last drag: lower, open, up.
const AFTER_DRAGS: u32 = 3;
/// Keyposes of a second pass with one drag: above, down, close, lift, drag, then `AFTER_DRAGS`.
const SECOND_PASS: u32 = 5 + AFTER_DRAGS;
/// Assigning the ends by base wants the two arms' lines this far apart in the table plane.
const CLEAR: f64 = 0.12;
const DRAG_STEP: f64 = 0.10;
/// Drag keyposes at most (the longest drag, about 0.35 m, takes 4; a tip that lags gets two more).
const MAX_DRAGS: u32 = 6;
/// Each end goes this far inside its box's centre toward the other box: the end centres then lie 0.358
/// m apart, 92% of the rope's 0.389 centre-to-centre length (pulling it to full length fights an
/// inextensible chain), and each end link still covers its box's centre line by 1.5 cm of its 3 cm half
/// depth.
const GOAL_INSET: f64 = 0.015;

/// The expert's phases, in order; `Drag` repeats until both ends are over their goals.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    Retreat,
    High,
    Above,
    Down,
    Close,
    Lift,
    Drag,
    Lower,
    Open,
    Up,
    Done,
}

/// An end link as the expert reads it: its centre (of which the expert reads x and y: the pinch's height
/// is the table's) and its axis (up to sign: the fingers close across it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EndLink {
    pub centre: Vector3<f64>,
    pub axis: Vector3<f64>,
}

/// One end of the rope and the target it goes to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct End {
    /// The end link as it lies now. A camera policy may not know it while a hand holds it: the expert
    /// reads the ends only while they lie free (the first keyposes, the approach and close, the check
    /// after the release), and reads the hands in between.
    pub link: Estimate<EndLink>,
    /// The centre of the target box this end goes to (of which the expert reads x and y).
    pub target: Vector3<f64>,
}

/// What the expert reads: the rope's two ends, each with the target it goes to, in the order of
/// `left_first`. Which arm takes which end is the expert's own choice (`assign`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inputs {
    pub ends: [End; 2],
}

impl ExpertInputs for Inputs {
    fn fields(&self) -> Vec<Field> {
        self.ends
            .iter()
            .enumerate()
            .flat_map(|(k, e)| {
                [
                    Field::new(format!("end {k}"), e.link.value(|l| Value::Horizontal(l.centre))),
                    Field::new(
                        format!("end {k} axis"),
                        e.link.value(|l| Value::Direction {
                            dir: l.axis,
                            signless: true,
                        }),
                    ),
                    Field::new(format!("end {k} target"), Value::Horizontal(e.target)),
                ]
            })
            .collect()
    }
}

/// The order both readers of `Inputs` give the ends in, so that their fields compare end by end: the end
/// whose target lies nearer the left arm's base first. The expert's plan does not depend on it (its
/// choices compare the two ends' geometry; only an exact tie between them would be decided by the order).
pub fn left_first(mut ends: [End; 2]) -> [End; 2] {
    let d = |e: &End| (e.target - Vector3::from(ARM_BASES[0])).xy().norm();
    if d(&ends[1]) < d(&ends[0]) {
        ends.swap(0, 1);
    }
    ends
}

/// Where an end's centre goes: `GOAL_INSET` from its box's centre (`own`) toward the other box's.
fn goal_between(own: Vector3<f64>, other: Vector3<f64>) -> Vector3<f64> {
    own + (other - own).normalize() * GOAL_INSET
}

/// The left can take an end lying at `l.0` (table plane) to its goal `l.1`, and the right `r.0` to `r.1`:
/// each end and its goal within the arm's `REACH_BAND`, pinched pointing down.
fn workable(radius: f64, l: (Vector3<f64>, Vector3<f64>), r: (Vector3<f64>, Vector3<f64>)) -> bool {
    let z = Vector3::z() * (radius + PINCH_ABOVE_AXIS);
    let reach = |arm: usize, p: Vector3<f64>| {
        (REACH_BAND[0]..=REACH_BAND[1]).contains(&shoulder_to_wrist(
            arm,
            Vector3::new(p.x, p.y, TABLE_TOP) + z,
            -Vector3::z(),
        ))
    };
    reach(0, l.0) && reach(0, l.1) && reach(1, r.0) && reach(1, r.1)
}

/// A tcp's position and orientation.
type Pinch = (Vector3<f64>, UnitQuaternion<f64>);

/// The expert: each arm pinches one end, drags it onto its target, releases; a second pass when an end
/// slipped.
pub struct StraightenRopeExpert {
    /// The rope's radius (from the MJCF) and the arms' bases (the robot's, fixed to the world).
    radius: f64,
    bases: [Vector3<f64>; 2],
    /// Which end (of `Inputs::ends`) each arm takes (left, right).
    ends: [usize; 2],
    phase: Phase,
    /// Drag keyposes so far.
    drags: u32,
    /// Each arm's grasp orientation, fixed when it pinches.
    grips: Option<[UnitQuaternion<f64>; 2]>,
}

impl StraightenRopeExpert {
    pub fn new(m: &ModelInfo) -> Result<StraightenRopeExpert> {
        let base = |name: &str| -> Result<Vector3<f64>> {
            let b = m.id(ObjKind::Body, name)?;
            anyhow::ensure!(
                m.body_parentid[b] == 0,
                "{name} is not a child of the world: its model position is not its place"
            );
            Ok(Vector3::from(m.body_pos[b]))
        };
        Ok(StraightenRopeExpert {
            radius: m.geom_size_of("head")?[0],
            bases: [base("left_link0")?, base("right_link0")?],
            ends: [1, 0],
            phase: Phase::Retreat,
            drags: 0,
            grips: None,
        })
    }

    fn link<'a>(&self, inputs: &'a Inputs, end: usize) -> Result<&'a EndLink, Unknown> {
        inputs.ends[end].link.need("the rope's ends")
    }

    /// Where end `end`'s centre goes.
    fn goal(&self, inputs: &Inputs, end: usize) -> Vector3<f64> {
        goal_between(inputs.ends[end].target, inputs.ends[1 - end].target)
    }

    /// The pinch on an end link as it lies now: pointing down, the fingers opening across the link.
    fn pinch(&self, end: &EndLink) -> Pinch {
        let axis = end.axis;
        let across = Vector3::new(-axis.y, axis.x, 0.0);
        let mut p = end.centre;
        p.z = TABLE_TOP + self.radius + PINCH_ABOVE_AXIS;
        (p, tool_orientation(-Vector3::z(), across))
    }

    /// Which end each arm takes (left, right). PerAct2's left takes the tail and the right the head; here,
    /// as the root turns by up to a half turn: the one assignment within both arms' reach when only one is
    /// (`workable`); otherwise the arms take the ends so that they keep apart: of the two
    /// assignments, the one whose arms' lines (each base to its end and to that end's goal, in the table
    /// plane) keep the farther from the other arm's; when both keep `CLEAR` apart, the one where each arm
    /// takes the end lying (with its goal) nearer its own base along the line between the bases.
    fn assign(&self, inputs: &Inputs) -> Result<[usize; 2], Unknown> {
        let (left, right) = (self.bases[0].xy(), self.bases[1].xy());
        let centres = [self.link(inputs, 0)?.centre, self.link(inputs, 1)?.centre];
        let end = |e: usize| centres[e].xy();
        let clearance = |l: usize, r: usize| {
            let (lp, rp) = (
                [end(l), self.goal(inputs, l).xy()],
                [end(r), self.goal(inputs, r).xy()],
            );
            lp.iter()
                .flat_map(|a| rp.iter().map(move |b| segment_distance(left, *a, right, *b)))
                .fold(f64::MAX, f64::min)
        };
        let along = (right - left).normalize();
        let at = |e: usize| (end(e) + self.goal(inputs, e).xy()).dot(&along);
        let by_base = if at(1) <= at(0) { [1, 0] } else { [0, 1] };
        let other = [by_base[1], by_base[0]];
        let workable = |[l, r]: [usize; 2]| {
            workable(
                self.radius,
                (centres[l], self.goal(inputs, l)),
                (centres[r], self.goal(inputs, r)),
            )
        };
        match (workable(by_base), workable(other)) {
            (true, false) => return Ok(by_base),
            (false, true) => return Ok(other),
            _ => {}
        }
        let (c_base, c_other) = (clearance(by_base[0], by_base[1]), clearance(other[0], other[1]));
        Ok(if c_base >= CLEAR.min(c_other) {
            by_base
        } else {
            other
        })
    }

    /// Where each arm's tcp first goes: back over its own side of the table, toward its end, `RETREAT`
    /// from its base and `HIGH` above the table, so that the arms part before they reach out.
    fn retreat(&self, inputs: &Inputs, arm: usize) -> Result<Vector3<f64>, Unknown> {
        let base = self.bases[arm];
        let mut to = self.link(inputs, self.ends[arm])?.centre - base;
        to.z = 0.0;
        let d = to.norm();
        let p = base + to * (RETREAT.min(d) / d);
        Ok(Vector3::new(p.x, p.y, TABLE_TOP + HIGH))
    }

    /// Arm `arm`'s pinch on its end, its orientation the half turn nearest the arm's present one (no wrist
    /// roll).
    fn arm_pinch(&self, inputs: &Inputs, arms: &Arms, arm: usize) -> Result<Pinch, Unknown> {
        let (p, r) = self.pinch(self.link(inputs, self.ends[arm])?);
        Ok((p, nearest_half_turn(&r, &arms.tips[arm].rotation)))
    }
}

struct StraightenRope {
    rope_joint: usize,
    targets_joint: usize,
    /// Ball joints of links 0..17 (None for the root link), and each link's body.
    balls: Vec<Option<usize>>,
    bodies: Vec<usize>,
    head_geom: usize,
    tail_geom: usize,
    success_head: usize,
    success_tail: usize,
    radius: f64,
    arms: [ArmIds; 2],
    /// The root's yaw this episode (targets in the world = root + rot × root-frame offsets).
    root: Vector3<f64>,
    root_rot: UnitQuaternion<f64>,
    root_yaw: f64,
    expert: StraightenRopeExpert,
    robot: Robot,
}

fn build(m: &ModelInfo, robot: &Robot) -> Result<Box<dyn Task>> {
    let mut balls = Vec::new();
    let mut bodies = Vec::new();
    for i in 0..LINKS {
        balls.push(if i == ROOT_LINK {
            None
        } else {
            Some(m.id(ObjKind::Joint, &format!("rope_ball{i}"))?)
        });
        bodies.push(m.id(ObjKind::Body, &format!("rope{i}"))?);
    }
    Ok(Box::new(StraightenRope {
        rope_joint: m.id(ObjKind::Joint, "rope_joint")?,
        targets_joint: m.id(ObjKind::Joint, "targets_joint")?,
        balls,
        bodies,
        head_geom: m.id(ObjKind::Geom, "head")?,
        tail_geom: m.id(ObjKind::Geom, "tail")?,
        success_head: m.id(ObjKind::Geom, "success_head")?,
        success_tail: m.id(ObjKind::Geom, "success_tail")?,
        radius: m.geom_size_of("head")?[0],
        arms: robot.arms.clone(),
        root: Vector3::zeros(),
        root_rot: UnitQuaternion::identity(),
        root_yaw: 0.0,
        expert: StraightenRopeExpert::new(m)?,
        robot: robot.clone(),
    }))
}

/// Heading (yaw of the head-to-tail direction) of each of PerAct2's links: the mean direction of the two
/// segments beside it (the one segment at an end).
pub fn model_headings() -> [f64; LINKS] {
    let c = LINK_CENTRES;
    let seg: Vec<f64> = (0..LINKS - 1)
        .map(|i| (c[i + 1][1] - c[i][1]).atan2(c[i + 1][0] - c[i][0]))
        .collect();
    let mut h = [0.0; LINKS];
    for i in 0..LINKS {
        h[i] = match i {
            0 => seg[0],
            _ if i == LINKS - 1 => seg[LINKS - 2],
            _ => {
                let d = (seg[i] - seg[i - 1] + PI).rem_euclid(2.0 * PI) - PI;
                seg[i - 1] + d / 2.0
            }
        };
    }
    h
}

/// Comfortable reach: the wrist's distance from the shoulder for a downward pinch (as the oven task's
/// band; at seed 7103 the right's IK failed on ends whose wrists would have stood over 0.8 m from its
/// shoulder).
const REACH_BAND: [f64; 2] = [0.25, 0.72];
const MAX_PLACEMENT_TRIES: usize = 200;

/// An end link this close to its success box at the start is redrawn (PerAct2's model rope starts with its
/// tail about 3 cm off its box in x and its head about 9 cm off in y; an end already on its box halves the
/// task).
pub const START_CLEARANCE: f64 = 0.01;
const MAX_CURVE_DRAWS: usize = 100;

/// The start curve: PerAct2's turns between links times a scale drawn per episode, plus a small turn per
/// joint, redrawn (up to `MAX_CURVE_DRAWS` times, from the episode's random state) until each end link lies
/// at least `START_CLEARANCE` off its own box.
fn draw_curve(rng: &mut ChaCha8Rng, radius: f64) -> Result<[f64; LINKS]> {
    let model = model_headings();
    for _ in 0..MAX_CURVE_DRAWS {
        let scale = uniform(rng, BEND_SCALE[0], BEND_SCALE[1]);
        let mut headings = model;
        for i in (0..ROOT_LINK).rev() {
            headings[i] =
                headings[i + 1] - scale * (model[i + 1] - model[i]) + uniform(rng, -TURN_NOISE, TURN_NOISE);
        }
        for i in ROOT_LINK + 1..LINKS {
            headings[i] =
                headings[i - 1] + scale * (model[i] - model[i - 1]) + uniform(rng, -TURN_NOISE, TURN_NOISE);
        }
        let c = lay_out(&headings, PITCH);
        let gaps = [(0, HEAD_TARGET), (LINKS - 1, TAIL_TARGET)]
            .map(|(i, target)| end_gap(c[i], headings[i], target, radius));
        if gaps.iter().all(|&g| g >= START_CLEARANCE) {
            return Ok(headings);
        }
    }
    anyhow::bail!("straighten_rope: no start curve with both ends {START_CLEARANCE} m off their boxes in {MAX_CURVE_DRAWS} draws")
}

/// How far an end link (a capsule of `radius` along `heading` through `centre`, a pitch long) lies from its
/// success box (`SUCCESS_HALF` about `target`) in the table plane, root frame: the least distance over
/// points along its axis, less the radius.
pub fn end_gap(centre: Vector2<f64>, heading: f64, target: [f64; 2], radius: f64) -> f64 {
    let axis = Vector2::new(heading.cos(), heading.sin());
    (0..=8)
        .map(|k| {
            let p = centre + axis * PITCH * (k as f64 / 8.0 - 0.5);
            let d = Vector2::new(
                ((p.x - target[0]).abs() - SUCCESS_HALF[0]).max(0.0),
                ((p.y - target[1]).abs() - SUCCESS_HALF[1]).max(0.0),
            );
            d.norm()
        })
        .fold(f64::INFINITY, f64::min)
        - radius
}

/// The rope laid out by link headings, in the root frame: each link's centre, the root link at PerAct2's
/// centre, links `pitch` apart joint to joint (a link's centre is half a pitch from each of its joints).
pub fn lay_out(headings: &[f64; LINKS], pitch: f64) -> [Vector2<f64>; LINKS] {
    let u = |a: f64| Vector2::new(a.cos(), a.sin());
    let mut c = [Vector2::zeros(); LINKS];
    c[ROOT_LINK] = Vector2::from(LINK_CENTRES[ROOT_LINK]);
    for i in (0..ROOT_LINK).rev() {
        c[i] = c[i + 1] - (u(headings[i + 1]) + u(headings[i])) * pitch / 2.0;
    }
    for i in ROOT_LINK + 1..LINKS {
        c[i] = c[i - 1] + (u(headings[i - 1]) + u(headings[i])) * pitch / 2.0;
    }
    c
}

impl StraightenRope {
    /// RLBench's two conditions: the head on `success_head`, the tail on `success_tail`.
    fn ends_on_targets(&self) -> Vec<Box<dyn Condition>> {
        vec![
            Box::new(Detected::new(vec![self.head_geom], self.success_head)),
            Box::new(Detected::new(vec![self.tail_geom], self.success_tail)),
        ]
    }

    /// Writes the rope as laid out by `headings` (root frame) into the scene at the current root.
    fn write_rope(&self, scene: &mut SceneWriter<'_>, headings: &[f64; LINKS], pitch: f64) -> Result<()> {
        let centres = lay_out(headings, pitch);
        let c = self.root_rot * Vector3::new(centres[ROOT_LINK].x, centres[ROOT_LINK].y, 0.0);
        scene.place_free(
            self.rope_joint,
            Vector3::new(self.root.x + c.x, self.root.y + c.y, TABLE_TOP + self.radius),
            &yaw(self.root_yaw + headings[ROOT_LINK]),
        )?;
        let balls: Vec<(usize, UnitQuaternion<f64>)> = (0..LINKS)
            .filter_map(|i| {
                let parent = if i < ROOT_LINK { i + 1 } else { i.checked_sub(1)? };
                Some((self.balls[i]?, yaw(headings[i] - headings[parent])))
            })
            .collect();
        scene.set_ball_joints(&balls)
    }

    /// A root-frame point in the world, on the table top.
    fn world(&self, p: [f64; 2]) -> Vector3<f64> {
        let v = self.root_rot * Vector3::new(p[0], p[1], 0.0);
        Vector3::new(self.root.x + v.x, self.root.y + v.y, TABLE_TOP)
    }

    /// Where link `link`'s centre goes (0: the head's goal, else the tail's).
    fn goal(&self, link: usize) -> Vector3<f64> {
        let (own, other) = if link == 0 {
            (HEAD_TARGET, TAIL_TARGET)
        } else {
            (TAIL_TARGET, HEAD_TARGET)
        };
        goal_between(self.world(own), self.world(other))
    }

    /// The oracle's reading of the expert's inputs: the end links as they lie, each with RLBench's target
    /// for it (the head with `success_head`'s, the tail with `success_tail`'s).
    fn read(&self, s: &SimState) -> Inputs {
        let end = |link: usize, target: [f64; 2]| {
            let b = self.bodies[link];
            let [w, x, y, z] = s.xquat[b];
            End {
                link: Estimate::Known(EndLink {
                    centre: Vector3::from(s.xpos[b]),
                    axis: UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)) * Vector3::x(),
                }),
                target: self.world(target),
            }
        };
        Inputs {
            ends: left_first([end(0, HEAD_TARGET), end(LINKS - 1, TAIL_TARGET)]),
        }
    }
}

/// The distance between two segments of the table plane (0 when they cross).
fn segment_distance(a0: Vector2<f64>, a1: Vector2<f64>, b0: Vector2<f64>, b1: Vector2<f64>) -> f64 {
    let cross = |o: Vector2<f64>, p: Vector2<f64>, q: Vector2<f64>| (p - o).perp(&(q - o));
    let crosses = cross(a0, a1, b0) * cross(a0, a1, b1) < 0.0 && cross(b0, b1, a0) * cross(b0, b1, a1) < 0.0;
    if crosses {
        return 0.0;
    }
    let point = |p: Vector2<f64>, s0: Vector2<f64>, s1: Vector2<f64>| {
        let d = s1 - s0;
        let t = ((p - s0).dot(&d) / d.norm_squared().max(1e-12)).clamp(0.0, 1.0);
        (p - (s0 + d * t)).norm()
    };
    point(a0, b0, b1)
        .min(point(a1, b0, b1))
        .min(point(b0, a0, a1))
        .min(point(b1, a0, a1))
}

impl Task for StraightenRope {
    /// Three stages: an end pinched by a gripper (both fingers on the end link, closed: nothing is graspable
    /// here, the ends are held by friction); then an end brought onto its target; then both on theirs (the
    /// success). Which arm takes which end is the expert's choice at its first keypose, and a policy may take
    /// the ends in turn ("grasping each end of the rope in turn"), so the first stage asks for any end in any
    /// gripper and the second for either end. "Brought onto" and not just "on": the second stage is RLBench's
    /// condition for that end ordered after its negation (`Ordered`), both checked only from the first pinch
    /// on (the stage's turn), so an end that lies on its box then (the start keeps every end off its box, but
    /// an arm may push one onto it before any pinch) counts once it has left it and come back. An episode
    /// whose ends were taken but slipped out
    /// on the drag stands at the first stage, one that brought one end home at the second.
    fn stages(&self) -> Vec<Stage> {
        let pinched = |a: usize, g: usize| {
            Box::new(GraspedBy {
                arm: self.arms[a].clone(),
                object_geoms: vec![g],
            }) as Box<dyn Condition>
        };
        let (h, t) = (self.head_geom, self.tail_geom);
        let brought = |g: usize, sensor: usize| {
            Box::new(Ordered::new(vec![
                Box::new(Not(Box::new(Detected::new(vec![g], sensor)))),
                Box::new(Detected::new(vec![g], sensor)),
            ])) as Box<dyn Condition>
        };
        vec![
            (
                "a gripper pinches an end",
                Box::new(Any(vec![
                    pinched(0, h),
                    pinched(0, t),
                    pinched(1, h),
                    pinched(1, t),
                ])),
            ),
            (
                "an end brought onto its target",
                Box::new(Any(vec![
                    brought(h, self.success_head),
                    brought(t, self.success_tail),
                ])),
            ),
            (
                "both ends on their targets",
                Box::new(All(self.ends_on_targets())),
            ),
        ]
    }

    fn setup(
        &mut self,
        scene: &mut SceneWriter<'_>,
        rng: &mut ChaCha8Rng,
        _variation: u32,
    ) -> Result<Episode> {
        // RLBench's placement with the footprint turned by the yaw (a half turn of the unturned box would put
        // the head's target 0.6 m out, off the table).
        // Redrawn (placement and curve) until the arms can work it: some assignment of the ends to the arms
        // has each end and its goal within the arm's comfortable reach. RLBench's demo collection redraws an
        // episode whose demo fails; this keeps the arms' reach, not the planner, the judge.
        let mut tries = 0;
        let (root, headings) = loop {
            let (root, a) = place_root_turned(rng, BBOX_MIN, BBOX_MAX, PI);
            self.root = root;
            self.root_rot = yaw(a);
            self.root_yaw = a;
            let headings = draw_curve(rng, self.radius)?;
            let c = lay_out(&headings, PITCH);
            let ends = [0, LINKS - 1].map(|i| self.world([c[i].x, c[i].y]));
            let at = |link: usize| (ends[usize::from(link != 0)], self.goal(link));
            if [[LINKS - 1, 0], [0, LINKS - 1]]
                .iter()
                .any(|&[l, r]| workable(self.radius, at(l), at(r)))
            {
                break (root, headings);
            }
            tries += 1;
            anyhow::ensure!(
                tries < MAX_PLACEMENT_TRIES,
                "straighten_rope: no workable start in {MAX_PLACEMENT_TRIES} draws"
            );
        };
        self.write_rope(scene, &headings, PITCH)?;
        scene.place_free(
            self.targets_joint,
            Vector3::new(root.x, root.y, TABLE_TOP),
            &self.root_rot,
        )?;
        self.expert.reset();
        let success = All(self.ends_on_targets());
        let templates: Vec<String> = INSTRUCTIONS.iter().map(|t| t.to_string()).collect();
        Ok(Episode {
            variation: 0,
            instruction: choose_instruction(rng, &templates),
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

impl Expert for StraightenRopeExpert {
    type Inputs = Inputs;

    fn reset(&mut self) {
        self.phase = Phase::Retreat;
        self.drags = 0;
        self.grips = None;
    }

    /// Re-planned from the rope as it lies at every keypose: each arm back over its own side, high above its
    /// end, above it, down to it, close, lift it 2.5 cm, drag it toward its goal in pieces, lower it, open,
    /// up; then, when an end lies off its goal (it slipped out on the drag), above the ends again and a
    /// second pass. The ends are read at the first keypose (which arm takes which), while the hands go to
    /// them and close, and after the release; from the lift to the rise after the release only the hands
    /// and the goals are.
    fn keypose(&mut self, inputs: &Inputs, arms: &Arms, step: u32) -> Result<Option<Action>, Unknown> {
        if self.phase == Phase::Retreat {
            self.ends = self.assign(inputs)?;
        }
        let goals = [0, 1].map(|a| self.goal(inputs, self.ends[a]));
        if self.phase == Phase::Done {
            let mut off = false;
            for (&end, goal) in self.ends.iter().zip(&goals) {
                if (self.link(inputs, end)?.centre - goal).xy().norm() > RETRY_TOL {
                    off = true;
                    break;
                }
            }
            if !off || step + SECOND_PASS > KEYPOSE_BUDGET {
                return Ok(None);
            }
            self.phase = Phase::Above;
            self.drags = 0;
            self.grips = None;
        }
        let tips = arms.tips.map(|t| t.translation.vector);
        // The pinch of each arm, where the phase reads it (the ends may be unknown in the others).
        let pinches = [0, 1].map(|a| self.arm_pinch(inputs, arms, a));
        let pinches = || -> Result<[Pinch; 2], Unknown> { Ok([pinches[0].clone()?, pinches[1].clone()?]) };
        let lift_z = TABLE_TOP + self.radius + PINCH_ABOVE_AXIS + LIFT;
        let low_z = TABLE_TOP + self.radius + PINCH_ABOVE_AXIS;
        let (poses, open): ([Vector3<f64>; 2], bool) = match self.phase {
            Phase::Retreat => ([self.retreat(inputs, 0)?, self.retreat(inputs, 1)?], true),
            Phase::High => (pinches()?.map(|(p, _)| p + Vector3::z() * HIGH), true),
            Phase::Above => (pinches()?.map(|(p, _)| p + Vector3::z() * ABOVE), true),
            Phase::Down => (pinches()?.map(|(p, _)| p), true),
            Phase::Close => {
                let p = pinches()?;
                self.grips = Some(p.map(|(_, r)| r));
                (p.map(|(p, _)| p), false)
            }
            Phase::Lift => (tips.map(|t| Vector3::new(t.x, t.y, lift_z)), false),
            Phase::Drag => {
                self.drags += 1;
                let next = [0, 1].map(|a| {
                    let mut to = goals[a] - tips[a];
                    to.z = 0.0;
                    let n = to.norm();
                    let step = if n > DRAG_STEP { to * (DRAG_STEP / n) } else { to };
                    Vector3::new(tips[a].x + step.x, tips[a].y + step.y, lift_z)
                });
                (next, false)
            }
            Phase::Lower => (goals.map(|g| Vector3::new(g.x, g.y, low_z)), false),
            Phase::Open => (tips, true),
            Phase::Up => (tips.map(|t| t + Vector3::z() * ABOVE), true),
            Phase::Done => return Ok(None),
        };
        let rots = match (self.phase, self.grips) {
            (Phase::Retreat | Phase::High | Phase::Above | Phase::Down, _) | (_, None) => {
                pinches()?.map(|(_, r)| r)
            }
            (_, Some(g)) => g,
        };
        // Next phase: the drag repeats until both tips are over their goals.
        self.phase = match self.phase {
            Phase::Retreat => Phase::High,
            Phase::High => Phase::Above,
            Phase::Above => Phase::Down,
            Phase::Down => Phase::Close,
            Phase::Close => Phase::Lift,
            Phase::Lift => Phase::Drag,
            Phase::Drag
                if self.drags >= MAX_DRAGS
                    || step + 1 + AFTER_DRAGS >= KEYPOSE_BUDGET
                    || (0..2).all(|a| (poses[a] - goals[a]).xy().norm() < 1e-6) =>
            {
                Phase::Lower
            }
            Phase::Drag => Phase::Drag,
            Phase::Lower => Phase::Open,
            Phase::Open => Phase::Up,
            Phase::Up | Phase::Done => Phase::Done,
        };
        let k = |a: usize| -> ArmKeypose { keypose(poses[a], &rots[a], open) };
        Ok(Some(Action {
            left: k(0),
            right: k(1),
        }))
    }
}

/// The links' joint-to-joint spacing (PerAct2's 0.0226 m centre to centre).
pub const PITCH: f64 = 0.0226;
