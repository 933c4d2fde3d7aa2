//! PerAct2 `bimanual_push_box` (PB): a heavy box pushed along the task's +y by both grippers, side by side,
//! until it covers the red target area's centre.

use crate::conditions::{body_geoms, gripper_geoms, All, Condition, Detected, TouchedBy};
use crate::expert::{oracle_keypose, Arms, Expert, ExpertInputs, Field, Unknown, Value};
use crate::geometry::{keypose, place_root, tool_orientation, yaw, TABLE_TOP};
use crate::{Episode, Stage, Task, TaskSpec};
use anyhow::Result;
use contract::Action;
use nalgebra::{UnitQuaternion, Vector3};
use rand_chacha::ChaCha8Rng;
use robot::Robot;
use scenes::{ModelInfo, ObjKind, SceneWriter, SimState};

pub const SPEC: TaskSpec = TaskSpec {
    name: "push_box",
    abbr: "PB",
    scene: "push_box.xml",
    variations: 1,
    graspables: &["box"],
    build,
};

/// Box and target centres relative to the task root ([TTM]).
const BOX_OFFSET: [f64; 2] = [-0.008, -0.22];
const TARGET_OFFSET: [f64; 2] = [0.013, 0.296];
/// The task's model bounding box in the root frame (x, y), from PerAct2's model (RLBench's
/// `rlbench/task_ttms/bimanual_push_box.ttm`;
/// scenes/mjcf/README.md, "Decoded model facts").
const BBOX_MIN: [f64; 2] = [-0.20, -0.40];
const BBOX_MAX: [f64; 2] = [0.18, 0.40];
const MAX_YAW: f64 = 10.0 * std::f64::consts::PI / 180.0;
/// Where along the box's long side each arm pushes, in the task frame relative to the box centre: PerAct2's
/// (waypoints 0–3: task x +0.13 for the right, −0.15 for the left). The two hands, 0.20 m long along the
/// box's side (their fingers open along it), then stand 8 cm apart; any closer they collide.
const RIGHT_PUSH_X: f64 = 0.13;
const LEFT_PUSH_X: f64 = -0.15;
/// Tool centre height above the table while pushing: the fingertips (1 cm beyond the tcp) clear the
/// table by 2 cm and the hand, 4.5 cm above the tcp, meets the box face below its top edge.
const PUSH_Z: f64 = 0.03;
/// How far ahead of the tcp the hand's front face is, along the push (the hand body's half depth): the
/// hand, not the fingers, meets the box.
const HAND_HALF_DEPTH: f64 = 0.0315;
/// Clearance behind the box face before the push, and the height of the approach above the box.
const APPROACH_GAP: f64 = 0.04;
const APPROACH_Z: f64 = 0.22;
/// The push is split into short keyposes: the executor moves in joint space, so a long move would let the
/// hand drift off its straight line (into the table or over the box); each one is re-aimed at the box's
/// current pose.
const PUSH_STEP: f64 = 0.12;
/// The hand's target lies this far inside the box face, so that the servos press rather than just touch.
const PRESS: f64 = 0.005;
/// Remaining push (metres) below which the expert stops.
const DONE_TOL: f64 = 0.01;
/// Push keyposes at most (0.52 m of push in PUSH_STEP pieces leaves room for slip).
const MAX_PUSHES: u32 = 8;

/// What the expert reads: the box's centre, the target marker's, and the task frame's yaw (the push runs
/// along its y axis).
#[derive(Clone, Debug, PartialEq)]
pub struct Inputs {
    pub box_centre: Vector3<f64>,
    pub target: Vector3<f64>,
    pub task_yaw: UnitQuaternion<f64>,
}

impl ExpertInputs for Inputs {
    fn fields(&self) -> Vec<Field> {
        vec![
            Field::new("box", Value::Point(self.box_centre)),
            Field::new("target", Value::Horizontal(self.target)),
            Field::new(
                "push axis",
                Value::Direction {
                    dir: self.task_yaw * Vector3::y(),
                    signless: false,
                },
            ),
        ]
    }
}

/// The expert: both hands behind the box's long side, pushing it in short re-aimed steps.
pub struct PushBoxExpert {
    /// The box's half extents (from the MJCF).
    box_half: [f64; 3],
}

impl PushBoxExpert {
    pub fn new(m: &ModelInfo) -> Result<PushBoxExpert> {
        Ok(PushBoxExpert {
            box_half: m.geom_size_of("box")?,
        })
    }
}

struct PushBox {
    box_body: usize,
    box_geom: usize,
    /// RLBench's success sensor at the target's centre (a geom of the target body).
    sensor: usize,
    box_joint: usize,
    target_body: usize,
    target_joint: usize,
    /// Half extents of the box and the target marker (from the MJCF; the marker lies on the table).
    box_half: [f64; 3],
    target_half: [f64; 3],
    /// The task root's yaw rotation: the push runs along its y axis.
    root_rot: UnitQuaternion<f64>,
    /// Geoms of the two grippers (left, right) and of the box, for the staged score.
    grippers: [Vec<usize>; 2],
    box_geoms: Vec<usize>,
    expert: PushBoxExpert,
    robot: Robot,
}

