//! `take_tray_out_of_oven` (TO) on real MuJoCo.

#[macro_use]
mod common;

use common::*;
use scenes::ObjKind;

const TASK: &str = "take_tray_out_of_oven";

common_task_tests!(TASK);

#[test]
#[ignore]
fn debug_trace() {
    let mode = if std::env::var("RLB").is_ok() { robot::GraspMode::Rlbench } else { robot::GraspMode::Physical };
    let mut r = rig_in_mode(TASK, mode);
    let eps: Vec<u64> = std::env::var("EPS").map(|s| s.split(',').map(|x| x.parse().unwrap()).collect()).unwrap_or(vec![0, 1]);
    for ep in eps {
        r.setup(ep, 0);
        let tray = r.id(ObjKind::Body, "tray");
        let door = r.sim.model.jnt_qposadr[r.id(ObjKind::Joint, "oven_door_joint")];
        let rack = r.sim.model.jnt_qposadr[r.id(ObjKind::Joint, "oven_tray_joint")];
        let oven = r.id(ObjKind::Body, "oven");
        println!("ep {ep}: oven at {:?} yaw {:.1}", r.state().xpos[oven], yaw_of(&r.state().xquat[oven]).to_degrees());
        for step in 0..25 {
            let s = r.state();
            let Some(a) = r.task.expert(&s, step) else { break };
            let (s, ok) = if std::env::var("OUTCOME").is_ok() {
                let out = r.exec.execute(&mut r.sim, &a, &mut |_| false, &mut robot::Timer::default()).unwrap();
                println!("   outcome reached {:?} err {:?} rejected {:?}", out.reached, out.pos_err, out.rejected);
                (r.state(), false)
            } else {
                r.execute(&a)
            };
            let arms = r.exec.robot.arm_states(&s);
            let f = |v: [f64; 3]| v.map(|v| (v * 1000.0).round() / 1000.0);
            println!(
                "ep {ep} step {step}: ok {ok} door {:.1} rack {:.3} tray {:?} held L {} | L {:?} want {:?} | R {:?} want {:?}",
                s.qpos[door].to_degrees(),
                s.qpos[rack],
                f(s.xpos[tray]),
                r.holds(&s, 0, "tray"),
                f(arms[0].position),
                f(a.left.position),
                f(arms[1].position),
                f(a.right.position),
            );
            if std::env::var("CONTACTS").is_ok() {
                for c in &s.contacts {
                    let b1 = r.sim.model.geom_bodyid[c.geom1];
                    let b2 = r.sim.model.geom_bodyid[c.geom2];
                    println!("   contact {} - {} ({} {})", r.sim.model.name(ObjKind::Body, b1), r.sim.model.name(ObjKind::Body, b2), r.sim.model.name(ObjKind::Geom, c.geom1), r.sim.model.name(ObjKind::Geom, c.geom2));
                }
            }
            if ok {
                break;
            }
        }
    }
}
