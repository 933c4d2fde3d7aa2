//! PerAct2 `bimanual_handover_item_easy` (HE): one upright red cuboid of 0.04 × 0.04 × 0.08 m in the left
//! arm's half; the left arm picks it near its top and hands it to the right, which takes its lower half.
//! RLBench's boundary root here is the item's own plane, so the placement moves only the item (position
//! and yaw ±22.5°); the handover waypoints stay where they are.

use crate::expert::{Arms, Expert, Unknown};
use crate::geometry::{choose_instruction, place_root, TABLE_TOP};
use crate::handover::{Handover, HandoverExpert, HandoverTask, ItemLayout, Placed};
use crate::TaskSpec;
use anyhow::Result;
use contract::Action;
use nalgebra::Vector3;
use rand_chacha::ChaCha8Rng;
use robot::Robot;
use scenes::{ModelInfo, ObjKind, SceneWriter};

pub const SPEC: TaskSpec = TaskSpec {
    name: "handover_item_easy",
    abbr: "HE",
    scene: "handover_item_easy.xml",
    variations: 1,
    graspables: &["item"],
    build,
};

/// What the expert reads: the item's pose (the handover tasks' shared `Inputs`; no other items here).
pub use crate::handover::Inputs;

const INSTRUCTIONS: [&str; 2] = ["bring me the item", "hand over the object"];
/// The item's offset from its boundary plane's centre [TTM: item (0.0002, 0.2249), plane centre (0, 0.25)].
const ITEM_OFFSET: Vector3<f64> = Vector3::new(0.0002, -0.0251, 0.0);
/// RLBench's boundary root here is the plane `handover_item_boundary` (0.4644 × 0.3051): its centre is
/// sampled in the workspace shrunk by the plane's half sizes (RLBench's
/// `rlbench/bimanual_tasks/bimanual_handover_item_easy.py`
/// and `Scene._place_task` in `rlbench/backend/scene.py`, markusgrotz/RLBench@8af748c5).
const PLANE_MIN: [f64; 2] = [-0.2322, -0.15255];
const PLANE_MAX: [f64; 2] = [0.2322, 0.15255];
const MAX_YAW: f64 = 22.5 * std::f64::consts::PI / 180.0;
/// PerAct2 hands over at task z 0.31. The left holds the cuboid 2 cm below its top (pads clear of the
/// table when picking), which leaves the far half free for the right, whose pads centre 2 cm past the
/// cuboid's centre.
const HANDOVER: Handover = Handover {
    point: Vector3::new(0.22, -0.035, TABLE_TOP + 0.31),
    pick_above_center: 0.02,
    take_beyond_center: 0.02,
};

/// The expert: the handover tasks' shared one, at this task's handover point and grasps.
pub struct HandoverItemEasyExpert(HandoverExpert);

impl HandoverItemEasyExpert {
    pub fn new(m: &ModelInfo) -> Result<HandoverItemEasyExpert> {
        Ok(HandoverItemEasyExpert(HandoverExpert::new(HANDOVER, m)?))
    }
}

impl Expert for HandoverItemEasyExpert {
    type Inputs = Inputs;
    fn reset(&mut self) {
        self.0.reset()
    }
    fn keypose(&mut self, inputs: &Inputs, arms: &Arms, step: u32) -> Result<Option<Action>, Unknown> {
        self.0.keypose(inputs, arms, step)
    }
}

struct Cuboid {
    joint: usize,
    /// Half height of the upright cuboid (from the MJCF).
    half_height: f64,
}

fn build(m: &ModelInfo, robot: &Robot) -> Result<Box<dyn crate::Task>> {
    let item = m.id(ObjKind::Body, "item")?;
    let layout = Cuboid {
        joint: m.id(ObjKind::Joint, "item_joint")?,
        half_height: m.geom_size_of("item")?[2],
    };
    Ok(Box::new(HandoverTask::new(
        layout,
        HANDOVER,
        m,
        robot,
        item,
        vec![m.id(ObjKind::Geom, "item")?],
        Vec::new(),
    )?))
}

impl ItemLayout for Cuboid {
    fn place(
        &mut self,
        scene: &mut SceneWriter<'_>,
        rng: &mut ChaCha8Rng,
        _variation: u32,
    ) -> Result<Placed> {
        let (root, yaw) = place_root(rng, PLANE_MIN, PLANE_MAX, MAX_YAW);
        let center = Vector3::new(root.x, root.y, TABLE_TOP + self.half_height)
            + crate::geometry::yaw(yaw) * ITEM_OFFSET;
        scene.place_free(self.joint, center, &crate::geometry::yaw(yaw))?;
        let instruction = choose_instruction(rng, &INSTRUCTIONS.map(String::from));
        Ok(Placed {
            variation: 0,
            instruction,
        })
    }
}
