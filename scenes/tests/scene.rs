//! Tests on real MuJoCo (no mocks): the scene, the cameras' geometry, IK and control, the lift_ball expert.

mod task_util;

use harness::control::{ControlConfig, Executor};
use harness::episode::Worker;
use harness::observe::{render_cameras, ALL_CAMERAS};
use harness::records::RunConfig;
use harness::timing::Timer;
use nalgebra::{UnitQuaternion, Vector3};
use contract::{Action, ArmKeypose};
use rand::{Rng, SeedableRng};
use scenes::{ObjKind, RenderSettings, Robot, Sim};

fn lift_ball_scene(render: bool) -> Sim {
    Sim::load(&scenes::scene_path("lift_ball.xml"), render.then(RenderSettings::default)).expect("scene loads")
}

fn config(policy: &str) -> RunConfig {
    task_util::config("lift_ball", policy, None)
}

#[test]
fn scene_loads_and_arms_hold_home() {
    let mut sim = lift_ball_scene(false);
    let robot = Robot::from_model(&sim.model).unwrap();
    let mut exec = Executor::new(robot.clone(), ControlConfig::default());
    exec.home(&mut sim).unwrap();
    let before = sim.state().unwrap();
    // Two seconds of holding the home command: gravity compensation plus position control keep it there.
    for _ in 0..100 {
        let u = sim.ctrl().unwrap();
        sim.set_ctrl_and_step(&u, 10).unwrap();
    }
    let after = sim.state().unwrap();
    for arm in &robot.arms {
        let d = (arm.tcp_pos(&after) - arm.tcp_pos(&before)).norm();
        assert!(d < 0.002, "{} tcp drifted {d} m at home", arm.prefix);
        assert!(arm.gripper_is_open(&after.qpos));
    }
    let ball = sim.model.id(ObjKind::Body, "ball").unwrap();
    let dz = (after.xpos[ball][2] - before.xpos[ball][2]).abs();
    assert!(dz < 0.002, "ball moved {dz} m while resting");
}

#[test]
fn backprojected_depth_lands_on_true_surfaces_in_every_camera() {
    let mut sim = lift_ball_scene(true);
    let robot = Robot::from_model(&sim.model).unwrap();
    let mut exec = Executor::new(robot, ControlConfig::default());
    exec.home(&mut sim).unwrap();
    // Put the ball at a known place inside every static camera's view.
    let joint = sim.model.id(ObjKind::Joint, "ball_joint").unwrap();
    let adr = sim.model.jnt_qposadr[joint];
    let center = [0.3, 0.0, 0.752 + 0.15];
    let mut q = sim.qpos().unwrap();
    q[adr..adr + 3].copy_from_slice(&center);
    sim.set_qpos(&q).unwrap();
    sim.forward().unwrap();
    let ball_geom = sim.model.id(ObjKind::Geom, "ball").unwrap() as i32;
    let table_geom = sim.model.id(ObjKind::Geom, "table").unwrap() as i32;
    let names: Vec<String> = ALL_CAMERAS.iter().map(|s| s.to_string()).collect();
    let ids = harness::observe::camera_ids(&sim, &names).unwrap();
    let views = render_cameras(&mut sim, &ids, true, &mut Timer::default()).unwrap();
    assert_eq!(views.len(), 6);
    let c = Vector3::from(center);
    for v in &views {
        let (mut n_ball, mut n_table, mut worst_ball, mut worst_table) = (0, 0, 0.0f64, 0.0f64);
        for i in 0..v.width * v.height {
            let p = v.point_cloud[i];
            if v.depth[i] == 0.0 {
                assert!(p[0].is_nan(), "{}: invalid depth must give an invalid point", v.name);
                continue;
            }
            // Skip pixels on a silhouette edge, where the sample may fall on either surface.
            let (u, r) = (i % v.width, i / v.width);
            if u == 0 || r == 0 || u + 1 == v.width || r + 1 == v.height {
                continue;
            }
            let same = [i - 1, i + 1, i - v.width, i + v.width].iter().all(|&j| v.segmentation[j] == v.segmentation[i]);
            if !same {
                continue;
            }
            let pw = Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64);
            if v.segmentation[i] == ball_geom {
                n_ball += 1;
                worst_ball = worst_ball.max(((pw - c).norm() - 0.15).abs());
            } else if v.segmentation[i] == table_geom {
                n_table += 1;
                worst_table = worst_table.max((pw.z - 0.752).abs());
            }
        }
        assert!(n_ball + n_table > 500, "{}: sees too little of the ball and table ({n_ball}, {n_table} px)", v.name);
        assert!(worst_ball < 0.002, "{}: ball points off the sphere by {worst_ball} m", v.name);
        assert!(worst_table < 0.002, "{}: table points off the tabletop by {worst_table} m", v.name);
        if !v.name.starts_with("wrist") {
            assert!(n_ball > 200, "{}: the ball should be in view ({n_ball} px)", v.name);
        }
    }
}

