//! PerAct2 `bimanual_put_item_in_drawer` (ID): a chest of three drawers on passive prismatic joints, closed
//! at the start, with a 0.04 m cube on its top. The variation names the drawer (bottom, middle, top). As
//! PerAct2 demonstrates it, the left grasps that drawer's handle and pulls it 0.225 m out along its joint,
//! then lets go; the right picks the cube from the chest's top, lifts it and releases it above the open
//! drawer. Success: the cube detected in the chosen drawer's success sensor (a box that moves with its
//! drawer); releasing it and closing the drawer are not needed.

use crate::conditions::{held_by, Condition, Detected, JointMoved};
use crate::expert::{oracle_keypose, Arms, Estimate, Expert, ExpertInputs, Field, Unknown, Value};
use crate::geometry::{choose_instruction, keypose, nearest_half_turn, place_root, tool_orientation, yaw};
use crate::{Episode, Stage, Task, TaskSpec};
use anyhow::Result;
use contract::{Action, ArmKeypose};
use nalgebra::{Isometry3, Matrix3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rand_chacha::ChaCha8Rng;
use robot::{ArmIds, Robot};
use scenes::{ModelInfo, ObjKind, SceneWriter, SimState};

pub const SPEC: TaskSpec = TaskSpec {
    name: "put_item_in_drawer",
    abbr: "ID",
    scene: "put_item_in_drawer.xml",
    variations: OPTIONS.len() as u32,
    graspables: &["item"],
    build,
};

/// RLBench's `['bottom', 'middle', 'top'][variation]`: the drawer, its joint, handle and sensor.
pub const OPTIONS: [&str; 3] = ["bottom", "middle", "top"];
const INSTRUCTIONS: [&str; 4] = [
    "put the item in the {o} drawer",
    "put the block away in the {o} drawer",
    "open the {o} drawer and place the block inside of it",
    "leave the block in the {o} drawer",
];
/// The task's model bounding box in the root frame (x, y) [TTM]: the chest's shell x −0.166…0.216,
/// y −0.439…, and the demonstration waypoints up to the pulled handle at y 0.195 (the models' boxes hold
/// their waypoint dummies, as lift_tray's y −0.20…0.30 reaches its pre-grasps).
const BBOX_MIN: [f64; 2] = [-0.166, -0.439];
const BBOX_MAX: [f64; 2] = [0.216, 0.195];
/// RLBench: `base_rotation_bounds` ±π/8.
pub const MAX_YAW: f64 = std::f64::consts::FRAC_PI_8;
/// The item on the chest's top [TTM item at (0.05, −0.15)]; the top's surface is 0.466 above the root.
const ITEM_OFFSET: [f64; 2] = [0.05, -0.15];
const CHEST_TOP: f64 = 0.466;
/// PerAct2's pull: waypoint1 (the grasp, tcp on the bar's axis) to waypoint2, 0.225 m along the joint, here
/// in PULL_STEPS keyposes (each a joint-space move; short ones keep the tip near the joint's line). The
/// pre-grasp stands PRE_GRASP out from the bar along the pull (PerAct2's waypoint0: 0.087).
const PULL: f64 = 0.225;
const PULL_STEPS: u32 = 3;
const PRE_GRASP: f64 = 0.06;
/// The left comes to its pre-grasp from PRE_GRASP_FAR out, and to there from above the chest's top: from
/// home, above the chest's front, a joint-space path straight to the pre-grasp swings the open fingers
/// through the handles of the drawers above the chosen one and pulls them out.
const PRE_GRASP_FAR: f64 = 0.25;
const ABOVE_CHEST: f64 = 0.05;
/// After letting go of the handle the left backs off this far back along its approach and up.
const LEFT_RETREAT: [f64; 2] = [0.05, 0.08];
/// The right: its tcp this far above the item before the pick; the item carried at this height above the
/// task root (PerAct2's waypoint4 is at z 0.59; 0.55 still clears the chest's top by 6 cm under the cube
/// and keeps the release point of a chest far on the left's side within the right's reach); released with the
/// tcp at DROP in the open drawer's frame (x
/// across, y out, z up from its middle): PerAct2's waypoint5 is 0.025 to the +x side of the drawer's
/// middle, 0.0526 above the handle anchor (itself 4.4 mm above the middle) and at y 0.083 of the root with
/// the drawer pulled 0.225, i.e. 0.085 out from the drawer's middle: the cube then drops from 2 cm inside
/// the walls' top onto the drawer's floor, clear of the chest's front and of the drawer above.
const ABOVE_ITEM: f64 = 0.10;
const CARRY_Z: f64 = 0.55;
const DROP: [f64; 3] = [0.025, 0.085, 0.057];
const RIGHT_RETREAT: f64 = 0.10;
/// In a closed drawer's frame (y out from its middle): its front wall's inner face, and the outer face of the
/// handle of the drawer above it (root y −0.0225).
const DRAWER_INNER_FRONT: f64 = 0.171;
const DRAWER_ABOVE_FRONT: f64 = 0.2045;
/// The arms' reach (lift_tray's measure): the distance from a shoulder (joint 2, 0.333 above its base) to
/// the wrist (0.21 behind the tcp along the approach) within which IK reaches and the arm holds with
/// stiffness. PerAct2's poses are beyond it at some of the placements (the chest far toward −x or +y): the
/// right pointing straight down over an item or a release point far from its base, the left pulling a
/// low drawer out toward +y. Then the right tips its approach away from its base by the least of TIPS_DEG
/// that brings its wrist within reach (about the fingers' opening axis, so the pads stay square to the
/// cube), and the left turns its approach about the vertical toward its base by the first of TURNS_DEG
/// that does (the pads squeeze the round bar from above and below at any turn).
const SHOULDER_HEIGHT: f64 = 0.333;
const WRIST_BEHIND_TCP: f64 = 0.21;
const REACH: f64 = 0.70;
const TIPS_DEG: [f64; 6] = [0.0, 15.0, 30.0, 45.0, 60.0, 75.0];
const TURNS_DEG: [f64; 9] = [0.0, 15.0, -15.0, 30.0, -30.0, 45.0, -45.0, 60.0, -60.0];
/// The staged score's first stage: the chosen drawer pulled out this far (of its 0.30 travel, PerAct2 pulls
/// it 0.225). The gap between the drawer above's front and this drawer's front wall is then q − 0.0335
/// (DRAWER_ABOVE_FRONT − DRAWER_INNER_FRONT) = 6.65 cm: the 4 cm cube with the fingers round it fits in.
const DRAWER_OPENED: f64 = 0.10;

/// A tool pose: tcp position and orientation (world).
type Pose = (Vector3<f64>, UnitQuaternion<f64>);

/// What the expert reads: the chest's height (the carry and the left's first pose are heights above it),
/// which drawer the episode's is (the variation), that drawer's opening (its slide's travel), pose and
/// handle (the bar's middle, the pull direction and the drawer's up: the handle site's frame), and the
/// item's pose, which the right reads at keyposes 0 and 1 (its pick is fixed then).
#[derive(Clone, Debug, PartialEq)]
pub struct Inputs {
    pub chest_z: f64,
    /// Index into `OPTIONS`.
    pub drawer: usize,
    pub drawer_q: f64,
    pub drawer_pose: Isometry3<f64>,
    /// The handle site's position and rotation (columns: across, out along the pull, up).
    pub handle: (Vector3<f64>, Matrix3<f64>),
    pub item: Estimate<Isometry3<f64>>,
}

impl ExpertInputs for Inputs {
    fn fields(&self) -> Vec<Field> {
        let pose = |pose: Isometry3<f64>| Value::Pose { pose, z_period: None };
        let (p, r) = self.handle;
        vec![
            Field::new("chest height", Value::Length(self.chest_z)),
            Field::new("drawer", Value::Label(OPTIONS[self.drawer].into())),
            Field::new("drawer opening", Value::Length(self.drawer_q)),
            Field::new("drawer pose", pose(self.drawer_pose)),
            Field::new(
                "handle",
                pose(Isometry3::from_parts(
                    Translation3::from(p),
                    UnitQuaternion::from_matrix(&r),
                )),
            ),
            // A cube: its quarter turns about z look alike (the expert picks the face axis it needs).
            Field::new(
                "item",
                self.item.value(|pose| Value::Pose {
                    pose,
                    z_period: Some(std::f64::consts::FRAC_PI_2),
                }),
            ),
        ]
    }
}

/// The expert: the left pulls the chosen drawer while the right picks the item and drops it in (the
/// module's documentation).
pub struct PutItemInDrawerExpert {
    /// The arms' shoulders (joint 2's axis above each link0, welded to the world: the scene's layout), left
    /// then right.
    shoulders: [Vector3<f64>; 2],
    item_half: f64,
    /// The left's turn of its approach about the vertical (TURNS_DEG), chosen at the first keypose.
    turn: f64,
    /// The joint position at the grasp (the pull's keyposes are joint targets from it).
    grasp_q: f64,
    /// The right's hold on the item, fixed when it closes (the tcp's orientation is kept while carrying).
    pick: Option<Pose>,
}

impl PutItemInDrawerExpert {
    pub fn new(m: &ModelInfo) -> Result<PutItemInDrawerExpert> {
        let base = |name: &str| -> Result<Vector3<f64>> {
            let b = m.id(ObjKind::Body, name)?;
            anyhow::ensure!(
                m.body_parentid[b] == 0 && !m.jnt_bodyid.contains(&b),
                "put_item_in_drawer: {name} is no longer welded to the world"
            );
            // A world body's position is its MJCF position (MuJoCo's xpos of it, to the bit).
            Ok(Vector3::from(m.body_pos[b]) + Vector3::z() * SHOULDER_HEIGHT)
        };
        Ok(PutItemInDrawerExpert {
            shoulders: [base("left_link0")?, base("right_link0")?],
            item_half: m.geom_size_of("item")?[0],
            turn: 0.0,
            grasp_q: 0.0,
            pick: None,
        })
    }
}

struct Drawer {
    body: usize,
    joint: usize,
    qpos_adr: usize,
    handle_site: usize,
    sensor: usize,
}

struct PutItemInDrawer {
    chest_joint: usize,
    chest_body: usize,
    item_joint: usize,
    item_body: usize,
    item_geoms: Vec<usize>,
    item_half: f64,
    drawers: Vec<Drawer>,
    arms: [ArmIds; 2],
    /// The episode's drawer (index into `drawers`), from the variation.
    chosen: usize,
    expert: PutItemInDrawerExpert,
    robot: Robot,
}

fn build(m: &ModelInfo, robot: &Robot) -> Result<Box<dyn Task>> {
    let drawers = OPTIONS
        .iter()
        .map(|o| {
            let joint = m.id(ObjKind::Joint, &format!("drawer_joint_{o}"))?;
            Ok(Drawer {
                body: m.id(ObjKind::Body, &format!("drawer_{o}"))?,
                joint,
                qpos_adr: m.jnt_qposadr[joint],
                handle_site: m.id(ObjKind::Site, &format!("handle_{o}"))?,
                sensor: m.id(ObjKind::Geom, &format!("success_{o}"))?,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(Box::new(PutItemInDrawer {
        chest_joint: m.id(ObjKind::Joint, "chest_joint")?,
        chest_body: m.id(ObjKind::Body, "chest")?,
        item_joint: m.id(ObjKind::Joint, "item_joint")?,
        item_body: m.id(ObjKind::Body, "item")?,
        item_geoms: vec![m.id(ObjKind::Geom, "item")?],
        item_half: m.geom_size_of("item")?[0],
        drawers,
        arms: robot.arms.clone(),
        chosen: 0,
        expert: PutItemInDrawerExpert::new(m)?,
        robot: robot.clone(),
    }))
}

fn quat(q: [f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]))
}

/// A site's frame: position and rotation matrix (MuJoCo's row-major xmat).
fn site_frame(s: &SimState, site: usize) -> (Vector3<f64>, Matrix3<f64>) {
    let m = s.site_xmat[site];
    (
        Vector3::from(s.site_xpos[site]),
        Matrix3::new(m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8]),
    )
}

/// Distance from a shoulder to the wrist of a tcp pose (the reach measure of lift_tray).
fn wrist_reach(shoulder: &Vector3<f64>, tcp: &Vector3<f64>, rot: &UnitQuaternion<f64>) -> f64 {
    (tcp - (rot * Vector3::z()) * WRIST_BEHIND_TCP - shoulder).norm()
}

impl PutItemInDrawer {
    /// The oracle's reading of the expert's inputs.
    fn read(&self, s: &SimState) -> Inputs {
        let d = &self.drawers[self.chosen];
        Inputs {
            chest_z: s.xpos[self.chest_body][2],
            drawer: self.chosen,
            drawer_q: s.qpos[d.qpos_adr],
            drawer_pose: Isometry3::from_parts(
                Translation3::from(Vector3::from(s.xpos[d.body])),
                quat(s.xquat[d.body]),
            ),
            handle: site_frame(s, d.handle_site),
            item: Estimate::Known(Isometry3::from_parts(
                Translation3::from(Vector3::from(s.xpos[self.item_body])),
                quat(s.xquat[self.item_body]),
            )),
        }
    }
}

impl PutItemInDrawerExpert {
    fn shoulder(&self, arm: usize) -> Vector3<f64> {
        self.shoulders[arm]
    }

    /// The chosen drawer's handle as it is now: the bar's middle, the pull direction and the drawer's up.
    fn handle(inp: &Inputs) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let (p, r) = inp.handle;
        (p, r.column(1).into_owned(), r.column(2).into_owned())
    }

    /// The left's grasp orientation on the handle: approaching the drawer's front against the pull, turned
    /// about the vertical by `turn`, the fingers opening across the bar (along the drawer's up), as PerAct2's
    /// waypoint1 does at turn 0. The pads squeeze the round bar from above and below whatever the turn.
    fn handle_rot(out: &Vector3<f64>, up: &Vector3<f64>, turn: f64) -> UnitQuaternion<f64> {
        tool_orientation(
            UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(*up), turn) * -out,
            *up,
        )
    }

    /// The left's turn for this episode: the first of TURNS_DEG that keeps its wrist within reach at the
    /// grasp
    /// and at the end of the pull, else the one that strays least.
    fn choose_turn(&self, inp: &Inputs) -> f64 {
        let (p, out, up) = Self::handle(inp);
        let shoulder = self.shoulder(0);
        let worst = |turn: f64| {
            let rot = Self::handle_rot(&out, &up, turn);
            [p, p + out * PULL]
                .iter()
                .map(|tcp| wrist_reach(&shoulder, tcp, &rot))
                .fold(0.0, f64::max)
        };
        let turns = TURNS_DEG.map(f64::to_radians);
        turns
            .iter()
            .copied()
            .find(|&t| worst(t) <= REACH)
            .unwrap_or_else(|| {
                turns
                    .iter()
                    .copied()
                    .min_by(|a, b| worst(*a).total_cmp(&worst(*b)))
                    .unwrap()
            })
    }

    /// The right pointing down, fingers opening along the horizontal `opening`, its approach tipped away from
    /// its base (about `opening`) by the least of TIPS_DEG that keeps its wrist within reach at every one of
    /// `tcps`, else the most.
    fn right_rot(&self, tcps: &[Vector3<f64>], opening: &Vector3<f64>) -> UnitQuaternion<f64> {
        let shoulder = self.shoulder(1);
        let away = tcps[0] - shoulder;
        let away = Vector3::new(away.x, away.y, 0.0);
        let away = (away - opening * opening.dot(&away))
            .try_normalize(1e-9)
            .unwrap_or_else(Vector3::zeros);
        let tipped = |deg: f64| {
            let t = deg.to_radians();
            tool_orientation(-Vector3::z() * t.cos() + away * t.sin(), *opening)
        };
        TIPS_DEG
            .iter()
            .map(|&d| tipped(d))
            .find(|r| tcps.iter().all(|tcp| wrist_reach(&shoulder, tcp, r) <= REACH))
            .unwrap_or_else(|| tipped(TIPS_DEG[TIPS_DEG.len() - 1]))
    }

    /// The horizontal axis across the line from the right's shoulder to `tcp` (tipping about it reaches
    /// farthest).
    fn across_from_right(&self, tcp: &Vector3<f64>) -> Vector3<f64> {
        let d = tcp - self.shoulder(1);
        Vector3::new(-d.y, d.x, 0.0).normalize()
    }

    /// The right's grasp of the item where it lies: the tcp at its centre, fingers opening along the item's
    /// horizontal face axis nearest the axis across the right's reach (at a chest turned by at most π/8 that
    /// is
    /// PerAct2's waypoint3, opening along the root's x, where the item is in front of the right's base),
    /// tipped
    /// as its reach at the pick and at the carry height needs.
    fn item_grasp(&self, inp: &Inputs, carry_z: f64) -> Result<Pose, Unknown> {
        let pose = inp.item.need("the item")?;
        let p = pose.translation.vector;
        let item = pose.rotation;
        let across = self.across_from_right(&p);
        let opening = [Vector3::x(), Vector3::y()]
            .map(|a| item * a)
            .into_iter()
            .max_by(|a, b| a.dot(&across).abs().total_cmp(&b.dot(&across).abs()))
            .unwrap();
        let opening = Vector3::new(opening.x, opening.y, 0.0).normalize();
        Ok((p, self.right_rot(&[p, Vector3::new(p.x, p.y, carry_z)], &opening)))
    }

    /// Where the right releases the item: DROP in the chosen drawer's frame, for the drawer pulled to `q`
    /// (from where it is now, along its joint).
    fn drop_point(&self, inp: &Inputs, q: f64) -> Vector3<f64> {
        let r = inp.drawer_pose.rotation;
        let now = inp.drawer_q;
        // Out from the drawer's middle by PerAct2's 0.085, or, for a drawer pulled out less than 0.225, by
        // the
        // middle of what is open of it: between its front wall (less the cube's half and 1 cm) and the front
        // of
        // the drawer above it (plus the cube's half and 3 cm for the fingers).
        let open_from = DRAWER_ABOVE_FRONT - q + self.item_half + 0.03;
        let open_to = DRAWER_INNER_FRONT - self.item_half - 0.01;
        let out = DROP[1].max((open_from + open_to) / 2.0);
        inp.drawer_pose.translation.vector + r * Vector3::new(DROP[0], out + (q - now), DROP[2])
    }
}

