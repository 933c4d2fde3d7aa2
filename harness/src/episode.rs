//! One worker's episode loop: reset, task setup from the episode seed, then up to 25 keyposes of
//! observe → act → execute, ending early on success.

use crate::corruption::{self, StepKey};
use crate::observe::{camera_ids, observe_cameras, observe_policy_views, CleanViews};
use crate::records::{EpisodeRecord, KeyposeRecord, LostAttempt, RunConfig};
use crate::seed;
use anyhow::{Context, Result};
use contract::{Action, CameraObservation, EpisodeInfo, Observation, Policy, PolicyError};
use depth::{DepthStage, Seeds};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use robot::{Executor, KeyposeOutcome, Robot, Stage, TickObserver, Timer};
use scenes::{SceneWriter, Sim, SimState};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::Instant;
use tasks::{Stages, Task, TaskSpec};

/// Instrumentation of a worker's episodes. Only the benchmarks, `depth-eval` and `run --record` install one;
/// a plain run has none, and then none of these hooks costs anything (every call site checks for the
/// observer first). Every hook but `on_start` and `on_observation` has a no-op default.
pub trait EpisodeObserver: Send {
    /// Render the cameras at every keypose even when the policy sees none (those views stay clean unless
    /// `wants_corrupted_views`). Asked when the worker is built (whether it gets a renderer) and again after
    /// `on_episode` (whether this episode renders for the observer).
    fn wants_views(&self) -> bool {
        false
    }
    /// Apply the run's depth corruption to views rendered for the observer alone too (a recording shows
    /// what a camera policy would see even when the policy sees no cameras).
    fn wants_corrupted_views(&self) -> bool {
        false
    }
    /// See each step's views before the depth corruption (`on_clean_views`); asked only when it runs.
    fn wants_clean_views(&self) -> bool {
        false
    }
    /// See the state after every control tick of the arm motion and after the gripper phase (`on_tick`).
    fn wants_ticks(&self) -> bool {
        false
    }
    /// Called once the episode is set up, before the first keypose.
    fn on_start(&mut self, _sim: &Sim) -> Result<()> {
        Ok(())
    }
    /// Called after `on_start` with what the policy is told about the episode, the seed its scene was set up
    /// from (which the policy is not told), the names of the task's stages (`tasks::Stages`, the staged
    /// score) and the state it starts from.
    fn on_episode(
        &mut self,
        _info: &EpisodeInfo,
        _seed: u64,
        _stages: &[&'static str],
        _state: &SimState,
    ) -> Result<()> {
        Ok(())
    }
    /// The views of a step as rendered, before the depth corruption changes them (`wants_clean_views`).
    fn on_clean_views(&mut self, _step: u32, _views: &[CameraObservation]) -> Result<()> {
        Ok(())
    }
    /// Called with every observation, before the policy sees it.
    fn on_observation(&mut self, _obs: &Observation) -> Result<()> {
        Ok(())
    }
    /// A state the success condition was checked on, its value there and the stages reached so far
    /// (`Stages::reached`, 0..=stages) (`wants_ticks`). Errors are the observer's to keep and report from its
    /// next hook.
    fn on_tick(&mut self, _state: &SimState, _success: bool, _stage: usize) {}
    /// Called after every executed keypose with the policy's action, its outcome and the state it left.
    fn on_keypose(
        &mut self,
        _step: u32,
        _action: &Action,
        _outcome: &KeyposeOutcome,
        _state: &SimState,
    ) -> Result<()> {
        Ok(())
    }
    /// Called with the finished episode's record (outcome and failure reason).
    fn on_end(&mut self, _record: &EpisodeRecord) -> Result<()> {
        Ok(())
    }
}

/// Keeps the first observation of an episode, with every configured camera rendered (clean: views rendered
/// for an observer are never corrupted). `harness snapshot` and `bench-policy` use it.
#[derive(Clone, Default)]
pub struct FirstObservation(pub std::sync::Arc<std::sync::Mutex<Option<Observation>>>);

impl EpisodeObserver for FirstObservation {
    fn wants_views(&self) -> bool {
        true
    }
    fn on_observation(&mut self, obs: &Observation) -> Result<()> {
        self.0.lock().unwrap().get_or_insert_with(|| obs.clone());
        Ok(())
    }
}

/// Everything one worker thread owns: its own MjData and renderer (inside `Sim`), task instance and policy.
pub struct Worker {
    sim: Sim,
    exec: Executor,
    task: Box<dyn Task>,
    spec: &'static TaskSpec,
    policy: Box<dyn Policy>,
    cameras: Vec<usize>,
    /// Whether views carry segmentation: `--segmentation`, or a policy that needs it.
    segmentation: bool,
    config: RunConfig,
    /// Depth corruption applied to the views the policy sees.
    depth: DepthStage,
    /// Depth repair applied after the corruption to the views the policy sees.
    repair: policy::repair::Repair,
    observer: Option<Box<dyn EpisodeObserver>>,
    /// The stages the task declared for its last episode (empty before the first).
    stage_names: Vec<&'static str>,
}

impl Worker {
    pub fn new(spec: &'static TaskSpec, policy: Box<dyn Policy>, config: &RunConfig) -> Result<Worker> {
        Self::with_observer(spec, policy, config, None)
    }

