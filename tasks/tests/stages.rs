//! Staged scores (MV-Actor's Table 2): every task's stages, tracked at every control tick as the harness
//! tracks them, on episodes that fail partway: the expert drives an episode until its first stage holds,
//! then the arms let go, and the episode stands at stage 1 (the later stages' conditions read the scene,
//! which no longer meets them); lift_ball's stages are reached at the keyposes its plan reaches them at;
//! the buttons' stages follow which button is pressed; noop reaches none.

mod common;

use common::{rig, MAX_KEYPOSES};
use robot::Timer;
use tasks::Stages;

/// Runs the expert on episode 0 of `task`, tracking its stages; returns the stages reached after each
/// keypose (as an episode ended there would count them) and whether the episode succeeded.
fn staged_expert(task: &str) -> (Vec<usize>, bool, usize) {
    let mut r = rig(task);
    r.setup_drawn(0);
    let mut stages = Stages::new(r.task.stages());
    // The rig's `setup` began the episode with the success condition's pairs only; watch the stages' too.
    r.episode
        .as_mut()
        .unwrap()
        .begin_with_stages(&mut r.sim, &mut stages)
        .unwrap();
    let n = stages.len();
    let mut after = Vec::new();
    for step in 0..MAX_KEYPOSES {
        let state = r.state();
        let Some(action) = r.expert(&state, step) else {
            break;
        };
        let condition = &mut r.episode.as_mut().unwrap().success;
        let out = r
            .exec
            .execute(
                &mut r.sim,
                &action,
                &mut |s| {
                    stages.check(s);
                    condition.check(s)
                },
                &mut Timer::default(),
            )
            .unwrap();
        after.push(stages.reached(out.success));
        if out.success {
            return (after, true, n);
        }
    }
    (after, false, n)
}

/// Both arms open their grippers where they are: a scripted policy that abandons the task.
fn let_go(r: &common::Rig) -> contract::Action {
    let now = r.exec.robot.arm_states(&r.state());
    let up = |s: &contract::ArmState| contract::ArmKeypose {
        position: s.position,
        quat_xyzw: s.quat_xyzw,
        gripper_open: true,
        ignore_collisions: true,
    };
    contract::Action {
        left: up(&now[0]),
        right: up(&now[1]),
    }
}

/// An episode that reaches a stage short of success and is then abandoned: the expert drives it until a
/// first stage holds, then both arms open their grippers where they are (two keyposes). It stands at the stage it had
/// reached: reached while the expert worked (not at its first keypose, an approach), and the later stages
/// not reached once the arms let go (a stage condition that held whatever the scene did would count them).
fn check(task: &str, expect_stages: usize, expect_first: usize) {
    let mut r = rig(task);
    r.setup_drawn(0);
    let mut stages = Stages::new(r.task.stages());
    r.episode
        .as_mut()
        .unwrap()
        .begin_with_stages(&mut r.sim, &mut stages)
        .unwrap();
    assert_eq!(
        stages.len(),
        expect_stages,
        "{task} declares {expect_stages} stages"
    );
    let run = |r: &mut common::Rig, stages: &mut Stages, action: &contract::Action| {
        let condition = &mut r.episode.as_mut().unwrap().success;
        let out = r
            .exec
            .execute(
                &mut r.sim,
                action,
                &mut |s| {
                    stages.check(s);
                    condition.check(s)
                },
                &mut Timer::default(),
            )
            .unwrap();
        out.success
    };
    let mut at = None;
    for step in 0..MAX_KEYPOSES {
        let Some(action) = r.expert(&r.state(), step) else {
            break;
        };
        assert!(
            !run(&mut r, &mut stages, &action),
            "{task}: succeeded before stage 1 was seen"
        );
        if stages.reached(false) > 0 {
            at = Some(step);
            break;
        }
    }
    let at = at.unwrap_or_else(|| panic!("{task}: the expert never reached a stage"));
    assert!(at > 0, "{task}: the first keypose (an approach) reached a stage");
    let k = stages.reached(false);
    assert_eq!(
        k, expect_first,
        "{task}: stages reached at the first keypose that reached one"
    );
    for _ in 0..2 {
        let action = let_go(&r);
        assert!(!run(&mut r, &mut stages, &action), "{task}: letting go succeeded");
    }
    assert_eq!(
        stages.reached(false),
        k,
        "{task}: after letting go at stage {k} the episode stands at stage {k}"
    );
}

