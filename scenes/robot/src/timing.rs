//! Wall-clock accounting per stage of an episode, for the per-episode record and the benchmark.

use serde::{Deserialize, Serialize};
use std::time::Instant;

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
    fn slot(&mut self, s: Stage) -> &mut f64 {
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

#[derive(Default)]
pub struct Timer {
    pub totals: Timings,
}

/// Adds the time from its creation to its drop to one stage.
pub struct Guard<'a> {
    timer: &'a mut Timer,
    stage: Stage,
    t0: Instant,
}

impl Timer {
    pub fn start(&mut self, stage: Stage) -> Guard<'_> {
        Guard { timer: self, stage, t0: Instant::now() }
    }
}

impl Drop for Guard<'_> {
    fn drop(&mut self) {
        *self.timer.totals.slot(self.stage) += self.t0.elapsed().as_secs_f64();
    }
}
