//! `harness collect`: the experts' demonstrations as training data, in 3DFA's PerAct2 zarr layout or as a
//! LeRobot v2.1 dataset. Episodes run through the ordinary episode loop (`Worker::run_episode`, oracle
//! policy, the run's seeding), watched by two observers: the episode observer keeps every keyframe's
//! observation (the views rendered for the observer are clean), the tick observer the joint state after
//! every control tick and, for LeRobot, a dense frame every `stride` ticks. Only successful episodes are
//! written, each with its seed, variation and instruction (`demos.jsonl`).
//!
//! The files are written by the real libraries (zarr-python 2.18.7 + numcodecs, pyarrow) through the
//! embedded interpreter (`dataset_io.py`), installed on first use into the harness's cache (see
//! docs/datasets.md).

use crate::episode::{EpisodeObserver, Worker};
use crate::records::{EpisodeRecord, RunConfig};
use anyhow::{bail, Context, Result};
use contract::{Action, ArmState, CameraObservation, Observation};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyList};
use robot::{Robot, TickObserver, FINGER_OPEN};
use scenes::{RenderWhat, Sim};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use tasks::TaskSpec;

/// 3DFA's PERACT2_TASKS (datasets/rlbench.py): a row's `task_id` is the index of its task here.
pub const PERACT2_TASKS: [&str; 13] = [
    "bimanual_push_box",
    "bimanual_lift_ball",
    "bimanual_dual_push_buttons",
    "bimanual_pick_plate",
    "bimanual_put_item_in_drawer",
    "bimanual_put_bottle_in_fridge",
    "bimanual_handover_item",
    "bimanual_pick_laptop",
    "bimanual_straighten_rope",
    "bimanual_sweep_to_dustpan",
    "bimanual_lift_tray",
    "bimanual_handover_item_easy",
    "bimanual_take_tray_out_of_oven",
];

/// The 3DFA task id of a harness task (its PerAct2 name without `bimanual_`).
pub fn task_id(name: &str) -> Option<u8> {
    PERACT2_TASKS
        .iter()
        .position(|t| t.strip_prefix("bimanual_") == Some(name))
        .map(|i| i as u8)
}

const IO_SRC: &str = include_str!("dataset_io.py");

