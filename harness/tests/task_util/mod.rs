//! Kept only for `depth.rs`, which calls `task_util::config`; the per-task helpers moved to
//! `tasks/tests/common` (a task on its scene with the robot's executor, no harness). Delete this module
//! once depth.rs makes its config with `RunConfig::new` itself.
#![allow(dead_code)]

use harness::records::RunConfig;

/// A run's configuration as `harness run` defaults it, with a fixed variation or none.
pub fn config(task: &str, policy: &str, variation: Option<u32>) -> RunConfig {
    let mut c = RunConfig::new(task, policy).unwrap();
    c.variation = variation;
    c
}
