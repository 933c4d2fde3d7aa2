//! PerAct2 `bimanual_pick_laptop` (PL): a closed laptop lies on a heavy (12 kg) holder whose front edge is
//! flush with the laptop's, so its edge cannot be pinched where it lies. As PerAct2 demonstrates it, one
//! arm, gripper closed, pushes the laptop from behind toward its front so that the front overhangs the
//! holder; the other pinches the overhanging front edge (base and closed lid together) and lifts. Success:
//! the lid's centre at world z ≥ 1.0 (RLBench's `LiftedCondition(lid, 1.0)`); opening the lid to vertical
//! alone leaves it 9 mm short (the hinge geometry of the model, kept in pick_laptop.xml).
//!
//! PerAct2 places the root at any yaw (±π), and its demonstration (the left pushes, the right lifts, the
//! front toward −y at yaw 0) is re-sampled by RLBench where it is out of reach. Here the two arms swap roles
//! where that shortens the farther arm's reach (most laptops facing the left's side of the table), so that
//! every placement is worked.

use crate::conditions::{Any, Condition, GraspedBy, LiftedAbove};
use crate::expert::{oracle_keypose, Arms, Estimate, Expert, ExpertInputs, Field, Unknown, Value};
use crate::geometry::{
    keypose, nearest_half_turn, place_root_turned, tool_orientation, world_fixed_position, yaw, TABLE_TOP,
};
use crate::{Episode, Stage, Task, TaskSpec};
use anyhow::Result;
use contract::{Action, ArmKeypose};
use nalgebra::{Isometry3, Quaternion, Translation3, Unit, UnitQuaternion, Vector3};
use rand_chacha::ChaCha8Rng;
use robot::{ArmIds, Robot};
use scenes::{ModelInfo, ObjKind, SceneWriter, SimState};

pub const SPEC: TaskSpec = TaskSpec {
    name: "pick_laptop",
    abbr: "PL",
    scene: "pick_laptop.xml",
    variations: 1,
    graspables: &[],
    build,
};

