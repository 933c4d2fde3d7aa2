//! `harness run --record DIR`: one Rerun recording (`.rrd`) per episode, written by an `EpisodeObserver`
//! (see `episode.rs`) so that a run without `--record` installs none and does no extra work. The Rerun SDK
//! is compiled only with the harness's `rerun` feature (`cargo build --release --features rerun`); without
//! it, asking for a recording is an error that says so. What a recording holds, and its entity paths, are
//! documented in the `record` crate.
//!
//! `--record-episodes failures` needs the outcome before it knows whether to keep an episode. Every
//! recorded episode streams to `<file>.rrd.partial` while it runs and is renamed to its final name when it
//! is kept (deleted when it is not): memory stays bounded whatever the episode length, image size and
//! number of workers (a 25-keypose episode with three 256² views is about 100 MB of log data; buffered in
//! memory that would be per worker), the SDK's file sink writes on its own thread, and a file with a final
//! name is always complete. The price is writing successes that are then deleted.

use anyhow::{bail, Result};
use std::collections::BTreeSet;
use std::path::PathBuf;

/// Which episodes of a run are recorded (`--record-episodes`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum RecordWhich {
    All,
    /// Only the failed episodes (kept once the outcome is known).
    Failures,
    Episodes(BTreeSet<u64>),
}

impl RecordWhich {
    pub fn parse(s: &str) -> Result<RecordWhich, String> {
        match s.trim() {
            "all" => Ok(RecordWhich::All),
            "failures" => Ok(RecordWhich::Failures),
            list => list
                .split(',')
                .map(|e| e.trim().parse::<u64>().map_err(|_| format!("`{e}` is not an episode index (--record-episodes takes all, failures, or indices such as 0,3,7)")))
                .collect::<Result<BTreeSet<u64>, String>>()
                .map(RecordWhich::Episodes),
        }
    }
    /// Whether episode `index` is written at all (failures: every episode, until its outcome says).
    pub fn may_record(&self, index: u64) -> bool {
        match self {
            RecordWhich::All | RecordWhich::Failures => true,
            RecordWhich::Episodes(set) => set.contains(&index),
        }
    }
    pub fn keeps(&self, success: bool) -> bool {
        !matches!(self, RecordWhich::Failures) || !success
    }
}

/// What `--record` asks for.
#[derive(Clone, Debug)]
pub struct RecordOptions {
    pub dir: PathBuf,
    pub which: RecordWhich,
}

/// Whether this binary can record.
pub const AVAILABLE: bool = cfg!(feature = "rerun");

/// The error `--record` gives in a build without the `rerun` feature.
pub fn check_available() -> Result<()> {
    if !AVAILABLE {
        bail!("--record needs the Rerun SDK, which this harness was built without: rebuild with `cargo build --release --features rerun` (docs/recordings.md)");
    }
    Ok(())
}

/// The recording file of an episode.
pub fn episode_path(dir: &std::path::Path, task: &str, episode: u64) -> PathBuf {
    dir.join(task).join(format!("ep{episode:04}.rrd"))
}

#[cfg(feature = "rerun")]
pub use imp::EpisodeRecorder;

#[cfg(feature = "rerun")]
mod imp {
    use super::{episode_path, RecordOptions};
    use crate::corruption;
    use crate::episode::EpisodeObserver;
    use crate::records::{EpisodeRecord, RunConfig};
    use anyhow::Result;
    use contract::{Action, Arm, CameraObservation, EpisodeInfo, Observation};
    use record::{DepthKind, EpisodeRecording, Pose};
    use robot::{KeyposeOutcome, Robot};
    use scenes::{ObjKind, Sim, SimState};

    /// Names and ids of what is logged for one arm.
    struct ArmLog {
        name: &'static str,
        /// Each link's body id and entity path (made once: paths are logged at every tick).
        links: Vec<(usize, String)>,
        tool: String,
        tip_site: usize,
    }

