//! `harness replay`: an episode rebuilt from its record alone and executed again.
//!
//! An episode is a function of (run configuration, episode index) and of the actions its policy returned:
//! the task's setup draws from the episode's seed, and the executor and success checks are deterministic.
//! Every
//! record keeps each keypose's action (both arms' targets, gripper and ignore_collisions), so the episode can
//! be run again after the fact without the policy that produced it (a GPU policy on a cluster, a deleted
//! policy file): a `ReplayPolicy` hands the recorded actions back in order to the same `Worker` loop a run
//! uses. The replayed record is then compared with the stored one (success, keyposes, and per keypose: tries,
//! reached, rejected, remaining position error to `POS_ERR_TOLERANCE_M`), and the first keypose where they
//! part
//! is named. A `FrameWriter` observer renders the chosen cameras at every keypose (the view the policy acted
//! on) and once more after the last, as PNGs.

use crate::episode::{EpisodeObserver, Worker};
use crate::observe::{camera_ids, observe_cameras};
use crate::records::{EpisodeRecord, RunConfig};
use crate::snapshot::write_png;
use anyhow::{bail, Context, Result};
use contract::{
    Action, ArmKeypose, CameraObservation, EpisodeInfo, Observation, ObservationNeeds, Policy, PolicyError,
};
use robot::{KeyposeOutcome, Timer};
use scenes::{Sim, SimState};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// How far a replayed keypose's remaining position error may be from the recorded one (metres). Replays are
/// bit-identical on one machine; the tolerance only absorbs the last digit of the JSON round trip.
pub const POS_ERR_TOLERANCE_M: f64 = 1e-9;

/// One arm's recorded target as written in episodes.jsonl: a NaN a policy returned is written as `null`.
#[derive(Deserialize)]
struct LoggedArm {
    position: [Option<f64>; 3],
    quat_xyzw: [Option<f64>; 4],
    gripper_open: bool,
    ignore_collisions: bool,
}

impl LoggedArm {
    fn keypose(&self) -> ArmKeypose {
        let nan = |v: &Option<f64>| v.unwrap_or(f64::NAN);
        ArmKeypose {
            position: self.position.each_ref().map(nan),
            quat_xyzw: self.quat_xyzw.each_ref().map(nan),
            gripper_open: self.gripper_open,
            ignore_collisions: self.ignore_collisions,
        }
    }
}

#[derive(Deserialize)]
struct LoggedAction {
    left: LoggedArm,
    right: LoggedArm,
}

/// One keypose of the keypose log as written (`records::KeyposeRecord`, NaNs as `null`).
#[derive(Deserialize)]
struct LoggedKeypose {
    action: LoggedAction,
    tries: u32,
    reached: [bool; 2],
    pos_err: [Option<f64>; 2],
    rejected: [Option<String>; 2],
    #[serde(default)]
    notes: Vec<String>,
    success: bool,
    #[serde(default)]
    grasp_events: Vec<String>,
}

/// The fields of a stored record that a replay needs and checks.
#[derive(Deserialize)]
struct LoggedEpisode {
    task: String,
    episode: u64,
    seed: u64,
    variation: u32,
    success: bool,
    keyposes: u32,
    #[serde(default)]
    stage: u32,
    failure_reason: Option<String>,
    #[serde(default)]
    keypose_log: Option<Vec<LoggedKeypose>>,
}

/// A recorded keypose: the action and what the executor made of it.
#[derive(Clone, Debug)]
pub struct RecordedKeypose {
    pub action: Action,
    pub outcome: KeyposeOutcome,
}

/// An episode as its run directory holds it.
#[derive(Clone, Debug)]
pub struct RecordedEpisode {
    pub task: String,
    pub episode: u64,
    pub seed: u64,
    pub variation: u32,
    pub success: bool,
    pub keyposes: u32,
    pub stage: u32,
    pub failure_reason: Option<String>,
    pub log: Vec<RecordedKeypose>,
}

