//! The rlbench grasp mode on real MuJoCo: a closing gripper welds a registered graspable only when the object
//! overlaps its attach volume, carries it, and lets it go when it opens; in the physical mode nothing is
//! welded.

use contract::{Action, ArmKeypose};
use robot::{ControlConfig, Executor, GraspMode, Robot, Timer};
use scenes::{ObjKind, Sim, SimState};

struct Rig {
    sim: Sim,
    exec: Executor,
    robot: Robot,
    cube: usize,
}

fn rig(mode: GraspMode, cube_offset_y: f64) -> Rig {
    let graspables: &[&str] = if mode == GraspMode::Rlbench {
        &["cube"]
    } else {
        &[]
    };
    let mut sim =
        Sim::load_with_graspables(&scenes::scene_path("test/grasp_cube.xml"), None, graspables).unwrap();
    let robot = Robot::from_model(&sim.model).unwrap();
    let mut exec = Executor::new(
        robot.clone(),
        ControlConfig {
            grasp: mode,
            ..ControlConfig::default()
        },
    );
    sim.reset().unwrap();
    exec.home(&mut sim).unwrap();
    let joint = sim.model.id(ObjKind::Joint, "cube_joint").unwrap();
    sim.set_free_pose(
        joint,
        [0.35, -0.25 + cube_offset_y, 0.77],
        &nalgebra::UnitQuaternion::identity(),
    )
    .unwrap();
    sim.forward().unwrap();
    let cube = sim.model.id(ObjKind::Body, "cube").unwrap();
    Rig {
        sim,
        exec,
        robot,
        cube,
    }
}

impl Rig {
    /// The right gripper pointing down at `pos` (fingers opening along world y), the left holding still.
    fn right_to(&mut self, pos: [f64; 3], open: bool) -> robot::KeyposeOutcome {
        let s = self.sim.state().unwrap();
        let l = self.robot.arm_states(&s)[0];
        let left = ArmKeypose {
            position: l.position,
            quat_xyzw: l.quat_xyzw,
            gripper_open: true,
            ignore_collisions: true,
        };
        let right = ArmKeypose {
            position: pos,
            quat_xyzw: [0.0, 1.0, 0.0, 0.0],
            gripper_open: open,
            ignore_collisions: true,
        };
        self.exec
            .execute(
                &mut self.sim,
                &Action { left, right },
                &mut |_: &SimState| false,
                &mut Timer::default(),
            )
            .unwrap()
    }
    fn cube_z(&self) -> f64 {
        self.sim.state().unwrap().xpos[self.cube][2]
    }
}

/// Down to the cube's centre height (the tip at 0.77, the cube's centre), close, lift 15 cm; returns the
/// close's outcome and the cube's height after the lift.
fn pick(r: &mut Rig) -> (robot::KeyposeOutcome, f64) {
    r.right_to([0.35, -0.25, 0.90], true);
    r.right_to([0.35, -0.25, 0.775], true);
    let close = r.right_to([0.35, -0.25, 0.775], false);
    r.right_to([0.35, -0.25, 0.925], false);
    (close, r.cube_z())
}

#[test]
fn a_closing_gripper_welds_what_is_inside_its_attach_volume_and_releases_it_on_open() {
    let mut r = rig(GraspMode::Rlbench, 0.0);
    let (close, z) = pick(&mut r);
    assert_eq!(close.grasp_events, ["right attached cube"]);
    assert!(z > 0.89, "the welded cube is carried up with the hand: z {z}");
    let weld = r.robot.arms[1]
        .grasp_welds
        .iter()
        .find(|w| w.body == r.cube)
        .unwrap()
        .eq;
    assert!(r.sim.state().unwrap().eq_active[weld]);
    let open = r.right_to([0.35, -0.25, 0.925], true);
    assert_eq!(open.grasp_events, ["right released cube"]);
    assert!(!r.sim.state().unwrap().eq_active[weld]);
    r.right_to([0.35, -0.25, 1.0], true);
    assert!(
        r.cube_z() < 0.78,
        "released, the cube falls back to the table: z {}",
        r.cube_z()
    );
}

