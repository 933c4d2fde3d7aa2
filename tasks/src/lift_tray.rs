//! PerAct2 `bimanual_lift_tray` (LT): a 0.21 × 0.36 m tray (0.45 kg) on posts, long axis along the task
//! root's y, with a 0.04 m cube at its centre. The right gripper takes the −y end, the left the +y end; each
//! pinches its end of the tray between its pads (held by friction alone, as RLBench does not register the
//! tray as graspable) and both lift it. The arms stand at the table's two ends facing each other, so these
//! are sideways reaches: where PerAct2's approach along the tray's axis is out of an arm's comfortable
//! reach, that arm comes in turned toward its own side, pinching nearer the end's corner. Success: tray and
//! item at world z ≥ 1.2, the tray held by both grippers.

use crate::conditions::{held_by, All, Any, Condition, LiftedAbove};
use crate::expert::{oracle_keypose, Arms, Estimate, Expert, ExpertInputs, Field, Unknown, Value};
use crate::geometry::{keypose, nearest_half_turn, place_root, tool_orientation, yaw, TABLE_TOP};
use crate::{Episode, Stage, Task, TaskSpec};
use anyhow::Result;
use contract::{Action, ArmKeypose};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rand_chacha::ChaCha8Rng;
use robot::{ArmIds, Robot};
use scenes::{ModelInfo, ObjKind, SceneWriter, SimState};

pub const SPEC: TaskSpec = TaskSpec {
    name: "lift_tray",
    abbr: "LT",
    scene: "lift_tray.xml",
    variations: 1,
    graspables: &["item"],
    build,
};

/// The task's model bounding box in the root frame (x, y), from PerAct2's model (RLBench's
/// `rlbench/task_ttms/bimanual_lift_tray.ttm`;
/// scenes/mjcf/README.md, "Decoded model facts").
const BBOX_MIN: [f64; 2] = [-0.11, -0.20];
const BBOX_MAX: [f64; 2] = [0.11, 0.30];
const MAX_YAW: f64 = 22.5 * std::f64::consts::PI / 180.0;
const SUCCESS_Z: f64 = 1.2;
/// The tray's centre in the task-root frame [TTM: (−0.0035, 0.0563)]: not on the root, 5.6 cm toward the
/// left arm's end.
const TRAY_OFFSET: [f64; 2] = [-0.0035, 0.0563];
/// Tray centre above the table top: the stand's posts end 0.107 above it (the MJCF), plus the plate's half
/// thickness [TTM: the tray at root z 0.1165 settles onto legs ending at 0.1046, 0.1096 above the table].
pub const TRAY_HEIGHT: f64 = 0.110;
/// Expert geometry. PerAct2's grasp: each gripper pinches the middle of its short end, approaching along the
/// tray's long axis, the tcp this far in from the end (the 2.1 cm long pads then cover 1–3 cm of the end, as
/// PerAct2's grasps 1.7 cm in); the pre-grasp stands this far further out along the approach (PerAct2's,
/// 9 cm); the lift takes the tray centre to 0.51 above the table (PerAct2 lifts to task z 0.50), 1.26 in the
/// world.
const PINCH_INSET: f64 = 0.02;
const STANDOFF: f64 = 0.09;
const LIFT: f64 = 0.40;
/// The pre-grasp is entered from this far above it: the open lower finger (5.7 cm below the tcp) then
/// passes over the plate and the item.
const ABOVE_STANDOFF: f64 = 0.15;
/// When PerAct2's grasp is out of comfortable reach (the end far out from the arm's base, or the approach
/// turned back toward the base by the tray's yaw), the approach turns from the long axis by one of these
/// angles, in this order of preference, so that the gripper comes in from its own base's side (negative:
/// from the far side), the tcp sliding toward that corner of the end as far as the hand needs to stay clear
/// of the plate. Each arm turns only as far as its own reach needs (a clamped 2 cm pad holds the plate
/// level however far the two pinches are from being symmetric about its centre).
const TURNS_DEG: [f64; 11] = [0.0, 10.0, -10.0, 20.0, -20.0, 30.0, 40.0, 50.0, 60.0, 75.0, 90.0];
/// Comfortable reach: the distance from an arm's shoulder (joint 2, 0.333 above its base) to its wrist
/// (0.21 behind the tcp along the approach, about the wrist's centre). IK reaches horizontal approaches with
/// the fingers opening vertically at 99% of the poses over 0.30–0.70 of it, 94% over 0.70–0.75 and 60% over
/// 0.75–0.80 (a probe of this scene's arms over the table at the tray's height): the approach keeps inside
/// `APPROACH_BAND`; the pinch and the lift keep inside the narrower `REACH_BAND`, where the arm also has the
/// stiffness to hold its end of the tray.
const WRIST_BEHIND_TCP: f64 = 0.21;
const SHOULDER_HEIGHT: f64 = 0.333;
const REACH_BAND: [f64; 2] = [0.32, 0.70];
const APPROACH_BAND: [f64; 2] = [0.30, 0.75];
/// The gripper's footprint in its own frame (t behind the tcp along the approach, u across it, horizontal):
/// the pads span t −0.0035…0.0175, u ±0.01 and must lie on the plate (PAD_MARGIN inside its edges); the
/// fingers, 2 cm wide, reach back to the hand, whose front face is 5.2 cm behind the tcp and which is up to
/// 4.5 cm wide (its body and base cylinder): the plate must end before it (HAND_MARGIN), the stand's posts
/// must keep clear of fingers and hand (POST_MARGIN).
const PAD_T: [f64; 2] = [-0.0035, 0.0175];
const PAD_HALF_WIDTH: f64 = 0.01;
const HAND_FRONT: f64 = 0.052;
const HAND_HALF_WIDTH: f64 = 0.045;
const PAD_MARGIN: f64 = 0.002;
const HAND_MARGIN: f64 = 0.005;
const POST_MARGIN: f64 = 0.004;
/// The stand's posts in the tray's frame (x, y) and their radius, as the MJCF has them.
const POSTS: [[f64; 2]; 8] = [
    [-0.07, -0.13],
    [-0.07, -0.045],
    [-0.07, 0.045],
    [-0.07, 0.13],
    [0.07, -0.13],
    [0.07, -0.045],
    [0.07, 0.045],
    [0.07, 0.13],
];
const POST_RADIUS: f64 = 0.0045;

