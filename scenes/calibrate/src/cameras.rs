//! Camera coverage: the corners of the task box projected through each static camera with the intrinsics
//! and extrinsics the harness hands to policies (`scenes::sim::intrinsics` / `extrinsics`, as one render at
//! home returns them), and what one render at home shows: the share of pixels with no surface (depth 0)
//! and, in scenes with a `ball`, how many pixels of it each camera sees.

use anyhow::Result;
use contract::CameraObservation;
use nalgebra::{Matrix3, Vector3};
use robot::Robot;
use scenes::{ObjKind, RenderSettings, RenderWhat, Sim};
use std::path::Path;

/// The box every static camera must see whole: the task area ±0.3 m around the root (plus 0.05 m toward
/// the robots), from the table top to 0.3 m above it.
pub const BOX_MIN: [f64; 3] = [-0.05, -0.3, 0.752];
pub const BOX_MAX: [f64; 3] = [0.55, 0.3, 1.052];

pub fn box_corners() -> [Vector3<f64>; 8] {
    std::array::from_fn(|i| Vector3::new([BOX_MIN[0], BOX_MAX[0]][i & 1], [BOX_MIN[1], BOX_MAX[1]][(i >> 1) & 1], [BOX_MIN[2], BOX_MAX[2]][(i >> 2) & 1]))
}

/// Pixel coordinates (u right, v down; pixel centres at integers) of a world point, None behind the camera.
pub fn project(view: &CameraObservation, p: &Vector3<f64>) -> Option<(f64, f64)> {
    let e = &view.extrinsics;
    let r = Matrix3::new(e[0][0], e[0][1], e[0][2], e[1][0], e[1][1], e[1][2], e[2][0], e[2][1], e[2][2]);
    let c = r.transpose() * (p - Vector3::new(e[0][3], e[1][3], e[2][3]));
    if c.z <= 0.0 {
        return None;
    }
    let k = &view.intrinsics;
    Some((k[0][0] * c.x / c.z + k[0][2], k[1][1] * c.y / c.z + k[1][2]))
}

/// Distance in pixels from (u, v) to the nearest image edge (the edges lie half a pixel outside the outer
/// pixel centres); negative outside the image.
pub fn edge_margin(view: &CameraObservation, (u, v): (f64, f64)) -> f64 {
    let (w, h) = (view.width as f64, view.height as f64);
    (u + 0.5).min(w - 0.5 - u).min(v + 0.5).min(h - 0.5 - v)
}

#[derive(Clone, Debug)]
pub struct CameraResult {
    pub name: String,
    /// Fixed in the world (not on a hand); only these are held to the box.
    pub fixed: bool,
    pub corners_inside: usize,
    /// Smallest edge margin over the 8 corners, pixels (negative: a corner is outside).
    pub margin_px: f64,
    /// Share of pixels with no surface (depth 0), 0..1.
    pub no_surface: f64,
    /// Pixels of the `ball` geom in the segmentation, when the scene has one.
    pub ball_px: Option<usize>,
    /// Whether the pixel onto which `project` maps the ball's centre shows the ball: a check of the
    /// projection against the renderer (None without a ball, or when the centre projects off the image).
    pub ball_centre_hit: Option<bool>,
}

/// One render of every camera at home, with the ball (its geom id and centre) when the scene has one.
pub struct HomeViews {
    pub views: Vec<CameraObservation>,
    pub ball: Option<(i32, Vector3<f64>)>,
}

/// Renders every camera of `scene` at home (`size`×`size`, depth and segmentation).
pub fn render_home(scene: &Path, size: usize) -> Result<HomeViews> {
    let mut sim = Sim::load(scene, Some(RenderSettings { width: size, height: size, ..RenderSettings::default() }))?;
    let robot = Robot::from_model(&sim.model)?;
    crate::home(&mut sim, &robot)?;
    let state = sim.state()?;
    let ball = sim.model.id(ObjKind::Geom, "ball").ok().map(|g| (g as i32, Vector3::from(state.xpos[sim.model.geom_bodyid[g]])));
    let cams: Vec<usize> = (0..sim.model.ncam).collect();
    let views = sim.render(&cams, RenderWhat { rgb: false, depth: true, segmentation: true })?;
    Ok(HomeViews { views, ball })
}

/// Coverage of each view (see `CameraResult`).
pub fn coverage(home: &HomeViews) -> Vec<CameraResult> {
    let corners = box_corners();
    home.views
        .iter()
        .map(|v| {
            let margins: Vec<f64> = corners.iter().map(|c| project(v, c).map_or(f64::NEG_INFINITY, |px| edge_margin(v, px))).collect();
            CameraResult {
                name: v.name.clone(),
                // The wrist cameras ride on the hands; every other camera of the scene is fixed.
                fixed: !v.name.starts_with("wrist_"),
                corners_inside: margins.iter().filter(|m| **m >= 0.0).count(),
                margin_px: margins.iter().cloned().fold(f64::INFINITY, f64::min),
                no_surface: v.depth.iter().filter(|d| **d == 0.0).count() as f64 / v.depth.len() as f64,
                ball_px: home.ball.map(|(b, _)| v.segmentation.iter().filter(|s| **s == b).count()),
                ball_centre_hit: home.ball.and_then(|(b, c)| project(v, &c).map(|px| (b, px))).and_then(|(b, (u, px_v))| {
                    let (col, row) = (u.round(), px_v.round());
                    let inside = col >= 0.0 && row >= 0.0 && (col as usize) < v.width && (row as usize) < v.height;
                    inside.then(|| v.segmentation[row as usize * v.width + col as usize] == b)
                }),
            }
        })
        .collect()
}

/// `render_home` then `coverage`.
pub fn check(scene: &Path, size: usize) -> Result<Vec<CameraResult>> {
    Ok(coverage(&render_home(scene, size)?))
}
