//! Inverse kinematics of both arms at once: damped least squares on MuJoCo's site Jacobians (one forward-
//! kinematics crossing per iteration serves both arms), solved in Rust with nalgebra, from a fixed list of
//! starts so that it stays deterministic.

use crate::arms::ArmIds;
use crate::arms::{half_turn, Robot, HOME_JOINTS};
use anyhow::Result;
use nalgebra::{Matrix3, SMatrix, SVector, UnitQuaternion, Vector3};
use scenes::Sim;
use types::ControlConfig;

type Jac = SMatrix<f64, 6, 7>;

/// Rotation error as an axis-angle vector (world frame) that takes `current` to `target`.
fn rot_error(target: &Matrix3<f64>, current: &Matrix3<f64>) -> Vector3<f64> {
    let r = nalgebra::Rotation3::from_matrix_unchecked(target * current.transpose());
    r.scaled_axis()
}

fn arm_jacobian(k: &scenes::SiteKinematics, arm: &ArmIds, nv: usize) -> Jac {
    let mut j = Jac::zeros();
    for (c, &dof) in arm.dof_adr.iter().enumerate() {
        for r in 0..3 {
            j[(r, c)] = k.jacp[r * nv + dof];
            j[(r + 3, c)] = k.jacr[r * nv + dof];
        }
    }
    j
}

/// Validated target of one arm. By default only `rot` itself counts (RLBench's planner reaches the commanded
/// orientation). With `ControlConfig::half_turn_symmetric` a parallel-jaw gripper's look-alike after a half
/// turn about its approach axis, `rot · Rz(π)`, is an equally good target: IK tries both, and reaching
/// either counts.
#[derive(Clone)]
pub(crate) struct Target {
    pub pos: Vector3<f64>,
    pub rot: Matrix3<f64>,
    /// `rot` half-turned about the approach axis (`arms::half_turn`), when that counts too.
    pub flipped: Option<Matrix3<f64>>,
}

impl Target {
    /// `half_turn_symmetric`: the half turn of `q` counts as reached too.
    pub fn new(pos: Vector3<f64>, q: &UnitQuaternion<f64>, half_turn_symmetric: bool) -> Target {
        let flipped = half_turn_symmetric.then(|| *half_turn(q).to_rotation_matrix().matrix());
        Target {
            pos,
            rot: *q.to_rotation_matrix().matrix(),
            flipped,
        }
    }
    /// Rotation error to the commanded orientation, or to the nearer of the two equivalent ones when the
    /// half turn counts.
    pub fn rot_err(&self, current: &Matrix3<f64>) -> f64 {
        let direct = rot_error(&self.rot, current).norm();
        self.flipped
            .map_or(direct, |f| direct.min(rot_error(&f, current).norm()))
    }
}

/// One arm's IK for a world target of its tcp (`arm` indexes `Robot::arms`: 0 = left, 1 = right), from `qpos`
/// and then the executor's fixed starts: the executor's own solver and acceptance, for tools such as the
/// reachability scan (`cargo run -p calibrate -- reach`). `rot`'s half turn counts only with
/// `cfg.half_turn_symmetric`.
pub fn solve_arm_ik(
    sim: &Sim,
    robot: &Robot,
    arm: usize,
    qpos: &[f64],
    pos: Vector3<f64>,
    rot: &UnitQuaternion<f64>,
    cfg: &ControlConfig,
) -> Result<Option<[f64; 7]>> {
    Ok(solve_ik(
        sim,
        robot,
        qpos,
        &[(arm, Target::new(pos, rot, cfg.half_turn_symmetric))],
        cfg,
    )?
    .pop()
    .flatten())
}