    /// A worker whose episodes `observer` watches (it decides at construction whether views are rendered).
    pub fn with_observer(
        spec: &'static TaskSpec,
        mut policy: Box<dyn Policy>,
        config: &RunConfig,
        observer: Option<Box<dyn EpisodeObserver>>,
    ) -> Result<Worker> {
        let render = policy.needs().cameras || observer.as_ref().is_some_and(|o| o.wants_views());
        // The rlbench grasp mode needs a weld per arm and registered graspable; the physical mode loads the
        // scene as written.
        let graspables: &[&str] = if config.control.grasp == robot::GraspMode::Rlbench {
            spec.graspables
        } else {
            &[]
        };
        let sim = Sim::load_with_graspables(
            &scenes::scene_path(spec.scene),
            render.then(|| config.render.clone()),
            graspables,
        )?;
        let robot = Robot::from_model(&sim.model)?;
        let task =
            (spec.build)(&sim.model, &robot).with_context(|| format!("building task {}", spec.name))?;
        // A policy that needs the scene (the perception policy's own task instance and CAD models) gets it
        // once, before any episode.
        policy
            .bind_scene(&policy::Scene {
                spec,
                model: sim.model.clone(),
                robot: robot.clone(),
            })
            .map_err(|e| anyhow::anyhow!("{e}"))
            .with_context(|| format!("binding policy {} to the scene", policy.name()))?;
        let segmentation = config.segmentation || policy.needs().segmentation;
        let cameras = if render {
            camera_ids(&sim, &config.cameras)?
        } else {
            Vec::new()
        };
        let depth = corruption::stage_for_run(config, &sim.model)?;
        let repair = corruption::repair_for_run(&config.depth_repair)?;
        Ok(Worker {
            exec: Executor::new(robot, config.control.clone()),
            sim,
            task,
            spec,
            policy,
            cameras,
            segmentation,
            config: config.clone(),
            depth,
            repair,
            observer,
            stage_names: Vec::new(),
        })
    }

    /// Watches every control tick (the benchmark's bare replay records them).
    /// Replaces the episode observer, returning the one it had (`harness bench --record` runs the same worker
    /// with and without a recorder). Whether views are rendered was decided at construction.
    pub fn set_observer(
        &mut self,
        observer: Option<Box<dyn EpisodeObserver>>,
    ) -> Option<Box<dyn EpisodeObserver>> {
        std::mem::replace(&mut self.observer, observer)
    }

    pub fn set_tick_observer(&mut self, observer: Option<Box<dyn TickObserver>>) {
        self.exec.set_observer(observer);
    }

    /// The stages of the task's last episode, in order (see `tasks::Task::stages`).
    pub fn stage_names(&self) -> &[&'static str] {
        &self.stage_names
    }

    /// Swaps the policy for the episodes that follow (a replay plays each episode's recorded actions back
    /// through its own policy). The new policy is not bound to the scene: one that needs it must not be set
    /// here.
    pub fn set_policy(&mut self, policy: Box<dyn Policy>) -> Box<dyn Policy> {
        std::mem::replace(&mut self.policy, policy)
    }

    pub fn policy(&self) -> &dyn Policy {
        &*self.policy
    }
    /// The simulation, for instrumentation that replays or renders outside an episode.
    pub fn sim_mut(&mut self) -> &mut Sim {
        &mut self.sim
    }
    /// Ids of the cameras this worker renders (empty when nothing renders).
    pub fn cameras(&self) -> &[usize] {
        &self.cameras
    }
    pub fn depth_stage(&self) -> &DepthStage {
        &self.depth
    }
    pub fn robot(&self) -> &Robot {
        &self.exec.robot
    }