fn build(m: &ModelInfo, robot: &Robot) -> Result<Box<dyn Task>> {
    let box_body = m.id(ObjKind::Body, "box")?;
    Ok(Box::new(PushBox {
        grippers: robot.arms.each_ref().map(|a| gripper_geoms(m, a)),
        box_geoms: body_geoms(m, box_body),
        box_body: m.id(ObjKind::Body, "box")?,
        box_geom: m.id(ObjKind::Geom, "box")?,
        sensor: m.id(ObjKind::Geom, "success0")?,
        box_joint: m.id(ObjKind::Joint, "box_joint")?,
        target_body: m.id(ObjKind::Body, "target")?,
        target_joint: m.id(ObjKind::Joint, "target_joint")?,
        box_half: m.geom_size_of("box")?,
        target_half: m.geom_size_of("target")?,
        root_rot: UnitQuaternion::identity(),
        expert: PushBoxExpert::new(m)?,
        robot: robot.clone(),
    }))
}

impl PushBox {
    /// The oracle's reading of the expert's inputs.
    fn read(&self, state: &SimState) -> Inputs {
        Inputs {
            box_centre: Vector3::from(state.xpos[self.box_body]),
            target: Vector3::from(state.xpos[self.target_body]),
            task_yaw: self.root_rot,
        }
    }
}

impl Task for PushBox {
    fn setup(
        &mut self,
        scene: &mut SceneWriter<'_>,
        rng: &mut ChaCha8Rng,
        _variation: u32,
    ) -> Result<Episode> {
        let (root, a) = place_root(rng, BBOX_MIN, BBOX_MAX, MAX_YAW);
        self.root_rot = yaw(a);
        // Offsets in the root's frame; heights above the table top, where the box and the marker rest.
        let at = |off: [f64; 2], z: f64| {
            Vector3::new(root.x, root.y, TABLE_TOP + z) + self.root_rot * Vector3::new(off[0], off[1], 0.0)
        };
        scene.place_free(self.box_joint, at(BOX_OFFSET, self.box_half[2]), &self.root_rot)?;
        scene.place_free(
            self.target_joint,
            at(TARGET_OFFSET, self.target_half[2]),
            &self.root_rot,
        )?;
        // RLBench's DetectedCondition(cube, success0): any part of the box over the target's centre square.
        let success = Detected::new(vec![self.box_geom], self.sensor);
        Ok(Episode {
            variation: 0,
            instruction: "push the box to the red area".into(),
            success: Box::new(success),
        })
    }

    /// Two stages: both grippers against the box, then RLBench's success (the box over the target).
    fn stages(&self) -> Vec<Stage> {
        let touch = |a: usize| {
            Box::new(TouchedBy {
                gripper_geoms: self.grippers[a].clone(),
                object_geoms: self.box_geoms.clone(),
            }) as Box<dyn Condition>
        };
        vec![
            (
                "both grippers push the box",
                Box::new(All(vec![touch(0), touch(1)])),
            ),
            (
                "the box covers the target",
                Box::new(Detected::new(vec![self.box_geom], self.sensor)),
            ),
        ]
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

impl Expert for PushBoxExpert {
    type Inputs = Inputs;
    fn keypose(&mut self, inputs: &Inputs, _arms: &Arms, step: u32) -> Result<Option<Action>, Unknown> {
        let (box_pos, target, root_rot) = (inputs.box_centre, inputs.target, inputs.task_yaw);
        let push_axis = root_rot * Vector3::y();
        let remaining = (target - box_pos).dot(&push_axis);
        // Where the box should be after this keypose: the approach poses sit behind the box as it is, each
        // push moves it one step on toward the target.
        let advance = match step {
            0 | 1 => -APPROACH_GAP - PRESS,
            _ if step - 2 < MAX_PUSHES && remaining > DONE_TOL => remaining.min(PUSH_STEP),
            _ => return Ok(None),
        };
        let z = if step == 0 { APPROACH_Z } else { PUSH_Z };
        // The hands are placed in the task frame around the box's goal for this keypose, so a box that
        // yawed during a push is turned back square by the arm that lags.
        let goal = box_pos + push_axis * advance;
        let behind = -(self.box_half[1] + HAND_HALF_DEPTH - PRESS);
        let hand = |x: f64| {
            let mut p = goal + root_rot * Vector3::new(x, behind, 0.0);
            p.z = TABLE_TOP + z;
            p
        };
        // Pointing down, fingers opening along the box's long side.
        let rot = tool_orientation(-Vector3::z(), root_rot * Vector3::x());
        Ok(Some(Action {
            right: keypose(hand(RIGHT_PUSH_X), &rot, true),
            left: keypose(hand(LEFT_PUSH_X), &rot, true),
        }))
    }
}
