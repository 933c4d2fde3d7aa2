//! PerAct2 `bimanual_take_tray_out_of_oven` (TO): an oven with a bottom-hinged door (closed at start,
//! braked) and a sliding rack with a baking tray on it. As PerAct2's demonstration has it, the right arm
//! opens the door by its handle, swinging it down along its arc (waypoints 0–3), and the left takes the tray
//! by its front edge, pulls it out, lifts it and lets it go on the stove top. Success (RLBench's): the tray
//! no longer detected by the rack's `success` box, and neither gripper holding anything.
//!
//! The right lets go of the handle where its wrist would otherwise meet the table (the door 50° open, as far
//! as PerAct2's demonstration swings it) and presses the door's inner face down the rest of the way, so that
//! the door lies nearly flat below the tray's height when the left reaches in.

use crate::conditions::{held_by, All, Condition, Detected, JointMoved, NothingGrasped};
use crate::expert::{oracle_keypose, Arms, Estimate, Expert, ExpertInputs, Field, Unknown, Value};
use crate::geometry::{
    choose_instruction, half_turn, keypose, nearest_half_turn, place_root, shoulder_to_wrist,
    tool_orientation, yaw, ARM_BASES,
};
use crate::{Episode, Stage, Task, TaskSpec};
use anyhow::{bail, Result};
use contract::{Action, ArmKeypose};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rand_chacha::ChaCha8Rng;
use robot::{ArmIds, Robot};
use scenes::{ModelInfo, ObjKind, SceneWriter, SimState};

pub const SPEC: TaskSpec = TaskSpec {
    name: "take_tray_out_of_oven",
    abbr: "TO",
    scene: "take_tray_out_of_oven.xml",
    variations: 1,
    graspables: &["tray"],
    build,
};

const INSTRUCTIONS: [&str; 7] = [
    "take tray out of oven",
    "open the oven and take the baking tray out",
    "grasp the handle on the over door, open it, and remove the tray from the oven",
    "get the baking tray from the oven",
    "get the tray",
    "take out the tray",
    "retrieve the oven tray",
];

const DEG: f64 = std::f64::consts::PI / 180.0;
/// The boundary root's model yaw [TTM oven_boundary_root: 52.6°]. RLBench turns it by up to ±π/4
/// (`base_rotation_bounds`); in this layout (the arms at the table's ends facing each other) a turn below
/// about +10° faces the oven's front toward the left arm and backs it into the right arm's reach (the right's
/// elbow meets the oven's top when it opens the door: measured, 0 of 4 doors opened at −15° and 0°), so the
/// turn is drawn in [+10°, +40°] instead: a DEVIATION from RLBench's range, about the middle of its upper
/// half. Of those draws the feasibility check below keeps nearly none above +28° (the oven comes within
/// 0.20 of the left's base, or the pulled-out tray beyond the left's reach, since the workspace shrunk by the
/// oven's bounding box leaves the root only about 0.1 × 0.03 m to move in): the yaws of the episodes spread
/// over about 62.6°–80°.
pub const ROOT_YAW: f64 = 52.6 * DEG;
pub const YAW_OFFSET: f64 = 25.0 * DEG;
pub const MAX_YAW: f64 = 15.0 * DEG;
/// The boundary root's model bounding box (the plane and the oven, x and y along the world axes at the
/// middle of the drawn yaws, relative to the root), from the MJCF's boxes (which follow the model's AABB).
const BBOX_MIN: [f64; 2] = [-0.309, -0.210];
const BBOX_MAX: [f64; 2] = [0.417, 0.641];
/// The oven's footprint in its own frame (x into it, from the handle's front to the back; y across).
const FOOTPRINT_MIN: [f64; 2] = [0.114, -0.2966];
const FOOTPRINT_MAX: [f64; 2] = [0.5945, 0.2834];
/// RLBench re-samples a placement whose demonstration its planner cannot reach (`_place_task`, up to 5
/// tries, then the episode is dropped and another drawn). Here a placement is taken when the oven's
/// footprint keeps `BASE_CLEARANCE` from both arms' bases (link0 axes: the base and link1 are 0.075 in
/// radius,
/// the shoulder swings wider) and stays on the table, and when each arm's grasp is within comfortable
/// reach (`REACH_BAND` of its wrist from its shoulder).
const BASE_CLEARANCE: f64 = 0.20;
const TABLE_HALF_Y: f64 = 0.55;
const REACH_BAND: [f64; 2] = [0.30, 0.72];
const MAX_PLACEMENT_TRIES: usize = 200;