impl RecordedEpisode {
    /// Parses one line of episodes.jsonl.
    pub fn parse(line: &str) -> Result<RecordedEpisode> {
        let e: LoggedEpisode = serde_json::from_str(line)?;
        let Some(log) = e.keypose_log else {
            bail!(
                "the record of episode {} has no keypose_log (written by a harness too old to replay)",
                e.episode
            )
        };
        let log = log
            .into_iter()
            .map(|k| RecordedKeypose {
                action: Action {
                    left: k.action.left.keypose(),
                    right: k.action.right.keypose(),
                },
                outcome: KeyposeOutcome {
                    tries: k.tries,
                    reached: k.reached,
                    pos_err: k.pos_err.map(|v| v.unwrap_or(f64::NAN)),
                    rejected: k.rejected,
                    notes: k.notes,
                    success: k.success,
                    grasp_events: k.grasp_events,
                },
            })
            .collect();
        Ok(RecordedEpisode {
            task: e.task,
            episode: e.episode,
            seed: e.seed,
            variation: e.variation,
            success: e.success,
            keyposes: e.keyposes,
            stage: e.stage,
            failure_reason: e.failure_reason,
            log,
        })
    }
}

/// A run directory's configuration and records, as replay reads them (no lock: reading never writes).
pub struct RecordedRun {
    pub dir: PathBuf,
    pub config: RunConfig,
    /// Every record, in the order the file holds them.
    pub episodes: Vec<RecordedEpisode>,
}

impl RecordedRun {
    pub fn load(dir: &Path) -> Result<RecordedRun> {
        let cfg_path = dir.join("config.json");
        let text = std::fs::read_to_string(&cfg_path)
            .with_context(|| format!("{} has no config.json: not a run directory of one task (for `run --task all`, give one task's subdirectory)", dir.display()))?;
        let config: RunConfig = serde_json::from_str(&text)
            .with_context(|| format!("{} is not a run configuration", cfg_path.display()))?;
        let path = dir.join("episodes.jsonl");
        let text = std::fs::read_to_string(&path).with_context(|| {
            format!(
                "{} has no episodes.jsonl (a summary alone cannot be replayed)",
                dir.display()
            )
        })?;
        // A line cut off by a killed run is not an episode (the run drops it when it resumes).
        let complete = text.rfind('\n').map_or(0, |i| i + 1);
        let mut episodes = Vec::new();
        for (i, line) in text[..complete].lines().enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            episodes
                .push(RecordedEpisode::parse(line).with_context(|| {
                    format!("{} line {} is not an episode record", path.display(), i + 1)
                })?);
        }
        Ok(RecordedRun {
            dir: dir.to_path_buf(),
            config,
            episodes,
        })
    }

    pub fn episode(&self, index: u64) -> Result<&RecordedEpisode> {
        self.episodes
            .iter()
            .find(|e| e.episode == index)
            .with_context(|| {
                let have: Vec<u64> = self.episodes.iter().map(|e| e.episode).collect();
                format!(
                    "{} holds no record of episode {index} (it holds {} episodes{})",
                    self.dir.display(),
                    have.len(),
                    range_note(&have)
                )
            })
    }
}

fn range_note(have: &[u64]) -> String {
    match (have.iter().min(), have.iter().max()) {
        (Some(a), Some(b)) => format!(", indices {a}..={b}"),
        _ => String::new(),
    }
}

/// Plays a recorded episode's actions back in order. Where the record ends before success and before the
/// keypose limit, the original policy ended the episode (an error, a stop, a lost server): the replay ends it
/// there too, with the same reason.
pub struct ReplayPolicy {
    actions: Vec<Action>,
    /// The recorded reason, when the policy ended the episode itself.
    ended: Option<PolicyError>,
}

impl ReplayPolicy {
    pub fn new(rec: &RecordedEpisode, max_keyposes: u32) -> ReplayPolicy {
        let actions: Vec<Action> = rec.log.iter().map(|k| k.action).collect();
        let ended_by_policy = !rec.success && (actions.len() as u32) < max_keyposes;
        let ended = ended_by_policy
            .then(|| PolicyError::from_reason(rec.failure_reason.as_deref().unwrap_or_default()));
        ReplayPolicy { actions, ended }
    }
}

