//! Building a policy's observation from the simulator: rendered views with point clouds, proprioception.

use crate::timing::{Stage, Timer};
use anyhow::Result;
use policy::{ArmState, CameraObservation};
use scenes::{ObjKind, RenderWhat, Robot, Sim, SimState};

/// The six PerAct2 cameras; 3DFA and MV-Actor use the first three.
pub const ALL_CAMERAS: &[&str] = &["front", "wrist_left", "wrist_right", "overhead", "over_shoulder_left", "over_shoulder_right"];
pub const DEFAULT_CAMERAS: &[&str] = &["front", "wrist_left", "wrist_right"];

/// Resolves camera names to ids, with an error listing the valid names.
pub fn camera_ids(sim: &Sim, names: &[String]) -> Result<Vec<usize>> {
    names
        .iter()
        .map(|n| {
            if !ALL_CAMERAS.contains(&n.as_str()) {
                anyhow::bail!("unknown camera `{n}` (valid: {})", ALL_CAMERAS.join(", "));
            }
            sim.model.id(ObjKind::Camera, n)
        })
        .collect()
}

/// Renders the cameras and back-projects each depth image into a world-frame point cloud.
pub fn render_cameras(sim: &mut Sim, cameras: &[usize], segmentation: bool, timer: &mut Timer) -> Result<Vec<CameraObservation>> {
    let _t = timer.start(Stage::Render);
    let mut views = sim.render(cameras, RenderWhat { rgb: true, depth: true, segmentation })?;
    views.iter_mut().for_each(CameraObservation::compute_point_cloud);
    Ok(views)
}

/// Both arms' tool pose and measured gripper state, [left, right].
pub fn arm_states(robot: &Robot, s: &SimState) -> [ArmState; 2] {
    std::array::from_fn(|i| {
        let arm = &robot.arms[i];
        let q = arm.tcp_quat(s);
        ArmState { position: arm.tcp_pos(s).into(), quat_xyzw: [q.i, q.j, q.k, q.w], gripper_open: arm.gripper_is_open(&s.qpos) }
    })
}