fn io_module(py: Python<'_>) -> PyResult<Bound<'_, PyModule>> {
    static MODULE: std::sync::OnceLock<Py<PyModule>> = std::sync::OnceLock::new();
    if let Some(m) = MODULE.get() {
        return Ok(m.bind(py).clone());
    }
    let m = PyModule::from_code(
        py,
        &std::ffi::CString::new(IO_SRC).unwrap(),
        c"dataset_io.py",
        c"harness_dataset_io",
    )?;
    let _ = MODULE.set(m.clone().unbind());
    Ok(m)
}

fn py_err(e: PyErr) -> anyhow::Error {
    Python::attach(|py| {
        let tb = e.traceback(py).and_then(|t| t.format().ok()).unwrap_or_default();
        anyhow::anyhow!("python: {e}\n{tb}")
    })
}

/// Puts the dataset writers (zarr 2, numcodecs, pyarrow) on the embedded interpreter's path, installing
/// them on first use.
pub fn init_writers() -> Result<PathBuf> {
    scenes::add_feature_packages("datasets", scenes::python_env::DATASET_PACKAGES)
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Format {
    #[serde(rename = "3dfa")]
    Dfa3,
    #[serde(rename = "lerobot")]
    LeRobot,
}

impl Format {
    pub fn parse(s: &str) -> Option<Format> {
        match s {
            "3dfa" => Some(Format::Dfa3),
            "lerobot" => Some(Format::LeRobot),
            _ => None,
        }
    }
}

fn bytes<T: Copy>(v: &[T]) -> &[u8] {
    // Plain numeric slices (u8, f32, f64, i64) as their little-endian bytes for numpy.frombuffer.
    unsafe { std::slice::from_raw_parts(v.as_ptr() as *const u8, std::mem::size_of_val(v)) }
}

/// One arm's 7 joint positions and gripper state (1 open, 0 closed), as 3DFA's `*_joints` rows hold them.
fn joints8(robot: &Robot, qpos: &[f64]) -> [[f64; 8]; 2] {
    std::array::from_fn(|a| {
        let arm = &robot.arms[a];
        let j = arm.joints(qpos);
        [
            j[0],
            j[1],
            j[2],
            j[3],
            j[4],
            j[5],
            j[6],
            if arm.gripper_is_open(qpos) { 1.0 } else { 0.0 },
        ]
    })
}

fn state16(s: &[ArmState; 2]) -> [f32; 16] {
    let (l, r) = (s[0].to_vec8(), s[1].to_vec8());
    std::array::from_fn(|i| if i < 8 { l[i] as f32 } else { r[i - 8] as f32 })
}

fn action16(a: &Action) -> [f32; 16] {
    let v = |k: &contract::ArmKeypose| {
        ArmState {
            position: k.position,
            quat_xyzw: k.quat_xyzw,
            gripper_open: k.gripper_open,
        }
        .to_vec8()
    };
    let (l, r) = (v(&a.left), v(&a.right));
    std::array::from_fn(|i| if i < 8 { l[i] as f32 } else { r[i - 8] as f32 })
}

fn flat16(x: &[[f64; 8]; 2]) -> [f32; 16] {
    std::array::from_fn(|i| x[i / 8][i % 8] as f32)
}

/// A keyframe: the observation a policy gets at keypose step k, and the joints at that moment.
struct Keyframe {
    cameras: Vec<CameraObservation>,
    proprio: [[ArmState; 2]; 3],
    joints: [[f64; 8]; 2],
}

/// A dense frame (LeRobot): the state after `tick` control ticks, the command of the tick that follows and
/// the keypose step that command belongs to.
struct Frame {
    tick: u64,
    joints: [f32; 16],
    eef: [f32; 16],
    command: Option<[f32; 16]>,
    rgb: Vec<Vec<u8>>,
    keypose: u32,
}

#[derive(Default)]
struct Capture {
    /// Dense frames every `stride` ticks (0 = none).
    stride: u64,
    robot: Option<Robot>,
    cameras: Vec<usize>,
    ticks: u64,
    joints_now: [[f64; 8]; 2],
    step: u32,
    keyframes: Vec<Keyframe>,
    frames: Vec<Frame>,
}

#[derive(Clone)]
struct Shared(Arc<Mutex<Capture>>);

impl EpisodeObserver for Shared {
    fn wants_views(&self) -> bool {
        true
    }
    fn on_start(&mut self, sim: &Sim) -> Result<()> {
        let mut c = self.0.lock().unwrap();
        let robot = c.robot.clone().expect("set before the episode");
        let state = sim.state()?;
        c.ticks = 0;
        c.step = 0;
        c.keyframes.clear();
        c.frames.clear();
        c.joints_now = joints8(&robot, &state.qpos);
        if c.stride > 0 {
            let frame = Frame {
                tick: 0,
                joints: flat16(&c.joints_now),
                eef: state16(&robot.arm_states(&state)),
                command: None,
                rgb: Vec::new(),
                keypose: 0,
            };
            c.frames.push(frame);
        }
        Ok(())
    }
    fn on_observation(&mut self, obs: &Observation) -> Result<()> {
        let mut c = self.0.lock().unwrap();
        let cameras: Vec<CameraObservation> = obs
            .cameras
            .iter()
            .map(|v| CameraObservation {
                point_cloud: Vec::new(),
                ..v.clone()
            })
            .collect();
        if obs.step == 0 && c.stride > 0 {
            // Frame 0 is the state the first observation shows; its images are that observation's.
            c.frames[0].rgb = cameras.iter().map(|v| v.rgb.clone()).collect();
        }
        let joints = c.joints_now;
        c.step = obs.step;
        c.keyframes.push(Keyframe {
            cameras,
            proprio: obs.proprio,
            joints,
        });
        Ok(())
    }
}

impl TickObserver for Shared {
    fn on_tick(&mut self, ctrl: &[f64], _steps: usize) {
        let mut c = self.0.lock().unwrap();
        let (ticks, step) = (c.ticks, c.step);
        let Some(robot) = c.robot.clone() else { return };
        if let Some(f) = c
            .frames
            .last_mut()
            .filter(|f| f.tick == ticks && f.command.is_none())
        {
            let arm = |a: usize| {
                let arm = &robot.arms[a];
                let mut v = [0f32; 8];
                for j in 0..7 {
                    v[j] = ctrl[arm.actuators[j]] as f32;
                }
                v[7] = if ctrl[arm.gripper_actuator] > 0.5 * FINGER_OPEN {
                    1.0
                } else {
                    0.0
                };
                v
            };
            let (l, r) = (arm(0), arm(1));
            f.command = Some(std::array::from_fn(|i| if i < 8 { l[i] } else { r[i - 8] }));
            // The frame belongs to the keypose its command executes (a frame on a keyframe's tick was
            // rendered before that keyframe's observation, under the previous step).
            f.keypose = step;
        }
    }
    fn after_tick(&mut self, sim: &mut Sim) -> Result<()> {
        let mut c = self.0.lock().unwrap();
        let robot = c.robot.clone().expect("set before the episode");
        c.ticks += 1;
        c.joints_now = joints8(&robot, &sim.qpos()?);
        if c.stride > 0 && c.ticks.is_multiple_of(c.stride) {
            let state = sim.state()?;
            let views = sim.render(
                &c.cameras,
                RenderWhat {
                    rgb: true,
                    depth: false,
                    segmentation: false,
                },
            )?;
            let frame = Frame {
                tick: c.ticks,
                joints: flat16(&c.joints_now),
                eef: state16(&robot.arm_states(&state)),
                command: None,
                rgb: views.into_iter().map(|v| v.rgb).collect(),
                keypose: c.step,
            };
            c.frames.push(frame);
        }
        Ok(())
    }
}

/// One demonstration as `demos.jsonl` lists it.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct DemoRecord {
    pub task: String,
    pub task_id: u8,
    /// Episode index of the run (its seed is the run seed's episode seed for this task and index).
    pub episode: u64,
    pub seed: u64,
    pub variation: u32,
    pub instruction: String,
    pub keyposes: u32,
    /// 3DFA: the demo's first row in the zarr and its row count (one per keyframe but the last).
    #[serde(default)]
    pub first_row: u64,
    #[serde(default)]
    pub rows: u64,
    /// LeRobot: the episode index and its frame count.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lerobot_episode: Option<u64>,
    #[serde(default)]
    pub frames: u64,
    /// LeRobot: the keyframe flags written, `keyposes` or one fewer: a last keypose that ends (the task
    /// succeeded) within its first frame interval executes between two frames and has no frame to flag
    /// (`write_lerobot_episode`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub keyframes: Option<u32>,
}

/// `collect.json`: how the dataset was made, with each task's run configuration (offline-eval re-simulates
/// from it).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CollectInfo {
    pub format: Format,
    pub harness_version: String,
    pub cameras: Vec<String>,
    pub image_size: usize,
    /// LeRobot frame rate (dense frames every 50/fps control ticks); 0 for 3dfa.
    pub fps: u32,
    pub split: String,
    pub tasks: Vec<CollectedTask>,
    /// The command line of the process that collected it (absent in datasets collected before it was kept).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub command: Option<String>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CollectedTask {
    pub task: String,
    pub demos: u64,
    pub attempts: u64,
    pub failed: u64,
    pub config: RunConfig,
}

