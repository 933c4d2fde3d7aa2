//! The perception policy's estimators on real MuJoCo: what each task's estimator makes of the rendered
//! views (clean depth, segmentation, the harness's default cameras front, wrist_left and wrist_right at
//! 256²) against the true state, at the start and along the expert's own episode; episodes driven by the
//! expert on the estimates alone succeed; and a belief nobody filled gives no finite keypose.
//!
//! The drive here is the `perception` policy's (`policy::perception`): a second instance of the task,
//! never set up from the scene, `perceive_episode` at step 0, then per keypose `Seen::belief`, `perceive`
//! and that instance's `expert`.
//!
//! Tolerances: 3 mm in position and 2° in orientation (modulo the shape's symmetry). The executor reaches a
//! target within 5 mm and 0.05 rad, and the experts' own margins are of that order (LB squeezes 8 mm into
//! the ball, DB presses a cap of 28 mm radius, the handover pads cover 2 cm of a 4 cm cube, LT's pinch lies
//! 2 cm inside the tray's end): an estimate within 3 mm and 2° changes no keypose by more than the
//! executor's own error. On clean depth the fits are better than that (typically well under 1 mm).

#[macro_use]
mod common;

use common::perceiving::*;
use common::*;
use contract::Action;
use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use scenes::{ObjKind, SimState};
use tasks::perceive::{body_pose, Seen};

const POSITION_TOL: f64 = 0.003;
const ANGLE_TOL: f64 = 2.0 * std::f64::consts::PI / 180.0;

/// How far an estimated pose is from the truth: position (m) and the angle (rad) of the rotation between
/// them, the smallest over the shape's turns about its own z by multiples of `period` (None: no symmetry
/// counted; the belief's orientation is then not compared).
fn pose_error(est: &Isometry3<f64>, truth: &Isometry3<f64>, period: Option<f64>) -> (f64, f64) {
    let d = (est.translation.vector - truth.translation.vector).norm();
    let a = match period {
        None => 0.0,
        Some(p) => {
            let n = (2.0 * std::f64::consts::PI / p).round() as i32;
            (0..n)
                .map(|k| {
                    (est.rotation * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), p * k as f64))
                        .angle_to(&truth.rotation)
                })
                .fold(f64::INFINITY, f64::min)
        }
    };
    (d, a)
}

/// What a task's estimator is checked on: bodies whose position (and orientation modulo the period, when
/// one is given) the belief must match.
struct Check {
    body: &'static str,
    period: Option<f64>,
    /// Only the horizontal position is compared (what the expert reads of it).
    horizontal: bool,
}

const PI: f64 = std::f64::consts::PI;

/// Compares every checked body the belief filled with the truth; returns how many were compared.
fn compare(r: &Rig, belief: &SimState, truth: &SimState, checks: &[Check], what: &str) -> usize {
    let mut n = 0;
    for c in checks {
        let b = r.id(ObjKind::Body, c.body);
        if !belief.xpos[b].iter().all(|x| x.is_finite()) {
            continue;
        }
        n += 1;
        let mut est = if belief.xquat[b].iter().all(|x| x.is_finite()) {
            body_pose(belief, b)
        } else {
            Isometry3::translation(belief.xpos[b][0], belief.xpos[b][1], belief.xpos[b][2])
        };
        let tru = body_pose(truth, b);
        if c.horizontal {
            est.translation.vector.z = tru.translation.vector.z;
        }
        let period = if belief.xquat[b].iter().all(|x| x.is_finite()) {
            c.period
        } else {
            None
        };
        let (d, a) = pose_error(&est, &tru, period);
        assert!(
            d < POSITION_TOL,
            "{what}: {} off by {:.2} mm ({:?} vs {:?})",
            c.body,
            1e3 * d,
            est.translation.vector,
            tru.translation.vector
        );
        assert!(
            a < ANGLE_TOL,
            "{what}: {} turned {:.2}° off",
            c.body,
            a.to_degrees()
        );
    }
    n
}

