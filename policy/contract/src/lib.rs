//! The contract between the harness and a policy: what a policy sees (`Observation`), what it returns
//! (`Action`, one keypose per arm), and the `Policy` trait. It depends on serde alone, so the simulator,
//! the tasks and every policy can share it without linking each other.
//!
//! Observation, action and policy types. Frames: world frame, metres, quaternions x,y,z,w (as PerAct2, 3DFA
//! and MV-Actor use them). Arms are always ordered (left, right) in arrays.

use serde::{Deserialize, Serialize};

pub mod metrics;

/// Names of the built-in policies (`policy::make_builtin` builds them; keep the two in step): in this crate
/// so
/// that the tables and the adapters can name them without linking the policies and the simulator.
pub const BUILTIN_POLICIES: &[&str] = &["oracle", "noop", "perception"];

/// The policies whose table rows are references, shown and never ranked: the built-in ones, and `learned`,
/// the keypose network committed with the harness (trained here on its own exported demos: a baseline of the
/// collect-train-evaluate loop, not a method to rank against the paper's). A model of one's own
/// (`learned:PATH`) is a learned policy like any other and is ranked.
pub const REFERENCE_POLICIES: &[&str] = &["oracle", "noop", "perception", "learned"];

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Arm {
    Left,
    Right,
}

impl Arm {
    pub const BOTH: [Arm; 2] = [Arm::Left, Arm::Right];
    pub fn index(self) -> usize {
        match self {
            Arm::Left => 0,
            Arm::Right => 1,
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Arm::Left => "left",
            Arm::Right => "right",
        }
    }
}

/// One arm's keypose target: where the tool centre point (between the fingertips) should be, how it is
/// oriented (tool z = approach direction, tool y = finger opening direction), and the gripper state to
/// actuate once the arm is there.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ArmKeypose {
    pub position: [f64; 3],
    pub quat_xyzw: [f64; 4],
    pub gripper_open: bool,
    /// Recorded and passed through; the harness does not plan around collisions.
    pub ignore_collisions: bool,
}

/// A bimanual action: one keypose per arm, executed together (move both arms, then both grippers).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Action {
    pub left: ArmKeypose,
    pub right: ArmKeypose,
}

impl Action {
    pub fn arm(&self, arm: Arm) -> &ArmKeypose {
        match arm {
            Arm::Left => &self.left,
            Arm::Right => &self.right,
        }
    }
    pub fn arm_mut(&mut self, arm: Arm) -> &mut ArmKeypose {
        match arm {
            Arm::Left => &mut self.left,
            Arm::Right => &mut self.right,
        }
    }
}

/// One arm's proprioceptive state at a keypose.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ArmState {
    pub position: [f64; 3],
    pub quat_xyzw: [f64; 4],
    pub gripper_open: bool,
}

impl ArmState {
    /// [x, y, z, qx, qy, qz, qw, open] as 3DFA and MV-Actor feed it.
    pub fn to_vec8(&self) -> [f64; 8] {
        let p = self.position;
        let q = self.quat_xyzw;
        [
            p[0],
            p[1],
            p[2],
            q[0],
            q[1],
            q[2],
            q[3],
            if self.gripper_open { 1.0 } else { 0.0 },
        ]
    }
}

/// The pixels one depth-corruption model acted on in one view (H×W, row-major, true = acted on). Removal
/// models (`range`, `material`, `shadow`, `edge`, `hole`, `block`) record the region they removed: depth is
/// 0 there in the observation (a pixel may be in several masks). `flying` records pixels whose depth was
/// replaced by a mix of foreground and background. Noise and quantization touch every valid pixel and
/// record no mask. Names are stable: scoring by region (e.g. the MV-Actor all/miss/obs split) keys on them.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DepthMask {
    pub name: String,
    pub pixels: Vec<bool>,
}

/// One camera's view. Images are row-major, rows top-first.
#[derive(Clone, Debug, Default)]
pub struct CameraObservation {
    pub name: String,
    pub width: usize,
    pub height: usize,
    /// H×W×3 RGB.
    pub rgb: Vec<u8>,
    /// H×W metric depth along the optical axis (z-depth), metres; 0 = invalid.
    pub depth: Vec<f32>,
    /// H×W geom ids, -1 = background.
    pub segmentation: Vec<i32>,
    /// OpenCV pinhole intrinsics: pixel (u, v) with (0, 0) the centre of the top-left pixel.
    pub intrinsics: [[f64; 3]; 3],
    /// Camera-to-world 4×4 in the OpenCV camera convention (x right, y down, z forward).
    pub extrinsics: [[f64; 4]; 4],
    /// H×W world-frame points back-projected from `depth`; NaN where depth is invalid (never the camera
    /// origin), so "depth == 0" and "point is NaN" always agree.
    pub point_cloud: Vec<[f32; 3]>,
    /// The depth-corruption masks of this view, in the order the models ran; empty when depth is clean.
    pub masks: Vec<DepthMask>,
}

impl CameraObservation {
    /// The mask a corruption model recorded, by name (see `DepthMask`).
    pub fn mask(&self, name: &str) -> Option<&[bool]> {
        self.masks
            .iter()
            .find(|m| m.name == name)
            .map(|m| m.pixels.as_slice())
    }