/// The task's model bounding box in the root frame (x, y) [TTM]: the holder x −0.214…0.186, y −0.224…0.076,
/// and the demonstration waypoints down to y −0.260 (the right's wait in front of the laptop).
const BBOX_MIN: [f64; 2] = [-0.214, -0.260];
const BBOX_MAX: [f64; 2] = [0.186, 0.076];
/// RLBench's default `base_rotation_bounds`: ±π.
const MAX_YAW: f64 = std::f64::consts::PI;
/// Holder and laptop base centres in the root frame [TTM laptop_holder (−0.014, −0.074), base (−0.029,
/// −0.093)].
const HOLDER_OFFSET: [f64; 2] = [-0.014, -0.074];
const BASE_OFFSET: [f64; 2] = [-0.029, -0.093];
const SUCCESS_Z: f64 = 1.0;
/// The staged score's second stage: the base's centre this far above where it rests on the holder (a tilt of
/// about 9° about its rear edge, the front edge some 4 cm up; the expert's first tilt keypose is 15°).
const TILTED: f64 = 0.02;
/// PerAct2's lid joint position when closed (104°, pick_laptop.xml's `ref`).
const LID_CLOSED: f64 = 1.8151;
/// Across the laptop, both grippers work this far from the base's centre (PerAct2's waypoints at x −0.039,
/// the base's centre at −0.029).
const ACROSS: f64 = -0.01;
/// The push [PerAct2: waypoint2 at 2.4 cm behind the rear edge, waypoint4 3.8 cm further toward the front]:
/// the closed fingers (pads' outer faces 8 mm from the tcp along the opening, which points along the push)
/// start PUSH_GAP behind the rear edge with the tcp at the base's mid-height (fingertips 4 mm above the
/// holder), having come down from PUSH_ABOVE over it, and push the laptop PUSH toward its front: more than
/// PerAct2's 2.6 cm of contact travel, so that the front overhangs the holder by 5 cm and the lifter's
/// lower finger fits under it in front of the holder.
const FINGER_FACE: f64 = 0.008;
const PUSH_GAP: f64 = 0.012;
const PUSH_ABOVE: f64 = 0.05;
const PUSH: f64 = 0.05;
/// The pusher then rises this far straight up off the laptop and goes back to where it started (home), out
/// of the lifter's way: the two arms work one after the other here (PerAct2's zip of the two arms' waypoints
/// would send them across each other for laptops turned toward the left's side).
const PUSHER_RISE: f64 = 0.10;
/// The lift: the tcp on the stack's (base and closed lid) mid-height, GRIP_DEPTH in from the front edge (the
/// pads, 2.1 cm along the approach, then cover the edge's first 2.15 cm; the lower fingertip stays 1.5 cm in
/// front of the holder); it comes in horizontally from PRE_GRASP in front, having come down from
/// PRE_GRASP_ABOVE over that point. PerAct2's waypoint3 grasps 3.4 cm in from the pushed edge.
const GRIP_DEPTH: f64 = 0.018;
const PRE_GRASP: f64 = 0.07;
const PRE_GRASP_ABOVE: f64 = 0.12;
/// Once pinched, the laptop is tilted up about its rear bottom edge (resting on the holder) in TILT_STEPS
/// keyposes of 15° to 75°, the hand turning with it so the pads hold it mostly in shear rather than against
/// a moment, then lifted LIFT straight up off the holder: the lid's centre ends about 10 cm above the
/// success height (PerAct2 lifts the pinched edge to 0.395 above the root, here about 0.38). Tilting on to
/// vertical takes the lifter's hand over the rear edge, out of its reach for many placements.
const TILT_STEPS: u32 = 5;
const TILT_STEP: f64 = 15.0;
/// The tilt's arc is drawn about a line this far behind the rear edge, so that the grip, moving from pose to
/// pose along joint-space paths that cut inside the arc, draws the laptop toward itself (its rear edge
/// sliding a little on the holder) rather than shoving it back along the holder and off it.
const PIVOT_BEHIND: f64 = 0.008;
/// The arms' reach measure (lift_tray's): shoulder (joint 2) height above the base, wrist behind the tcp.
const SHOULDER_HEIGHT: f64 = 0.333;
const WRIST_BEHIND_TCP: f64 = 0.21;
/// lift_tray's band of shoulder-to-wrist distances within which IK reaches these poses and the arm holds.
const REACH_BAND: [f64; 2] = [0.32, 0.70];
/// The pusher slides 1.4 kg on the holder (some 14 N) low over the table: it keeps nearer its shoulder.
const PUSH_REACH: f64 = 0.65;
const LIFT: f64 = 0.15;
/// Where the plain poses are out of reach (the laptop far out toward a corner of the table, or close to a
/// base), the lifter turns its approach about the vertical by one of TURNS_DEG (the pads pinch a straight
/// edge at any turn; the fingers stay clear of the holder), and the pusher leans its approach sideways (about
/// the push direction, so the closed fingers still meet the rear edge square) by one of LEANS_DEG; the
/// sharing and the angles are those that keep every wrist within REACH_BAND, else stray least from it.
const TURNS_DEG: [f64; 7] = [0.0, 15.0, -15.0, 30.0, -30.0, 45.0, -45.0];
const LEANS_DEG: [f64; 7] = [0.0, 15.0, -15.0, 30.0, -30.0, 45.0, -45.0];

/// A tool pose: tcp position and orientation (world).
type Pose = (Vector3<f64>, UnitQuaternion<f64>);

/// Who does what, and how: the lifter (0 left, 1 right; the other pushes), the lifter's turn and the
/// pusher's lean (radians).
#[derive(Clone, Copy, Debug)]
struct Plan {
    lifter: usize,
    turn: f64,
    lean: f64,
}

/// What the expert reads: the laptop base's pose (its centre, and its frame, whose −y points to the front
/// edge the lifter pinches) at keyposes 0–5 (the plan, the push, the pre-grasp and the pinch). From the
/// pinch on it holds the grip and the pivot it fixed then and reads nothing of the laptop, so an estimator
/// may leave it unknown there.
#[derive(Clone, Debug, PartialEq)]
pub struct Inputs {
    pub laptop: Estimate<Isometry3<f64>>,
}

