//! The perception policy's estimators for the articulated and many-part tasks (ID, BF, PL, TO, SW, SR) on
//! real MuJoCo: what each estimator makes of the rendered views (clean depth, segmentation, the harness's
//! default cameras front, wrist_left and wrist_right at 256²) against the true state along the expert's own
//! episode, and episodes driven by the expert on the estimates alone succeeding. The rig is
//! `tests/perception.rs`'s: a second instance of the task, never set up from the scene, `perceive_episode`
//! at step 0, then per keypose `Seen::belief`, `perceive` and that instance's `expert`.
//!
//! Tolerances (why): bodies within 3 mm and 2° (modulo their symmetry), sites (handles) within 3 mm, as
//! `tests/perception.rs`: the executor reaches a target within 5 mm and 0.05 rad, so an estimate within
//! these changes no keypose by more than the executor's own error. Joint values: a slide (a drawer) within
//! 3 mm; a hinge (a door) within 1°, which moves a handle 0.2–0.3 m from its hinge by at most 5 mm (the
//! handle's own site is checked at 3 mm besides). Only what the belief filled is compared, and every
//! checked quantity must be filled at the start.

#[macro_use]
mod common;

use common::*;
use contract::{Action, ArmState, CameraObservation};
use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use scenes::{ObjKind, RenderWhat, SimState};
use tasks::perceive::{body_pose, Seen};
use tasks::Task;

const CAMERAS: [&str; 3] = ["front", "wrist_left", "wrist_right"];
const POSITION_TOL: f64 = 0.003;
const ANGLE_TOL: f64 = 2.0 * std::f64::consts::PI / 180.0;
const SLIDE_TOL: f64 = 0.003;
const HINGE_TOL: f64 = 1.0 * std::f64::consts::PI / 180.0;
const PI: f64 = std::f64::consts::PI;

fn views(r: &mut Rig) -> Vec<CameraObservation> {
    let cams: Vec<usize> = CAMERAS.iter().map(|c| r.id(ObjKind::Camera, c)).collect();
    let mut v = r.sim.render(&cams, RenderWhat { rgb: true, depth: true, segmentation: true }).unwrap();
    v.iter_mut().for_each(CameraObservation::compute_point_cloud);
    v
}

fn perceiving(task: &str) -> (Rig, Box<dyn Task>) {
    let r = rendering_rig(task);
    let robot = robot::Robot::from_model(&r.sim.model).unwrap();
    let p = (r.spec.build)(&r.sim.model, &robot).unwrap();
    (r, p)
}

struct Perceived {
    belief: SimState,
    action: Result<Option<Action>, String>,
}

fn perceive_step(r: &mut Rig, p: &mut dyn Task, history: &[[ArmState; 2]; 3], variation: u32, instruction: &str, step: u32) -> Perceived {
    let v = views(r);
    let seen = Seen { views: &v, proprio: history, variation, instruction };
    if step == 0 {
        if let Err(e) = p.perceive_episode(&seen) {
            return Perceived { belief: SimState::default(), action: Err(format!("{e:#}")) };
        }
    }
    let mut belief = seen.belief(&r.sim.model, &r.exec.robot);
    match p.perceive(&seen, step, &mut belief) {
        Ok(()) => {
            let action = p.expert(&belief, step);
            Perceived { belief, action: Ok(action) }
        }
        Err(e) => Perceived { belief, action: Err(format!("{e:#}")) },
    }
}