/// Expert geometry (this port's). The tcps stand this far past the handle bar's axis and this far in from
/// the tray's front edge (PerAct2 grasps it 2.2 cm in [TTM waypoint5]); pre-grasps stand `STANDOFF` back.
const HANDLE_TCP_PAST: f64 = 0.004;
const TRAY_GRASP_IN: f64 = 0.022;
const MAX_TRAY_TURN: f64 = 35.0 * DEG;
const STANDOFF: f64 = 0.10;
/// The door is swung from closed (90°) to `RELEASE_ANGLE` (of RLBench's 0 = open .. 90 = closed) in
/// `SWING_STEPS` keyposes with the handle held, each planned from the door's angle of the moment; then the
/// right backs off the handle, closes its gripper above the door's inner face `PUSH_ALONG` from the hinge
/// and presses it down to `PUSH_ANGLES`.
const RELEASE_ANGLE: f64 = 40.0 * DEG;
const SWING_STEPS: u32 = 3;
const HANDLE_BACK_OFF: f64 = 0.04;
const PUSH_ALONG: f64 = 0.26;
const PUSH_ABOVE: f64 = 0.10;
/// Between backing off the handle and coming down over the door's inner face, the right goes round the
/// door's top edge: first out in front of it (`EDGE_OUT` beyond it along the oven's depth, `EDGE_UP` above
/// it) keeping its grasp's orientation, then turning to point down `OVER_EDGE` above it.
const EDGE_OUT: f64 = 0.12;
const EDGE_UP: f64 = 0.02;
const OVER_EDGE: f64 = 0.15;
const OVER_EDGE_OUT: f64 = 0.05;
/// The door plate's height from the hinge (MJCF).
const DOOR_HEIGHT: f64 = 0.342;
const PUSH_ANGLES: [f64; 2] = [20.0 * DEG, 2.0 * DEG];
/// The door closed (the joint's `ref`: RLBench's 90°), and the staged score's first stage: swung down from
/// there by more than this (half its range; the expert lets go of the handle at 50°).
pub const DOOR_CLOSED: f64 = 90.0 * DEG;
const DOOR_OPENED: f64 = 45.0 * DEG;
/// The door plate's half thickness (MJCF) and how far the closed fingertips reach past the tcp.
const DOOR_HALF_THICKNESS: f64 = 0.006;
const FINGERTIP_PAST_TCP: f64 = 0.004;
/// The right's retreat, straight up from where it pressed, then to a park beside its base, out of the way of
/// the left's pull and carry in front of the oven.
const RETREAT_UP: f64 = 0.15;
const PARK: [f64; 3] = [0.62, -0.40, 1.30];
/// The left lifts the tray this far off the rack (the sensor reaches 1.5 cm above the tray's underside),
/// pulls it out in `PULL_STEPS` keyposes `PULL` in all (its centre then clears the rack's box, whose front
/// edge the rack carries at most 0.30 out), raises it to `CARRY_Z` above the task root and lays it on the
/// stove top (0.58): the tcp `OVER_TOP` in from the oven's front face, so that the whole tray is over it,
/// and lets go there (it drops about 5 cm).
const LIFT: f64 = 0.025;
const PULL: f64 = 0.34;
const PULL_STEPS: u32 = 2;
const CARRY_Z: f64 = 0.66;
const OVER_TOP: f64 = 0.03;
/// The oven's front face in its frame (the MJCF's).
const FRONT_X: f64 = 0.172;