impl ExpertInputs for Inputs {
    fn fields(&self) -> Vec<Field> {
        // No symmetry counted: which end of the base is its front matters to the expert.
        vec![Field::new(
            "laptop",
            self.laptop.value(|pose| Value::Pose { pose, z_period: None }),
        )]
    }
}

/// The expert: PerAct2's push and pinch, one arm after the other, placed on the laptop as it lies.
pub struct PickLaptopExpert {
    /// Half extents of the base and the lid (from the MJCF).
    base_half: [f64; 3],
    lid_half: [f64; 3],
    /// The arms' bases (link0, left then right) where the model fixes them.
    bases: [Vector3<f64>; 2],
    /// The episode's plan, chosen at the first keypose.
    plan: Plan,
    /// Where the pusher started (its home), to go back to.
    pusher_home: Option<Pose>,
    /// The push's end (world), fixed when it starts.
    push_to: Option<Pose>,
    /// The pinch, fixed when the lifter closes, and the edge it tilts about.
    grip: Option<Pose>,
    pivot: Vector3<f64>,
    across: Vector3<f64>,
}

impl PickLaptopExpert {
    pub fn new(m: &ModelInfo) -> Result<PickLaptopExpert> {
        Ok(PickLaptopExpert {
            base_half: m.geom_size_of("base")?,
            lid_half: m.geom_size_of("lid")?,
            bases: [
                world_fixed_position(m, m.id(ObjKind::Body, "left_link0")?)?,
                world_fixed_position(m, m.id(ObjKind::Body, "right_link0")?)?,
            ],
            plan: Plan {
                lifter: 1,
                turn: 0.0,
                lean: 0.0,
            },
            pusher_home: None,
            push_to: None,
            grip: None,
            pivot: Vector3::zeros(),
            across: Vector3::x(),
        })
    }
}

struct PickLaptop {
    holder_joint: usize,
    laptop_joint: usize,
    lid_joint: usize,
    laptop_body: usize,
    lid_body: usize,
    /// Half extents of the base and the holder (from the MJCF).
    base_half: [f64; 3],
    holder_half: [f64; 3],
    /// The base's and the lid's geoms (what a pinch of the stacked edge touches).
    laptop_geoms: Vec<usize>,
    arms: [ArmIds; 2],
    expert: PickLaptopExpert,
    robot: Robot,
}

fn build(m: &ModelInfo, robot: &Robot) -> Result<Box<dyn Task>> {
    Ok(Box::new(PickLaptop {
        holder_joint: m.id(ObjKind::Joint, "holder_joint")?,
        laptop_joint: m.id(ObjKind::Joint, "laptop_joint")?,
        lid_joint: m.id(ObjKind::Joint, "lid_joint")?,
        laptop_body: m.id(ObjKind::Body, "laptop")?,
        lid_body: m.id(ObjKind::Body, "lid")?,
        base_half: m.geom_size_of("base")?,
        holder_half: m.geom_size_of("laptop_holder")?,
        laptop_geoms: vec![m.id(ObjKind::Geom, "base")?, m.id(ObjKind::Geom, "lid")?],
        arms: robot.arms.clone(),
        expert: PickLaptopExpert::new(m)?,
        robot: robot.clone(),
    }))
}

/// A turn about an axis.
fn about(axis: Vector3<f64>, angle: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Unit::new_normalize(axis), angle)
}

impl PickLaptop {
    /// The oracle's reading of the expert's inputs: the laptop base's pose.
    fn read(&self, s: &SimState) -> Inputs {
        let [w, x, y, z] = s.xquat[self.laptop_body];
        Inputs {
            laptop: Estimate::Known(Isometry3::from_parts(
                Translation3::from(Vector3::from(s.xpos[self.laptop_body])),
                UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
            )),
        }
    }
}

/// The laptop base's centre and rotation.
fn base_pose(laptop: &Isometry3<f64>) -> (Vector3<f64>, UnitQuaternion<f64>) {
    (laptop.translation.vector, laptop.rotation)
}

impl PickLaptopExpert {
    fn shoulder(&self, arm: usize) -> Vector3<f64> {
        self.bases[arm] + Vector3::z() * SHOULDER_HEIGHT
    }

