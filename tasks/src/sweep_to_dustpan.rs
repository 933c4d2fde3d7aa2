//! PerAct2 `bimanual_sweep_to_dustpan` (SW): a broom leans on its holder; five 1 cm dirt pieces lie on
//! the table in `dirt_boundary`; a dustpan (visual, as in PerAct2) stands at the task's −y end with the
//! success sensor on it. Success: all five pieces overlap the sensor (RLBench's five DetectedConditions).
//! A static workspace: only the dirt is placed. Expert (PerAct2's demonstration, from these arms' sides):
//! the left grasps the broom by its stick, carries it over behind the dirt and sweeps it along −y into
//! the dustpan's box; the right grasps the dustpan's handle and holds it.

use crate::conditions::{held_by, All, Any, Condition, Detected};
use crate::expert::{oracle_keypose, Arms, Estimate, Expert, ExpertInputs, Field, Unknown, Value};
use crate::geometry::{
    choose_instruction, keypose, nearest_half_turn, tool_orientation, uniform, yaw, TABLE_TOP,
};
use crate::{Episode, Stage, Task, TaskSpec};
use anyhow::{bail, Result};
use contract::Action;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector2, Vector3};
use rand_chacha::ChaCha8Rng;
use robot::{ArmIds, Robot};
use scenes::{ModelInfo, ObjKind, SceneWriter, SimState};
use std::f64::consts::PI;

pub const SPEC: TaskSpec = TaskSpec {
    name: "sweep_to_dustpan",
    abbr: "SW",
    scene: "sweep_to_dustpan.xml",
    variations: 1,
    graspables: &["broom", "dustpan"],
    build,
};

pub const INSTRUCTIONS: [&str; 7] = [
    "sweep dirt to dustpan",
    "sweep the dirt up",
    "use the broom to brush the dirt into the dustpan",
    "clean up the dirt",
    "pick up the brush and clean up the table",
    "grasping the broom by its handle, clear way the dirt from the table",
    "leave the table clean",
];

pub const DIRT: usize = 5;
/// The task root (static).
const ROOT: [f64; 2] = [0.25, 0.0];
/// `dirt_boundary` [TTM]: a 0.1935 × 0.2712 m plane at root (0, −0.05).
pub const DIRT_BOUNDARY: ([f64; 2], [f64; 2]) = ([0.0, -0.05], [0.09675, 0.1356]);
/// Dirt centres at least this far apart [CHOICE: RLBench samples with `ignore_collisions=True`, so its
/// cubes may start inside each other and fly apart; here no two 1 cm cubes overlap at any yaw (√2 cm
/// diagonal) and none starts under the broom's head].
const DIRT_MIN_DISTANCE: f64 = 0.015;
const HEAD_CLEARANCE: f64 = 0.005;
const MAX_SAMPLES: usize = 1000;
/// The dirt lies on the table (its resting height in this scene, 0.1 mm into the table).
const DIRT_REST_SINK: f64 = 0.0001;

/// Expert geometry. The left pinches the stick at PerAct2's grasp height (root z 0.325, world 1.077) as
/// PerAct2 does (`stick_grasp`); the right
/// pinches the dustpan's handle at the same height approaching from its side (−x). Pre-grasps stand
/// `STANDOFF` back along the approach.
const GRASP_Z: f64 = TABLE_TOP + 0.002 + 0.325;
const STANDOFF: f64 = 0.10;
const GRASP_PITCH: f64 = 20.0;
/// PerAct2's pre-grasp for the stick (waypoint0) is 0.083 m toward −y of the grasp, at the same height:
/// the open fingers slide over the stick sideways.
const STICK_STANDOFF: f64 = 0.083;
/// The broom is lifted so its head clears the dirt (1 cm) on the way to the sweep's start, and sweeps
/// with its head this far above the table (under the dirt's 1 cm, over the joint-space path's bow).
const CARRY_CLEARANCE: f64 = 0.03;
/// The lift also takes the broom this far toward −y, off the holder's edge that its stick leans on, before
/// it is carried along x (sliding the stick along the edge would turn it in the grip).
const OFF_HOLDER: f64 = 0.05;
const SWEEP_CLEARANCE: f64 = 0.004;
/// The sweep: the head centred on PerAct2's sweep line (root x −0.02: waypoints 2–4), starting behind
/// the dirt, its front face ending `SWEEP_END` (root y) deep in the sensor box (y −0.375..−0.225), in
/// pieces of at most `SWEEP_STEP` (each re-aimed from the broom as it is held now).
const SWEEP_X: f64 = -0.02;
const SWEEP_START_MARGIN: f64 = 0.012;
const SWEEP_END: f64 = -0.31;
const SWEEP_STEP: f64 = 0.08;
const MAX_SWEEPS: u32 = 8;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    PreGrasp,
    Grasp,
    Close,
    Lift,
    Carry,
    Behind,
    Lower,
    Sweep,
    Done,
}

