//! The PerAct2 tasks. A task is one file here plus its MJCF in `scenes/mjcf/`, registered once in
//! `REGISTRY`. Following dm_control's composer, a task receives its random state explicitly (a ChaCha RNG
//! seeded by the harness from run seed, task and episode) and never touches a global RNG; following
//! RLBench, success is a tree of small condition objects (`conditions`).

pub mod conditions;
pub mod dual_push_buttons;
pub mod expert;
pub mod geometry;
pub mod handover;
pub mod handover_item;
pub mod handover_item_easy;
pub mod lift_ball;
pub mod lift_tray;
pub mod pick_laptop;
pub mod pick_plate;
pub mod push_box;
pub mod put_bottle_in_fridge;
pub mod put_item_in_drawer;
pub mod straighten_rope;
pub mod sweep_to_dustpan;
pub mod take_tray_out_of_oven;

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
    fn setup(&mut self, scene: &mut SceneWriter<'_>, rng: &mut ChaCha8Rng, variation: u32)
        -> Result<Episode>;
    /// The oracle: the expert's keypose for step `step` of the current episode, its inputs read from true
    /// simulator state (`expert`: the task's `Inputs` and its expert); None when the expert's plan is
    /// complete.
    fn expert(&mut self, state: &SimState, step: u32) -> Option<Action>;
    /// The oracle's reading of what the expert reads (the task's `Inputs`) from `state`, field by field:
    /// what the perception policy's estimates are compared with.
    fn expert_fields(&self, state: &SimState) -> Vec<expert::Field>;
    /// The stages of the current episode's staged score (MV-Actor's Table 2), in order, each a named
    /// condition; the last one is the task's success. Called right after `setup`. The default declares none:
    /// the success condition is then the only stage (score 0 or 1).
    fn stages(&self) -> Vec<Stage> {
        Vec::new()
    }
}

/// One stage of a staged score: what it means, and the condition that says it was reached.
pub type Stage = (&'static str, Box<dyn Condition>);

/// Tracks how far an episode got through its task's stages. Like RLBench's ordered `ConditionSet`, at every
/// check it advances over consecutive stages that hold, starting from the first not yet reached; a stage
/// once reached stays reached. The success condition decides the last stage: an episode that succeeded
/// reached every stage, one that did not reached at most all but the last.
pub struct Stages {
    names: Vec<&'static str>,
    conditions: Vec<Box<dyn Condition>>,
    met: usize,
}

impl Stages {
    /// The declared stages, or the single stage `success` when none are.
    pub fn new(declared: Vec<Stage>) -> Stages {
        if declared.is_empty() {
            return Stages {
                names: vec!["success"],
                conditions: Vec::new(),
                met: 0,
            };
        }
        let (names, conditions) = declared.into_iter().unzip();
        Stages {
            names,
            conditions,
            met: 0,
        }
    }
    pub fn names(&self) -> &[&'static str] {
        &self.names
    }
    pub fn len(&self) -> usize {
        self.names.len()
    }
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }
    /// Clears what was reached (the start of an episode).
    pub fn reset(&mut self) {
        self.met = 0;
        self.conditions.iter_mut().for_each(|c| c.reset());
    }
    fn pairs(&self, out: &mut Vec<(usize, usize)>) {
        self.conditions.iter().for_each(|c| c.pairs(out));
    }
    /// Advances over the stages that hold in `s` (call it with every state the success condition sees).
    pub fn check(&mut self, s: &SimState) {
        while self.met < self.conditions.len() && self.conditions[self.met].check(s) {
            self.met += 1;
        }
    }
    /// Stages reached, given whether the episode succeeded (0..=len).
    pub fn reached(&self, success: bool) -> usize {
        if success {
            self.len()
        } else {
            self.met.min(self.len() - 1)
        }
    }
    /// The partial score of `reached` of `of` stages as MV-Actor's Table 2 counts it: 0.5 per stage of a
    /// two-stage task, 0.33, 0.66 and 1.0 for a three-stage one (k/n truncated to two decimals; all stages
    /// 1).
    pub fn score(reached: usize, of: usize) -> f64 {
        // The formula lives in `types` so the tables can score stages without linking the tasks.
        types::stage_score(reached, of)
    }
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
        self.begin_with_stages(sim, &mut Stages::new(Vec::new()))
    }

    /// `begin`, also clearing the episode's stages and watching the geom pairs their conditions read.
    pub fn begin_with_stages(&mut self, sim: &mut scenes::Sim, stages: &mut Stages) -> Result<()> {
        self.success.reset();
        stages.reset();
        let mut pairs = Vec::new();
        self.success.pairs(&mut pairs);
        stages.pairs(&mut pairs);
        pairs.sort_unstable();
        pairs.dedup();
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
    REGISTRY
        .iter()
        .find(|t| t.name == name || t.abbr.eq_ignore_ascii_case(name))
}

pub fn names() -> Vec<&'static str> {
    REGISTRY.iter().map(|t| t.name).collect()
}