impl Policy for ReplayPolicy {
    fn name(&self) -> String {
        "replay".into()
    }
    fn needs(&self) -> ObservationNeeds {
        ObservationNeeds {
            cameras: false,
            expert: false,
            segmentation: false,
        }
    }
    fn reset(&mut self, _episode: &EpisodeInfo) -> Result<(), PolicyError> {
        Ok(())
    }
    fn act(&mut self, obs: &Observation) -> Result<Action, PolicyError> {
        match self.actions.get(obs.step as usize) {
            Some(a) => Ok(*a),
            None => Err(self
                .ended
                .clone()
                .unwrap_or_else(|| PolicyError::Stop(format!("the record has no keypose {}", obs.step)))),
        }
    }
}

/// One view written by a replay.
#[derive(Clone, Debug, Serialize)]
pub struct Frame {
    /// The keypose the view was taken before (the view its action was chosen on), or None for the state after
    /// the last keypose.
    pub keypose: Option<u32>,
    pub camera: String,
    pub path: PathBuf,
}

/// Where a replay writes its views and how large.
#[derive(Clone, Debug)]
pub struct FrameOptions {
    pub dir: PathBuf,
    pub cameras: Vec<String>,
    /// Square image size of the written views (the run's own size by default).
    pub size: usize,
}

/// The file of one view: `kp03_front.png`, `final_front.png`.
pub fn frame_name(keypose: Option<u32>, camera: &str) -> String {
    match keypose {
        Some(k) => format!("kp{k:02}_{camera}.png"),
        None => format!("final_{camera}.png"),
    }
}

/// Writes every observation's views (the cameras as the observer asked for them) and forwards every hook to
/// an inner observer (a Rerun recorder), so one replay can do both.
struct FrameWriter {
    /// Whether views are written at all (decided when the worker is built: it renders only then).
    enabled: bool,
    /// The cameras whose views are written (the worker may render more, for a recording).
    cameras: Vec<String>,
    /// The current episode's frame directory (set by the `Replayer` before each episode).
    dir: Arc<Mutex<Option<PathBuf>>>,
    frames: Arc<Mutex<Vec<Frame>>>,
    inner: Option<Box<dyn EpisodeObserver>>,
}

impl EpisodeObserver for FrameWriter {
    fn wants_views(&self) -> bool {
        self.enabled || self.inner.as_ref().is_some_and(|o| o.wants_views())
    }
    fn wants_corrupted_views(&self) -> bool {
        self.inner.as_ref().is_some_and(|o| o.wants_corrupted_views())
    }
    fn wants_clean_views(&self) -> bool {
        self.inner.as_ref().is_some_and(|o| o.wants_clean_views())
    }
    fn wants_ticks(&self) -> bool {
        self.inner.as_ref().is_some_and(|o| o.wants_ticks())
    }
    fn on_start(&mut self, sim: &Sim) -> Result<()> {
        self.inner.as_mut().map_or(Ok(()), |o| o.on_start(sim))
    }
    fn on_episode(
        &mut self,
        info: &EpisodeInfo,
        seed: u64,
        stages: &[&'static str],
        state: &SimState,
    ) -> Result<()> {
        self.inner
            .as_mut()
            .map_or(Ok(()), |o| o.on_episode(info, seed, stages, state))
    }
    fn on_clean_views(&mut self, step: u32, views: &[CameraObservation]) -> Result<()> {
        self.inner
            .as_mut()
            .map_or(Ok(()), |o| o.on_clean_views(step, views))
    }
    fn on_observation(&mut self, obs: &Observation) -> Result<()> {
        if let Some(dir) = self.dir.lock().unwrap().as_ref() {
            let mut frames = self.frames.lock().unwrap();
            for v in obs.cameras.iter().filter(|v| self.cameras.contains(&v.name)) {
                let path = dir.join(frame_name(Some(obs.step), &v.name));
                write_png(&path, v, false)?;
                frames.push(Frame {
                    keypose: Some(obs.step),
                    camera: v.name.clone(),
                    path,
                });
            }
        }
        self.inner.as_mut().map_or(Ok(()), |o| o.on_observation(obs))
    }
    fn on_tick(&mut self, state: &SimState, success: bool, stage: usize) {
        if let Some(o) = self.inner.as_mut() {
            o.on_tick(state, success, stage)
        }
    }
    fn on_keypose(
        &mut self,
        step: u32,
        action: &Action,
        outcome: &KeyposeOutcome,
        state: &SimState,
    ) -> Result<()> {
        self.inner
            .as_mut()
            .map_or(Ok(()), |o| o.on_keypose(step, action, outcome, state))
    }
    fn on_end(&mut self, record: &EpisodeRecord) -> Result<()> {
        self.inner.as_mut().map_or(Ok(()), |o| o.on_end(record))
    }
}

/// Where a replayed episode first parts from its record.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Divergence {
    /// The first keypose that differs, or None when the keyposes agree and the outcome differs.
    pub keypose: Option<u32>,
    /// What differs there, `field: recorded → replayed`.
    pub differences: Vec<String>,
}