pub struct CollectRequest {
    /// Each task with its run configuration (oracle policy; seed, cameras, image size, grasp mode).
    pub tasks: Vec<(&'static TaskSpec, RunConfig)>,
    /// Successful demonstrations wanted per task.
    pub demos: u64,
    /// Episodes tried per task at most.
    pub max_attempts: u64,
    pub format: Format,
    pub out: PathBuf,
    pub fps: u32,
    pub split: String,
    pub progress: bool,
}

enum Writer {
    Dfa3(Py<PyAny>),
    LeRobot(Py<PyAny>),
}

fn png(rgb: &[u8], w: usize, h: usize) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, w as u32, h as u32);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::Fast);
    enc.write_header()?.write_image_data(rgb)?;
    Ok(out)
}

pub fn collect(req: CollectRequest) -> Result<CollectInfo> {
    if req.tasks.is_empty() {
        bail!("no task to collect");
    }
    let first = &req.tasks[0].1;
    let (cameras, size) = (first.cameras.clone(), first.render.width);
    for (spec, _) in &req.tasks {
        if task_id(spec.name).is_none() {
            bail!(
                "{} is not one of PerAct2's 13 tasks, so it has no 3DFA task_id",
                spec.name
            );
        }
    }
    let control_hz = 1.0 / (0.002 * first.control.tick_steps as f64);
    let stride = match req.format {
        Format::LeRobot => {
            let s = control_hz / req.fps as f64;
            if req.fps == 0 || (s - s.round()).abs() > 1e-9 {
                bail!("--fps must divide the control rate of {control_hz} Hz (e.g. 50, 25, 10, 5)");
            }
            s.round() as u64
        }
        Format::Dfa3 => 0,
    };
    std::fs::create_dir_all(&req.out).with_context(|| format!("cannot create {}", req.out.display()))?;
    if std::fs::read_dir(&req.out)?.next().is_some() {
        bail!("{} is not empty: collect writes a new dataset", req.out.display());
    }
    init_writers()?;
    let writer = Python::attach(|py| -> PyResult<Writer> {
        let m = io_module(py)?;
        Ok(match req.format {
            Format::Dfa3 => {
                let path = req.out.join(format!("{}.zarr", req.split));
                Writer::Dfa3(
                    m.getattr("Zarr3dfa")?
                        .call1((path.to_string_lossy().to_string(), cameras.len(), size, size))?
                        .unbind(),
                )
            }
            Format::LeRobot => {
                let motor = |p: &str| -> Vec<String> {
                    (1..=7)
                        .map(|j| format!("{p}_joint{j}"))
                        .chain([format!("{p}_gripper_open")])
                        .collect()
                };
                let pose = |p: &str| -> Vec<String> {
                    ["x", "y", "z", "qx", "qy", "qz", "qw", "gripper_open"]
                        .iter()
                        .map(|c| format!("{p}_{c}"))
                        .collect()
                };
                let both = |f: &dyn Fn(&str) -> Vec<String>| -> Vec<String> {
                    f("left").into_iter().chain(f("right")).collect()
                };
                let vectors = vec![
                    ("observation.state".to_string(), both(&motor)),
                    ("action".to_string(), both(&motor)),
                    ("observation.eef_pose".to_string(), both(&pose)),
                    ("action.eef_keypose".to_string(), both(&pose)),
                ];
                Writer::LeRobot(
                    m.getattr("LeRobotV21")?
                        .call1((
                            req.out.to_string_lossy().to_string(),
                            req.fps,
                            cameras.clone(),
                            size,
                            size,
                            vectors,
                            "bimanual_panda",
                        ))?
                        .unbind(),
                )
            }
        })
    })
    .map_err(py_err)?;
    let mut demos_file = std::fs::File::create(req.out.join("demos.jsonl"))?;
    let mut instructions: BTreeMap<String, BTreeMap<String, Vec<String>>> = BTreeMap::new();
    let mut info = CollectInfo {
        format: req.format,
        harness_version: first.harness_version.clone(),
        cameras: cameras.clone(),
        image_size: size,
        fps: if req.format == Format::LeRobot { req.fps } else { 0 },
        split: req.split.clone(),
        tasks: Vec::new(),
        command: Some(crate::stop::command_line()),
    };
    let mut rows_total = 0u64;
    let mut lerobot_episodes = 0u64;
    for (spec, config) in &req.tasks {
        let shared = Shared(Arc::new(Mutex::new(Capture {
            stride,
            ..Default::default()
        })));
        let oracle = policy::make_builtin("oracle").expect("built in");
        let mut worker = Worker::with_observer(spec, oracle, config, Some(Box::new(shared.clone())))?;
        worker.set_tick_observer(Some(Box::new(shared.clone())));
        {
            let mut c = shared.0.lock().unwrap();
            c.robot = Some(worker.robot().clone());
            c.cameras = worker.cameras().to_vec();
        }
        let mut done = CollectedTask {
            task: spec.name.into(),
            demos: 0,
            attempts: 0,
            failed: 0,
            config: config.clone(),
        };
        let tid = task_id(spec.name).unwrap();
        let mut ep = 0u64;
        while done.demos < req.demos && done.attempts < req.max_attempts {
            let record = worker.run_episode(ep)?;
            done.attempts += 1;
            ep += 1;
            if !record.success {
                done.failed += 1;
                continue;
            }
            let final_state = worker.sim_mut().state()?;
            let final_joints = joints8(worker.robot(), &final_state.qpos);
            let final_pose = worker.robot().arm_states(&final_state);
            let c = shared.0.lock().unwrap();
            let mut demo = DemoRecord {
                task: spec.name.into(),
                task_id: tid,
                episode: record.episode,
                seed: record.seed,
                variation: record.variation,
                instruction: record.instruction.clone(),
                keyposes: record.keyposes,
                first_row: 0,
                rows: 0,
                lerobot_episode: None,
                frames: 0,
                keyframes: None,
            };
            match &writer {
                Writer::Dfa3(w) => {
                    let (first_row, rows) =
                        write_3dfa_rows(w, &c, &record, (final_joints, final_pose), tid, size)?;
                    debug_assert_eq!(first_row, rows_total);
                    demo.first_row = rows_total;
                    demo.rows = rows;
                    rows_total += rows;
                }
                Writer::LeRobot(w) => {
                    let (frames, keyframes) = write_lerobot_episode(w, &c, &record, size)?;
                    (demo.frames, demo.keyframes) = (frames, Some(keyframes));
                    demo.lerobot_episode = Some(lerobot_episodes);
                    lerobot_episodes += 1;
                }
            }
            drop(c);
            use std::io::Write;
            writeln!(demos_file, "{}", serde_json::to_string(&demo)?)?;
            let list = instructions
                .entry(format!("bimanual_{}", spec.name))
                .or_default()
                .entry(record.variation.to_string())
                .or_default();
            if !list.contains(&record.instruction) {
                list.push(record.instruction.clone());
            }
            done.demos += 1;
            if req.progress {
                eprintln!(
                    "collect: {} demo {}/{} (episode {}, {} keyposes)",
                    spec.name, done.demos, req.demos, record.episode, record.keyposes
                );
            }
        }
        info.tasks.push(done);
    }
    // 3DFA's instructions file: {task: {"<variation>": [instructions]}}, the instructions the demos drew.
    std::fs::write(
        req.out.join("instructions.json"),
        serde_json::to_string_pretty(&instructions)?,
    )?;
    std::fs::write(req.out.join("collect.json"), serde_json::to_string_pretty(&info)?)?;
    Ok(info)
}