/// The right's keyposes: to the handle, close on it, swing, let go, back off, above the inner face, press,
/// retreat. The left's, once the right retreats: in front of the tray's edge, grasp, lift, pull, raise,
/// over the stove, let go.
const R_GRASP: u32 = 1;
const R_SWING_END: u32 = R_GRASP + SWING_STEPS;
const R_BACK: u32 = R_SWING_END + 1;
const R_OUT: u32 = R_BACK + 1;
const R_OVER: u32 = R_OUT + 1;
const R_ABOVE_DOOR: u32 = R_OVER + 1;
const R_PRESS_START: u32 = R_ABOVE_DOOR + 1;
const R_RETREAT: u32 = R_PRESS_START + PUSH_ANGLES.len() as u32;
const R_PARK: u32 = R_RETREAT + 1;
pub const L_ABOVE: u32 = R_PARK + 1;
pub const L_PRE: u32 = L_ABOVE + 1;
pub const L_GRASP: u32 = L_PRE + 1;
pub const L_LIFT: u32 = L_GRASP + 1;
const L_PULL_END: u32 = L_LIFT + PULL_STEPS;
const L_RAISE: u32 = L_PULL_END + 1;
const L_OVER: u32 = L_RAISE + 1;
const L_RELEASE: u32 = L_OVER + 1;

type Pose = (Vector3<f64>, UnitQuaternion<f64>);

/// The tray's place on the rack in the oven's frame [TTM tray: (0.3173, −0.0625, 0.2955)].
pub const TRAY_IN_OVEN: [f64; 3] = [0.3173, -0.0625, 0.2955];
/// The handle grasp in the oven's frame with the door closed (the MJCF's site), for the placement's check.
const HANDLE_IN_OVEN: [f64; 3] = [0.1226, -0.1570, 0.394];

/// What the expert reads: the oven's pose (its depth axis and height place the pull and the carry), the
/// door's angle (RLBench's: 90° closed, 0 open), its pose (the hinge's frame) and the handle's grasp point
/// (the right's part), and the tray's pose, which the left reads at its approach and grasp (keyposes
/// `L_ABOVE`..=`L_GRASP`; the pull and carry are offsets from the grasp it fixed).
#[derive(Clone, Debug, PartialEq)]
pub struct Inputs {
    pub oven: Isometry3<f64>,
    pub door_angle: f64,
    pub door: Isometry3<f64>,
    pub handle: Vector3<f64>,
    pub tray: Estimate<Isometry3<f64>>,
}

impl ExpertInputs for Inputs {
    fn fields(&self) -> Vec<Field> {
        let pose = |pose: Isometry3<f64>| Value::Pose { pose, z_period: None };
        vec![
            Field::new("oven", pose(self.oven)),
            Field::new("door angle", Value::Angle(self.door_angle)),
            Field::new("door", pose(self.door)),
            Field::new("handle", Value::Point(self.handle)),
            // The tray's front edge is its −x one, toward the oven's mouth: no symmetry counted.
            Field::new("tray", self.tray.value(pose)),
        ]
    }
}

/// The expert: the right opens the door and presses it flat, then the left takes the tray out (the module's
/// documentation).
pub struct TakeTrayOutOfOvenExpert {
    /// The tray's half extents (MJCF).
    tray_half: [f64; 3],
    /// Poses kept from the keypose that set them: where the right pressed last (it retreats up from there),
    /// where the left took the tray (the pull and lift are offsets from it).
    pressed: Option<Pose>,
    taken: Option<Pose>,
}

impl TakeTrayOutOfOvenExpert {
    pub fn new(m: &ModelInfo) -> Result<TakeTrayOutOfOvenExpert> {
        Ok(TakeTrayOutOfOvenExpert {
            tray_half: m.geom_size_of("tray")?,
            pressed: None,
            taken: None,
        })
    }
}

