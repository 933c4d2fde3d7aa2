//! The perception policy's estimators on real MuJoCo (rendered views: clean depth, segmentation, the
//! harness's default cameras front, wrist_left and wrist_right at 256²): every field of each task's
//! estimate against the oracle's reading of the true state, at the start and along the expert's own
//! episode (tolerances in `perceiving`); episodes driven by the expert on the estimates alone succeed; what
//! the views do not show is `Unknown`, never a setup value.

mod perceiving;

use nalgebra::{UnitQuaternion, Vector3};
use perceiving::*;
use scenes::ObjKind;

/// Every registered task has an estimator: on its first views each fills every field its expert reads,
/// from which the expert makes a first keypose.
#[test]
fn every_task_has_an_estimator() {
    for spec in tasks::REGISTRY {
        let (mut r, mut p) = perceiving(spec.name);
        let (variation, instruction) = r.setup(0, 0);
        let history = [r.exec.robot.arm_states(&r.state()); 3];
        let got = perceive_step(&mut r, &mut *p, &history, variation, &instruction, 0);
        let fields = got.fields.unwrap_or_else(|e| panic!("{}: {e}", spec.name));
        assert_fields_match(&fields, &r.task.expert_fields(&r.state()), &[], spec.name);
        got.action
            .unwrap_or_else(|e| panic!("{}: {e}", spec.name))
            .unwrap_or_else(|| panic!("{}: no first keypose", spec.name));
    }
}

/// Moves a free body far below the table (out of every camera's view).
fn hide(r: &mut Rig, joint: &str) {
    let j = r.id(ObjKind::Joint, joint);
    r.sim
        .set_free_pose(j, [0.0, 0.0, -5.0], &UnitQuaternion::identity())
        .unwrap();
    r.sim.forward().unwrap();
}

#[test]
fn an_object_out_of_view_is_unknown_not_its_setup_pose() {
    // lift_ball: the ball out of view, at the first keypose and at a later one.
    let (mut r, mut p) = perceiving("lift_ball");
    let (variation, instruction) = r.setup(0, 0);
    let history = [r.exec.robot.arm_states(&r.state()); 3];
    let seen = perceive_step(&mut r, &mut *p, &history, variation, &instruction, 0);
    assert!(seen.fields.is_ok());
    hide(&mut r, "ball_joint");
    for step in [0, 2] {
        let got = perceive_step(&mut r, &mut *p, &history, variation, &instruction, step);
        let err = got.fields.unwrap_err();
        assert!(err.to_string().contains("the ball"), "{err}");
        assert!(got.action.is_err());
    }
    // push_box: the target marker, which the estimator fits once at the start, out of view then.
    let (mut r, mut p) = perceiving("push_box");
    let (variation, instruction) = r.setup(0, 0);
    hide(&mut r, "target_joint");
    let history = [r.exec.robot.arm_states(&r.state()); 3];
    let got = perceive_step(&mut r, &mut *p, &history, variation, &instruction, 0);
    let err = got.fields.unwrap_err();
    assert!(err.to_string().contains("the target marker"), "{err}");
}

#[test]
fn lift_ball_estimates() {
    estimates_follow_the_expert("lift_ball", 0..3, &[]);
}

#[test]
fn lift_ball_perception_succeeds() {
    perception_succeeds("lift_ball", 0..3);
}

#[test]
fn push_box_estimates() {
    estimates_follow_the_expert("push_box", 0..3, &[]);
}

#[test]
fn push_box_perception_succeeds() {
    perception_succeeds("push_box", 0..3);
}

/// The comparison fails on a wrong estimate: a field 4 mm off, a push axis turned 3°, an unknown one.
#[test]
fn the_field_comparison_fails_on_a_wrong_estimate() {
    use tasks::expert::{Field, Value};
    let p = Vector3::new(0.1, 0.2, 0.8);
    let truth = [Field::new("ball", Value::Point(p))];
    assert_fields_match(&truth, &truth, &[], "same");
    let off = [Field::new(
        "ball",
        Value::Point(p + Vector3::new(0.004, 0.0, 0.0)),
    )];
    assert!(std::panic::catch_unwind(|| assert_fields_match(&off, &truth, &[], "off")).is_err());
    assert_fields_match(&off, &truth, &[("ball", 0.005)], "loosened");
    let unknown = [Field::new("ball", Value::Unknown)];
    assert!(std::panic::catch_unwind(|| assert_fields_match(&unknown, &truth, &[], "unknown")).is_err());
    let dir = |a: f64| {
        Field::new(
            "axis",
            Value::Direction {
                dir: Vector3::new(a.cos(), a.sin(), 0.0),
                signless: false,
            },
        )
    };
    assert!(field_error(&dir(0.03), &dir(0.0), &[]).0 < 1.0);
    assert!(field_error(&dir(0.06), &dir(0.0), &[]).0 > 1.0);
}
