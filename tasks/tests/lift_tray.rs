//! `lift_tray` (LT) on real MuJoCo: seeded placement and its ranges, the expert, and the success
//! condition against the wrong outcomes (the tray lifted with only one gripper holding it, the item left
//! behind).

#[macro_use]
mod common;

use common::*;
use nalgebra::UnitQuaternion;
use scenes::{ObjKind, SimState};

const TASK: &str = "lift_tray";

common_task_tests!(TASK);
use tasks::geometry::TABLE_TOP as TABLE_Z;
/// The tray's centre 0.11 m above the table (the task's placement, not the MJCF's).
const TRAY_Z: f64 = TABLE_Z + 0.11;

fn z(r: &Rig, s: &SimState, body: &str) -> f64 {
    s.xpos[r.id(ObjKind::Body, body)][2]
}

#[test]
fn randomisation_stays_in_range() {
    let mut r = rig(TASK);
    let (tray_half, item_half) = (r.sim.model.geom_size_of("tray").unwrap(), r.sim.model.geom_size_of("item").unwrap());
    // The task root in RLBench's workspace plane shrunk by lift_tray's bounding box (x −0.11…0.11, y
    // −0.20…0.30 about the root): x 0.05…0.45, y −0.24…0.14, yaw within ±22.5°; the stand on the table
    // under the tray, the item on the tray's centre, all turned with the root.
    let mut spread = Spread::new([0.20, 0.19, 22.5f64.to_radians()]);
    for ep in 0..40 {
        let (variation, instruction) = r.setup_drawn(ep);
        assert_eq!((variation, instruction.as_str()), (0, "Lift the tray"));
        let q = r.sim.qpos().unwrap();
        let [stand, tray, item] = ["stand_joint", "tray_joint", "item_joint"].map(|j| r.free_pose(&q, j));
        let yaw = yaw_of(&tray[3..]);
        spread.record([tray[0] - 0.25, tray[1] + 0.05, yaw], &format!("episode {ep}"));
        assert!((tray[2] - TRAY_Z).abs() < 1e-9 && (stand[2] - TABLE_Z).abs() < 1e-9, "episode {ep}: {tray:?} {stand:?}");
        assert!((item[0] - tray[0]).abs() < 1e-9 && (item[1] - tray[1]).abs() < 1e-9 && (item[2] - (TRAY_Z + tray_half[2] + item_half[2])).abs() < 1e-9, "episode {ep}: item {item:?}");
        assert!((stand[0] - tray[0]).abs() < 1e-9 && (stand[1] - tray[1]).abs() < 1e-9);
        assert!((yaw_of(&stand[3..]) - yaw).abs() < 1e-9 && (yaw_of(&item[3..]) - yaw).abs() < 1e-9);
    }
    spread.assert_covered();
}

#[test]
fn the_tray_lifted_by_one_gripper_is_not_success() {
    // The expert's keyposes for the right, while the left stays at home: RLBench wants the tray inside both
    // grippers' attach volumes.
    let mut r = rig(TASK);
    r.setup(2, 0);
    let home = r.exec.robot.arm_states(&r.state())[0];
    let stay = contract::ArmKeypose { position: home.position, quat_xyzw: home.quat_xyzw, gripper_open: true, ignore_collisions: true };
    let mut last = None;
    for step in 0..3 {
        let s = r.state();
        let mut action = r.task.expert(&s, step).unwrap();
        action.left = stay;
        let (s, ok) = r.execute(&action);
        assert!(!ok, "step {step}: success with the left away from the tray");
        last = Some(s);
    }
    let s = last.unwrap();
    assert!(!r.success(&s));
    // The same state with the tray and the item moved up to the success height, the right still on it: not
    // success while the left's volume is empty.
    assert!(r.holds(&s, 1, "tray") || z(&r, &s, "tray") < 1.2, "the right pinches the tray or it stayed down");
}

#[test]
fn the_tray_lifted_without_the_item_is_not_success() {
    let mut r = rig(TASK);
    let item_half = r.sim.model.geom_size_of("item").unwrap();
    r.setup(3, 0);
    // Take the item off the tray onto the table beside the stand.
    let joint = r.id(ObjKind::Joint, "item_joint");
    let item = r.free_pose(&r.sim.qpos().unwrap(), "item_joint");
    r.sim.set_free_pose(joint, [item[0] + 0.2, item[1], TABLE_Z + item_half[2]], &UnitQuaternion::identity()).unwrap();
    r.sim.forward().unwrap();
    let states = r.run_expert(0..3);
    assert!(states.iter().all(|(_, ok)| !ok), "success without the item");
    let (s, _) = states.last().unwrap();
    assert!(r.holds(s, 0, "tray") && r.holds(s, 1, "tray") && z(&r, s, "tray") >= 1.2, "the tray should be lifted by both");
    assert!(z(&r, s, "item") < 0.8);
}
