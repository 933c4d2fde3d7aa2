//! `pick_laptop` (PL) on real MuJoCo: seeded placement and its ranges, the closed laptop resting on its
//! holder, the hinge geometry that leaves an opened lid short of the success height, the expert, and the
//! success condition against the wrong outcome (the lid opened, the laptop not lifted).

#[macro_use]
mod common;

use common::*;
use nalgebra::{UnitQuaternion, Vector3};
use scenes::ObjKind;
use tasks::geometry::{TABLE_TOP, WORKSPACE};

const TASK: &str = "pick_laptop";

common_task_tests!(TASK);

/// PerAct2's model: the task's bounding box in the root frame (x, y), the base's and the holder's centres.
const BBOX_MIN: [f64; 2] = [-0.214, -0.260];
const BBOX_MAX: [f64; 2] = [0.186, 0.076];
const BASE_OFFSET: [f64; 2] = [-0.029, -0.093];
const HOLDER_OFFSET: [f64; 2] = [-0.014, -0.074];
/// The lid's joint: closed at PerAct2's 104°, 90° open at 14°, fully open (the model's limit) at 0.
const CLOSED: f64 = 1.8151;

fn lid_z(r: &Rig) -> f64 {
    r.state().xpos[r.id(ObjKind::Body, "lid")][2]
}

fn set_lid(r: &mut Rig, q: f64) {
    let joint = r.id(ObjKind::Joint, "lid_joint");
    let mut qpos = r.sim.qpos().unwrap();
    qpos[r.sim.model.jnt_qposadr[joint]] = q;
    r.sim.set_qpos(&qpos).unwrap();
    r.sim.forward().unwrap();
}

#[test]
fn randomisation_stays_in_range() {
    let mut r = rig(TASK);
    // The root in the workspace plane shrunk by the model's box turned by the root's yaw (±π): every corner
    // of the turned box inside the plane; over the episodes the roots spread over most of what that leaves
    // (up to 0.234 from the centre in x, at yaw ±π/2, and 0.364 in y, at yaw 0 and π).
    let mut spread = Spread::new([0.25, 0.37, std::f64::consts::PI]);
    for ep in 0..40 {
        let (variation, instruction) = r.setup_drawn(ep);
        assert_eq!((variation, instruction.as_str()), (0, "pick up the laptop"));
        let q = r.sim.qpos().unwrap();
        let [holder, base] = ["holder_joint", "laptop_joint"].map(|j| r.free_pose(&q, j));
        let yaw = yaw_of(&base[3..]);
        assert!((yaw_of(&holder[3..]) - yaw).abs() < 1e-9);
        let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw);
        // Both free bodies at their model offsets from one root.
        let root =
            Vector3::new(base[0], base[1], 0.0) - rot * Vector3::new(BASE_OFFSET[0], BASE_OFFSET[1], 0.0);
        let holder_at = root + rot * Vector3::new(HOLDER_OFFSET[0], HOLDER_OFFSET[1], 0.0);
        assert!((holder_at.x - holder[0]).abs() < 1e-9 && (holder_at.y - holder[1]).abs() < 1e-9);
        for corner in [
            [BBOX_MIN[0], BBOX_MIN[1]],
            [BBOX_MIN[0], BBOX_MAX[1]],
            [BBOX_MAX[0], BBOX_MIN[1]],
            [BBOX_MAX[0], BBOX_MAX[1]],
        ] {
            let p = root + rot * Vector3::new(corner[0], corner[1], 0.0);
            for a in 0..2 {
                assert!(
                    (p[a] - WORKSPACE.center[a]).abs() <= WORKSPACE.half[a] + 1e-9,
                    "episode {ep}: corner {p:?} outside the workspace"
                );
            }
        }
        spread.record(
            [root.x - WORKSPACE.center[0], root.y - WORKSPACE.center[1], yaw],
            &format!("episode {ep}"),
        );
    }
    spread.assert_covered();
}

#[test]
fn opening_the_lid_alone_is_not_success() {
    let mut r = rig(TASK);
    r.setup(2, 0);
    // Closed, the lid's centre is 0.135 below the success height (PerAct2's model: 0.865).
    assert!((lid_z(&r) - 0.8659).abs() < 0.002, "closed lid at {}", lid_z(&r));
    // Opened to vertical (90°), its centre is highest: 9 mm short of 1.0, as the original's 8 mm.
    set_lid(&mut r, CLOSED - std::f64::consts::FRAC_PI_2);
    let z = lid_z(&r);
    assert!(z > 0.985 && z < 0.995, "the vertical lid's centre at {z}");
    let s = r.state();
    assert!(!r.success(&s));
    // At every angle of its range, and held there with physics running: never success.
    for k in 0..=10 {
        set_lid(&mut r, CLOSED * k as f64 / 10.0);
        r.hold(0.2);
        let s = r.state();
        assert!(
            !r.success(&s),
            "lid at {:.2} rad: centre {}",
            CLOSED * k as f64 / 10.0,
            lid_z(&r)
        );
    }
}

#[test]
fn the_lid_stays_where_it_is_left() {
    // mujoco_notes.md §3.3's friction on the hinge holds the 0.083 kg lid at any angle (MuJoCo's friction
    // loss
    // is a soft constraint: it gives a few degrees as it takes the load).
    let mut r = rig(TASK);
    r.setup(3, 0);
    for q in [1.2, 0.25] {
        set_lid(&mut r, q);
        r.hold(1.0);
        let now = r.sim.qpos().unwrap()[r.sim.model.jnt_qposadr[r.id(ObjKind::Joint, "lid_joint")]];
        assert!((now - q).abs() < 0.06, "the lid left at {q} moved to {now}");
    }
}

#[test]
fn the_expert_lifts_the_laptop_with_its_lid_closed() {
    let mut r = rig(TASK);
    for ep in [0, 2] {
        r.setup(ep, 0);
        let (ok, _) = r.expert_episode();
        assert!(ok, "episode {ep}");
        // The laptop itself is up, not its lid swung open: the base's centre 8 cm above its start at least,
        // the lid within 20° of closed.
        let s = r.state();
        let base_z = s.xpos[r.id(ObjKind::Body, "laptop")][2];
        assert!(
            base_z > TABLE_TOP + 0.1 + 0.0077 + 0.08,
            "episode {ep}: the base at {base_z}"
        );
        let lid = s.qpos[r.sim.model.jnt_qposadr[r.id(ObjKind::Joint, "lid_joint")]];
        assert!(
            lid > CLOSED - 20f64.to_radians(),
            "episode {ep}: the lid at {lid}"
        );
    }
}