struct TakeTrayOutOfOven {
    oven_joint: usize,
    oven_body: usize,
    door_body: usize,
    door_qpos: usize,
    handle_site: usize,
    tray_joint: usize,
    tray_body: usize,
    tray_geoms: Vec<usize>,
    tray_half: [f64; 3],
    success_geom: usize,
    /// Left then right.
    arms: [ArmIds; 2],
    expert: TakeTrayOutOfOvenExpert,
    robot: Robot,
}

fn build(m: &ModelInfo, robot: &Robot) -> Result<Box<dyn Task>> {
    Ok(Box::new(TakeTrayOutOfOven {
        oven_joint: m.id(ObjKind::Joint, "oven_joint")?,
        oven_body: m.id(ObjKind::Body, "oven")?,
        door_body: m.id(ObjKind::Body, "oven_door")?,
        door_qpos: m.jnt_qposadr[m.id(ObjKind::Joint, "oven_door_joint")?],
        handle_site: m.id(ObjKind::Site, "oven_handle_grasp")?,
        tray_joint: m.id(ObjKind::Joint, "tray_joint")?,
        tray_body: m.id(ObjKind::Body, "tray")?,
        tray_geoms: vec![m.id(ObjKind::Geom, "tray")?],
        tray_half: m.geom_size_of("tray")?,
        success_geom: m.id(ObjKind::Geom, "success")?,
        arms: robot.arms.clone(),
        expert: TakeTrayOutOfOvenExpert::new(m)?,
        robot: robot.clone(),
    }))
}

fn rot_of(q: [f64; 4]) -> UnitQuaternion<f64> {
    let [w, x, y, z] = q;
    UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z))
}

/// A body's pose in true state (its frame's position and orientation, as the expert read them before).
fn body_pose(s: &SimState, body: usize) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(Vector3::from(s.xpos[body])),
        rot_of(s.xquat[body]),
    )
}

impl TakeTrayOutOfOven {
    /// The oracle's reading of the expert's inputs.
    fn read(&self, s: &SimState) -> Inputs {
        Inputs {
            oven: body_pose(s, self.oven_body),
            door_angle: s.qpos[self.door_qpos],
            door: body_pose(s, self.door_body),
            handle: Vector3::from(s.site_xpos[self.handle_site]),
            tray: Estimate::Known(body_pose(s, self.tray_body)),
        }
    }

    /// RLBench's success: the tray out of the rack's `success` box, neither gripper holding it.
    fn success(&self) -> All {
        let [right_released, left_released] = NothingGrasped::both(&self.arms, vec![self.tray_geoms.clone()]);
        All(vec![
            Box::new(Detected::not(self.tray_geoms.clone(), self.success_geom)),
            right_released,
            left_released,
        ])
    }
}