/// A tool pose: tcp position and orientation (world).
type Pose = (Vector3<f64>, UnitQuaternion<f64>);

/// One way to pinch an end of the tray, in that end's frame: `i` inward along the long axis, `j = z × i`
/// sideways. The approach is `i` turned by `turn` toward `j`, the tcp `inset` in from the end and `side`
/// along `j`. The tray looks the same from both ends turned half a turn about its centre, and so do the
/// two arms' bases about the table's middle, so one pinch serves both arms (`j` points away from each
/// arm's base when the tray is at yaw 0).
#[derive(Clone, Copy, Debug)]
struct Pinch {
    turn: f64,
    inset: f64,
    side: f64,
}

impl Pinch {
    /// The pinch nearest PerAct2's (mid-end, `PINCH_INSET` in) with the approach turned by `turn` whose
    /// pads lie on the plate and whose fingers and hand keep clear of the plate's edges and the posts, for a
    /// plate of half extents `half` (x across, y along); None when there is none.
    fn nearest_clear(turn: f64, half: [f64; 2]) -> Option<Pinch> {
        let (w, l) = (half[0], half[1]);
        // Plate and posts in the end's frame (e inward from the end, s sideways); the same for both ends.
        let inside =
            |e: f64, s: f64, margin: f64| e >= margin && e <= 2.0 * l - margin && s.abs() <= w - margin;
        let outside =
            |e: f64, s: f64, margin: f64| e < -margin || e > 2.0 * l + margin || s.abs() > w + margin;
        let posts = POSTS.map(|[x, y]| (l - y, x));
        let (a, b) = ((turn.cos(), turn.sin()), (-turn.sin(), turn.cos()));
        let clear = |p: &Pinch| {
            // The point t behind the tcp and u across, in (e, s).
            let at = |t: f64, u: f64| (p.inset - t * a.0 + u * b.0, p.side - t * a.1 + u * b.1);
            let pads = PAD_T.iter().all(|&t| {
                [-PAD_HALF_WIDTH, PAD_HALF_WIDTH].iter().all(|&u| {
                    let (e, s) = at(t, u);
                    inside(e, s, PAD_MARGIN)
                })
            });
            let hand = (0..=20).all(|k| {
                let t = HAND_FRONT + 0.005 * k as f64;
                (-4..=4).all(|m| {
                    let (e, s) = at(t, HAND_HALF_WIDTH * m as f64 / 4.0);
                    outside(e, s, HAND_MARGIN)
                })
            });
            let posts_clear = posts.iter().all(|&(e, s)| {
                let d = (e - p.inset, s - p.side);
                let (t, u) = (-(d.0 * a.0 + d.1 * a.1), d.0 * b.0 + d.1 * b.1);
                let half_width = if t < HAND_FRONT {
                    PAD_HALF_WIDTH
                } else {
                    HAND_HALF_WIDTH
                };
                t < PAD_T[0] - POST_RADIUS - POST_MARGIN || u.abs() > half_width + POST_RADIUS + POST_MARGIN
            });
            pads && hand && posts_clear
        };
        (0..=12)
            .flat_map(|k| {
                (0..=18).map(move |n| Pinch {
                    turn,
                    inset: PINCH_INSET + 0.0025 * k as f64,
                    side: 0.005 * n as f64 * -turn.signum(),
                })
            })
            .filter(|p| clear(p))
            .min_by(|p, q| {
                (p.side.abs() + (p.inset - PINCH_INSET)).total_cmp(&(q.side.abs() + (q.inset - PINCH_INSET)))
            })
    }
}

