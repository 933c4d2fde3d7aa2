//! pick_plate (PP) on real MuJoCo: seeded placement (position only), the expert tilts the plate and lifts
//! it by the raised rim (held by friction, or welded in the rlbench grasp mode), noop does not, and the
//! success check is not fooled by a tilted or barely raised plate.

#[macro_use]
mod common;

use common::*;
use nalgebra::UnitQuaternion;
use robot::GraspMode;
use scenes::ObjKind;

const TASK: &str = "pick_plate";

// Reproducible setup (variation 0 is the only one), a resting scene, the expert succeeds and noop fails.
common_task_tests!(TASK);

/// The table top: the plate rests on it.
/// The plate's centre counts as lifted at this height (world).
const SUCCESS_Z: f64 = 1.0;
/// The plate relative to the task root, and the task's model bounding box in the root frame (x, y), from
/// PerAct2's model (RLBench's `rlbench/task_ttms/bimanual_pick_plate.ttm`; scenes/mjcf/README.md).
const PLATE_OFFSET: [f64; 2] = [-0.03, -0.31];
const BBOX_MIN: [f64; 2] = [-0.19, -0.38];
const BBOX_MAX: [f64; 2] = [0.13, 0.13];

#[test]
fn setup_stays_in_range() {
    let mut r = rig(TASK);
    let plate = r.id(ObjKind::Body, "plate");
    // RLBench's _place_task: the root uniformly in the workspace plane shrunk by the task's bounding box.
    let w = &tasks::geometry::WORKSPACE;
    let range: [(f64, f64); 2] = std::array::from_fn(|a| {
        (
            w.center[a] - w.half[a] - BBOX_MIN[a],
            w.center[a] + w.half[a] - BBOX_MAX[a],
        )
    });
    let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
    for ep in 0..50 {
        assert_eq!(r.setup(ep, 0).1, "pick up the plate");
        let s = r.state();
        // The root inside its range, unrotated; the plate at (−0.03, −0.31) from it, resting on its foot.
        for a in 0..2 {
            let root = s.xpos[plate][a] - PLATE_OFFSET[a];
            assert!(
                root >= range[a].0 - 1e-9 && root <= range[a].1 + 1e-9,
                "episode {ep}: root axis {a} at {root}, outside {:?}",
                range[a]
            );
            lo[a] = lo[a].min(root);
            hi[a] = hi[a].max(root);
        }
        assert_eq!(
            s.xquat[plate],
            [1.0, 0.0, 0.0, 0.0],
            "PerAct2 does not rotate this task"
        );
    }
    for a in 0..2 {
        // The draws spread over most of the range.
        let (mid, half) = (0.5 * (range[a].0 + range[a].1), 0.5 * (range[a].1 - range[a].0));
        assert!(
            lo[a] < mid - 0.6 * half && hi[a] > mid + 0.6 * half,
            "axis {a} covers only {} .. {} of {:?}",
            lo[a],
            hi[a],
            range[a]
        );
    }
    // At rest the plate lies still on its foot.
    r.setup(0, 0);
    let dof = r.sim.model.jnt_dofadr[r.id(ObjKind::Joint, "plate_joint")];
    let z0 = r.state().xpos[plate][2];
    r.hold(1.0);
    let s = r.state();
    assert!((s.xpos[plate][2] - z0).abs() < 5e-4, "the plate settles in place");
    assert!(
        s.qvel[dof..dof + 6].iter().all(|v| v.abs() < 1e-3),
        "the plate comes to rest"
    );
}

#[test]
fn success_wants_the_plate_lifted_not_just_tilted() {
    let mut r = rig(TASK);
    let (plate, joint) = (r.id(ObjKind::Body, "plate"), r.id(ObjKind::Joint, "plate_joint"));
    // The expert without its lift: the rim pressed, grasped and the left hand withdrawn.
    r.setup(1, 0);
    let states = r.run_expert(0..4);
    assert!(states.iter().all(|(_, ok)| !ok), "success before the lift");
    let (s, _) = states.last().unwrap();
    let [qw, qx, qy, qz] = s.xquat[plate];
    let tilt = 2.0 * (qx * qx + qy * qy).sqrt().atan2((qw * qw + qz * qz).sqrt());
    assert!(
        tilt > 10f64.to_radians(),
        "the plate is tilted up ({} deg)",
        tilt.to_degrees()
    );
    // The plate's centre just under and just over 1.0 m (set directly; evaluated before it falls).
    let mut at = |zc: f64| {
        r.sim
            .set_free_pose(joint, [0.25, -0.3, zc], &UnitQuaternion::identity())
            .unwrap();
        r.sim.forward().unwrap();
        let s = r.state();
        r.success(&s)
    };
    assert!(!at(0.99), "plate centre at 0.99 m");
    assert!(at(1.005), "plate centre at 1.005 m");
}

#[test]
fn the_right_hand_keeps_the_plate_in_both_grasp_modes() {
    // By friction alone (physical), and welded at the right's close on the raised rim (rlbench: the rim is
    // inside the attach volume); either way the lifted plate stays up a second after the success.
    for mode in [GraspMode::Physical, GraspMode::Rlbench] {
        let mut r = rig_in_mode(TASK, mode);
        let plate = r.id(ObjKind::Body, "plate");
        for ep in 4..6 {
            r.setup(ep, 0);
            let (ok, _) = r.expert_episode();
            assert!(ok, "{mode:?} episode {ep}: the expert failed");
            r.hold(1.0);
            let z = r.state().xpos[plate][2];
            assert!(
                z > SUCCESS_Z - 0.01,
                "{mode:?} episode {ep}: the plate dropped to {z}"
            );
        }
    }
}