impl TakeTrayOutOfOvenExpert {
    /// The right's grasp of the handle with the door at `angle` (RLBench's: 90° closed): the tcp just past
    /// the bar, approaching into the door's outer face, fingers opening across the bar (along the door's
    /// height). From the door as it is now, turned about the hinge by the difference.
    fn handle_pose(inp: &Inputs, angle: f64) -> Pose {
        let door = inp.door.rotation;
        let hinge = inp.door.translation.vector;
        let axis = door * Vector3::y();
        let turn =
            UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(axis), angle - inp.door_angle);
        let rot = turn * door;
        let handle = hinge + turn * (inp.handle - hinge);
        let approach = rot * Vector3::x();
        (
            handle + approach * HANDLE_TCP_PAST,
            tool_orientation(approach, rot * Vector3::z()),
        )
    }

    /// The right's press on the door's inner face `PUSH_ALONG` from the hinge with the door at `angle`: the
    /// tcp above that point of the face by `FINGERTIP_PAST_TCP` + `gap`, pointing straight down, fingers
    /// opening along the hinge (a closed gripper presses with its fingertips).
    fn press_pose(inp: &Inputs, angle: f64, gap: f64) -> Pose {
        let door = inp.door.rotation;
        let hinge = inp.door.translation.vector;
        let axis = door * Vector3::y();
        let turn =
            UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(axis), angle - inp.door_angle);
        let rot = turn * door;
        let face = hinge + rot * Vector3::new(DOOR_HALF_THICKNESS, 0.0, PUSH_ALONG);
        (
            face + Vector3::z() * (FINGERTIP_PAST_TCP + gap),
            tool_orientation(-Vector3::z(), axis),
        )
    }

    /// The left's grasp of the tray's front edge where it lies: the tcp `TRAY_GRASP_IN` in from the middle of
    /// the edge, fingers opening vertically (across the tray), approaching along the oven's depth turned
    /// toward the left's own line of reach (its base to the edge) by at most `MAX_TRAY_TURN`: straight in,
    /// the left's elbow rides over the oven's top when the oven faces away from it.
    fn tray_pose(&self, tray_pose: &Isometry3<f64>) -> Pose {
        let tray = tray_pose.rotation;
        let inward = tray * Vector3::x();
        let inward = Vector3::new(inward.x, inward.y, 0.0).normalize();
        let edge = tray_pose.translation.vector - inward * self.tray_half[0];
        let reach = Vector3::new(edge.x - ARM_BASES[0][0], edge.y - ARM_BASES[0][1], 0.0).normalize();
        let angle = inward
            .cross(&reach)
            .z
            .atan2(inward.dot(&reach))
            .clamp(-MAX_TRAY_TURN, MAX_TRAY_TURN);
        let approach = yaw(angle) * inward;
        (
            edge + approach * TRAY_GRASP_IN,
            tool_orientation(approach, Vector3::z()),
        )
    }

    fn right(&mut self, inp: &Inputs, arms: &Arms, step: u32) -> ArmKeypose {
        let now = arms.tips[1];
        let kp = |(p, r): Pose, open: bool| keypose(p, &nearest_half_turn(&r, &now.rotation), open);
        let here = (now.translation.vector, now.rotation);
        let angle = inp.door_angle;
        let back = |(p, r): Pose, d: f64| (p - (r * Vector3::z()) * d, r);
        let oven = inp.oven.rotation;
        let out = -(oven * Vector3::x());
        // The door's top edge as it is now (its middle), and the pointing-down orientation of the press.
        let edge = inp.door.translation.vector + inp.door.rotation * Vector3::z() * DOOR_HEIGHT;
        let down = Self::press_pose(inp, angle, 0.0).1;
        match step {
            0 => kp(back(Self::handle_pose(inp, angle), STANDOFF), true),
            R_GRASP => kp(Self::handle_pose(inp, angle), false),
            k if k <= R_SWING_END => {
                // An equal share of what is left of the swing, from where the door is now; the last lets go.
                let remaining = (R_SWING_END + 1 - k) as f64;
                kp(
                    Self::handle_pose(inp, angle + (RELEASE_ANGLE - angle) / remaining),
                    k == R_SWING_END,
                )
            }
            R_BACK => kp(back(here, HANDLE_BACK_OFF), true),
            R_OUT => {
                // Out in front of the edge at its height, the tcp's sideways place kept.
                let side = here.0 - edge;
                let sideways = side - out * side.dot(&out) - Vector3::z() * side.z;
                kp(
                    (edge + sideways + out * EDGE_OUT + Vector3::z() * EDGE_UP, here.1),
                    true,
                )
            }
            R_OVER => {
                let side = here.0 - edge;
                let sideways = side - out * side.dot(&out) - Vector3::z() * side.z;
                // Pointing down, the half turn away from the present one: the executor reaches the commanded
                // orientation only, and from here its IK reaches only this one (measured: the oracle's IK
                // choice
                // was this half turn in all 100 episodes of seed 9797, the nearer one in none).
                let turned = half_turn(&nearest_half_turn(&down, &now.rotation));
                keypose(
                    edge + sideways + out * OVER_EDGE_OUT + Vector3::z() * OVER_EDGE,
                    &turned,
                    false,
                )
            }
            R_ABOVE_DOOR => kp(Self::press_pose(inp, angle, PUSH_ABOVE), false),
            k if k < R_RETREAT => {
                let pose = Self::press_pose(inp, PUSH_ANGLES[(k - R_PRESS_START) as usize].min(angle), 0.0);
                self.pressed = Some(pose);
                kp(pose, false)
            }
            R_RETREAT => {
                let (p, r) = self.pressed.unwrap_or(here);
                kp((p + Vector3::z() * RETREAT_UP, r), false)
            }
            R_PARK => kp((Vector3::from(PARK), self.pressed.map_or(here.1, |p| p.1)), false),
            _ => kp(here, false),
        }
    }

    fn left(&mut self, inp: &Inputs, arms: &Arms, step: u32) -> Result<Option<ArmKeypose>, Unknown> {
        let now = arms.tips[0];
        let kp = |(p, r): Pose, open: bool| keypose(p, &nearest_half_turn(&r, &now.rotation), open);
        let here = (now.translation.vector, now.rotation);
        let (origin, oven) = (inp.oven.translation.vector, inp.oven.rotation);
        let back = |(p, r): Pose, d: f64| (p - (r * Vector3::z()) * d, r);
        let taken = |this: &Self| this.taken.unwrap_or(here);
        let tray = || inp.tray.need("the tray");
        Ok(Some(match step {
            k if k < L_ABOVE => kp(here, true),
            L_ABOVE => {
                let (p, r) = back(self.tray_pose(tray()?), STANDOFF);
                kp((p + Vector3::z() * 0.12, r), true)
            }
            L_PRE => kp(back(self.tray_pose(tray()?), STANDOFF), true),
            L_GRASP => {
                let pose = self.tray_pose(tray()?);
                self.taken = Some(pose);
                kp(pose, false)
            }
            L_LIFT => {
                let (p, r) = taken(self);
                kp((p + Vector3::z() * LIFT, r), false)
            }
            k if k <= L_PULL_END => {
                // Straight out of the oven along its depth, whatever the grasp's turn.
                let (p, r) = taken(self);
                let out = PULL * (k - L_LIFT) as f64 / PULL_STEPS as f64;
                kp((p + Vector3::z() * LIFT - (oven * Vector3::x()) * out, r), false)
            }
            L_RAISE => {
                let (p, r) = taken(self);
                let out = p - (oven * Vector3::x()) * PULL;
                kp((Vector3::new(out.x, out.y, origin.z + CARRY_Z), r), false)
            }
            L_OVER => {
                let (p, r) = taken(self);
                // Over the stove top: the tcp this far in from the front face along the oven's depth, at the
                // tray's sideways place.
                let depth = oven * Vector3::x();
                let along = (p - origin).dot(&depth);
                let over = p + depth * (FRONT_X + OVER_TOP - along);
                kp((Vector3::new(over.x, over.y, origin.z + CARRY_Z), r), false)
            }
            L_RELEASE => kp(here, true),
            _ => return Ok(None),
        }))
    }
}

