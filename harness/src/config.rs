//! Building a run's configuration: `RunConfig::new` with what only the simulator knows (the mujoco version),
//! the simulation flags every subcommand shares (`SimArgs`), and the label and task lookups of the CLI. In
//! the library, not the binary, so the tests make configurations the way the CLI does.

use crate::records::provenance::Versions;
use crate::records::RunConfig;
use anyhow::{Context, Result};
use clap::Args;
use scenes::RenderSettings;

/// The versions of the simulator's software this process loads (the records crate does not link it).
pub fn versions() -> Result<Versions> {
    Ok(Versions {
        mujoco: scenes::mujoco_version()?,
        python: scenes::python_version()?,
    })
}

/// `RunConfig::new` for `task` and `policy` with the version of the mujoco this process loads.
pub fn run_config(task: &str, policy: &str) -> Result<RunConfig> {
    Ok(RunConfig::new(task, policy, &scenes::mujoco_version()?))
}

/// The registered tasks as the tables' columns: (name, abbreviation) in registration order, for
/// `tables::Layout::registry` (the tables crate does not link the tasks).
pub fn task_columns() -> impl Iterator<Item = (&'static str, &'static str)> {
    tasks::REGISTRY.iter().map(|t| (t.name, t.abbr))
}

/// The table layout of the registered tasks: `Layout::registry` over `task_columns()`.
pub fn table_layout() -> Result<crate::table::Layout> {
    crate::table::Layout::registry(task_columns())
}

#[derive(Args, Clone)]
pub struct SimArgs {
    /// Cameras rendered per observation (comma-separated).
    #[arg(long, value_delimiter = ',', default_values_t = crate::observe::DEFAULT_CAMERAS.iter().map(|s| s.to_string()).collect::<Vec<_>>())]
    pub cameras: Vec<String>,
    /// Image width and height in pixels.
    #[arg(long, default_value_t = 256)]
    pub image_size: usize,
    /// Render shadows (slow on software GL).
    #[arg(long)]
    pub shadows: bool,
    #[arg(long)]
    pub reflections: bool,
    /// 4× multisampling.
    #[arg(long)]
    pub multisample: bool,
    /// Also render per-pixel geom segmentation.
    #[arg(long)]
    pub segmentation: bool,
    /// How closed grippers hold objects: `physical` (friction alone) or `rlbench` (a registered graspable
    /// inside the attach volume is welded to the closing gripper and released when it opens, as RLBench
    /// does).
    #[arg(long, default_value = "physical", value_parser = parse_grasp)]
    pub grasp: robot::GraspMode,
    /// Let the executor count a target half-turned about the gripper's approach axis as reached (the IK
    /// tries both). Off by default: as on RLBench, only the commanded orientation counts.
    #[arg(long)]
    pub ik_half_turn: bool,
    /// Maximum keyposes per episode (PerAct2, 3DFA and MV-Actor use 25).
    #[arg(long, default_value_t = 25)]
    pub max_keyposes: u32,
}

pub fn find_task(name: &str) -> Result<&'static tasks::TaskSpec> {
    tasks::find(name).with_context(|| {
        format!(
            "unknown task `{name}`; valid tasks: {}",
            tasks::names().join(", ")
        )
    })
}

/// The tasks of a `--task` value: `all` (the 13 in the paper's order), one name, or several names
/// comma-separated (in that order; a name given twice is refused).
pub fn find_tasks(spec: &str) -> Result<Vec<&'static tasks::TaskSpec>> {
    if spec == "all" {
        return Ok(tasks::REGISTRY.iter().collect());
    }
    let mut out: Vec<&'static tasks::TaskSpec> = Vec::new();
    for name in spec.split(',').map(str::trim) {
        let t = find_task(name)?;
        if out.iter().any(|o| o.name == t.name) {
            anyhow::bail!("--task names {name} twice");
        }
        out.push(t);
    }
    Ok(out)
}

pub fn parse_grasp(s: &str) -> Result<robot::GraspMode, String> {
    robot::GraspMode::parse(s).ok_or_else(|| format!("`{s}` is not a grasp mode; valid: physical, rlbench"))
}

pub fn parse_key_value(s: &str) -> Result<(String, String), String> {
    s.split_once('=')
        .map(|(k, v)| (k.trim().to_string(), v.to_string()))
        .filter(|(k, _)| !k.is_empty())
        .ok_or_else(|| format!("`{s}` is not key=value"))
}

/// A table row's name when `--label` is not given: the policy, the grasp mode when it is RLBench's, and the
/// depth the policy saw when it was corrupted or repaired (`corruption::depth_label`).
pub fn default_label(policy: &str, grasp: robot::GraspMode, corruption: &str, repair: &str) -> String {
    let mut label = match grasp {
        robot::GraspMode::Physical => policy.to_string(),
        robot::GraspMode::Rlbench => format!("{policy} (rlbench grasp)"),
    };
    if let Some(d) = crate::corruption::depth_label(corruption, repair) {
        label = format!("{label}, {d}");
    }
    label
}

/// `RunConfig::new` with the simulation flags applied, validated.
pub fn make_config(
    task: &str,
    policy: &str,
    seed: u64,
    variation: Option<u32>,
    sim: &SimArgs,
) -> Result<RunConfig> {
    let mut c = run_config(task, policy)?;
    c.seed = seed;
    c.variation = variation;
    c.max_keyposes = sim.max_keyposes;
    c.cameras = sim.cameras.clone();
    c.render = RenderSettings {
        width: sim.image_size,
        height: sim.image_size,
        shadows: sim.shadows,
        reflections: sim.reflections,
        multisample: sim.multisample,
    };
    // A policy that needs segmentation (perception) gets it, and the configuration records it.
    c.segmentation = sim.segmentation || policy::make_builtin(policy).is_some_and(|p| p.needs().segmentation);
    c.control.grasp = sim.grasp;
    c.control.half_turn_symmetric = sim.ik_half_turn;
    c.validate()?;
    Ok(c)
}
