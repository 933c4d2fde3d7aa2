//! Building a policy's camera views from the simulator: rendered views, the depth stage, point clouds.
//! (Proprioception is the robot's: `robot::Robot::arm_states`.)

pub use crate::records::{ALL_CAMERAS, DEFAULT_CAMERAS};
use anyhow::Result;
use contract::{CameraObservation, DepthMask};
use depth::{DepthStage, Seeds};
use policy::repair::{repair_camera, Repair};
use records::DepthError;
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
pub fn render_cameras(
    sim: &mut Sim,
    cameras: &[usize],
    segmentation: bool,
    timer: &mut Timer,
) -> Result<Vec<CameraObservation>> {
    observe_cameras(sim, cameras, segmentation, None, timer)
}

/// Renders the cameras, degrades their depth with the corruption stage when one is given (with the seeds of
/// this step, `corruption::StepKey`), then back-projects each (final) depth image once. Segmentation the
/// stage needed but the policy did not ask
/// for (`segmentation` false) is rendered for the stage and dropped afterwards.
pub fn observe_cameras(
    sim: &mut Sim,
    cameras: &[usize],
    segmentation: bool,
    depth: Option<(&DepthStage, &Seeds<'_>)>,
    timer: &mut Timer,
) -> Result<Vec<CameraObservation>> {
    let _t = timer.start(Stage::Render);
    let stage_needs_seg = depth.is_some_and(|(d, _)| d.needs_segmentation());
    let mut views = sim.render(
        cameras,
        RenderWhat {
            rgb: true,
            depth: true,
            segmentation: segmentation || stage_needs_seg,
        },
    )?;
    if let Some((stage, seeds)) = depth {
        stage.apply(&mut views, seeds)?;
        if !segmentation {
            views.iter_mut().for_each(|v| v.segmentation = Vec::new());
        }
    }
    views.iter_mut().for_each(CameraObservation::compute_point_cloud);
    Ok(views)
}

/// A hook that sees the views as rendered, before the depth corruption (a recording's clean depth).
pub type CleanViews<'a> = dyn FnMut(&[CameraObservation]) -> Result<()> + 'a;

/// The name of the mask `observe_policy_views` adds to a repaired view: the pixels the repair filled (invalid
/// after the corruption, valid after the repair). External policies get it as `mask_repaired`.
pub const REPAIRED_MASK: &str = "repaired";

/// The views a policy sees: rendered, corrupted by the stage when one is given (as `observe_cameras`), then
/// repaired with `repair` (`policy::repair::repair_camera`: every invalid pixel filled, the point cloud
/// back-projected from the repaired depth; the corruption masks kept, plus `REPAIRED_MASK`). Also returns the
/// error of the depth the policy gets against the clean render of the same views (`records::DepthError`).
/// `clean`, when given, sees the views as rendered, before the corruption (a recording's clean depth).
pub fn observe_policy_views(
    sim: &mut Sim,
    cameras: &[usize],
    segmentation: bool,
    depth: Option<(&DepthStage, &Seeds<'_>)>,
    repair: &Repair,
    clean_hook: Option<&mut CleanViews<'_>>,
    timer: &mut Timer,
) -> Result<(Vec<CameraObservation>, DepthError)> {
    let _t = timer.start(Stage::Render);
    let stage_needs_seg = depth.is_some_and(|(d, _)| d.needs_segmentation());
    let mut views = sim.render(
        cameras,
        RenderWhat {
            rgb: true,
            depth: true,
            segmentation: segmentation || stage_needs_seg,
        },
    )?;
    if let Some(watch) = clean_hook {
        watch(&views)?;
    }
    let clean: Vec<Vec<f32>> = views.iter().map(|v| v.depth.clone()).collect();
    if let Some((stage, seeds)) = depth {
        stage.apply(&mut views, seeds)?;
        if !segmentation {
            views.iter_mut().for_each(|v| v.segmentation = Vec::new());
        }
    }
    let mut err = DepthError::default();
    for (v, clean) in views.iter_mut().zip(&clean) {
        let valid = |z: f32| z > 0.0 && z.is_finite();
        let missing: Vec<bool> = v.depth.iter().map(|&z| !valid(z)).collect();
        if *repair == Repair::None {
            v.compute_point_cloud();
        } else {
            repair_camera(v, repair);
            let filled = missing
                .iter()
                .zip(&v.depth)
                .map(|(&m, &z)| m && valid(z))
                .collect();
            v.masks.push(DepthMask {
                name: REPAIRED_MASK.into(),
                pixels: filled,
            });
        }
        err.views += 1;
        err.pixels += clean.len() as u64;
        for (i, &truth) in clean.iter().enumerate() {
            if !valid(truth) {
                continue;
            }
            let seen = v.depth[i];
            let e = if valid(seen) {
                (seen as f64 - truth as f64).abs()
            } else {
                truth as f64
            };
            err.all.add(e);
            if missing[i] {
                err.miss.add(e);
            } else {
                err.obs.add(e);
            }
        }
    }
    Ok((views, err))
}
