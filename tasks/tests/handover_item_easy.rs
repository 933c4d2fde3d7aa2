//! `handover_item_easy` (HE) on real MuJoCo: seeded placement of the cuboid and its ranges, the expert,
//! and the success condition against the wrong outcomes (held by the left only, by both, dropped).

#[macro_use]
mod common;

use common::*;
use scenes::ObjKind;

const TASK: &str = "handover_item_easy";

common_task_tests!(TASK);

use tasks::geometry::TABLE_TOP as TABLE_Z;

#[test]
fn randomisation_stays_in_range() {
    let mut r = rig(TASK);
    let half_height = r.sim.model.geom_size_of("item").unwrap()[2];
    // RLBench samples the item's boundary plane (0.4644 × 0.3051) about the workspace centre, shrunk by the
    // plane's half sizes (x ±0.078, y ±0.287), and the item sits 2.5 cm from the plane's centre; yaw within
    // ±22.5°, upright on the table.
    let mut spread = Spread::new([0.09, 0.315, 22.5f64.to_radians()]);
    for ep in 0..40 {
        let (variation, instruction) = r.setup_drawn(ep);
        assert_eq!(variation, 0);
        assert!(["bring me the item", "hand over the object"].contains(&instruction.as_str()), "{instruction}");
        let p = r.free_pose(&r.sim.qpos().unwrap(), "item_joint");
        spread.record([p[0] - 0.25, p[1], yaw_of(&p[3..])], &format!("episode {ep}"));
        assert!((p[2] - (TABLE_Z + half_height)).abs() < 1e-9 && p[4].abs() < 1e-9 && p[5].abs() < 1e-9, "episode {ep}: {p:?}");
    }
    spread.assert_covered();
}

#[test]
fn held_by_the_left_or_by_both_is_not_success_nor_is_dropping_it() {
    let mut r = rig(TASK);
    let item = r.id(ObjKind::Body, "item");
    r.setup(5, 0);
    let states = r.run_expert(0..4);
    assert!(states.iter().all(|(_, ok)| !ok), "success before the handover");
    let (s, _) = &states[3];
    assert!(r.holds(s, 0, "item") && !r.holds(s, 1, "item") && s.xpos[item][2] > 1.0, "the left should hold the item up high");
    let (s, ok) = r.run_expert(4..5).remove(0);
    assert!(r.holds(&s, 0, "item") && r.holds(&s, 1, "item") && !ok && !r.success(&s), "held by both counted as success");
    // The left opens: the item is still between its open fingers (RLBench's attach volume), not yet; the left
    // withdraws: the handover.
    let (s, ok) = r.run_expert(5..6).remove(0);
    assert!(!ok && !r.success(&s), "the item still inside the left's open fingers counted as handed over");
    let (s, ok) = r.run_expert(6..7).remove(0);
    assert!(ok && r.success(&s), "the handover did not count");
    // The right lets go as well: the item falls to the table, held by nobody.
    let mut u = r.sim.ctrl().unwrap();
    u[r.exec.robot.arms[1].gripper_actuator] = robot::FINGER_OPEN;
    r.sim.set_ctrl_and_step(&u, 500).unwrap();
    let s = r.state();
    assert!(!r.holds(&s, 1, "item") && s.xpos[item][2] < 0.8, "the item should have dropped: z {}", s.xpos[item][2]);
    assert!(!r.success(&s), "a dropped item counted as success");
}
