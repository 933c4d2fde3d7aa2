//! Camera coverage: the task box projected through each static camera with the intrinsics and extrinsics
//! the harness hands to policies (`scenes::sim::intrinsics` / `extrinsics`, as one render at home returns
//! them), and what one render at home shows: how much of the table area under the box is in view and
//! visible (not hidden by the arms or objects), the share of pixels with no surface (depth 0) and, in scenes
//! with a `ball`, how many pixels of it each camera sees.

use anyhow::Result;
use contract::CameraObservation;
use nalgebra::{Matrix3, Vector3};
use robot::Robot;
use scenes::{ObjKind, RenderSettings, RenderWhat, Sim};
use std::path::Path;

/// The box that matters: where the tasks' objects lie and are worked, from the table top (0.750) to 0.3 m
/// above it. x 0.0…0.5 is the task root (0.25) ±0.25, between the two bases; y ±0.35 covers the objects'
/// model positions (push_box's box at −0.22 with its target at +0.30, pick_plate's plate at −0.31, the
/// handover items at +0.225…+0.35) and the placement ranges inferred from PerAct2's released lift_ball
/// test starts (scenes/mjcf/README.md, "Decoded model facts").
pub const BOX_MIN: [f64; 3] = [0.0, -0.35, 0.75];
pub const BOX_MAX: [f64; 3] = [0.5, 0.35, 1.05];
/// The table area (the box's bottom face) is sampled on this grid (x, y) for the in-view and visible shares.
const AREA_GRID: [usize; 2] = [21, 29];
/// A table-area point is visible when the depth rendered at its pixel is within this of its own depth.
const VISIBLE_TOL: f64 = 0.01;

pub fn box_corners() -> [Vector3<f64>; 8] {
    std::array::from_fn(|i| {
        Vector3::new(
            [BOX_MIN[0], BOX_MAX[0]][i & 1],
            [BOX_MIN[1], BOX_MAX[1]][(i >> 1) & 1],
            [BOX_MIN[2], BOX_MAX[2]][(i >> 2) & 1],
        )
    })
}

/// Camera-frame coordinates (x right, y down, z forward) of a world point.
fn camera_frame(view: &CameraObservation, p: &Vector3<f64>) -> Vector3<f64> {
    let e = &view.extrinsics;
    let r = Matrix3::new(
        e[0][0], e[0][1], e[0][2], e[1][0], e[1][1], e[1][2], e[2][0], e[2][1], e[2][2],
    );
    r.transpose() * (p - Vector3::new(e[0][3], e[1][3], e[2][3]))
}

/// Pixel coordinates (u right, v down; pixel centres at integers) of a world point, None behind the camera.
pub fn project(view: &CameraObservation, p: &Vector3<f64>) -> Option<(f64, f64)> {
    let c = camera_frame(view, p);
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
    /// Smallest edge margin over the 8 corners, pixels (negative: a corner is outside), and that corner.
    pub margin_px: f64,
    pub tightest_corner: Vector3<f64>,
    /// The corners outside the image, with their (negative) margins.
    pub outside: Vec<(Vector3<f64>, f64)>,
    /// Share of the table area under the box (its bottom face, sampled on a grid) that projects inside the
    /// image, and the share that is also visible at home (not hidden by an arm or an object), 0..1.
    pub area_in_view: f64,
    pub area_visible: f64,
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
    let mut sim = Sim::load(
        scene,
        Some(RenderSettings {
            width: size,
            height: size,
            ..RenderSettings::default()
        }),
    )?;
    let robot = Robot::from_model(&sim.model)?;
    crate::home(&mut sim, &robot)?;
    let state = sim.state()?;
    let ball = sim
        .model
        .id(ObjKind::Geom, "ball")
        .ok()
        .map(|g| (g as i32, Vector3::from(state.xpos[sim.model.geom_bodyid[g]])));
    let cams: Vec<usize> = (0..sim.model.ncam).collect();
    let views = sim.render(
        &cams,
        RenderWhat {
            rgb: false,
            depth: true,
            segmentation: true,
        },
    )?;
    Ok(HomeViews { views, ball })
}

/// The pixel (column, row) nearest to (u, v), None off the image.
fn pixel(view: &CameraObservation, (u, v): (f64, f64)) -> Option<usize> {
    let (col, row) = (u.round(), v.round());
    (col >= 0.0 && row >= 0.0 && (col as usize) < view.width && (row as usize) < view.height)
        .then(|| row as usize * view.width + col as usize)
}

/// Coverage of each view (see `CameraResult`).
pub fn coverage(home: &HomeViews) -> Vec<CameraResult> {
    let corners = box_corners();
    let area: Vec<Vector3<f64>> = (0..AREA_GRID[0])
        .flat_map(|i| {
            (0..AREA_GRID[1]).map(move |j| {
                let s = |k: usize, n: usize, a: f64, b: f64| a + (b - a) * k as f64 / (n - 1) as f64;
                Vector3::new(
                    s(i, AREA_GRID[0], BOX_MIN[0], BOX_MAX[0]),
                    s(j, AREA_GRID[1], BOX_MIN[1], BOX_MAX[1]),
                    BOX_MIN[2],
                )
            })
        })
        .collect();
    home.views
        .iter()
        .map(|v| {
            let margins: Vec<f64> = corners
                .iter()
                .map(|c| project(v, c).map_or(f64::NEG_INFINITY, |px| edge_margin(v, px)))
                .collect();
            let tightest = (0..8)
                .min_by(|&a, &b| margins[a].total_cmp(&margins[b]))
                .unwrap_or(0);
            let (mut in_view, mut visible) = (0usize, 0usize);
            for p in &area {
                let Some(i) = project(v, p).and_then(|px| pixel(v, px)) else {
                    continue;
                };
                in_view += 1;
                if (v.depth[i] as f64 - camera_frame(v, p).z).abs() < VISIBLE_TOL {
                    visible += 1;
                }
            }
            CameraResult {
                name: v.name.clone(),
                // The wrist cameras ride on the hands; every other camera of the scene is fixed.
                fixed: !v.name.starts_with("wrist_"),
                corners_inside: margins.iter().filter(|m| **m >= 0.0).count(),
                margin_px: margins[tightest],
                tightest_corner: corners[tightest],
                outside: (0..8)
                    .filter(|&i| margins[i] < 0.0)
                    .map(|i| (corners[i], margins[i]))
                    .collect(),
                area_in_view: in_view as f64 / area.len() as f64,
                area_visible: visible as f64 / area.len() as f64,
                no_surface: v.depth.iter().filter(|d| **d == 0.0).count() as f64 / v.depth.len() as f64,
                ball_px: home
                    .ball
                    .map(|(b, _)| v.segmentation.iter().filter(|s| **s == b).count()),
                ball_centre_hit: home.ball.and_then(|(b, c)| {
                    project(v, &c)
                        .and_then(|px| pixel(v, px))
                        .map(|i| v.segmentation[i] == b)
                }),
            }
        })
        .collect()
}

/// `render_home` then `coverage`.
pub fn check(scene: &Path, size: usize) -> Result<Vec<CameraResult>> {
    Ok(coverage(&render_home(scene, size)?))
}
