//! `put_bottle_in_fridge` (BF) on real MuJoCo.

#[macro_use]
mod common;

use common::*;
use scenes::ObjKind;

const TASK: &str = "put_bottle_in_fridge";

common_task_tests!(TASK);

#[test]
#[ignore]
fn debug_trace() {
    let mode = if std::env::var("RLB").is_ok() { robot::GraspMode::Rlbench } else { robot::GraspMode::Physical };
    let mut r = rig_in_mode(TASK, mode);
    let eps: Vec<u64> = std::env::var("EPS").map(|s| s.split(',').map(|x| x.parse().unwrap()).collect()).unwrap_or(vec![0, 1]);
    for ep in eps {
        r.setup(ep, 0);
        if let Ok(xy) = std::env::var("BOTTLE") {
            let v: Vec<f64> = xy.split(',').map(|x| x.parse().unwrap()).collect();
            let j = r.id(ObjKind::Joint, "bottle_joint");
            scenes::SceneWriter::new(&mut r.sim).place_free(j, nalgebra::Vector3::new(v[0], v[1], 0.8275), &nalgebra::UnitQuaternion::identity()).unwrap();
            r.sim.forward().unwrap();
        }
        let bottle = r.id(ObjKind::Body, "bottle");
        let door = r.sim.model.jnt_qposadr[r.id(ObjKind::Joint, "top_joint")];
        for step in 0..25 {
            let s = r.state();
            let Some(a) = r.task.expert(&s, step) else { break };
            let (s, ok) = if std::env::var("TICKS").map(|t| t.split(',').any(|x| x == step.to_string())).unwrap_or(false) {
                let arm = r.exec.robot.arms[0].clone();
                let bg = vec![r.id(ObjKind::Geom, "bottle_body"), r.id(ObjKind::Geom, "bottle_base"), r.id(ObjKind::Geom, "bottle_neck")];
                let mut t = 0;
                r.exec
                    .execute(&mut r.sim, &a, &mut |s| {
                        let f: Vec<usize> = arm.finger_geoms.iter().map(|fg| s.contacts.iter().filter(|c| (fg.contains(&c.geom1) && bg.contains(&c.geom2)) || (fg.contains(&c.geom2) && bg.contains(&c.geom1))).count()).collect();
                        println!("     tick {t} finger contacts {f:?} open {:.4}", arm.finger_opening(&s.qpos));
                        t += 1;
                        false
                    }, &mut robot::Timer::default())
                    .unwrap();
                (r.state(), false)
            } else {
                r.execute(&a)
            };
            if std::env::var("JOINTS").is_ok() {
                let rot = r.exec.robot.arms[0].tip_rot(&s);
                println!("   L tip z {:?} y {:?}", rot.column(2).iter().map(|v| (v * 100.0).round() / 100.0).collect::<Vec<_>>(), rot.column(1).iter().map(|v| (v * 100.0).round() / 100.0).collect::<Vec<_>>());
                let hand = r.id(ObjKind::Body, "left_hand");
                println!("   L hand at {:?}", s.xpos[hand]);
                println!("   L joints {:?}", r.exec.robot.arms[0].joints(&s.qpos).map(|v| (v * 100.0).round() / 100.0));
                for c in &s.contacts {
                    let b1 = r.sim.model.geom_bodyid[c.geom1];
                    let b2 = r.sim.model.geom_bodyid[c.geom2];
                    println!("   contact {} - {} geoms {} {} dist {:.4}", r.sim.model.name(ObjKind::Body, b1), r.sim.model.name(ObjKind::Body, b2), r.sim.model.name(ObjKind::Geom, c.geom1), r.sim.model.name(ObjKind::Geom, c.geom2), c.dist);
                }
            }
            let arms = r.exec.robot.arm_states(&s);
            let succ = r.id(ObjKind::Geom, "success");
            let bg = r.id(ObjKind::Geom, "bottle_body");
            println!("   sensor at {:?} dist {:?}", r.sim.model.geom_size[succ], s.distance(bg, succ));
            println!(
                "ep {ep} step {step}: ok {ok} door {:.1} bottle {:?} held L {} R {} | L tip {:?} want {:?} | R tip {:?} want {:?}",
                s.qpos[door].to_degrees(),
                s.xpos[bottle].map(|v| (v * 1000.0).round() / 1000.0),
                r.holds(&s, 0, "bottle_body"),
                r.holds(&s, 1, "bottle_body"),
                arms[0].position.map(|v| (v * 1000.0).round() / 1000.0),
                a.left.position.map(|v| (v * 1000.0).round() / 1000.0),
                arms[1].position.map(|v| (v * 1000.0).round() / 1000.0),
                a.right.position.map(|v| (v * 1000.0).round() / 1000.0),
            );
            if ok {
                break;
            }
        }
    }
}

#[test]
#[ignore]
fn debug_pick_sweep() {
    let mut r = rig(TASK);
    let mut ok = 0;
    let mut n = 0;
    for i in 0..5 {
        for j in 0..3 {
            // Points of fridge_root's plane, inset 3 cm.
            let (u, v) = (-0.195 + 0.0975 * i as f64, -0.08 + 0.08 * j as f64);
            let c = std::f64::consts::FRAC_1_SQRT_2;
            let (x, y) = (0.05 + c * (u - v), -0.275 + c * (u + v));
            r.setup(0, 0);
            let jnt = r.id(ObjKind::Joint, "bottle_joint");
            scenes::SceneWriter::new(&mut r.sim).place_free(jnt, nalgebra::Vector3::new(x, y, 0.8275), &nalgebra::UnitQuaternion::identity()).unwrap();
            r.sim.forward().unwrap();
            let bottle = r.id(ObjKind::Body, "bottle");
            for step in 0..4 {
                let s = r.state();
                let mut a = r.task.expert(&s, step).unwrap();
                let home = r.exec.robot.arm_states(&s)[1].clone();
                a.right = contract::ArmKeypose { position: home.position, quat_xyzw: home.quat_xyzw, gripper_open: true, ignore_collisions: true };
                r.execute(&a);
            }
            let s = r.state();
            let lifted = s.xpos[bottle][2] > 1.1 && r.holds(&s, 0, "bottle_body");
            n += 1;
            ok += lifted as i32;
            println!("bottle ({x:.3}, {y:.3}): lifted {lifted}");
        }
    }
    println!("{ok}/{n}");
}