impl std::fmt::Display for Divergence {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.keypose {
            Some(k) => write!(f, "diverges at keypose {k}: {}", self.differences.join("; ")),
            None => write!(f, "diverges in the outcome: {}", self.differences.join("; ")),
        }
    }
}

/// What a replay found.
#[derive(Clone, Debug, Serialize)]
pub struct ReplayReport {
    pub task: String,
    pub episode: u64,
    pub policy: String,
    pub recorded_success: bool,
    pub replayed_success: bool,
    pub keyposes: u32,
    /// None when the replay reproduces the record.
    pub divergence: Option<Divergence>,
    /// The largest difference of a remaining position error between record and replay (metres).
    pub max_pos_err_diff_m: f64,
    pub frames: Vec<Frame>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub recording: Option<PathBuf>,
}

impl ReplayReport {
    pub fn reproduces(&self) -> bool {
        self.divergence.is_none()
    }
}

/// Compares a replayed record with the stored one: the first keypose where tries, reached, rejected, success,
/// grasp events or the remaining position error (beyond `POS_ERR_TOLERANCE_M`; NaN only against NaN) differ,
/// else the outcome (success, keyposes, stages reached, failure reason).
pub fn compare(recorded: &RecordedEpisode, replayed: &EpisodeRecord) -> (Option<Divergence>, f64) {
    let mut max_diff = 0.0f64;
    for (k, (a, b)) in recorded.log.iter().zip(&replayed.keypose_log).enumerate() {
        let (a, b) = (&a.outcome, &b.outcome);
        let mut d = Vec::new();
        if a.tries != b.tries {
            d.push(format!("tries: {} → {}", a.tries, b.tries));
        }
        for arm in contract::Arm::BOTH {
            let i = arm.index();
            let name = arm.name();
            if a.reached[i] != b.reached[i] {
                d.push(format!("{name} reached: {} → {}", a.reached[i], b.reached[i]));
            }
            if a.rejected[i] != b.rejected[i] {
                d.push(format!(
                    "{name} rejected: {:?} → {:?}",
                    a.rejected[i], b.rejected[i]
                ));
            }
            let (x, y) = (a.pos_err[i], b.pos_err[i]);
            match (x.is_nan(), y.is_nan()) {
                (true, true) => {}
                (false, false) => {
                    max_diff = max_diff.max((x - y).abs());
                    if (x - y).abs() > POS_ERR_TOLERANCE_M {
                        d.push(format!("{name} position error: {x:.9} m → {y:.9} m"));
                    }
                }
                _ => d.push(format!("{name} position error: {x} → {y}")),
            }
        }
        if a.success != b.success {
            d.push(format!("success at this keypose: {} → {}", a.success, b.success));
        }
        if a.grasp_events != b.grasp_events {
            d.push(format!(
                "grasp events: {:?} → {:?}",
                a.grasp_events, b.grasp_events
            ));
        }
        if !d.is_empty() {
            return (
                Some(Divergence {
                    keypose: Some(k as u32),
                    differences: d,
                }),
                max_diff,
            );
        }
    }
    let mut d = Vec::new();
    if recorded.log.len() != replayed.keypose_log.len() {
        d.push(format!(
            "keyposes: {} → {}",
            recorded.log.len(),
            replayed.keypose_log.len()
        ));
    }
    if recorded.success != replayed.success {
        d.push(format!("success: {} → {}", recorded.success, replayed.success));
    }
    if recorded.stage != replayed.stage {
        d.push(format!("stages reached: {} → {}", recorded.stage, replayed.stage));
    }
    if recorded.failure_reason != replayed.failure_reason {
        d.push(format!(
            "failure reason: {:?} → {:?}",
            recorded.failure_reason, replayed.failure_reason
        ));
    }
    let first = recorded.log.len().min(replayed.keypose_log.len()) as u32;
    let divergence = (!d.is_empty()).then(|| Divergence {
        keypose: (recorded.log.len() != replayed.keypose_log.len()).then_some(first),
        differences: d,
    });
    (divergence, max_diff)
}

