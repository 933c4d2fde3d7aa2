//! What the per-task tests share: a worker on a task's real scene, an episode's initial state as the
//! harness produces it, and the task expert driven keypose by keypose (all on real MuJoCo, no mocks).
#![allow(dead_code)] // each test file uses its own subset

use harness::control::{ControlConfig, StepLog};
use harness::episode::Worker;
use harness::records::{EpisodeRecord, RunConfig, HARNESS_VERSION};
use harness::timing::Timer;
use contract::Action;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use scenes::{ObjKind, RenderSettings, SimState};
use tasks::EpisodeSetup;

pub fn config(task: &str, policy: &str, variation: Option<u32>) -> RunConfig {
    RunConfig {
        task: task.into(),
        policy: policy.into(),
        policy_args: Vec::new(),
        policy_timeout_s: 300.0,
        seed: 0,
        variation,
        max_keyposes: 25,
        cameras: vec!["front".into(), "wrist_left".into(), "wrist_right".into()],
        render: RenderSettings::default(),
        segmentation: false,
        depth_corruption: "none".into(),
        control: ControlConfig::default(),
        harness_version: HARNESS_VERSION.into(),
        mujoco_version: scenes::mujoco_version().unwrap(),
    }
}

fn make_worker(task: &str, policy: &str, variation: Option<u32>, render: bool) -> Worker {
    let spec = tasks::find(task).unwrap_or_else(|| panic!("{task} is registered"));
    Worker::new(spec, policy::make_builtin(policy).unwrap(), &config(task, policy, variation), render).unwrap()
}

pub fn worker(task: &str, policy: &str, variation: Option<u32>) -> Worker {
    make_worker(task, policy, variation, false)
}

/// A noop worker whose scene renders (the default render settings), for checks on the images.
pub fn rendering_worker(task: &str) -> Worker {
    make_worker(task, "noop", None, true)
}

/// Id of a named object of the worker's scene.
pub fn id(w: &Worker, kind: ObjKind, name: &str) -> usize {
    w.sim.model.id(kind, name).unwrap()
}

/// Episode `ep` as the harness starts it (reset, home, task setup from the episode seed, the variation
/// drawn as the run would, unless the worker's config fixes it): the qpos right after setup and the
/// episode's record. The policy takes one keypose only, so this is quick.
pub fn initial_state(w: &mut Worker, ep: u64) -> (Vec<f64>, EpisodeRecord) {
    let max = std::mem::replace(&mut w.config.max_keyposes, 1);
    w.exec.step_log = Some(StepLog::default());
    let record = w.run_episode(ep).unwrap();
    w.config.max_keyposes = max;
    (w.exec.step_log.take().unwrap().qpos, record)
}

/// `check` on the initial state of each of the first `episodes` episodes of a run of the task.
pub fn for_initial_states(task: &str, episodes: u64, mut check: impl FnMut(&Worker, u64, &[f64], &EpisodeRecord)) {
    let mut w = worker(task, "noop", None);
    for ep in 0..episodes {
        let (q, r) = initial_state(&mut w, ep);
        check(&w, ep, &q, &r);
    }
}

/// Resets and sets up episode `ep` (run seed 0) with a given variation, for driving the expert keypose by
/// keypose.
pub fn setup_episode(w: &mut Worker, ep: u64, variation: u32) -> EpisodeSetup {
    let mut rng = ChaCha8Rng::seed_from_u64(harness::seed::episode_seed(0, w.spec.name, ep));
    w.sim.reset().unwrap();
    w.exec.home(&mut w.sim).unwrap();
    w.task.setup(&mut w.sim, &mut rng, variation).unwrap()
}

/// Executes one action; returns the state after it and whether the task's success held at any check.
pub fn execute(w: &mut Worker, action: &Action) -> (SimState, bool) {
    let task = &mut w.task;
    let out = w.exec.execute(&mut w.sim, action, &mut |s| task.success(s), &mut Timer::default()).unwrap();
    (w.sim.state().unwrap(), out.success)
}

/// The task expert's keyposes `steps`, each computed from the state the previous one left (as the
/// oracle gets them), with the outcome of each.
pub fn run_expert(w: &mut Worker, steps: std::ops::Range<u32>) -> Vec<(SimState, bool)> {
    steps
        .map(|step| {
            let state = w.sim.state().unwrap();
            let action = w.task.expert(&state, step).expect("the expert has this step");
            execute(w, &action)
        })
        .collect()
}

/// Steps the physics with the arms holding their current commands, `seconds` long.
pub fn hold(w: &mut Worker, seconds: f64) {
    let u = w.sim.ctrl().unwrap();
    let n = (seconds / w.sim.model.timestep).round() as usize;
    w.sim.set_ctrl_and_step(&u, n).unwrap();
}

