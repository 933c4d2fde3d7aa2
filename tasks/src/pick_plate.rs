//! PerAct2 `bimanual_pick_plate` (PP): a plate lying flat cannot be grasped, so the left gripper presses
//! its rim down on the left arm's side (−x), the plate pivots about its foot and the opposite rim rises;
//! the right gripper, from its own side (+x), takes the raised rim and lifts the plate until its centre is
//! at world z ≥ 1.0.

use crate::conditions::{body_geoms, gripper_geoms, held_by, Condition, LiftedAbove, TouchedBy};
use crate::expert::{oracle_keypose, Arms, Estimate, Expert, ExpertInputs, Field, Unknown, Value};
use crate::geometry::{keypose, nearest_half_turn, place_root, tool_orientation, TABLE_TOP};
use crate::{Episode, Stage, Task, TaskSpec};
use anyhow::Result;
use contract::Action;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rand_chacha::ChaCha8Rng;
use robot::{ArmIds, Robot};
use scenes::{ModelInfo, ObjKind, SceneWriter, SimState};

pub const SPEC: TaskSpec = TaskSpec {
    name: "pick_plate",
    abbr: "PP",
    scene: "pick_plate.xml",
    variations: 1,
    graspables: &["plate"],
    build,
};

/// Plate centre relative to the task root ([TTM]); the plate's origin is this high above its bottom.
const PLATE_OFFSET: [f64; 2] = [-0.03, -0.31];
pub const ORIGIN_HEIGHT: f64 = 0.008;
const SUCCESS_Z: f64 = 1.0;
/// The task's model bounding box in the root frame (x, y), from PerAct2's model (RLBench's
/// `rlbench/task_ttms/bimanual_pick_plate.ttm`;
/// scenes/mjcf/README.md, "Decoded model facts").
const BBOX_MIN: [f64; 2] = [-0.19, -0.38];
const BBOX_MAX: [f64; 2] = [0.13, 0.13];
/// The rim (see pick_plate.xml): its mid-surface rises at RIM_SLOPE from the foot to the edge at radius
/// RIM_EDGE, where it is RIM_EDGE_Z above the plate's origin; it is 3 mm thick.
const RIM_SLOPE: f64 = 0.4241; // 24.3°
const RIM_EDGE: f64 = 0.075;
const RIM_EDGE_Z: f64 = 0.0085;
const RIM_HALF_THICKNESS: f64 = 0.0015;
/// The foot is a regular octagon (four crossed boxes) with its faces FOOT_EDGE from the centre at multiples
/// of 45°: pressed at a face's azimuth, the plate pivots about that face.
const FOOT_EDGE: f64 = 0.046;
/// The azimuth (about the plate's axis, from its +x) of the rim that is raised and grasped; the left presses
/// the opposite rim, at RAISED + 180°. PerAct2 raises the +x rim (0°: waypoint0/2 press at −x, the right
/// approaches along −x); with the right arm facing it from +x, that straight-on approach folds the right
/// wrist over its own base for plates in front of it (x ≥ 0.3 near the base's y: on a grid over the
/// placements, the grasp or its pre-grasp 4 cm back had no IK solution at about a sixth of the points).
/// Raising the rim one foot face round, at −45°, makes the right approach the plate
/// obliquely (along −x and +y) and the left press at 135°, on the side that faces the left base; every
/// placement is then in reach.
pub const RAISED: f64 = -std::f64::consts::FRAC_PI_4;
/// Where the left gripper presses: on the rim at this radius (PerAct2's waypoint2: 0.067).
const PRESS_RADIUS: f64 = 0.062;
/// How far the closed fingertips reach beyond the tool centre point along the approach: RLBench's tip frame
/// sits 0.2169 m out along joint 7's axis, the pads' tips 0.2204 (hand 0.107, finger 0.0584, pad tip 0.055;
/// bimanual_panda.xml).
const FINGERTIP: f64 = 0.0035;
/// The pads span 2.1 cm along the approach, from FINGERTIP ahead of the tool centre point to PAD_BACK behind
/// it.
const PAD_BACK: f64 = 0.0175;
/// Left fingertips: first this far above the rim, then pressed down to this height above the table: the
/// rim's 3 mm top when its underside lies on the table (a tilt equal to the rim's slope). PerAct2's press
/// (waypoint2) leaves its fingertips about 3 mm above the table too.
const PRESS_HOVER: f64 = 0.04;
const PRESS_DOWN_Z: f64 = 0.003;
/// Right gripper: the tcp sits this far in from the rim's edge along the rim, so the pads lie wholly on the
/// rim (from 1.5 mm to 2.25 cm in from the edge of a rim 3.4 cm long); it comes in along the rim from these
/// distances back.
const GRASP_DEPTH: f64 = PAD_BACK + 0.0015;
const PRE_GRASP_FAR: f64 = 0.08;
const PRE_GRASP_NEAR: f64 = 0.04;
/// Where the right hand carries the plate, relative to the grasp: 0.34 m up, and 0.07 m back toward its own
/// base (+x), as PerAct2's lift does (waypoint4 to waypoint5: +0.07 x, +0.13 y, +0.39 z). On the way the
/// hand pitches about the rim's tangent until it points straight down: the plate then hangs from its rim
/// tilted about 66° instead of 23°, which brings its centre of mass within about 2 cm of the grip
/// horizontally (from 5) and so cuts the torque that would peel the thin rim out of the pads by more than
/// half (the pads squeeze a 3 mm rim with only ~7 N each: the gripper servo saturates at 1 cm of closing
/// error); the plate's centre ends near z 1.08, 0.08 m above the success height.
const LIFT: [f64; 3] = [0.07, 0.0, 0.34];
/// The left hand withdraws from the pressed rim straight up, above the path the plate takes as the right
/// hand lifts it toward +x (the plate's near edge stays about 6 cm clear of it).
const LEFT_RETREAT: [f64; 3] = [0.0, 0.0, 0.15];
/// A tilt (rad, about 3°) below which the plate counts as lying flat.
const MIN_TILT: f64 = 0.05;