impl Expert for TakeTrayOutOfOvenExpert {
    type Inputs = Inputs;
    fn reset(&mut self) {
        self.pressed = None;
        self.taken = None;
    }
    /// PerAct2's demonstration, zipped: the right opens the door (pre-handle, grasp, swing along the door's
    /// arc, let go, then presses it flat) while the left waits; then the left takes the tray out and lays it
    /// on the stove. Every target comes from the door's angle and the tray's pose of the moment.
    fn keypose(&mut self, inputs: &Inputs, arms: &Arms, step: u32) -> Result<Option<Action>, Unknown> {
        let Some(left) = self.left(inputs, arms, step)? else {
            return Ok(None);
        };
        let right = self.right(inputs, arms, step);
        Ok(Some(Action { left, right }))
    }
}

impl TakeTrayOutOfOven {
    /// Whether a placement of the oven's frame is one the arms can work: the footprint clear of both bases
    /// and
    /// on the table, the handle in the right's comfortable reach and the tray's edge in the left's.
    fn feasible_at_rest(&self, root: Vector3<f64>, rot: &UnitQuaternion<f64>) -> bool {
        let corners = [
            [FOOTPRINT_MIN[0], FOOTPRINT_MIN[1]],
            [FOOTPRINT_MIN[0], FOOTPRINT_MAX[1]],
            [FOOTPRINT_MAX[0], FOOTPRINT_MAX[1]],
            [FOOTPRINT_MAX[0], FOOTPRINT_MIN[1]],
        ]
        .map(|[x, y]| root + rot * Vector3::new(x, y, 0.0));
        if corners.iter().any(|c| c.y.abs() > TABLE_HALF_Y) {
            return false;
        }
        // Distance from a base's axis to the footprint (a rectangle in the oven's frame).
        let clear = |b: [f64; 3]| {
            let p = rot.inverse() * (Vector3::from(b) - root);
            let dx = (FOOTPRINT_MIN[0] - p.x).max(p.x - FOOTPRINT_MAX[0]).max(0.0);
            let dy = (FOOTPRINT_MIN[1] - p.y).max(p.y - FOOTPRINT_MAX[1]).max(0.0);
            dx.hypot(dy) >= BASE_CLEARANCE
        };
        let depth = rot * Vector3::x();
        let reach = |arm: usize, tcp: Vector3<f64>| {
            (REACH_BAND[0]..=REACH_BAND[1]).contains(&shoulder_to_wrist(arm, tcp, depth))
        };
        let at = |p: [f64; 3]| root + rot * Vector3::from(p);
        let tray_edge = at(TRAY_IN_OVEN) - depth * (self.tray_half[0] - TRAY_GRASP_IN);
        clear(ARM_BASES[0])
            && clear(ARM_BASES[1])
            && reach(1, at(HANDLE_IN_OVEN))
            && reach(0, tray_edge)
            && reach(0, tray_edge - depth * PULL)
    }
}

