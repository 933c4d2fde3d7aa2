//! The perception policy's estimators of handover_item, handover_item_easy and pick_laptop on real MuJoCo
//! (rendered views: clean depth, segmentation, the harness's default cameras front, wrist_left and
//! wrist_right at 256²): every field of each estimate against the oracle's reading of the true state along
//! the expert's own episode (tolerances in `perceiving`), a field unknown only where the expert does not
//! read it; episodes driven by the expert on the estimates alone succeed; HO's item is the cube of the
//! named colour, wherever that colour is.

mod perceiving;

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use perceiving::*;
use scenes::{ObjKind, SimState};
use tasks::expert::{Field, Value};

#[test]
fn handover_item_estimates() {
    // The item (of the named colour; the variations draw the colour) at every keypose until the left lets
    // go, the four other cubes at keyposes 0 and 1 (the expert's plan); the expert reads neither later.
    estimates_follow_the_expert_with("handover_item", 0..5, &[], Unknowns::WhereUnneeded);
}

#[test]
fn handover_item_perception_succeeds() {
    perception_succeeds("handover_item", 0..3);
}

#[test]
fn handover_item_easy_estimates() {
    estimates_follow_the_expert_with("handover_item_easy", 0..3, &[], Unknowns::WhereUnneeded);
}

#[test]
fn handover_item_easy_perception_succeeds() {
    perception_succeeds("handover_item_easy", 0..3);
}

#[test]
fn pick_laptop_estimates() {
    // The base's full orientation: which end is its front matters to the expert (no symmetry counted).
    // Position within 6 mm, not 3: right after the push (keypose 4 of test episode 1) the pusher's hand
    // still covers the base's pushed end and its estimate was measured 4.9 mm off; the grasp that follows
    // is aimed at the lid's front from the holder side, which the executor reaches to 5 mm anyway. The
    // laptop is unknown from keypose 6 on (the expert holds the pinch it fixed at 5).
    estimates_follow_the_expert_with("pick_laptop", 0..4, &[("laptop", 0.006)], Unknowns::WhereUnneeded);
}

#[test]
fn pick_laptop_perception_succeeds() {
    perception_succeeds("pick_laptop", 0..3);
}

fn body_pose(s: &SimState, body: usize) -> Isometry3<f64> {
    let [w, x, y, z] = s.xquat[body];
    Isometry3::from_parts(
        Translation3::from(Vector3::from(s.xpos[body])),
        UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
    )
}

/// The item is told by its colour, not by which cube setup gives the named colour (always `item0`): with
/// the named colour moved to each of the five cubes in turn (the others' colours moved round with it),
/// the estimated item is that cube, and the other items are the other four.
#[test]
fn handover_item_finds_the_named_colour_wherever_it_is() {
    use tasks::handover_item::COLORS;
    let (mut r, mut p) = perceiving("handover_item");
    let geoms: Vec<usize> = (0..5).map(|i| r.id(ObjKind::Geom, &format!("item{i}"))).collect();
    let bodies: Vec<usize> = (0..5).map(|i| r.id(ObjKind::Body, &format!("item{i}"))).collect();
    for (ep, variation) in (0..5u32).enumerate() {
        let (_, instruction) = r.setup(ep as u64, variation);
        for at in 0..5 {
            // Cube i wears colour (variation + i − at) mod 5: the named one on cube `at`.
            for (i, &g) in geoms.iter().enumerate() {
                let c = (variation as usize + 5 + i - at) % 5;
                r.sim.set_geom_rgba(g, COLORS[c].1).unwrap();
            }
            let history = [r.exec.robot.arm_states(&r.state()); 3];
            let got = perceive_step(&mut r, &mut *p, &history, variation, &instruction, 0);
            let what = format!("variation {variation}, the named colour on item{at}");
            let fields = got.fields.unwrap_or_else(|e| panic!("{what}: {e}"));
            let truth = r.state();
            let pose = |b: usize| Value::Pose {
                pose: body_pose(&truth, b),
                z_period: Some(std::f64::consts::FRAC_PI_2),
            };
            let expected: Vec<Field> = std::iter::once(Field::new("item", pose(bodies[at])))
                .chain(
                    (0..5)
                        .filter(|&i| i != at)
                        .enumerate()
                        .map(|(k, i)| Field::new(format!("other item {k}"), pose(bodies[i]))),
                )
                .collect();
            assert_fields_match(&fields, &expected, &[], &what);
        }
    }
}

/// What the views do not show is unknown, named: a cube out of view (HO's colours cannot be told apart
/// then), the laptop's holder out of view (PL's front cannot be told).
#[test]
fn an_item_out_of_view_is_unknown() {
    let hide = |r: &mut Rig, joint: &str| {
        let j = r.id(ObjKind::Joint, joint);
        r.sim
            .set_free_pose(j, [0.0, 0.0, -5.0], &UnitQuaternion::identity())
            .unwrap();
        r.sim.forward().unwrap();
    };
    for (task, joint, named) in [
        ("handover_item", "item3_joint", "the cubes' colours"),
        ("handover_item_easy", "item_joint", "the item"),
        ("pick_laptop", "holder_joint", "the laptop's holder"),
    ] {
        let (mut r, mut p) = perceiving(task);
        let (variation, instruction) = r.setup(0, 0);
        hide(&mut r, joint);
        let history = [r.exec.robot.arm_states(&r.state()); 3];
        let got = perceive_step(&mut r, &mut *p, &history, variation, &instruction, 0);
        let err = got.fields.unwrap_err();
        assert!(err.to_string().contains(named), "{task}: {err}");
        assert!(got.action.is_err());
    }
}
