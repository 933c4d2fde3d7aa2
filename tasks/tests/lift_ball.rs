//! lift_ball (LB) on real MuJoCo: seeded placement in range, the expert squeezes the ball between the
//! grippers and lifts it in its four keyposes, noop does not, and the success check wants the ball's
//! centre at 0.95 m, not a squeeze that leaves it on the table.

#[macro_use]
mod common;

use common::*;
use nalgebra::{UnitQuaternion, Vector3};
use scenes::ObjKind;
use tasks::geometry::{TABLE_TOP, WORKSPACE};

const TASK: &str = "lift_ball";

// Reproducible setup (variation 0 is the only one), a resting scene, the expert succeeds and noop fails.
common_task_tests!(TASK);

/// PerAct2's model: the task's bounding box in the root frame (x, y), and the ball's offset from the root.
const BBOX_MIN: [f64; 2] = [-0.18, -0.35];
const BBOX_MAX: [f64; 2] = [0.13, 0.25];
const BALL_OFFSET: [f64; 2] = [-0.025, -0.05];

#[test]
fn setup_stays_in_range() {
    let mut r = rig(TASK);
    let ball = r.id(ObjKind::Body, "ball");
    // Randomisation stays in range: the root (the ball at PerAct2's offset from it, turned with its yaw)
    // uniform in RLBench's workspace plane shrunk by the model's bounding box, yaw within ±22.5°; the ball
    // resting on the table.
    let lo = [0, 1].map(|a| WORKSPACE.center[a] - WORKSPACE.half[a] - BBOX_MIN[a]);
    let hi = [0, 1].map(|a| WORKSPACE.center[a] + WORKSPACE.half[a] - BBOX_MAX[a]);
    let mut spread = Spread::new([(hi[0] - lo[0]) / 2.0, (hi[1] - lo[1]) / 2.0, 22.5f64.to_radians()]);
    for ep in 0..50 {
        let (variation, instruction) = r.setup_drawn(ep);
        assert_eq!((variation, instruction.as_str()), (0, "Lift the ball"));
        let s = r.state();
        let (p, a) = (s.xpos[ball], yaw_of(&s.xquat[ball]));
        let root = Vector3::new(p[0], p[1], 0.0)
            - UnitQuaternion::from_axis_angle(&Vector3::z_axis(), a)
                * Vector3::new(BALL_OFFSET[0], BALL_OFFSET[1], 0.0);
        spread.record(
            [root.x - (lo[0] + hi[0]) / 2.0, root.y - (lo[1] + hi[1]) / 2.0, a],
            &format!("episode {ep}"),
        );
    }
    spread.assert_covered();
}

#[test]
fn success_wants_the_ball_lifted_not_just_squeezed() {
    let mut r = rig(TASK);
    let (ball, joint) = (r.id(ObjKind::Body, "ball"), r.id(ObjKind::Joint, "ball_joint"));
    let radius = r.sim.model.geom_size_of("ball").unwrap()[0];
    for ep in 0..2 {
        r.setup_drawn(ep);
        // The expert without its lift: approached, closed in and squeezed, the ball still on the table.
        let states = r.run_expert(0..3);
        assert!(
            states.iter().all(|(_, ok)| !ok),
            "episode {ep}: success before the lift"
        );
        let (s, _) = states.last().unwrap();
        assert!(
            s.xpos[ball][2] < TABLE_TOP + radius + 0.01,
            "episode {ep}: the squeeze alone raised the ball to {}",
            s.xpos[ball][2]
        );
        // The lift, the expert's fourth and last keypose, is the success.
        let (s, ok) = r.run_expert(3..4).remove(0);
        assert!(
            ok && r.success(&s),
            "episode {ep}: the lift did not count (ball at {})",
            s.xpos[ball][2]
        );
        assert!(r.expert(&s, 4).is_none(), "the expert's plan is four keyposes");
    }
    // The ball's centre just under and just over 0.95 m (set directly; evaluated before it falls).
    let mut at = |zc: f64| {
        r.sim
            .set_free_pose(joint, [0.25, 0.0, zc], &UnitQuaternion::identity())
            .unwrap();
        r.sim.forward().unwrap();
        let s = r.state();
        r.success(&s)
    };
    assert!(!at(0.949), "ball centre at 0.949 m");
    assert!(at(0.951), "ball centre at 0.951 m");
}