/// What the expert reads: the broom's pose and its head's centre (the grasp on the stick, the carry and
/// the sweep), the dustpan's pose (the grasp on its handle) and where the dirt lies (the sweep starts
/// behind it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inputs {
    /// The broom's frame (its stick along z).
    pub broom: Isometry3<f64>,
    /// The centre of the broom's head (its `broom_head` site).
    pub broom_head: Vector3<f64>,
    pub dustpan: Isometry3<f64>,
    /// Each dirt piece's centre, of which the expert reads y: when it places the sweep's start behind the
    /// dirt, before the broom goes down. A camera policy may not know it once the sweep has begun (the
    /// pieces move under the broom).
    pub dirt: [Estimate<Vector3<f64>>; DIRT],
}

impl ExpertInputs for Inputs {
    fn fields(&self) -> Vec<Field> {
        let mut f = vec![
            Field::new(
                "broom",
                Value::Pose {
                    pose: self.broom,
                    z_period: None,
                },
            ),
            Field::new("broom head", Value::Point(self.broom_head)),
            Field::new(
                "dustpan",
                Value::Pose {
                    pose: self.dustpan,
                    z_period: None,
                },
            ),
        ];
        f.extend(
            self.dirt
                .iter()
                .enumerate()
                .map(|(i, d)| Field::new(format!("dirt {i}"), d.value(Value::Horizontal))),
        );
        f
    }
}

/// The expert: the left takes the broom by its stick and sweeps, the right holds the dustpan.
pub struct SweepToDustpanExpert {
    /// Half sizes of a dirt cube and of the broom's head (from the MJCF), and the dustpan handle's axis in
    /// the dustpan's frame.
    dirt_half: f64,
    head_half: [f64; 3],
    handle_geom_offset: Vector3<f64>,
    phase: Phase,
    sweeps: u32,
    /// The broom's orientation when the left closed on it: the sweep keeps it.
    broom_rot: Option<UnitQuaternion<f64>>,
    /// The right's hold on the handle, fixed when it closes.
    right_hold: Option<(Vector3<f64>, UnitQuaternion<f64>)>,
}

impl SweepToDustpanExpert {
    pub fn new(m: &ModelInfo) -> Result<SweepToDustpanExpert> {
        Ok(SweepToDustpanExpert {
            dirt_half: m.geom_size_of("dirt0")?[0],
            head_half: m.geom_size_of("broom_head")?,
            // The handle's axis in the dustpan's frame [MJCF: dustpan_handle at (0.0103, −0.0288)].
            handle_geom_offset: Vector3::new(0.0103, -0.0288, 0.0),
            phase: Phase::PreGrasp,
            sweeps: 0,
            broom_rot: None,
            right_hold: None,
        })
    }

    /// The left's grasp on the stick as the broom stands now: on the stick's axis at `GRASP_Z`, PerAct2's
    /// grasp orientation (waypoint1: pointing down, pitched 20° toward +y, the fingers opening along x,
    /// across the stick). From the side (approach along +x) this arm's elbow swings into the holder when it
    /// carries the broom.
    fn stick_grasp(&self, inputs: &Inputs) -> (Vector3<f64>, UnitQuaternion<f64>) {
        let b = inputs.broom;
        let axis = b.rotation * Vector3::z();
        let c = b.translation.vector;
        let p = c + axis * ((GRASP_Z - c.z) / axis.z);
        let pitch = GRASP_PITCH.to_radians();
        (
            p,
            tool_orientation(Vector3::new(0.0, pitch.sin(), -pitch.cos()), Vector3::x()),
        )
    }