/// Replays the episodes of one run directory on one worker (one scene load for all of them).
pub struct Replayer {
    worker: Worker,
    config: RunConfig,
    frames: Arc<Mutex<Vec<Frame>>>,
    frame_dir: Arc<Mutex<Option<PathBuf>>>,
    frame_opts: Option<FrameOptions>,
    final_cameras: Vec<usize>,
    recording: Option<PathBuf>,
}

impl Replayer {
    /// A replayer of `run`'s episodes. With `frames`, every keypose's views of its cameras are written as
    /// PNGs
    /// (into `frames.dir/<task>/epNNNN/` when replaying several, see `replay`); with `recorder`, the replay
    /// is
    /// also recorded (`run --record`'s observer).
    pub fn new(
        run: &RecordedRun,
        frames: Option<FrameOptions>,
        recorder: Option<(Box<dyn EpisodeObserver>, PathBuf)>,
    ) -> Result<Replayer> {
        let spec = tasks::find(&run.config.task).with_context(|| {
            format!(
                "{}: unknown task `{}` in config.json",
                run.dir.display(),
                run.config.task
            )
        })?;
        let mut config = run.config.clone();
        match (&frames, &recorder) {
            (Some(f), None) => {
                // Only the frames' cameras, at their size; they are RGB, which no depth corruption touches.
                config.cameras = f.cameras.clone();
                config.render.width = f.size;
                config.render.height = f.size;
                config.depth_corruption = "none".into();
                config.depth_repair = "none".into();
            }
            // A recording shows what the run's cameras showed the policy (its size, corruption and repair);
            // the frames are written from those views.
            (Some(f), Some(_)) => {
                if let Some(c) = f.cameras.iter().find(|c| !run.config.cameras.contains(c)) {
                    bail!("with --record the views written are the run's cameras ({}); `{c}` is not one of them", run.config.cameras.join(", "));
                }
            }
            (None, _) => {}
        }
        config.validate()?;
        let current = scenes::mujoco_version()?;
        if current != run.config.mujoco_version {
            eprintln!("harness: note: {} was run on mujoco {}, this harness loads {current}: a replay may part from the record", run.dir.display(), run.config.mujoco_version);
        }
        let shared = Arc::new(Mutex::new(Vec::new()));
        let (inner, recording) = match recorder {
            Some((o, path)) => (Some(o), Some(path)),
            None => (None, None),
        };
        let frame_dir = Arc::new(Mutex::new(None));
        let cameras = frames.as_ref().map(|f| f.cameras.clone()).unwrap_or_default();
        let observer = FrameWriter {
            enabled: frames.is_some(),
            cameras: cameras.clone(),
            dir: frame_dir.clone(),
            frames: shared.clone(),
            inner,
        };
        // Built with a placeholder; each episode gets its own ReplayPolicy through `replace_policy`.
        let placeholder = Box::new(ReplayPolicy {
            actions: Vec::new(),
            ended: None,
        });
        let mut worker = Worker::with_observer(spec, placeholder, &config, Some(Box::new(observer)))?;
        let final_cameras = camera_ids(worker.sim_mut(), &cameras)?;
        Ok(Replayer {
            worker,
            config,
            frames: shared,
            frame_dir,
            frame_opts: frames,
            final_cameras,
            recording,
        })
    }