    /// The pusher's tcp behind the rear edge (at the base's mid-height), pointing down leaned by `lean`
    /// about the push direction, the closed fingers opening along it (PerAct2's waypoint2).
    fn behind(&self, laptop: &Isometry3<f64>, lean: f64) -> Pose {
        let (c, r) = base_pose(laptop);
        let push = r * -Vector3::y();
        let tcp = c + r * Vector3::new(ACROSS, self.base_half[1] + FINGER_FACE + PUSH_GAP, 0.0);
        (tcp, tool_orientation(about(push, lean) * -Vector3::z(), push))
    }

    /// The lifter's pinch of the front edge as the laptop lies now, `back` out from it: approaching it
    /// horizontally (along the base's +y turned by `turn` about the vertical), fingers opening vertically, on
    /// the stack's mid-height.
    fn front_pinch(&self, laptop: &Isometry3<f64>, turn: f64, back: f64) -> Pose {
        let (c, r) = base_pose(laptop);
        let approach = about(Vector3::z(), turn) * (r * Vector3::y());
        // The stack runs from the base's bottom to the lid's top (a lid's thickness above the base's top):
        // its middle is half a lid above the base's centre.
        let edge = c + r * Vector3::new(ACROSS, -self.base_half[1] + GRIP_DEPTH, self.lid_half[2]);
        (edge - approach * back, tool_orientation(approach, Vector3::z()))
    }

    /// The rear bottom edge's point behind the pinch (the laptop tilts about it) and the edge's direction.
    fn pivot(&self, laptop: &Isometry3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        let (c, r) = base_pose(laptop);
        (
            c + r * Vector3::new(ACROSS, self.base_half[1] + PIVOT_BEHIND, -self.base_half[2]),
            r * Vector3::x(),
        )
    }

    /// The pinch `grip` tilted up about the rear edge by `steps` tilt steps.
    fn tilted(pivot: &Vector3<f64>, across: &Vector3<f64>, (g, gq): Pose, steps: u32) -> Pose {
        // Front up: a turn about −x of the laptop (its −y edge rises).
        let tilt = about(-across, (TILT_STEP * steps as f64).to_radians());
        (pivot + tilt * (g - pivot), tilt * gq)
    }

    /// The plan whose wrists stray least outside REACH_BAND over the key poses (the pusher behind the rear
    /// edge and at the push's end; the lifter above its pre-grasp, at it, at its pinch, at every tilt,
    /// lifted), the laptop as it
    /// lies now (before the push: the push moves it PUSH toward its front). PerAct2's sharing (the lifter is
    /// the arm the front faces: the right at yaw 0) and smaller angles first among equals.
    fn choose_plan(&self, laptop: &Isometry3<f64>) -> Plan {
        let (c, r) = base_pose(laptop);
        let front = r * -Vector3::y();
        let pushed = front * PUSH;
        let excess = |arm: usize, (tcp, q): Pose, far: f64| {
            let d = (tcp - (q * Vector3::z()) * WRIST_BEHIND_TCP - self.shoulder(arm)).norm();
            (REACH_BAND[0] - d).max(d - far).max(0.0)
        };
        let facing = |arm: usize| {
            let d = self.shoulder(arm) - c;
            front.dot(&Vector3::new(d.x, d.y, 0.0).normalize())
        };
        let natural = if facing(0) > facing(1) { 0 } else { 1 };
        let (pivot, across) = self.pivot(laptop);
        let mut best: Option<(f64, Plan)> = None;
        for lifter in [natural, 1 - natural] {
            let pusher = 1 - lifter;
            for lean in LEANS_DEG.map(f64::to_radians) {
                let (b, bq) = self.behind(laptop, lean);
                let push_cost = excess(pusher, (b, bq), PUSH_REACH).max(excess(
                    pusher,
                    (b + front * (PUSH_GAP + PUSH), bq),
                    PUSH_REACH,
                ));
                for turn in TURNS_DEG.map(f64::to_radians) {
                    let (g, gq) = self.front_pinch(laptop, turn, 0.0);
                    let grip = (g + pushed, gq);
                    let (pre, _) = self.front_pinch(laptop, turn, PRE_GRASP);
                    let (pre, above) = (
                        (pre + pushed, gq),
                        (pre + pushed + Vector3::z() * PRE_GRASP_ABOVE, gq),
                    );
                    let tilts = (1..=TILT_STEPS).map(|k| Self::tilted(&(pivot + pushed), &across, grip, k));
                    let up = Self::tilted(&(pivot + pushed), &across, grip, TILT_STEPS);
                    let lifted = (up.0 + Vector3::z() * LIFT, up.1);
                    let cost = [above, pre, grip, lifted]
                        .into_iter()
                        .chain(tilts)
                        .map(|p| excess(lifter, p, REACH_BAND[1]))
                        .fold(push_cost, f64::max);
                    if best.is_none_or(|(b, _)| cost < b - 1e-9) {
                        best = Some((cost, Plan { lifter, turn, lean }));
                    }
                }
            }
        }
        best.unwrap().1
    }
}