    /// The right's grasp on the dustpan's handle: at `GRASP_Z`, approaching along −x, opening along y.
    fn handle_grasp(&self, inputs: &Inputs) -> (Vector3<f64>, UnitQuaternion<f64>) {
        let d = inputs.dustpan;
        let mut p = d * nalgebra::Point3::from(self.handle_geom_offset);
        p.z = GRASP_Z;
        (p.coords, tool_orientation(-Vector3::x(), Vector3::y()))
    }

    /// The left tip's pose that puts the broom's head centre at `head` with the broom turned `rot`, the
    /// broom held as it is held now (the tip's pose in the broom's frame).
    fn tip_for_head(
        &self,
        inputs: &Inputs,
        arms: &Arms,
        head: Vector3<f64>,
        rot: UnitQuaternion<f64>,
    ) -> (Vector3<f64>, UnitQuaternion<f64>) {
        let b = inputs.broom;
        let tip = arms.tips[0];
        let held = b.inverse() * tip;
        let head_in_broom = b.inverse() * nalgebra::Point3::from(inputs.broom_head);
        let broom = Isometry3::from_parts(Translation3::from(head - rot * head_in_broom.coords), rot);
        let t = broom * held;
        (t.translation.vector, t.rotation)
    }

    /// The head's resting centre height above the table, and the sweep's.
    fn head_z(&self, clearance: f64) -> f64 {
        TABLE_TOP + clearance + self.head_half[2]
    }
}

struct SweepToDustpan {
    dirt_joints: [usize; DIRT],
    dirt_bodies: [usize; DIRT],
    dirt_geoms: [usize; DIRT],
    dirt_half: f64,
    sensor: usize,
    broom: usize,
    broom_geoms: Vec<usize>,
    head_site: usize,
    head_half: [f64; 3],
    dustpan: usize,
    arms: [ArmIds; 2],
    expert: SweepToDustpanExpert,
}

fn build(m: &ModelInfo, robot: &Robot) -> Result<Box<dyn Task>> {
    let ids = |kind: ObjKind, suffix: &str| -> Result<[usize; DIRT]> {
        let v = (0..DIRT)
            .map(|i| m.id(kind, &format!("dirt{i}{suffix}")))
            .collect::<Result<Vec<_>>>()?;
        Ok(v.try_into().unwrap())
    };
    let dirt_geoms = ids(ObjKind::Geom, "")?;
    Ok(Box::new(SweepToDustpan {
        dirt_joints: ids(ObjKind::Joint, "_joint")?,
        dirt_bodies: ids(ObjKind::Body, "")?,
        dirt_geoms,
        dirt_half: m.geom_size[dirt_geoms[0]][0],
        sensor: m.id(ObjKind::Geom, "success")?,
        broom: m.id(ObjKind::Body, "broom")?,
        broom_geoms: vec![
            m.id(ObjKind::Geom, "broom_stick")?,
            m.id(ObjKind::Geom, "broom_head")?,
        ],
        head_site: m.id(ObjKind::Site, "broom_head")?,
        head_half: m.geom_size_of("broom_head")?,
        dustpan: m.id(ObjKind::Body, "dustpan")?,
        arms: robot.arms.clone(),
        expert: SweepToDustpanExpert::new(m)?,
    }))
}

fn pose(s: &SimState, body: usize) -> Isometry3<f64> {
    let [w, x, y, z] = s.xquat[body];
    Isometry3::from_parts(
        Translation3::from(Vector3::from(s.xpos[body])),
        UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
    )
}

impl SweepToDustpan {
    /// RLBench's five conditions: each dirt piece on the dustpan's sensor.
    fn dirt_in(&self) -> Vec<Box<dyn Condition>> {
        self.dirt_geoms
            .iter()
            .map(|&g| Box::new(Detected::new(vec![g], self.sensor)) as Box<dyn Condition>)
            .collect()
    }

    /// The oracle's reading of the expert's inputs.
    fn read(&self, s: &SimState) -> Inputs {
        Inputs {
            broom: pose(s, self.broom),
            broom_head: Vector3::from(s.site_xpos[self.head_site]),
            dustpan: pose(s, self.dustpan),
            dirt: self
                .dirt_bodies
                .map(|b| Estimate::Known(Vector3::from(s.xpos[b]))),
        }
    }
}

