//! The two Pandas as the harness sees them: ids of joints, actuators, tool sites and finger geoms, resolved
//! by name from the naming convention of `mjcf/bimanual_panda.xml` (prefix `left_` / `right_`).

use anyhow::{Context, Result};
use contract::ArmState;
use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use scenes::{ModelInfo, ObjKind, SimState};

/// A parallel-jaw gripper looks the same after a half turn about its approach axis (tool z): the one
/// definition of that equivalence, used by IK (either orientation is a valid target) and by the experts
/// (which ask for the one nearer the arm's present orientation).
pub fn half_turn(rot: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    // rot · (0, 0, 0, 1): the product with the unit quaternion of a half turn about z, written out so that it
    // is exact (a permutation with signs; `from_axis_angle(z, π)` carries cos(π/2) ≈ 6e-17 as its w).
    let q = rot.quaternion();
    UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(-q.k, q.j, -q.i, q.w))
}

/// Of a gripper orientation and its half turn (the same parallel-jaw grasp), the one nearer `current`.
/// Asking for that one keeps IK on the arm's present branch instead of sending the wrist half a turn round,
/// which would wrench whatever the gripper holds.
pub fn nearest_half_turn(rot: &UnitQuaternion<f64>, current: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    let turned = half_turn(rot);
    if rot.angle_to(current) <= turned.angle_to(current) {
        *rot
    } else {
        turned
    }
}

/// Both arms start here: PerAct2's dual_panda initial joints as its scene stores them (10°, −50°, 70°, 45° in
/// single precision; read back from CoppeliaSim: alinjar1996/3d_flowmatch_actor@85c2b83
/// `tests/fixtures/source_arm_kinematics.json`; RLBench's `rlbench/robot_ttms/dual_panda.ttm`).
#[allow(clippy::approx_constant)]
pub const HOME_JOINTS: [f64; 7] = [
    0.0,
    0.1745329201221466,
    0.0,
    -0.8726646304130554,
    0.0,
    1.2217304706573486,
    0.7853981256484985,
];
/// Finger opening (per finger, metres) when the gripper is fully open; the gripper actuator's ctrl is the
/// commanded per-finger opening.
pub const FINGER_OPEN: f64 = 0.04;
/// "Open" as RLBench reports it: open amount above 95%.
pub const OPEN_FRACTION: f64 = 0.95;

#[derive(Clone, Debug)]
pub struct ArmIds {
    pub prefix: &'static str,
    pub qpos_adr: [usize; 7],
    pub dof_adr: [usize; 7],
    pub joint_range: [[f64; 2]; 7],
    pub actuators: [usize; 7],
    pub gripper_actuator: usize,
    pub finger_qpos_adr: [usize; 2],
    /// The finger joints' velocity addresses (the gripper phase ends once they have stopped).
    pub finger_dof_adr: [usize; 2],
    /// Geoms of each finger (the two sides of a grasp).
    pub finger_geoms: [Vec<usize>; 2],
    /// Every body of the arm (links, hand, fingers), for "touched by this arm" tests.
    pub bodies: Vec<usize>,
    /// RLBench's tool frame (`Panda_*Arm_tip`): action poses and proprioception are this site's.
    pub tip_site: usize,
    /// RLBench's attach volume between the fingers (a group-5 geom that never collides): what overlaps it
    /// is "held" (RLBench's `DetectedCondition` on `Panda_*_gripper_attachProxSensor`).
    pub attach_geom: usize,
    /// The hand body: what the rlbench grasp mode welds a held object to.
    pub hand_body: usize,
    /// The rlbench grasp mode's welds from this hand, one per registered graspable (`<prefix>grasp_<body>`,
    /// added at load by `Sim::load_with_graspables`); empty when the scene has none.
    pub grasp_welds: Vec<GraspWeld>,
}

/// An inactive weld from a hand to a graspable body, and the body's geoms (what must overlap the attach
/// volume for the weld to switch on).
#[derive(Clone, Debug)]
pub struct GraspWeld {
    pub eq: usize,
    pub body: usize,
    pub geoms: Vec<usize>,
}

