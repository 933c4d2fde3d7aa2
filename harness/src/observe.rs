//! Building a policy's camera views from the simulator: rendered views, the depth stage, point clouds.
//! (Proprioception is the robot's: `robot::Robot::arm_states`.)

pub use crate::records::{ALL_CAMERAS, DEFAULT_CAMERAS};
use anyhow::Result;
use contract::CameraObservation;
use depth::{DepthStage, Seeds};
use robot::{Stage, Timer};
use scenes::{ObjKind, RenderWhat, Sim};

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
    observe_cameras(sim, cameras, segmentation, None, timer)
}

/// Renders the cameras, degrades their depth with the corruption stage when one is given (with the seeds of
/// this step, `corruption::StepKey`), then back-projects each (final) depth image once. Segmentation the stage needed but the policy did not ask
/// for (`segmentation` false) is rendered for the stage and dropped afterwards.
pub fn observe_cameras(sim: &mut Sim, cameras: &[usize], segmentation: bool, depth: Option<(&DepthStage, &Seeds<'_>)>, timer: &mut Timer) -> Result<Vec<CameraObservation>> {
    observe_cameras_watched(sim, cameras, segmentation, depth, None, timer)
}

/// A hook that sees the views as rendered, before the depth corruption (a recording's clean depth).
pub type CleanViews<'a> = dyn FnMut(&[CameraObservation]) -> Result<()> + 'a;

/// `observe_cameras`, showing the rendered views to `clean` before the corruption stage changes them.
pub fn observe_cameras_watched(
    sim: &mut Sim,
    cameras: &[usize],
    segmentation: bool,
    depth: Option<(&DepthStage, &Seeds<'_>)>,
    clean: Option<&mut CleanViews<'_>>,
    timer: &mut Timer,
) -> Result<Vec<CameraObservation>> {
    let _t = timer.start(Stage::Render);
    let stage_needs_seg = depth.is_some_and(|(d, _)| d.needs_segmentation());
    let mut views = sim.render(cameras, RenderWhat { rgb: true, depth: true, segmentation: segmentation || stage_needs_seg })?;
    if let Some(watch) = clean {
        watch(&views)?;
    }
    if let Some((stage, seeds)) = depth {
        stage.apply(&mut views, seeds)?;
        if !segmentation {
            views.iter_mut().for_each(|v| v.segmentation = Vec::new());
        }
    }
    views.iter_mut().for_each(CameraObservation::compute_point_cloud);
    Ok(views)
}