impl Task for SweepToDustpan {
    /// Three stages: the broom held by the left (its attach volume on the stick, RLBench's "held": the
    /// broom is graspable); then some dirt in the dustpan (any of the five pieces on the sensor); then all
    /// five (the success). The right's hold on the dustpan is no stage: nothing pushes the dustpan here
    /// (visual as in PerAct2, kept in place by gravcomp), so the dirt goes in whether it is held or not. A
    /// broom taken but swept past the dirt stands at the first, a sweep that leaves pieces behind at the
    /// second.
    fn stages(&self) -> Vec<Stage> {
        vec![
            (
                "the left holds the broom",
                Box::new(held_by(&self.arms[0], self.broom_geoms.clone())) as Box<dyn Condition>,
            ),
            ("a dirt piece in the dustpan", Box::new(Any(self.dirt_in()))),
            ("all five in the dustpan", Box::new(All(self.dirt_in()))),
        ]
    }

    fn setup(
        &mut self,
        scene: &mut SceneWriter<'_>,
        rng: &mut ChaCha8Rng,
        _variation: u32,
    ) -> Result<Episode> {
        // The broom's head as the scene has it at rest (the task never moves the broom): the dirt must not
        // start under it. Its footprint from the MJCF's resting pose, read from the model's head size.
        let head_front_y = HEAD_REST_Y - self.head_half[1] - HEAD_CLEARANCE;
        let head_x = [
            HEAD_REST_X - self.head_half[0] - HEAD_CLEARANCE,
            HEAD_REST_X + self.head_half[0] + HEAD_CLEARANCE,
        ];
        let (c, h) = DIRT_BOUNDARY;
        let mut placed: Vec<Vector2<f64>> = Vec::new();
        for &joint in &self.dirt_joints {
            let mut found = None;
            for _ in 0..MAX_SAMPLES {
                // RLBench's SpawnBoundary.sample: a yaw in ±π, the cube's rotated footprint inside the plane.
                let a = uniform(rng, -PI, PI);
                let reach = self.dirt_half * (a.cos().abs() + a.sin().abs());
                let p = Vector2::new(
                    ROOT[0] + uniform(rng, c[0] - h[0] + reach, c[0] + h[0] - reach),
                    ROOT[1] + uniform(rng, c[1] - h[1] + reach, c[1] + h[1] - reach),
                );
                let under_head =
                    p.y + reach > head_front_y && p.x + reach > head_x[0] && p.x - reach < head_x[1];
                if !under_head && placed.iter().all(|q| (q - p).norm() >= DIRT_MIN_DISTANCE) {
                    found = Some((p, a));
                    break;
                }
            }
            let Some((p, a)) = found else {
                bail!("no free place for a dirt piece after {MAX_SAMPLES} samples")
            };
            placed.push(p);
            scene.place_free(
                joint,
                Vector3::new(p.x, p.y, TABLE_TOP + self.dirt_half - DIRT_REST_SINK),
                &yaw(a),
            )?;
        }
        self.expert.reset();
        let success = All(self.dirt_in());
        let templates: Vec<String> = INSTRUCTIONS.iter().map(|t| t.to_string()).collect();
        Ok(Episode {
            variation: 0,
            instruction: choose_instruction(rng, &templates),
            success: Box::new(success),
        })
    }

    fn expert(&mut self, state: &SimState, step: u32) -> Option<Action> {
        let (inputs, arms) = (self.read(state), Arms::from_arms(state, &self.arms));
        oracle_keypose(&mut self.expert, &inputs, &arms, step)
    }

    fn expert_fields(&self, state: &SimState) -> Vec<Field> {
        self.read(state).fields()
    }
}

impl Expert for SweepToDustpanExpert {
    type Inputs = Inputs;

    fn reset(&mut self) {
        self.phase = Phase::PreGrasp;
        self.sweeps = 0;
        self.broom_rot = None;
        self.right_hold = None;
    }