#[test]
fn ik_and_control_reach_random_reachable_poses() {
    let mut sim = lift_ball_scene(false);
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
                q[arm.qpos_adr[j]] = (scenes::robot::HOME_JOINTS[j] + rng.random_range(-0.6..0.6)).clamp(lo + 0.05, hi - 0.05);
            }
        }
        let kin = sim.site_kinematics(&q, &[robot.arms[0].tcp_site, robot.arms[1].tcp_site]).unwrap();
        let ws = ControlConfig::default();
        let inside = |p: &Vector3<f64>| (0..3).all(|a| p[a] > ws.workspace_min[a] + 0.05 && p[a] < ws.workspace_max[a] - 0.05);
        let ok = kin.iter().enumerate().all(|(i, k)| inside(&k.pos) && k.pos.z > 0.752 + 0.15 && if i == 0 { k.pos.y > 0.05 } else { k.pos.y < -0.05 });
        if !ok {
            continue;
        }
        let kp = |k: &scenes::SiteKinematics| {
            let r = UnitQuaternion::from_matrix(&k.rot);
            ArmKeypose { position: k.pos.into(), quat_xyzw: [r.i, r.j, r.k, r.w], gripper_open: true, ignore_collisions: true }
        };
        let action = Action { left: kp(&kin[0]), right: kp(&kin[1]) };
        let out = exec.execute(&mut sim, &action, &mut |_| false, &mut Timer::default()).unwrap();
        let s = sim.state().unwrap();
        for (i, arm) in robot.arms.iter().enumerate() {
            let err = (arm.tcp_pos(&s) - kin[i].pos).norm();
            assert!(err < 0.005, "{}: missed a reachable pose by {err} m ({out:?})", arm.prefix);
            assert!(out.reached[i], "{out:?}");
        }
        tested += 1;
    }
}

#[test]
fn unreachable_and_invalid_targets_are_rejected_not_fatal() {
    let mut sim = lift_ball_scene(false);
    let robot = Robot::from_model(&sim.model).unwrap();
    let mut exec = Executor::new(robot, ControlConfig::default());
    exec.home(&mut sim).unwrap();
    let good = ArmKeypose { position: [0.3, 0.3, 1.1], quat_xyzw: [1.0, 0.0, 0.0, 0.0], gripper_open: true, ignore_collisions: false };
    let nan = ArmKeypose { position: [f64::NAN, 0.0, 1.0], ..good };
    let out = exec.execute(&mut sim, &Action { left: good, right: nan }, &mut |_| false, &mut Timer::default()).unwrap();
    assert!(out.rejected[1].as_deref().unwrap().contains("non-finite"), "{out:?}");
    let far = ArmKeypose { position: [0.3, -0.3, 3.0], ..good };
    let out = exec.execute(&mut sim, &Action { left: good, right: far }, &mut |_| false, &mut Timer::default()).unwrap();
    assert!(out.rejected[1].as_deref().unwrap().contains("outside the workspace"), "{out:?}");
    // Inside the workspace box but beyond the arm's reach.
    let beyond = ArmKeypose { position: [0.74, -0.64, 0.76], ..good };
    let out = exec.execute(&mut sim, &Action { left: good, right: beyond }, &mut |_| false, &mut Timer::default()).unwrap();
    assert!(out.rejected[1].as_deref().unwrap().contains("unreachable"), "{out:?}");
    let skewed = ArmKeypose { quat_xyzw: [2.0, 0.0, 0.0, 0.0], ..good };
    let out = exec.execute(&mut sim, &Action { left: skewed, right: skewed }, &mut |_| false, &mut Timer::default()).unwrap();
    assert!(out.notes.iter().any(|n| n.contains("normalised")), "{out:?}");
}

#[test]
fn lift_ball_expert_succeeds_and_noop_fails() {
    let spec = tasks::find("lift_ball").unwrap();
    let mut oracle = Worker::new(spec, policy::make_builtin("oracle").unwrap(), &config("oracle"), false).unwrap();
    let mut noop = Worker::new(spec, policy::make_builtin("noop").unwrap(), &config("noop"), false).unwrap();
    for ep in 0..5 {
        let r = oracle.run_episode(ep).unwrap();
        assert!(r.success, "oracle failed episode {ep}: {r:?}");
        assert!(r.keyposes <= 4);
        let r = noop.run_episode(ep).unwrap();
        assert!(!r.success, "noop succeeded on episode {ep}");
        assert_eq!(r.keyposes, 25);
    }
}

#[test]
fn episode_setup_is_reproducible_from_the_seed() {
    let spec = tasks::find("lift_ball").unwrap();
    let mut a = Worker::new(spec, policy::make_builtin("noop").unwrap(), &config("noop"), false).unwrap();
    let ball = a.sim.model.id(ObjKind::Body, "ball").unwrap();
    let start = |w: &mut Worker, ep: u64| {
        let seed = harness::seed::episode_seed(0, "lift_ball", ep);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        w.sim.reset().unwrap();
        w.exec.home(&mut w.sim).unwrap();
        w.task.setup(&mut w.sim, &mut rng, 0).unwrap();
        w.sim.state().unwrap().xpos[ball]
    };
    let p0 = start(&mut a, 3);
    let p1 = start(&mut a, 4);
    let p0_again = start(&mut a, 3);
    assert_eq!(p0, p0_again);
    assert_ne!(p0, p1);
    // Randomisation stays in range: the root within ±0.1 m of (0.25, 0), the ball resting on the table.
    for ep in 0..50 {
        let p = start(&mut a, ep);
        assert!((p[0] - 0.25).abs() < 0.1 + 0.06 && p[1].abs() < 0.1 + 0.06, "{p:?}");
        assert!((p[2] - 0.902).abs() < 1e-9);
    }
}
