//! The perception policy's estimators of dual_push_buttons, pick_plate and lift_tray on real MuJoCo (as
//! `estimators.rs`: rendered views, every field of each estimate against the oracle's reading of the true
//! state along the expert's own episode, episodes driven by the estimates alone; tolerances in
//! `perceiving`).

mod perceiving;

use perceiving::*;

#[test]
fn dual_push_buttons_estimates() {
    estimates_follow_the_expert("dual_push_buttons", 0..8, &[]);
}

/// The buttons are told apart by the colours the instruction names alone: every one of the 50 variations'
/// named pairs, beside whatever distractor its variation has. The estimator is handed variation 0 every
/// time (it never reads it: the distractor's colour is not known to it).
#[test]
fn dual_push_buttons_tells_every_variations_buttons_apart() {
    let (mut r, mut p) = perceiving("dual_push_buttons");
    for v in 0..50 {
        let (_, instruction) = r.setup(v as u64, v);
        let history = [r.exec.robot.arm_states(&r.state()); 3];
        let truth = r.state();
        let got = perceive_step(&mut r, &mut *p, &history, 0, &instruction, 0);
        let what = format!("variation {v} ({instruction})");
        let fields = got.fields.unwrap_or_else(|e| panic!("{what}: {e}"));
        assert_fields_match(&fields, &r.task.expert_fields(&truth), &[], &what);
    }
}

/// The instruction's order decides which button is which: named the other way round, the first estimated
/// cap is button1's.
#[test]
fn dual_push_buttons_follows_the_instructions_order() {
    let (mut r, mut p) = perceiving("dual_push_buttons");
    let (variation, instruction) = r.setup(0, 0);
    let history = [r.exec.robot.arm_states(&r.state()); 3];
    let truth = r.task.expert_fields(&r.state());
    // Variation 0 names olive (button0) and orange (button1).
    assert_eq!(instruction.contains("olive"), instruction.contains("orange"));
    let swapped = "push the orange and the olive buttons";
    let got = perceive_step(&mut r, &mut *p, &history, variation, swapped, 0);
    let fields = got.fields.unwrap();
    let mut expected = truth.clone();
    (expected[0].value, expected[1].value) = (truth[1].value.clone(), truth[0].value.clone());
    assert_fields_match(&fields, &expected, &[], "swapped");
}

#[test]
fn dual_push_buttons_perception_succeeds() {
    perception_succeeds("dual_push_buttons", 0..3);
}

/// The plate is estimated at keyposes 0–2 and unknown after, where the expert holds its grasp fixed.
#[test]
fn pick_plate_estimates() {
    estimates_follow_the_expert_with("pick_plate", 0..3, &[], Unknowns::WhereUnneeded);
}

#[test]
fn pick_plate_perception_succeeds() {
    perception_succeeds("pick_plate", 0..3);
}

/// The tray is estimated at keyposes 0–2 and unknown after, where the expert holds its pinches fixed.
#[test]
fn lift_tray_estimates() {
    estimates_follow_the_expert_with("lift_tray", 0..3, &[], Unknowns::WhereUnneeded);
}

#[test]
fn lift_tray_perception_succeeds() {
    perception_succeeds("lift_tray", 0..3);
}
