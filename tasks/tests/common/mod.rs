//! What the per-task tests share: a task on its real scene with the robot's own executor (real MuJoCo, no
//! harness and no mocks), episodes set up from a seed, the expert driven keypose by keypose, and the
//! episode's success condition checked the way the harness checks it.
#![allow(dead_code)] // each test file uses its own subset

use contract::{Action, CameraObservation};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use robot::{ControlConfig, Executor, GraspMode, Robot, Timer};
use scenes::{ObjKind, RenderSettings, RenderWhat, SceneWriter, Sim, SimState};
use tasks::{Episode, Task, TaskSpec};

/// Keyposes an episode gets at most (PerAct2's 25).
pub const MAX_KEYPOSES: u32 = 25;

/// One task bound to its scene, the arms and the current episode.
pub struct Rig {
    pub spec: &'static TaskSpec,
    pub sim: Sim,
    pub exec: Executor,
    pub task: Box<dyn Task>,
    /// The episode set up last (its success condition is the one `success` checks).
    pub episode: Option<Episode>,
}

/// The seed of test episode `ep` (the tests' own; the harness derives its seeds from the run seed).
pub fn episode_rng(task: &str, ep: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(ep.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ task.len() as u64)
}

pub fn rig(task: &str) -> Rig {
    load(task, None, GraspMode::Physical)
}

/// A rig whose grippers hold objects in `mode` (the rlbench mode loads the task's grasp welds).
pub fn rig_in_mode(task: &str, mode: GraspMode) -> Rig {
    load(task, None, mode)
}

/// A rig whose scene renders (the default render settings), for checks on the images.
pub fn rendering_rig(task: &str) -> Rig {
    load(task, Some(RenderSettings::default()), GraspMode::Physical)
}

fn load(task: &str, render: Option<RenderSettings>, mode: GraspMode) -> Rig {
    let spec = tasks::find(task).unwrap_or_else(|| panic!("{task} is registered"));
    let graspables: &[&str] = if mode == GraspMode::Rlbench {
        spec.graspables
    } else {
        &[]
    };
    let sim = Sim::load_with_graspables(&scenes::scene_path(spec.scene), render, graspables).unwrap();
    let robot = Robot::from_model(&sim.model).unwrap();
    let task = (spec.build)(&sim.model, &robot).unwrap();
    Rig {
        spec,
        sim,
        exec: Executor::new(
            robot,
            ControlConfig {
                grasp: mode,
                ..ControlConfig::default()
            },
        ),
        task,
        episode: None,
    }
}

impl Rig {
    /// Id of a named object of the scene.
    pub fn id(&self, kind: ObjKind, name: &str) -> usize {
        self.sim.model.id(kind, name).unwrap()
    }

    pub fn state(&self) -> SimState {
        self.sim.state().unwrap()
    }

    /// Resets the scene, homes the arms and sets up episode `ep` with `variation`, as the harness does;
    /// returns the variation and instruction the task drew.
    pub fn setup(&mut self, ep: u64, variation: u32) -> (u32, String) {
        let mut rng = episode_rng(self.spec.name, ep);
        self.sim.reset().unwrap();
        self.exec.home(&mut self.sim).unwrap();
        let mut episode = self
            .task
            .setup(&mut SceneWriter::new(&mut self.sim), &mut rng, variation)
            .unwrap();
        self.sim.forward().unwrap();
        episode.begin(&mut self.sim).unwrap();
        let out = (episode.variation, episode.instruction.clone());
        self.episode = Some(episode);
        out
    }

    /// Episode `ep` set up with the variation drawn from its own seed (as a run without `--variation`).
    pub fn setup_drawn(&mut self, ep: u64) -> (u32, String) {
        let v = (ep.wrapping_mul(2_654_435_761) % self.spec.variations as u64) as u32;
        self.setup(ep, v)
    }

    /// The episode's success condition on `state` (latched conditions remember the states checked before).
    pub fn success(&mut self, state: &SimState) -> bool {
        self.episode
            .as_mut()
            .expect("an episode is set up")
            .success
            .check(state)
    }