    /// Back-projects `depth` through the intrinsics and extrinsics into world-frame points.
    pub fn compute_point_cloud(&mut self) {
        let k = &self.intrinsics;
        let t = &self.extrinsics;
        let (fx, fy, cx, cy) = (k[0][0], k[1][1], k[0][2], k[1][2]);
        // Reuse the previous buffer: recomputed after every depth corruption or repair, and a fresh 0.8 MB
        // allocation per view costs more page faults than the arithmetic.
        let mut out = std::mem::take(&mut self.point_cloud);
        out.clear();
        out.resize(self.depth.len(), [f32::NAN; 3]);
        // p = z·ray(u, v) + origin with the world-frame ray R·[(u−cx)/fx, (v−cy)/fy, 1]: per row a base ray,
        // per pixel one more column step, so each point costs three multiply-adds.
        let col = |j: usize| [t[0][j], t[1][j], t[2][j]];
        let (rx, ry, rz) = (col(0), col(1), col(2));
        let steps: Vec<[f64; 3]> = (0..self.width)
            .map(|u| rx.map(|r| r * (u as f64 - cx) / fx))
            .collect();
        for v in 0..self.height {
            let b = (v as f64 - cy) / fy;
            let base: [f64; 3] = std::array::from_fn(|i| ry[i] * b + rz[i]);
            let row = &self.depth[v * self.width..(v + 1) * self.width];
            for ((&zf, p), s) in row
                .iter()
                .zip(&mut out[v * self.width..(v + 1) * self.width])
                .zip(&steps)
            {
                let z = zf as f64;
                if z > 0.0 && z.is_finite() {
                    *p = [
                        (z * (base[0] + s[0]) + t[0][3]) as f32,
                        (z * (base[1] + s[1]) + t[1][3]) as f32,
                        (z * (base[2] + s[2]) + t[2][3]) as f32,
                    ];
                }
            }
        }
        self.point_cloud = out;
    }
}

/// Everything a policy sees at one keypose step.
#[derive(Clone, Debug)]
pub struct Observation {
    pub task: String,
    pub variation: u32,
    pub episode: u64,
    /// Keypose step, 0-based.
    pub step: u32,
    pub instruction: String,
    /// The configured cameras (empty when the policy declared it needs none).
    pub cameras: Vec<CameraObservation>,
    /// History of arm states at the last 3 keyposes, oldest first (`proprio[2]` is now); at the start of an
    /// episode the initial state fills the history. Inner index: [left, right].
    pub proprio: [[ArmState; 2]; 3],
    /// The task expert's next keypose from true simulator state; only filled for policies that ask for it
    /// (the oracle), None when the expert's plan is complete.
    pub expert: Option<Action>,
}

/// What a policy needs computed for its observations; the harness skips the rest.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ObservationNeeds {
    pub cameras: bool,
    pub expert: bool,
    /// Per-pixel geom ids in every view (the harness renders them for this policy whatever
    /// `--segmentation` says, and records that in the run's configuration).
    pub segmentation: bool,
}

/// Facts about the episode a policy is reset for: what RLBench tells an agent (the task, its variation and
/// instruction) and the episode's index. Not the seed the scene was set up from: a policy that knew it could
/// replay the task's randomisation (the records keep it).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct EpisodeInfo {
    pub task: String,
    pub variation: u32,
    pub episode: u64,
    pub instruction: String,
}

#[derive(Debug, Clone, thiserror::Error, PartialEq)]
pub enum PolicyError {
    /// The policy ends the episode deliberately (e.g. the expert's plan is complete).
    #[error("policy stopped: {0}")]
    Stop(String),
    /// The policy failed on this episode; the run goes on.
    #[error("policy error: {0}")]
    Failed(String),
}

impl PolicyError {
    /// The error a failure reason was written from (its `Display`), so that a replay ends an episode with the
    /// reason the record holds; a reason of no policy error's form is `Failed` with that text.
    pub fn from_reason(reason: &str) -> PolicyError {
        match (
            reason.strip_prefix("policy stopped: "),
            reason.strip_prefix("policy error: "),
        ) {
            (Some(r), _) => PolicyError::Stop(r.to_string()),
            (_, Some(r)) => PolicyError::Failed(r.to_string()),
            _ => PolicyError::Failed(reason.to_string()),
        }
    }
}

/// A bimanual keypose policy. One instance serves one worker: it is reset before each episode and asked for
/// one action per keypose step.
pub trait Policy: Send {
    fn name(&self) -> String;
    fn needs(&self) -> ObservationNeeds;
    fn reset(&mut self, episode: &EpisodeInfo) -> Result<(), PolicyError>;
    fn act(&mut self, obs: &Observation) -> Result<Action, PolicyError>;
    /// Called once per worker, after the worker has loaded its scene and before the first episode, with a
    /// description of that scene (the harness passes a `policy::Scene`: the task, its loaded model and
    /// robot, static knowledge such as a camera policy's CAD models). Typed as `Any` because this crate
    /// knows no simulator types; policies that need no scene ignore it (the default).
    fn bind_scene(&mut self, _scene: &dyn std::any::Any) -> Result<(), PolicyError> {
        Ok(())
    }
    /// Free-form facts for the run summary (e.g. a remote server's metadata), as a JSON document.
    fn metadata(&self) -> Option<String> {
        None
    }
}