#[test]
fn an_object_outside_the_attach_volume_is_not_welded() {
    // The cube 4.5 cm to the side of the fingers' line (the volume is 2 cm wide across the fingers): the
    // fingers close beside it and nothing is attached.
    let mut r = rig(GraspMode::Rlbench, 0.0);
    r.sim
        .set_free_pose(
            r.sim.model.id(ObjKind::Joint, "cube_joint").unwrap(),
            [0.35 + 0.045, -0.25, 0.77],
            &nalgebra::UnitQuaternion::identity(),
        )
        .unwrap();
    r.sim.forward().unwrap();
    let (close, z) = pick(&mut r);
    assert!(close.grasp_events.is_empty(), "{:?}", close.grasp_events);
    assert!(z < 0.78, "the cube stays on the table: z {z}");
}

#[test]
fn the_physical_mode_welds_nothing_and_holds_by_friction() {
    let mut r = rig(GraspMode::Physical, 0.0);
    assert!(r.robot.arms[1].grasp_welds.is_empty());
    let (close, z) = pick(&mut r);
    assert!(close.grasp_events.is_empty());
    assert!(z > 0.89, "a centred friction grasp lifts the cube too: z {z}");
}

/// Counts control ticks (the executor's tick observer).
struct TickCount(std::sync::Arc<std::sync::atomic::AtomicUsize>);

impl robot::TickObserver for TickCount {
    fn on_tick(&mut self, _ctrl: &[f64], _steps: usize) {
        self.0.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    }
}

/// The ticks of the close keypose of a physical pick with `cfg`, the cube's height after the lift, and the
/// right fingers' speed when the close keypose ended.
fn close_ticks(cfg: ControlConfig) -> (usize, f64, f64) {
    let mut r = rig(GraspMode::Physical, 0.0);
    r.exec.cfg = cfg;
    r.right_to([0.35, -0.25, 0.90], true);
    r.right_to([0.35, -0.25, 0.775], true);
    let ticks = std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0));
    r.exec.set_observer(Some(Box::new(TickCount(ticks.clone()))));
    r.right_to([0.35, -0.25, 0.775], false);
    r.exec.set_observer(None);
    let qvel = r.sim.qvel().unwrap();
    let speed = r.robot.arms[1]
        .finger_dof_adr
        .iter()
        .map(|&d| qvel[d].abs())
        .fold(0.0, f64::max);
    r.right_to([0.35, -0.25, 0.925], false);
    (
        ticks.load(std::sync::atomic::Ordering::Relaxed),
        r.cube_z(),
        speed,
    )
}

#[test]
fn the_gripper_phase_ends_when_the_fingers_stop() {
    let early = ControlConfig::default();
    let full = ControlConfig {
        finger_stop_m_s: 0.0,
        ..ControlConfig::default()
    };
    let (n_early, z_early, v_early) = close_ticks(early.clone());
    let (n_full, z_full, _) = close_ticks(full);
    // The same path and settle either way; the gripper phase is gripper_s (25 ticks) when it waits it out.
    let gripper_ticks = (early.gripper_s / 0.02).round() as usize;
    assert!(
        n_early + gripper_ticks / 3 <= n_full,
        "the phase ends well before gripper_s: {n_early} vs {n_full} ticks"
    );
    let min_ticks = (early.gripper_min_s / 0.02).round() as usize;
    assert!(
        n_full - n_early <= gripper_ticks - min_ticks,
        "and not before gripper_min_s: {n_early} vs {n_full} ticks"
    );
    assert!(
        v_early < early.finger_stop_m_s,
        "the fingers had stopped on the cube: {v_early} m/s"
    );
    assert!(
        z_early > 0.89 && z_full > 0.89,
        "the grasp holds the cube up either way: {z_early} {z_full}"
    );
}
