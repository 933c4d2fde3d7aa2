//! Grip force: the right gripper closed (ctrl 0) on fixed blocks 2–6 cm wide (`mjcf/test/grip_blocks.xml`),
//! and the normal force each finger presses on the block with, as MuJoCo's mj_contactForce reports it for
//! the contacts between that finger's geoms and the block (`Sim::contact_forces`), averaged over the last
//! 0.2 s of the hold.
//!
//! The hand is put over the block in one of two ways (`Centring`). RLBench's tip frame `<p>_tip` is not
//! centred between the fingers: the pads' midpoint lies 2.0 mm along the tip's y (the opening axis) from it
//! (the tip's 1.4 mm x and y offsets on joint 7's frame, turned by the hand's 45°). With the tip on the
//! block's
//! centre, as a policy would put it, finger1 meets the block 2 mm early; closing, it pushes the hand until
//! the
//! pads are centred, and the arm's position servos, deflected by those 2 mm, push back through finger1: the
//! fingers share the tendon's force unequally, finger1 − finger2 = the arm's push (stiffer, so larger, nearer
//! the arm's base). With the pads centred on the block the two fingers press equally. Either way the two
//! forces add up to the tendon servo's, min(kp × opening, 100 N).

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

/// Where the hand is put relative to the block (see the module's text).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Centring {
    /// RLBench's tip frame on the block's centre.
    Tip,
    /// The pads' midpoint on the block's centre (the tip moved 2 mm along its −y).
    Pads,
}

impl Centring {
    pub fn name(self) -> &'static str {
        match self {
            Centring::Tip => "tip",
            Centring::Pads => "pads",
        }
    }
}

#[derive(Clone, Debug)]
pub struct GripResult {
    pub block: String,
    pub width_mm: f64,
    /// Each finger joint's opening at the end (mm); width/2 minus this is how far the pad sank in.
    pub opening_mm: [f64; 2],
    /// Mean normal force of finger1 and finger2 on the block (N).
    pub finger_n: [f64; 2],
    /// The gripper tendon's force at the end (N): kp × the commanded error, within the 100 N force range.
    pub tendon_n: f64,
    /// The pads' midpoint off the block's centre along the opening axis (the tip's y), mm: as placed, and at
    /// the end of the hold (after the arm gave way to the first finger's push).
    pub pads_off_centre_mm: [f64; 2],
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

/// The gripper servo's stiffness and force range on the tendon (`<default class="gripper">` of the robot
/// scene).
pub const GRIPPER_KP: f64 = 10000.0;
pub const GRIPPER_FORCE_LIMIT: f64 = 100.0;

/// The pads' midpoint (that of the two finger bodies: the pads sit symmetrically on them) relative to the
/// arm's tip, in the tip frame, in `state`.
fn pad_offset(state: &scenes::SimState, arm: &robot::ArmIds, fingers: [usize; 2]) -> Vector3<f64> {
    let mid = (Vector3::from(state.xpos[fingers[0]]) + Vector3::from(state.xpos[fingers[1]])) / 2.0;
    arm.tip_rot(state).transpose() * (mid - arm.tip_pos(state))
}

pub fn measure(scene: &Path, seconds: f64, centring: Centring) -> Result<Vec<GripResult>> {
    let mut sim = Sim::load(scene, None)?;
    let robot = Robot::from_model(&sim.model)?;
    let arm = &robot.arms[RIGHT];
    let m = sim.model.clone();
    let blocks: Vec<usize> = (0..m.nbody)
        .filter(|&b| m.name(ObjKind::Body, b).starts_with(BLOCK_PREFIX))
        .collect();
    if blocks.is_empty() {
        bail!("{} has no bodies named {BLOCK_PREFIX}*", scene.display());
    }
    let steps = (seconds / m.timestep).round() as usize;
    let window = ((AVERAGE_S / m.timestep).round() as usize).min(steps);
    let fingers = [
        m.id(ObjKind::Body, &format!("{}finger1", arm.prefix))?,
        m.id(ObjKind::Body, &format!("{}finger2", arm.prefix))?,
    ];
    let mut out = Vec::new();
    for body in blocks {
        let name = m.name(ObjKind::Body, body).to_string();
        let geom = (0..m.ngeom)
            .find(|&g| m.geom_bodyid[g] == body)
            .with_context(|| format!("block {name} has no geom"))?;
        sim.reset()?;
        crate::home(&mut sim, &robot)?;
        let state = sim.state()?;
        let centre = Vector3::from(state.xpos[body]);
        // Pointing down, the fingers opening along world y: the pads face the block's ±y sides.
        let rot = tool_orientation(-Vector3::z(), Vector3::y());
        let target = match centring {
            Centring::Tip => centre,
            // Only the offset along the opening axis is taken out; the pads stay 7 mm behind the tip in z.
            Centring::Pads => centre - rot * Vector3::new(0.0, pad_offset(&state, arm, fingers).y, 0.0),
        };
        let sol = robot::solve_arm_ik(
            &sim,
            &robot,
            RIGHT,
            &state.qpos,
            target,
            &rot,
            &ControlConfig::default(),
        )?
        .with_context(|| format!("no IK solution puts the right tip at {target:?} ({name})"))?;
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
        let off_centre = |s: &scenes::SimState| {
            let mid = (Vector3::from(s.xpos[fingers[0]]) + Vector3::from(s.xpos[fingers[1]])) / 2.0;
            arm.tip_rot(s).column(1).dot(&(mid - centre)) * 1e3
        };
        let placed = off_centre(&sim.state()?);
        let mut samples: Vec<[f64; 2]> = Vec::new();
        let mut done = 0;
        while done < steps {
            let n = 10.min(steps - done);
            sim.step(n)?;
            done += n;
            if done + window >= steps {
                let mut f = [0.0; 2];
                for (c, force) in sim.contact_forces()? {
                    let Some(other) = other_geom(&c, geom) else {
                        continue;
                    };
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
        let spread = |k: usize| {
            samples.iter().map(|s| s[k]).fold(f64::NEG_INFINITY, f64::max)
                - samples.iter().map(|s| s[k]).fold(f64::INFINITY, f64::min)
        };
        let end = sim.state()?;
        let finger_block = |c: &Contact| {
            other_geom(c, geom).filter(|other| arm.finger_geoms.iter().any(|g| g.contains(other)))
        };
        let non_pad_contacts = end
            .contacts
            .iter()
            .filter_map(finger_block)
            .filter(|&g| !m.name(ObjKind::Geom, g).ends_with("_pad"))
            .count();
        let other_contacts = end.contacts.iter().filter(|c| finger_block(c).is_none()).count();
        let opening = arm.finger_qpos_adr.map(|a| end.qpos[a]);
        out.push(GripResult {
            block: name,
            width_mm: 2.0 * m.geom_size[geom][1] * 1e3,
            opening_mm: opening.map(|o| o * 1e3),
            finger_n: [mean(0), mean(1)],
            tendon_n: (GRIPPER_KP * (opening[0] + opening[1]) / 2.0).min(GRIPPER_FORCE_LIMIT),
            pads_off_centre_mm: [placed, off_centre(&end)],
            spread_n: spread(0).max(spread(1)),
            non_pad_contacts,
            other_contacts,
        });
    }
    Ok(out)
}