/// What is compared with the truth.
enum Check {
    /// A body's position, and its orientation modulo turns about its own z by `period` (None: position
    /// only); `horizontal`: only x and y.
    Body { name: &'static str, period: Option<f64>, horizontal: bool },
    /// Only a body's y (what SW's expert reads of the dirt).
    BodyY(&'static str),
    /// A joint's value (its first qpos), within `tol`.
    Joint { name: &'static str, tol: f64 },
    /// A site's position.
    Site(&'static str),
}

const fn body(name: &'static str, period: Option<f64>) -> Check {
    Check::Body { name, period, horizontal: false }
}

fn finite(x: &[f64]) -> bool {
    x.iter().all(|c| c.is_finite())
}

fn min_turn_angle(est: &UnitQuaternion<f64>, truth: &UnitQuaternion<f64>, period: f64) -> f64 {
    let n = (2.0 * PI / period).round() as i32;
    (0..n).map(|k| (est * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), period * k as f64)).angle_to(truth)).fold(f64::INFINITY, f64::min)
}

/// Compares every check the belief filled with the truth; returns how many were compared.
fn compare(r: &Rig, belief: &SimState, truth: &SimState, checks: &[Check], what: &str) -> usize {
    let mut n = 0;
    for c in checks {
        match *c {
            Check::Body { name, period, horizontal } => {
                let b = r.id(ObjKind::Body, name);
                if !finite(&belief.xpos[b]) {
                    continue;
                }
                n += 1;
                let tru = body_pose(truth, b);
                let mut p = Vector3::from(belief.xpos[b]);
                if horizontal {
                    p.z = tru.translation.vector.z;
                }
                let d = (p - tru.translation.vector).norm();
                assert!(d < POSITION_TOL, "{what}: {name} off by {:.2} mm ({p:?} vs {:?})", 1e3 * d, tru.translation.vector);
                if let (Some(period), true) = (period, finite(&belief.xquat[b])) {
                    let est: Isometry3<f64> = body_pose(belief, b);
                    let a = min_turn_angle(&est.rotation, &tru.rotation, period);
                    assert!(a < ANGLE_TOL, "{what}: {name} turned {:.2}° off", a.to_degrees());
                }
            }
            Check::BodyY(name) => {
                let b = r.id(ObjKind::Body, name);
                if !belief.xpos[b][1].is_finite() {
                    continue;
                }
                n += 1;
                let d = (belief.xpos[b][1] - truth.xpos[b][1]).abs();
                assert!(d < POSITION_TOL, "{what}: {name}'s y off by {:.2} mm", 1e3 * d);
            }
            Check::Joint { name, tol } => {
                let adr = r.sim.model.jnt_qposadr[r.id(ObjKind::Joint, name)];
                if !belief.qpos[adr].is_finite() {
                    continue;
                }
                n += 1;
                let d = (belief.qpos[adr] - truth.qpos[adr]).abs();
                assert!(d < tol, "{what}: joint {name} at {:.4}, truly {:.4}", belief.qpos[adr], truth.qpos[adr]);
            }
            Check::Site(name) => {
                let s = r.id(ObjKind::Site, name);
                if !finite(&belief.site_xpos[s]) {
                    continue;
                }
                n += 1;
                let d = (Vector3::from(belief.site_xpos[s]) - Vector3::from(truth.site_xpos[s])).norm();
                assert!(d < POSITION_TOL, "{what}: site {name} off by {:.2} mm", 1e3 * d);
            }
        }
    }
    n
}

/// The estimator along the expert's own episode (the expert on the true state drives it, so a wrong
/// estimate is caught at the step it happens): at each keypose the belief matches the truth wherever it was
/// filled, and at the start every check is filled. `checks` may depend on the episode's variation.
fn estimates_follow_the_expert(task: &str, eps: std::ops::Range<u64>, checks: &dyn Fn(u32) -> Vec<Check>) {
    let (mut r, mut p) = perceiving(task);
    for ep in eps {
        let (variation, instruction) = r.setup_drawn(ep);
        let checks = checks(variation);
        let mut history = [r.exec.robot.arm_states(&r.state()); 3];
        for step in 0..MAX_KEYPOSES {
            let truth = r.state();
            let seen = perceive_step(&mut r, &mut *p, &history, variation, &instruction, step);
            let what = format!("{task} episode {ep} (variation {variation}) step {step}");
            let action = seen.action.unwrap_or_else(|e| panic!("{what}: {e}"));
            let n = compare(&r, &seen.belief, &truth, &checks, &what);
            if step == 0 {
                assert_eq!(n, checks.len(), "{what}: the estimator left some checked quantity unfilled");
            }
            if action.is_none() {
                break;
            }
            let Some(expert) = r.task.expert(&truth, step) else { break };
            let done = r.execute(&expert).1;
            history = [history[1], history[2], r.exec.robot.arm_states(&r.state())];
            if done {
                break;
            }
        }
    }
}

/// Episodes driven by the perception instance's keyposes alone succeed.
fn perception_succeeds(task: &str, eps: std::ops::Range<u64>) {
    let (mut r, mut p) = perceiving(task);
    for ep in eps {
        let (variation, instruction) = r.setup_drawn(ep);
        let mut history = [r.exec.robot.arm_states(&r.state()); 3];
        let mut ok = false;
        for step in 0..MAX_KEYPOSES {
            let seen = perceive_step(&mut r, &mut *p, &history, variation, &instruction, step);
            let Some(action) = seen.action.unwrap_or_else(|e| panic!("{task} episode {ep} step {step}: {e}")) else { break };
            ok = r.execute(&action).1;
            history = [history[1], history[2], r.exec.robot.arm_states(&r.state())];
            if ok {
                break;
            }
        }
        assert!(ok, "{task}: perception failed episode {ep} (variation {variation})");
    }
}

const DRAWERS: [&str; 3] = ["bottom", "middle", "top"];

fn drawer_checks(variation: u32) -> Vec<Check> {
    let o = DRAWERS[variation as usize];
    let leak = |s: String| -> &'static str { Box::leak(s.into_boxed_str()) };
    vec![
        body("chest", Some(2.0 * PI)),
        Check::Joint { name: leak(format!("drawer_joint_{o}")), tol: SLIDE_TOL },
        body(leak(format!("drawer_{o}")), Some(2.0 * PI)),
        Check::Site(leak(format!("handle_{o}"))),
        body("item", Some(PI / 2.0)),
    ]
}

#[test]
fn put_item_in_drawer_estimates() {
    // Six episodes: every drawer twice (the variation is drawn from the episode's seed).
    estimates_follow_the_expert("put_item_in_drawer", 0..6, &drawer_checks);
}

#[test]
fn put_item_in_drawer_perception_succeeds() {
    perception_succeeds("put_item_in_drawer", 0..3);
}


#[test]
fn put_bottle_in_fridge_estimates() {
    // The bottle by its position (it is round about its axis; the expert reads no more of it).
    let checks = |_| vec![body("fridge", Some(2.0 * PI)), Check::Joint { name: "top_joint", tol: HINGE_TOL }, body("door_top", Some(2.0 * PI)), Check::Site("handle_top_grasp"), body("bottle", None)];
    estimates_follow_the_expert("put_bottle_in_fridge", 0..3, &checks);
}

#[test]
fn put_bottle_in_fridge_perception_succeeds() {
    perception_succeeds("put_bottle_in_fridge", 0..3);
}

#[test]
#[ignore]
fn scratch_drawer() {
    use rand::SeedableRng;
    use tasks::perceive::*;
    let (mut r, _p) = perceiving("put_item_in_drawer");
    let seed: u64 = std::env::var("SEED").unwrap().parse().unwrap();
    let variation: u32 = std::env::var("VAR").unwrap().parse().unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    r.sim.reset().unwrap();
    r.exec.home(&mut r.sim).unwrap();
    let ep = r.task.setup(&mut scenes::SceneWriter::new(&mut r.sim), &mut rng, variation).unwrap();
    r.sim.forward().unwrap();
    r.episode = Some(ep);
    let o = DRAWERS[variation as usize];
    for step in 0..1 {
        let truth = r.state();
        let v = views(&mut r);
        let history = [r.exec.robot.arm_states(&r.state()); 3];
        let seen = Seen { views: &v, proprio: &history, variation, instruction: "" };
        let m = &r.sim.model;
        let db = r.id(ObjKind::Body, &format!("drawer_{o}"));
        let geoms = visible_geoms(m, db, &[r.id(ObjKind::Geom, &format!("success_{o}"))]);
        for g in &geoms {
            let n: Vec<usize> = v.iter().map(|view| seen_in(view, *g)).collect();
            println!("step {step} {} {:?}", m.name(ObjKind::Geom, *g), n);
        }
        let shape = Shape::of_geoms(m, &geoms).unwrap();
        let chest = body_pose(&truth, r.id(ObjKind::Body, "chest"));
        let j = Jointed::of_body(m, db).unwrap();
        let q = truth.qpos[m.jnt_qposadr[r.id(ObjKind::Joint, &format!("drawer_joint_{o}"))]];
        let cb = r.id(ObjKind::Body, "chest");
        let cg = visible_geoms(m, cb, &[]);
        for g in &cg {
            let n: Vec<usize> = v.iter().map(|view| seen_in(view, *g)).collect();
            println!("chest {} {:?}", m.name(ObjKind::Geom, *g), n);
        }
        let cs = Shape::of_geoms(m, &cg).unwrap();
        let cp = seen.points_balanced(&cg, 60);
        let inits = offset_upright_inits(&cs, &cp, 0.752, &[-0.19, 0.0, 0.19]);
        let hull = fit_best(&cs.hull(), &cp, &inits, Dof::Upright).unwrap();
        let full = fit_walled(&cs, &cp, &inits, Dof::Upright).unwrap();
        let inv = chest.rotation.inverse();
        println!("hull {:?} rms {} | full {:?} rms {} | yaw {} {}", inv * (hull.pose.translation.vector - chest.translation.vector), hull.rms, inv * (full.pose.translation.vector - chest.translation.vector), full.rms, yaw_of(&hull.pose) - yaw_of(&chest), yaw_of(&full.pose) - yaw_of(&chest));
        let sight = seen.sightings(&geoms);
        println!("full fit {:?}", fit_joint(&shape, &sight, &|x| chest * j.in_parent(x), j.range, 121, 0.0));
        for dq in [0.0, 0.0025, 0.005, 0.0075, 0.01, 0.0125, 0.015] {
            let (qq, rms) = fit_joint(&shape, &sight, &|x| chest * j.in_parent(x), [q + dq - 0.0001, q + dq + 0.0001], 2, 0.0);
            println!("  q {:.4} rms {:.5} pts {}", qq, rms, rms_on(&shape, &sight.iter().map(|s| s.point).collect::<Vec<_>>(), &(chest * j.in_parent(q + dq))));
        }
        let a = r.task.expert(&truth, step).unwrap();
        r.execute(&a);
    }
}

fn seen_in(v: &CameraObservation, g: usize) -> usize {
    v.segmentation.iter().filter(|&&s| s == g as i32).count()
}
