//! One worker's episode loop: reset, task setup from the episode seed, then up to 25 keyposes of
//! observe → act → execute, ending early on success.

use crate::control::{Executor, KeyposeOutcome};
use crate::depth::DepthStage;
use crate::observe::{arm_states, camera_ids, observe_cameras};
use crate::records::{EpisodeRecord, RunConfig};
use crate::timing::{Stage, Timer};
use anyhow::{Context, Result};
use crate::seed;
use contract::{EpisodeInfo, Observation, Policy, PolicyError};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use scenes::{Robot, Sim};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::Instant;
use tasks::{Task, TaskSpec};

/// Everything one worker thread owns: its own MjData and renderer (inside `Sim`), task instance and policy.
pub struct Worker {
    pub sim: Sim,
    pub exec: Executor,
    pub task: Box<dyn Task>,
    pub spec: &'static TaskSpec,
    pub policy: Box<dyn Policy>,
    pub cameras: Vec<usize>,
    pub config: RunConfig,
    /// Render the cameras even when the policy does not ask for them (the benchmark does).
    pub force_render: bool,
    /// Depth corruption applied to the views the policy sees.
    pub depth: DepthStage,
}

impl Worker {
    pub fn new(spec: &'static TaskSpec, policy: Box<dyn Policy>, config: &RunConfig, force_render: bool) -> Result<Worker> {
        let render = policy.needs().cameras || force_render;
        let sim = Sim::load(&scenes::scene_path(spec.scene), render.then(|| config.render.clone()))?;
        let robot = Robot::from_model(&sim.model)?;
        let task = (spec.build)(&sim.model, &robot).with_context(|| format!("building task {}", spec.name))?;
        let cameras = if render { camera_ids(&sim, &config.cameras)? } else { Vec::new() };
        let depth = DepthStage::new(crate::depth::parse_for_run(&config.depth_corruption, &config.cameras, config.render.width, config.render.height)?, &sim.model);
        Ok(Worker { exec: Executor::new(robot, config.control.clone()), sim, task, spec, policy, cameras, config: config.clone(), force_render, depth })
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
            None => (seed::derive(ep_seed, &[seed::Part::Str("variation")]) % self.spec.variations as u64) as u32,
        };
        self.sim.reset()?;
        self.exec.home(&mut self.sim)?;
        let setup = self.task.setup(&mut self.sim, &mut rng, variation)?;
        if let Some(log) = &mut self.exec.step_log {
            log.qpos = self.sim.qpos()?;
            log.qvel = self.sim.qvel()?;
        }
        let info = EpisodeInfo { task: self.spec.name.into(), variation: setup.variation, episode: index, seed: ep_seed, instruction: setup.instruction.clone() };
        let mut record = EpisodeRecord {
            task: self.spec.name.into(),
            episode: index,
            seed: ep_seed,
            variation: setup.variation,
            instruction: setup.instruction.clone(),
            policy: self.config.policy.clone(),
            success: false,
            keyposes: 0,
            failure_reason: None,
            wall_s: 0.0,
            timings: Default::default(),
            keypose_log: Vec::new(),
        };
        let needs = self.policy.needs();
        let reset = {
            let _t = timer.start(Stage::Policy);
            guard_policy(|| self.policy.reset(&info))
        };
        let mut state = self.sim.state()?;
        let mut history = [arm_states(&self.exec.robot, &state); 3];
        let mut reason = reset.err().map(|e| e.to_string());
        let mut success = false;
        while reason.is_none() && record.keyposes < self.config.max_keyposes {
            let cameras = if needs.cameras || self.force_render {
                // Only what the policy sees is corrupted (the benchmark's forced renders stay clean).
                let at = crate::depth::StepKey { run_seed: self.config.seed, task: self.spec.name, episode: index, step: record.keyposes };
                let corrupt = (needs.cameras && !self.depth.spec.is_none()).then_some((&self.depth, &at));
                observe_cameras(&mut self.sim, &self.cameras, self.config.segmentation, corrupt, &mut timer)?
            } else {
                Vec::new()
            };
            let expert = if needs.expert { self.task.expert(&state, record.keyposes) } else { None };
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
            let task = &mut self.task;
            let outcome: KeyposeOutcome = self.exec.execute(&mut self.sim, &action, &mut |s| task.success(s), &mut timer)?;
            record.keyposes += 1;
            success = outcome.success;
            record.keypose_log.push(outcome);
            state = self.sim.state()?;
            history = [history[1], history[2], arm_states(&self.exec.robot, &state)];
            if success {
                break;
            }
        }
        record.success = success;
        record.failure_reason = if success {
            None
        } else {
            Some(reason.unwrap_or_else(|| format!("no success within {} keyposes", self.config.max_keyposes)))
        };
        record.timings = timer.totals;
        record.wall_s = t0.elapsed().as_secs_f64();
        Ok(record)
    }
}

/// Runs policy code, turning a panic into a failed episode instead of a crashed run.
fn guard_policy<T>(f: impl FnOnce() -> Result<T, PolicyError>) -> Result<T, PolicyError> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(p) => {
            let msg = p.downcast_ref::<String>().cloned().or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string())).unwrap_or_default();
            Err(PolicyError::Failed(format!("policy panicked: {msg}")))
        }
    }
}
