//! PerAct2 `bimanual_dual_push_buttons` (DB): three buttons whose base colours name the variation; the
//! right arm presses button0 (in the right half), the left arm button1 (in the left half), button2 is a
//! distractor. Success is RLBench's ordered, latched condition set: button0 registers first or together
//! with button1.

use crate::conditions::{Condition, JointMoved, Ordered};
use crate::expert::{oracle_keypose, Arms, Expert, ExpertInputs, Field, Unknown, Value};
use crate::geometry::{
    choose_instruction, keypose, nearest_half_turn, tool_orientation, SpawnBoundary, TABLE_TOP, TASK_CENTER,
};
use crate::{Episode, Stage, Task, TaskSpec};
use anyhow::Result;
use contract::Action;
use nalgebra::{UnitQuaternion, Vector3};
use rand_chacha::ChaCha8Rng;
use robot::Robot;
use scenes::{ModelInfo, ObjKind, SceneWriter, SimState};
use std::f64::consts::PI;

pub const SPEC: TaskSpec = TaskSpec {
    name: "dual_push_buttons",
    abbr: "DB",
    scene: "dual_push_buttons.xml",
    variations: 50,
    graspables: &[],
    build,
};

/// PerAct2's base colours, by name and RGB albedo (its list omits red, the colour of every cap).
pub const COLOURS: [(&str, [f32; 3]); 18] = [
    ("maroon", [0.5, 0.0, 0.0]),
    ("green", [0.0, 0.5, 0.0]),
    ("blue", [0.0, 0.0, 1.0]),
    ("navy", [0.0, 0.0, 0.5]),
    ("yellow", [1.0, 1.0, 0.0]),
    ("cyan", [0.0, 1.0, 1.0]),
    ("magenta", [1.0, 0.0, 1.0]),
    ("silver", [0.75, 0.75, 0.75]),
    ("gray", [0.5, 0.5, 0.5]),
    ("orange", [1.0, 0.5, 0.0]),
    ("olive", [0.5, 0.5, 0.0]),
    ("purple", [0.5, 0.0, 0.5]),
    ("teal", [0.0, 0.5, 0.5]),
    ("azure", [0.0, 0.5, 1.0]),
    ("violet", [0.5, 0.0, 1.0]),
    ("rose", [1.0, 0.0, 0.5]),
    ("black", [0.0, 0.0, 0.0]),
    ("white", [1.0, 1.0, 1.0]),
];

/// The base colours (indices into COLOURS) of buttons 0, 1, 2 in each variation. PerAct2 draws them with
/// `np.random.default_rng(variation).choice(colours, 3, replace=False)`; this table is that draw, made with
/// numpy 2.4.6 as `[list(np.random.default_rng(v).choice(18, 3, replace=False)) for v in range(50)]` (the
/// same indices), so variation v shows the colours it shows in PerAct2.
const VARIATION_COLOURS: [[usize; 3]; 50] = [
    [10, 9, 13],
    [8, 7, 13],
    [4, 1, 13],
    [1, 3, 12],
    [11, 15, 16],
    [13, 10, 0],
    [7, 17, 9],
    [15, 10, 12],
    [5, 11, 4],
    [14, 17, 6],
    [4, 16, 12],
    [2, 14, 16],
    [4, 9, 17],
    [16, 14, 17],
    [11, 2, 14],
    [11, 14, 12],
    [8, 14, 9],
    [14, 1, 11],
    [14, 6, 3],
    [7, 9, 6],
    [14, 17, 4],
    [6, 4, 13],
    [11, 6, 12],
    [7, 0, 11],
    [6, 13, 5],
    [2, 15, 8],
    [8, 9, 13],
    [3, 11, 0],
    [10, 14, 3],
    [10, 14, 0],
    [13, 1, 4],
    [17, 15, 8],
    [15, 14, 2],
    [14, 6, 7],
    [0, 1, 2],
    [1, 14, 5],
    [7, 6, 3],
    [17, 2, 11],
    [8, 5, 3],
    [15, 4, 8],
    [12, 8, 0],
    [10, 16, 14],
    [11, 1, 13],
    [7, 11, 8],
    [14, 2, 10],
    [14, 13, 9],
    [3, 15, 8],
    [12, 1, 9],
    [2, 8, 6],
    [15, 0, 6],
];

