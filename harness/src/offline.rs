//! `harness offline-eval`: the MV-Actor paper's offline action metrics (Table 3) on a collected 3DFA
//! dataset. Each keyframe row's observation (cameras, proprioception, instruction) is handed to the policy,
//! whose keypose is scored against the row's `action` (`Against::Action`, the default: as in 3DFA's data, the
//! pose reached at the next keyframe) or `action_commanded` (`Against::Commanded`: the keypose the expert
//! commanded; a dataset collected before that array existed holds the commanded keypose as its `action`, and
//! then both name it).
//!
//! The oracle needs true simulator state, which a dataset does not hold, so every demo is re-simulated from
//! its recorded seed with the configuration it was collected with, through the ordinary episode loop: at
//! keyframe k the simulation stands exactly where the demo stood (the episode is deterministic given its
//! seed), the policy under test gets row k's observation (with the expert's keypose from the re-simulated
//! state, which only the oracle reads), and the simulation is then driven by the demo's own action (teacher
//! forcing: the expert's keypose, which is the demo's commanded action at full precision), so the next
//! keyframe is the
//! demo's next keyframe whatever the policy predicted. A re-simulated
//! expert keypose that differs from the recorded commanded action means the replay diverged: that is an
//! error.
//!
//! Metrics, as 3DFA computes them (`utils/trainers/utils.py` `compute_metrics`): `contract::metrics`.

use crate::dataset::{read_info, DemoRecord, Format, Zarr3dfaData, PERACT2_TASKS};
use crate::episode::Worker;
use anyhow::{bail, Context, Result};
use contract::{
    Action, ArmState, CameraObservation, EpisodeInfo, Observation, ObservationNeeds, Policy, PolicyError,
};
use serde::Serialize;
use std::path::Path;
use std::sync::{Arc, Mutex};

/// What a prediction is scored against.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Against {
    /// The row's `action`: the pose reached at the next keyframe (3DFA's converter's action).
    #[default]
    Action,
    /// The row's `action_commanded`: the keypose the expert commanded from the row.
    Commanded,
}

impl Against {
    pub fn describe(self, has_commanded: bool) -> &'static str {
        match (self, has_commanded) {
            (Against::Action, true) => "`action`: the pose reached at the next keyframe (3DFA's)",
            (Against::Commanded, true) => "`action_commanded`: the keypose the expert commanded",
            (_, false) => "`action`: the keypose the expert commanded (a dataset collected before `action_commanded` existed)",
        }
    }
}

pub use contract::metrics::{Metrics, Sums, POS_ACC_M, ROT_ACC_L1};

#[derive(Debug, Serialize)]
pub struct OfflineReport {
    pub policy: String,
    pub dataset: String,
    pub oracle_source: &'static str,
    /// What the predictions were scored against (`Against::describe`).
    pub scored_against: &'static str,
    /// In the dataset's task order.
    pub per_task: Vec<(String, Metrics)>,
    pub pooled: Metrics,
}

impl OfflineReport {
    pub fn to_markdown(&self) -> String {
        let mut s = format!("Offline action metrics (MV-Actor Table 3; 3DFA's definitions) of `{}` on {}, scored against {}\n\n", self.policy, self.dataset, self.scored_against);
        s.push_str("| task | rows | pos_l2 (m) | pos_acc@0.01 (%) | rot_l1 | rot_acc@0.025 (%) | gripper (%) |\n|---|---:|---:|---:|---:|---:|---:|\n");
        let line = |name: &str, m: &Metrics| {
            format!(
                "| {name} | {} | {:.4} | {:.1} | {:.4} | {:.1} | {:.1} |\n",
                m.rows,
                m.pos_l2,
                100.0 * m.pos_acc,
                m.rot_l1,
                100.0 * m.rot_acc,
                100.0 * m.gripper_acc
            )
        };
        for (t, m) in &self.per_task {
            s.push_str(&line(t, m));
        }
        s.push_str(&line("pooled", &self.pooled));
        s
    }
}

