//! Keypose control on real MuJoCo (no mocks): IK and the joint-space path reach random reachable poses, and
//! invalid or unreachable targets are rejected per arm without ending the episode.

use contract::{Action, ArmKeypose};
use nalgebra::{UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use robot::{ControlConfig, Executor, Robot, Timer, HOME_JOINTS};
use scenes::{Sim, SiteKinematics};

const TABLE_Z: f64 = 0.752;

fn lift_ball_scene() -> Sim {
    Sim::load(&scenes::scene_path("lift_ball.xml"), None).expect("scene loads")
}

#[test]
fn ik_and_control_reach_random_reachable_poses() {
    let mut sim = lift_ball_scene();
    let robot = Robot::from_model(&sim.model).unwrap();
    let mut exec = Executor::new(robot.clone(), ControlConfig::default());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut tested = 0;
    let mut attempts = 0;
    while tested < 8 {
        attempts += 1;
        assert!(attempts < 200, "could not sample reachable poses");
        sim.reset().unwrap();
        exec.home(&mut sim).unwrap();
        // A reachable pose: forward kinematics of a random configuration near home, kept above the table
        // and away from the other arm's half.
        let mut q = sim.qpos().unwrap();
        for arm in &robot.arms {
            for j in 0..7 {
                let [lo, hi] = arm.joint_range[j];
                q[arm.qpos_adr[j]] =
                    (HOME_JOINTS[j] + rng.random_range(-0.6..0.6)).clamp(lo + 0.05, hi - 0.05);
            }
        }
        let kin = sim
            .site_kinematics(&q, &[robot.arms[0].tip_site, robot.arms[1].tip_site])
            .unwrap();
        let ws = ControlConfig::default();
        let inside = |p: &Vector3<f64>| {
            (0..3).all(|a| p[a] > ws.workspace_min[a] + 0.05 && p[a] < ws.workspace_max[a] - 0.05)
        };
        let ok = kin.iter().enumerate().all(|(i, k)| {
            inside(&k.pos)
                && k.pos.z > TABLE_Z + 0.15
                && if i == 0 { k.pos.y > 0.05 } else { k.pos.y < -0.05 }
        });
        if !ok {
            continue;
        }
        let kp = |k: &SiteKinematics| {
            let r = UnitQuaternion::from_matrix(&k.rot);
            ArmKeypose {
                position: k.pos.into(),
                quat_xyzw: [r.i, r.j, r.k, r.w],
                gripper_open: true,
                ignore_collisions: true,
            }
        };
        let action = Action {
            left: kp(&kin[0]),
            right: kp(&kin[1]),
        };
        let out = exec
            .execute(&mut sim, &action, &mut |_| false, &mut Timer::default())
            .unwrap();
        let s = sim.state().unwrap();
        for (i, arm) in robot.arms.iter().enumerate() {
            let err = (arm.tip_pos(&s) - kin[i].pos).norm();
            assert!(
                err < 0.005,
                "{}: missed a reachable pose by {err} m ({out:?})",
                arm.prefix
            );
            assert!(out.reached[i], "{out:?}");
        }
        tested += 1;
    }
}

#[test]
fn unreachable_and_invalid_targets_are_rejected_not_fatal() {
    let mut sim = lift_ball_scene();
    let robot = Robot::from_model(&sim.model).unwrap();
    let mut exec = Executor::new(robot, ControlConfig::default());
    exec.home(&mut sim).unwrap();
    let good = ArmKeypose {
        position: [0.3, 0.3, 1.1],
        quat_xyzw: [1.0, 0.0, 0.0, 0.0],
        gripper_open: true,
        ignore_collisions: false,
    };
    let nan = ArmKeypose {
        position: [f64::NAN, 0.0, 1.0],
        ..good
    };
    let out = exec
        .execute(
            &mut sim,
            &Action {
                left: good,
                right: nan,
            },
            &mut |_| false,
            &mut Timer::default(),
        )
        .unwrap();
    assert!(
        out.rejected[1].as_deref().unwrap().contains("non-finite"),
        "{out:?}"
    );
    let far = ArmKeypose {
        position: [0.3, -0.3, 3.0],
        ..good
    };
    let out = exec
        .execute(
            &mut sim,
            &Action {
                left: good,
                right: far,
            },
            &mut |_| false,
            &mut Timer::default(),
        )
        .unwrap();
    assert!(
        out.rejected[1]
            .as_deref()
            .unwrap()
            .contains("outside the workspace"),
        "{out:?}"
    );
    // Inside the workspace box but beyond the arm's reach: the far corner at the left arm's end, 1.4 m from
    // the right arm's base.
    let beyond = ArmKeypose {
        position: [-0.24, 0.64, 0.76],
        ..good
    };
    let out = exec
        .execute(
            &mut sim,
            &Action {
                left: good,
                right: beyond,
            },
            &mut |_| false,
            &mut Timer::default(),
        )
        .unwrap();
    assert!(
        out.rejected[1].as_deref().unwrap().contains("unreachable"),
        "{out:?}"
    );
    let skewed = ArmKeypose {
        quat_xyzw: [2.0, 0.0, 0.0, 0.0],
        ..good
    };
    let out = exec
        .execute(
            &mut sim,
            &Action {
                left: skewed,
                right: skewed,
            },
            &mut |_| false,
            &mut Timer::default(),
        )
        .unwrap();
    assert!(out.notes.iter().any(|n| n.contains("normalised")), "{out:?}");
}

/// Each arm is sent to where it is, but half a turn round about its approach axis. By default that is not
/// what it holds (RLBench reaches the commanded orientation): the executor either turns the wrist round or
/// reports the keypose unreached, never reached while holding the half turn. With `half_turn_symmetric` the
/// held orientation counts, and the arm stays.
#[test]
fn a_half_turned_target_counts_as_reached_only_with_the_option() {
    let mut sim = lift_ball_scene();
    let robot = Robot::from_model(&sim.model).unwrap();
    for symmetric in [false, true] {
        let cfg = ControlConfig {
            half_turn_symmetric: symmetric,
            ..ControlConfig::default()
        };
        let tol = cfg.reach_tol_rad;
        let mut exec = Executor::new(robot.clone(), cfg);
        sim.reset().unwrap();
        exec.home(&mut sim).unwrap();
        // The wrist's last joint at its limit, so that from here the commanded half turn is out of its range.
        let mut q = sim.qpos().unwrap();
        let mut u = sim.ctrl().unwrap();
        for arm in &robot.arms {
            let adr = arm.qpos_adr[6];
            q[adr] = arm.joint_range[6][1] - 0.1;
            u[arm.actuators[6]] = q[adr];
        }
        sim.set_qpos(&q).unwrap();
        sim.set_ctrl(&u).unwrap();
        sim.forward().unwrap();
        let held = sim.state().unwrap();
        let target = |i: usize| {
            let arm = &robot.arms[i];
            let r = robot::half_turn(&arm.tip_quat(&held));
            (arm.tip_pos(&held), r)
        };
        let kp = |i: usize| {
            let (p, r) = target(i);
            ArmKeypose {
                position: p.into(),
                quat_xyzw: [r.i, r.j, r.k, r.w],
                gripper_open: true,
                ignore_collisions: true,
            }
        };
        let out = exec
            .execute(
                &mut sim,
                &Action {
                    left: kp(0),
                    right: kp(1),
                },
                &mut |_| false,
                &mut Timer::default(),
            )
            .unwrap();
        let s = sim.state().unwrap();
        for (i, arm) in robot.arms.iter().enumerate() {
            let (_, commanded) = target(i);
            let off = arm.tip_quat(&s).angle_to(&commanded);
            let from_held = arm.tip_quat(&s).angle_to(&arm.tip_quat(&held));
            if symmetric {
                assert!(
                    out.reached[i],
                    "{}: the held half turn counts with the option ({out:?})",
                    arm.prefix
                );
                assert!(
                    from_held < tol,
                    "{}: the arm turned {from_held} rad though it held an equivalent orientation",
                    arm.prefix
                );
            } else {
                assert!(
                    out.reached[i] == (off <= tol),
                    "{}: reached {} with the tip {off} rad from the commanded orientation ({out:?})",
                    arm.prefix,
                    out.reached[i]
                );
                assert!(
                    from_held > 1.0 || !out.reached[i],
                    "{}: the held half turn counted as reached",
                    arm.prefix
                );
            }
        }
    }
}
