//! `put_item_in_drawer` (ID) on real MuJoCo: seeded placement and its ranges, the three variations and their
//! instructions, the expert, and the success condition against the wrong outcomes (the item in another
//! drawer, the item left on the chest).

#[macro_use]
mod common;

use common::*;
use nalgebra::{UnitQuaternion, Vector3};
use scenes::ObjKind;
use tasks::geometry::{TASK_ROOT_Z, WORKSPACE};

const TASK: &str = "put_item_in_drawer";

common_task_tests!(TASK);

const OPTIONS: [&str; 3] = ["bottom", "middle", "top"];
/// PerAct2's model: the task's bounding box in the root frame (x, y), the item's place on the chest's top.
const BBOX_MIN: [f64; 2] = [-0.166, -0.439];
const BBOX_MAX: [f64; 2] = [0.216, 0.195];
const ITEM_OFFSET: [f64; 3] = [0.05, -0.15, 0.486];

fn drawer_q(r: &Rig, qpos: &[f64], o: &str) -> f64 {
    qpos[r.sim.model.jnt_qposadr[r.id(ObjKind::Joint, &format!("drawer_joint_{o}"))]]
}

#[test]
fn randomisation_stays_in_range_and_variations_name_their_drawer() {
    let mut r = rig(TASK);
    // The chest's root uniform in RLBench's workspace plane shrunk by the model's bounding box, yaw within
    // ±π/8; every drawer closed; the item on the chest's top at its model place, turned with the chest.
    let lo = [0, 1].map(|a| WORKSPACE.center[a] - WORKSPACE.half[a] - BBOX_MIN[a]);
    let hi = [0, 1].map(|a| WORKSPACE.center[a] + WORKSPACE.half[a] - BBOX_MAX[a]);
    let mut spread = Spread::new([
        (hi[0] - lo[0]) / 2.0,
        (hi[1] - lo[1]) / 2.0,
        std::f64::consts::FRAC_PI_8,
    ]);
    let mut seen = [false; 3];
    for ep in 0..30 {
        let (variation, instruction) = r.setup_drawn(ep);
        seen[variation as usize] = true;
        let o = OPTIONS[variation as usize];
        let templates = [
            "put the item in the {o} drawer",
            "put the block away in the {o} drawer",
            "open the {o} drawer and place the block inside of it",
            "leave the block in the {o} drawer",
        ];
        assert!(
            templates.iter().any(|t| t.replace("{o}", o) == instruction),
            "episode {ep}: `{instruction}` for variation {variation}"
        );
        let q = r.sim.qpos().unwrap();
        let chest = r.free_pose(&q, "chest_joint");
        let yaw = yaw_of(&chest[3..]);
        spread.record(
            [
                chest[0] - (lo[0] + hi[0]) / 2.0,
                chest[1] - (lo[1] + hi[1]) / 2.0,
                yaw,
            ],
            &format!("episode {ep}"),
        );
        assert!((chest[2] - TASK_ROOT_Z).abs() < 1e-9);
        for o in OPTIONS {
            assert!(
                drawer_q(&r, &q, o).abs() < 1e-12,
                "episode {ep}: the {o} drawer starts open"
            );
        }
        let item = r.free_pose(&q, "item_joint");
        let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw);
        let expected = Vector3::new(chest[0], chest[1], chest[2]) + rot * Vector3::from(ITEM_OFFSET);
        assert!(
            (Vector3::new(item[0], item[1], item[2]) - expected).norm() < 1e-9,
            "episode {ep}: item at {item:?}"
        );
    }
    spread.assert_covered();
    assert_eq!(seen, [true; 3], "every drawer is drawn");
}

/// Drawer `o` pulled to `q` and the item laid on its floor in its middle (moved there, then settled).
fn item_in_drawer(r: &mut Rig, o: &str, q: f64) {
    let joint = r.id(ObjKind::Joint, &format!("drawer_joint_{o}"));
    let mut qpos = r.sim.qpos().unwrap();
    qpos[r.sim.model.jnt_qposadr[joint]] = q;
    r.sim.set_qpos(&qpos).unwrap();
    r.sim.forward().unwrap();
    let s = r.state();
    let floor = r.id(ObjKind::Body, &format!("drawer_{o}"));
    let rot = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        s.xquat[floor][0],
        s.xquat[floor][1],
        s.xquat[floor][2],
        s.xquat[floor][3],
    ));
    // 0.052 below the drawer's middle is its floor's top (a 0.118 box with 7 mm walls); the item's half is
    // 0.02.
    let at = Vector3::from(s.xpos[floor]) + rot * Vector3::new(0.0, 0.06, -0.052 + 0.021);
    let item = r.id(ObjKind::Joint, "item_joint");
    r.sim.set_free_pose(item, at.into(), &rot).unwrap();
    r.sim.forward().unwrap();
    r.hold(0.5);
}

#[test]
fn the_item_in_another_drawer_or_on_the_chest_is_not_success() {
    let mut r = rig(TASK);
    for chosen in 0..3u32 {
        for (other, o) in OPTIONS.iter().enumerate() {
            r.setup(5, chosen);
            item_in_drawer(&mut r, o, 0.225);
            let s = r.state();
            assert_eq!(
                r.success(&s),
                other as u32 == chosen,
                "variation {chosen} ({}), the item in the {o} drawer",
                OPTIONS[chosen as usize]
            );
        }
        // Left on the chest's top (where it starts) and after the drawer is opened: not in the drawer.
        r.setup(6, chosen);
        let s = r.state();
        assert!(!r.success(&s), "variation {chosen}: the item on the chest");
        let joint = r.id(
            ObjKind::Joint,
            &format!("drawer_joint_{}", OPTIONS[chosen as usize]),
        );
        let mut qpos = r.sim.qpos().unwrap();
        qpos[r.sim.model.jnt_qposadr[joint]] = 0.225;
        r.sim.set_qpos(&qpos).unwrap();
        r.sim.forward().unwrap();
        r.hold(0.3);
        let s = r.state();
        assert!(
            !r.success(&s),
            "variation {chosen}: the drawer open, the item on the chest"
        );
    }
}

#[test]
fn the_sensor_moves_with_its_drawer() {
    // The item in the chosen drawer pulled only part way (0.12): still detected, as RLBench's sensor is the
    // drawer's child.
    let mut r = rig(TASK);
    r.setup(7, 1);
    item_in_drawer(&mut r, "middle", 0.12);
    let s = r.state();
    assert!(r.success(&s));
}

#[test]
fn the_expert_opens_the_chosen_drawer_only_in_both_grasp_modes() {
    for mode in [robot::GraspMode::Physical, robot::GraspMode::Rlbench] {
        let mut r = rig_in_mode(TASK, mode);
        for v in 0..3u32 {
            r.setup(10 + v as u64, v);
            let (ok, steps) = r.expert_episode();
            assert!(ok, "{mode:?}: the expert failed variation {v}");
            let q = r.sim.qpos().unwrap();
            for (i, o) in OPTIONS.iter().enumerate() {
                let dq = drawer_q(&r, &q, o);
                if i as u32 == v {
                    assert!(dq > 0.15, "{mode:?} variation {v}: the {o} drawer out only {dq}");
                } else {
                    assert!(
                        dq.abs() < 0.02,
                        "{mode:?} variation {v}: the {o} drawer moved {dq}"
                    );
                }
            }
            // The plan's 10 keyposes, and one more when the released item lands in the drawer during the
            // next motion (the gripper phase ends when the fingers stop, as RLBench's does, not after 0.5 s).
            assert!(steps <= 11, "{mode:?} variation {v}: {steps} keyposes");
        }
    }
}