/// The observation data of one keyframe row, as the dataset holds it.
pub(crate) struct Row {
    pub cameras: Vec<CameraObservation>,
    pub proprio: [[ArmState; 2]; 3],
    /// The keypose the expert commanded (what the demo executed).
    pub commanded: [f32; 16],
}

#[derive(Default)]
struct ReplayState {
    rows: Vec<Row>,
    /// Per row: the policy's prediction as 2×8, or None when it gave none.
    predictions: Vec<Option<[[f64; 8]; 2]>>,
    diverged: Option<String>,
}

/// Wraps the policy under test: hands it the dataset's observation of each keyframe, keeps its prediction,
/// and drives the simulation with the demo's recorded action.
struct Replay {
    inner: Box<dyn Policy>,
    state: Arc<Mutex<ReplayState>>,
}

fn to8(k: &contract::ArmKeypose) -> [f64; 8] {
    ArmState {
        position: k.position,
        quat_xyzw: k.quat_xyzw,
        gripper_open: k.gripper_open,
    }
    .to_vec8()
}

fn keypose(v: &[f32]) -> contract::ArmKeypose {
    let f = |i: usize| v[i] as f64;
    contract::ArmKeypose {
        position: [f(0), f(1), f(2)],
        quat_xyzw: [f(3), f(4), f(5), f(6)],
        gripper_open: v[7] >= 0.5,
        ignore_collisions: false,
    }
}

impl Policy for Replay {
    fn name(&self) -> String {
        format!("replay({})", self.inner.name())
    }
    fn needs(&self) -> ObservationNeeds {
        ObservationNeeds {
            cameras: false,
            expert: true,
            segmentation: false,
        }
    }
    fn reset(&mut self, episode: &EpisodeInfo) -> Result<(), PolicyError> {
        self.inner.reset(episode)
    }
    fn act(&mut self, obs: &Observation) -> Result<Action, PolicyError> {
        let mut st = self.state.lock().unwrap();
        let k = obs.step as usize;
        let Some(row) = st.rows.get(k) else {
            return Err(PolicyError::Stop("the demo's keyframes are done".into()));
        };
        let needs = self.inner.needs();
        let dataset_obs = Observation {
            cameras: if needs.cameras {
                row.cameras.clone()
            } else {
                Vec::new()
            },
            proprio: row.proprio,
            expert: if needs.expert { obs.expert } else { None },
            ..obs.clone()
        };
        let recorded = Action {
            left: keypose(&row.commanded[..8]),
            right: keypose(&row.commanded[8..]),
        };
        if let Some(e) = obs.expert {
            let (a, b) = (
                [to8(&e.left), to8(&e.right)],
                [to8(&recorded.left), to8(&recorded.right)],
            );
            let off = (0..2)
                .flat_map(|h| (0..8).map(move |i| (h, i)))
                .map(|(h, i)| (a[h][i] - b[h][i]).abs())
                .fold(0.0, f64::max);
            // The recorded action is float32: the re-simulated one agrees to float32 rounding.
            if off > 1e-5 && st.diverged.is_none() {
                st.diverged = Some(format!("keyframe {k}: the re-simulated expert keypose differs from the recorded action by {off:.2e}"));
            }
        }
        drop(st);
        let pred = self
            .inner
            .act(&dataset_obs)
            .ok()
            .map(|a| [to8(&a.left), to8(&a.right)]);
        self.state.lock().unwrap().predictions.push(pred);
        // The simulation follows the demo: the expert's keypose from the re-simulated state is the demo's
        // action at full precision (the dataset holds it as float32; executing the rounded one would nudge
        // the physics by ~1e-8 m, which contacts amplify over later keyposes).
        Ok(obs.expert.unwrap_or(recorded))
    }
}