/// Appends one demo's keyframe rows (all keyframes but the last, as 3DFA's converter does), returning the
/// first row and the row count. `last` is the joints and the eef state the episode ended in (the keyframe
/// after the last row).
fn write_3dfa_rows(
    w: &Py<PyAny>,
    c: &Capture,
    record: &EpisodeRecord,
    last: ([[f64; 8]; 2], [ArmState; 2]),
    tid: u8,
    size: usize,
) -> Result<(u64, u64)> {
    let (final_joints, final_pose) = last;
    let n = record.keyposes as usize;
    if c.keyframes.len() != n || record.keypose_log.len() != n {
        bail!(
            "{} episode {}: {} keyframes observed for {} keyposes",
            record.task,
            record.episode,
            c.keyframes.len(),
            n
        );
    }
    let ncam = c.keyframes[0].cameras.len();
    let (
        mut rgb,
        mut depth,
        mut prop,
        mut action,
        mut commanded,
        mut prop_j,
        mut action_j,
        mut extr,
        mut intr,
    ) = (
        Vec::new(),
        Vec::new(),
        Vec::<f32>::new(),
        Vec::<f32>::new(),
        Vec::<f32>::new(),
        Vec::<f32>::new(),
        Vec::<f32>::new(),
        Vec::<f64>::new(),
        Vec::<f64>::new(),
    );
    for (k, kf) in c.keyframes.iter().enumerate() {
        for v in &kf.cameras {
            if v.width != size || v.height != size {
                bail!("camera {} rendered {}×{}, not {size}", v.name, v.width, v.height);
            }
            rgb.extend_from_slice(&v.rgb);
            depth.extend_from_slice(&v.depth);
            extr.extend(v.extrinsics.iter().flatten());
            intr.extend(v.intrinsics.iter().flatten());
        }
        for h in &kf.proprio {
            prop.extend(state16(h));
        }
        // The action of a row is, as 3DFA's converter takes it, the eef state reached at the next keyframe
        // (that keyframe's current proprioception; after the last row, the state the episode ended in);
        // `action_commanded` is the keypose the expert commanded from the row (see docs/datasets.md).
        action.extend(state16(
            &c.keyframes.get(k + 1).map_or(final_pose, |f| f.proprio[2]),
        ));
        commanded.extend(action16(&record.keypose_log[k].action));
        prop_j.extend(flat16(&kf.joints));
        let next = c.keyframes.get(k + 1).map_or(final_joints, |f| f.joints);
        action_j.extend(flat16(&next));
    }
    let _ = ncam;
    let total = Python::attach(|py| -> PyResult<u64> {
        let b = |v: &[u8]| PyBytes::new(py, v);
        w.bind(py)
            .call_method1(
                "append",
                (
                    n,
                    b(&rgb),
                    b(bytes(&depth)),
                    b(bytes(&prop)),
                    b(bytes(&action)),
                    b(bytes(&commanded)),
                    b(bytes(&prop_j)),
                    b(bytes(&action_j)),
                    b(bytes(&extr)),
                    b(bytes(&intr)),
                    tid,
                    record.variation,
                ),
            )?
            .extract()
    })
    .map_err(py_err)?;
    Ok((total - n as u64, n as u64))
}

