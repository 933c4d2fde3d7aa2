//! The estimators of take_tray_out_of_oven (TO), put_bottle_in_fridge (BF) and put_item_in_drawer (ID) on
//! real MuJoCo (rendered views: clean depth, segmentation, the harness's default cameras front, wrist_left
//! and wrist_right at 256²): every field of each task's estimate against the oracle's reading of the true
//! state along the expert's own episode (tolerances in `perceiving`, the looser ones with their reasons
//! here); episodes driven by the expert on the estimates alone succeed; what the views do not show is
//! `Unknown`, never a setup value; the joints' values at the start come from the views, not from the task's
//! knowledge that they start closed.

mod perceiving;

use contract::ArmState;
use nalgebra::UnitQuaternion;
use perceiving::*;
use policy::perception::joints::{fit_joint, fixed_in_parent, visible_geoms, Jointed};
use policy::perception::shapes::Shape;
use policy::perception::view::Seen;
use policy::perception::Perceiver;
use scenes::{ObjKind, SceneWriter};
use tasks::expert::{Field, Value};

/// A door's handle: the hinge's 1° at the handle's 0.29–0.32 m from it (TO, BF) moves it by 5 mm.
const HANDLE_ON_HINGE_TOL: f64 = 0.005;

/// Moves a free body far below the table (out of every camera's view).
fn hide(r: &mut Rig, joint: &str) {
    let j = r.id(ObjKind::Joint, joint);
    r.sim
        .set_free_pose(j, [0.0, 0.0, -5.0], &UnitQuaternion::identity())
        .unwrap();
    r.sim.forward().unwrap();
}

/// Episode `ep` driven by the expert on the true state through keypose `last` (the perceiver seeing each
/// keypose first, as it would in the episode); returns the proprioception history after it.
fn drive(r: &mut Rig, p: &mut dyn Perceiver, ep: u64, last: u32) -> ([[ArmState; 2]; 3], u32, String) {
    let (variation, instruction) = r.setup_drawn(ep);
    let mut history = [r.exec.robot.arm_states(&r.state()); 3];
    for step in 0..=last {
        let truth = r.state();
        let got = perceive_step(r, p, &history, variation, &instruction, step);
        got.fields
            .unwrap_or_else(|e| panic!("episode {ep} step {step}: {e}"));
        let action = r.expert(&truth, step).expect("the expert's plan goes on");
        r.execute(&action);
        history = [history[1], history[2], r.exec.robot.arm_states(&r.state())];
    }
    (history, variation, instruction)
}

fn field<'a>(fields: &'a [Field], name: &str) -> &'a Value {
    &fields
        .iter()
        .find(|f| f.name == name)
        .unwrap_or_else(|| panic!("no field {name}"))
        .value
}

#[test]
fn take_tray_out_of_oven_estimates() {
    use tasks::take_tray_out_of_oven::{L_GRASP, L_PRE};
    // The handle within 5 mm (the hinge's 1° at its distance from the hinge). The tray (its front edge
    // toward the oven's mouth: no symmetry counted):
    // - within 8 mm, not 3, before the left's pre-grasp: no camera shows the tray inside the oven from
    //   keypose 1 until the left's approach (keypose L_ABOVE, where the expert first reads it), and the
    //   estimate is where it was last seen (keypose 0); the door's opening shifts it (measured 6.4 mm at the
    //   approach of test episode 2). The approach stands 12 cm above it, and the pre-grasp and grasp that
    //   follow see it (the wrist camera looks in), fitted to 3 mm.
    // - within 13 mm, not 3, after the grasp, where the expert no longer reads it (the pull and the carry
    //   are offsets from the grasp it fixed): the tray slips about 1 cm in the hand as the left raises it,
    //   and at the raise's end the views show only the middle of its top face, along which its fit slides
    //   freely, so the tracking that carries the last fit with the hand keeps that error (measured 12.6 mm
    //   at keypose 19 of test episode 1; the next keypose, showing its edges, is fitted to 0.1 mm).
    estimates_follow_the_expert_loosened_at("take_tray_out_of_oven", 0..3, &|step| {
        let mut l = vec![("handle", HANDLE_ON_HINGE_TOL)];
        if step < L_PRE {
            l.push(("tray", 0.008));
        } else if step > L_GRASP {
            l.push(("tray", 0.013));
        }
        l
    });
}

