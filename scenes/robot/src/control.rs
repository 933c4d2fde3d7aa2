//! Keypose control: PerAct2's move-arm-then-gripper mode. Inverse kinematics (damped least squares on
//! MuJoCo's site Jacobians, solved in Rust with nalgebra), a smooth joint-space path for both arms together,
//! the 3DFA re-send protocol (up to 2 tries until the tip is within 5 mm), then the grippers.

use crate::arms::{Robot, FINGER_OPEN};
use crate::ik::{solve_ik, Target};
use crate::timing::{Stage, Timer};
use anyhow::Result;
use contract::{Action, Arm, ArmKeypose};
use nalgebra::{UnitQuaternion, Vector3};
use scenes::{Sim, SimState};
// The controller's data types (its configuration, a keypose's outcome) live in `types`, below the
// simulator, so the run records can hold them without linking it.
pub use types::{ControlConfig, GraspMode, KeyposeOutcome};

/// Checks a policy's keypose: finite numbers, a usable quaternion (normalised when off by more than 1e-3),
/// inside the workspace.
fn validate(
    kp: &ArmKeypose,
    cfg: &ControlConfig,
    notes: &mut Vec<String>,
    arm: Arm,
) -> Result<Target, String> {
    if kp
        .position
        .iter()
        .chain(kp.quat_xyzw.iter())
        .any(|v| !v.is_finite())
    {
        return Err(format!("non-finite target {:?} {:?}", kp.position, kp.quat_xyzw));
    }
    let [x, y, z, w] = kp.quat_xyzw;
    let norm = (x * x + y * y + z * z + w * w).sqrt();
    if norm < 1e-6 {
        return Err("zero quaternion".into());
    }
    if (norm - 1.0).abs() > 1e-3 {
        notes.push(format!("{}: quaternion norm {norm:.4} normalised", arm.name()));
    }
    let p = kp.position;
    for i in 0..3 {
        if p[i] < cfg.workspace_min[i] || p[i] > cfg.workspace_max[i] {
            return Err(format!(
                "target {:?} outside the workspace {:?}..{:?}",
                p, cfg.workspace_min, cfg.workspace_max
            ));
        }
    }
    let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
    Ok(Target::new(Vector3::from(p), &q, cfg.half_turn_symmetric))
}

/// Ticks the commanded fingers must stay below `finger_stop_m_s` for the gripper phase to end early.
const STOPPED_TICKS: usize = 2;

/// Minimum-jerk time scaling.
fn min_jerk(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
}

/// Sees every control tick (the control vector written, then the number of physics steps taken with it).
/// Only instrumentation installs one (the benchmark replays the same calls bare); a run has none.
pub trait TickObserver: Send {
    fn on_tick(&mut self, ctrl: &[f64], steps: usize);
    /// After the tick's physics steps, with the simulation (to read or render the state the tick left).
    fn after_tick(&mut self, _sim: &mut Sim) -> Result<()> {
        Ok(())
    }
}

/// Drives the two arms. Owns the commanded control vector, so gripper and joint targets persist across
/// keyposes.
pub struct Executor {
    pub robot: Robot,
    pub cfg: ControlConfig,
    ctrl: Vec<f64>,
    observer: Option<Box<dyn TickObserver>>,
}

impl Executor {
    pub fn new(robot: Robot, cfg: ControlConfig) -> Executor {
        Executor {
            robot,
            cfg,
            ctrl: Vec::new(),
            observer: None,
        }
    }

    /// Installs (or with None removes) the tick observer.
    pub fn set_observer(&mut self, observer: Option<Box<dyn TickObserver>>) {
        self.observer = observer;
    }

    /// Puts both arms at home (qpos and ctrl) after the simulation was reset.
    pub fn home(&mut self, sim: &mut Sim) -> Result<()> {
        let mut q = sim.qpos()?;
        let mut u = sim.ctrl()?;
        self.robot.set_home(&mut q, &mut u);
        sim.set_qpos(&q)?;
        sim.set_ctrl(&u)?;
        sim.forward()?;
        self.ctrl = u;
        Ok(())
    }

