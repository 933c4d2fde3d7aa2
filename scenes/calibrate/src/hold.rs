//! The physics at rest: a scene loaded, both arms put at home (ctrl = home, grippers open) and held, with the
//! largest joint deviation from home over every step, the contacts at the end, how far the task objects
//! still move, and the wall time of one mj_step at rest.

use anyhow::Result;
use robot::{Robot, FINGER_OPEN, HOME_JOINTS};
use scenes::Sim;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// MuJoCo's mjJNT_FREE.
const FREE_JOINT: i64 = 0;
/// Steps per timing run, and runs (the median is reported: the machine may be shared).
const TIMING_STEPS: usize = 500;
const TIMING_RUNS: usize = 5;

#[derive(Clone, Debug)]
pub struct HoldResult {
    pub scene: String,
    pub nq: usize,
    pub nv: usize,
    pub nu: usize,
    /// Largest |q − home| of any arm joint at any step (rad).
    pub max_joint_dev: f64,
    /// Largest |finger − open| at any step (m).
    pub max_finger_dev: f64,
    /// Contacts at the end, as "geom–geom" with their count.
    pub contacts: BTreeMap<String, usize>,
    /// Deepest penetration at the end (mm, ≥ 0).
    pub deepest_mm: f64,
    /// Largest displacement of a free body over the second half of the hold (mm).
    pub object_drift_mm: f64,
    /// Median wall time per mj_step at rest (µs), after the hold.
    pub us_per_step: f64,
}

/// The scene files in the scenes directory (not its test/ subdirectory), sorted.
pub fn all_scenes() -> Result<Vec<PathBuf>> {
    let dir = scenes::scene_path("");
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "xml"))
        .collect();
    v.sort();
    Ok(v)
}

pub fn hold(scene: &Path, seconds: f64) -> Result<HoldResult> {
    let mut sim = Sim::load(scene, None)?;
    let robot = Robot::from_model(&sim.model)?;
    crate::home(&mut sim, &robot)?;
    let m = sim.model.clone();
    let free_adr: Vec<usize> = (0..m.jnt_type.len())
        .filter(|&j| m.jnt_type[j] == FREE_JOINT)
        .map(|j| m.jnt_qposadr[j])
        .collect();
    let steps = (seconds / m.timestep).round() as usize;
    let (mut max_joint_dev, mut max_finger_dev) = (0.0f64, 0.0f64);
    let mut halfway: Option<Vec<f64>> = None;
    for i in 0..steps {
        sim.step(1)?;
        let q = sim.qpos()?;
        for arm in &robot.arms {
            for (j, home) in arm.joints(&q).iter().zip(HOME_JOINTS) {
                max_joint_dev = max_joint_dev.max((j - home).abs());
            }
            for &a in &arm.finger_qpos_adr {
                max_finger_dev = max_finger_dev.max((q[a] - FINGER_OPEN).abs());
            }
        }
        if i + 1 == steps / 2 {
            halfway = Some(q);
        }
    }
    let end = sim.state()?;
    let object_drift_mm = halfway.map_or(0.0, |h| {
        free_adr
            .iter()
            .map(|&a| ((0..3).map(|k| (end.qpos[a + k] - h[a + k]).powi(2)).sum::<f64>()).sqrt() * 1e3)
            .fold(0.0, f64::max)
    });
    let mut contacts = BTreeMap::new();
    for c in &end.contacts {
        *contacts
            .entry(format!(
                "{}–{}",
                crate::geom_label(&sim, c.geom1),
                crate::geom_label(&sim, c.geom2)
            ))
            .or_insert(0) += 1;
    }
    let deepest_mm = end.contacts.iter().map(|c| -c.dist * 1e3).fold(0.0, f64::max);
    let mut times: Vec<f64> = (0..TIMING_RUNS)
        .map(|_| -> Result<f64> {
            let t = Instant::now();
            sim.step(TIMING_STEPS)?;
            Ok(t.elapsed().as_secs_f64() * 1e6 / TIMING_STEPS as f64)
        })
        .collect::<Result<_>>()?;
    times.sort_by(f64::total_cmp);
    Ok(HoldResult {
        scene: scene.file_name().map_or_else(
            || scene.display().to_string(),
            |f| f.to_string_lossy().into_owned(),
        ),
        nq: m.nq,
        nv: m.nv,
        nu: m.nu,
        max_joint_dev,
        max_finger_dev,
        contacts,
        deepest_mm,
        object_drift_mm,
        us_per_step: times[TIMING_RUNS / 2],
    })
}