#[test]
fn take_tray_out_of_oven_perception_succeeds() {
    perception_succeeds("take_tray_out_of_oven", 0..3);
}

#[test]
fn put_bottle_in_fridge_estimates() {
    // The handle within 5 mm (the hinge's 1° at its distance from the hinge).
    estimates_follow_the_expert("put_bottle_in_fridge", 0..3, &[("handle", HANDLE_ON_HINGE_TOL)]);
}

#[test]
fn put_bottle_in_fridge_perception_succeeds() {
    perception_succeeds("put_bottle_in_fridge", 0..3);
}

#[test]
fn put_item_in_drawer_estimates() {
    // Six episodes: every drawer twice (the variation is drawn from the episode's seed).
    estimates_follow_the_expert("put_item_in_drawer", 0..6, &[]);
}

#[test]
fn put_item_in_drawer_perception_succeeds() {
    perception_succeeds("put_item_in_drawer", 0..3);
}

/// TO: a tray hidden after the left has taken it is unknown, not the rack's place from the setup (nor its
/// last fit: it moves with the hand); asked for its grasp then, the expert fails naming the tray. Before
/// any touch a hidden tray is where it was last seen (the documented use of memory and the prior).
#[test]
fn a_tray_out_of_view_after_the_touch_is_unknown_not_its_setup_pose() {
    use tasks::take_tray_out_of_oven::{L_GRASP, L_LIFT};
    let (mut r, mut p) = perceiving("take_tray_out_of_oven");
    // Past the touch: the left closed on the tray at L_GRASP and lifted it at L_LIFT.
    let (history, variation, instruction) = drive(&mut r, &mut *p, 0, L_LIFT);
    let seen = perceive_step(&mut r, &mut *p, &history, variation, &instruction, L_LIFT + 1);
    assert!(
        matches!(field(&seen.fields.unwrap(), "tray"), Value::Pose { .. }),
        "the held tray, in view, is fitted"
    );
    hide(&mut r, "tray_joint");
    let got = perceive_step(&mut r, &mut *p, &history, variation, &instruction, L_LIFT + 1);
    let fields = got.fields.unwrap();
    assert_eq!(field(&fields, "tray"), &Value::Unknown);
    assert!(
        matches!(field(&fields, "door angle"), Value::Angle(_)),
        "the rest is still seen"
    );
    assert!(got.action.is_ok(), "the expert does not read the tray there");
    let got = perceive_step(&mut r, &mut *p, &history, variation, &instruction, L_GRASP);
    let err = got.action.unwrap_err();
    assert!(err.to_string().contains("the tray"), "{err}");

    // Before any touch: hidden at the first keypose, the tray is on the rack where the model places it.
    let (mut r, mut p) = perceiving("take_tray_out_of_oven");
    let (variation, instruction) = r.setup(0, 0);
    let truth = r.task.expert_fields(&r.state());
    hide(&mut r, "tray_joint");
    let history = [r.exec.robot.arm_states(&r.state()); 3];
    let got = perceive_step(&mut r, &mut *p, &history, variation, &instruction, 0);
    assert_fields_match(
        &got.fields.unwrap(),
        &truth,
        &[("handle", HANDLE_ON_HINGE_TOL)],
        "untouched",
    );
}

/// BF and ID: the object the expert picks, hidden at the start, is unknown (the expert fails naming it),
/// and hidden once a gripper holds it, unknown too (not its last fit).
#[test]
fn a_bottle_or_item_out_of_view_is_unknown() {
    for (task, joint, what, grasped) in [
        ("put_bottle_in_fridge", "bottle_joint", "the bottle", 3),
        ("put_item_in_drawer", "item_joint", "the item", 2),
    ] {
        let (mut r, mut p) = perceiving(task);
        let (variation, instruction) = r.setup(0, 0);
        hide(&mut r, joint);
        let history = [r.exec.robot.arm_states(&r.state()); 3];
        let got = perceive_step(&mut r, &mut *p, &history, variation, &instruction, 0);
        let name = what.trim_start_matches("the ");
        assert_eq!(field(&got.fields.unwrap(), name), &Value::Unknown, "{task}");
        let err = got.action.unwrap_err();
        assert!(err.to_string().contains(what), "{task}: {err}");

        // Held (the gripper closed on it at the keypose before `grasped`).
        let (history, variation, instruction) = drive(&mut r, &mut *p, 0, grasped - 1);
        hide(&mut r, joint);
        let got = perceive_step(&mut r, &mut *p, &history, variation, &instruction, grasped);
        assert_eq!(field(&got.fields.unwrap(), name), &Value::Unknown, "{task}");
    }
}