    /// Replays one recorded episode; its views go to `frame_dir` (when frames were asked for).
    pub fn replay(&mut self, rec: &RecordedEpisode, frame_dir: Option<&Path>) -> Result<ReplayReport> {
        if rec.task != self.config.task {
            bail!(
                "episode {} is of task {}, the run's configuration of {}",
                rec.episode,
                rec.task,
                self.config.task
            );
        }
        let frame_dir = if self.frame_opts.is_some() {
            frame_dir
        } else {
            None
        };
        if let Some(dir) = frame_dir {
            std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        }
        *self.frame_dir.lock().unwrap() = frame_dir.map(Path::to_path_buf);
        self.frames.lock().unwrap().clear();
        self.worker
            .set_policy(Box::new(ReplayPolicy::new(rec, self.config.max_keyposes)));
        let replayed = self.worker.run_episode(rec.episode)?;
        if replayed.seed != rec.seed || replayed.variation != rec.variation {
            bail!(
                "episode {} of this configuration has seed {} and variation {}, the record {} and {}: the record is not of this run's configuration",
                rec.episode,
                replayed.seed,
                replayed.variation,
                rec.seed,
                rec.variation
            );
        }
        // The view the recorded policy was shown when it ended the episode (no action followed) is the end
        // state, written below as `final_*`.
        self.frames.lock().unwrap().retain(|f| {
            let kept = f.keypose.is_none_or(|k| k < replayed.keyposes);
            if !kept {
                let _ = std::fs::remove_file(&f.path);
            }
            kept
        });
        if let (Some(dir), false) = (frame_dir, self.final_cameras.is_empty()) {
            let views = observe_cameras(
                self.worker.sim_mut(),
                &self.final_cameras,
                false,
                None,
                &mut Timer::default(),
            )?;
            let mut frames = self.frames.lock().unwrap();
            for v in &views {
                let path = dir.join(frame_name(None, &v.name));
                write_png(&path, v, false)?;
                frames.push(Frame {
                    keypose: None,
                    camera: v.name.clone(),
                    path,
                });
            }
        }
        let (divergence, max_pos_err_diff_m) = compare(rec, &replayed);
        Ok(ReplayReport {
            task: rec.task.clone(),
            episode: rec.episode,
            policy: self.config.policy.clone(),
            recorded_success: rec.success,
            replayed_success: replayed.success,
            keyposes: replayed.keyposes,
            divergence,
            max_pos_err_diff_m,
            frames: std::mem::take(&mut *self.frames.lock().unwrap()),
            recording: self
                .recording
                .as_ref()
                .map(|dir| crate::recording::episode_path(dir, &rec.task, rec.episode)),
        })
    }
}

/// The episodes of `run` that `which` names (`all`, `failures`, or indices), in index order; an index the
/// run does not hold is an error.
pub fn select<'a>(
    run: &'a RecordedRun,
    which: &crate::recording::RecordWhich,
) -> Result<Vec<&'a RecordedEpisode>> {
    use crate::recording::RecordWhich;
    let mut chosen: Vec<&RecordedEpisode> = match which {
        RecordWhich::All => run.episodes.iter().collect(),
        RecordWhich::Failures => run.episodes.iter().filter(|e| !e.success).collect(),
        RecordWhich::Episodes(set) => set.iter().map(|&i| run.episode(i)).collect::<Result<_>>()?,
    };
    chosen.sort_by_key(|e| e.episode);
    Ok(chosen)
}

/// The frame directory of one episode under a replay's output directory.
pub fn episode_frame_dir(out: &Path, episode: u64) -> PathBuf {
    out.join(format!("ep{episode:04}"))
}