impl ArmIds {
    fn resolve(m: &ModelInfo, prefix: &'static str) -> Result<ArmIds> {
        let mut qpos_adr = [0; 7];
        let mut dof_adr = [0; 7];
        let mut joint_range = [[0.0; 2]; 7];
        let mut actuators = [0; 7];
        for i in 0..7 {
            let j = m.id(ObjKind::Joint, &format!("{prefix}joint{}", i + 1))?;
            qpos_adr[i] = m.jnt_qposadr[j];
            dof_adr[i] = m.jnt_dofadr[j];
            joint_range[i] = m.jnt_range[j];
            actuators[i] = m.id(ObjKind::Actuator, &format!("{prefix}act{}", i + 1))?;
        }
        let mut finger_qpos_adr = [0; 2];
        let mut finger_dof_adr = [0; 2];
        let mut finger_geoms: [Vec<usize>; 2] = [Vec::new(), Vec::new()];
        for f in 0..2 {
            let j = m.id(ObjKind::Joint, &format!("{prefix}finger_joint{}", f + 1))?;
            finger_qpos_adr[f] = m.jnt_qposadr[j];
            finger_dof_adr[f] = m.jnt_dofadr[j];
            let body = m.jnt_bodyid[j];
            finger_geoms[f] = (0..m.ngeom)
                .filter(|&g| m.body_is_under(m.geom_bodyid[g], body))
                .collect();
        }
        let base = m
            .id(ObjKind::Body, &format!("{prefix}link0"))
            .or_else(|_| m.id(ObjKind::Body, &format!("{prefix}base")))?;
        let bodies = (0..m.nbody).filter(|&b| m.body_is_under(b, base)).collect();
        Ok(ArmIds {
            prefix,
            qpos_adr,
            dof_adr,
            joint_range,
            actuators,
            gripper_actuator: m.id(ObjKind::Actuator, &format!("{prefix}gripper"))?,
            finger_qpos_adr,
            finger_dof_adr,
            finger_geoms,
            bodies,
            tip_site: m.id(ObjKind::Site, &format!("{prefix}tip"))?,
            attach_geom: m.id(ObjKind::Geom, &format!("{prefix}attach"))?,
            hand_body: m.id(ObjKind::Body, &format!("{prefix}hand"))?,
            grasp_welds: m
                .names(ObjKind::Equality)
                .iter()
                .enumerate()
                .filter_map(|(eq, n)| {
                    n.strip_prefix(&format!("{prefix}grasp_"))
                        .map(|b| (eq, b.to_string()))
                })
                .map(|(eq, b)| {
                    let body = m.id(ObjKind::Body, &b)?;
                    Ok(GraspWeld {
                        eq,
                        body,
                        geoms: (0..m.ngeom)
                            .filter(|&g| m.body_is_under(m.geom_bodyid[g], body))
                            .collect(),
                    })
                })
                .collect::<Result<_>>()?,
        })
    }

    pub fn joints(&self, qpos: &[f64]) -> [f64; 7] {
        std::array::from_fn(|i| qpos[self.qpos_adr[i]])
    }

    /// Mean per-finger opening in metres.
    pub fn finger_opening(&self, qpos: &[f64]) -> f64 {
        0.5 * (qpos[self.finger_qpos_adr[0]] + qpos[self.finger_qpos_adr[1]])
    }

    pub fn gripper_is_open(&self, qpos: &[f64]) -> bool {
        self.finger_opening(qpos) > OPEN_FRACTION * FINGER_OPEN
    }

    pub fn tip_pos(&self, s: &SimState) -> Vector3<f64> {
        Vector3::from(s.site_xpos[self.tip_site])
    }

    pub fn tip_rot(&self, s: &SimState) -> Matrix3<f64> {
        Matrix3::from_row_slice(&s.site_xmat[self.tip_site])
    }

    pub fn tip_quat(&self, s: &SimState) -> UnitQuaternion<f64> {
        UnitQuaternion::from_matrix(&self.tip_rot(s))
    }
}

/// Both arms, indexed like `contract::Arm` (0 = left, 1 = right).
#[derive(Clone, Debug)]
pub struct Robot {
    pub arms: [ArmIds; 2],
}

impl Robot {
    pub fn from_model(m: &ModelInfo) -> Result<Robot> {
        Ok(Robot {
            arms: [
                ArmIds::resolve(m, "left_").context("resolving the left Panda in the scene")?,
                ArmIds::resolve(m, "right_").context("resolving the right Panda in the scene")?,
            ],
        })
    }

    /// Writes the home configuration (arms at HOME_JOINTS, fingers open) into `qpos` and `ctrl`.
    pub fn set_home(&self, qpos: &mut [f64], ctrl: &mut [f64]) {
        for arm in &self.arms {
            for i in 0..7 {
                qpos[arm.qpos_adr[i]] = HOME_JOINTS[i];
                ctrl[arm.actuators[i]] = HOME_JOINTS[i];
            }
            for &a in &arm.finger_qpos_adr {
                qpos[a] = FINGER_OPEN;
            }
            ctrl[arm.gripper_actuator] = FINGER_OPEN;
        }
    }
}

impl Robot {
    /// Both arms' tool pose and measured gripper state, [left, right], as a policy's proprioception.
    pub fn arm_states(&self, s: &SimState) -> [ArmState; 2] {
        std::array::from_fn(|i| {
            let arm = &self.arms[i];
            let q = arm.tip_quat(s);
            ArmState {
                position: arm.tip_pos(s).into(),
                quat_xyzw: [q.i, q.j, q.k, q.w],
                gripper_open: arm.gripper_is_open(&s.qpos),
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_half_turn_turns_the_fingers_round_and_keeps_the_approach() {
        let q = UnitQuaternion::from_euler_angles(0.3, -1.1, 2.0);
        let t = half_turn(&q);
        let (m, n) = (q.to_rotation_matrix(), t.to_rotation_matrix());
        assert!(
            (m * Vector3::z() - n * Vector3::z()).norm() < 1e-12,
            "same approach axis"
        );
        assert!(
            (m * Vector3::y() + n * Vector3::y()).norm() < 1e-12,
            "opening axis reversed"
        );
        assert!((q.angle_to(&t) - std::f64::consts::PI).abs() < 1e-9);
        assert!(half_turn(&t).angle_to(&q) < 1e-12, "two half turns are none");
        // The nearer of the pair to an orientation close to the turned one is the turned one.
        let near_t = t * UnitQuaternion::from_euler_angles(0.05, 0.0, 0.0);
        assert!(nearest_half_turn(&q, &near_t).angle_to(&t) < 1e-12);
        assert!(nearest_half_turn(&q, &q).angle_to(&q) < 1e-12);
    }
}
