//! Rerun recordings of harness episodes: one `.rrd` file per episode, written with the bare-bones Rerun SDK
//! (`re_sdk` 0.36.3). This crate only knows Rerun and the policy contract's types; what to log and when is
//! the harness's (`harness::recording`, behind its `rerun` feature), which feeds it plain poses and views.
//!
//! Entity paths (every path is a constant or a function below, so the harness and the tests agree):
//! - `world`: right-handed, z up (MuJoCo's world frame, metres).
//! - `world/cameras/<camera>`: the camera's pose (`Transform3D`, camera-to-world) and its `Pinhole`
//!   (OpenCV axes x right, y down, z forward = Rerun's default RDF); under it `rgb`, `depth` (what the
//!   policy sees: the corrupted depth, or its repair with `run --depth-repair`), with depth corruption
//!   `depth_clean` (the render) and `masks/<model>`, and with a repair `depth_corrupted` (before the repair)
//!   and `masks/repaired` (the pixels it filled).
//! - `world/points`: the fused point cloud of every camera's (final) depth, coloured by its RGB.
//! - `world/robot/<arm>/links/<body>`: each link's world pose; `world/robot/<arm>/tool`: the tool frame (tip
//!   site); `world/robot/<arm>/target` and `.../reached`: each keypose's target and where the tool got, with
//!   `.../target_error` the segment between them.
//! - `plot/<arm>/gripper_opening` (finger gap, m), `plot/<arm>/gripper_open_command` (1 = open),
//!   `plot/success` (the success condition, 0 or 1), `plot/stage` (stages reached, 0..=n, the staged
//!   score's count), `plot/<arm>/position_error` (m, per keypose).
//! - `log`: the instruction, the task's stage names, each stage as it is reached, every keypose's outcome
//!   and the episode's end (stage reached, and the failure reason);
//!   `instruction`: the instruction as a document.
//!
//! Timelines: `step` (keypose index, 0-based) and `sim_time` (simulated seconds).

use anyhow::{Context, Result};
use contract::CameraObservation;
use re_sdk::log::TimeColumn;
use re_sdk::{RecordingStream, RecordingStreamBuilder};
use re_sdk_types::archetypes::{
    DepthImage, Image, LineStrips3D, Pinhole, Points3D, Scalars, SegmentationImage, TextDocument, TextLog,
    Transform3D, TransformAxes3D, ViewCoordinates,
};
use re_sdk_types::components::{ImageFormat, TextLogLevel};
use re_sdk_types::datatypes::ChannelDatatype;
use std::cell::{Cell, RefCell};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

pub mod read;

/// The Rerun SDK version the files are written with (viewers of this version or newer open them).
pub const RERUN_VERSION: &str = "0.36.3";
/// The application id the recordings carry (the viewer groups recordings by it).
pub const APPLICATION_ID: &str = "bimanual_harness";

pub const WORLD: &str = "world";
pub const POINTS: &str = "world/points";
pub const SUCCESS: &str = "plot/success";
pub const STAGE: &str = "plot/stage";
pub const LOG: &str = "log";
pub const INSTRUCTION: &str = "instruction";
pub const STEP: &str = "step";
pub const SIM_TIME: &str = "sim_time";

pub fn camera(name: &str) -> String {
    format!("world/cameras/{name}")
}
pub fn arm(arm: &str) -> String {
    format!("world/robot/{arm}")
}
pub fn link(arm_name: &str, body: &str) -> String {
    format!("{}/links/{body}", arm(arm_name))
}
pub fn plot(arm: &str, what: &str) -> String {
    format!("plot/{arm}/{what}")
}

/// Which depth image of a view: what the policy sees (after the run's repair, if any), the clean render, or
/// the corrupted depth before the repair.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DepthKind {
    Seen,
    Clean,
    Corrupted,
}

impl DepthKind {
    pub fn entity(self) -> &'static str {
        match self {
            DepthKind::Seen => "depth",
            DepthKind::Clean => "depth_clean",
            DepthKind::Corrupted => "depth_corrupted",
        }
    }
}

/// A pose: position and a rotation matrix (row-major, as MuJoCo's xmat, or from a quaternion).
#[derive(Clone, Copy, Debug)]
pub struct Pose {
    pub pos: [f64; 3],
    /// Row-major 3×3.
    pub rot: [[f64; 3]; 3],
}

