//! The PerAct2 tasks. A task is one file here plus its MJCF in `scenes/mjcf/`, registered once in
//! `REGISTRY`. Following dm_control's composer, a task receives its random state explicitly (a ChaCha RNG
//! seeded by the harness from run seed, task and episode) and never touches a global RNG; following
//! RLBench, success is a tree of small condition objects (`conditions`).

pub mod conditions;
mod dual_push_buttons;
pub mod geometry;
mod handover;
mod handover_item;
mod handover_item_easy;
mod lift_ball;
mod lift_tray;
mod pick_laptop;
mod pick_plate;
mod push_box;
mod put_bottle_in_fridge;
mod put_item_in_drawer;
mod straighten_rope;
mod sweep_to_dustpan;
mod take_tray_out_of_oven;

use anyhow::Result;
use conditions::Condition;
use contract::Action;
use rand_chacha::ChaCha8Rng;
use robot::Robot;
use scenes::{ModelInfo, SceneWriter, SimState};

/// One episode as its task set it up (RLBench's `init_episode`): the variation, the language instruction
/// and the success condition for this variation. The harness owns the condition from here on: it checks it
/// during the episode, in order, on every state it evaluates.
pub struct Episode {
    pub variation: u32,
    pub instruction: String,
    pub success: Box<dyn Condition>,
}

/// One task, bound to a loaded scene. One instance serves one worker for many episodes.
pub trait Task: Send {
    /// Places the task's objects for a new episode. The harness has already reset the simulation and put
    /// both arms at home; the task samples its randomisation from `rng` (never a global RNG) and writes the
    /// state through `scene`; the harness recomputes derived state (mj_forward) afterwards.
    fn setup(&mut self, scene: &mut SceneWriter<'_>, rng: &mut ChaCha8Rng, variation: u32) -> Result<Episode>;
    /// The expert's keypose for step `step` of the current episode, from true simulator state; None when
    /// the expert's plan is complete.
    fn expert(&mut self, state: &SimState, step: u32) -> Option<Action>;
}

/// Static facts about a task and how to build it.
pub struct TaskSpec {
    /// PerAct2 name without the `bimanual_` prefix, e.g. `lift_ball`.
    pub name: &'static str,
    /// The column abbreviation of the papers' tables, e.g. `LB`.
    pub abbr: &'static str,
    /// MJCF file in `scenes/mjcf/`.
    pub scene: &'static str,
    pub variations: u32,
    /// Bodies RLBench registers as graspable for this task (`register_graspable_objects`): what the rlbench
    /// grasp mode may weld to a closing gripper.
    pub graspables: &'static [&'static str],
    /// Resolves the task's ids in a loaded scene (once per worker).
    pub build: fn(&ModelInfo, &Robot) -> Result<Box<dyn Task>>,
}

impl Episode {
    /// Starts the episode on `sim`: clears the success condition's latched state and has the simulator report
    /// the geom distances the condition reads with every state. The harness (and the task tests' rig) call
    /// this right after `Task::setup`.
    pub fn begin(&mut self, sim: &mut scenes::Sim) -> Result<()> {
        self.success.reset();
        let mut pairs = Vec::new();
        self.success.pairs(&mut pairs);
        sim.watch_pairs(&pairs)
    }
}

/// Every implemented task, in the column order of PerAct2's Table 1. Registering a task is one line here.
pub static REGISTRY: &[TaskSpec] = &[
    push_box::SPEC,
    lift_ball::SPEC,
    dual_push_buttons::SPEC,
    pick_plate::SPEC,
    put_item_in_drawer::SPEC,
    put_bottle_in_fridge::SPEC,
    handover_item::SPEC,
    pick_laptop::SPEC,
    straighten_rope::SPEC,
    sweep_to_dustpan::SPEC,
    lift_tray::SPEC,
    handover_item_easy::SPEC,
    take_tray_out_of_oven::SPEC,
];

pub fn find(name: &str) -> Option<&'static TaskSpec> {
    REGISTRY.iter().find(|t| t.name == name || t.abbr.eq_ignore_ascii_case(name))
}

pub fn names() -> Vec<&'static str> {
    REGISTRY.iter().map(|t| t.name).collect()
}