impl Task for PickLaptop {
    /// Three stages: the laptop pinched by a gripper (both fingers on it, closed: physical, since RLBench
    /// registers nothing graspable here and an attach volume would count the pusher's closed fingers, which
    /// point along the push, against the rear edge); then the laptop tilted up off the holder (its base's
    /// centre TILTED above its rest); then RLBench's success (the lid's centre at 1.0). Either arm may lift
    /// (the expert picks the lifter at its first keypose, after this is called). The push that makes the
    /// front edge pinchable is no stage of its own: no condition here says how far it overhangs, and a pinch
    /// is what the push is for. An edge that slips out during the tilt stands at the first stage, a laptop
    /// dropped on the lift at the second.
    fn stages(&self) -> Vec<Stage> {
        let pinched = |a: usize| {
            Box::new(GraspedBy {
                arm: self.arms[a].clone(),
                object_geoms: self.laptop_geoms.clone(),
            }) as Box<dyn Condition>
        };
        let rest = TABLE_TOP + 2.0 * self.holder_half[2] + self.base_half[2];
        vec![
            (
                "a gripper pinches the laptop",
                Box::new(Any(vec![pinched(0), pinched(1)])),
            ),
            (
                "the laptop tilted up off the holder",
                Box::new(LiftedAbove {
                    body: self.laptop_body,
                    z: rest + TILTED,
                }),
            ),
            (
                "the laptop lifted",
                Box::new(LiftedAbove {
                    body: self.lid_body,
                    z: SUCCESS_Z,
                }),
            ),
        ]
    }

