//! `take_tray_out_of_oven` (TO) on real MuJoCo: the oven's placement, the expert, and the success condition
//! against the wrong outcomes (the tray still on the rack, also with the door open and the rack pulled out;
//! the tray out of the oven but still held).

#[macro_use]
mod common;

use common::*;
use nalgebra::{UnitQuaternion, Vector3};
use robot::GraspMode;
use scenes::{ObjKind, SceneWriter};

const TASK: &str = "take_tray_out_of_oven";

common_task_tests!(TASK);

/// The oven's yaw: the model's 52.6° turned by 25° ± 15° (the task's documented range inside RLBench's
/// ±45°).
const YAW_RANGE_DEG: [f64; 2] = [62.6, 92.6];
/// The tray on the rack in the oven's frame [TTM].
const TRAY_IN_OVEN: [f64; 3] = [0.3173, -0.0625, 0.2955];

#[test]
fn randomisation_stays_in_range() {
    let mut r = rig(TASK);
    let (mut lo, mut hi) = (f64::MAX, f64::MIN);
    let mut instructions = std::collections::BTreeSet::new();
    for ep in 0..40 {
        let (variation, instruction) = r.setup_drawn(ep);
        assert_eq!(variation, 0);
        instructions.insert(instruction);
        let q = r.sim.qpos().unwrap();
        let oven = r.free_pose(&q, "oven_joint");
        let yaw = yaw_of(&oven[3..]).to_degrees();
        assert!(
            (YAW_RANGE_DEG[0] - 1e-6..=YAW_RANGE_DEG[1] + 1e-6).contains(&yaw),
            "episode {ep}: oven yaw {yaw}"
        );
        (lo, hi) = (lo.min(yaw), hi.max(yaw));
        assert!(
            (oven[2] - 0.752).abs() < 1e-9,
            "episode {ep}: the oven stands on the table"
        );
        // Door closed (RLBench's 90°), rack in, the tray on the rack at the model's place.
        assert!(
            (q[r.sim.model.jnt_qposadr[r.id(ObjKind::Joint, "oven_door_joint")]]
                - std::f64::consts::FRAC_PI_2)
                .abs()
                < 1e-4,
            "episode {ep}: door"
        );
        assert_eq!(
            q[r.sim.model.jnt_qposadr[r.id(ObjKind::Joint, "oven_tray_joint")]],
            0.0,
            "episode {ep}: rack"
        );
        let tray = r.free_pose(&q, "tray_joint");
        let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw.to_radians());
        let want = Vector3::new(oven[0], oven[1], oven[2]) + rot * Vector3::from(TRAY_IN_OVEN);
        assert!(
            (Vector3::new(tray[0], tray[1], tray[2]) - want).norm() < 1e-6,
            "episode {ep}: tray {tray:?}, want {want:?}"
        );
        // The oven stays on the table.
        assert!(
            oven[1].abs() < 0.55 && oven[0] > -0.5 && oven[0] < 1.1,
            "episode {ep}: oven at {oven:?}"
        );
    }
    // The placement re-samples draws the arms cannot work (the oven within 0.20 of the left's base, the
    // pulled-out tray beyond the left's reach): above about 80° nearly every draw is one, so the accepted
    // yaws spread over the lower part of the drawn range.
    assert!(
        lo < YAW_RANGE_DEG[0] + 5.0 && hi > 72.0,
        "yaws cover only {lo}..{hi}"
    );
    assert!(instructions.len() >= 4, "instructions drawn: {instructions:?}");
}

#[test]
fn the_tray_still_on_the_rack_is_not_success() {
    let mut r = rig(TASK);
    r.setup(0, 0);
    let s = r.state();
    assert!(!r.success(&s), "at the start");
    // Door wide open, nothing else: the tray is still on the rack.
    let door = r.id(ObjKind::Joint, "oven_door_joint");
    SceneWriter::new(&mut r.sim).set_joint(door, 0.0).unwrap();
    r.sim.forward().unwrap();
    r.hold(0.3);
    let s = r.state();
    assert!(!r.success(&s), "door open, tray on the rack");
    // The rack pulled out to its end with the tray on it: the box goes with the rack.
    let rack = r.id(ObjKind::Joint, "oven_tray_joint");
    let tray = r.id(ObjKind::Joint, "tray_joint");
    let q = r.sim.qpos().unwrap();
    let pose = r.free_pose(&q, "tray_joint");
    let oven = r.free_pose(&q, "oven_joint");
    let out = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(oven[3], oven[4], oven[5], oven[6]))
        * -Vector3::x();
    let rot = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(pose[3], pose[4], pose[5], pose[6]));
    let mut w = SceneWriter::new(&mut r.sim);
    w.set_joint(rack, 0.30).unwrap();
    w.place_free(tray, Vector3::new(pose[0], pose[1], pose[2]) + out * 0.30, &rot)
        .unwrap();
    r.sim.forward().unwrap();
    r.hold(0.3);
    let s = r.state();
    assert!(!r.success(&s), "rack out with the tray on it");
    // Positive control: the tray lifted 5 cm off the pulled-out rack, nothing holding it (checked at once).
    let mut w = SceneWriter::new(&mut r.sim);
    w.place_free(
        tray,
        Vector3::new(pose[0], pose[1], pose[2] + 0.05) + out * 0.30,
        &rot,
    )
    .unwrap();
    r.sim.forward().unwrap();
    let s = r.state();
    assert!(r.success(&s), "the tray off the rack and released");
}

/// Runs the expert until the keypose at which the left opens its gripper on the tray, asserting that the task
/// is not a success before it (the tray out of the oven and over the stove, still held); returns whether
/// the release made it one.
fn success_only_at_release(mode: GraspMode, ep: u64) -> bool {
    let mut r = rig_in_mode(TASK, mode);
    r.setup(ep, 0);
    let tray = r.id(ObjKind::Body, "tray");
    let start = r.state().xpos[tray];
    let mut closed = false;
    for step in 0..MAX_KEYPOSES {
        let s = r.state();
        let action = r.expert(&s, step).expect("the expert's plan reaches the release");
        if closed && action.left.gripper_open {
            let now = s.xpos[tray];
            assert!(
                now[2] > start[2] + 0.2,
                "{mode:?} episode {ep}: the tray is carried up ({now:?})"
            );
            return r.execute(&action).1;
        }
        closed |= !action.left.gripper_open;
        let (_, ok) = r.execute(&action);
        assert!(
            !ok,
            "{mode:?} episode {ep}: success at step {step}, with the tray still held"
        );
    }
    panic!("{mode:?} episode {ep}: the left never let go");
}

#[test]
fn the_tray_out_but_still_held_is_not_success() {
    assert!(
        success_only_at_release(GraspMode::Rlbench, 5),
        "letting go over the stove succeeds"
    );
}