impl Pose {
    /// From MuJoCo's row-major `xmat` (9 values).
    pub fn from_xmat(pos: [f64; 3], xmat: &[f64; 9]) -> Pose {
        Pose {
            pos,
            rot: [
                [xmat[0], xmat[1], xmat[2]],
                [xmat[3], xmat[4], xmat[5]],
                [xmat[6], xmat[7], xmat[8]],
            ],
        }
    }
    /// From a unit quaternion in MuJoCo's order (w, x, y, z).
    pub fn from_wxyz(pos: [f64; 3], q: [f64; 4]) -> Pose {
        let [w, x, y, z] = q;
        let rot = [
            [
                1.0 - 2.0 * (y * y + z * z),
                2.0 * (x * y - w * z),
                2.0 * (x * z + w * y),
            ],
            [
                2.0 * (x * y + w * z),
                1.0 - 2.0 * (x * x + z * z),
                2.0 * (y * z - w * x),
            ],
            [
                2.0 * (x * z - w * y),
                2.0 * (y * z + w * x),
                1.0 - 2.0 * (x * x + y * y),
            ],
        ];
        Pose { pos, rot }
    }
    /// A camera-to-world 4×4 (row-major, as `CameraObservation::extrinsics`).
    pub fn from_matrix(t: &[[f64; 4]; 4]) -> Pose {
        Pose {
            pos: [t[0][3], t[1][3], t[2][3]],
            rot: std::array::from_fn(|i| [t[i][0], t[i][1], t[i][2]]),
        }
    }
    /// Rerun's `Transform3D`: its 3×3 takes COLUMNS, so the row-major matrix is transposed here.
    fn transform(&self) -> Transform3D {
        Transform3D::from_translation_mat3x3(self.pos.map(|v| v as f32), self.columns())
    }
    fn columns(&self) -> [[f32; 3]; 3] {
        std::array::from_fn(|j| std::array::from_fn(|i| self.rot[i][j] as f32))
    }
}

/// Rerun's pinhole `image_from_camera` (columns) for OpenCV intrinsics. OpenCV puts the centre of the
/// top-left pixel at (0, 0); Rerun puts its top-left corner there (pixel centres at +0.5), so the principal
/// point moves by half a pixel.
pub fn rerun_image_from_camera(k: &[[f64; 3]; 3]) -> [[f32; 3]; 3] {
    let (fx, fy, cx, cy) = (
        k[0][0] as f32,
        k[1][1] as f32,
        k[0][2] as f32 + 0.5,
        k[1][2] as f32 + 0.5,
    );
    [[fx, 0.0, 0.0], [0.0, fy, 0.0], [cx, cy, 1.0]]
}

/// Which pixels go into the fused point cloud: every `stride`-th pixel in each direction.
#[derive(Clone, Copy, Debug)]
pub struct CloudOptions {
    pub stride: usize,
    pub radius_m: f32,
}

impl Default for CloudOptions {
    fn default() -> Self {
        // Every 4th pixel both ways: 4k points per 256² view, which still shows every object on the table and
        // makes a lift_ball recording 3.4 MB instead of 5.1 MB at every 2nd pixel (the measured time cost
        // did not separate from the noise); the full-resolution geometry is in each camera's depth image,
        // which the viewer shows in 3-D under its pinhole.
        CloudOptions {
            stride: 4,
            radius_m: 0.004,
        }
    }
}

/// One episode's recording, written to `partial` while it runs and renamed to its final name by `keep` (or
/// deleted by `discard`), so a file with a final name is always complete.
pub struct EpisodeRecording {
    rec: RecordingStream,
    partial: PathBuf,
    path: PathBuf,
    pub cloud: CloudOptions,
    /// The time `set_time` last set (step, sim seconds): the time of what goes into `series`.
    now: Cell<(i64, f64)>,
    series: RefCell<Series>,
}

/// Time series logged at every control tick (link poses, gripper openings, success, stage), held here and
/// sent as columns (`RecordingStream::send_columns`) instead of one `log` call per value: an episode has a
/// few hundred ticks of some thirty values each, and row by row the SDK's batcher made lift_ball episodes
/// 40% slower (`harness bench --record`); as columns it is a few percent.
#[derive(Default)]
struct Series {
    poses: BTreeMap<String, Column<Pose>>,
    scalars: BTreeMap<String, Column<f64>>,
    rows: usize,
}

struct Column<T> {
    steps: Vec<i64>,
    secs: Vec<f64>,
    values: Vec<T>,
}

impl<T> Default for Column<T> {
    fn default() -> Self {
        Column {
            steps: Vec::new(),
            secs: Vec::new(),
            values: Vec::new(),
        }
    }
}

impl<T> Column<T> {
    fn push(&mut self, (step, secs): (i64, f64), value: T) {
        self.steps.push(step);
        self.secs.push(secs);
        self.values.push(value);
    }
    fn times(&mut self) -> [TimeColumn; 2] {
        [
            TimeColumn::new_sequence(STEP, std::mem::take(&mut self.steps)),
            TimeColumn::new_duration_secs(SIM_TIME, std::mem::take(&mut self.secs)),
        ]
    }
}

