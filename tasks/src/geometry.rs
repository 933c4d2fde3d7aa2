//! Helpers shared by the tasks' setups and experts: tool orientations and keyposes (nalgebra inside, the
//! policy contract's x,y,z,w quaternion only at `keypose`), uniform draws, spawn sampling in a boundary,
//! instruction choice.

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use contract::ArmKeypose;
use rand::Rng;
pub use robot::nearest_half_turn;
use rand_chacha::ChaCha8Rng;

/// Tool orientation whose z axis (approach) is `approach` and whose y axis (finger opening) is as close to
/// `opening` as orthogonality allows.
pub fn tool_orientation(approach: Vector3<f64>, opening: Vector3<f64>) -> UnitQuaternion<f64> {
    let z = approach.normalize();
    let y = (opening - z * z.dot(&opening)).normalize();
    let x = y.cross(&z);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z])))
}

/// MuJoCo's w,x,y,z to the policy's x,y,z,w.
pub fn quat_xyzw(q: &UnitQuaternion<f64>) -> [f64; 4] {
    [q.i, q.j, q.k, q.w]
}

pub fn keypose(pos: Vector3<f64>, rot: &UnitQuaternion<f64>, gripper_open: bool) -> ArmKeypose {
    ArmKeypose { position: pos.into(), quat_xyzw: quat_xyzw(rot), gripper_open, ignore_collisions: true }
}

/// Rotation about world z.
pub fn yaw(angle: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), angle)
}

/// Uniform draw in [lo, hi].
pub fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.random::<f64>()
}

/// Table top height (PerAct2: every task root sits at z = 0.752).
pub const TABLE_Z: f64 = 0.752;
/// Centre of the task area (the RLBench task roots' position).
pub const TASK_CENTER: [f64; 3] = [0.25, 0.0, TABLE_Z];
/// Half extents of the area in which a task's boundary root is placed (PerAct2's workspace plane size is
/// unknown; this harness chooses ±0.10 m around the task centre).
pub const PLACEMENT_HALF: [f64; 2] = [0.10, 0.10];

/// RLBench's `_place_task`: the task root uniformly in the placement area, yaw uniform in ±`max_yaw` (drawn
/// after the position, as this harness has always drawn it; the faithfulness issue rebases it on
/// `SpawnBoundary` with each task's own bounding box).
pub fn place_root(rng: &mut ChaCha8Rng, max_yaw: f64) -> (Vector3<f64>, f64) {
    let x = uniform(rng, TASK_CENTER[0] - PLACEMENT_HALF[0], TASK_CENTER[0] + PLACEMENT_HALF[0]);
    let y = uniform(rng, TASK_CENTER[1] - PLACEMENT_HALF[1], TASK_CENTER[1] + PLACEMENT_HALF[1]);
    let a = uniform(rng, -max_yaw, max_yaw);
    (Vector3::new(x, y, TABLE_Z), a)
}

/// RLBench's `SpawnBoundary.sample` in a rectangle of the table plane (centre and half extents, world or task
/// frame as the caller keeps them): a yaw uniform in ±`max_yaw` first, then a position uniform in the
/// boundary shrunk by the footprint's rotated extent, so that a square footprint of half side
/// `footprint_half` stays inside it whatever the yaw. Returns (x, y) and the yaw.
pub struct SpawnBoundary {
    pub center: [f64; 2],
    pub half: [f64; 2],
}

impl SpawnBoundary {
    pub fn sample(&self, rng: &mut ChaCha8Rng, footprint_half: f64, max_yaw: f64) -> (nalgebra::Vector2<f64>, f64) {
        let a = uniform(rng, -max_yaw, max_yaw);
        let reach = footprint_half * (a.cos().abs() + a.sin().abs());
        let [cx, cy] = self.center;
        let [hx, hy] = self.half;
        let x = uniform(rng, cx - hx + reach, cx + hx - reach);
        let y = uniform(rng, cy - hy + reach, cy + hy - reach);
        (nalgebra::Vector2::new(x, y), a)
    }
}

/// One of a variation's instruction templates, drawn from the episode's RNG (RLBench's `init_episode`
/// returns them all; the harness records the one drawn).
pub fn choose_instruction(rng: &mut ChaCha8Rng, templates: &[String]) -> String {
    templates[rng.random_range(0..templates.len())].clone()
}
