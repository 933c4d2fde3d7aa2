//! straighten_rope (SR) on real MuJoCo: the rope rests where it is laid, and the success test wants both
//! ends on their boxes (one end on its target, or a straight rope beside the boxes, is not success).

#[macro_use]
mod common;

use common::*;
use nalgebra::{UnitQuaternion, Vector3};
use scenes::{ObjKind, SceneWriter};
use tasks::geometry::TABLE_TOP;

const TASK: &str = "straighten_rope";

common_task_tests!(TASK);

/// PerAct2's box centres in the root frame, and the links' pitch [TTM].
const HEAD_TARGET: [f64; 2] = [-0.127, -0.293];
const TAIL_TARGET: [f64; 2] = [-0.127, 0.095];
const PITCH: f64 = 0.0226;

/// World (x, y) of a root-frame point, from the targets body (placed with the root).
fn world(r: &Rig, p: [f64; 2]) -> Vector3<f64> {
    let s = r.state();
    let b = r.id(ObjKind::Body, "targets");
    let [w, x, y, z] = s.xquat[b];
    let rot = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
    Vector3::from(s.xpos[b]) + rot * Vector3::new(p[0], p[1], 0.0)
}

/// Lays the rope straight on the table, its head link's centre at `head`, running along `dir`.
fn lay_straight(r: &mut Rig, head: Vector3<f64>, dir: Vector3<f64>) {
    let u = dir.normalize();
    let root = head + u * (9.0 * PITCH);
    let yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), u.y.atan2(u.x));
    let joint = r.id(ObjKind::Joint, "rope_joint");
    let balls: Vec<_> = (0..18)
        .filter(|&i| i != 9)
        .map(|i| {
            (
                r.id(ObjKind::Joint, &format!("rope_ball{i}")),
                UnitQuaternion::identity(),
            )
        })
        .collect();
    let mut w = SceneWriter::new(&mut r.sim);
    w.place_free(joint, Vector3::new(root.x, root.y, TABLE_TOP + 0.005), &yaw)
        .unwrap();
    w.set_ball_joints(&balls).unwrap();
    r.sim.forward().unwrap();
}

#[test]
fn success_wants_each_end_on_its_own_box() {
    let mut r = rig(TASK);
    for ep in 0..3 {
        r.setup(ep, 0);
        let (h, t) = (world(&r, HEAD_TARGET), world(&r, TAIL_TARGET));
        let along = (t - h).normalize();
        // Straight between the boxes, each end 1.5 cm inside its box's centre: success.
        lay_straight(&mut r, h + along * 0.015, along);
        r.hold(0.2);
        let s = r.state();
        assert!(r.success(&s), "episode {ep}: straight on both boxes");
        // Only the head on its box, the rope running away from the tail's box: not success.
        r.setup(ep, 0);
        lay_straight(&mut r, h, -along);
        r.hold(0.2);
        let s = r.state();
        assert!(!r.success(&s), "episode {ep}: only the head on its target");
        // Straight and as long as the boxes are apart, but 0.15 m beside them: not success.
        r.setup(ep, 0);
        let aside = Vector3::new(-along.y, along.x, 0.0) * 0.15;
        lay_straight(&mut r, h + along * 0.015 + aside, along);
        r.hold(0.2);
        let s = r.state();
        assert!(!r.success(&s), "episode {ep}: straight beside the boxes");
        // Head and tail swapped (the rope straight across both boxes the wrong way round): not success.
        r.setup(ep, 0);
        lay_straight(&mut r, t - along * 0.015, -along);
        r.hold(0.2);
        let s = r.state();
        assert!(!r.success(&s), "episode {ep}: ends on each other's boxes");
    }
}

#[test]
fn the_rope_starts_in_a_curve_on_the_table_with_its_ends_off_the_boxes() {
    let mut r = rig(TASK);
    for ep in 0..40 {
        r.setup(ep, 0);
        let s = r.state();
        let c: Vec<[f64; 3]> = (0..18)
            .map(|i| s.xpos[r.id(ObjKind::Body, &format!("rope{i}"))])
            .collect();
        for (i, p) in c.iter().enumerate() {
            assert!(
                (p[2] - (TABLE_TOP + 0.005)).abs() < 1e-6,
                "episode {ep}: link {i} at {p:?}"
            );
        }
        let chord = ((c[0][0] - c[17][0]).powi(2) + (c[0][1] - c[17][1]).powi(2)).sqrt();
        assert!(
            chord < 0.36,
            "episode {ep}: the rope starts nearly straight ({chord} m end to end)"
        );
        assert!(!r.success(&s), "episode {ep}: success at the start");
        // Neither end starts on its own box (PerAct2's tail starts 3 cm off it): the task takes both ends.
        for (end, target) in [("head", "success_head"), ("tail", "success_tail")] {
            let d = s
                .distance(r.id(ObjKind::Geom, end), r.id(ObjKind::Geom, target))
                .unwrap();
            assert!(d > 0.005, "episode {ep}: the {end} starts {d} m from its box");
        }
    }
}

/// The two ends look alike, and so do the two targets: a camera policy pairs each end with a target by
/// where they lie, the pairing of least total distance (`policy::perception`'s estimator), and tells the
/// two ends apart by where they lie. Over many starts that pairing is RLBench's (the head with
/// `success_head`'s target), by a wide margin, and the ends lie well apart.
#[test]
fn each_end_starts_nearer_its_own_target_and_the_ends_apart() {
    let mut r = rig(TASK);
    let (mut margin, mut apart) = (f64::INFINITY, f64::INFINITY);
    for ep in 0..300 {
        r.setup(ep, 0);
        let s = r.state();
        let (h, t) = (world(&r, HEAD_TARGET), world(&r, TAIL_TARGET));
        let end = |i: usize| Vector3::from(s.xpos[r.id(ObjKind::Body, &format!("rope{i}"))]);
        let (head, tail) = (end(0), end(17));
        let d = |a: Vector3<f64>, b: Vector3<f64>| (a - b).xy().norm();
        margin = margin.min(d(head, t) + d(tail, h) - (d(head, h) + d(tail, t)));
        apart = apart.min(d(head, tail));
    }
    println!("least margin {margin:.3} m, ends at least {apart:.3} m apart");
    assert!(margin > 0.2, "the exchanged pairing is only {margin} m longer");
    assert!(apart > 0.15, "the ends start {apart} m apart");
}