    /// Executes one action, checking success as the harness does; returns the state after it and whether
    /// the task's success held at any check.
    pub fn execute(&mut self, action: &Action) -> (SimState, bool) {
        let condition = &mut self.episode.as_mut().expect("an episode is set up").success;
        let out = self
            .exec
            .execute(
                &mut self.sim,
                action,
                &mut |s| condition.check(s),
                &mut Timer::default(),
            )
            .unwrap();
        (self.sim.state().unwrap(), out.success)
    }

    /// The expert's keypose for `step` from `state`, each arm's orientation the half turn the IK reaches (as
    /// the harness hands the oracle its expert's keypose: `Executor::reachable_half_turns`).
    pub fn expert(&mut self, state: &SimState, step: u32) -> Option<Action> {
        let a = self.task.expert(state, step)?;
        Some(self.exec.reachable_half_turns(&self.sim, &a).unwrap())
    }

    /// The expert's keyposes `steps`, each computed from the state the previous one left (as the oracle gets
    /// them), with the outcome of each.
    pub fn run_expert(&mut self, steps: std::ops::Range<u32>) -> Vec<(SimState, bool)> {
        steps
            .map(|step| {
                let state = self.state();
                let action = self.expert(&state, step).expect("the expert has this step");
                self.execute(&action)
            })
            .collect()
    }

    /// The whole expert episode: keyposes until success, the end of the expert's plan or 25. Returns whether
    /// it succeeded and how many keyposes it took.
    pub fn expert_episode(&mut self) -> (bool, u32) {
        for step in 0..MAX_KEYPOSES {
            let state = self.state();
            let Some(action) = self.expert(&state, step) else {
                return (false, step);
            };
            if self.execute(&action).1 {
                return (true, step + 1);
            }
        }
        (false, MAX_KEYPOSES)
    }

    /// 25 keyposes of holding still where the arms are (the noop policy). Returns whether success held.
    pub fn noop_episode(&mut self) -> bool {
        let now = self.exec.robot.arm_states(&self.state());
        let hold = |s: &contract::ArmState| contract::ArmKeypose {
            position: s.position,
            quat_xyzw: s.quat_xyzw,
            gripper_open: s.gripper_open,
            ignore_collisions: true,
        };
        let action = Action {
            left: hold(&now[0]),
            right: hold(&now[1]),
        };
        (0..MAX_KEYPOSES).any(|_| self.execute(&action).1)
    }

    /// Steps the physics with the arms holding their current commands, `seconds` long.
    pub fn hold(&mut self, seconds: f64) {
        let u = self.sim.ctrl().unwrap();
        let n = (seconds / self.sim.model.timestep).round() as usize;
        self.sim.set_ctrl_and_step(&u, n).unwrap();
    }

    /// Whether the left (0) or right (1) gripper physically holds the named geom (both fingers on it).
    pub fn holds(&self, s: &SimState, arm: usize, geom: &str) -> bool {
        tasks::conditions::grasped(s, &self.exec.robot.arms[arm], &[self.id(ObjKind::Geom, geom)])
    }

    /// One camera's RGB and segmentation at the current state (a `rendering_rig`'s).
    pub fn view(&mut self, camera: &str) -> CameraObservation {
        let cam = self.id(ObjKind::Camera, camera);
        self.sim
            .render(
                &[cam],
                RenderWhat {
                    rgb: true,
                    depth: false,
                    segmentation: true,
                },
            )
            .unwrap()
            .remove(0)
    }

    /// qpos slice of a free joint (x y z qw qx qy qz).
    pub fn free_pose(&self, qpos: &[f64], joint: &str) -> [f64; 7] {
        let adr = self.sim.model.jnt_qposadr[self.id(ObjKind::Joint, joint)];
        qpos[adr..adr + 7].try_into().unwrap()
    }
}