/// What the expert reads: the tray's pose (centre and orientation), at keyposes 0–2 only (the lift holds the
/// pinches fixed at 2, so an estimator may leave it unknown after). Its frame matters whole, half turns
/// included: the expert gives the tray's +y end to the left arm.
#[derive(Clone, Debug, PartialEq)]
pub struct Inputs {
    pub tray: Estimate<Isometry3<f64>>,
}

impl ExpertInputs for Inputs {
    fn fields(&self) -> Vec<Field> {
        vec![Field::new(
            "tray",
            self.tray.value(|pose| Value::Pose { pose, z_period: None }),
        )]
    }
}

/// The expert: each arm pinches an end of the tray, chosen for its reach at the first keypose, and both
/// lift. Built from the tray's size and the arms' fixed bases (the model's).
pub struct LiftTrayExpert {
    /// Half extents of the tray (long axis y; from the MJCF).
    tray_half: [f64; 3],
    /// The arms' bases (link0, welded to the world: the model's body positions), left then right.
    bases: [Vector3<f64>; 2],
    /// The pinches the tray allows, PerAct2's first, then in `TURNS_DEG`'s order of preference.
    pinches: Vec<Pinch>,
    /// Each arm's pinch (left, right), chosen at the first keypose and kept, so that the grasp goes in along
    /// the pre-grasp's line.
    chosen: Option<[Pinch; 2]>,
    /// The pinch poses (left, right), fixed when the grippers close so that the lift raises exactly them.
    pinch: Option<[Pose; 2]>,
}

impl LiftTrayExpert {
    pub fn new(m: &ModelInfo) -> Result<LiftTrayExpert> {
        let tray_half = m.geom_size_of("tray")?;
        let pinches = TURNS_DEG
            .iter()
            .filter_map(|d| Pinch::nearest_clear(d.to_radians(), [tray_half[0], tray_half[1]]))
            .collect::<Vec<_>>();
        anyhow::ensure!(
            pinches.first().is_some_and(|p| p.turn == 0.0),
            "lift_tray: no clear pinch along the tray's axis"
        );
        let base = |name: &str| -> Result<Vector3<f64>> {
            let b = m.id(ObjKind::Body, name)?;
            anyhow::ensure!(
                m.body_parentid[b] == 0,
                "lift_tray: {name} is not fixed in the world"
            );
            Ok(Vector3::from(m.body_pos[b]))
        };
        Ok(LiftTrayExpert {
            tray_half,
            bases: [base("left_link0")?, base("right_link0")?],
            pinches,
            chosen: None,
            pinch: None,
        })
    }
}

struct LiftTray {
    stand_joint: usize,
    tray_joint: usize,
    item_joint: usize,
    tray_body: usize,
    item_body: usize,
    tray_geoms: Vec<usize>,
    /// Half extents of the tray (long axis y) and of the item (from the MJCF).
    tray_half: [f64; 3],
    item_half: [f64; 3],
    /// Left then right.
    arms: [ArmIds; 2],
    expert: LiftTrayExpert,
    robot: Robot,
}