/// Height of the top plate's surface above the table at rest (base 0.021, travel gap 0.01, wrap 0.01,
/// plate 0.0017; see the MJCF).
const PLATE_TOP: f64 = 0.0427;
/// A joint counts as pressed past this travel (RLBench's JointCondition(joint, 0.001)).
const PRESSED: f64 = 0.001;
/// Spawn boundaries in the task frame (the workspace is static, so the root stays at the task centre):
/// centre y and half extents. PerAct2's `_right` is 0.516 × 0.407 at y −0.2, `_left` the same at y +0.225,
/// the full one 0.516 × 0.678 (its centre is not recorded; this harness centres it on the task).
const RIGHT_BOUNDARY: SpawnBoundary = SpawnBoundary {
    center: [0.0, -0.2],
    half: [0.258, 0.2035],
};
const LEFT_BOUNDARY: SpawnBoundary = SpawnBoundary {
    center: [0.0, 0.225],
    half: [0.258, 0.2035],
};
const FULL_BOUNDARY: SpawnBoundary = SpawnBoundary {
    center: [0.0, 0.0],
    half: [0.258, 0.339],
};
/// The distractor is redrawn until its base cannot overlap the other two (centres at least the base's
/// diagonal apart). PerAct2 samples it without checking, which can interpenetrate its static buttons;
/// here bases are bodies, and overlapping ones would push each other apart or cover a plate.
const MIN_DISTRACTOR_DISTANCE: f64 = 0.1 * std::f64::consts::SQRT_2;
const MAX_DRAWS: usize = 1000;
/// How far the closed fingertips reach beyond the tool centre point along the approach: RLBench's tip frame
/// sits 0.2169 m out along joint 7's axis, the pads' tips 0.2204 (hand 0.107, finger 0.0584, pad tip 0.055;
/// bimanual_panda.xml).
const FINGERTIP: f64 = 0.0035;
/// Expert: fingertips this far above the plate before pressing (tcp 0.086 above the table; PerAct2's
/// waypoint0/1: its tip 0.083 above the button's origin, 0.094 above the table), then this far below the
/// plate's rest height (within the 0.01 m travel, six times the 1 mm that counts as pressed).
const HOVER: f64 = 0.04;
const PRESS_DEPTH: f64 = 0.006;

/// What the expert reads: the caps of the two buttons the instruction names, in its order: the first
/// (button0, in the right half: the right arm's), then the second (button1, the left's). It uses their x
/// and y; the press heights are from the table.
#[derive(Clone, Debug, PartialEq)]
pub struct Inputs {
    pub caps: [Vector3<f64>; 2],
}

impl ExpertInputs for Inputs {
    fn fields(&self) -> Vec<Field> {
        vec![
            Field::new("first named button's cap", Value::Horizontal(self.caps[0])),
            Field::new("second named button's cap", Value::Horizontal(self.caps[1])),
        ]
    }
}

/// The expert: both grippers closed above their buttons' caps, then pressing them together. It needs no
/// model facts beyond the constants here.
pub struct DualPushButtonsExpert;

impl DualPushButtonsExpert {
    pub fn new(_m: &ModelInfo) -> Result<DualPushButtonsExpert> {
        Ok(DualPushButtonsExpert)
    }
}

struct DualPushButtons {
    button_joints: [usize; 3],
    base_geoms: [usize; 3],
    cap_bodies: [usize; 3],
    /// qpos addresses of the caps' travel joints.
    travel_adr: [usize; 3],
    /// Half extents of a button's base block (from the MJCF; all three are alike).
    base_half: [f64; 3],
    expert: DualPushButtonsExpert,
    robot: Robot,
}

fn build(m: &ModelInfo, robot: &Robot) -> Result<Box<dyn Task>> {
    let ids = |kind: ObjKind, part: &str| -> Result<[usize; 3]> {
        let id = |i: usize| m.id(kind, &format!("button{i}_{part}"));
        Ok([id(0)?, id(1)?, id(2)?])
    };
    let base_geoms = ids(ObjKind::Geom, "base")?;
    Ok(Box::new(DualPushButtons {
        button_joints: ids(ObjKind::Joint, "free")?,
        base_geoms,
        cap_bodies: ids(ObjKind::Body, "cap")?,
        travel_adr: ids(ObjKind::Joint, "joint")?.map(|j| m.jnt_qposadr[j]),
        base_half: m.geom_size[base_geoms[0]],
        expert: DualPushButtonsExpert::new(m)?,
        robot: robot.clone(),
    }))
}

impl DualPushButtons {
    /// The oracle's reading of the expert's inputs: button0's and button1's caps (the instruction names
    /// their colours in that order).
    fn read(&self, state: &SimState) -> Inputs {
        Inputs {
            caps: [0, 1].map(|i| Vector3::from(state.xpos[self.cap_bodies[i]])),
        }
    }
}

