//! PerAct2 `bimanual_put_bottle_in_fridge` (BF): a static fridge with two hinged doors at the far (+x, +y)
//! corner of the task area and a bottle standing in the −y half. As PerAct2's demonstration has it, the
//! right arm opens the top door by its handle (waypoints 0–3) while the left picks the bottle (waypoints
//! 4–8), then the left carries it across into the top compartment and lets go: the arms cross. Success
//! (RLBench's): the bottle detected in the `success` box above the middle shelf, and neither gripper
//! holding anything.

use crate::conditions::{held_by, All, Condition, Detected, JointMoved, NothingGrasped};
use crate::expert::{oracle_keypose, Arms, Estimate, Expert, ExpertInputs, Field, Unknown, Value};
use crate::geometry::{
    choose_instruction, keypose, nearest_half_turn, tool_orientation, yaw, SpawnBoundary, TABLE_TOP,
};
use crate::{Episode, Stage, Task, TaskSpec};
use anyhow::Result;
use contract::{Action, ArmKeypose};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector2, Vector3};
use rand_chacha::ChaCha8Rng;
use robot::{ArmIds, Robot};
use scenes::{ModelInfo, ObjKind, SceneWriter, SimState};

pub const SPEC: TaskSpec = TaskSpec {
    name: "put_bottle_in_fridge",
    abbr: "BF",
    scene: "put_bottle_in_fridge.xml",
    variations: 1,
    graspables: &["bottle"],
    build,
};

const INSTRUCTIONS: [&str; 4] = [
    "put bottle in fridge",
    "place the bottle inside the fridge",
    "open the fridge and put the bottle in there",
    "open the fridge door, pick up the bottle, and leave it in the fridge",
];

/// RLBench's `fridge_root` [TTM]: a plane 0.45 × 0.225 at yaw 45°, which the task sets to world
/// (0.05, −0.275, 0.752); the bottle is drawn uniformly inside it (its footprint inside), yaw ±π.
pub const SPAWN_CENTER: [f64; 2] = [0.05, -0.275];
pub const SPAWN_HALF: [f64; 2] = [0.225, 0.1125];
pub const SPAWN_YAW: f64 = std::f64::consts::FRAC_PI_4;

/// Expert geometry (this port's; PerAct2's waypoints are for its planner). The left takes the bottle's
/// body this high above its base (the body is 0.102 tall; PerAct2 takes the neck, which a friction grasp
/// holds poorly), the tcp this far past the bottle's axis so that the pads (7 mm behind the tcp) centre on
/// it; the right's tcp this far past the handle bar's axis.
const GRASP_ABOVE_BASE: f64 = 0.06;
const TCP_PAST_AXIS: f64 = 0.005;
/// The left's pick approach turns clockwise from the fridge's axis (toward world −y, which brings the wrist
/// toward +y) by the first of these angles at which its wrist (this far behind the tcp) is over the table
/// (y above −`WRIST_MAX_Y`; the table ends at −0.55) and not over its own base (`WRIST_MIN_REACH` from its
/// axis): with the wrist out past the table's edge, the arm folds into postures whose hand scrapes the table.
const PICK_TURNS_DEG: [f64; 7] = [0.0, 15.0, 30.0, 45.0, 60.0, 75.0, 90.0];
const WRIST_BEHIND_TCP: f64 = 0.21;
const WRIST_MAX_Y: f64 = 0.45;
/// The 30° turn may take its wrist out to this y (still 5 cm inside the table's edge): the 45° turn after
/// it approaches along world +x with the wrist straight to −y of the arm's base, which the arm reaches only
/// with its shoulder (joint 2) at its limit, so that on the move in to the grasp IK jumps to another branch
/// and the hand sweeps past the bottle (bottles about (−0.1…−0.01, −0.44…−0.40)).
const WRIST_MAX_Y_AT_30: f64 = 0.50;
const WRIST_MIN_REACH: f64 = 0.25;
/// Pre-grasps stand this far back along the approach, the bottle's first one also this far above.
const STANDOFF: f64 = 0.10;
const ABOVE: f64 = 0.30;
/// The door is swung to this angle (of its 0–90° range) in `SWING_STEPS` keyposes, each planned from the
/// door's angle as it is then; after letting go the right backs off along its approach, then up.
const DOOR_OPEN: f64 = 85.0 * std::f64::consts::PI / 180.0;
const SWING_STEPS: u32 = 6;
/// The staged score's first stage: the top door swung open past this angle (half its 90° range).
const DOOR_OPENED: f64 = 45.0 * std::f64::consts::PI / 180.0;
const BACK_OFF: f64 = 0.12;
/// The bottle goes in upright, its base this far above the middle shelf's top (it is let go there), its
/// axis this deep in the fridge's frame (the success box spans ±0.096 about the base centre), entered from
/// this depth in front of it.
const RELEASE_GAP: f64 = 0.025;
const INSERT_DEPTH: f64 = -0.02;
const MOUTH_DEPTH: f64 = -0.27;
/// The open door stands out 0.344 from the fridge's front (at depth −0.1223) on the −y side, between the
/// bottle and the mouth: the left passes in front of its free edge, on the fridge's axis this deep.
const FRONT_DEPTH: f64 = -0.52;
/// The middle shelf's top in the fridge frame (shelf1 at 0.3746 plus half its 0.0096 thickness).
const SHELF1_TOP: f64 = 0.3794;
/// The bottle's origin above its base (the middle of its 0.155 height, as in the model).
pub const BOTTLE_HALF_HEIGHT: f64 = 0.0775;

