//! `lift_tray` (LT) on real MuJoCo: seeded placement and its ranges, the expert, and the success
//! condition against the wrong outcomes (the tray lifted with only one gripper holding it, the item left
//! behind).

#[macro_use]
mod task_util;

use harness::episode::Worker;
use scenes::{ObjKind, SimState};
use task_util::*;

const TASK: &str = "lift_tray";

common_task_tests!(TASK);
const TRAY_Z: f64 = 0.752 + 0.11;

fn held(w: &Worker, s: &SimState, arm: usize) -> bool {
    tasks::conditions::grasped(s, &w.exec.robot.arms[arm], &[w.sim.model.id(ObjKind::Geom, "tray").unwrap()])
}

fn z(w: &Worker, s: &SimState, body: &str) -> f64 {
    s.xpos[w.sim.model.id(ObjKind::Body, body).unwrap()][2]
}

#[test]
fn randomisation_stays_in_range() {
    // The task root within ±0.10 m of (0.25, 0), yaw within ±22.5°; the stand on the table under the tray,
    // the item on the tray's centre, all turned with the root.
    let mut spread = Spread::new([0.10, 0.10, 22.5f64.to_radians()]);
    for_initial_states(TASK, 40, |w, ep, q, r| {
        assert_eq!((r.variation, r.instruction.as_str()), (0, "Lift the tray"));
        let [stand, tray, item] = ["stand_joint", "tray_joint", "item_joint"].map(|j| free_pose(w, q, j));
        let yaw = yaw_of(&tray[3..]);
        spread.record([tray[0] - 0.25, tray[1], yaw], &format!("episode {ep}"));
        assert!((tray[2] - TRAY_Z).abs() < 1e-9 && (stand[2] - 0.752).abs() < 1e-9, "episode {ep}: {tray:?} {stand:?}");
        assert!((item[0] - tray[0]).abs() < 1e-9 && (item[1] - tray[1]).abs() < 1e-9 && (item[2] - (TRAY_Z + 0.003 + 0.02)).abs() < 1e-9);
        assert!((stand[0] - tray[0]).abs() < 1e-9 && (stand[1] - tray[1]).abs() < 1e-9);
        assert!((yaw_of(&stand[3..]) - yaw).abs() < 1e-9 && (yaw_of(&item[3..]) - yaw).abs() < 1e-9);
    });
    spread.assert_covered();
}

#[test]
fn the_tray_carried_with_one_gripper_holding_it_is_not_success() {
    // The expert's keyposes, except that the left gripper never closes: the tray's left end rides up on
    // the left's open lower finger while only the right pinches it.
    let mut w = worker(TASK, "oracle", None);
    setup_episode(&mut w, 2, 0);
    let mut last = None;
    for step in 0..3 {
        let s = w.sim.state().unwrap();
        let mut action = w.task.expert(&s, step).unwrap();
        action.left.gripper_open = true;
        let (s, ok) = execute(&mut w, &action);
        assert!(!ok, "step {step}: success with the left gripper open");
        last = Some(s);
    }
    let s = last.unwrap();
    assert!(held(&w, &s, 1) && !held(&w, &s, 0), "only the right should hold the tray");
    assert!(z(&w, &s, "tray") >= 1.2 && z(&w, &s, "item") >= 1.2, "tray and item should be up: {} {}", z(&w, &s, "tray"), z(&w, &s, "item"));
    assert!(!w.task.success(&s));
}

#[test]
fn the_tray_lifted_without_the_item_is_not_success() {
    let mut w = worker(TASK, "oracle", None);
    setup_episode(&mut w, 3, 0);
    // Take the item off the tray onto the table beside the stand.
    let joint = w.sim.model.id(ObjKind::Joint, "item_joint").unwrap();
    let q = w.sim.qpos().unwrap();
    let item = free_pose(&w, &q, "item_joint");
    w.sim.set_free_pose(joint, [item[0] + 0.2, item[1], 0.772], [1.0, 0.0, 0.0, 0.0]).unwrap();
    w.sim.forward().unwrap();
    let states = run_expert(&mut w, 0..3);
    assert!(states.iter().all(|(_, ok)| !ok), "success without the item");
    let (s, _) = states.last().unwrap();
    assert!(held(&w, s, 0) && held(&w, s, 1) && z(&w, s, "tray") >= 1.2, "the tray should be lifted by both");
    assert!(z(&w, s, "item") < 0.8);
}