    fn setup(
        &mut self,
        scene: &mut SceneWriter<'_>,
        rng: &mut ChaCha8Rng,
        _variation: u32,
    ) -> Result<Episode> {
        // The root's yaw spans a full turn: the workspace is shrunk by the box turned by it.
        let (root, angle) = place_root_turned(rng, BBOX_MIN, BBOX_MAX, MAX_YAW);
        let rot = yaw(angle);
        let on_table =
            |o: [f64; 2], z: f64| Vector3::new(root.x, root.y, z) + rot * Vector3::new(o[0], o[1], 0.0);
        let holder_z = TABLE_TOP + self.holder_half[2];
        scene.place_free(self.holder_joint, on_table(HOLDER_OFFSET, holder_z), &rot)?;
        scene.place_free(
            self.laptop_joint,
            on_table(BASE_OFFSET, holder_z + self.holder_half[2] + self.base_half[2]),
            &rot,
        )?;
        scene.set_joint(self.lid_joint, LID_CLOSED)?;
        self.expert.reset();
        Ok(Episode {
            variation: 0,
            instruction: "pick up the laptop".into(),
            success: Box::new(LiftedAbove {
                body: self.lid_body,
                z: SUCCESS_Z,
            }),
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

impl Expert for PickLaptopExpert {
    type Inputs = Inputs;

    /// The start of an episode: the pusher's home, the push's end and the grip are the episode's (the plan
    /// is chosen at its first keypose).
    fn reset(&mut self) {
        self.pusher_home = None;
        self.push_to = None;
        self.grip = None;
    }

    /// PerAct2's demonstration, the two arms one after the other: (0) the pusher, closed, over the rear
    /// edge; (1) down behind it; (2) it pushes the laptop toward its front; (3) it rises off the laptop while
    /// the lifter comes above its pre-grasp; (4) the pusher goes back home, the lifter down to its pre-grasp
    /// in front of the front edge; (5) the lifter goes in to the pushed edge and closes; (6–10) it tilts the
    /// laptop up about its rear edge to 75°; (11) it lifts. Each pose is placed on the laptop as it lies
    /// when the keypose starts (the push's end and the tilt once they begin).
    fn keypose(&mut self, inputs: &Inputs, arms: &Arms, step: u32) -> Result<Option<Action>, Unknown> {
        if step == 0 {
            self.plan = self.choose_plan(inputs.laptop.need("the laptop")?);
        }
        let Plan { lifter, turn, lean } = self.plan;
        let pusher = 1 - lifter;
        let tip = |arm: usize| (arms.tips[arm].translation.vector, arms.tips[arm].rotation);
        let (pusher_tip, pusher_now) = tip(pusher);
        let (lifter_tip, lifter_now) = tip(lifter);
        if step == 0 {
            self.pusher_home = Some((pusher_tip, pusher_now));
        }
        let kp = |(p, q): Pose, open: bool| keypose(p, &q, open);
        let stay = |p: Vector3<f64>, q: UnitQuaternion<f64>, open: bool| keypose(p, &q, open);
        let (push_kp, lift_kp): (ArmKeypose, ArmKeypose) = match step {
            // Keyposes 0–5 are placed on the laptop as it lies now.
            0..=5 => {
                let laptop = inputs.laptop.need("the laptop")?;
                let (b, bq) = self.behind(laptop, lean);
                let bq = nearest_half_turn(&bq, &pusher_now);
                let (_, r) = base_pose(laptop);
                let front = r * -Vector3::y();
                if step == 2 {
                    self.push_to = Some((b + front * (PUSH_GAP + PUSH), bq));
                }
                let near = |(p, q): Pose| (p, nearest_half_turn(&q, &lifter_now));
                let (pre, pre_q) = near(self.front_pinch(laptop, turn, PRE_GRASP));
                if step == 5 {
                    self.grip = Some(near(self.front_pinch(laptop, turn, 0.0)));
                    (self.pivot, self.across) = self.pivot(laptop);
                }
                match (step, self.push_to, self.pusher_home, self.grip) {
                    (0, ..) => (
                        kp((b + Vector3::z() * PUSH_ABOVE, bq), false),
                        stay(lifter_tip, lifter_now, true),
                    ),
                    (1, ..) => (kp((b, bq), false), stay(lifter_tip, lifter_now, true)),
                    (2, Some(push_to), ..) => (kp(push_to, false), stay(lifter_tip, lifter_now, true)),
                    (3, ..) => (
                        stay(pusher_tip + Vector3::z() * PUSHER_RISE, pusher_now, false),
                        kp((pre + Vector3::z() * PRE_GRASP_ABOVE, pre_q), true),
                    ),
                    (4, _, Some(home), _) => (kp(home, false), kp((pre, pre_q), true)),
                    (5, .., Some(grip)) => (stay(pusher_tip, pusher_now, false), kp(grip, false)),
                    _ => return Ok(None),
                }
            }
            6..=11 => {
                let Some(grip) = self.grip else {
                    return Ok(None);
                };
                if step <= 10 {
                    (
                        stay(pusher_tip, pusher_now, false),
                        kp(Self::tilted(&self.pivot, &self.across, grip, step - 5), false),
                    )
                } else {
                    let (p, q) = Self::tilted(&self.pivot, &self.across, grip, TILT_STEPS);
                    (
                        stay(pusher_tip, pusher_now, false),
                        kp((p + Vector3::z() * LIFT, q), false),
                    )
                }
            }
            _ => return Ok(None),
        };
        let action = if lifter == 1 {
            Action {
                left: push_kp,
                right: lift_kp,
            }
        } else {
            Action {
                left: lift_kp,
                right: push_kp,
            }
        };
        Ok(Some(action))
    }
}
