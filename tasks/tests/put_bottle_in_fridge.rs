//! `put_bottle_in_fridge` (BF) on real MuJoCo: the bottle's placement in RLBench's `fridge_root` plane, the
//! expert, and the success condition against the wrong outcomes (the bottle in the fridge but still held,
//! the bottle on the lower shelf).

#[macro_use]
mod common;

use common::*;
use nalgebra::{UnitQuaternion, Vector3};
use robot::GraspMode;
use scenes::{ObjKind, SceneWriter};

const TASK: &str = "put_bottle_in_fridge";

common_task_tests!(TASK);

/// RLBench's `fridge_root` [TTM]: a 0.45 × 0.225 plane at yaw 45°, set to world (0.05, −0.275).
const PLANE_CENTER: [f64; 2] = [0.05, -0.275];
const PLANE_HALF: [f64; 2] = [0.225, 0.1125];
/// The bottle's origin (the middle of its 0.155 height) when it stands on the table top.
const STANDING_Z: f64 = 0.750 + 0.0775;

#[test]
fn randomisation_stays_in_range() {
    let mut r = rig(TASK);
    let radius = r.sim.model.geom_size_of("bottle_body").unwrap()[0];
    let c = std::f64::consts::FRAC_1_SQRT_2;
    let mut spread = Spread::new([PLANE_HALF[0], PLANE_HALF[1], std::f64::consts::PI]);
    let mut instructions = std::collections::BTreeSet::new();
    for ep in 0..40 {
        let (variation, instruction) = r.setup_drawn(ep);
        assert_eq!(variation, 0);
        instructions.insert(instruction);
        let q = r.sim.qpos().unwrap();
        let bottle = r.free_pose(&q, "bottle_joint");
        // In the plane's frame (turned 45°), inside it by the bottle's radius at any yaw.
        let (dx, dy) = (bottle[0] - PLANE_CENTER[0], bottle[1] - PLANE_CENTER[1]);
        let (u, v) = (c * (dx + dy), c * (dy - dx));
        assert!(
            u.abs() <= PLANE_HALF[0] - radius + 1e-9 && v.abs() <= PLANE_HALF[1] - radius + 1e-9,
            "episode {ep}: bottle at {bottle:?}"
        );
        assert!(
            (bottle[2] - STANDING_Z).abs() < 1e-9,
            "episode {ep}: the bottle stands on the table"
        );
        let up = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            bottle[3], bottle[4], bottle[5], bottle[6],
        )) * Vector3::z();
        assert!(up.z > 1.0 - 1e-9, "episode {ep}: upright");
        spread.record([u, v, yaw_of(&bottle[3..])], &format!("episode {ep}"));
        // Both doors closed at the start.
        for door in ["top_joint", "bottom_joint"] {
            assert_eq!(
                q[r.sim.model.jnt_qposadr[r.id(ObjKind::Joint, door)]],
                0.0,
                "episode {ep}: {door}"
            );
        }
    }
    assert!(instructions.len() >= 3, "instructions drawn: {instructions:?}");
    spread.assert_covered();
}

/// Runs the expert until the keypose at which the left opens its gripper on the bottle (its release),
/// asserting that the task is not yet a success before it; returns whether the release made it one.
fn success_only_at_release(mode: GraspMode, ep: u64) -> bool {
    let mut r = rig_in_mode(TASK, mode);
    r.setup(ep, 0);
    let bottle = r.id(ObjKind::Body, "bottle");
    let mut closed = false;
    for step in 0..MAX_KEYPOSES {
        let s = r.state();
        let action = r.expert(&s, step).expect("the expert's plan reaches the release");
        if closed && action.left.gripper_open {
            // The bottle is in the fridge, in the left's closed hand: not yet a success.
            let inside = s.xpos[bottle];
            assert!(
                inside[2] > 1.1,
                "{mode:?} episode {ep}: the bottle is carried into the fridge ({inside:?})"
            );
            return r.execute(&action).1;
        }
        closed |= !action.left.gripper_open;
        let (_, ok) = r.execute(&action);
        assert!(
            !ok,
            "{mode:?} episode {ep}: success at step {step}, with the bottle still held"
        );
    }
    panic!("{mode:?} episode {ep}: the left never let go");
}

#[test]
fn the_bottle_in_the_fridge_still_held_is_not_success() {
    assert!(
        success_only_at_release(GraspMode::Rlbench, 5),
        "letting go in the fridge succeeds"
    );
    assert!(
        success_only_at_release(GraspMode::Physical, 6),
        "letting go in the fridge succeeds"
    );
}

#[test]
fn the_bottle_on_the_lower_shelf_is_not_success() {
    let mut r = rig(TASK);
    r.setup(0, 0);
    let joint = r.id(ObjKind::Joint, "bottle_joint");
    let fridge = r.state().xpos[r.id(ObjKind::Body, "fridge")];
    // On a shelf, upright, 2 cm behind the base's centre (fridge frame x = depth, turned 45°).
    let on_shelf = |r: &mut Rig, shelf_top: f64| {
        let c = std::f64::consts::FRAC_1_SQRT_2;
        let p = Vector3::new(
            fridge[0] + 0.02 * c,
            fridge[1] + 0.02 * c,
            0.752 + shelf_top + 0.0775 + 0.001,
        );
        SceneWriter::new(&mut r.sim)
            .place_free(joint, p, &UnitQuaternion::identity())
            .unwrap();
        r.sim.forward().unwrap();
        r.hold(0.3);
        let s = r.state();
        r.success(&s)
    };
    // shelf2 (the bottom door's compartment, top at 0.0394) and shelf1 (top at 0.3794): only the middle
    // shelf's box counts. Nothing is held in either.
    assert!(!on_shelf(&mut r, 0.0394), "the bottle on the lower shelf");
    assert!(
        on_shelf(&mut r, 0.3794),
        "the bottle on the middle shelf, released"
    );
}

/// Bottles at the far −y end of the plane, where the pick approach turns 30° or more (seed 9191's episodes
/// 5, 19, 38, 43, 51, 65 and 98, which the 45° turn's move in to the grasp lost): the whole expert succeeds.
#[test]
fn bottles_at_the_far_end_are_put_in() {
    let mut r = rig(TASK);
    let spots = [
        (-0.050, -0.430),
        (-0.084, -0.397),
        (-0.069, -0.397),
        (-0.052, -0.413),
        (-0.085, -0.407),
        (-0.047, -0.412),
        (-0.076, -0.404),
    ];
    for (x, y) in spots {
        r.setup(0, 0);
        let joint = r.id(ObjKind::Joint, "bottle_joint");
        SceneWriter::new(&mut r.sim)
            .place_free(joint, Vector3::new(x, y, STANDING_Z), &UnitQuaternion::identity())
            .unwrap();
        r.sim.forward().unwrap();
        let (ok, keyposes) = r.expert_episode();
        assert!(
            ok,
            "the bottle at ({x}, {y}): no success after {keyposes} keyposes"
        );
    }
}