/// Yaw (rotation about world z, the heading of the x axis) of a quaternion (w x y z), for bodies that
/// stand upright: a body's `xquat`, or `&free_pose(..)[3..]`.
pub fn yaw_of(q: &[f64]) -> f64 {
    let [w, x, y, z] = [q[0], q[1], q[2], q[3]];
    (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
}

/// World (x, y) of a body relative to the task centre.
pub fn offset_from_center(s: &SimState, body: usize) -> [f64; 2] {
    [
        s.xpos[body][0] - tasks::geometry::TASK_CENTER[0],
        s.xpos[body][1] - tasks::geometry::TASK_CENTER[1],
    ]
}

/// Setup is a function of the seed: the same episode twice gives the same state and instruction, another
/// episode a different state. `variation` fixes the variation (so that the episodes differ by their seed
/// alone); `None` draws it per episode as a run does.
pub fn setup_is_reproducible(task: &str, variation: Option<u32>) {
    let mut r = rig(task);
    let start = |r: &mut Rig, ep: u64| match variation {
        Some(v) => r.setup(ep, v),
        None => r.setup_drawn(ep),
    };
    let a = start(&mut r, 3);
    let qa = r.sim.qpos().unwrap();
    start(&mut r, 4);
    let qb = r.sim.qpos().unwrap();
    let a_again = start(&mut r, 3);
    assert_eq!(
        qa,
        r.sim.qpos().unwrap(),
        "{task}: episode 3 set up twice differs"
    );
    assert_eq!(a, a_again);
    assert_ne!(qa, qb, "{task}: episodes 3 and 4 start the same");
}

/// Every object of the scene rests after setup: holding the arms still for a second moves no body more
/// than 2 mm (stable contacts at the default timestep, nothing placed in collision).
pub fn scene_rests_after_setup(task: &str) {
    let mut r = rig(task);
    for ep in 0..3 {
        r.setup(ep, 0);
        let before = r.state();
        r.hold(1.0);
        let after = r.state();
        for b in 0..r.sim.model.nbody {
            let d = (nalgebra::Vector3::from(after.xpos[b]) - nalgebra::Vector3::from(before.xpos[b])).norm();
            assert!(
                d < 0.002,
                "{task} episode {ep}: body {} moved {d} m while resting",
                r.sim.model.name(ObjKind::Body, b)
            );
        }
    }
}

/// The expert succeeds and holding still fails on episodes `eps` (variations drawn per episode).
pub fn expert_succeeds_and_noop_fails(task: &str, eps: std::ops::Range<u64>) {
    let mut r = rig(task);
    for ep in eps {
        let v = r.setup_drawn(ep).0;
        let (ok, _) = r.expert_episode();
        assert!(ok, "{task}: the expert failed episode {ep} (variation {v})");
        r.setup_drawn(ep);
        assert!(
            !r.noop_episode(),
            "{task}: holding still succeeded on episode {ep}"
        );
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
        Spread {
            bound,
            lo: [f64::MAX; 3],
            hi: [f64::MIN; 3],
        }
    }
    pub fn record(&mut self, offset: [f64; 3], what: &str) {
        for a in 0..3 {
            assert!(
                offset[a].abs() <= self.bound[a] + 1e-9,
                "{what}: offset {offset:?} beyond {:?}",
                self.bound
            );
            self.lo[a] = self.lo[a].min(offset[a]);
            self.hi[a] = self.hi[a].max(offset[a]);
        }
    }
    pub fn assert_covered(&self) {
        for a in 0..3 {
            assert!(
                self.lo[a] < -0.6 * self.bound[a] && self.hi[a] > 0.6 * self.bound[a],
                "axis {a} covers only {} .. {}",
                self.lo[a],
                self.hi[a]
            );
        }
    }
}

/// The tests every task has: reproducible setup, a resting scene, the expert succeeding where holding still
/// fails.
#[allow(unused_macros)]
macro_rules! common_task_tests {
    ($task:expr) => {
        #[test]
        fn setup_is_reproducible_from_the_seed() {
            common::setup_is_reproducible($task, None);
        }
        #[test]
        fn the_scene_rests_after_setup() {
            common::scene_rests_after_setup($task);
        }
        #[test]
        fn expert_succeeds_and_noop_fails() {
            common::expert_succeeds_and_noop_fails($task, 0..4);
        }
    };
}
