//! PerAct2 `bimanual_handover_item` (HO): five 0.04 m cubes in the left arm's half of the table; the left
//! arm picks the one of the variation's colour and hands it to the right. A static workspace: only the
//! cubes are placed, each at a random position and yaw inside RLBench's `handover_item_boundary`.

use crate::expert::{Arms, Expert, Unknown};
use crate::geometry::{choose_instruction, SpawnBoundary, TABLE_TOP};
use crate::handover::{Handover, HandoverExpert, HandoverTask, ItemLayout, Placed};
use crate::TaskSpec;
use anyhow::{bail, Result};
use contract::Action;
use nalgebra::{Vector2, Vector3};
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use robot::Robot;
use scenes::{ModelInfo, ObjKind, SceneWriter};
use std::f64::consts::PI;

pub const SPEC: TaskSpec = TaskSpec {
    name: "handover_item",
    abbr: "HO",
    scene: "handover_item.xml",
    variations: COLORS.len() as u32,
    graspables: &["item0", "item1", "item2", "item3", "item4"],
    build,
};

/// What the expert reads: the item's pose and the four other cubes' (the handover tasks' shared `Inputs`).
pub use crate::handover::Inputs;

/// RLBench's colour list of this task (names and RGBA); variation k gives item0 colour k. The names and
/// their colours are the task's vocabulary: what an instruction's colour word means.
pub const COLORS: [(&str, [f32; 4]); 5] = [
    ("red", [1.0, 0.0, 0.0, 1.0]),
    ("green", [0.0, 1.0, 0.0, 1.0]),
    ("blue", [0.0, 0.0, 1.0, 1.0]),
    ("yellow", [1.0, 1.0, 0.0, 1.0]),
    ("purple", [0.5, 0.0, 0.5, 1.0]),
];
const INSTRUCTIONS: [&str; 2] = ["bring me the {c} item", "hand over the {c} object"];
/// `handover_item_boundary` [TTM]: 0.464 × 0.305 m centred at task-root offset (0, 0.225), the root
/// being static at (0.25, 0).
const BOUNDARY: SpawnBoundary = SpawnBoundary {
    center: [0.25, 0.225],
    half: [0.232, 0.1525],
};
/// RLBench samples each cube with `min_distance=0.05` and rejects collisions; here two cubes never
/// overlap because their centres are at least the circumscribed diameter apart.
const MIN_DISTANCE: f64 = 0.05;
const MAX_SAMPLES: usize = 1000;
/// The handover: RLBench's left presents at task (−0.03, −0.04, 0.46), the right takes at y −0.03, z 0.47;
/// the cube is held at its centre by both.
const HANDOVER: Handover = Handover {
    point: Vector3::new(0.22, -0.035, 1.215),
    pick_above_center: 0.005,
    take_beyond_center: 0.0,
};

/// The expert: the handover tasks' shared one, at this task's handover point and grasps.
pub struct HandoverItemExpert(HandoverExpert);

impl HandoverItemExpert {
    pub fn new(m: &ModelInfo) -> Result<HandoverItemExpert> {
        Ok(HandoverItemExpert(HandoverExpert::new(HANDOVER, m)?))
    }
}

impl Expert for HandoverItemExpert {
    type Inputs = Inputs;
    fn reset(&mut self) {
        self.0.reset()
    }
    fn keypose(&mut self, inputs: &Inputs, arms: &Arms, step: u32) -> Result<Option<Action>, Unknown> {
        self.0.keypose(inputs, arms, step)
    }
}

struct Cubes {
    joints: [usize; 5],
    geoms: [usize; 5],
    /// The cubes' half side (from the MJCF; all five are alike).
    half_size: f64,
}

fn build(m: &ModelInfo, robot: &Robot) -> Result<Box<dyn crate::Task>> {
    let ids = |kind: ObjKind, suffix: &str| -> Result<[usize; 5]> {
        let v = (0..5)
            .map(|i| m.id(kind, &format!("item{i}{suffix}")))
            .collect::<Result<Vec<_>>>()?;
        Ok(v.try_into().unwrap())
    };
    let bodies = ids(ObjKind::Body, "")?;
    let geoms = ids(ObjKind::Geom, "")?;
    let cubes = Cubes {
        joints: ids(ObjKind::Joint, "_joint")?,
        geoms,
        half_size: m.geom_size[geoms[0]][0],
    };
    let target_geoms = vec![cubes.geoms[0]];
    Ok(Box::new(HandoverTask::new(
        cubes,
        HANDOVER,
        m,
        robot,
        bodies[0],
        target_geoms,
        bodies[1..].to_vec(),
    )?))
}

impl ItemLayout for Cubes {
    fn place(&mut self, scene: &mut SceneWriter<'_>, rng: &mut ChaCha8Rng, variation: u32) -> Result<Placed> {
        let name = COLORS[variation as usize].0;
        let mut others: Vec<usize> = (0..COLORS.len()).filter(|&c| c != variation as usize).collect();
        others.shuffle(rng);
        for (i, c) in std::iter::once(variation as usize).chain(others).enumerate() {
            scene.set_geom_rgba(self.geoms[i], COLORS[c].1)?;
        }
        let min_distance = MIN_DISTANCE.max(2.0 * self.half_size * 2f64.sqrt());
        let mut placed: Vec<Vector2<f64>> = Vec::new();
        for &joint in &self.joints {
            let (xy, yaw) = sample_cube(rng, &placed, min_distance, self.half_size)?;
            placed.push(xy);
            scene.place_free(
                joint,
                Vector3::new(xy.x, xy.y, TABLE_TOP + self.half_size),
                &crate::geometry::yaw(yaw),
            )?;
        }
        let templates = INSTRUCTIONS.map(|t| t.replace("{c}", name));
        Ok(Placed {
            variation,
            instruction: choose_instruction(rng, &templates),
        })
    }
}

/// RLBench's `SpawnBoundary.sample` (yaw in ±π, the cube's rotated footprint inside the boundary), redrawn
/// while it is too close to a cube already placed.
fn sample_cube(
    rng: &mut ChaCha8Rng,
    placed: &[Vector2<f64>],
    min_distance: f64,
    half_size: f64,
) -> Result<(Vector2<f64>, f64)> {
    for _ in 0..MAX_SAMPLES {
        let (xy, yaw) = BOUNDARY.sample(rng, half_size, PI);
        if placed.iter().all(|p| (p - xy).norm() >= min_distance) {
            return Ok((xy, yaw));
        }
    }
    bail!("no free place for a cube in the handover boundary after {MAX_SAMPLES} samples")
}