/// Replays the chosen episodes of `run` on one worker, calling `each` with every report as it is
/// made (the CLI prints it). Frames go to `frames.dir/epNNNN/`.
pub fn replay_dir(
    run: &RecordedRun,
    which: &crate::recording::RecordWhich,
    frames: Option<FrameOptions>,
    recorder: Option<(Box<dyn EpisodeObserver>, PathBuf)>,
    each: &mut dyn FnMut(&ReplayReport),
) -> Result<Vec<ReplayReport>> {
    let chosen = select(run, which)?;
    if chosen.is_empty() {
        return Ok(Vec::new());
    }
    let out = frames.as_ref().map(|f| f.dir.clone());
    let mut replayer = Replayer::new(run, frames, recorder)?;
    let mut reports = Vec::new();
    for rec in chosen {
        let fd = out.as_ref().map(|o| episode_frame_dir(o, rec.episode));
        let r = replayer
            .replay(rec, fd.as_deref())
            .with_context(|| format!("replaying episode {} of {}", rec.episode, run.dir.display()))?;
        each(&r);
        reports.push(r);
    }
    Ok(reports)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn recorded(pos_err: [f64; 2], rejected: [Option<String>; 2]) -> RecordedEpisode {
        let line = serde_json::json!({
            "task": "lift_ball", "episode": 4, "seed": 9, "variation": 0, "success": false, "keyposes": 1, "stage": 0,
            "failure_reason": "no success within 1 keyposes",
            "keypose_log": [{
                "action": {
                    "left": {"position": [0.1, null, 0.9], "quat_xyzw": [0.0, 0.0, 0.0, 1.0], "gripper_open": true, "ignore_collisions": false},
                    "right": {"position": [0.3, -0.2, 0.9], "quat_xyzw": [0.0, 0.0, 0.0, 1.0], "gripper_open": false, "ignore_collisions": true}
                },
                "tries": 2, "reached": [false, true], "pos_err": pos_err.map(|v| if v.is_nan() { serde_json::Value::Null } else { v.into() }),
                "rejected": rejected, "notes": [], "success": false
            }]
        });
        RecordedEpisode::parse(&line.to_string()).unwrap()
    }

    fn replayed_of(r: &RecordedEpisode) -> EpisodeRecord {
        let mut e: EpisodeRecord = serde_json::from_value(serde_json::json!({
            "task": "lift_ball", "episode": 4, "seed": 9, "variation": 0, "instruction": "", "policy": "replay", "success": false,
            "keyposes": 1, "stage": 0, "failure_reason": "no success within 1 keyposes", "wall_s": 0.0
        }))
        .unwrap();
        e.keypose_log = r
            .log
            .iter()
            .map(|k| crate::records::KeyposeRecord {
                action: k.action,
                outcome: k.outcome.clone(),
            })
            .collect();
        e
    }

    #[test]
    fn nulls_in_a_record_are_nans_and_equal_records_agree() {
        let r = recorded([f64::NAN, 0.002], [Some("non-finite target".into()), None]);
        assert!(r.log[0].action.left.position[1].is_nan());
        assert!(r.log[0].outcome.pos_err[0].is_nan());
        let (d, max) = compare(&r, &replayed_of(&r));
        assert_eq!(d, None);
        assert_eq!(max, 0.0);
    }

    #[test]
    fn the_first_differing_keypose_and_field_are_named() {
        let r = recorded([0.001, 0.002], [None, None]);
        let mut other = replayed_of(&r);
        other.keypose_log[0].outcome.pos_err[1] = 0.002 + 2e-9;
        other.keypose_log[0].outcome.rejected[0] = Some("no IK solution".into());
        let (d, _) = compare(&r, &other);
        let d = d.expect("differences beyond the tolerance are a divergence");
        assert_eq!(d.keypose, Some(0));
        assert!(
            d.differences
                .iter()
                .any(|s| s.starts_with("right position error")),
            "{d}"
        );
        assert!(
            d.differences.iter().any(|s| s.starts_with("left rejected")),
            "{d}"
        );
        // Within the tolerance, and a NaN against a number.
        let mut close = replayed_of(&r);
        close.keypose_log[0].outcome.pos_err[1] = 0.002 + 1e-10;
        assert_eq!(compare(&r, &close).0, None);
        close.keypose_log[0].outcome.pos_err[0] = f64::NAN;
        assert!(compare(&r, &close).0.is_some());
        // The same keyposes but another outcome.
        let mut won = replayed_of(&r);
        won.success = true;
        won.failure_reason = None;
        let d = compare(&r, &won).0.unwrap();
        assert_eq!(d.keypose, None);
        assert!(
            d.to_string()
                .starts_with("diverges in the outcome: success: false → true"),
            "{d}"
        );
    }
}
