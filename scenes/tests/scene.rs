//! The scenes on real MuJoCo (no mocks): a scene loads and the arms hold their home pose, and every
//! camera's back-projected depth lands on the true surfaces.

use contract::CameraObservation;
use nalgebra::Vector3;
use robot::{ControlConfig, Executor, Robot};
use scenes::{ObjKind, RenderSettings, RenderWhat, Sim};

/// The six PerAct2 cameras every scene has.
const CAMERAS: [&str; 6] = [
    "front",
    "wrist_left",
    "wrist_right",
    "overhead",
    "over_shoulder_left",
    "over_shoulder_right",
];
/// The table top (PerAct2: 0.7500).
const TABLE_Z: f64 = 0.750;

fn lift_ball_scene(render: bool) -> Sim {
    Sim::load(
        &scenes::scene_path("lift_ball.xml"),
        render.then(RenderSettings::default),
    )
    .expect("scene loads")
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
        let d = (arm.tip_pos(&after) - arm.tip_pos(&before)).norm();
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
    let radius = sim.model.geom_size_of("ball").unwrap()[0];
    let joint = sim.model.id(ObjKind::Joint, "ball_joint").unwrap();
    let adr = sim.model.jnt_qposadr[joint];
    let center = [0.3, 0.0, TABLE_Z + radius];
    let mut q = sim.qpos().unwrap();
    q[adr..adr + 3].copy_from_slice(&center);
    sim.set_qpos(&q).unwrap();
    sim.forward().unwrap();
    let ball_geom = sim.model.id(ObjKind::Geom, "ball").unwrap() as i32;
    let table_geom = sim.model.id(ObjKind::Geom, "table").unwrap() as i32;
    let ids: Vec<usize> = CAMERAS
        .iter()
        .map(|c| sim.model.id(ObjKind::Camera, c).unwrap())
        .collect();
    let mut views = sim
        .render(
            &ids,
            RenderWhat {
                rgb: true,
                depth: true,
                segmentation: true,
            },
        )
        .unwrap();
    views.iter_mut().for_each(CameraObservation::compute_point_cloud);
    assert_eq!(views.len(), 6);
    let c = Vector3::from(center);
    for v in &views {
        let (mut n_ball, mut n_table, mut worst_ball, mut worst_table) = (0, 0, 0.0f64, 0.0f64);
        for i in 0..v.width * v.height {
            let p = v.point_cloud[i];
            if v.depth[i] == 0.0 {
                assert!(
                    p[0].is_nan(),
                    "{}: invalid depth must give an invalid point",
                    v.name
                );
                continue;
            }
            // Skip pixels on a silhouette edge, where the sample may fall on either surface.
            let (u, r) = (i % v.width, i / v.width);
            if u == 0 || r == 0 || u + 1 == v.width || r + 1 == v.height {
                continue;
            }
            let same = [i - 1, i + 1, i - v.width, i + v.width]
                .iter()
                .all(|&j| v.segmentation[j] == v.segmentation[i]);
            if !same {
                continue;
            }
            let pw = Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64);
            if v.segmentation[i] == ball_geom {
                n_ball += 1;
                worst_ball = worst_ball.max(((pw - c).norm() - radius).abs());
            } else if v.segmentation[i] == table_geom {
                n_table += 1;
                worst_table = worst_table.max((pw.z - TABLE_Z).abs());
            }
        }
        assert!(
            n_ball + n_table > 500,
            "{}: sees too little of the ball and table ({n_ball}, {n_table} px)",
            v.name
        );
        assert!(
            worst_ball < 0.002,
            "{}: ball points off the sphere by {worst_ball} m",
            v.name
        );
        assert!(
            worst_table < 0.002,
            "{}: table points off the tabletop by {worst_table} m",
            v.name
        );
        if !v.name.starts_with("wrist") {
            assert!(
                n_ball > 200,
                "{}: the ball should be in view ({n_ball} px)",
                v.name
            );
        }
    }
}