impl Expert for PutItemInDrawerExpert {
    type Inputs = Inputs;
    fn reset(&mut self) {
        self.turn = 0.0;
        self.grasp_q = 0.0;
        self.pick = None;
    }

    /// PerAct2's demonstration, both arms at once, each keypose from the state it starts in: (0) the left
    /// well out before the chest above its top, the right above the item; (1) the left down to the handle's
    /// height, the right closes on the item; (2) the left at its pre-grasp, the right lifts the item; (3)
    /// the left closes on the handle; (4–6) it pulls the drawer along its joint in three steps to 0.225 m,
    /// the right carrying the item over the drawer's release point at the last; (7) the left lets go of the
    /// handle; (8) the left backs off while the right lowers the item into the drawer; (9) the right opens;
    /// (10) the right withdraws.
    fn keypose(&mut self, inp: &Inputs, arms: &Arms, step: u32) -> Result<Option<Action>, Unknown> {
        let q_now = inp.drawer_q;
        let carry_z = inp.chest_z + CARRY_Z;
        if step == 0 {
            self.turn = self.choose_turn(inp);
        }
        let (handle, out, up) = Self::handle(inp);
        let (left_tip, left_now) = (arms.tips[0].translation.vector, arms.tips[0].rotation);
        let (right_tip, right_now) = (arms.tips[1].translation.vector, arms.tips[1].rotation);
        let left_rot = nearest_half_turn(&Self::handle_rot(&out, &up, self.turn), &left_now);
        let approach = left_rot * Vector3::z();
        if step == 3 {
            self.grasp_q = q_now;
        }
        if step == 1 {
            let (p, r) = self.item_grasp(inp, carry_z)?;
            self.pick = Some((p, nearest_half_turn(&r, &right_now)));
        }
        // The pull's keypose k (1..=PULL_STEPS): the handle where the joint at grasp_q + PULL·k/PULL_STEPS
        // puts
        // it, from where it is now along the joint's axis (the tcp holds the bar, so it goes there too).
        let pull = |k: u32| -> ArmKeypose {
            let target_q = self.grasp_q + PULL * k as f64 / PULL_STEPS as f64;
            keypose(handle + out * (target_q - q_now), &left_rot, false)
        };
        // Over the release point at the carry height, and the release point: the fingers opening across the
        // drawer (PerAct2's waypoint5, along the root's x), so that the hand's long side stays parallel to
        // the chest's front while it goes down past the drawers above, tipped as its reach needs.
        let across_drawer = inp.drawer_pose.rotation * Vector3::x();
        let right_at = |tcp: Vector3<f64>| {
            keypose(
                tcp,
                &nearest_half_turn(&self.right_rot(&[tcp], &across_drawer), &right_now),
                false,
            )
        };
        let over = |q: f64| {
            let p = self.drop_point(inp, q);
            Vector3::new(p.x, p.y, carry_z)
        };
        let carry = |(p, r): Pose| keypose(Vector3::new(p.x, p.y, carry_z), &r, false);
        let pick = self.pick;
        let (left, right) = match (step, pick) {
            (0, _) => {
                let (p, r) = self.item_grasp(inp, carry_z)?;
                let out_high = handle - approach * PRE_GRASP_FAR;
                let high = inp.chest_z + CHEST_TOP + ABOVE_CHEST;
                (
                    keypose(Vector3::new(out_high.x, out_high.y, high), &left_rot, true),
                    keypose(
                        p + Vector3::z() * ABOVE_ITEM,
                        &nearest_half_turn(&r, &right_now),
                        true,
                    ),
                )
            }
            (1, Some(pick)) => (
                keypose(handle - approach * PRE_GRASP_FAR, &left_rot, true),
                keypose(pick.0, &pick.1, false),
            ),
            (2, Some(pick)) => (
                keypose(handle - approach * PRE_GRASP, &left_rot, true),
                carry(pick),
            ),
            (3, Some(pick)) => (keypose(handle, &left_rot, false), carry(pick)),
            (4 | 5, Some(pick)) => (pull(step - 3), carry(pick)),
            // The pick is fixed at keypose 1; without it the plan is over (as the expert's `self.pick?` was).
            (1..=5, None) => return Ok(None),
            (6, _) => (pull(3), right_at(over(self.grasp_q + PULL))),
            (7, _) => (keypose(left_tip, &left_now, true), right_at(over(q_now))),
            (8, _) => (
                keypose(
                    left_tip - approach * LEFT_RETREAT[0] + Vector3::z() * LEFT_RETREAT[1],
                    &left_now,
                    true,
                ),
                right_at(self.drop_point(inp, q_now)),
            ),
            (9, _) => (
                keypose(left_tip, &left_now, true),
                keypose(right_tip, &right_now, true),
            ),
            (10, _) => (
                keypose(left_tip, &left_now, true),
                keypose(right_tip + Vector3::z() * RIGHT_RETREAT, &right_now, true),
            ),
            _ => return Ok(None),
        };
        Ok(Some(Action { left, right }))
    }
}

