//! lift_ball (LB) on real MuJoCo: seeded placement in range, the expert squeezes the ball between the
//! grippers and lifts it in its four keyposes, noop does not, and the success check wants the ball's
//! centre at 0.95 m, not a squeeze that leaves it on the table.

#[macro_use]
mod common;

use common::*;
use nalgebra::UnitQuaternion;
use scenes::ObjKind;

const TASK: &str = "lift_ball";

// Reproducible setup (variation 0 is the only one), a resting scene, the expert succeeds and noop fails.
common_task_tests!(TASK);

use tasks::geometry::TABLE_TOP as TABLE_Z;

#[test]
fn setup_stays_in_range() {
    let mut r = rig(TASK);
    let ball = r.id(ObjKind::Body, "ball");
    let radius = r.sim.model.geom_size_of("ball").unwrap()[0];
    // Randomisation stays in range: the root in RLBench's workspace plane shrunk by lift_ball's bounding box
    // (x −0.18…0.13, y −0.35…0.25 about the root): x 0.12…0.43, y −0.09…0.19; the ball 0.056 m from the
    // root, resting on the table.
    for ep in 0..50 {
        let (variation, instruction) = r.setup_drawn(ep);
        assert_eq!((variation, instruction.as_str()), (0, "Lift the ball"));
        let p = r.state().xpos[ball];
        assert!(p[0] > 0.12 - 0.06 && p[0] < 0.43 + 0.06 && p[1] > -0.09 - 0.06 && p[1] < 0.19 + 0.06, "episode {ep}: {p:?}");
        assert!((p[2] - (TABLE_Z + radius)).abs() < 1e-9, "episode {ep}: {p:?}");
    }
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
        assert!(states.iter().all(|(_, ok)| !ok), "episode {ep}: success before the lift");
        let (s, _) = states.last().unwrap();
        assert!(s.xpos[ball][2] < TABLE_Z + radius + 0.01, "episode {ep}: the squeeze alone raised the ball to {}", s.xpos[ball][2]);
        // The lift, the expert's fourth and last keypose, is the success.
        let (s, ok) = r.run_expert(3..4).remove(0);
        assert!(ok && r.success(&s), "episode {ep}: the lift did not count (ball at {})", s.xpos[ball][2]);
        assert!(r.task.expert(&s, 4).is_none(), "the expert's plan is four keyposes");
    }
    // The ball's centre just under and just over 0.95 m (set directly; evaluated before it falls).
    let mut at = |zc: f64| {
        r.sim.set_free_pose(joint, [0.25, 0.0, zc], &UnitQuaternion::identity()).unwrap();
        r.sim.forward().unwrap();
        let s = r.state();
        r.success(&s)
    };
    assert!(!at(0.949), "ball centre at 0.949 m");
    assert!(at(0.951), "ball centre at 0.951 m");
}