fn build(m: &ModelInfo, robot: &Robot) -> Result<Box<dyn Task>> {
    Ok(Box::new(LiftTray {
        stand_joint: m.id(ObjKind::Joint, "stand_joint")?,
        tray_joint: m.id(ObjKind::Joint, "tray_joint")?,
        item_joint: m.id(ObjKind::Joint, "item_joint")?,
        tray_body: m.id(ObjKind::Body, "tray")?,
        item_body: m.id(ObjKind::Body, "item")?,
        tray_geoms: vec![m.id(ObjKind::Geom, "tray")?],
        tray_half: m.geom_size_of("tray")?,
        item_half: m.geom_size_of("item")?,
        arms: robot.arms.clone(),
        expert: LiftTrayExpert::new(m)?,
        robot: robot.clone(),
    }))
}

impl LiftTray {
    /// The oracle's reading of the expert's inputs: the tray's pose, at every step.
    fn read(&self, s: &SimState) -> Inputs {
        let [w, x, y, z] = s.xquat[self.tray_body];
        Inputs {
            tray: Estimate::Known(Isometry3::from_parts(
                Translation3::from(Vector3::from(s.xpos[self.tray_body])),
                UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
            )),
        }
    }
}

impl LiftTrayExpert {
    /// The pinch poses of `pinch` on the tray at `tray`, left then right: the left takes the +y end, the
    /// right the −y end (PerAct2's), fingers opening along the plate's normal.
    fn pinch_poses(&self, tray: &Isometry3<f64>, pinch: &Pinch) -> [Pose; 2] {
        self.placed(tray, [*pinch; 2])
    }

    /// Each arm's pinch placed on the tray at `tray`, left then right.
    fn placed(&self, tray: &Isometry3<f64>, pinches: [Pinch; 2]) -> [Pose; 2] {
        let (center, rot) = (tray.translation.vector, tray.rotation);
        let (long, normal) = (rot * Vector3::y(), rot * Vector3::z());
        [(-1.0, pinches[0]), (1.0, pinches[1])].map(|(sign, pinch)| {
            let inward = long * sign;
            let sideways = normal.cross(&inward);
            let approach = yaw(pinch.turn) * inward;
            let tcp = center - inward * (self.tray_half[1] - pinch.inset) + sideways * pinch.side;
            (tcp, tool_orientation(approach, normal))
        })
    }

    /// How far the keyposes of `pose` (above the pre-grasp, pre-grasp, pinch, lifted) take `arm`'s wrist
    /// outside its reach band (0 when every one is inside): `REACH_BAND` where the arm holds the tray,
    /// `APPROACH_BAND` on the way in.
    fn reach_excess(&self, arm: usize, (p, r): Pose) -> f64 {
        let shoulder = self.bases[arm] + Vector3::z() * SHOULDER_HEIGHT;
        let a = r * Vector3::z();
        let standoff = p - a * STANDOFF;
        [
            (standoff + Vector3::z() * ABOVE_STANDOFF, APPROACH_BAND),
            (standoff, APPROACH_BAND),
            (p, REACH_BAND),
            (p + Vector3::z() * LIFT, REACH_BAND),
        ]
        .map(|(tcp, [lo, hi])| {
            let d = (tcp - a * WRIST_BEHIND_TCP - shoulder).norm();
            (lo - d).max(d - hi).max(0.0)
        })
        .into_iter()
        .fold(0.0, f64::max)
    }

    /// Each arm's pinch: the first in order of preference that keeps it in comfortable reach, else the one
    /// that strays least outside it.
    fn choose(&self, tray: &Isometry3<f64>) -> [Pinch; 2] {
        let poses: Vec<[Pose; 2]> = self.pinches.iter().map(|p| self.pinch_poses(tray, p)).collect();
        [0, 1].map(|arm| {
            let excess: Vec<f64> = poses.iter().map(|p| self.reach_excess(arm, p[arm])).collect();
            let i = excess.iter().position(|&e| e == 0.0).unwrap_or_else(|| {
                (0..excess.len())
                    .min_by(|&a, &b| excess[a].total_cmp(&excess[b]))
                    .unwrap()
            });
            self.pinches[i]
        })
    }
}

impl LiftTray {
    /// RLBench's success: tray and item lifted, the tray between both grippers' fingers.
    fn success(&self) -> All {
        let [left, right] = self.arms.clone();
        All(vec![
            Box::new(LiftedAbove {
                body: self.tray_body,
                z: SUCCESS_Z,
            }) as Box<dyn Condition>,
            Box::new(LiftedAbove {
                body: self.item_body,
                z: SUCCESS_Z,
            }),
            // RLBench: the tray detected by both grippers' attach volumes (between the fingers).
            Box::new(held_by(&left, self.tray_geoms.clone())),
            Box::new(held_by(&right, self.tray_geoms.clone())),
        ])
    }
}

