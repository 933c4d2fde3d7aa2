//! PerAct2's robot layout on real MuJoCo: forward kinematics of both arms lands on the tool poses PerAct2's
//! CoppeliaSim scene records (home and two other postures), and the two arms are physical to each other.
//!
//! Reference poses: `tcp_matrix` of alinjar1996/3d_flowmatch_actor@85c2b83
//! tests/fixtures/source_arm_kinematics.json (CoppeliaSim 4.1 on PerAct2's task_design_bimanual.ttt, no
//! physics), copied here: joints, then per arm the tip position and rotation (rows).

use nalgebra::{Matrix3, Vector3};
use robot::{ControlConfig, Executor, Robot, Timer, HOME_JOINTS};
use scenes::Sim;

const POSTURES: [[f64; 7]; 3] = [
    [
        3.5779521567746997e-09,
        0.1745329201221466,
        3.305009599330333e-08,
        -0.8726646304130554,
        -1.1409618139168742e-07,
        1.2217304706573486,
        0.7853981256484985,
    ],
    [
        0.10000000149011612,
        0.2945329248905182,
        -0.07999996840953827,
        -1.0726646184921265,
        0.09999988228082657,
        1.3417304754257202,
        0.7353981137275696,
    ],
    [
        -0.20000000298023224,
        0.024532919749617577,
        0.12000003457069397,
        -0.9726646542549133,
        -0.2000001072883606,
        1.4417304992675781,
        0.9353981018066406,
    ],
];
/// Per posture: left tip, right tip (world metres).
const TIPS: [[[f64; 3]; 2]; 3] = [
    [
        [0.3015739619731903, 0.06802654266357422, 1.473408818244934],
        [0.24597758054733276, -0.2418326884508133, 1.4734092950820923],
    ],
    [
        [0.3656419813632965, 0.11708539724349976, 1.3323404788970947],
        [0.1778777539730072, -0.2851203978061676, 1.3323405981063843],
    ],
    [
        [0.28566500544548035, -0.022048264741897583, 1.5510197877883911],
        [0.2696768641471863, -0.15348738431930542, 1.551020622253418],
    ],
];
/// Tip rotations at home (rows), left then right.
const HOME_ROT: [[[f64; 3]; 3]; 2] = [
    [
        [-0.9666067361831665, -0.08715712279081345, 0.24098800122737885],
        [-0.08456792682409286, 0.99619460105896, 0.021086256951093674],
        [-0.2419087439775467, 2.263113856315613e-06, -0.9702991247177124],
    ],
    [
        [0.9702990055084229, 8.167579608198139e-07, -0.24190868437290192],
        [1.0275042541252333e-06, -1.000000238418579, 7.450265684383339e-07],
        [-0.24190868437290192, -9.714607358546345e-07, -0.970299243927002],
    ],
];

fn scene() -> (Sim, Robot) {
    let sim = Sim::load(&scenes::scene_path("lift_ball.xml"), None).expect("scene loads");
    let robot = Robot::from_model(&sim.model).unwrap();
    (sim, robot)
}

#[test]
fn forward_kinematics_lands_on_peract2s_recorded_tips() {
    let (sim, robot) = scene();
    assert!(
        HOME_JOINTS
            .iter()
            .zip(POSTURES[0])
            .all(|(a, b)| (a - b).abs() < 1e-6),
        "home is PerAct2's home"
    );
    for (k, joints) in POSTURES.iter().enumerate() {
        let mut q = sim.qpos().unwrap();
        for arm in &robot.arms {
            for j in 0..7 {
                q[arm.qpos_adr[j]] = joints[j];
            }
        }
        let kin = sim
            .site_kinematics(&q, &[robot.arms[0].tip_site, robot.arms[1].tip_site])
            .unwrap();
        for a in 0..2 {
            let err = (kin[a].pos - Vector3::from(TIPS[k][a])).norm();
            assert!(
                err < 1e-3,
                "posture {k}, {}: tip {:?} is {:.2} mm from PerAct2's",
                robot.arms[a].prefix,
                kin[a].pos,
                err * 1e3
            );
            if k == 0 {
                let r = Matrix3::from_fn(|i, j| HOME_ROT[a][i][j]);
                assert!(
                    (kin[a].rot - r).abs().max() < 1e-3,
                    "{}: home tip rotation {} differs from {}",
                    robot.arms[a].prefix,
                    kin[a].rot,
                    r
                );
            }
        }
    }
}

#[test]
fn the_arms_stand_at_opposite_ends_facing_each_other() {
    let (mut sim, _) = scene();
    sim.forward().unwrap();
    let s = sim.state().unwrap();
    let base = |n: &str| s.xpos[sim.model.id(scenes::ObjKind::Body, n).unwrap()];
    let (l, r) = (base("left_link0"), base("right_link0"));
    assert!(
        l[0] < -0.2 && r[0] > 0.75,
        "left at the −x end, right at the +x end: {l:?} {r:?}"
    );
    assert!(
        (l[2] - 0.7502).abs() < 1e-3 && (r[2] - 0.7502).abs() < 1e-3,
        "both on the table top"
    );
}

#[test]
fn the_two_arms_collide_with_each_other() {
    let (mut sim, robot) = scene();
    let mut exec = Executor::new(robot.clone(), ControlConfig::default());
    sim.reset().unwrap();
    exec.home(&mut sim).unwrap();
    // Both grippers sent to the same point between the bases: they must meet, not pass through.
    let target = contract::ArmKeypose {
        position: [0.27, -0.09, 1.05],
        quat_xyzw: [1.0, 0.0, 0.0, 0.0],
        gripper_open: true,
        ignore_collisions: false,
    };
    let action = contract::Action {
        left: target,
        right: target,
    };
    let arm_of: Vec<Option<usize>> = (0..sim.model.ngeom)
        .map(|g| {
            robot
                .arms
                .iter()
                .position(|a| a.bodies.contains(&sim.model.geom_bodyid[g]))
        })
        .collect();
    let mut touched = false;
    let mut watch = |s: &scenes::SimState| {
        touched |= s
            .contacts
            .iter()
            .any(|c| matches!((arm_of[c.geom1], arm_of[c.geom2]), (Some(a), Some(b)) if a != b));
        false
    };
    exec.execute(&mut sim, &action, &mut watch, &mut Timer::default())
        .unwrap();
    let s = sim.state().unwrap();
    let gap = (robot.arms[0].tip_pos(&s) - robot.arms[1].tip_pos(&s)).norm();
    assert!(
        touched || gap > 0.05,
        "the grippers overlap ({gap} m apart) without a contact between the arms"
    );
    assert!(touched, "the arms never touched on their way to one point");
}