/// Rows held before `series` is sent even mid-episode (memory stays bounded on long episodes).
const SERIES_FLUSH_ROWS: usize = 100_000;

impl EpisodeRecording {
    /// Starts a recording whose final file will be `path` (written as `<path>.partial` meanwhile).
    pub fn create(path: &Path, recording_id: &str) -> Result<EpisodeRecording> {
        let partial = PathBuf::from(format!("{}.partial", path.display()));
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        }
        let rec = RecordingStreamBuilder::new(APPLICATION_ID)
            .recording_id(recording_id)
            .save(&partial)
            .with_context(|| format!("cannot write recording {}", partial.display()))?;
        rec.log_static(WORLD, &ViewCoordinates::RIGHT_HAND_Z_UP())?;
        Ok(EpisodeRecording {
            rec,
            partial,
            path: path.to_path_buf(),
            cloud: CloudOptions::default(),
            now: Cell::new((0, 0.0)),
            series: RefCell::default(),
        })
    }

    /// Sets both timelines for what is logged next.
    pub fn set_time(&self, step: u32, sim_time: f64) {
        self.now.set((step as i64, sim_time));
        self.rec.set_time_sequence(STEP, step as i64);
        self.rec.set_duration_secs(SIM_TIME, sim_time);
    }

    pub fn instruction(&self, text: &str) -> Result<()> {
        self.rec.log_static(INSTRUCTION, &TextDocument::new(text))?;
        self.text(TextLogLevel::INFO, &format!("instruction: {text}"))
    }

    pub fn info(&self, text: &str) -> Result<()> {
        self.text(TextLogLevel::INFO, text)
    }
    pub fn warn(&self, text: &str) -> Result<()> {
        self.text(TextLogLevel::WARN, text)
    }
    pub fn error(&self, text: &str) -> Result<()> {
        self.text(TextLogLevel::ERROR, text)
    }
    fn text(&self, level: &str, text: &str) -> Result<()> {
        Ok(self.rec.log(LOG, &TextLog::new(text).with_level(level))?)
    }

    pub fn scalar(&self, path: &str, value: f64) -> Result<()> {
        Ok(self.rec.log(path, &Scalars::single(value))?)
    }

    /// A frame's pose at the current time, with its axes drawn `axis_m` long (static: with `first`, the
    /// first time it is logged; or once beforehand with `axes`).
    pub fn frame(&self, path: &str, pose: &Pose, axis_m: f32, first: bool) -> Result<()> {
        if first {
            self.axes(path, axis_m)?;
        }
        Ok(self.rec.log(path, &pose.transform())?)
    }

    /// `frame` for a pose logged at every tick: held in the tick series and sent as columns (`Series`).
    pub fn frame_series(&self, path: &str, pose: &Pose, axis_m: f32, first: bool) -> Result<()> {
        if first {
            self.axes(path, axis_m)?;
        }
        let mut s = self.series.borrow_mut();
        match s.poses.get_mut(path) {
            Some(col) => col.push(self.now.get(), *pose),
            None => {
                let mut col = Column::default();
                col.push(self.now.get(), *pose);
                s.poses.insert(path.to_string(), col);
            }
        }
        s.rows += 1;
        drop(s);
        self.flush_series_over(SERIES_FLUSH_ROWS)
    }

    /// `scalar` for a value logged at every tick: held in the tick series and sent as columns (`Series`).
    pub fn scalar_series(&self, path: &str, value: f64) -> Result<()> {
        let mut s = self.series.borrow_mut();
        match s.scalars.get_mut(path) {
            Some(col) => col.push(self.now.get(), value),
            None => {
                let mut col = Column::default();
                col.push(self.now.get(), value);
                s.scalars.insert(path.to_string(), col);
            }
        }
        s.rows += 1;
        drop(s);
        self.flush_series_over(SERIES_FLUSH_ROWS)
    }

    /// Sends the held tick series once they hold more than `rows` rows.
    fn flush_series_over(&self, rows: usize) -> Result<()> {
        let mut s = self.series.borrow_mut();
        if s.rows <= rows {
            return Ok(());
        }
        for (path, col) in s.poses.iter_mut().filter(|(_, c)| !c.values.is_empty()) {
            let poses = std::mem::take(&mut col.values);
            let update = Transform3D::update_fields()
                .with_many_translation(poses.iter().map(|p| p.pos.map(|v| v as f32)))
                .with_many_mat3x3(poses.iter().map(|p| p.columns()));
            self.rec
                .send_columns(path.as_str(), col.times(), update.columns_of_unit_batches()?)?;
        }
        for (path, col) in s.scalars.iter_mut().filter(|(_, c)| !c.values.is_empty()) {
            let values = std::mem::take(&mut col.values);
            self.rec.send_columns(
                path.as_str(),
                col.times(),
                Scalars::update_fields()
                    .with_scalars(values)
                    .columns_of_unit_batches()?,
            )?;
        }
        s.rows = 0;
        Ok(())
    }

    /// Draws the axes of the frame at `path`, `axis_m` long.
    pub fn axes(&self, path: &str, axis_m: f32) -> Result<()> {
        Ok(self.rec.log_static(path, &TransformAxes3D::new(axis_m))?)
    }

    /// The segment from a target to where the tool got.
    pub fn segment(&self, path: &str, from: [f64; 3], to: [f64; 3]) -> Result<()> {
        Ok(self.rec.log(
            path,
            &LineStrips3D::new([[from.map(|v| v as f32), to.map(|v| v as f32)]]).with_colors([[255, 64, 64]]),
        )?)
    }

    /// One camera: pose, pinhole and RGB (every call), the depth the policy saw (`kind` Seen), and the clean
    /// or repaired depth (other kinds) next to it; the masks of a corrupted view go under `masks/`.
    pub fn camera_view(&self, view: &CameraObservation) -> Result<()> {
        let base = camera(&view.name);
        let (w, h) = (view.width as u32, view.height as u32);
        self.rec
            .log(base.as_str(), &Pose::from_matrix(&view.extrinsics).transform())?;
        self.rec.log(
            base.as_str(),
            &Pinhole::new(rerun_image_from_camera(&view.intrinsics)).with_resolution([w as f32, h as f32]),
        )?;
        self.rec.log(
            format!("{base}/rgb"),
            &Image::from_rgb24(view.rgb.clone(), [w, h]),
        )?;
        self.depth(&view.name, DepthKind::Seen, &view.depth, w, h)?;
        for m in &view.masks {
            let bytes: Vec<u8> = m.pixels.iter().map(|&p| p as u8).collect();
            self.rec.log(
                format!("{base}/masks/{}", m.name),
                &SegmentationImage::new(bytes, ImageFormat::segmentation([w, h], ChannelDatatype::U8)),
            )?;
        }
        Ok(())
    }

    /// A depth image (metres, 0 = invalid) of `camera`, as f32 so the recording holds exactly what the policy
    /// got (a u16 mm image would round away the sensor models' sub-millimetre noise).
    pub fn depth(&self, camera_name: &str, kind: DepthKind, depth: &[f32], w: u32, h: u32) -> Result<()> {
        let mut bytes: Vec<u8> = Vec::with_capacity(4 * depth.len());
        depth
            .iter()
            .for_each(|z| bytes.extend_from_slice(&z.to_le_bytes()));
        let img = DepthImage::from_data_type_and_bytes(bytes, [w, h], ChannelDatatype::F32).with_meter(1.0);
        Ok(self
            .rec
            .log(format!("{}/{}", camera(camera_name), kind.entity()), &img)?)
    }

    /// The fused point cloud of the views (their `point_cloud`, NaN where depth is invalid), coloured by RGB.
    pub fn fused_cloud(&self, views: &[CameraObservation]) -> Result<()> {
        let s = self.cloud.stride.max(1);
        let mut pts: Vec<[f32; 3]> = Vec::new();
        let mut cols: Vec<[u8; 3]> = Vec::new();
        for v in views {
            if v.point_cloud.len() != v.width * v.height {
                continue;
            }
            for row in (0..v.height).step_by(s) {
                for col in (0..v.width).step_by(s) {
                    let i = row * v.width + col;
                    let p = v.point_cloud[i];
                    if p[0].is_finite() {
                        pts.push(p);
                        cols.push([v.rgb[3 * i], v.rgb[3 * i + 1], v.rgb[3 * i + 2]]);
                    }
                }
            }
        }
        Ok(self.rec.log(
            POINTS,
            &Points3D::new(pts)
                .with_colors(cols)
                .with_radii([self.cloud.radius_m]),
        )?)
    }

    /// Flushes and moves the file to its final name.
    pub fn keep(self) -> Result<PathBuf> {
        self.close()?;
        std::fs::rename(&self.partial, &self.path).with_context(|| {
            format!(
                "cannot rename {} to {}",
                self.partial.display(),
                self.path.display()
            )
        })?;
        Ok(self.path.clone())
    }

    /// Flushes and deletes the file.
    pub fn discard(self) -> Result<()> {
        self.close()?;
        std::fs::remove_file(&self.partial)
            .with_context(|| format!("cannot remove {}", self.partial.display()))
    }

    fn close(&self) -> Result<()> {
        self.flush_series_over(0)?;
        self.rec
            .flush_blocking()
            .map_err(|e| anyhow::anyhow!("flushing {}: {e}", self.partial.display()))?;
        // Ends the file sink (its thread writes the end-of-stream marker and closes the file).
        self.rec.disconnect();
        Ok(())
    }
}