impl Task for TakeTrayOutOfOven {
    /// Three stages, the instruction's "grasp the handle on the oven door, open it, and remove the tray":
    /// the door swung down past DOOR_OPENED from closed (the right's part, PerAct2's waypoints 0–3); then the
    /// tray held by the left (its attach volume, the grasp of its front edge); then RLBench's success (the
    /// tray out of the rack's box, let go). The expert does them in this order, one arm after the other; a
    /// tray dropped inside the oven or a grasp that misses stands at the first.
    fn stages(&self) -> Vec<Stage> {
        vec![
            (
                "the oven door opened",
                Box::new(JointMoved {
                    qpos_adr: self.door_qpos,
                    initial: DOOR_CLOSED,
                    delta: DOOR_OPENED,
                }) as Box<dyn Condition>,
            ),
            (
                "the left holds the tray",
                Box::new(held_by(&self.arms[0], self.tray_geoms.clone())),
            ),
            ("the tray out of the oven, let go", Box::new(self.success())),
        ]
    }

    fn setup(
        &mut self,
        scene: &mut SceneWriter<'_>,
        rng: &mut ChaCha8Rng,
        _variation: u32,
    ) -> Result<Episode> {
        let mut placed = None;
        for _ in 0..MAX_PLACEMENT_TRIES {
            let (root, delta) = place_root(rng, BBOX_MIN, BBOX_MAX, MAX_YAW);
            let rot = yaw(ROOT_YAW + YAW_OFFSET + delta);
            if self.feasible_at_rest(root, &rot) {
                placed = Some((root, rot));
                break;
            }
        }
        let Some((root, rot)) = placed else {
            bail!("take_tray_out_of_oven: no feasible oven placement in {MAX_PLACEMENT_TRIES} draws")
        };
        scene.place_free(self.oven_joint, root, &rot)?;
        scene.place_free(self.tray_joint, root + rot * Vector3::from(TRAY_IN_OVEN), &rot)?;
        self.expert.reset();
        let instruction = choose_instruction(rng, &INSTRUCTIONS.map(String::from));
        Ok(Episode {
            variation: 0,
            instruction,
            success: Box::new(self.success()),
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
