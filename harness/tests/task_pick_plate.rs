//! pick_plate (PP) on real MuJoCo: seeded placement (position only), the expert tilts the plate and lifts
//! it by the raised rim, noop does not, and the success check is not fooled by a tilted or barely raised
//! plate.

mod tasks_common;

use scenes::ObjKind;
use tasks_common::{assert_oracle_succeeds_and_noop_fails, assert_setup_reproducible, offset_from_center, Bench};

const TABLE_Z: f64 = 0.752;

#[test]
fn setup_is_reproducible_and_stays_in_range() {
    let mut b = Bench::new("pick_plate");
    assert_setup_reproducible(&mut b, 0);
    let plate = b.id(ObjKind::Body, "plate");
    for ep in 0..50 {
        assert_eq!(b.start(ep, 0).instruction, "pick up the plate");
        let s = b.state();
        let [x, y] = offset_from_center(&s, plate);
        // The root within ±0.1 m of the task centre, unrotated; the plate at (−0.03, −0.31) from it.
        assert!((x + 0.03).abs() <= 0.1 + 1e-9 && (y + 0.31).abs() <= 0.1 + 1e-9, "episode {ep}: ({x}, {y})");
        assert!((s.xpos[plate][2] - (TABLE_Z + 0.008)).abs() < 1e-9);
        assert_eq!(s.xquat[plate], [1.0, 0.0, 0.0, 0.0], "PerAct2 does not rotate this task");
    }
    // At rest the plate lies still on its foot.
    b.start(0, 0);
    let dof = b.sim.model.jnt_dofadr[b.id(ObjKind::Joint, "plate_joint")];
    let z0 = b.state().xpos[plate][2];
    b.hold(1.0);
    let s = b.state();
    assert!((s.xpos[plate][2] - z0).abs() < 5e-4, "the plate settles in place");
    assert!(s.qvel[dof..dof + 6].iter().all(|v| v.abs() < 1e-3), "the plate comes to rest");
}

#[test]
fn expert_succeeds_and_noop_fails() {
    assert_oracle_succeeds_and_noop_fails("pick_plate", 3);
}

#[test]
fn success_wants_the_plate_lifted_not_just_tilted() {
    let mut b = Bench::new("pick_plate");
    let (plate, joint) = (b.id(ObjKind::Body, "plate"), b.id(ObjKind::Joint, "plate_joint"));
    // The expert without its lift: the rim pressed, grasped and the left hand withdrawn.
    b.start(1, 0);
    assert!(!b.run_expert_steps(4), "success before the lift");
    let s = b.state();
    let [w, x, y, z] = s.xquat[plate];
    let tilt = 2.0 * (x * x + y * y).sqrt().atan2((w * w + z * z).sqrt());
    assert!(tilt > 10f64.to_radians(), "the plate is tilted up ({} deg)", tilt.to_degrees());
    // The plate's centre just under and just over 1.0 m (set directly; evaluated before it falls).
    let mut at = |zc: f64| {
        b.sim.set_free_pose(joint, [0.25, -0.3, zc], [1.0, 0.0, 0.0, 0.0]).unwrap();
        b.sim.forward().unwrap();
        let s = b.state();
        b.task.success(&s)
    };
    assert!(!at(0.99), "plate centre at 0.99 m");
    assert!(at(1.005), "plate centre at 1.005 m");
}