#[test]
fn stage_scores_follow_table2() {
    assert_eq!([Stages::score(1, 2), Stages::score(2, 2)], [0.5, 1.0]);
    assert_eq!(
        [
            Stages::score(0, 3),
            Stages::score(1, 3),
            Stages::score(2, 3),
            Stages::score(3, 3)
        ],
        [0.0, 0.33, 0.66, 1.0]
    );
    // A task that declares no stages has one: the success condition.
    let s = Stages::new(Vec::new());
    assert_eq!((s.len(), s.reached(false), s.reached(true)), (1, 0, 1));
}

#[test]
fn lift_ball_squeezed_is_stage_one_of_two() {
    let (after, _, _) = staged_expert("lift_ball");
    // Approach, close in (1 cm off the surface), squeeze, lift: squeezed by the third keypose, lifted only by
    // the fourth.
    assert_eq!(after, [0, 0, 1, 2]);
}

#[test]
fn handover_stages_in_order() {
    check("handover_item", 3, 1);
    check("handover_item_easy", 3, 1);
}

#[test]
fn lift_tray_and_pick_plate_stages() {
    // The two grippers pinch the tray in one keypose: one holds it and both hold it at once.
    check("lift_tray", 3, 2);
    check("pick_plate", 3, 1);
}

#[test]
fn push_box_and_buttons_stages() {
    check("push_box", 2, 1);
    // The expert presses both buttons in one keypose; a state with only the first pressed is stage 1 of 2.
    let (after, success, n) = staged_expert("dual_push_buttons");
    assert!(success && n == 2 && after.last() == Some(&2), "{after:?}");
    let mut r = rig("dual_push_buttons");
    r.setup_drawn(0);
    let mut stages = Stages::new(r.task.stages());
    r.episode
        .as_mut()
        .unwrap()
        .begin_with_stages(&mut r.sim, &mut stages)
        .unwrap();
    let first = r.sim.model.jnt_qposadr[r.id(scenes::ObjKind::Joint, "button0_joint")];
    let second = r.sim.model.jnt_qposadr[r.id(scenes::ObjKind::Joint, "button1_joint")];
    let mut s = r.state();
    s.qpos[second] = 0.005;
    stages.check(&s);
    assert_eq!(stages.reached(false), 0, "the second button alone is no stage");
    s.qpos[second] = 0.0;
    s.qpos[first] = 0.005;
    stages.check(&s);
    assert_eq!(stages.reached(false), 1, "the first button pressed");
    s.qpos[second] = 0.005;
    stages.check(&s);
    assert_eq!(
        stages.reached(false),
        1,
        "both pressed, yet no success: the last stage is the success condition's"
    );
    assert_eq!(stages.reached(true), 2);
}

#[test]
fn noop_reaches_no_stage() {
    let mut r = rig("handover_item");
    r.setup_drawn(1);
    let mut stages = Stages::new(r.task.stages());
    r.episode
        .as_mut()
        .unwrap()
        .begin_with_stages(&mut r.sim, &mut stages)
        .unwrap();
    for _ in 0..3 {
        r.hold(0.5);
        stages.check(&r.state());
    }
    assert_eq!(stages.reached(false), 0);
}

#[test]
fn drawer_and_fridge_stages() {
    // The two arms work at once: the first keypose to reach a stage reaches two (the drawer opened, the
    // item held; the door opened, the bottle held).
    check("put_item_in_drawer", 3, 2);
    check("put_bottle_in_fridge", 3, 2);
}

#[test]
fn laptop_and_rope_stages() {
    check("pick_laptop", 3, 1);
    check("straighten_rope", 3, 1);
}

#[test]
fn sweep_and_oven_stages() {
    check("sweep_to_dustpan", 3, 1);
    check("take_tray_out_of_oven", 3, 1);
}