impl Task for PutItemInDrawer {
    /// Three stages, the task's two sub-goals before its success (the instruction's "open the drawer and
    /// place the block inside of it"): the chosen drawer opened (its joint DRAWER_OPENED out, enough for the
    /// cube to go in); then the item held by the right (its attach volume) with the drawer open; then
    /// RLBench's success, the item in that drawer's sensor. The expert takes the item before it pulls the
    /// drawer (both at once, as PerAct2's demonstration), so at the tick the drawer passes DRAWER_OPENED the
    /// second stage holds too; a policy that opens the drawer and drops or never takes the item stands at
    /// the first, one that takes the item but never opens the drawer at none.
    fn stages(&self) -> Vec<Stage> {
        let d = &self.drawers[self.chosen];
        vec![
            (
                "the drawer opened",
                Box::new(JointMoved {
                    qpos_adr: d.qpos_adr,
                    initial: 0.0,
                    delta: DRAWER_OPENED,
                }) as Box<dyn Condition>,
            ),
            (
                "the right holds the item",
                Box::new(held_by(&self.arms[1], self.item_geoms.clone())),
            ),
            (
                "the item in the drawer",
                Box::new(Detected::new(self.item_geoms.clone(), d.sensor)),
            ),
        ]
    }

    fn setup(
        &mut self,
        scene: &mut SceneWriter<'_>,
        rng: &mut ChaCha8Rng,
        variation: u32,
    ) -> Result<Episode> {
        let (root, angle) = place_root(rng, BBOX_MIN, BBOX_MAX, MAX_YAW);
        let rot = yaw(angle);
        scene.place_free(self.chest_joint, root, &rot)?;
        // Every drawer closed (RLBench's model saves them at 0); the item on the chest's top, not re-sampled.
        for d in &self.drawers {
            scene.set_joint(d.joint, 0.0)?;
        }
        let item = root + rot * Vector3::new(ITEM_OFFSET[0], ITEM_OFFSET[1], CHEST_TOP + self.item_half);
        scene.place_free(self.item_joint, item, &rot)?;
        self.chosen = variation as usize;
        self.expert.reset();
        let templates = INSTRUCTIONS.map(|t| t.replace("{o}", OPTIONS[self.chosen]));
        let instruction = choose_instruction(rng, &templates);
        let success = Detected::new(self.item_geoms.clone(), self.drawers[self.chosen].sensor);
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