/// The joints at the start come from the views: a door or drawer that starts open (which no episode of
/// the original tasks does) is seen open, every field matching the oracle's reading.
#[test]
fn a_joint_that_starts_open_is_seen_open() {
    for (task, joint, q, loosen) in [
        (
            "take_tray_out_of_oven",
            "oven_door_joint",
            60f64.to_radians(),
            &[("handle", HANDLE_ON_HINGE_TOL)][..],
        ),
        (
            "put_bottle_in_fridge",
            "top_joint",
            35f64.to_radians(),
            &[("handle", HANDLE_ON_HINGE_TOL)][..],
        ),
        ("put_item_in_drawer", "", 0.12, &[][..]),
    ] {
        let (mut r, mut p) = perceiving(task);
        for ep in 0..3 {
            let (variation, instruction) = r.setup_drawn(ep);
            let joint = if joint.is_empty() {
                format!(
                    "drawer_joint_{}",
                    tasks::put_item_in_drawer::OPTIONS[variation as usize]
                )
            } else {
                joint.to_string()
            };
            let j = r.id(ObjKind::Joint, &joint);
            SceneWriter::new(&mut r.sim).set_joint(j, q).unwrap();
            r.sim.forward().unwrap();
            let history = [r.exec.robot.arm_states(&r.state()); 3];
            let got = perceive_step(&mut r, &mut *p, &history, variation, &instruction, 0);
            let what = format!("{task} episode {ep}, {joint} at {q:.3}");
            let fields = got.fields.unwrap_or_else(|e| panic!("{what}: {e}"));
            assert_fields_match(&fields, &r.task.expert_fields(&r.state()), loosen, &what);
        }
    }
}

/// The doors' hinge scans at the start fix the angle alone: the scan's answer is the same whichever end of
/// the hinge's range breaks its ties, so the task's "starts closed" (the estimators' tie-breaker at the
/// start) decides nothing there. (ID's drawer scan is ambiguous at some placements, where only a side's
/// edge of the closed drawer shows: measured at 3 of 20 episodes; there the prior decides, as its module
/// says.)
#[test]
fn the_doors_hinge_scans_at_the_start_are_unambiguous() {
    for (task, body, parent) in [
        ("take_tray_out_of_oven", "oven_door", "oven"),
        ("put_bottle_in_fridge", "door_top", "fridge"),
    ] {
        let (mut r, mut p) = perceiving(task);
        let m = r.sim.model.clone();
        let b = r.id(ObjKind::Body, body);
        let hinge = Jointed::of_body(&m, b).unwrap();
        let geoms = visible_geoms(&m, b, &[]);
        let shape = Shape::of_geoms(&m, &geoms).unwrap();
        for ep in 0..6 {
            let (variation, instruction) = r.setup_drawn(ep);
            let history = [r.exec.robot.arm_states(&r.state()); 3];
            let fields = perceive_step(&mut r, &mut *p, &history, variation, &instruction, 0)
                .fields
                .unwrap();
            let Value::Angle(q) = *field(&fields, "door angle") else {
                panic!("an angle")
            };
            // The door's parent as the estimator has it: the oven's fitted pose, the fridge's layout.
            let parent = match field(&fields, parent) {
                Value::Pose { pose, .. } => *pose,
                _ => panic!("a pose"),
            };
            if task == "put_bottle_in_fridge" {
                assert_eq!(parent, fixed_in_parent(&m, r.id(ObjKind::Body, "fridge")));
            }
            let v = views(&mut r);
            let seen = Seen {
                views: &v,
                proprio: &history,
                variation,
                instruction: &instruction,
            };
            let sightings = seen.sightings(&geoms);
            for prior in hinge.range {
                let (from_end, _) = fit_joint(
                    &shape,
                    &sightings,
                    &|x| parent * hinge.in_parent(x),
                    hinge.range,
                    121,
                    prior,
                );
                assert!(
                    (from_end - q).abs() < 1e-4,
                    "{task} episode {ep}: {from_end} with ties to {prior}, {q} estimated"
                );
            }
        }
    }
}