/// The right's keyposes: it waits at home while the left reaches down past it (the right's way to the
/// handle crosses over the left's home), then to the handle, close on it, swing, let go, back off.
const R_PRE: u32 = 1;
const R_GRASP: u32 = 2;
const R_SWING_END: u32 = R_GRASP + SWING_STEPS;
const R_RELEASE: u32 = R_SWING_END + 1;
const R_BACK: u32 = R_RELEASE + 1;
/// The left's: above the bottle, its pre-grasp, close, lift; then it waits until the right has backed
/// off, goes round the open door's edge to the fridge's mouth, in, lets go, and backs out.
pub const L_GRASP: u32 = 2;
const L_LIFT: u32 = 3;
const L_FRONT: u32 = R_BACK + 1;
const L_MOUTH: u32 = L_FRONT + 1;
const L_INSERT: u32 = L_MOUTH + 1;
const L_RELEASE: u32 = L_INSERT + 1;
const L_OUT: u32 = L_RELEASE + 1;

type Pose = (Vector3<f64>, UnitQuaternion<f64>);

/// What the expert reads: the fridge's pose (its axis and shelf heights place the carry), the top door's
/// angle (0 closed, 90° open), its orientation and the hinge's position (the door turns about it), the
/// handle's grasp point (the right's part), and the bottle's position, which the left reads at keyposes
/// 0..=`L_GRASP` (the pick; it is then held, and carried by the hand's pose alone).
#[derive(Clone, Debug, PartialEq)]
pub struct Inputs {
    pub fridge: Isometry3<f64>,
    pub door_angle: f64,
    pub door_rot: UnitQuaternion<f64>,
    pub hinge: Vector3<f64>,
    pub handle: Vector3<f64>,
    pub bottle: Estimate<Vector3<f64>>,
}

impl ExpertInputs for Inputs {
    fn fields(&self) -> Vec<Field> {
        vec![
            Field::new(
                "fridge",
                Value::Pose {
                    pose: self.fridge,
                    z_period: None,
                },
            ),
            Field::new("door angle", Value::Angle(self.door_angle)),
            // The door's orientation about the hinge's position: the two the expert turns the handle with.
            Field::new(
                "door",
                Value::Pose {
                    pose: Isometry3::from_parts(Translation3::from(self.hinge), self.door_rot),
                    z_period: None,
                },
            ),
            Field::new("handle", Value::Point(self.handle)),
            // Its position only: the bottle is round about its axis, and the expert reads no more of it.
            Field::new("bottle", self.bottle.value(Value::Point)),
        ]
    }
}

/// The expert: the right opens the top door while the left picks the bottle, then the left carries it in
/// (the module's documentation).
pub struct PutBottleInFridgeExpert {
    /// The left's base (link0, welded to the world: the scene's layout).
    left_base: Vector3<f64>,
    /// Poses kept from the keypose that set them: the left's lifted pose (it waits there) and the right's
    /// backed-off pose.
    lifted: Option<Pose>,
    backed: Option<Pose>,
}

