//! The benchmark's denominator: an episode's mj_step chunks and render calls issued bare from Python, with
//! no harness logic in between (`harness bench` divides its episode time by this). Not on any run's path.

use crate::sim::{py_err, Sim};
use anyhow::Result;
use pyo3::prelude::*;
use pyo3::types::PyModule;
use std::sync::OnceLock;

static BARE_SRC: &str = include_str!("bare_replay.py");

/// What an episode did to the physics: its initial state, then per control tick the control vector written
/// and the number of mj_steps taken with it.
#[derive(Default, Clone, Debug)]
pub struct StepLog {
    pub qpos: Vec<f64>,
    pub qvel: Vec<f64>,
    pub chunks: Vec<usize>,
    pub ctrls: Vec<f64>,
}

/// Replays `log` on `sim` and renders `cameras` `render_calls` times, straight from Python. Returns (physics
/// seconds, render seconds).
pub fn bare_replay(
    sim: &mut Sim,
    log: &StepLog,
    render_calls: usize,
    cameras: &[usize],
) -> Result<(f64, f64)> {
    static MODULE: OnceLock<Py<PyModule>> = OnceLock::new();
    Python::attach(|py| -> PyResult<(f64, f64)> {
        let m = match MODULE.get() {
            Some(m) => m.bind(py).clone(),
            None => {
                let m = PyModule::from_code(
                    py,
                    &std::ffi::CString::new(BARE_SRC).unwrap(),
                    c"bare_replay.py",
                    c"harness_bare_replay",
                )?;
                let _ = MODULE.set(m.clone().unbind());
                m
            }
        };
        m.getattr("bare_replay")?
            .call1((
                sim.obj.bind(py),
                log.qpos.clone(),
                log.qvel.clone(),
                log.ctrls.clone(),
                log.chunks.clone(),
                render_calls,
                cameras.to_vec(),
            ))?
            .extract()
    })
    .map_err(py_err)
}