/// Writes one demo's dense frames as a LeRobot episode; returns its frame count and keyframe flags.
///
/// A keypose's flag goes on its first frame: the first frame whose command is that keypose's (`keypose_index`
/// starts a new value there). Frames come at a fixed rate (LeRobot's timestamps are frame_index / fps), so a
/// keypose that begins and ends between two frames has none. At the default 10 fps only the last keypose
/// can: every other runs its motion, gripper phase and settle in full (0.3 s or more), while the last ends
/// at the first tick the task succeeds. Its flag and index are then missing, and `demos.jsonl` says so
/// (`keyframes`). A middle keypose without a frame (possible only at a very low `--fps`) is refused.
fn write_lerobot_episode(
    w: &Py<PyAny>,
    c: &Capture,
    record: &EpisodeRecord,
    size: usize,
) -> Result<(u64, u32)> {
    // Frames with a command after them: the last state of the episode has none (no tick followed it).
    let frames: Vec<&Frame> = c.frames.iter().filter(|f| f.command.is_some()).collect();
    let n = frames.len();
    let ncam = c.cameras.len();
    let mut keyframe = vec![0u8; n];
    for (k, f) in frames.iter().enumerate() {
        if k == 0 || f.keypose != frames[k - 1].keypose {
            keyframe[k] = 1;
        }
    }
    let firsts: Vec<u32> = frames
        .iter()
        .zip(&keyframe)
        .filter(|(_, &k)| k == 1)
        .map(|(f, _)| f.keypose)
        .collect();
    let flagged = firsts.len() as u32;
    if flagged + 1 < record.keyposes || firsts.iter().enumerate().any(|(k, &kp)| kp != k as u32) {
        bail!(
            "{} episode {}: frames for keyposes {firsts:?} of {} (only the last may have none; raise --fps)",
            record.task,
            record.episode,
            record.keyposes
        );
    }
    let mut pngs: Vec<Vec<Vec<u8>>> = vec![Vec::with_capacity(n); ncam];
    let mut raw: Vec<Vec<u8>> = vec![Vec::with_capacity(n * size * size * 3); ncam];
    let (mut state, mut command, mut eef, mut target, mut kp) = (
        Vec::<f32>::new(),
        Vec::<f32>::new(),
        Vec::<f32>::new(),
        Vec::<f32>::new(),
        Vec::<i64>::new(),
    );
    for f in &frames {
        if f.rgb.len() != ncam {
            bail!(
                "{} episode {}: a frame without its {ncam} images",
                record.task,
                record.episode
            );
        }
        for (i, img) in f.rgb.iter().enumerate() {
            pngs[i].push(png(img, size, size)?);
            raw[i].extend_from_slice(img);
        }
        state.extend(f.joints);
        command.extend(f.command.unwrap());
        eef.extend(f.eef);
        target.extend(action16(&record.keypose_log[f.keypose as usize].action));
        kp.push(f.keypose as i64);
    }
    Python::attach(|py| -> PyResult<()> {
        let b = |v: &[u8]| PyBytes::new(py, v);
        let png_lists = PyList::new(
            py,
            pngs.iter()
                .map(|cam| PyList::new(py, cam.iter().map(|p| b(p))).unwrap()),
        )?;
        let raw_list = PyList::new(py, raw.iter().map(|r| b(r)))?;
        let vectors = PyList::new(
            py,
            [
                b(bytes(&state)),
                b(bytes(&command)),
                b(bytes(&eef)),
                b(bytes(&target)),
            ],
        )?;
        w.bind(py).call_method1(
            "add_episode",
            (
                record.instruction.clone(),
                n,
                png_lists,
                raw_list,
                vectors,
                b(&keyframe),
                b(bytes(&kp)),
            ),
        )?;
        Ok(())
    })
    .map_err(py_err)?;
    Ok((n as u64, flagged))
}