/// button0 pressed, then button1 (or both at once): RLBench's ConditionSet([joint0, joint1], order_matters).
fn pressed_in_order(travel_adr: [usize; 3]) -> Ordered {
    let pressed = |i: usize| -> Box<dyn Condition> {
        Box::new(JointMoved {
            qpos_adr: travel_adr[i],
            initial: 0.0,
            delta: PRESSED,
        })
    };
    Ordered::new(vec![pressed(0), pressed(1)])
}

impl Task for DualPushButtons {
    /// Two stages: the first button pressed, then both in order (the success condition).
    fn stages(&self) -> Vec<Stage> {
        let first = JointMoved {
            qpos_adr: self.travel_adr[0],
            initial: 0.0,
            delta: PRESSED,
        };
        vec![
            ("the first button pressed", Box::new(first)),
            (
                "both buttons pressed in order",
                Box::new(pressed_in_order(self.travel_adr)),
            ),
        ]
    }

    fn setup(
        &mut self,
        scene: &mut SceneWriter<'_>,
        rng: &mut ChaCha8Rng,
        variation: u32,
    ) -> Result<Episode> {
        let colours = VARIATION_COLOURS[variation as usize];
        for (geom, c) in self.base_geoms.iter().zip(colours) {
            let [r, g, b] = COLOURS[c].1;
            scene.set_geom_rgba(*geom, [r, g, b, 1.0])?;
        }
        // Task-frame (x, y) and yaw of each base, kept inside its boundary whatever the yaw.
        let draw_in =
            |rng: &mut ChaCha8Rng, boundary: &SpawnBoundary| boundary.sample(rng, self.base_half[0], PI);
        let right = draw_in(rng, &RIGHT_BOUNDARY);
        let left = draw_in(rng, &LEFT_BOUNDARY);
        let mut distractor = draw_in(rng, &FULL_BOUNDARY);
        let mut draws = 1;
        while [right.0, left.0]
            .iter()
            .any(|p| (p - distractor.0).norm() < MIN_DISTRACTOR_DISTANCE)
        {
            anyhow::ensure!(
                draws < MAX_DRAWS,
                "no place for the distractor button after {MAX_DRAWS} draws"
            );
            distractor = draw_in(rng, &FULL_BOUNDARY);
            draws += 1;
        }
        for (joint, (p, a)) in self.button_joints.iter().zip([right, left, distractor]) {
            let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), a);
            let pos = Vector3::new(
                TASK_CENTER[0] + p.x,
                TASK_CENTER[1] + p.y,
                TABLE_TOP + self.base_half[2],
            );
            scene.place_free(*joint, pos, &rot)?;
        }
        let (c0, c1) = (COLOURS[colours[0]].0, COLOURS[colours[1]].0);
        let templates = [
            format!("push the {c0} and the {c1} buttons"),
            format!("press the {c0} and the {c1} buttons"),
            // PerAct2's template, its doubled "the" included.
            format!("push down the buttons with the {c0} and the the {c1} base"),
        ];
        let instruction = choose_instruction(rng, &templates);
        Ok(Episode {
            variation,
            instruction,
            success: Box::new(pressed_in_order(self.travel_adr)),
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

impl Expert for DualPushButtonsExpert {
    type Inputs = Inputs;
    /// PerAct2's two zipped steps: both grippers close above their buttons, then both descend and press.
    fn keypose(&mut self, inputs: &Inputs, arms: &Arms, step: u32) -> Result<Option<Action>, Unknown> {
        let above = match step {
            0 => HOVER,
            1 => -PRESS_DEPTH,
            _ => return Ok(None),
        };
        // Placed over each cap where it is now (a base nudged by the approach is still pressed centrally).
        let over = |i: usize| {
            let mut p = inputs.caps[i];
            p.z = TABLE_TOP + PLATE_TOP + FINGERTIP + above;
            p
        };
        // Pointing down. The closed fingertips are a small pad, so the opening axis matters only for the
        // hands:
        // a hand is 0.2 m long along it and 0.063 m across. PerAct2's waypoints open along world y; here the
        // fingers open along x, so the two hands lie side by side with their narrow sides facing across y,
        // and two buttons near the middle line (their centres are at least 0.118 m apart in y) cannot bring
        // the hands into each other. Each arm gets the half turn nearest its present orientation.
        let down = tool_orientation(-Vector3::z(), Vector3::x());
        let rot = |arm: usize| nearest_half_turn(&down, &arms.tips[arm].rotation);
        Ok(Some(Action {
            right: keypose(over(0), &rot(1), false),
            left: keypose(over(1), &rot(0), false),
        }))
    }
}
