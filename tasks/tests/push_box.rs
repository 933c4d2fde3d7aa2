//! push_box (PB) on real MuJoCo: seeded setup in PerAct2's ranges, the expert pushes the box onto the
//! target, noop does not, and the success check wants the target centre under the box.

#[macro_use]
mod common;

use common::*;
use nalgebra::{UnitQuaternion, Vector3};
use scenes::ObjKind;
use tasks::geometry::{TABLE_TOP, WORKSPACE};

const TASK: &str = "push_box";

// Reproducible setup (variation 0 is the only one), a resting scene, the expert succeeds and noop fails.
common_task_tests!(TASK);

/// PerAct2's model: the task's bounding box in the root frame (x, y), and the box's offset from the root.
const BBOX_MIN: [f64; 2] = [-0.20, -0.40];
const BBOX_MAX: [f64; 2] = [0.18, 0.40];
const BOX_OFFSET: [f64; 2] = [-0.008, -0.22];

#[test]
fn setup_stays_in_range() {
    let mut w = rig(TASK);
    let (box_body, target) = (w.id(ObjKind::Body, "box"), w.id(ObjKind::Body, "target"));
    for ep in 0..50 {
        let (_, instruction) = w.setup(ep, 0);
        assert_eq!(instruction, "push the box to the red area");
        let s = w.state();
        let a = yaw_of(&s.xquat[box_body]);
        assert!(a.abs() <= 10f64.to_radians() + 1e-9, "episode {ep}: yaw {a}");
        assert!(
            (yaw_of(&s.xquat[target]) - a).abs() < 1e-9,
            "box and target turn with the same root"
        );
        // Undo the root's placement: the root lies in RLBench's workspace plane shrunk by the model's
        // bounding box, the box and the target at their PerAct2 offsets from it.
        let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), a);
        let root = Vector3::new(s.xpos[box_body][0], s.xpos[box_body][1], 0.0)
            - rot * Vector3::new(BOX_OFFSET[0], BOX_OFFSET[1], 0.0);
        for axis in 0..2 {
            let (lo, hi) = (
                WORKSPACE.center[axis] - WORKSPACE.half[axis] - BBOX_MIN[axis],
                WORKSPACE.center[axis] + WORKSPACE.half[axis] - BBOX_MAX[axis],
            );
            assert!(
                root[axis] >= lo - 1e-9 && root[axis] <= hi + 1e-9,
                "episode {ep}: root {root:?} outside {lo}..{hi} on axis {axis}"
            );
        }
    }
}

#[test]
fn success_is_any_part_of_the_box_over_the_target_centre_square() {
    let mut w = rig(TASK);
    let (box_body, target, joint) = (
        w.id(ObjKind::Body, "box"),
        w.id(ObjKind::Body, "target"),
        w.id(ObjKind::Joint, "box_joint"),
    );
    let box_half = w.sim.model.geom_size_of("box").unwrap();
    // RLBench's success0: a 0.10 × 0.10 square at the target's centre.
    let sensor_half = w.sim.model.geom_size_of("success0").unwrap();
    assert_eq!(sensor_half[..2], [0.05, 0.05]);
    w.setup(0, 0);
    let s = w.state();
    assert!(!w.success(&s), "the box starts off the target");
    let centre = Vector3::from(s.xpos[target]);
    let a = yaw_of(&s.xquat[box_body]);
    let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), a);
    // The box placed with its centre at `offset` (task frame) from the target centre, resting on the table.
    let mut placed = |offset: Vector3<f64>| {
        let mut p = centre + rot * offset;
        p.z = TABLE_TOP + box_half[2] + offset.z;
        w.sim.set_free_pose(joint, p.into(), &rot).unwrap();
        w.sim.forward().unwrap();
        let s = w.state();
        w.success(&s)
    };
    assert!(placed(Vector3::zeros()), "box squarely on the target centre");
    assert!(
        placed(Vector3::new(0.15, 0.08, 0.0)),
        "off-centre, but over the centre square"
    );
    // RLBench fires once the box's leading edge is within 5 cm of the target's centre: 4 cm short is a
    // success, 6 cm short is not, and so on the far side and beside it.
    let reach = box_half[1] + sensor_half[1];
    assert!(
        placed(Vector3::new(0.0, -(reach - 0.01), 0.0)),
        "leading edge 4 cm short of the centre"
    );
    assert!(
        !placed(Vector3::new(0.0, -(reach + 0.01), 0.0)),
        "leading edge 6 cm short of the centre"
    );
    assert!(
        !placed(Vector3::new(0.0, reach + 0.01, 0.0)),
        "pushed past the target's square"
    );
    assert!(
        !placed(Vector3::new(box_half[0] + sensor_half[0] + 0.01, 0.0, 0.0)),
        "beside the target's square"
    );
    // Over the centre, but lifted clear of the thin sensor (held, or stacked on something), is not on it.
    assert!(
        !placed(Vector3::new(0.0, 0.0, 0.02)),
        "box hovering above the target"
    );

    // The expert stopped half-way (its approach and two of its pushes) has not succeeded either.
    w.setup(0, 0);
    let states = w.run_expert(0..4);
    assert!(states.iter().all(|(_, ok)| !ok), "two pushes reach the target");
    let (s, _) = states.last().unwrap();
    let left = Vector3::from(s.xpos[target]) - Vector3::from(s.xpos[box_body]);
    assert!(
        left.norm() > 0.15,
        "the box has moved on toward the target but is not there yet: {left:?}"
    );
}
