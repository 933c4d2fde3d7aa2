//! sweep_to_dustpan (SW) on real MuJoCo: the dirt is placed in PerAct2's `dirt_boundary` and rests there,
//! the expert sweeps all five pieces into the dustpan's box, and four of five is not success.

#[macro_use]
mod common;

use common::*;
use nalgebra::{UnitQuaternion, Vector3};
use scenes::ObjKind;
use tasks::geometry::TABLE_TOP;

const TASK: &str = "sweep_to_dustpan";

common_task_tests!(TASK);

/// PerAct2's `dirt_boundary` in the world (the root is static at (0.25, 0)): x 0.153..0.347, y
/// −0.186..0.086; the success box on the dustpan: x 0.125..0.375, y −0.375..−0.225.
const DIRT_X: [f64; 2] = [0.25 - 0.09675, 0.25 + 0.09675];
const DIRT_Y: [f64; 2] = [-0.05 - 0.1356, -0.05 + 0.1356];
const INSTRUCTIONS: [&str; 7] = [
    "sweep dirt to dustpan",
    "sweep the dirt up",
    "use the broom to brush the dirt into the dustpan",
    "clean up the dirt",
    "pick up the brush and clean up the table",
    "grasping the broom by its handle, clear way the dirt from the table",
    "leave the table clean",
];

#[test]
fn the_dirt_is_placed_in_the_boundary_on_the_table_apart() {
    let mut r = rig(TASK);
    let mut seen = std::collections::HashSet::new();
    let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
    for ep in 0..30 {
        let (v, instruction) = r.setup_drawn(ep);
        assert_eq!(v, 0);
        assert!(INSTRUCTIONS.contains(&instruction.as_str()), "{instruction}");
        seen.insert(instruction);
        let s = r.state();
        let p: Vec<[f64; 3]> = (0..5)
            .map(|i| s.xpos[r.id(ObjKind::Body, &format!("dirt{i}"))])
            .collect();
        for (i, q) in p.iter().enumerate() {
            assert!(
                q[0] >= DIRT_X[0] && q[0] <= DIRT_X[1] && q[1] >= DIRT_Y[0] && q[1] <= DIRT_Y[1],
                "episode {ep}: dirt{i} at {q:?}"
            );
            assert!(
                (q[2] - (TABLE_TOP + 0.005)).abs() < 0.0005,
                "episode {ep}: dirt{i} not on the table: {q:?}"
            );
            for a in 0..2 {
                lo[a] = lo[a].min(q[a]);
                hi[a] = hi[a].max(q[a]);
            }
            for (j, o) in p.iter().enumerate().skip(i + 1) {
                assert!(
                    ((q[0] - o[0]).powi(2) + (q[1] - o[1]).powi(2)).sqrt() >= 0.015 - 1e-9,
                    "episode {ep}: dirt{i} and dirt{j} overlap"
                );
            }
        }
    }
    assert!(
        lo[0] < DIRT_X[0] + 0.03
            && hi[0] > DIRT_X[1] - 0.03
            && lo[1] < DIRT_Y[0] + 0.03
            && hi[1] > DIRT_Y[1] - 0.06,
        "the dirt covers only {lo:?}..{hi:?}"
    );
    assert!(seen.len() >= 5, "instructions drawn: {seen:?}");
}

/// Puts dirt piece `i` on the table at world (x, y).
fn put(r: &mut Rig, i: usize, x: f64, y: f64) {
    let joint = r.id(ObjKind::Joint, &format!("dirt{i}_joint"));
    r.sim
        .set_free_pose(joint, [x, y, TABLE_TOP + 0.005], &UnitQuaternion::identity())
        .unwrap();
}

#[test]
fn four_of_five_pieces_in_the_dustpan_is_not_success() {
    let mut r = rig(TASK);
    r.setup(1, 0);
    // Four inside the success box (x 0.125..0.375, y −0.375..−0.225), the fifth 2 cm short of its edge.
    for i in 0..4 {
        put(&mut r, i, 0.18 + 0.05 * i as f64, -0.30);
    }
    put(&mut r, 4, 0.25, -0.225 + 0.005 + 0.02);
    r.sim.forward().unwrap();
    r.hold(0.2);
    let s = r.state();
    assert!(!r.success(&s), "four of five pieces in");
    // The fifth touching the box's edge counts (any overlap, as RLBench's proximity sensor).
    put(&mut r, 4, 0.25, -0.225 + 0.004);
    r.sim.forward().unwrap();
    r.hold(0.2);
    let s = r.state();
    assert!(r.success(&s), "all five in");
}

#[test]
fn the_expert_sweeps_every_piece_and_holds_the_dustpan_in_both_grasp_modes() {
    for mode in [robot::GraspMode::Physical, robot::GraspMode::Rlbench] {
        let mut r = rig_in_mode(TASK, mode);
        r.setup(5, 0);
        let pan = r.id(ObjKind::Body, "dustpan");
        let before = Vector3::from(r.state().xpos[pan]);
        let (ok, keyposes) = r.expert_episode();
        assert!(ok, "{mode:?}: the expert failed");
        let s = r.state();
        assert!(
            r.holds(&s, 0, "broom_stick") || mode == robot::GraspMode::Rlbench,
            "{mode:?}: the left lost the broom"
        );
        // The right holds the handle still: the dustpan (and its sensor) where it stood.
        assert!(
            (Vector3::from(s.xpos[pan]) - before).norm() < 0.01,
            "{mode:?}: the dustpan moved"
        );
        assert!(keyposes <= 25);
    }
}