/// The dataset's arrays, widened to f32 once.
pub(crate) struct Arrays<'a> {
    shape: [usize; 3],
    rgb: &'a [u8],
    depth: Vec<f32>,
    prop: Vec<f32>,
    action: Vec<f32>,
    /// `action_commanded`, or `action` in a dataset collected before it existed.
    commanded: Vec<f32>,
    pub has_commanded: bool,
    extr: Vec<f32>,
    intr: Vec<f32>,
}

impl<'a> Arrays<'a> {
    pub fn new(data: &'a Zarr3dfaData) -> Arrays<'a> {
        let [ncam, _, h, w] = data.shape("rgb")[1..] else {
            panic!("rgb rows are (cams, 3, H, W)")
        };
        Arrays {
            shape: [ncam, h, w],
            rgb: data.u8("rgb"),
            depth: data.f32("depth"),
            prop: data.f32("proprioception"),
            action: data.f32("action"),
            commanded: data.f32(if data.has("action_commanded") {
                "action_commanded"
            } else {
                "action"
            }),
            has_commanded: data.has("action_commanded"),
            extr: data.f32("extrinsics"),
            intr: data.f32("intrinsics"),
        }
    }
}

/// The rows of one demo; the camera views only when the policy sees cameras (`with_views`).
pub(crate) fn rows_of(a: &Arrays<'_>, demo: &DemoRecord, cameras: &[String], with_views: bool) -> Vec<Row> {
    let [ncam, h, w] = a.shape;
    let (rgb, depth, prop, commanded, extr, intr) =
        (a.rgb, &a.depth, &a.prop, &a.commanded, &a.extr, &a.intr);
    (demo.first_row as usize..(demo.first_row + demo.rows) as usize)
        .map(|r| {
            let cams = (0..if with_views { ncam } else { 0 })
                .map(|c| {
                    let img = &rgb[(r * ncam + c) * 3 * h * w..(r * ncam + c + 1) * 3 * h * w];
                    let mut hwc = vec![0u8; 3 * h * w];
                    for ch in 0..3 {
                        for p in 0..h * w {
                            hwc[p * 3 + ch] = img[ch * h * w + p];
                        }
                    }
                    let e = &extr[(r * ncam + c) * 16..(r * ncam + c + 1) * 16];
                    let k = &intr[(r * ncam + c) * 9..(r * ncam + c + 1) * 9];
                    let mut view = CameraObservation {
                        name: cameras.get(c).cloned().unwrap_or_default(),
                        width: w,
                        height: h,
                        rgb: hwc,
                        depth: depth[(r * ncam + c) * h * w..(r * ncam + c + 1) * h * w].to_vec(),
                        intrinsics: std::array::from_fn(|i| std::array::from_fn(|j| k[i * 3 + j] as f64)),
                        extrinsics: std::array::from_fn(|i| std::array::from_fn(|j| e[i * 4 + j] as f64)),
                        ..Default::default()
                    };
                    view.compute_point_cloud();
                    view
                })
                .collect();
            let p = &prop[r * 48..(r + 1) * 48];
            let arm = |o: usize| ArmState {
                position: [p[o] as f64, p[o + 1] as f64, p[o + 2] as f64],
                quat_xyzw: std::array::from_fn(|i| p[o + 3 + i] as f64),
                gripper_open: p[o + 7] >= 0.5,
            };
            let proprio = std::array::from_fn(|t| [arm(t * 16), arm(t * 16 + 8)]);
            Row {
                cameras: cams,
                proprio,
                commanded: commanded[r * 16..(r + 1) * 16].try_into().unwrap(),
            }
        })
        .collect()
}

/// Scores `make_policy`'s policy on every keyframe of the 3DFA dataset in `dir`, of the tasks in `only`
/// (all of the dataset's when empty; one the dataset lacks is an error naming those it holds).
pub fn offline_eval(
    dir: &Path,
    only: &[String],
    policy_name: &str,
    against: Against,
    make_policy: &dyn Fn() -> Result<Box<dyn Policy>>,
) -> Result<OfflineReport> {
    let (mut info, demos) = read_info(dir)?;
    if !only.is_empty() {
        if let Some(missing) = only.iter().find(|t| !info.tasks.iter().any(|d| &d.task == *t)) {
            let held: Vec<&str> = info.tasks.iter().map(|d| d.task.as_str()).collect();
            bail!(
                "{} holds no demos of task {missing}; its tasks: {}",
                dir.display(),
                held.join(", ")
            );
        }
        info.tasks.retain(|d| only.contains(&d.task));
    }
    if info.format != Format::Dfa3 {
        bail!(
            "offline-eval reads a 3dfa dataset; {} holds a {:?} one",
            dir.display(),
            info.format
        );
    }
    let data = Zarr3dfaData::read(&dir.join(format!("{}.zarr", info.split))).context("reading the zarr")?;
    let arrays = Arrays::new(&data);
    let action = match against {
        Against::Action => &arrays.action,
        Against::Commanded => &arrays.commanded,
    };
    let mut per_task = Vec::new();
    let mut pooled = Sums::default();
    for t in &info.tasks {
        let spec = tasks::find(&t.task)
            .with_context(|| format!("the dataset's task {} is not registered", t.task))?;
        let state = Arc::new(Mutex::new(ReplayState::default()));
        let inner = make_policy()?;
        if inner.needs().segmentation {
            bail!(
                "policy {policy_name} needs segmentation, which a 3dfa dataset does not hold (rgb, depth, cameras only): offline-eval cannot replay its views; measure it with `harness run --policy {policy_name}`"
            );
        }
        let with_views = inner.needs().cameras;
        let replay = Replay {
            inner,
            state: state.clone(),
        };
        let mut worker = Worker::new(spec, Box::new(replay), &t.config)?;
        let mut sums = Sums::default();
        for demo in demos.iter().filter(|d| d.task == t.task) {
            let tid = data.u8("task_id")[demo.first_row as usize];
            if PERACT2_TASKS[tid as usize] != format!("bimanual_{}", t.task) {
                bail!(
                    "demo {} of {}: row {} has task_id {tid}",
                    demo.episode,
                    t.task,
                    demo.first_row
                );
            }
            {
                let mut st = state.lock().unwrap();
                *st = ReplayState {
                    rows: rows_of(&arrays, demo, &info.cameras, with_views),
                    ..Default::default()
                };
            }
            let record = worker.run_episode(demo.episode)?;
            if record.seed != demo.seed {
                bail!(
                    "{} episode {}: re-simulated with seed {}, recorded {}",
                    t.task,
                    demo.episode,
                    record.seed,
                    demo.seed
                );
            }
            let st = state.lock().unwrap();
            if let Some(d) = &st.diverged {
                bail!(
                    "{} episode {} (seed {}): the replay diverged from the demo: {d}",
                    t.task,
                    demo.episode,
                    demo.seed
                );
            }
            if st.predictions.len() as u64 != demo.rows {
                bail!(
                    "{} episode {}: {} keyframes replayed of {} rows ({:?})",
                    t.task,
                    demo.episode,
                    st.predictions.len(),
                    demo.rows,
                    record.failure_reason
                );
            }
            for (k, pred) in st.predictions.iter().enumerate() {
                let r = demo.first_row as usize + k;
                let gt = &action[r * 16..(r + 1) * 16];
                sums.rows += 1;
                let pred = pred.unwrap_or_else(|| {
                    sums.failed += 1;
                    let p = st.rows[k].proprio[2];
                    [p[0].to_vec8(), p[1].to_vec8()]
                });
                sums.add(&pred[0], &gt[..8]);
                sums.add(&pred[1], &gt[8..]);
            }
        }
        pooled.merge(&sums);
        per_task.push((t.task.clone(), sums.metrics()));
    }
    Ok(OfflineReport {
        policy: policy_name.into(),
        dataset: dir.display().to_string(),
        oracle_source:
            "re-simulated from each demo's recorded seed, teacher-forced with the recorded commanded actions",
        scored_against: against.describe(arrays.has_commanded),
        per_task,
        pooled: pooled.metrics(),
    })
}
