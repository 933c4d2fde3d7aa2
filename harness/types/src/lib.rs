//! Plain data types shared by the simulator, the controller and the run records, below all of them: the
//! render settings, the controller's configuration and a keypose's outcome, the per-stage timings, and the
//! staged-score formula. serde alone, so the crates that only read or write records (records, tables) need
//! neither the simulator nor Python; `scenes` and `robot` re-export these under their old paths.

use serde::{Deserialize, Serialize};

/// Rendering settings. Defaults are the cheapest faithful ones (no shadows, reflections or multisampling).
#[derive(Clone, Debug, PartialEq)]
pub struct RenderSettings {
    pub width: usize,
    pub height: usize,
    pub shadows: bool,
    pub reflections: bool,
    pub multisample: bool,
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            width: 256,
            height: 256,
            shadows: false,
            reflections: false,
            multisample: false,
        }
    }
}

/// Tunables of the controller; defaults follow PerAct2/3DFA where those say something.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ControlConfig {
    /// Physics steps per control tick (2 ms timestep: one tick is 20 ms).
    pub tick_steps: usize,
    /// Joint speed limit of the planned path, rad/s.
    pub max_joint_speed: f64,
    pub min_move_s: f64,
    /// Settle after a path: the arms catch up with the commanded end of the path. It has no early end: the
    /// joint servos lag the path by 35-60 mrad at its end and close that with a time constant of about
    /// 0.1 s, so no arm is within 2 mrad before the 0.2 s are over (measured on lift_tray).
    pub settle_s: f64,
    /// Longest gripper phase.
    pub gripper_s: f64,
    /// The gripper phase ends early, after at least `gripper_min_s`, once every finger that was commanded
    /// has slowed below `finger_stop_m_s` for two ticks: closed on an object, or fully open or closed.
    /// RLBench
    /// does the same (it actuates the gripper until its joints stop). A closing gripper stops after about
    /// 0.18 s (lift_tray), so the phase takes about a third of `gripper_s`. 0 disables the early end; the
    /// fields are absent from the configs of runs made before the early end existed, which always took the
    /// whole `gripper_s` (hence `serde(default)`: they read as disabled).
    #[serde(default)]
    pub finger_stop_m_s: f64,
    #[serde(default)]
    pub gripper_min_s: f64,
    /// A target counts as reached within this distance (3DFA: 5 mm) …
    pub reach_tol_m: f64,
    /// … and this rotation (radians).
    pub reach_tol_rad: f64,
    /// Tries per keypose before moving on (3DFA's max_tries).
    pub max_tries: u32,
    /// Targets outside this world box are rejected (PerAct2 rejects targets outside its workspace).
    pub workspace_min: [f64; 3],
    pub workspace_max: [f64; 3],
    /// How a closed gripper holds an object (`--grasp`).
    #[serde(default)]
    pub grasp: GraspMode,
    /// Count a target half-turned about the approach axis as reached (`--ik-half-turn`): the IK then tries
    /// both and accepts either, as a parallel-jaw gripper looks the same both ways. Off by default: RLBench's
    /// planner reaches the commanded orientation, so a policy here must command the half turn it means.
    /// Runs made before this field existed always had the freedom, so a config.json without it reads as
    /// `true` (what it ran with); a new run writes the field, `false` unless asked. An old run directory
    /// therefore differs from a new run's configuration and is refused as a different one, which is right:
    /// the behaviour changed.
    #[serde(default = "half_turn_symmetric_before_the_field")]
    pub half_turn_symmetric: bool,
}

/// What a config.json written before `ControlConfig::half_turn_symmetric` existed ran with.
fn half_turn_symmetric_before_the_field() -> bool {
    true
}

/// How a closed gripper holds an object.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GraspMode {
    /// By friction between the pads and the object alone (this harness's default).
    #[default]
    Physical,
    /// As RLBench: a registered graspable that overlaps the gripper's attach volume when the gripper has
    /// closed is welded to the hand, and released when the gripper opens (PyRep's `Gripper.grasp`/`release`).
    Rlbench,
}