    fn tick(&mut self, sim: &mut Sim, timer: &mut Timer) -> Result<()> {
        let _t = timer.start(Stage::Physics);
        if let Some(o) = &mut self.observer {
            o.on_tick(&self.ctrl, self.cfg.tick_steps);
        }
        sim.set_ctrl_and_step(&self.ctrl, self.cfg.tick_steps)?;
        if let Some(o) = &mut self.observer {
            o.after_tick(sim)?;
        }
        Ok(())
    }

    /// One tick, then the success condition on the state it left.
    fn tick_and_check(
        &mut self,
        sim: &mut Sim,
        timer: &mut Timer,
        success: &mut dyn FnMut(&SimState) -> bool,
    ) -> Result<bool> {
        self.tick(sim, timer)?;
        let _t = timer.start(Stage::Success);
        Ok(success(&sim.state()?))
    }

    fn ticks(&self, seconds: f64, sim: &Sim) -> usize {
        (seconds / (sim.model.timestep * self.cfg.tick_steps as f64))
            .ceil()
            .max(1.0) as usize
    }

    /// `action` with each arm's orientation replaced by the one of it and its half turn about the approach
    /// axis (the same parallel-jaw grasp) that the executor's IK reaches from the present joints: the one
    /// nearer the arm's present orientation when the IK reaches that, else the other when the IK reaches
    /// it; the nearer one when it reaches neither. An arm with an invalid target is left as it is. For the
    /// task experts (their keypose in the observation); a policy's action is executed as commanded.
    pub fn reachable_half_turns(&self, sim: &Sim, action: &Action) -> Result<Action> {
        let exact = ControlConfig {
            half_turn_symmetric: false,
            ..self.cfg.clone()
        };
        let state = sim.state()?;
        let q = sim.qpos()?;
        let quat = |kp: &ArmKeypose| {
            let [x, y, z, w] = kp.quat_xyzw;
            UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z))
        };
        let with = |kp: &ArmKeypose, r: &UnitQuaternion<f64>| ArmKeypose {
            quat_xyzw: [r.i, r.j, r.k, r.w],
            ..*kp
        };
        // Per arm: (index, the nearer orientation, the other one), for the valid targets.
        let mut arms: Vec<(usize, ArmKeypose, ArmKeypose)> = Vec::new();
        let mut notes = Vec::new();
        for arm in Arm::BOTH {
            let kp = action.arm(arm);
            if validate(kp, &exact, &mut notes, arm).is_err() {
                continue;
            }
            let r = quat(kp);
            let near = crate::arms::nearest_half_turn(&r, &self.robot.arms[arm.index()].tip_quat(&state));
            let far = crate::arms::half_turn(&near);
            arms.push((arm.index(), with(kp, &near), with(kp, &far)));
        }
        let mut out = *action;
        let solve = |kps: &[(usize, ArmKeypose)]| -> Result<Vec<Option<[f64; 7]>>> {
            let mut notes = Vec::new();
            let targets: Vec<(usize, Target)> = kps
                .iter()
                .map(|(a, kp)| {
                    (
                        *a,
                        validate(kp, &exact, &mut notes, Arm::BOTH[*a]).expect("validated above"),
                    )
                })
                .collect();
            solve_ik(sim, &self.robot, &q, &targets, &exact)
        };
        let near: Vec<(usize, ArmKeypose)> = arms.iter().map(|(a, n, _)| (*a, *n)).collect();
        let mut missing: Vec<(usize, ArmKeypose)> = Vec::new();
        for ((a, kp), sol) in near.iter().zip(solve(&near)?) {
            *out.arm_mut(Arm::BOTH[*a]) = *kp;
            if sol.is_none() {
                missing.push(
                    *arms
                        .iter()
                        .find(|(b, ..)| b == a)
                        .map(|(_, _, f)| f)
                        .map(|f| (*a, *f))
                        .as_ref()
                        .expect("the arm is listed"),
                );
            }
        }
        if !missing.is_empty() {
            for ((a, kp), sol) in missing.iter().zip(solve(&missing)?) {
                if sol.is_some() {
                    *out.arm_mut(Arm::BOTH[*a]) = *kp;
                }
            }
        }
        Ok(out)
    }

    /// Executes one bimanual keypose. `success` is evaluated at every control tick of the arm motion and
    /// after
    /// the gripper phase; once it holds, the keypose stops there (RLBench stops the arms at the first
    /// success, and the episode ends).
    pub fn execute(
        &mut self,
        sim: &mut Sim,
        action: &Action,
        success: &mut dyn FnMut(&SimState) -> bool,
        timer: &mut Timer,
    ) -> Result<KeyposeOutcome> {
        let mut out = KeyposeOutcome {
            tries: 0,
            reached: [false; 2],
            pos_err: [f64::NAN; 2],
            rejected: [None, None],
            notes: Vec::new(),
            success: false,
            grasp_events: Vec::new(),
        };
        let mut targets: Vec<(usize, Target)> = Vec::new();
        for arm in Arm::BOTH {
            match validate(action.arm(arm), &self.cfg, &mut out.notes, arm) {
                Ok(t) => targets.push((arm.index(), t)),
                Err(e) => out.rejected[arm.index()] = Some(e),
            }
        }
        for attempt in 0..self.cfg.max_tries {
            let pending: Vec<usize> = (0..targets.len())
                .filter(|&i| !out.reached[targets[i].0])
                .collect();
            if pending.is_empty() {
                break;
            }
            out.tries = attempt + 1;
            let q = sim.qpos()?;
            let sol = {
                let _t = timer.start(Stage::Control);
                let sub: Vec<(usize, Target)> = pending.iter().map(|&i| targets[i].clone()).collect();
                solve_ik(sim, &self.robot, &q, &sub, &self.cfg)?
            };
            let mut goal = self.ctrl.clone();
            let mut moved = false;
            for (k, &i) in pending.iter().enumerate() {
                let a = targets[i].0;
                match sol[k] {
                    Some(qs) => {
                        let arm = &self.robot.arms[a];
                        for j in 0..7 {
                            goal[arm.actuators[j]] = qs[j];
                        }
                        moved = true;
                    }
                    None if attempt == 0 => {
                        out.rejected[a] = Some("no IK solution within tolerance (unreachable pose)".into())
                    }
                    None => {}
                }
            }
            let succeeded = moved && self.move_to(sim, &goal, timer, success)?;
            // Measure how close each arm got.
            let state = sim.state()?;
            for &i in &pending {
                let (a, t) = &targets[i];
                if out.rejected[*a].is_some() {
                    continue;
                }
                let arm = &self.robot.arms[*a];
                let ep = (t.pos - arm.tip_pos(&state)).norm();
                let er = t.rot_err(&arm.tip_rot(&state));
                out.pos_err[*a] = ep;
                out.reached[*a] = ep <= self.cfg.reach_tol_m && er <= self.cfg.reach_tol_rad;
            }
            if succeeded || (!moved && success(&state)) {
                out.success = true;
                return Ok(out);
            }
            if targets
                .iter()
                .all(|(a, _)| out.reached[*a] || out.rejected[*a].is_some())
            {
                break;
            }
        }
        // Then the grippers, for arms whose keypose was valid.
        // Arms whose gripper command changes, as (arm, opens).
        let mut changed: Vec<(usize, bool)> = Vec::new();
        for (a, _) in &targets {
            let arm = &self.robot.arms[*a];
            let open = action.arm(Arm::BOTH[*a]).gripper_open;
            let want = if open { FINGER_OPEN } else { 0.0 };
            if (self.ctrl[arm.gripper_actuator] - want).abs() > 1e-9 {
                self.ctrl[arm.gripper_actuator] = want;
                changed.push((*a, open));
            }
        }
        if !changed.is_empty() {
            let rlbench = self.cfg.grasp == GraspMode::Rlbench;
            let opening: Vec<usize> = changed.iter().filter(|c| c.1).map(|c| c.0).collect();
            let closing: Vec<usize> = changed.iter().filter(|c| !c.1).map(|c| c.0).collect();
            if rlbench {
                // An opening gripper lets go of what it holds before the fingers move (PyRep's release).
                let active = sim.state()?.eq_active;
                for &a in &opening {
                    let arm = &self.robot.arms[a];
                    for w in arm
                        .grasp_welds
                        .iter()
                        .filter(|w| active.get(w.eq).copied().unwrap_or(false))
                    {
                        sim.detach(w.eq)?;
                        out.grasp_events.push(format!(
                            "{} released {}",
                            Arm::BOTH[a].name(),
                            sim.model.name(scenes::ObjKind::Body, w.body)
                        ));
                    }
                }
            }
            let min_ticks = self.ticks(self.cfg.gripper_min_s, sim);
            let mut still = 0;
            for k in 1..=self.ticks(self.cfg.gripper_s, sim) {
                self.tick(sim, timer)?;
                if self.cfg.finger_stop_m_s > 0.0 {
                    let qvel = sim.qvel()?;
                    let moving = changed.iter().any(|&(a, _)| {
                        self.robot.arms[a]
                            .finger_dof_adr
                            .iter()
                            .any(|&d| qvel[d].abs() >= self.cfg.finger_stop_m_s)
                    });
                    still = if moving { 0 } else { still + 1 };
                    if still >= STOPPED_TICKS && k >= min_ticks {
                        break;
                    }
                }
            }
            if rlbench {
                // A closed gripper takes hold of every registered graspable inside its attach volume.
                for &a in &closing {
                    let arm = &self.robot.arms[a];
                    for w in &arm.grasp_welds {
                        let mut inside = false;
                        for &g in &w.geoms {
                            inside |= sim.geom_distance(arm.attach_geom, g)? <= 0.0;
                        }
                        if inside {
                            sim.attach(w.eq)?;
                            out.grasp_events.push(format!(
                                "{} attached {}",
                                Arm::BOTH[a].name(),
                                sim.model.name(scenes::ObjKind::Body, w.body)
                            ));
                        }
                    }
                }
                sim.forward()?;
            }
            let _t = timer.start(Stage::Success);
            out.success = success(&sim.state()?);
        }
        Ok(out)
    }

    /// Smooth joint-space path from the current commanded joints to `goal`, then a settle, checking `success`
    /// after every tick. Returns true when it held (the path stops there).
    fn move_to(
        &mut self,
        sim: &mut Sim,
        goal: &[f64],
        timer: &mut Timer,
        success: &mut dyn FnMut(&SimState) -> bool,
    ) -> Result<bool> {
        let start = self.ctrl.clone();
        let max_delta = start
            .iter()
            .zip(goal)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let duration = (max_delta / self.cfg.max_joint_speed).max(self.cfg.min_move_s);
        let n = self.ticks(duration, sim);
        for k in 1..=n {
            let s = min_jerk(k as f64 / n as f64);
            for i in 0..self.ctrl.len() {
                self.ctrl[i] = start[i] + s * (goal[i] - start[i]);
            }
            if self.tick_and_check(sim, timer, success)? {
                return Ok(true);
            }
        }
        for _ in 0..self.ticks(self.cfg.settle_s, sim) {
            if self.tick_and_check(sim, timer, success)? {
                return Ok(true);
            }
        }
        Ok(false)
    }
}