    /// Writes the recordings of one worker's episodes.
    pub struct EpisodeRecorder {
        opts: RecordOptions,
        task: String,
        run_seed: u64,
        /// Whether the run corrupts depth (then the views seen are corrupted and the clean ones come first).
        corrupts: bool,
        /// Whether the run repairs the views before the policy sees them (then the corrupted depth is
        /// recorded beside the repaired one).
        repairs: bool,
        robot: Option<Robot>,
        arms: Vec<ArmLog>,
        current: Option<EpisodeRecording>,
        /// Whether the worker is being built (views are wanted) or the current episode is recorded.
        active: bool,
        /// The clean depth of this step's views (corruption on), by camera.
        clean: Vec<(String, Vec<f32>)>,
        step: u32,
        sim_time: f64,
        first_frames: bool,
        success_at: Option<(u32, f64)>,
        /// The task's stage names (`tasks::Stages`) and the stages reached at the last tick.
        stage_names: Vec<&'static str>,
        stage: usize,
        error: Option<anyhow::Error>,
    }

    impl EpisodeRecorder {
        pub fn new(opts: RecordOptions, config: &RunConfig) -> EpisodeRecorder {
            EpisodeRecorder {
                opts,
                task: config.task.clone(),
                run_seed: config.seed,
                corrupts: corruption::parse_for_run(
                    &config.depth_corruption,
                    &config.cameras,
                    config.render.width,
                    config.render.height,
                )
                .is_ok_and(|s| !s.is_none()),
                repairs: corruption::repair_for_run(&config.depth_repair)
                    .is_ok_and(|r| r != depth::repair::Repair::None),
                robot: None,
                arms: Vec::new(),
                current: None,
                active: true,
                clean: Vec::new(),
                step: 0,
                sim_time: 0.0,
                first_frames: true,
                success_at: None,
                stage_names: Vec::new(),
                stage: 0,
                error: None,
            }
        }

        fn rec(&self) -> Option<&EpisodeRecording> {
            self.current.as_ref()
        }

        /// Both arms' link poses, tool frames and gripper openings at `state`.
        fn log_robot(&mut self, state: &SimState) -> Result<()> {
            let (Some(rec), Some(robot)) = (self.current.as_ref(), self.robot.as_ref()) else {
                return Ok(());
            };
            rec.set_time(self.step, state.time);
            for (a, arm) in self.arms.iter().enumerate() {
                for (body, path) in &arm.links {
                    rec.frame_series(
                        path,
                        &Pose::from_wxyz(state.xpos[*body], state.xquat[*body]),
                        0.05,
                        self.first_frames,
                    )?;
                }
                let xmat: [f64; 9] = state.site_xmat[arm.tip_site];
                rec.frame_series(
                    &arm.tool,
                    &Pose::from_xmat(state.site_xpos[arm.tip_site], &xmat),
                    0.1,
                    self.first_frames,
                )?;
                rec.scalar_series(
                    &record::plot(arm.name, "gripper_opening"),
                    robot.arms[a].finger_opening(&state.qpos),
                )?;
            }
            self.first_frames = false;
            Ok(())
        }

        fn check(&mut self) -> Result<()> {
            match self.error.take() {
                Some(e) => Err(e),
                None => Ok(()),
            }
        }
    }

    impl EpisodeObserver for EpisodeRecorder {
        fn wants_views(&self) -> bool {
            self.active
        }
        fn wants_corrupted_views(&self) -> bool {
            self.active
        }
        fn wants_clean_views(&self) -> bool {
            self.active
        }
        fn wants_ticks(&self) -> bool {
            self.active
        }

        fn on_start(&mut self, sim: &Sim) -> Result<()> {
            if self.robot.is_none() {
                let robot = Robot::from_model(&sim.model)?;
                self.arms = Arm::BOTH
                    .iter()
                    .map(|&arm| {
                        let ids = &robot.arms[arm.index()];
                        ArmLog {
                            name: arm.name(),
                            links: ids
                                .bodies
                                .iter()
                                .map(|&b| (b, record::link(arm.name(), sim.model.name(ObjKind::Body, b))))
                                .collect(),
                            tool: format!("{}/tool", record::arm(arm.name())),
                            tip_site: ids.tip_site,
                        }
                    })
                    .collect();
                self.robot = Some(robot);
            }
            Ok(())
        }