/// The estimator along the expert's own episode: at each keypose until the expert's plan ends (or
/// success), the belief of every checked body it filled matches the truth. The estimates must cover each
/// checked body at the start.
fn estimates_follow_the_expert(task: &str, eps: std::ops::Range<u64>, checks: &[Check]) {
    let (mut r, mut p) = perceiving(task);
    for ep in eps {
        let (variation, instruction) = r.setup_drawn(ep);
        let mut history = [r.exec.robot.arm_states(&r.state()); 3];
        for step in 0..MAX_KEYPOSES {
            let truth = r.state();
            let seen = perceive_step(&mut r, &mut *p, &history, variation, &instruction, step);
            let what = format!("{task} episode {ep} step {step}");
            let action = seen.action.unwrap_or_else(|e| panic!("{what}: {e}"));
            let n = compare(&r, &seen.belief, &truth, checks, &what);
            if step == 0 {
                assert_eq!(
                    n,
                    checks.len(),
                    "{what}: the estimator left some checked body unfilled"
                );
            }
            if action.is_none() {
                break;
            }
            // The expert on the true state drives the episode (so a wrong estimate is caught at the step it
            // happens, not through the failures it causes).
            let Some(expert) = r.expert(&truth, step) else {
                break;
            };
            let done = r.execute(&expert).1;
            history = [history[1], history[2], r.exec.robot.arm_states(&r.state())];
            if done {
                break;
            }
        }
    }
}

/// Episodes driven by the perception instance's keyposes alone succeed.
fn perception_succeeds(task: &str, eps: std::ops::Range<u64>) {
    let (mut r, mut p) = perceiving(task);
    for ep in eps {
        let (variation, instruction) = r.setup_drawn(ep);
        let mut history = [r.exec.robot.arm_states(&r.state()); 3];
        let mut ok = false;
        for step in 0..MAX_KEYPOSES {
            let seen = perceive_step(&mut r, &mut *p, &history, variation, &instruction, step);
            let Some(action) = seen
                .action
                .unwrap_or_else(|e| panic!("{task} episode {ep} step {step}: {e}"))
            else {
                break;
            };
            ok = r.execute(&action).1;
            history = [history[1], history[2], r.exec.robot.arm_states(&r.state())];
            if ok {
                break;
            }
        }
        assert!(
            ok,
            "{task}: perception failed episode {ep} (variation {variation})"
        );
    }
}

const fn check(body: &'static str, period: Option<f64>) -> Check {
    Check {
        body,
        period,
        horizontal: false,
    }
}

#[test]
fn a_belief_nobody_filled_gives_no_finite_keypose() {
    // lift_ball's expert reads the ball's centre: from the bare belief (arms only) its keypose is NaN;
    // after the estimator it is finite.
    let (mut r, mut p) = perceiving("lift_ball");
    let (variation, instruction) = r.setup(0, 0);
    let history = [r.exec.robot.arm_states(&r.state()); 3];
    let v = views(&mut r);
    let seen = Seen {
        views: &v,
        proprio: &history,
        variation,
        instruction: &instruction,
    };
    p.perceive_episode(&seen).unwrap();
    let bare = seen.belief(&r.sim.model, &r.exec.robot);
    let finite = |a: &Action| {
        [a.left, a.right]
            .iter()
            .all(|k| k.position.iter().chain(&k.quat_xyzw).all(|x| x.is_finite()))
    };
    assert!(
        !finite(&p.expert(&bare, 0).unwrap()),
        "the expert found a finite keypose without the ball"
    );
    let mut belief = bare.clone();
    p.perceive(&seen, 0, &mut belief).unwrap();
    assert!(finite(&p.expert(&belief, 0).unwrap()));
    // Nothing but the ball's position was filled in beyond the arms.
    let filled = |s: &SimState| s.xpos.iter().filter(|x| x.iter().all(|c| c.is_finite())).count();
    assert_eq!(filled(&belief), filled(&bare) + 1);
    assert!(belief.qpos.iter().all(|x| x.is_nan()));
}

