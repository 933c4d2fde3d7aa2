//! Helpers shared by the tasks' setups and experts: tool orientations and keyposes (nalgebra inside, the
//! policy contract's x,y,z,w quaternion only at `keypose`), uniform draws, spawn sampling in a boundary,
//! instruction choice.

use contract::ArmKeypose;
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
pub use robot::{half_turn, nearest_half_turn};

/// Tool orientation whose z axis (approach) is `approach` and whose y axis (finger opening) is as close to
/// `opening` as orthogonality allows.
pub fn tool_orientation(approach: Vector3<f64>, opening: Vector3<f64>) -> UnitQuaternion<f64> {
    let z = approach.normalize();
    let y = (opening - z * z.dot(&opening)).normalize();
    let x = y.cross(&z);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[
        x, y, z,
    ])))
}

/// MuJoCo's w,x,y,z to the policy's x,y,z,w.
pub fn quat_xyzw(q: &UnitQuaternion<f64>) -> [f64; 4] {
    [q.i, q.j, q.k, q.w]
}

pub fn keypose(pos: Vector3<f64>, rot: &UnitQuaternion<f64>, gripper_open: bool) -> ArmKeypose {
    ArmKeypose {
        position: pos.into(),
        quat_xyzw: quat_xyzw(rot),
        gripper_open,
        ignore_collisions: true,
    }
}

/// Rotation about world z.
pub fn yaw(angle: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), angle)
}

/// Uniform draw in [lo, hi].
pub fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.random::<f64>()
}

/// Height of PerAct2's task roots (every `bimanual_*.ttm` root sits at z = 0.752, 2 mm above the table top).
pub const TASK_ROOT_Z: f64 = 0.752;
/// The table top (PerAct2's scene: 0.7500): objects rest here.
pub const TABLE_TOP: f64 = 0.750;
/// Centre of the task area (the RLBench task roots' nominal position, the workspace centre).
/// The arms' bases (link0, left then right) where `bimanual_panda.xml` stands them (PerAct2's; the scene's
/// own test checks them), for placement checks that run before the episode's scene exists.
pub const ARM_BASES: [[f64; 3]; 2] = [
    [-0.2425672, 0.0222053, 0.7502148],
    [0.7920418, -0.2436097, 0.7502148],
];
/// The Panda's shoulder (joint 2's axis) above its base.
pub const SHOULDER_HEIGHT: f64 = 0.333;
/// The wrist (the last joints' centre) behind the tcp, along the approach.
pub const WRIST_BEHIND_TCP: f64 = 0.21;

/// Distance from arm `arm`'s shoulder to its wrist when its tcp is at `tcp` approaching along `approach`
/// (a unit vector): a grasp is comfortably reachable when this lies in a task's reach band.
pub fn shoulder_to_wrist(arm: usize, tcp: Vector3<f64>, approach: Vector3<f64>) -> f64 {
    let shoulder = Vector3::from(ARM_BASES[arm]) + Vector3::z() * SHOULDER_HEIGHT;
    (tcp - approach * WRIST_BEHIND_TCP - shoulder).norm()
}

pub const TASK_CENTER: [f64; 3] = [0.25, 0.0, TASK_ROOT_Z];
/// RLBench's `workspace` plane, in which `_place_task` samples each task's boundary root. Its size is in the
/// scene file, which is not public; this one is INFERRED from the 100 released lift_ball evaluation starts
/// (PerAct2's released lift_ball test episodes, 3DFA's `peract2_test` set; scenes/mjcf/README.md, "Decoded
/// model facts": the ball's root spans about x 0.10–0.41, y −0.09–0.19 with lift_ball's
/// bounding box, which fits a plane of about 0.60–0.65 × 0.88 m about (0.25, 0)).
pub const WORKSPACE: SpawnBoundary = SpawnBoundary {
    center: [TASK_CENTER[0], TASK_CENTER[1]],
    half: [0.31, 0.44],
};

/// RLBench's `_place_task`: the task's boundary root uniformly in the workspace plane shrunk by the root's
/// model bounding box (`bbox_min`, `bbox_max`: x and y in the root frame, from PerAct2's models), so that a
/// wide task moves less; then a yaw uniform in ±`max_yaw`. Returns the root (at TASK_ROOT_Z) and the yaw.
pub fn place_root(
    rng: &mut ChaCha8Rng,
    bbox_min: [f64; 2],
    bbox_max: [f64; 2],
    max_yaw: f64,
) -> (Vector3<f64>, f64) {
    let w = &WORKSPACE;
    let x = uniform(
        rng,
        w.center[0] - w.half[0] - bbox_min[0],
        w.center[0] + w.half[0] - bbox_max[0],
    );
    let y = uniform(
        rng,
        w.center[1] - w.half[1] - bbox_min[1],
        w.center[1] + w.half[1] - bbox_max[1],
    );
    let a = uniform(rng, -max_yaw, max_yaw);
    (Vector3::new(x, y, TASK_ROOT_Z), a)
}

/// `place_root` for a task turned by up to a full turn: the yaw drawn first, then the root uniform in the
/// workspace plane shrunk by the axis-aligned extent of the model's bounding box turned by that yaw, as
/// RLBench's `SpawnBoundary.sample` keeps a turned object's box inside the plane (`SpawnBoundary::sample`
/// does the same for objects). With small yaws the two differ little; at ±π the unturned box would let the
/// model hang past the plane by its own depth.
pub fn place_root_turned(
    rng: &mut ChaCha8Rng,
    bbox_min: [f64; 2],
    bbox_max: [f64; 2],
    max_yaw: f64,
) -> (Vector3<f64>, f64) {
    let a = uniform(rng, -max_yaw, max_yaw);
    let (c, s) = (a.cos(), a.sin());
    let corners = [
        [bbox_min[0], bbox_min[1]],
        [bbox_min[0], bbox_max[1]],
        [bbox_max[0], bbox_min[1]],
        [bbox_max[0], bbox_max[1]],
    ]
    .map(|[x, y]| [c * x - s * y, s * x + c * y]);
    let lo = [0, 1].map(|i| corners.iter().map(|p| p[i]).fold(f64::MAX, f64::min));
    let hi = [0, 1].map(|i| corners.iter().map(|p| p[i]).fold(f64::MIN, f64::max));
    let w = &WORKSPACE;
    let x = uniform(
        rng,
        w.center[0] - w.half[0] - lo[0],
        w.center[0] + w.half[0] - hi[0],
    );
    let y = uniform(
        rng,
        w.center[1] - w.half[1] - lo[1],
        w.center[1] + w.half[1] - hi[1],
    );
    (Vector3::new(x, y, TASK_ROOT_Z), a)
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
    pub fn sample(
        &self,
        rng: &mut ChaCha8Rng,
        footprint_half: f64,
        max_yaw: f64,
    ) -> (nalgebra::Vector2<f64>, f64) {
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

/// Where the model fixes `body` in the world: its MJCF position, for a body on the world with no joint (a
/// robot's base, welded there). MuJoCo's `xpos` of such a body is that position itself, so an expert built
/// from the model reads what the state would say.
pub fn world_fixed_position(m: &scenes::ModelInfo, body: usize) -> anyhow::Result<Vector3<f64>> {
    let name = m.name(scenes::ObjKind::Body, body);
    anyhow::ensure!(
        m.body_parentid[body] == 0,
        "body {name} is not on the world (its position in the world is not a constant of the model)"
    );
    anyhow::ensure!(
        !m.jnt_bodyid.contains(&body),
        "body {name} has a joint (its position is not fixed)"
    );
    Ok(Vector3::from(m.body_pos[body]))
}
