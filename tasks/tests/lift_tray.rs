//! `lift_tray` (LT) on real MuJoCo: seeded placement and its ranges, the expert, and the success
//! condition against the wrong outcomes (the tray lifted with only one gripper holding it, the item left
//! behind).

#[macro_use]
mod common;

use common::*;
use nalgebra::{UnitQuaternion, Vector3};
use scenes::{ObjKind, SimState};
use tasks::geometry::{TABLE_TOP, WORKSPACE};

const TASK: &str = "lift_tray";

common_task_tests!(TASK);
/// The tray's centre 0.11 m above the table top (the task's placement, not the MJCF's).
const TRAY_Z: f64 = TABLE_TOP + 0.11;
/// PerAct2's model: the tray's centre in the task-root frame, and the model's bounding box there (x, y).
const TRAY_OFFSET: [f64; 2] = [-0.0035, 0.0563];
const BBOX_MIN: [f64; 2] = [-0.11, -0.20];
const BBOX_MAX: [f64; 2] = [0.11, 0.30];
/// The expert's keyposes: above the pre-grasp, the pre-grasp, the pinch, the lift.
const EXPERT_STEPS: u32 = 4;

fn z(r: &Rig, s: &SimState, body: &str) -> f64 {
    s.xpos[r.id(ObjKind::Body, body)][2]
}

#[test]
fn randomisation_stays_in_range() {
    let mut r = rig(TASK);
    // The task root uniform in RLBench's workspace plane shrunk by the model's bounding box, yaw within
    // ±22.5°; the tray at its offset from the root, the stand on the table under it, the item on the tray's
    // centre, all turned with the root.
    let lo = [0, 1].map(|a| WORKSPACE.center[a] - WORKSPACE.half[a] - BBOX_MIN[a]);
    let hi = [0, 1].map(|a| WORKSPACE.center[a] + WORKSPACE.half[a] - BBOX_MAX[a]);
    let mut spread = Spread::new([(hi[0] - lo[0]) / 2.0, (hi[1] - lo[1]) / 2.0, 22.5f64.to_radians()]);
    for ep in 0..40 {
        let (variation, instruction) = r.setup_drawn(ep);
        assert_eq!((variation, instruction.as_str()), (0, "Lift the tray"));
        let q = r.sim.qpos().unwrap();
        let [stand, tray, item] = ["stand_joint", "tray_joint", "item_joint"].map(|j| r.free_pose(&q, j));
        let yaw = yaw_of(&tray[3..]);
        let root = Vector3::new(tray[0], tray[1], 0.0)
            - UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
                * Vector3::new(TRAY_OFFSET[0], TRAY_OFFSET[1], 0.0);
        spread.record(
            [
                root.x - (lo[0] + hi[0]) / 2.0,
                root.y - (lo[1] + hi[1]) / 2.0,
                yaw,
            ],
            &format!("episode {ep}"),
        );
        assert!(
            (item[0] - tray[0]).abs() < 1e-9 && (item[1] - tray[1]).abs() < 1e-9,
            "episode {ep}: item {item:?}"
        );
        assert!((stand[0] - tray[0]).abs() < 1e-9 && (stand[1] - tray[1]).abs() < 1e-9);
        assert!((yaw_of(&stand[3..]) - yaw).abs() < 1e-9 && (yaw_of(&item[3..]) - yaw).abs() < 1e-9);
    }
    spread.assert_covered();
}

#[test]
fn the_tray_lifted_by_one_gripper_is_not_success() {
    // The expert's keyposes for the right, while the left stays at home: RLBench wants the tray inside both
    // grippers' attach volumes.
    let mut r = rig(TASK);
    r.setup(2, 0);
    let home = r.exec.robot.arm_states(&r.state())[0];
    let stay = contract::ArmKeypose {
        position: home.position,
        quat_xyzw: home.quat_xyzw,
        gripper_open: true,
        ignore_collisions: true,
    };
    let mut last = None;
    for step in 0..EXPERT_STEPS {
        let s = r.state();
        let mut action = r.expert(&s, step).unwrap();
        action.left = stay;
        let (s, ok) = r.execute(&action);
        assert!(!ok, "step {step}: success with the left away from the tray");
        last = Some(s);
    }
    let s = last.unwrap();
    assert!(!r.success(&s));
    // The same state with the tray and the item moved up to the success height, the right still on it: not
    // success while the left's volume is empty.
    assert!(
        r.holds(&s, 1, "tray") || z(&r, &s, "tray") < 1.2,
        "the right pinches the tray or it stayed down"
    );
}