/// Reads `collect.json` and `demos.jsonl` of a collected dataset.
pub fn read_info(dir: &Path) -> Result<(CollectInfo, Vec<DemoRecord>)> {
    let info: CollectInfo = serde_json::from_str(
        &std::fs::read_to_string(dir.join("collect.json"))
            .with_context(|| format!("{} holds no collect.json", dir.display()))?,
    )?;
    let demos = std::fs::read_to_string(dir.join("demos.jsonl"))?
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(serde_json::from_str)
        .collect::<Result<Vec<DemoRecord>, _>>()?;
    Ok((info, demos))
}

/// One array read from a zarr: its raw little-endian bytes, shape and numpy dtype name.
pub type RawArray = (Vec<u8>, Vec<usize>, String);

/// A 3DFA zarr's arrays as they are stored (`f32` widens float16 exactly).
pub struct Zarr3dfaData {
    pub arrays: BTreeMap<String, RawArray>,
}

impl Zarr3dfaData {
    pub fn read(path: &Path) -> Result<Zarr3dfaData> {
        Zarr3dfaData::read_range(path, None)
    }

    /// The rows start…stop of every array (a demo's rows: a large export is read a demo at a time).
    pub fn read_rows(path: &Path, start: u64, stop: u64) -> Result<Zarr3dfaData> {
        Zarr3dfaData::read_range(path, Some((start, stop)))
    }

