//! PerAct2 `bimanual_handover_item` (HO): five 0.04 m cubes in the left arm's half of the table; the left
//! arm picks the one of the variation's colour and hands it to the right. A static workspace: only the
//! cubes are placed, each at a random position and yaw inside RLBench's `handover_item_boundary`.

use crate::geometry::{uniform, TABLE_Z};
use crate::handover::{Handover, HandoverTask, ItemLayout};
use crate::{EpisodeSetup, TaskSpec};
use anyhow::{bail, Result};
use nalgebra::{Vector2, Vector3};
use rand::seq::SliceRandom;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use scenes::{ModelInfo, ObjKind, Robot, Sim};
use std::f64::consts::PI;

pub const SPEC: TaskSpec = TaskSpec { name: "handover_item", abbr: "HO", scene: "handover_item.xml", variations: COLORS.len() as u32, build };

/// RLBench's colour list of this task; variation k gives item0 colour k.
const COLORS: [(&str, [f32; 4]); 5] = [
    ("red", [1.0, 0.0, 0.0, 1.0]),
    ("green", [0.0, 1.0, 0.0, 1.0]),
    ("blue", [0.0, 0.0, 1.0, 1.0]),
    ("yellow", [1.0, 1.0, 0.0, 1.0]),
    ("purple", [0.5, 0.0, 0.5, 1.0]),
];
const INSTRUCTIONS: [&str; 2] = ["bring me the {c} item", "hand over the {c} object"];
const HALF_SIZE: f64 = 0.02;
/// `handover_item_boundary` [TTM]: 0.464 × 0.305 m centred at task-root offset (0, 0.225), the root
/// being static at (0.25, 0).
const BOUNDARY_CENTER: [f64; 2] = [0.25, 0.225];
const BOUNDARY_HALF: [f64; 2] = [0.232, 0.1525];
/// RLBench samples each cube with `min_distance=0.05` and rejects collisions; here two cubes never
/// overlap because their centres are at least the circumscribed diameter apart.
const MIN_DISTANCE: f64 = 0.05;
const MAX_SAMPLES: usize = 1000;
/// The handover: RLBench's left presents at task (−0.03, −0.04, 0.46), the right takes at y −0.03, z 0.47;
/// the cube is held at its centre by both.
const HANDOVER: Handover = Handover { point: Vector3::new(0.22, -0.035, 1.215), pick_above_center: 0.005, take_beyond_center: 0.0 };

struct Cubes {
    joints: [usize; 5],
    geoms: [usize; 5],
}

fn build(m: &ModelInfo, robot: &Robot) -> Result<Box<dyn crate::Task>> {
    let ids = |kind: ObjKind, suffix: &str| -> Result<[usize; 5]> {
        let v = (0..5).map(|i| m.id(kind, &format!("item{i}{suffix}"))).collect::<Result<Vec<_>>>()?;
        Ok(v.try_into().unwrap())
    };
    let bodies = ids(ObjKind::Body, "")?;
    let cubes = Cubes { joints: ids(ObjKind::Joint, "_joint")?, geoms: ids(ObjKind::Geom, "")? };
    let target_geoms = vec![cubes.geoms[0]];
    Ok(Box::new(HandoverTask::new(cubes, HANDOVER, m, robot, bodies[0], target_geoms, bodies[1..].to_vec())?))
}

impl ItemLayout for Cubes {
    fn place(&mut self, sim: &mut Sim, rng: &mut ChaCha8Rng, variation: u32) -> Result<EpisodeSetup> {
        let name = COLORS[variation as usize].0;
        let mut others: Vec<usize> = (0..COLORS.len()).filter(|&c| c != variation as usize).collect();
        others.shuffle(rng);
        for (i, c) in std::iter::once(variation as usize).chain(others).enumerate() {
            sim.set_geom_rgba(self.geoms[i], COLORS[c].1)?;
        }
        let min_distance = MIN_DISTANCE.max(2.0 * HALF_SIZE * 2f64.sqrt());
        let mut placed: Vec<Vector2<f64>> = Vec::new();
        for &joint in &self.joints {
            let (xy, yaw) = sample_cube(rng, &placed, min_distance)?;
            placed.push(xy);
            let q = crate::geometry::yaw(yaw).into_inner();
            sim.set_free_pose(joint, [xy.x, xy.y, TABLE_Z + HALF_SIZE], [q.w, q.i, q.j, q.k])?;
        }
        let instruction = INSTRUCTIONS[rng.random_range(0..INSTRUCTIONS.len())].replace("{c}", name);
        Ok(EpisodeSetup { variation, instruction })
    }
}

/// RLBench's `SpawnBoundary.sample`: yaw uniform in ±π, position uniform with the cube's rotated bounding
/// box inside the boundary, redrawn while it is too close to a cube already placed.
fn sample_cube(rng: &mut ChaCha8Rng, placed: &[Vector2<f64>], min_distance: f64) -> Result<(Vector2<f64>, f64)> {
    for _ in 0..MAX_SAMPLES {
        let yaw = uniform(rng, -PI, PI);
        let extent = HALF_SIZE * (yaw.cos().abs() + yaw.sin().abs());
        let xy = Vector2::from(std::array::from_fn(|a| uniform(rng, BOUNDARY_CENTER[a] - BOUNDARY_HALF[a] + extent, BOUNDARY_CENTER[a] + BOUNDARY_HALF[a] - extent)));
        if placed.iter().all(|p| (p - xy).norm() >= min_distance) {
            return Ok((xy, yaw));
        }
    }
    bail!("no free place for a cube in the handover boundary after {MAX_SAMPLES} samples")
}