/// The plate looks the same turned by an eighth of a turn about its axis (the foot's octagon; the rim's 24
/// boxes repeat every 15°): the rim azimuths the expert aims at refer to any of the eight frames alike.
pub const PLATE_SYMMETRY: f64 = std::f64::consts::FRAC_PI_4;

/// What the expert reads: the plate's pose (centre and orientation, up to its eighth-turn symmetry), at
/// keyposes 0–2 only: the press is aimed at the plate lying flat (0, 1), the grasp at the plate as it
/// tilted (2); the later keyposes hold the grasp fixed then, so an estimator may leave it unknown there.
#[derive(Clone, Debug, PartialEq)]
pub struct Inputs {
    pub plate: Estimate<Isometry3<f64>>,
}

impl ExpertInputs for Inputs {
    fn fields(&self) -> Vec<Field> {
        vec![Field::new(
            "plate",
            self.plate.value(|pose| Value::Pose {
                pose,
                z_period: Some(PLATE_SYMMETRY),
            }),
        )]
    }
}

/// The expert: the left presses one rim down, the right takes the raised rim and lifts. It remembers, per
/// episode, where the press was aimed and the grasp it made.
pub struct PickPlateExpert {
    /// Where the left fingertips press (world) and the rim's tangent there, fixed once the press starts
    /// (step 1).
    press_at: Vector3<f64>,
    press_tangent: Vector3<f64>,
    /// The right tcp's grasp pose, fixed when the grasp is made.
    grasp: (Vector3<f64>, UnitQuaternion<f64>),
}

impl PickPlateExpert {
    pub fn new(_m: &ModelInfo) -> Result<PickPlateExpert> {
        Ok(PickPlateExpert {
            press_at: Vector3::zeros(),
            press_tangent: Vector3::y(),
            grasp: (Vector3::zeros(), UnitQuaternion::identity()),
        })
    }
}

struct PickPlate {
    plate_body: usize,
    plate_joint: usize,
    /// The two arms (left, right), for the staged score.
    arms: [ArmIds; 2],
    /// Geoms of the left gripper and of the plate, for the staged score.
    left_gripper: Vec<usize>,
    plate_geoms: Vec<usize>,
    expert: PickPlateExpert,
    robot: Robot,
}

fn build(m: &ModelInfo, robot: &Robot) -> Result<Box<dyn Task>> {
    let plate_body = m.id(ObjKind::Body, "plate")?;
    Ok(Box::new(PickPlate {
        left_gripper: gripper_geoms(m, &robot.arms[0]),
        plate_geoms: body_geoms(m, plate_body),
        plate_body,
        plate_joint: m.id(ObjKind::Joint, "plate_joint")?,
        arms: robot.arms.clone(),
        expert: PickPlateExpert::new(m)?,
        robot: robot.clone(),
    }))
}

