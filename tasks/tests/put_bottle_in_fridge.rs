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
        let bottle = r.id(ObjKind::Body, "bottle");
        let door = r.sim.model.jnt_qposadr[r.id(ObjKind::Joint, "top_joint")];
        for step in 0..25 {
            let s = r.state();
            let Some(a) = r.task.expert(&s, step) else { break };
            let (s, ok) = r.execute(&a);
            let arms = r.exec.robot.arm_states(&s);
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
