//! Pose helpers shared by the tasks' setups and experts.

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use contract::ArmKeypose;
use rand::Rng;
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

/// RLBench's `_place_task`: the task root uniformly in the placement area, yaw uniform in ±`max_yaw`.
pub fn place_root(rng: &mut ChaCha8Rng, max_yaw: f64) -> (Vector3<f64>, f64) {
    let x = uniform(rng, TASK_CENTER[0] - PLACEMENT_HALF[0], TASK_CENTER[0] + PLACEMENT_HALF[0]);
    let y = uniform(rng, TASK_CENTER[1] - PLACEMENT_HALF[1], TASK_CENTER[1] + PLACEMENT_HALF[1]);
    let a = uniform(rng, -max_yaw, max_yaw);
    (Vector3::new(x, y, TABLE_Z), a)
}

/// Of a gripper orientation and its half turn about the approach axis (the same parallel-jaw grasp), the
/// one nearer `current`. Asking for that one keeps IK on the arm's present branch instead of sending the
/// wrist half a turn round, which would wrench whatever the gripper holds.
pub fn nearest_half_turn(rot: &UnitQuaternion<f64>, current: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    let turned = rot * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI);
    if rot.angle_to(current) <= turned.angle_to(current) { *rot } else { turned }
}