impl PickPlate {
    /// The oracle's reading of the expert's inputs: the plate's pose, at every step.
    fn read(&self, state: &SimState) -> Inputs {
        let [w, x, y, z] = state.xquat[self.plate_body];
        Inputs {
            plate: Estimate::Known(Isometry3::from_parts(
                Translation3::from(Vector3::from(state.xpos[self.plate_body])),
                UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
            )),
        }
    }
}

/// The right grasp on the rim at angle `theta` about the plate's axis from its +x, for a plate at `pos` with
/// orientation `rot`: the tcp on the rim's mid-surface GRASP_DEPTH in from the edge, approaching inward
/// along the rim, fingers opening across it (so the squeeze is normal to the rim, whatever the tilt).
fn rim_grasp(
    pos: Vector3<f64>,
    rot: &UnitQuaternion<f64>,
    theta: f64,
) -> (Vector3<f64>, UnitQuaternion<f64>) {
    let rot = rim_frame(rot, theta);
    let along = rot * Vector3::new(1.0, 0.0, RIM_SLOPE.tan()).normalize();
    let normal = rot * Vector3::new(-RIM_SLOPE.sin(), 0.0, RIM_SLOPE.cos());
    let edge = pos + rot * Vector3::new(RIM_EDGE, 0.0, RIM_EDGE_Z);
    (edge - along * GRASP_DEPTH, tool_orientation(-along, normal))
}

/// The angle about the plate's axis (from its +x) of its highest rim point: where the plate, pressed down
/// on one side, has risen most. The press may turn the plate a little about the vertical as it tilts, so
/// the raised rim is found from the plate's pose, not assumed at RAISED. Untilted (below MIN_TILT), RAISED.
fn uphill(rot: &UnitQuaternion<f64>) -> f64 {
    let axis = rot * Vector3::z();
    let up = rot.inverse() * Vector3::new(-axis.x, -axis.y, 0.0);
    if axis.z.acos() < MIN_TILT {
        RAISED
    } else {
        up.y.atan2(up.x)
    }
}

/// The plate's frame turned about its axis so that x points at the rim at azimuth `theta`.
fn rim_frame(rot: &UnitQuaternion<f64>, theta: f64) -> UnitQuaternion<f64> {
    rot * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), theta)
}

/// The plate at `pos`, `rot` (lying flat) as it will be once pressed opposite the rim at `theta`: pivoted
/// about the foot's face there until the pressed rim's underside lies on the table (a tilt equal to the
/// rim's slope), raising the rim at `theta`.
pub fn tilted(
    pos: Vector3<f64>,
    rot: &UnitQuaternion<f64>,
    theta: f64,
) -> (Vector3<f64>, UnitQuaternion<f64>) {
    let f = rim_frame(rot, theta);
    let tilt = f * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -RIM_SLOPE) * f.inverse();
    let pivot = pos + f * Vector3::new(-FOOT_EDGE, 0.0, -ORIGIN_HEIGHT);
    (pivot + tilt * (pos - pivot), tilt * rot)
}

