//! Grip force: the right gripper closed (ctrl 0) on fixed blocks 2–6 cm wide (`mjcf/test/grip_blocks.xml`),
//! and the normal force each finger presses on the block with, as MuJoCo's mj_contactForce reports it for
//! the contacts between that finger's geoms and the block (`Sim::contact_forces`), averaged over the last
//! 0.2 s of the hold.

use crate::reach::{tool_orientation, RIGHT};
use anyhow::{bail, Context, Result};
use nalgebra::Vector3;
use robot::{ControlConfig, Robot};
use scenes::{Contact, ObjKind, Sim};
use std::path::Path;

/// The test scene, relative to the scenes directory.
pub const SCENE: &str = "test/grip_blocks.xml";
/// Blocks are the bodies whose names start with this.
pub const BLOCK_PREFIX: &str = "grip_block";
/// The forces are averaged over this last stretch of the hold.
const AVERAGE_S: f64 = 0.2;

#[derive(Clone, Debug)]
pub struct GripResult {
    pub block: String,
    pub width_mm: f64,
    /// Each finger joint's opening at the end (mm); width/2 minus this is how far the pad sank in.
    pub opening_mm: [f64; 2],
    /// Mean normal force of finger1 and finger2 on the block (N).
    pub finger_n: [f64; 2],
    /// Largest change of either finger's force over the averaging window (N): how steady the grip is.
    pub spread_n: f64,
    /// Contacts between the block and finger geoms other than the pads, at the end.
    pub non_pad_contacts: usize,
    /// Contacts that are not finger–block at all, at the end.
    pub other_contacts: usize,
}

/// The geom that touches `geom` in contact `c`, if `geom` is one of its two.
fn other_geom(c: &Contact, geom: usize) -> Option<usize> {
    match (c.geom1 == geom, c.geom2 == geom) {
        (true, _) => Some(c.geom2),
        (_, true) => Some(c.geom1),
        _ => None,
    }
}

pub fn measure(scene: &Path, seconds: f64) -> Result<Vec<GripResult>> {
    let mut sim = Sim::load(scene, None)?;
    let robot = Robot::from_model(&sim.model)?;
    let arm = &robot.arms[RIGHT];
    let m = sim.model.clone();
    let blocks: Vec<usize> = (0..m.nbody).filter(|&b| m.name(ObjKind::Body, b).starts_with(BLOCK_PREFIX)).collect();
    if blocks.is_empty() {
        bail!("{} has no bodies named {BLOCK_PREFIX}*", scene.display());
    }
    let steps = (seconds / m.timestep).round() as usize;
    let window = ((AVERAGE_S / m.timestep).round() as usize).min(steps);
    let mut out = Vec::new();
    for body in blocks {
        let name = m.name(ObjKind::Body, body).to_string();
        let geom = (0..m.ngeom).find(|&g| m.geom_bodyid[g] == body).with_context(|| format!("block {name} has no geom"))?;
        sim.reset()?;
        crate::home(&mut sim, &robot)?;
        let state = sim.state()?;
        let centre = Vector3::from(state.xpos[body]);
        // Pointing down, the fingers opening along world y: the pads face the block's ±y sides.
        let rot = tool_orientation(-Vector3::z(), Vector3::y());
        let sol = robot::solve_arm_ik(&sim, &robot, RIGHT, &state.qpos, centre, &rot, &ControlConfig::default())?
            .with_context(|| format!("no IK solution puts the right tcp on {name}"))?;
        let mut q = state.qpos.clone();
        let mut u = sim.ctrl()?;
        for j in 0..7 {
            q[arm.qpos_adr[j]] = sol[j];
            u[arm.actuators[j]] = sol[j];
        }
        u[arm.gripper_actuator] = 0.0;
        sim.set_qpos(&q)?;
        sim.set_ctrl(&u)?;
        sim.forward()?;
        let mut samples: Vec<[f64; 2]> = Vec::new();
        let mut done = 0;
        while done < steps {
            let n = 10.min(steps - done);
            sim.step(n)?;
            done += n;
            if done + window >= steps {
                let mut f = [0.0; 2];
                for (c, force) in sim.contact_forces()? {
                    let Some(other) = other_geom(&c, geom) else { continue };
                    for (k, geoms) in arm.finger_geoms.iter().enumerate() {
                        if geoms.contains(&other) {
                            f[k] += force[0];
                        }
                    }
                }
                samples.push(f);
            }
        }
        let mean = |k: usize| samples.iter().map(|s| s[k]).sum::<f64>() / samples.len() as f64;
        let spread = |k: usize| samples.iter().map(|s| s[k]).fold(f64::NEG_INFINITY, f64::max) - samples.iter().map(|s| s[k]).fold(f64::INFINITY, f64::min);
        let end = sim.state()?;
        let finger_block = |c: &Contact| other_geom(c, geom).filter(|other| arm.finger_geoms.iter().any(|g| g.contains(other)));
        let non_pad_contacts = end.contacts.iter().filter_map(finger_block).filter(|&g| !m.name(ObjKind::Geom, g).ends_with("_pad")).count();
        let other_contacts = end.contacts.iter().filter(|c| finger_block(c).is_none()).count();
        out.push(GripResult {
            block: name,
            width_mm: 2.0 * m.geom_size[geom][1] * 1e3,
            opening_mm: arm.finger_qpos_adr.map(|a| end.qpos[a] * 1e3),
            finger_n: [mean(0), mean(1)],
            spread_n: spread(0).max(spread(1)),
            non_pad_contacts,
            other_contacts,
        });
    }
    Ok(out)
}
