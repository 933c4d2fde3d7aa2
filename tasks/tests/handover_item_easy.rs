//! `handover_item_easy` (HE) on real MuJoCo: seeded placement of the cuboid and its ranges, the expert,
//! and the success condition against the wrong outcomes (held by the left only, by both, dropped).

#[macro_use]
mod common;

use common::*;
use contract::Action;
use nalgebra::{UnitQuaternion, Vector3};
use scenes::{ObjKind, SimState};
use tasks::geometry::{TABLE_TOP, WORKSPACE};

const TASK: &str = "handover_item_easy";

common_task_tests!(TASK);

/// PerAct2's model: the item's offset from the centre of its boundary plane (the task's boundary root) and
/// the plane's half sizes.
const ITEM_OFFSET: [f64; 2] = [0.0002, -0.0251];
const PLANE_HALF: [f64; 2] = [0.2322, 0.15255];

#[test]
fn randomisation_stays_in_range() {
    let mut r = rig(TASK);
    // The item's plane centred uniformly in RLBench's workspace plane shrunk by the plane's half sizes, yaw
    // within ±22.5°; the item at its offset from the plane's centre, turned with it, upright on the table.
    let mut spread = Spread::new([
        WORKSPACE.half[0] - PLANE_HALF[0],
        WORKSPACE.half[1] - PLANE_HALF[1],
        22.5f64.to_radians(),
    ]);
    for ep in 0..40 {
        let (variation, instruction) = r.setup_drawn(ep);
        assert_eq!(variation, 0);
        assert!(
            ["bring me the item", "hand over the object"].contains(&instruction.as_str()),
            "{instruction}"
        );
        let p = r.free_pose(&r.sim.qpos().unwrap(), "item_joint");
        let yaw = yaw_of(&p[3..]);
        let plane = Vector3::new(p[0], p[1], 0.0)
            - UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
                * Vector3::new(ITEM_OFFSET[0], ITEM_OFFSET[1], 0.0);
        spread.record(
            [plane.x - WORKSPACE.center[0], plane.y - WORKSPACE.center[1], yaw],
            &format!("episode {ep}"),
        );
    }
    spread.assert_covered();
}

/// The expert's keyposes from the current state until (and including) the first whose `stop` holds for
/// the action; returns each keypose's action, state after it and success.
fn expert_until(r: &mut Rig, from: u32, stop: impl Fn(&Action) -> bool) -> Vec<(Action, SimState, bool)> {
    let mut out = Vec::new();
    for step in from..MAX_KEYPOSES {
        let state = r.state();
        let action = r.expert(&state, step).expect("the expert has this step");
        let (s, ok) = r.execute(&action);
        let done = stop(&action);
        out.push((action, s, ok));
        if done {
            break;
        }
    }
    out
}

#[test]
fn held_by_the_left_or_by_both_is_not_success_nor_is_dropping_it() {
    let mut r = rig(TASK);
    let item = r.id(ObjKind::Body, "item");
    r.setup(5, 0);
    // Up to the right's close: the left picks the item and presents it (the right waiting, or moving to
    // its wait once the item is presented), well above z 0.8.
    let mut states = expert_until(&mut r, 0, |a| !a.right.gripper_open);
    let (_, closed, ok) = states.pop().unwrap();
    assert!(states.iter().all(|(_, _, ok)| !ok), "success before the handover");
    let (_, s, _) = states.last().unwrap();
    assert!(
        r.holds(s, 0, "item") && !r.holds(s, 1, "item") && s.xpos[item][2] > 1.0,
        "the left should hold the item up high"
    );
    // The right closes too: held by both is not a handover.
    assert!(
        r.holds(&closed, 0, "item") && r.holds(&closed, 1, "item") && !ok && !r.success(&closed),
        "held by both counted as success"
    );
    // The left opens: the item is still between its open fingers (RLBench's attach volume), not yet; the left
    // withdraws: the handover.
    let step = states.len() as u32 + 1;
    let mut rest = expert_until(&mut r, step, |a| {
        a.left.gripper_open
            && (Vector3::from(a.left.position) - Vector3::from(states.last().unwrap().0.left.position)).norm()
                > 0.05
    });
    let (_, s, ok) = rest.remove(0);
    assert!(
        !ok && !r.success(&s),
        "the item still inside the left's open fingers counted as handed over"
    );
    let (_, s, ok) = rest.pop().unwrap();
    assert!(ok && r.success(&s), "the handover did not count");
    // The right lets go as well: the item falls to the table, held by nobody.
    let mut u = r.sim.ctrl().unwrap();
    u[r.exec.robot.arms[1].gripper_actuator] = robot::FINGER_OPEN;
    r.sim.set_ctrl_and_step(&u, 500).unwrap();
    let s = r.state();
    assert!(
        !r.holds(&s, 1, "item") && s.xpos[item][2] < 0.8,
        "the item should have dropped: z {}",
        s.xpos[item][2]
    );
    assert!(!r.success(&s), "a dropped item counted as success");
}

#[test]
fn an_item_on_the_rights_side_is_picked_with_the_right_held_back() {
    // RLBench's placement puts the item anywhere about the workspace centre, also under the right's
    // waiting pose. There the right stays where it started until the left presents the item, then goes to
    // its wait and takes it; on the left's side it waits from the first keypose (PerAct2's order).
    let mut r = rig(TASK);
    let joint = r.id(ObjKind::Joint, "item_joint");
    let half_height = r.sim.model.geom_size_of("item").unwrap()[2];
    for (y, late) in [(-0.25, true), (0.2, false)] {
        r.setup(0, 0);
        r.sim
            .set_free_pose(
                joint,
                [0.25, y, TABLE_TOP + half_height],
                &UnitQuaternion::identity(),
            )
            .unwrap();
        r.sim.forward().unwrap();
        let start = Vector3::from(r.exec.robot.arm_states(&r.state())[1].position);
        let states = expert_until(&mut r, 0, |a| !a.right.gripper_open);
        // Before the right closes: presenting (4 keyposes), plus the right's own move to its wait if late.
        assert_eq!(
            states.len(),
            if late { 6 } else { 5 },
            "item at y {y}: keyposes up to the right's close"
        );
        let moved = |k: usize| (Vector3::from(states[k].0.right.position) - start).norm();
        for k in 0..4 {
            assert_eq!(
                moved(k) < 1e-6,
                late,
                "item at y {y}: the right's keypose {k} is {} m from its start",
                moved(k)
            );
        }
        assert!(
            r.holds(&states.last().unwrap().1, 1, "item"),
            "item at y {y}: the right should have taken the item"
        );
        r.setup(0, 0);
        r.sim
            .set_free_pose(
                joint,
                [0.25, y, TABLE_TOP + half_height],
                &UnitQuaternion::identity(),
            )
            .unwrap();
        r.sim.forward().unwrap();
        assert!(r.expert_episode().0, "item at y {y}: the expert failed");
    }
}