    /// Re-planned from the inputs at every keypose: both pre-grasps; both grasps; close; the broom lifted
    /// off the holder, carried along x onto the sweep line, back behind the dirt, lowered; then sweeps along
    /// −y until the head's front face is `SWEEP_END` deep in the sensor's box. The right holds the handle
    /// from its close on. The dirt is read only for the move behind it.
    fn keypose(&mut self, inputs: &Inputs, arms: &Arms, _step: u32) -> Result<Option<Action>, Unknown> {
        let near = |arm: usize, (p, r): (Vector3<f64>, UnitQuaternion<f64>)| {
            (p, nearest_half_turn(&r, &arms.tips[arm].rotation))
        };
        let stick = near(0, self.stick_grasp(inputs));
        let handle = self
            .right_hold
            .unwrap_or_else(|| near(1, self.handle_grasp(inputs)));
        let back = |(p, r): (Vector3<f64>, UnitQuaternion<f64>)| (p - (r * Vector3::z()) * STANDOFF, r);
        let head = inputs.broom_head;
        let rot = self.broom_rot.unwrap_or(inputs.broom.rotation);
        let sweep_x = ROOT[0] + SWEEP_X;
        // The head's start: behind every dirt piece as they lie now (and no nearer the dustpan than the
        // head stands).
        let start_y = || -> Result<f64, Unknown> {
            let mut dirt_max_y = f64::MIN;
            for d in &inputs.dirt {
                dirt_max_y = f64::max(dirt_max_y, d.need("the dirt")?.y);
            }
            Ok(
                (dirt_max_y + self.dirt_half * 2f64.sqrt() + self.head_half[1] + SWEEP_START_MARGIN)
                    .max(head.y),
            )
        };
        let end_y = ROOT[1] + SWEEP_END + self.head_half[1];
        let (left, right_open, left_open) = match self.phase {
            Phase::PreGrasp => ((stick.0 - Vector3::y() * STICK_STANDOFF, stick.1), true, true),
            Phase::Grasp => (stick, true, true),
            Phase::Close => {
                self.right_hold = Some(handle);
                (stick, false, false)
            }
            Phase::Lift => {
                self.broom_rot = Some(rot);
                (
                    self.tip_for_head(
                        inputs,
                        arms,
                        Vector3::new(head.x, head.y - OFF_HOLDER, self.head_z(CARRY_CLEARANCE)),
                        rot,
                    ),
                    false,
                    false,
                )
            }
            Phase::Carry => (
                self.tip_for_head(
                    inputs,
                    arms,
                    Vector3::new(sweep_x, head.y, self.head_z(CARRY_CLEARANCE)),
                    rot,
                ),
                false,
                false,
            ),
            Phase::Behind => (
                self.tip_for_head(
                    inputs,
                    arms,
                    Vector3::new(sweep_x, start_y()?, self.head_z(CARRY_CLEARANCE)),
                    rot,
                ),
                false,
                false,
            ),
            Phase::Lower => (
                self.tip_for_head(
                    inputs,
                    arms,
                    Vector3::new(sweep_x, head.y, self.head_z(SWEEP_CLEARANCE)),
                    rot,
                ),
                false,
                false,
            ),
            Phase::Sweep => {
                self.sweeps += 1;
                let y = (head.y - SWEEP_STEP).max(end_y);
                (
                    self.tip_for_head(
                        inputs,
                        arms,
                        Vector3::new(sweep_x, y, self.head_z(SWEEP_CLEARANCE)),
                        rot,
                    ),
                    false,
                    false,
                )
            }
            Phase::Done => return Ok(None),
        };
        let right = match self.phase {
            Phase::PreGrasp => back(handle),
            _ => handle,
        };
        self.phase = match self.phase {
            Phase::PreGrasp => Phase::Grasp,
            Phase::Grasp => Phase::Close,
            Phase::Close => Phase::Lift,
            Phase::Lift => Phase::Carry,
            Phase::Carry => Phase::Behind,
            Phase::Behind => Phase::Lower,
            Phase::Lower => Phase::Sweep,
            Phase::Sweep if self.sweeps >= MAX_SWEEPS || head.y - SWEEP_STEP <= end_y => Phase::Done,
            Phase::Sweep => Phase::Sweep,
            Phase::Done => Phase::Done,
        };
        let (lp, lr) = left;
        Ok(Some(Action {
            left: keypose(lp, &lr, left_open),
            right: keypose(right.0, &right.1, right_open),
        }))
    }
}

/// Where the broom's head rests in the scene (world x, y: the MJCF's resting pose of the broom).
const HEAD_REST_X: f64 = 0.0792;
const HEAD_REST_Y: f64 = 0.0968;