    fn read_range(path: &Path, rows: Option<(u64, u64)>) -> Result<Zarr3dfaData> {
        init_writers()?;
        let arrays = Python::attach(|py| -> PyResult<BTreeMap<String, RawArray>> {
            let m = io_module(py)?;
            let (start, stop) = (rows.map(|r| r.0), rows.map(|r| r.1));
            let raw: BTreeMap<String, (Bound<'_, PyBytes>, Vec<usize>, String)> = m
                .getattr("read_3dfa")?
                .call1((path.to_string_lossy().to_string(), start, stop))?
                .extract()?;
            Ok(raw
                .into_iter()
                .map(|(k, (b, s, d))| (k, (b.as_bytes().to_vec(), s, d)))
                .collect())
        })
        .map_err(py_err)?;
        Ok(Zarr3dfaData { arrays })
    }
    pub fn has(&self, key: &str) -> bool {
        self.arrays.contains_key(key)
    }
    pub fn shape(&self, key: &str) -> &[usize] {
        &self.arrays[key].1
    }
    /// A float array's values as f32 (float16 and float32 arrays).
    pub fn f32(&self, key: &str) -> Vec<f32> {
        let (b, _, dt) = &self.arrays[key];
        match dt.as_str() {
            "float32" => b
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
                .collect(),
            "float16" => b
                .chunks_exact(2)
                .map(|c| f16_to_f32(u16::from_le_bytes([c[0], c[1]])))
                .collect(),
            other => panic!("{key} is {other}, not a float array"),
        }
    }
    pub fn u8(&self, key: &str) -> &[u8] {
        &self.arrays[key].0
    }
}

/// IEEE half to single precision (exact).
pub fn f16_to_f32(h: u16) -> f32 {
    let sign = ((h >> 15) as u32) << 31;
    let exp = ((h >> 10) & 0x1f) as u32;
    let frac = (h & 0x3ff) as u32;
    let bits = match exp {
        0 if frac == 0 => sign,
        0 => {
            // Subnormal: normalise.
            let mut e = 127 - 15 + 1;
            let mut f = frac;
            while f & 0x400 == 0 {
                f <<= 1;
                e -= 1;
            }
            sign | ((e as u32) << 23) | ((f & 0x3ff) << 13)
        }
        31 => sign | 0x7f80_0000 | (frac << 13),
        _ => sign | ((exp + 127 - 15) << 23) | (frac << 13),
    };
    f32::from_bits(bits)
}