impl GraspMode {
    pub fn name(self) -> &'static str {
        match self {
            GraspMode::Physical => "physical",
            GraspMode::Rlbench => "rlbench",
        }
    }
    pub fn parse(s: &str) -> Option<GraspMode> {
        match s {
            "physical" => Some(GraspMode::Physical),
            "rlbench" => Some(GraspMode::Rlbench),
            _ => None,
        }
    }
}

impl Default for ControlConfig {
    fn default() -> Self {
        ControlConfig {
            tick_steps: 10,
            max_joint_speed: 1.5,
            min_move_s: 0.3,
            settle_s: 0.2,
            gripper_s: 0.5,
            finger_stop_m_s: 0.001,
            gripper_min_s: 0.1,
            reach_tol_m: 0.005,
            reach_tol_rad: 0.05,
            max_tries: 2,
            // The task area (0.25, 0, 0.752) ±0.5 m in x, ±0.65 m in y, up to 1 m above the table.
            workspace_min: [-0.25, -0.65, 0.752],
            workspace_max: [0.75, 0.65, 1.752],
            grasp: GraspMode::Physical,
            half_turn_symmetric: false,
        }
    }
}

/// What happened to one keypose, per arm (index 0 = left, 1 = right).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct KeyposeOutcome {
    pub tries: u32,
    pub reached: [bool; 2],
    /// Remaining position error after the last try, metres.
    pub pos_err: [f64; 2],
    /// Why an arm did not move (invalid, out of workspace, no IK solution); None when it moved.
    pub rejected: [Option<String>; 2],
    /// Notes such as a normalised quaternion.
    pub notes: Vec<String>,
    /// The task succeeded during this keypose (checked at every control tick of the arm motion and after
    /// the gripper phase; the keypose stops at the first success, as RLBench stops the arms).
    pub success: bool,
    /// Objects the rlbench grasp mode attached (`<arm>:<body>`) or released at this keypose.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub grasp_events: Vec<String>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// mj_step calls (with the ctrl write of each tick).
    Physics,
    /// Rendering and building observations (point clouds included).
    Render,
    /// IK and the control loop's own work.
    Control,
    /// Evaluating the success condition (a state read every control tick).
    Success,
    Policy,
    /// Writing records.
    Records,
}

#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Timings {
    pub physics_s: f64,
    pub render_s: f64,
    pub control_s: f64,
    #[serde(default)]
    pub success_s: f64,
    pub policy_s: f64,
    pub records_s: f64,
}

impl Timings {
    /// The total of one stage (the timer's guards add to it).
    pub fn slot(&mut self, s: Stage) -> &mut f64 {
        match s {
            Stage::Physics => &mut self.physics_s,
            Stage::Render => &mut self.render_s,
            Stage::Control => &mut self.control_s,
            Stage::Success => &mut self.success_s,
            Stage::Policy => &mut self.policy_s,
            Stage::Records => &mut self.records_s,
        }
    }
    pub fn add(&mut self, o: &Timings) {
        self.physics_s += o.physics_s;
        self.render_s += o.render_s;
        self.control_s += o.control_s;
        self.success_s += o.success_s;
        self.policy_s += o.policy_s;
        self.records_s += o.records_s;
    }
}

/// The partial score of `reached` of `of` stages as MV-Actor's Table 2 counts it: 0.5 per stage of a
/// two-stage task, 0.33, 0.66 and 1.0 for a three-stage one (k/n truncated to two decimals; all stages 1).
/// `tasks::Stages::score` is this; the tables use it without linking the tasks.
pub fn stage_score(reached: usize, of: usize) -> f64 {
    if of == 0 || reached >= of {
        return if of == 0 { 0.0 } else { 1.0 };
    }
    (100 * reached / of) as f64 / 100.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_config_without_the_half_turn_field_reads_as_the_freedom_it_ran_with() {
        let mut old = serde_json::to_value(ControlConfig::default()).unwrap();
        assert_eq!(
            old["half_turn_symmetric"], false,
            "a new run records that the commanded orientation must be reached"
        );
        old.as_object_mut().unwrap().remove("half_turn_symmetric");
        let read: ControlConfig = serde_json::from_value(old).unwrap();
        assert!(read.half_turn_symmetric);
        assert_ne!(
            read,
            ControlConfig::default(),
            "an old run is a different configuration from a new one"
        );
    }
}
