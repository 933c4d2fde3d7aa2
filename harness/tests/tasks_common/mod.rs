//! What the per-task tests share: a task bound to a real MuJoCo scene and the keypose executor (`Bench`),
//! and runs of the `harness` binary for the built-in policies. No mocks: everything steps MuJoCo.

#![allow(dead_code)] // each test file uses its own subset

use harness::control::{ControlConfig, Executor};
use harness::timing::Timer;
use policy::{Action, ArmKeypose};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use scenes::{ObjKind, Robot, Sim, SimState};
use serde_json::Value;
use tasks::{EpisodeSetup, Task, TaskSpec};

/// One task in its scene, driven the way an episode drives it (reset, home, setup from the episode seed,
/// keyposes through the executor, success checked at every phase end).
pub struct Bench {
    pub spec: &'static TaskSpec,
    pub sim: Sim,
    pub robot: Robot,
    pub exec: Executor,
    pub task: Box<dyn Task>,
}

impl Bench {
    pub fn new(task: &str) -> Bench {
        let spec = tasks::find(task).unwrap_or_else(|| panic!("{task} is registered"));
        let sim = Sim::load(&scenes::scene_path(spec.scene), None).expect("scene loads");
        let robot = Robot::from_model(&sim.model).unwrap();
        let task = (spec.build)(&sim.model, &robot).unwrap();
        Bench { spec, exec: Executor::new(robot.clone(), ControlConfig::default()), robot, sim, task }
    }

    pub fn id(&self, kind: ObjKind, name: &str) -> usize {
        self.sim.model.id(kind, name).unwrap()
    }

    /// A fresh episode: reset, arms home, the task's setup from episode `episode`'s seed (run seed 0).
    pub fn start(&mut self, episode: u64, variation: u32) -> EpisodeSetup {
        let seed = policy::seed::episode_seed(0, self.spec.name, episode);
        self.sim.reset().unwrap();
        self.exec.home(&mut self.sim).unwrap();
        self.task.setup(&mut self.sim, &mut ChaCha8Rng::seed_from_u64(seed), variation).unwrap()
    }

    pub fn state(&self) -> SimState {
        self.sim.state().unwrap()
    }

    /// Executes one keypose; whether the task succeeded during it.
    pub fn execute(&mut self, action: &Action) -> bool {
        let task = &mut self.task;
        self.exec.execute(&mut self.sim, action, &mut |s| task.success(s), &mut Timer::default()).unwrap().success
    }

    /// Runs the expert's plan from the current state; whether the task succeeded.
    pub fn run_expert(&mut self) -> bool {
        for step in 0..25 {
            let Some(action) = self.task.expert(&self.state(), step) else { return false };
            if self.execute(&action) {
                return true;
            }
        }
        false
    }

    /// The expert's first `n` keyposes (or fewer, if the task succeeds sooner); whether it succeeded.
    pub fn run_expert_steps(&mut self, n: u32) -> bool {
        (0..n).any(|step| {
            let action = self.task.expert(&self.state(), step).expect("the plan has this step");
            self.execute(&action)
        })
    }

    /// Steps the physics with the arms holding their commands, `seconds` long.
    pub fn hold(&mut self, seconds: f64) {
        let u = self.sim.ctrl().unwrap();
        let n = (seconds / self.sim.model.timestep).round() as usize;
        self.sim.set_ctrl_and_step(&u, n).unwrap();
    }

    /// Each arm's current tool pose as a keypose target (gripper as commanded now), to hold an arm still
    /// while the other one moves.
    pub fn holding(&self) -> Action {
        let s = self.state();
        let kp = |i: usize| {
            let arm = &self.robot.arms[i];
            let q = arm.tcp_quat(&s);
            ArmKeypose { position: arm.tcp_pos(&s).into(), quat_xyzw: [q.i, q.j, q.k, q.w], gripper_open: self.exec.commanded_open(i), ignore_collisions: true }
        };
        Action { left: kp(0), right: kp(1) }
    }
}

/// Runs `harness run` for a built-in policy and returns its summary and per-episode records.
pub fn cli_run(task: &str, policy: &str, episodes: u32) -> (Value, Vec<Value>) {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_harness"))
        .args(["run", "--task", task, "--policy", policy, "--episodes", &episodes.to_string(), "--no-progress", "--out", out.to_str().unwrap()])
        .output()
        .expect("harness runs");
    assert!(o.status.success(), "harness run failed:\n{}", String::from_utf8_lossy(&o.stderr));
    let summary = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let records = std::fs::read_to_string(out.join("episodes.jsonl")).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    (summary, records)
}

/// The oracle succeeds on every one of a few episodes and noop on none (through the binary, so the
/// variation and instruction are drawn and recorded as in a real run).
pub fn assert_oracle_succeeds_and_noop_fails(task: &str, episodes: u32) {
    let (oracle, records) = cli_run(task, "oracle", episodes);
    assert_eq!(oracle["successes"], episodes, "oracle on {task}: {records:#?}");
    let (noop, _) = cli_run(task, "noop", episodes);
    assert_eq!(noop["successes"], 0, "noop succeeded on {task}");
}

/// The state a setup leaves is a function of the episode seed: the same episode twice gives the same
/// qpos, another episode a different one.
pub fn assert_setup_reproducible(bench: &mut Bench, variation: u32) {
    bench.start(3, variation);
    let a = bench.sim.qpos().unwrap();
    bench.start(4, variation);
    let b = bench.sim.qpos().unwrap();
    bench.start(3, variation);
    assert_eq!(a, bench.sim.qpos().unwrap(), "episode 3 set up twice differs");
    assert_ne!(a, b, "episodes 3 and 4 set up the same");
}

/// World (x, y) of a body relative to the task centre.
pub fn offset_from_center(s: &SimState, body: usize) -> [f64; 2] {
    [s.xpos[body][0] - tasks::geometry::TASK_CENTER[0], s.xpos[body][1] - tasks::geometry::TASK_CENTER[1]]
}

/// Yaw of a body about world z (its x axis's heading), radians.
pub fn yaw_of(s: &SimState, body: usize) -> f64 {
    let [w, x, y, z] = s.xquat[body];
    (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
}
