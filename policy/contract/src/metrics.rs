//! The offline action metrics of 3DFA (`utils/trainers/utils.py` `compute_metrics`; the MV-Actor paper's
//! Table 3), per hand and keyframe, of a predicted keypose against a reference one, both as
//! `[x, y, z, qx, qy, qz, qw, open]`: pos_l2 = ‖p̂ − p‖₂ (m); pos_acc = share with pos_l2 < 0.01 m;
//! rot_l1 = min(‖q̂ − q‖₁, ‖q̂ + q‖₁) over the xyzw quaternion (sign-symmetric); rot_acc = share with
//! rot_l1 < 0.025; gripper = share with (ô ≥ 0.5) = (o ≥ 0.5). The predicted quaternion is normalised first
//! (the executor does the same). `harness offline-eval` and the learned policy's validation both use these.

use serde::Serialize;

/// Thresholds of 3DFA's `compute_metrics` (`pos_acc_001`, `rot_acc_0025`).
pub const POS_ACC_M: f64 = 0.01;
pub const ROT_ACC_L1: f64 = 0.025;

#[derive(Clone, Debug, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct Metrics {
    /// Keyframe rows scored (each counts both hands).
    pub rows: u64,
    /// Rows the policy returned no action for (an error or a stop); they count as misses with the
    /// policy's action taken as "stay where the arms are".
    pub failed: u64,
    pub pos_l2: f64,
    pub pos_acc: f64,
    pub rot_l1: f64,
    pub rot_acc: f64,
    pub gripper_acc: f64,
}

/// The sums the metrics are means of; `add` one hand at a time, `rows` and `failed` by the caller.
#[derive(Default, Clone, Debug)]
pub struct Sums {
    n: u64,
    pub rows: u64,
    pub failed: u64,
    pos_l2: f64,
    pos_ok: u64,
    rot_l1: f64,
    rot_ok: u64,
    grip_ok: u64,
}

impl Sums {
    /// One hand's prediction against its reference.
    pub fn add(&mut self, pred: &[f64; 8], gt: &[f32]) {
        let d: f64 = (0..3)
            .map(|i| (pred[i] - gt[i] as f64).powi(2))
            .sum::<f64>()
            .sqrt();
        let norm = (3..7).map(|i| pred[i] * pred[i]).sum::<f64>().sqrt().max(1e-12);
        let q: Vec<f64> = (3..7).map(|i| pred[i] / norm).collect();
        let minus: f64 = (0..4).map(|i| (q[i] - gt[3 + i] as f64).abs()).sum();
        let plus: f64 = (0..4).map(|i| (q[i] + gt[3 + i] as f64).abs()).sum();
        let r = minus.min(plus);
        self.n += 1;
        self.pos_l2 += d;
        self.pos_ok += (d < POS_ACC_M) as u64;
        self.rot_l1 += r;
        self.rot_ok += (r < ROT_ACC_L1) as u64;
        self.grip_ok += ((pred[7] >= 0.5) == (gt[7] >= 0.5)) as u64;
    }
    pub fn merge(&mut self, o: &Sums) {
        self.n += o.n;
        self.rows += o.rows;
        self.failed += o.failed;
        self.pos_l2 += o.pos_l2;
        self.pos_ok += o.pos_ok;
        self.rot_l1 += o.rot_l1;
        self.rot_ok += o.rot_ok;
        self.grip_ok += o.grip_ok;
    }
    pub fn metrics(&self) -> Metrics {
        let n = self.n.max(1) as f64;
        Metrics {
            rows: self.rows,
            failed: self.failed,
            pos_l2: self.pos_l2 / n,
            pos_acc: self.pos_ok as f64 / n,
            rot_l1: self.rot_l1 / n,
            rot_acc: self.rot_ok as f64 / n,
            gripper_acc: self.grip_ok as f64 / n,
        }
    }
}