/// The oracle succeeds and noop fails on episodes `eps` through the harness's own episode loop (the one
/// the binary's runner calls), so the variation and instruction are drawn as in a real run.
pub fn oracle_succeeds_and_noop_fails(task: &str, eps: std::ops::Range<u64>) {
    let mut oracle = worker(task, "oracle", None);
    let mut noop = worker(task, "noop", None);
    for ep in eps {
        let r = oracle.run_episode(ep).unwrap();
        assert!(r.success, "{task}: oracle failed episode {ep}: {:?}", r.failure_reason);
        let r = noop.run_episode(ep).unwrap();
        assert!(!r.success, "{task}: noop succeeded on episode {ep}");
        assert_eq!(r.keyposes, 25);
    }
}

/// qpos slice of a free joint (x y z qw qx qy qz).
pub fn free_pose(w: &Worker, qpos: &[f64], joint: &str) -> [f64; 7] {
    let adr = w.sim.model.jnt_qposadr[id(w, ObjKind::Joint, joint)];
    qpos[adr..adr + 7].try_into().unwrap()
}

/// Yaw (rotation about world z, the heading of the x axis) of a quaternion (w x y z), for bodies that
/// stand upright: a body's `xquat`, or `&free_pose(..)[3..]`.
pub fn yaw_of(q: &[f64]) -> f64 {
    let [w, x, y, z] = [q[0], q[1], q[2], q[3]];
    (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
}

/// World (x, y) of a body relative to the task centre.
pub fn offset_from_center(s: &SimState, body: usize) -> [f64; 2] {
    [s.xpos[body][0] - tasks::geometry::TASK_CENTER[0], s.xpos[body][1] - tasks::geometry::TASK_CENTER[1]]
}

/// Setup is a function of the seed: the same episode twice gives the same state and instruction, another
/// episode a different state. `variation` fixes the variation (so that the episodes differ by their seed
/// alone); `None` draws it as a run does.
pub fn setup_is_reproducible(task: &str, variation: Option<u32>) {
    let mut w = worker(task, "noop", variation);
    let (a, ra) = initial_state(&mut w, 3);
    let (b, _) = initial_state(&mut w, 4);
    let (a_again, ra_again) = initial_state(&mut w, 3);
    assert_eq!(a, a_again, "{task}: episode 3 set up twice differs");
    assert_eq!((ra.variation, &ra.instruction), (ra_again.variation, &ra_again.instruction));
    assert_ne!(a, b, "{task}: episodes 3 and 4 start the same");
}

/// Every object of the scene rests after setup: holding the arms still for a second moves no body more
/// than 2 mm (stable contacts at the default timestep, nothing placed in collision).
pub fn scene_rests_after_setup(task: &str) {
    let mut w = worker(task, "noop", None);
    for ep in 0..3 {
        setup_episode(&mut w, ep, 0);
        let before = w.sim.state().unwrap();
        hold(&mut w, 1.0);
        let after = w.sim.state().unwrap();
        for b in 0..w.sim.model.nbody {
            let d = (nalgebra::Vector3::from(after.xpos[b]) - nalgebra::Vector3::from(before.xpos[b])).norm();
            assert!(d < 0.002, "{task} episode {ep}: body {} moved {d} m while resting", w.sim.model.name(ObjKind::Body, b));
        }
    }
}

/// Placement offsets (x, y, yaw) checked against symmetric bounds, episode by episode, and at the end for
/// covering most of each range (the draws really spread over it).
pub struct Spread {
    bound: [f64; 3],
    lo: [f64; 3],
    hi: [f64; 3],
}

impl Spread {
    pub fn new(bound: [f64; 3]) -> Spread {
        Spread { bound, lo: [f64::MAX; 3], hi: [f64::MIN; 3] }
    }
    pub fn record(&mut self, offset: [f64; 3], what: &str) {
        for a in 0..3 {
            assert!(offset[a].abs() <= self.bound[a] + 1e-9, "{what}: offset {offset:?} beyond {:?}", self.bound);
            self.lo[a] = self.lo[a].min(offset[a]);
            self.hi[a] = self.hi[a].max(offset[a]);
        }
    }
    pub fn assert_covered(&self) {
        for a in 0..3 {
            assert!(self.lo[a] < -0.6 * self.bound[a] && self.hi[a] > 0.6 * self.bound[a], "axis {a} covers only {} .. {}", self.lo[a], self.hi[a]);
        }
    }
}

/// The tests every task has: reproducible setup, a resting scene, the oracle succeeding where noop fails.
#[allow(unused_macros)] // not every test file is a task's
macro_rules! common_task_tests {
    ($task:expr) => {
        #[test]
        fn setup_is_reproducible_from_the_seed() {
            task_util::setup_is_reproducible($task, None);
        }
        #[test]
        fn the_scene_rests_after_setup() {
            task_util::scene_rests_after_setup($task);
        }
        #[test]
        fn expert_succeeds_and_noop_fails() {
            task_util::oracle_succeeds_and_noop_fails($task, 0..4);
        }
    };
}
