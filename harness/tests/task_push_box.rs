//! push_box (PB) on real MuJoCo: seeded setup in PerAct2's ranges, the expert pushes the box onto the
//! target, noop does not, and the success check wants the target centre under the box.

#[macro_use]
mod task_util;

use nalgebra::{UnitQuaternion, Vector3};
use scenes::ObjKind;
use task_util::*;

const TASK: &str = "push_box";

// Reproducible setup (variation 0 is the only one), a resting scene, oracle succeeds and noop fails.
common_task_tests!(TASK);

const TABLE_Z: f64 = 0.752;
const BOX_HALF: [f64; 3] = [0.192, 0.096, 0.064];

#[test]
fn setup_stays_in_range() {
    let mut w = worker(TASK, "noop", None);
    let (box_body, target) = (id(&w, ObjKind::Body, "box"), id(&w, ObjKind::Body, "target"));
    for ep in 0..50 {
        let setup = setup_episode(&mut w, ep, 0);
        assert_eq!(setup.instruction, "push the box to the red area");
        let s = w.sim.state().unwrap();
        let a = yaw_of(&s.xquat[box_body]);
        assert!(a.abs() <= 10f64.to_radians() + 1e-9, "episode {ep}: yaw {a}");
        assert!((yaw_of(&s.xquat[target]) - a).abs() < 1e-9, "box and target turn with the same root");
        // Undo the root's placement: the root lies within ±0.1 m of the task centre, the box and the
        // target at their PerAct2 offsets from it.
        let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), a);
        let [bx, by] = offset_from_center(&s, box_body);
        let root = Vector3::new(bx, by, 0.0) - rot * Vector3::new(-0.008, -0.22, 0.0);
        assert!(root.x.abs() <= 0.1 + 1e-9 && root.y.abs() <= 0.1 + 1e-9, "episode {ep}: root offset {root:?}");
        let [tx, ty] = offset_from_center(&s, target);
        let to_target = rot.inverse() * Vector3::new(tx - bx, ty - by, 0.0);
        assert!((to_target - Vector3::new(0.021, 0.516, 0.0)).norm() < 1e-9, "{to_target:?}");
        assert!((s.xpos[box_body][2] - (TABLE_Z + BOX_HALF[2])).abs() < 1e-9);
    }
}

#[test]
fn success_wants_the_target_centre_under_the_box() {
    let mut w = worker(TASK, "oracle", None);
    let (box_body, target, joint) = (id(&w, ObjKind::Body, "box"), id(&w, ObjKind::Body, "target"), id(&w, ObjKind::Joint, "box_joint"));
    setup_episode(&mut w, 0, 0);
    let s = w.sim.state().unwrap();
    assert!(!w.task.success(&s), "the box starts off the target");
    let centre = Vector3::from(s.xpos[target]);
    let a = yaw_of(&s.xquat[box_body]);
    let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), a);
    let q = [rot.w, rot.i, rot.j, rot.k];
    // The box placed with its centre at `offset` (task frame) from the target centre, standing on the table.
    let mut placed = |offset: Vector3<f64>| {
        let mut p = centre + rot * offset;
        p.z = TABLE_Z + BOX_HALF[2] + offset.z;
        w.sim.set_free_pose(joint, p.into(), q).unwrap();
        w.sim.forward().unwrap();
        let s = w.sim.state().unwrap();
        w.task.success(&s)
    };
    assert!(placed(Vector3::zeros()), "box squarely on the target centre");
    assert!(placed(Vector3::new(0.15, 0.08, 0.0)), "off-centre, but still over the centre point");
    // Pushed not quite far enough, and too far: the box's edge stops 1 cm short of the centre point.
    assert!(!placed(Vector3::new(0.0, -(BOX_HALF[1] + 0.01), 0.0)), "box short of the target centre");
    assert!(!placed(Vector3::new(0.0, BOX_HALF[1] + 0.01, 0.0)), "box pushed past the target centre");
    // Right over the centre, but in the air (held, or stacked on something), is not on the target.
    assert!(!placed(Vector3::new(0.0, 0.0, 0.05)), "box hovering above the target");

    // The expert stopped half-way (its approach and two of its pushes) has not succeeded either.
    setup_episode(&mut w, 0, 0);
    let states = run_expert(&mut w, 0..4);
    assert!(states.iter().all(|(_, ok)| !ok), "two pushes reach the target");
    let (s, _) = states.last().unwrap();
    let left = Vector3::from(s.xpos[target]) - Vector3::from(s.xpos[box_body]);
    assert!(left.norm() > 0.15, "the box has moved on toward the target but is not there yet: {left:?}");
}