/// Every registered task has an estimator (a new task adds its own): on its first views the perception
/// instance of each fills a belief from which its expert makes a finite first keypose.
#[test]
fn every_task_has_an_estimator() {
    for spec in tasks::REGISTRY {
        let (mut r, mut p) = perceiving(spec.name);
        let (variation, instruction) = r.setup(0, 0);
        let history = [r.exec.robot.arm_states(&r.state()); 3];
        let got = perceive_step(&mut r, &mut *p, &history, variation, &instruction, 0);
        let action = got
            .action
            .unwrap_or_else(|e| panic!("{}: {e}", spec.name))
            .unwrap_or_else(|| panic!("{}: no first keypose", spec.name));
        let finite = |k: &contract::ArmKeypose| k.position.iter().chain(&k.quat_xyzw).all(|x| x.is_finite());
        assert!(
            finite(&action.left) && finite(&action.right),
            "{}: a keypose read something the estimator left unknown",
            spec.name
        );
    }
}

#[test]
fn lift_ball_estimates() {
    estimates_follow_the_expert(
        "lift_ball",
        0..3,
        &[Check {
            body: "ball",
            period: None,
            horizontal: false,
        }],
    );
}

#[test]
fn lift_ball_perception_succeeds() {
    perception_succeeds("lift_ball", 0..3);
}

#[test]
fn push_box_estimates() {
    estimates_follow_the_expert(
        "push_box",
        0..3,
        &[
            check("box", Some(PI)),
            Check {
                body: "target",
                period: None,
                horizontal: true,
            },
        ],
    );
}

#[test]
fn push_box_perception_succeeds() {
    perception_succeeds("push_box", 0..3);
}

#[test]
fn dual_push_buttons_estimates() {
    let caps = [
        Check {
            body: "button0_cap",
            period: None,
            horizontal: true,
        },
        Check {
            body: "button1_cap",
            period: None,
            horizontal: true,
        },
    ];
    estimates_follow_the_expert("dual_push_buttons", 0..8, &caps);
}

#[test]
fn dual_push_buttons_tells_every_variations_buttons_apart() {
    // The buttons are told apart by their bases' colours: every one of the 50 variations' colour triples.
    let (mut r, mut p) = perceiving("dual_push_buttons");
    let caps = [
        Check {
            body: "button0_cap",
            period: None,
            horizontal: true,
        },
        Check {
            body: "button1_cap",
            period: None,
            horizontal: true,
        },
    ];
    for v in 0..50 {
        let (variation, instruction) = r.setup(v as u64, v);
        let history = [r.exec.robot.arm_states(&r.state()); 3];
        let truth = r.state();
        let got = perceive_step(&mut r, &mut *p, &history, variation, &instruction, 0);
        got.action.unwrap_or_else(|e| panic!("variation {v}: {e}"));
        assert_eq!(
            compare(&r, &got.belief, &truth, &caps, &format!("variation {v}")),
            2
        );
    }
}

#[test]
fn dual_push_buttons_perception_succeeds() {
    perception_succeeds("dual_push_buttons", 0..3);
}

#[test]
fn pick_plate_estimates() {
    estimates_follow_the_expert("pick_plate", 0..3, &[check("plate", Some(PI / 4.0))]);
}

#[test]
fn pick_plate_perception_succeeds() {
    perception_succeeds("pick_plate", 0..3);
}

#[test]
fn lift_tray_estimates() {
    estimates_follow_the_expert("lift_tray", 0..3, &[check("tray", Some(PI))]);
}

#[test]
fn lift_tray_perception_succeeds() {
    perception_succeeds("lift_tray", 0..3);
}

#[test]
fn handover_item_estimates() {
    // The item (item0, of the named colour) at every keypose, the others at the start (which belief body
    // stands for which other cube does not matter to the expert, so only the item is compared by name;
    // the variations draw the colour).
    estimates_follow_the_expert("handover_item", 0..5, &[check("item0", Some(PI / 2.0))]);
}

#[test]
fn handover_item_perception_succeeds() {
    perception_succeeds("handover_item", 0..3);
}

#[test]
fn handover_item_easy_estimates() {
    estimates_follow_the_expert("handover_item_easy", 0..3, &[check("item", Some(PI / 2.0))]);
}

#[test]
fn handover_item_easy_perception_succeeds() {
    perception_succeeds("handover_item_easy", 0..3);
}