impl PutBottleInFridgeExpert {
    pub fn new(m: &ModelInfo) -> Result<PutBottleInFridgeExpert> {
        let base = m.id(ObjKind::Body, "left_link0")?;
        anyhow::ensure!(
            m.body_parentid[base] == 0 && !m.jnt_bodyid.contains(&base),
            "put_bottle_in_fridge: the left's base is no longer welded to the world"
        );
        Ok(PutBottleInFridgeExpert {
            // A world body's position is its MJCF position (MuJoCo's xpos of it, to the bit).
            left_base: Vector3::from(m.body_pos[base]),
            lifted: None,
            backed: None,
        })
    }
}

struct PutBottleInFridge {
    bottle_joint: usize,
    bottle_body: usize,
    bottle_geoms: Vec<usize>,
    fridge_body: usize,
    door_body: usize,
    door_qpos: usize,
    handle_site: usize,
    hinge_site: usize,
    success_geom: usize,
    /// Left then right.
    arms: [ArmIds; 2],
    expert: PutBottleInFridgeExpert,
    robot: Robot,
}

fn build(m: &ModelInfo, robot: &Robot) -> Result<Box<dyn Task>> {
    let top_joint = m.id(ObjKind::Joint, "top_joint")?;
    let fridge_body = m.id(ObjKind::Body, "fridge")?;
    anyhow::ensure!(
        m.body_parentid[fridge_body] == 0 && !m.jnt_bodyid.contains(&fridge_body),
        "put_bottle_in_fridge: the fridge is no longer welded to the world"
    );
    let door_body = m.id(ObjKind::Body, "door_top")?;
    let bottle_geoms = vec![
        m.id(ObjKind::Geom, "bottle_body")?,
        m.id(ObjKind::Geom, "bottle_base")?,
        m.id(ObjKind::Geom, "bottle_neck")?,
    ];
    Ok(Box::new(PutBottleInFridge {
        bottle_joint: m.id(ObjKind::Joint, "bottle_joint")?,
        bottle_body: m.id(ObjKind::Body, "bottle")?,
        bottle_geoms,
        fridge_body,
        door_body,
        door_qpos: m.jnt_qposadr[top_joint],
        handle_site: m.id(ObjKind::Site, "handle_top_grasp")?,
        hinge_site: m.id(ObjKind::Site, "fridge_hinge")?,
        success_geom: m.id(ObjKind::Geom, "success")?,
        arms: robot.arms.clone(),
        expert: PutBottleInFridgeExpert::new(m)?,
        robot: robot.clone(),
    }))
}

fn body_rot(s: &SimState, body: usize) -> UnitQuaternion<f64> {
    let [w, x, y, z] = s.xquat[body];
    UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z))
}

impl PutBottleInFridge {
    /// The oracle's reading of the expert's inputs.
    fn read(&self, s: &SimState) -> Inputs {
        Inputs {
            fridge: Isometry3::from_parts(
                Translation3::from(Vector3::from(s.xpos[self.fridge_body])),
                body_rot(s, self.fridge_body),
            ),
            door_angle: s.qpos[self.door_qpos],
            door_rot: body_rot(s, self.door_body),
            hinge: Vector3::from(s.site_xpos[self.hinge_site]),
            handle: Vector3::from(s.site_xpos[self.handle_site]),
            bottle: Estimate::Known(Vector3::from(s.xpos[self.bottle_body])),
        }
    }

    /// RLBench's success: the bottle in the `success` box, neither gripper holding it.
    fn success(&self) -> All {
        let [right_released, left_released] =
            NothingGrasped::both(&self.arms, vec![self.bottle_geoms.clone()]);
        All(vec![
            Box::new(Detected::new(self.bottle_geoms.clone(), self.success_geom)),
            right_released,
            left_released,
        ])
    }
}

impl PutBottleInFridgeExpert {
    /// The right's grasp of the top door's handle with the door at `angle`: the tcp just past the bar,
    /// approaching into the door, fingers opening across the bar (along the door's width). Computed from the
    /// door as it is now, turned about the hinge by the difference.
    fn handle_pose(inp: &Inputs, angle: f64) -> Pose {
        let turn = yaw(angle - inp.door_angle);
        let rot = turn * inp.door_rot;
        let hinge = inp.hinge;
        let handle = hinge + turn * (inp.handle - hinge);
        let approach = rot * Vector3::x();
        (
            handle + approach * TCP_PAST_AXIS,
            tool_orientation(approach, rot * Vector3::y()),
        )
    }