        fn on_episode(
            &mut self,
            info: &EpisodeInfo,
            seed: u64,
            stages: &[&'static str],
            state: &SimState,
        ) -> Result<()> {
            self.active = self.opts.which.may_record(info.episode);
            self.current = None;
            if !self.active {
                return Ok(());
            }
            let path = episode_path(&self.opts.dir, &self.task, info.episode);
            let rec = EpisodeRecording::create(
                &path,
                &format!("{}-seed{}-ep{}", self.task, self.run_seed, info.episode),
            )?;
            (
                self.step,
                self.sim_time,
                self.first_frames,
                self.success_at,
                self.stage,
            ) = (0, state.time, true, None, 0);
            self.stage_names = stages.to_vec();
            rec.set_time(0, state.time);
            rec.instruction(&info.instruction)?;
            rec.info(&format!(
                "task {} episode {} (seed {}), variation {}",
                info.task, info.episode, seed, info.variation
            ))?;
            rec.info(&format!(
                "stages: {}",
                stages
                    .iter()
                    .enumerate()
                    .map(|(k, n)| format!("{} {n}", k + 1))
                    .collect::<Vec<_>>()
                    .join(", ")
            ))?;
            rec.scalar_series(record::STAGE, 0.0)?;
            for arm in &self.arms {
                let base = record::arm(arm.name);
                rec.axes(&format!("{base}/target"), 0.08)?;
                rec.axes(&format!("{base}/reached"), 0.06)?;
            }
            self.current = Some(rec);
            self.log_robot(state)
        }

        fn on_clean_views(&mut self, _step: u32, views: &[CameraObservation]) -> Result<()> {
            if self.current.is_some() {
                self.clean = views.iter().map(|v| (v.name.clone(), v.depth.clone())).collect();
            }
            Ok(())
        }

        fn on_observation(&mut self, obs: &Observation) -> Result<()> {
            self.check()?;
            let Some(rec) = self.rec() else { return Ok(()) };
            rec.set_time(obs.step, self.sim_time);
            for view in &obs.cameras {
                rec.camera_view(view)?;
                if self.corrupts {
                    if let Some((_, clean)) = self.clean.iter().find(|(n, _)| *n == view.name) {
                        rec.depth(
                            &view.name,
                            DepthKind::Clean,
                            clean,
                            view.width as u32,
                            view.height as u32,
                        )?;
                    }
                }
                if self.repairs {
                    // The repair fills invalid pixels only and marks them (`observe::REPAIRED_MASK`): zeroing
                    // those gives back exactly the corrupted depth it started from.
                    if let Some(filled) = view
                        .masks
                        .iter()
                        .find(|m| m.name == crate::observe::REPAIRED_MASK)
                    {
                        let corrupted: Vec<f32> = view
                            .depth
                            .iter()
                            .zip(&filled.pixels)
                            .map(|(&z, &f)| if f { 0.0 } else { z })
                            .collect();
                        rec.depth(
                            &view.name,
                            DepthKind::Corrupted,
                            &corrupted,
                            view.width as u32,
                            view.height as u32,
                        )?;
                    }
                }
            }
            rec.fused_cloud(&obs.cameras)?;
            self.clean.clear();
            Ok(())
        }

        fn on_tick(&mut self, state: &SimState, success: bool, stage: usize) {
            if self.current.is_none() || self.error.is_some() {
                return;
            }
            let newly = stage > self.stage;
            self.stage = stage;
            let r = self.log_robot(state).and_then(|_| {
                let Some(rec) = self.current.as_ref() else {
                    return Ok(());
                };
                rec.scalar_series(record::SUCCESS, success as u8 as f64)?;
                rec.scalar_series(record::STAGE, stage as f64)?;
                if newly {
                    let name = stage
                        .checked_sub(1)
                        .and_then(|k| self.stage_names.get(k))
                        .copied()
                        .unwrap_or("?");
                    rec.info(&format!(
                        "stage {stage}/{} reached: {name} (sim time {:.3} s)",
                        self.stage_names.len(),
                        state.time
                    ))?;
                }
                Ok(())
            });
            if success && self.success_at.is_none() {
                self.success_at = Some((self.step, state.time));
            }
            self.sim_time = state.time;
            if let Err(e) = r {
                self.error = Some(e);
            }
        }

        fn on_keypose(
            &mut self,
            step: u32,
            action: &Action,
            outcome: &KeyposeOutcome,
            state: &SimState,
        ) -> Result<()> {
            self.check()?;
            if self.current.is_none() {
                return Ok(());
            }
            self.step = step;
            self.sim_time = state.time;
            self.log_robot(state)?;
            let rec = self.current.as_ref().expect("checked above");
            let mut lines = vec![format!("keypose {step}: {} tries", outcome.tries)];
            for arm in Arm::BOTH {
                let (a, kp) = (arm.index(), action.arm(arm));
                let log = &self.arms[a];
                let [x, y, z, w] = kp.quat_xyzw;
                let n = (x * x + y * y + z * z + w * w).sqrt().max(1e-12);
                let base = record::arm(log.name);
                let tip = state.site_xpos[log.tip_site];
                if kp.position.iter().chain(&kp.quat_xyzw).all(|v| v.is_finite()) {
                    rec.frame(
                        &format!("{base}/target"),
                        &Pose::from_wxyz(kp.position, [w / n, x / n, y / n, z / n]),
                        0.08,
                        false,
                    )?;
                    rec.segment(&format!("{base}/target_error"), kp.position, tip)?;
                }
                rec.frame(
                    &format!("{base}/reached"),
                    &Pose::from_xmat(tip, &state.site_xmat[log.tip_site]),
                    0.06,
                    false,
                )?;
                rec.scalar(
                    &record::plot(log.name, "gripper_open_command"),
                    kp.gripper_open as u8 as f64,
                )?;
                if outcome.pos_err[a].is_finite() {
                    rec.scalar(&record::plot(log.name, "position_error"), outcome.pos_err[a])?;
                }
                let what = match &outcome.rejected[a] {
                    Some(why) => format!("rejected ({why})"),
                    None => format!(
                        "{} at {:.1} mm",
                        if outcome.reached[a] {
                            "reached"
                        } else {
                            "not reached"
                        },
                        1e3 * outcome.pos_err[a]
                    ),
                };
                lines.push(format!(
                    "{}: target {:?} gripper {} → {what}",
                    log.name,
                    kp.position.map(|v| (v * 1e4).round() / 1e4),
                    if kp.gripper_open { "open" } else { "closed" }
                ));
            }
            lines.extend(outcome.notes.iter().cloned());
            lines.extend(outcome.grasp_events.iter().cloned());
            let text = lines.join("\n");
            if outcome.rejected.iter().any(Option::is_some) {
                rec.warn(&text)?;
            } else {
                rec.info(&text)?;
            }
            self.step = step + 1;
            Ok(())
        }

        fn on_end(&mut self, record: &EpisodeRecord) -> Result<()> {
            self.check()?;
            let Some(rec) = self.current.take() else {
                return Ok(());
            };
            rec.set_time(self.step, self.sim_time);
            rec.scalar_series(record::SUCCESS, record.success as u8 as f64)?;
            rec.scalar_series(record::STAGE, record.stage as f64)?;
            let stage = format!(
                "stage {}/{} ({}), staged score {:.2}",
                record.stage,
                record.stages,
                record.stage_name.as_deref().unwrap_or("none"),
                record.staged_score
            );
            rec.info(&stage)?;
            match (&record.failure_reason, self.success_at) {
                (None, Some((step, t))) => rec.info(&format!(
                    "success: the condition held at keypose {step}, sim time {t:.3} s ({} keyposes)",
                    record.keyposes
                ))?,
                (None, None) => rec.info(&format!("success after {} keyposes", record.keyposes))?,
                (Some(reason), _) => {
                    rec.error(&format!("failure after {} keyposes: {reason}", record.keyposes))?
                }
            }
            if self.opts.which.keeps(record.success) {
                rec.keep()?;
            } else {
                rec.discard()?;
            }
            Ok(())
        }
    }
}
