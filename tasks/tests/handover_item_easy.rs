//! `handover_item_easy` (HE) on real MuJoCo: seeded placement of the cuboid and its ranges, the expert,
//! and the success condition against the wrong outcomes (held by the left only, by both, dropped).

#[macro_use]
mod task_util;

use harness::episode::Worker;
use scenes::{ObjKind, SimState};
use task_util::*;

const TASK: &str = "handover_item_easy";

common_task_tests!(TASK);

fn held(w: &Worker, s: &SimState, arm: usize) -> bool {
    tasks::conditions::grasped(s, &w.exec.robot.arms[arm], &[w.sim.model.id(ObjKind::Geom, "item").unwrap()])
}

#[test]
fn randomisation_stays_in_range() {
    // Within ±0.10 m of its nominal place (0.25, 0.225), yaw within ±22.5°, upright on the table.
    let mut spread = Spread::new([0.10, 0.10, 22.5f64.to_radians()]);
    for_initial_states(TASK, 40, |w, ep, q, r| {
        assert_eq!(r.variation, 0);
        assert!(["bring me the item", "hand over the object"].contains(&r.instruction.as_str()), "{}", r.instruction);
        let p = free_pose(w, q, "item_joint");
        spread.record([p[0] - 0.25, p[1] - 0.225, yaw_of(&p[3..])], &format!("episode {ep}"));
        assert!((p[2] - (0.752 + 0.04)).abs() < 1e-9 && p[4].abs() < 1e-9 && p[5].abs() < 1e-9, "episode {ep}: {p:?}");
    });
    spread.assert_covered();
}

#[test]
fn held_by_the_left_or_by_both_is_not_success_nor_is_dropping_it() {
    let mut w = worker(TASK, "oracle", None);
    let item = w.sim.model.id(ObjKind::Body, "item").unwrap();
    setup_episode(&mut w, 5, 0);
    let states = run_expert(&mut w, 0..4);
    assert!(states.iter().all(|(_, ok)| !ok), "success before the handover");
    let (s, _) = &states[3];
    assert!(held(&w, s, 0) && !held(&w, s, 1) && s.xpos[item][2] > 1.0, "the left should hold the item up high");
    let (s, ok) = run_expert(&mut w, 4..5).remove(0);
    assert!(held(&w, &s, 0) && held(&w, &s, 1) && !ok && !w.task.success(&s), "held by both counted as success");
    let (s, ok) = run_expert(&mut w, 5..6).remove(0);
    assert!(ok && w.task.success(&s), "the handover did not count");
    // The right lets go as well: the item falls to the table, held by nobody.
    let mut u = w.sim.ctrl().unwrap();
    u[w.exec.robot.arms[1].gripper_actuator] = scenes::robot::FINGER_OPEN;
    w.sim.set_ctrl_and_step(&u, 500).unwrap();
    let s = w.sim.state().unwrap();
    assert!(!held(&w, &s, 1) && s.xpos[item][2] < 0.8, "the item should have dropped: z {}", s.xpos[item][2]);
    assert!(!w.task.success(&s), "a dropped item counted as success");
}