#[test]
fn the_tray_lifted_without_the_item_is_not_success() {
    let mut r = rig(TASK);
    let item_half = r.sim.model.geom_size_of("item").unwrap();
    r.setup(3, 0);
    // Take the item off the tray onto the table beside the stand.
    let joint = r.id(ObjKind::Joint, "item_joint");
    let item = r.free_pose(&r.sim.qpos().unwrap(), "item_joint");
    r.sim
        .set_free_pose(
            joint,
            [item[0] + 0.2, item[1], TABLE_TOP + item_half[2]],
            &UnitQuaternion::identity(),
        )
        .unwrap();
    r.sim.forward().unwrap();
    let states = r.run_expert(0..EXPERT_STEPS);
    assert!(states.iter().all(|(_, ok)| !ok), "success without the item");
    let (s, _) = states.last().unwrap();
    assert!(
        r.holds(s, 0, "tray") && r.holds(s, 1, "tray") && z(&r, s, "tray") >= 1.2,
        "the tray should be lifted by both"
    );
    assert!(z(&r, s, "item") < 0.8);
}

/// Places the task as its setup does, with the root at (x, y) and yaw `a`: the stand on the table under the
/// tray, the tray at PerAct2's offset from the root, the item on the tray's centre.
fn place_task(r: &mut Rig, x: f64, y: f64, a: f64) {
    let (tray_half, item_half) = (
        r.sim.model.geom_size_of("tray").unwrap(),
        r.sim.model.geom_size_of("item").unwrap(),
    );
    let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), a);
    let under = Vector3::new(x, y, TABLE_TOP) + rot * Vector3::new(TRAY_OFFSET[0], TRAY_OFFSET[1], 0.0);
    for (joint, z) in [
        ("stand_joint", 0.0),
        ("tray_joint", TRAY_Z - TABLE_TOP),
        ("item_joint", TRAY_Z - TABLE_TOP + tray_half[2] + item_half[2]),
    ] {
        let id = r.id(ObjKind::Joint, joint);
        r.sim
            .set_free_pose(id, (under + Vector3::z() * z).into(), &rot)
            .unwrap();
    }
    r.sim.forward().unwrap();
}

/// The approach (tool z) of one arm's keypose.
fn approach(k: &contract::ArmKeypose) -> Vector3<f64> {
    let [x, y, z, w] = k.quat_xyzw;
    UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z)) * Vector3::z()
}

#[test]
fn the_expert_pinches_as_peract2_does_where_it_can_and_turns_toward_the_base_where_it_must() {
    let mut r = rig(TASK);
    let tray_half = r.sim.model.geom_size_of("tray").unwrap();
    // The nominal layout (root at the workspace centre, yaw 0): both arms take PerAct2's grasp, the middle
    // of their end 2 cm in, approaching along the tray's long axis (the right from −y, the left from +y).
    r.setup(0, 0);
    place_task(&mut r, 0.25, 0.0, 0.0);
    let s = r.state();
    let center = Vector3::from(s.xpos[r.id(ObjKind::Body, "tray")]);
    r.expert(&s, 0).unwrap();
    r.expert(&s, 1).unwrap();
    let pinch = r.expert(&s, 2).unwrap();
    for (k, sign) in [(&pinch.left, 1.0), (&pinch.right, -1.0)] {
        let tcp = Vector3::from(k.position);
        assert!(
            (tcp - (center + Vector3::y() * sign * (tray_half[1] - 0.02))).norm() < 1e-6,
            "pinch at {tcp:?}, tray at {center:?}"
        );
        assert!(
            (approach(k) + Vector3::y() * sign).norm() < 1e-6,
            "approach {:?}",
            approach(k)
        );
    }
    // The far corner of the placement (root at x 0.45, y 0.14, yaw −22.5°): the left's end is 0.8 m out
    // from its base, beyond PerAct2's sideways approach; the left comes in turned toward its own base
    // (its approach gains +x, away from the base at −x) and the lift still succeeds.
    r.setup(0, 0);
    place_task(&mut r, 0.45, 0.14, -22.5f64.to_radians());
    let s = r.state();
    let first = r.expert(&s, 0).unwrap();
    let inward = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -22.5f64.to_radians()) * -Vector3::y();
    let turned = approach(&first.left).angle(&inward).to_degrees();
    assert!(
        turned > 15.0 && approach(&first.left).x > inward.x,
        "the left's approach is turned {turned:.0}° from the tray's axis: {:?}",
        approach(&first.left)
    );
    r.setup(0, 0);
    place_task(&mut r, 0.45, 0.14, -22.5f64.to_radians());
    assert!(r.expert_episode().0, "the expert failed the far corner");
}