/// Solves IK for the given arms together (one FK crossing per iteration serves both). Returns per arm the
/// joint solution, or None when no solution within tolerance was found from any start.
pub(crate) fn solve_ik(
    sim: &Sim,
    robot: &Robot,
    qpos: &[f64],
    targets: &[(usize, Target)],
    cfg: &ControlConfig,
) -> Result<Vec<Option<[f64; 7]>>> {
    let nv = sim.model.nv;
    let sites: Vec<usize> = targets.iter().map(|(a, _)| robot.arms[*a].tip_site).collect();
    let mut result: Vec<Option<[f64; 7]>> = vec![None; targets.len()];
    // Starts: the current configuration, home, then home with the shoulder, elbow and wrist swung (a fixed
    // list, so IK stays deterministic).
    let home = HOME_JOINTS;
    let offsets: [[f64; 7]; 7] = [
        [0.0; 7],
        [0.7, 0.0, 0.0, -0.4, 0.0, 0.4, 0.0],
        [-0.7, 0.0, 0.0, -0.4, 0.0, 0.4, 0.0],
        [0.0, 0.4, 0.0, 0.5, 0.0, 0.3, 1.5],
        [0.0, 0.4, 0.0, 0.5, 0.0, 0.3, -1.5],
        [1.2, -0.3, -0.8, -0.8, 0.8, 0.6, 0.0],
        [-1.2, -0.3, 0.8, -0.8, -0.8, 0.6, 0.0],
    ];
    let starts: Vec<[f64; 7]> = std::iter::once([f64::NAN; 7])
        .chain(offsets.iter().map(|o| std::array::from_fn(|i| home[i] + o[i])))
        .collect();
    // Each start with the target as given, then (when that counts) half-turned about the approach axis.
    let flips: &[bool] = if cfg.half_turn_symmetric {
        &[false, true]
    } else {
        &[false]
    };
    let attempts = starts.iter().flat_map(|s| flips.iter().map(move |&f| (*s, f)));
    for (start, flip) in attempts {
        let pending: Vec<usize> = (0..targets.len()).filter(|&i| result[i].is_none()).collect();
        if pending.is_empty() {
            break;
        }
        let mut q = qpos.to_vec();
        if !start[0].is_nan() {
            for &i in &pending {
                let arm = &robot.arms[targets[i].0];
                for j in 0..7 {
                    q[arm.qpos_adr[j]] = start[j];
                }
            }
        }
        let mut done = vec![false; targets.len()];
        for _iter in 0..100 {
            let kin = sim.site_kinematics(&q, &sites)?;
            let mut all_done = true;
            for &i in &pending {
                if done[i] {
                    continue;
                }
                let (a, t) = &targets[i];
                let arm = &robot.arms[*a];
                let ep = t.pos - kin[i].pos;
                let er = rot_error(
                    &if flip { t.flipped.unwrap_or(t.rot) } else { t.rot },
                    &kin[i].rot,
                );
                if ep.norm() < 2e-4 && er.norm() < 2e-3 {
                    done[i] = true;
                    continue;
                }
                all_done = false;
                let j = arm_jacobian(&kin[i], arm, nv);
                let mut e = SVector::<f64, 6>::zeros();
                e.fixed_rows_mut::<3>(0).copy_from(&ep);
                e.fixed_rows_mut::<3>(3).copy_from(&er);
                let lambda2 = 1e-4;
                let jjt = j * j.transpose() + SMatrix::<f64, 6, 6>::identity() * lambda2;
                let Some(inv) = jjt.try_inverse() else { break };
                let jpinv = j.transpose() * inv;
                let mut dq = jpinv * e;
                // Null-space pull toward home keeps the elbow and wrist away from their limits.
                let qa: SVector<f64, 7> = SVector::from(arm.joints(&q));
                let pull = (SVector::from(home) - qa) * 0.05;
                dq += (SMatrix::<f64, 7, 7>::identity() - jpinv * j) * pull;
                let n = dq.norm();
                if n > 0.5 {
                    dq *= 0.5 / n;
                }
                for k in 0..7 {
                    let [lo, hi] = arm.joint_range[k];
                    let adr = arm.qpos_adr[k];
                    q[adr] = (q[adr] + dq[k]).clamp(lo + 1e-3, hi - 1e-3);
                }
            }
            if all_done {
                break;
            }
        }
        // Accept what is within the reach tolerance (joint limits can stop DLS short of its inner tolerance).
        let kin = sim.site_kinematics(&q, &sites)?;
        for &i in &pending {
            let (a, t) = &targets[i];
            let ok = (t.pos - kin[i].pos).norm() < cfg.reach_tol_m * 0.5
                && t.rot_err(&kin[i].rot) < cfg.reach_tol_rad * 0.5;
            if ok {
                result[i] = Some(robot.arms[*a].joints(&q));
            }
        }
    }
    Ok(result)
}