impl Task for LiftTray {
    /// Three stages (as the MV-Actor paper stages its real-robot lift_plate): one gripper holds the tray,
    /// both hold it, tray and item lifted (the success condition).
    fn stages(&self) -> Vec<Stage> {
        let held = |a: usize| Box::new(held_by(&self.arms[a], self.tray_geoms.clone())) as Box<dyn Condition>;
        vec![
            (
                "one gripper holds the tray",
                Box::new(Any(vec![held(0), held(1)])),
            ),
            (
                "both grippers hold the tray",
                Box::new(All(vec![held(0), held(1)])),
            ),
            ("tray and item lifted", Box::new(self.success())),
        ]
    }

    fn setup(
        &mut self,
        scene: &mut SceneWriter<'_>,
        rng: &mut ChaCha8Rng,
        _variation: u32,
    ) -> Result<Episode> {
        let (root, angle) = place_root(rng, BBOX_MIN, BBOX_MAX, MAX_YAW);
        let rot = yaw(angle);
        // The stand rests on the table top under the tray (the root is 2 mm above the table).
        let under_tray =
            Vector3::new(root.x, root.y, TABLE_TOP) + rot * Vector3::new(TRAY_OFFSET[0], TRAY_OFFSET[1], 0.0);
        let tray = under_tray + Vector3::z() * TRAY_HEIGHT;
        scene.place_free(self.stand_joint, under_tray, &rot)?;
        scene.place_free(self.tray_joint, tray, &rot)?;
        // RLBench resets the item onto the tray's centre every episode.
        let item = tray + Vector3::z() * (self.tray_half[2] + self.item_half[2]);
        scene.place_free(self.item_joint, item, &rot)?;
        self.expert.reset();
        let success = self.success();
        Ok(Episode {
            variation: 0,
            instruction: "Lift the tray".into(),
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

impl Expert for LiftTrayExpert {
    type Inputs = Inputs;
    fn reset(&mut self) {
        self.chosen = None;
        self.pinch = None;
    }

    /// PerAct2's three zipped steps, with the pre-grasp entered from above (the executor's joint-space
    /// path from home would sweep the grippers through the tray's ends): both grippers above their
    /// pre-grasp; down to it, outside the tray's ends; in to the ends, close; lift. The pinch is chosen at
    /// the first keypose and placed on the tray as it lies at each of the first three (a tray nudged by the
    /// fingers is followed), then kept for the lift.
    fn keypose(&mut self, inputs: &Inputs, arms: &Arms, step: u32) -> Result<Option<Action>, Unknown> {
        if step == 0 {
            self.chosen = Some(self.choose(inputs.tray.need("the tray's pose")?));
        }
        if step <= 2 {
            let Some(chosen) = self.chosen else {
                return Ok(None);
            };
            self.pinch = Some(self.placed(inputs.tray.need("the tray's pose")?, chosen));
        }
        // Each arm is asked for the half turn of its grasp nearest its present orientation (the tray is
        // pinched the same either way), so that no keypose rolls a wrist that holds the tray.
        let Some([left, right]) = self.pinch else {
            return Ok(None);
        };
        let near = |i: usize, (p, r): Pose| (p, nearest_half_turn(&r, &arms.tips[i].rotation));
        let (left, right) = (near(0, left), near(1, right));
        let standoff = |(p, r): Pose| p - (r * Vector3::z()) * STANDOFF;
        let above = |(p, r): Pose| keypose(standoff((p, r)) + Vector3::z() * ABOVE_STANDOFF, &r, true);
        let down = |(p, r): Pose| keypose(standoff((p, r)), &r, true);
        let pinched = |(p, r): Pose| keypose(p, &r, false);
        let lifted = |(p, r): Pose| keypose(p + Vector3::z() * LIFT, &r, false);
        let both = |f: &dyn Fn(Pose) -> ArmKeypose| {
            Some(Action {
                left: f(left),
                right: f(right),
            })
        };
        Ok(match step {
            0 => both(&above),
            1 => both(&down),
            2 => both(&pinched),
            3 => both(&lifted),
            _ => None,
        })
    }
}