impl Task for PickPlate {
    /// Three stages (as the MV-Actor paper stages its real-robot lift_plate): the left presses the plate's
    /// rim, the right takes the raised rim (inside its attach volume), the plate lifted (the success
    /// condition).
    fn stages(&self) -> Vec<Stage> {
        let press = TouchedBy {
            gripper_geoms: self.left_gripper.clone(),
            object_geoms: self.plate_geoms.clone(),
        };
        vec![
            ("the left presses the rim", Box::new(press) as Box<dyn Condition>),
            (
                "the right holds the raised rim",
                Box::new(held_by(&self.arms[1], self.plate_geoms.clone())),
            ),
            (
                "the plate lifted",
                Box::new(LiftedAbove {
                    body: self.plate_body,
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
        // PerAct2 places this task's root without rotation.
        let (root, _) = place_root(rng, BBOX_MIN, BBOX_MAX, 0.0);
        // The plate rests on its foot on the table top (the root sits 2 mm above it).
        let pos = Vector3::new(
            root.x + PLATE_OFFSET[0],
            root.y + PLATE_OFFSET[1],
            TABLE_TOP + ORIGIN_HEIGHT,
        );
        scene.place_free(self.plate_joint, pos, &UnitQuaternion::identity())?;
        self.expert.reset();
        Ok(Episode {
            variation: 0,
            instruction: "pick up the plate".into(),
            success: Box::new(LiftedAbove {
                body: self.plate_body,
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

impl Expert for PickPlateExpert {
    type Inputs = Inputs;
    fn reset(&mut self) {
        self.press_at = Vector3::zeros();
        self.press_tangent = Vector3::y();
        self.grasp = (Vector3::zeros(), UnitQuaternion::identity());
    }

    /// PerAct2's four zipped steps, the last split in two: (0) left above the rim it presses, closing, right
    /// back along its approach from where the raised rim will be; (1) left presses the rim down, right
    /// closer; (2) right takes the raised rim and closes, left holds; (3) left withdraws up while the right
    /// holds the rim; (4) right lifts, pitching to point down. Withdrawing first keeps the left hand out of
    /// the plate's path as it is lifted.
    fn keypose(&mut self, inputs: &Inputs, arms: &Arms, step: u32) -> Result<Option<Action>, Unknown> {
        // The plate as it lies now, which keyposes 0–2 read (the later ones hold the grasp made at 2).
        let plate = || {
            inputs
                .plate
                .need("the plate's pose")
                .map(|p| (p.translation.vector, p.rotation))
        };
        // The pressed rim, opposite the rim to raise: its top at PRESS_RADIUS, aimed at the plate where it
        // lies until the press starts, then held there while the plate tilts.
        if step <= 1 {
            let (pos, rot) = plate()?;
            let press_frame = rim_frame(&rot, RAISED + std::f64::consts::PI);
            let rim_top = RIM_EDGE_Z - (RIM_EDGE - PRESS_RADIUS) * RIM_SLOPE.tan()
                + RIM_HALF_THICKNESS / RIM_SLOPE.cos();
            self.press_at = pos + press_frame * Vector3::new(PRESS_RADIUS, 0.0, rim_top);
            self.press_tangent = press_frame * Vector3::y();
        }
        // Left pointing down with the fingers opening along the rim's tangent (PerAct2's waypoint0 and 2 open
        // along y, tangent to the −x rim): the hand's long side then lies along the rim instead of reaching
        // over the plate toward the right hand.
        let down = nearest_half_turn(
            &tool_orientation(-Vector3::z(), self.press_tangent),
            &arms.tips[0].rotation,
        );
        let left =
            |fingertips: Vector3<f64>| keypose(fingertips + Vector3::new(0.0, 0.0, FINGERTIP), &down, false);
        // The right hand keeps the half turn of its grasp nearest its present orientation, so that no keypose
        // rolls the wrist that holds the rim.
        let right_now = arms.tips[1].rotation;
        let pressed = Vector3::new(self.press_at.x, self.press_at.y, TABLE_TOP + PRESS_DOWN_Z);
        // Before the press the right hand lines up with where the raised rim will be.
        let pre_grasp = |back: f64| -> Result<_, Unknown> {
            let (pos, rot) = plate()?;
            let (p, r) = tilted(pos, &rot, RAISED);
            let (g, gr) = rim_grasp(p, &r, RAISED);
            Ok(keypose(
                g + gr * Vector3::new(0.0, 0.0, -back),
                &nearest_half_turn(&gr, &right_now),
                true,
            ))
        };
        let (left, right) = match step {
            0 => (
                left(self.press_at + Vector3::new(0.0, 0.0, PRESS_HOVER)),
                pre_grasp(PRE_GRASP_FAR)?,
            ),
            1 => (left(pressed), pre_grasp(PRE_GRASP_NEAR)?),
            2 => {
                // The grasp follows the plate as it actually tilted.
                let (pos, rot) = plate()?;
                let (g, gr) = rim_grasp(pos, &rot, uphill(&rot));
                self.grasp = (g, nearest_half_turn(&gr, &right_now));
                (left(pressed), keypose(self.grasp.0, &self.grasp.1, false))
            }
            3 => (
                left(pressed + Vector3::from(LEFT_RETREAT)),
                keypose(self.grasp.0, &self.grasp.1, false),
            ),
            4 => {
                let (g, gr) = self.grasp;
                let down = UnitQuaternion::rotation_between(&(gr * Vector3::z()), &-Vector3::z())
                    .unwrap_or_else(UnitQuaternion::identity)
                    * gr;
                (
                    left(pressed + Vector3::from(LEFT_RETREAT)),
                    keypose(
                        g + Vector3::from(LIFT),
                        &nearest_half_turn(&down, &right_now),
                        false,
                    ),
                )
            }
            _ => return Ok(None),
        };
        Ok(Some(Action { left, right }))
    }
}