    /// The left's grasp of the bottle where it stands: horizontal, fingers opening horizontally,
    /// approaching along the fridge's axis where the arm's wrist then stays over the table (as PerAct2's
    /// grasp, whose approach points into the fridge: the bottle is carried in without turning the wrist),
    /// else turned toward the table's middle by the least of `PICK_TURNS_DEG` that keeps it there.
    fn bottle_pose(&self, inp: &Inputs) -> Result<Pose, Unknown> {
        let bottle = *inp.bottle.need("the bottle")?;
        let axis_at_grasp = Vector3::new(
            bottle.x,
            bottle.y,
            bottle.z - BOTTLE_HALF_HEIGHT + GRASP_ABOVE_BASE,
        );
        let fridge_axis = inp.fridge.rotation * Vector3::x();
        let base = self.left_base;
        let approach_at =
            |turn: f64| yaw(-turn.to_radians()) * Vector3::new(fridge_axis.x, fridge_axis.y, 0.0).normalize();
        let fits = |turn: f64| {
            let wrist = axis_at_grasp - approach_at(turn) * WRIST_BEHIND_TCP;
            let max_y = if turn == 30.0 {
                WRIST_MAX_Y_AT_30
            } else {
                WRIST_MAX_Y
            };
            wrist.y >= -max_y && Vector2::new(wrist.x - base.x, wrist.y - base.y).norm() >= WRIST_MIN_REACH
        };
        let approach = approach_at(PICK_TURNS_DEG.iter().copied().find(|&t| fits(t)).unwrap_or(0.0));
        Ok((
            axis_at_grasp + approach * TCP_PAST_AXIS,
            tool_orientation(approach, Vector3::z().cross(&approach)),
        ))
    }

    /// The left's pose with the bottle upright at `depth` on the fridge's axis (fridge frame), its base
    /// `RELEASE_GAP` above the middle shelf, approaching into the fridge.
    fn fridge_pose(inp: &Inputs, depth: f64) -> Pose {
        let rot = inp.fridge.rotation;
        let origin = inp.fridge.translation.vector;
        let approach = rot * Vector3::x();
        let axis = origin + rot * Vector3::new(depth, 0.0, SHELF1_TOP + RELEASE_GAP + GRASP_ABOVE_BASE);
        (
            axis + approach * TCP_PAST_AXIS,
            tool_orientation(approach, rot * Vector3::y()),
        )
    }

    fn right(&mut self, inp: &Inputs, arms: &Arms, step: u32) -> ArmKeypose {
        let now = arms.tips[1];
        let kp = |(p, r): Pose, open: bool| keypose(p, &nearest_half_turn(&r, &now.rotation), open);
        let angle = inp.door_angle;
        match step {
            0 => kp((now.translation.vector, now.rotation), true),
            R_PRE => {
                let (p, r) = Self::handle_pose(inp, angle);
                kp((p - (r * Vector3::z()) * STANDOFF, r), true)
            }
            R_GRASP => kp(Self::handle_pose(inp, angle), false),
            k if k <= R_SWING_END => {
                // An equal share of what is left of the swing, from where the door is now.
                let remaining = (R_SWING_END + 1 - k) as f64;
                kp(
                    Self::handle_pose(inp, angle + (DOOR_OPEN - angle) / remaining),
                    false,
                )
            }
            R_RELEASE => kp(Self::handle_pose(inp, angle), true),
            R_BACK => {
                let (p, r) = Self::handle_pose(inp, angle);
                let back = (p - (r * Vector3::z()) * BACK_OFF + Vector3::z() * 0.05, r);
                self.backed = Some(back);
                kp(back, true)
            }
            _ => kp(
                self.backed.unwrap_or((now.translation.vector, now.rotation)),
                true,
            ),
        }
    }