    /// Runs episode `index` of the run. Errors are harness failures (the simulator broke); a failing policy
    /// is a failed episode, recorded with its reason.
    pub fn run_episode(&mut self, index: u64) -> Result<EpisodeRecord> {
        let t0 = Instant::now();
        let mut timer = Timer::default();
        let ep_seed = seed::episode_seed(self.config.seed, self.spec.name, index);
        let mut rng = ChaCha8Rng::seed_from_u64(ep_seed);
        let variation = match self.config.variation {
            Some(v) => v,
            None => {
                (seed::derive(ep_seed, &[seed::Part::Str("variation")]) % self.spec.variations as u64) as u32
            }
        };
        self.sim.reset()?;
        self.exec.home(&mut self.sim)?;
        let mut episode = self
            .task
            .setup(&mut SceneWriter::new(&mut self.sim), &mut rng, variation)?;
        self.sim.forward()?;
        // The success condition is the task's for this episode; the harness checks it from here on, and the
        // task's stages (the staged score) with every state it checks.
        let mut stages = Stages::new(self.task.stages());
        episode.begin_with_stages(&mut self.sim, &mut stages)?;
        self.stage_names = stages.names().to_vec();
        if let Some(o) = &mut self.observer {
            o.on_start(&self.sim)?;
        }
        let info = EpisodeInfo {
            task: self.spec.name.into(),
            variation: episode.variation,
            episode: index,
            instruction: episode.instruction.clone(),
        };
        if let Some(o) = &mut self.observer {
            o.on_episode(&info, ep_seed, stages.names(), &self.sim.state()?)?;
        }
        let mut record = EpisodeRecord {
            task: self.spec.name.into(),
            episode: index,
            seed: ep_seed,
            variation: episode.variation,
            instruction: episode.instruction.clone(),
            policy: self.config.policy.clone(),
            success: false,
            keyposes: 0,
            stage: 0,
            stages: stages.len() as u32,
            stage_name: None,
            staged_score: 0.0,
            failure_reason: None,
            wall_s: 0.0,
            timings: Default::default(),
            keypose_log: Vec::new(),
            server: None,
            lost_attempts: Vec::new(),
            depth_error: None,
        };
        let needs = self.policy.needs();
        let observer_views = self.observer.as_ref().is_some_and(|o| o.wants_views());
        let corrupt_for_observer =
            observer_views && self.observer.as_ref().is_some_and(|o| o.wants_corrupted_views());
        let clean_for_observer = self.observer.as_ref().is_some_and(|o| o.wants_clean_views());
        let observer_ticks = self.observer.as_ref().is_some_and(|o| o.wants_ticks());
        let reset = {
            let _t = timer.start(Stage::Policy);
            guard_policy(|| self.policy.reset(&info))
        };
        let mut state = self.sim.state()?;
        let mut history = [self.exec.robot.arm_states(&state); 3];
        let mut reason = reset.err().map(|e| e.to_string());
        let mut success = false;
        while reason.is_none() && record.keyposes < self.config.max_keyposes {
            let cameras = if needs.cameras || corrupt_for_observer {
                // What the policy sees is corrupted and repaired, and so are the views of an observer that
                // asks
                // for them (a recording of an oracle episode shows what a camera policy would have got);
                // views
                // rendered for any other observer (a dataset) stay clean. The error of what the policy sees
                // against the clean render goes into the record.
                let at = StepKey {
                    run_seed: self.config.seed,
                    task: self.spec.name,
                    episode: index,
                    step: record.keyposes,
                };
                let seeds = |camera: &str, model: &str| at.seed(camera, model);
                let corrupt: Option<(&DepthStage, &Seeds<'_>)> =
                    (!self.depth.spec.is_none()).then_some((&self.depth, &seeds));
                let step = record.keyposes;
                let (views, err) = match (&mut self.observer, corrupt.is_some() && clean_for_observer) {
                    (Some(o), true) => {
                        let mut clean = |views: &[CameraObservation]| o.on_clean_views(step, views);
                        observe_policy_views(
                            &mut self.sim,
                            &self.cameras,
                            self.segmentation,
                            corrupt,
                            &self.repair,
                            Some(&mut clean as &mut CleanViews<'_>),
                            &mut timer,
                        )?
                    }
                    _ => observe_policy_views(
                        &mut self.sim,
                        &self.cameras,
                        self.segmentation,
                        corrupt,
                        &self.repair,
                        None,
                        &mut timer,
                    )?,
                };
                if needs.cameras {
                    record
                        .depth_error
                        .get_or_insert_with(Default::default)
                        .merge(&err);
                }
                views
            } else if observer_views {
                observe_cameras(&mut self.sim, &self.cameras, self.segmentation, None, &mut timer)?
            } else {
                Vec::new()
            };
            // The expert commands, of its orientation and the half turn (the same grasp), the one the IK
            // reaches: the executor reaches only the commanded one unless `half_turn_symmetric`.
            let expert = match needs
                .expert
                .then(|| self.task.expert(&state, record.keyposes))
                .flatten()
            {
                Some(a) => Some(self.exec.reachable_half_turns(&self.sim, &a)?),
                None => None,
            };
            let obs = Observation {
                task: info.task.clone(),
                variation: info.variation,
                episode: index,
                step: record.keyposes,
                instruction: info.instruction.clone(),
                cameras,
                proprio: history,
                expert,
            };
            if let Some(o) = &mut self.observer {
                o.on_observation(&obs)?;
            }
            let action = {
                let _t = timer.start(Stage::Policy);
                guard_policy(|| self.policy.act(&obs))
            };
            let action = match action {
                Ok(a) => a,
                Err(e) => {
                    reason = Some(e.to_string());
                    break;
                }
            };
            let condition = &mut episode.success;
            let staged = &mut stages;
            let outcome = match &mut self.observer {
                Some(o) if observer_ticks => self.exec.execute(
                    &mut self.sim,
                    &action,
                    &mut |s| {
                        staged.check(s);
                        let holds = condition.check(s);
                        o.on_tick(s, holds, staged.reached(holds));
                        holds
                    },
                    &mut timer,
                )?,
                _ => self.exec.execute(
                    &mut self.sim,
                    &action,
                    &mut |s| {
                        staged.check(s);
                        condition.check(s)
                    },
                    &mut timer,
                )?,
            };
            state = self.sim.state()?;
            if let Some(o) = &mut self.observer {
                o.on_keypose(record.keyposes, &action, &outcome, &state)?;
            }
            record.keyposes += 1;
            success = outcome.success;
            record.keypose_log.push(KeyposeRecord { action, outcome });
            history = [history[1], history[2], self.exec.robot.arm_states(&state)];
            if success {
                break;
            }
        }
        record.success = success;
        let reached = stages.reached(success);
        record.stage = reached as u32;
        record.stage_name = reached.checked_sub(1).map(|k| stages.names()[k].to_string());
        record.staged_score = Stages::score(reached, stages.len());
        record.failure_reason = if success {
            None
        } else {
            Some(reason.unwrap_or_else(|| format!("no success within {} keyposes", self.config.max_keyposes)))
        };
        record.timings = timer.totals;
        record.wall_s = t0.elapsed().as_secs_f64();
        if let Some(o) = &mut self.observer {
            o.on_end(&record)?;
        }
        Ok(record)
    }
}

/// Runs policy code, turning a panic into a failed episode instead of a crashed run.
fn guard_policy<T>(f: impl FnOnce() -> Result<T, PolicyError>) -> Result<T, PolicyError> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(p) => {
            let msg = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            Err(PolicyError::Failed(format!("policy panicked: {msg}")))
        }
    }
}

/// Runs episode `ep`; over several servers, again from its start on the next server while a lost server ended
/// it (each server at most once). The seed and everything else of the episode stay as they were. Here, beside
/// the episode, so that the runner and the worker processes both call it without depending on each other.
pub(crate) fn run_with_retries(worker: &mut Worker, ep: u64, servers: usize) -> Result<EpisodeRecord> {
    let mut lost = Vec::new();
    loop {
        let mut r = worker.run_episode(ep)?;
        if servers < 2 {
            return Ok(r);
        }
        let server = worker.policy().name();
        let reason = r.failure_reason.clone().filter(|f| adapters::is_server_lost(f));
        match reason {
            Some(failure_reason) if lost.len() + 1 < servers => lost.push(LostAttempt {
                server,
                failure_reason,
            }),
            _ => {
                r.server = Some(server);
                r.lost_attempts = lost;
                return Ok(r);
            }
        }
    }
}