    fn left(&mut self, inp: &Inputs, arms: &Arms, step: u32) -> Result<Option<ArmKeypose>, Unknown> {
        let now = arms.tips[0];
        let kp = |(p, r): Pose, open: bool| keypose(p, &nearest_half_turn(&r, &now.rotation), open);
        let standoff = |(p, r): Pose, d: f64| (p - (r * Vector3::z()) * d, r);
        Ok(Some(match step {
            0 => {
                let (p, r) = standoff(self.bottle_pose(inp)?, STANDOFF);
                kp((p + Vector3::z() * ABOVE, r), true)
            }
            1 => kp(standoff(self.bottle_pose(inp)?, STANDOFF), true),
            L_GRASP => kp(self.bottle_pose(inp)?, false),
            L_LIFT => {
                // Straight up to the height it will carry the bottle in at (and a little more).
                let (p, r) = (now.translation.vector, now.rotation);
                let z = Self::fridge_pose(inp, MOUTH_DEPTH).0.z + 0.03;
                let lifted = (Vector3::new(p.x, p.y, z), r);
                self.lifted = Some(lifted);
                kp(lifted, false)
            }
            k if k < L_FRONT => {
                let Some(lifted) = self.lifted else {
                    return Ok(None);
                };
                kp(lifted, false)
            }
            L_FRONT => kp(Self::fridge_pose(inp, FRONT_DEPTH), false),
            L_MOUTH => kp(Self::fridge_pose(inp, MOUTH_DEPTH), false),
            L_INSERT => kp(Self::fridge_pose(inp, INSERT_DEPTH), false),
            L_RELEASE => kp((now.translation.vector, now.rotation), true),
            L_OUT => kp(Self::fridge_pose(inp, MOUTH_DEPTH), true),
            _ => return Ok(None),
        }))
    }
}

impl Expert for PutBottleInFridgeExpert {
    type Inputs = Inputs;
    fn reset(&mut self) {
        self.lifted = None;
        self.backed = None;
    }
    /// PerAct2's zipped demonstration: the right opens the top door (pre-handle, grasp, swing along the
    /// door's arc, let go, back off) while the left picks and lifts the bottle; then the left carries it in
    /// and lets go. Every target is computed from the door's angle and the bottle's pose of the moment.
    fn keypose(&mut self, inputs: &Inputs, arms: &Arms, step: u32) -> Result<Option<Action>, Unknown> {
        let Some(left) = self.left(inputs, arms, step)? else {
            return Ok(None);
        };
        let right = self.right(inputs, arms, step);
        Ok(Some(Action { left, right }))
    }
}

impl Task for PutBottleInFridge {
    /// Three stages, the instruction's "open the fridge door, pick up the bottle, and leave it in the
    /// fridge": the top door swung past DOOR_OPENED (half open: the right's part); then the bottle held by
    /// the left (its attach volume) with the door open; then RLBench's success (the bottle in, let go). The
    /// expert's left takes the bottle while the right swings the door (PerAct2's zipped demonstration), so at
    /// the tick the door passes 45° the second stage holds too; a door opened with the bottle missed or
    /// dropped stands at the first, a bottle carried to a closed door at none.
    fn stages(&self) -> Vec<Stage> {
        vec![
            (
                "the fridge door opened",
                Box::new(JointMoved {
                    qpos_adr: self.door_qpos,
                    initial: 0.0,
                    delta: DOOR_OPENED,
                }) as Box<dyn Condition>,
            ),
            (
                "the left holds the bottle",
                Box::new(held_by(&self.arms[0], self.bottle_geoms.clone())),
            ),
            ("the bottle in the fridge, let go", Box::new(self.success())),
        ]
    }

    fn setup(
        &mut self,
        scene: &mut SceneWriter<'_>,
        rng: &mut ChaCha8Rng,
        _variation: u32,
    ) -> Result<Episode> {
        // RLBench's SpawnBoundary in fridge_root's plane (its own frame), then into the world.
        let plane = SpawnBoundary {
            center: [0.0, 0.0],
            half: SPAWN_HALF,
        };
        let radius = scene.model().geom_size[self.bottle_geoms[0]][0];
        let (local, a) = plane.sample(rng, radius, std::f64::consts::PI);
        let xy = Vector2::from(SPAWN_CENTER) + nalgebra::Rotation2::new(SPAWN_YAW) * local;
        scene.place_free(
            self.bottle_joint,
            Vector3::new(xy.x, xy.y, TABLE_TOP + BOTTLE_HALF_HEIGHT),
            &yaw(a),
        )?;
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
