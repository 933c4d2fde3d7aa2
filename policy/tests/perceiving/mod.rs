//! The estimator tests' rig: the task tests' rig (`tasks/tests/common`: a task on its real scene, the
//! robot's executor, episodes from a seed), the views a camera policy gets, and one perception step of the
//! task's perceiver (its estimator and expert), which never sees the rig's state.
#![allow(dead_code)] // each test file uses its own subset

#[path = "../../../tasks/tests/common/mod.rs"]
#[macro_use]
pub mod common;

pub use common::*;
use contract::{ArmState, CameraObservation};
use nalgebra::{UnitQuaternion, Vector3};
use policy::perception::view::Seen;
use policy::perception::{perceiver, Perceived, Perceiver};
use scenes::{ObjKind, RenderWhat};
use tasks::expert::{Field, Value};

/// The harness's default cameras.
pub const CAMERAS: [&str; 3] = ["front", "wrist_left", "wrist_right"];

/// The views a camera policy gets (clean depth, its point cloud, segmentation).
pub fn views(r: &mut Rig) -> Vec<CameraObservation> {
    let cams: Vec<usize> = CAMERAS.iter().map(|c| r.id(ObjKind::Camera, c)).collect();
    let what = RenderWhat {
        rgb: true,
        depth: true,
        segmentation: true,
    };
    let mut v = r.sim.render(&cams, what).unwrap();
    v.iter_mut().for_each(CameraObservation::compute_point_cloud);
    v
}

/// A rig that renders, and the perceiver of its task (built from the scene's model only).
pub fn perceiving(task: &str) -> (Rig, Box<dyn Perceiver>) {
    let r = rendering_rig(task);
    let p = perceiver(r.spec, &r.sim.model, &r.exec.robot).unwrap();
    (r, p)
}

/// One perception step on what the rig's scene looks like now.
pub fn perceive_step(
    r: &mut Rig,
    p: &mut dyn Perceiver,
    history: &[[ArmState; 2]; 3],
    variation: u32,
    instruction: &str,
    step: u32,
) -> Perceived {
    let v = views(r);
    let seen = Seen {
        views: &v,
        proprio: history,
        variation,
        instruction,
    };
    p.step(&seen, step)
}

/// Tolerances (why): positions 3 mm and orientations 2° (modulo the shape's symmetry): the executor reaches
/// a target within 5 mm and 0.05 rad, and the experts' own margins are of that order (LB squeezes 8 mm into
/// the ball, DB presses a cap of 28 mm radius, the handover pads cover 2 cm of a 4 cm cube, LT's pinch lies
/// 2 cm inside the tray's end), so an estimate within these changes no keypose by more than the executor's
/// own error. A slide's travel within 3 mm; a hinge within 1°, which moves a door handle 0.29–0.32 m from
/// its hinge by 5 mm. A test may loosen one field, saying why at the test.
pub const POSITION_TOL: f64 = 0.003;
pub const ANGLE_TOL: f64 = 2.0 * std::f64::consts::PI / 180.0;
pub const HINGE_TOL: f64 = 1.0 * std::f64::consts::PI / 180.0;

/// The smallest angle between two rotations over turns of `est` about its own z by multiples of `period`.
pub fn turn_error(est: &UnitQuaternion<f64>, truth: &UnitQuaternion<f64>, period: Option<f64>) -> f64 {
    let n = period.map_or(1, |p| (2.0 * std::f64::consts::PI / p).round() as i32);
    let p = period.unwrap_or(0.0);
    (0..n)
        .map(|k| (est * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), p * k as f64)).angle_to(truth))
        .fold(f64::INFINITY, f64::min)
}

/// How far an estimated field is from the oracle's, as a multiple of its tolerance (≤ 1 passes), with what
/// was compared; `loosen` overrides a field's position or angle tolerance by name.
pub fn field_error(est: &Field, truth: &Field, loosen: &[(&str, f64)]) -> (f64, String) {
    assert_eq!(
        est.name, truth.name,
        "the estimator's fields are the oracle's, in order"
    );
    let tol = |default: f64| {
        loosen
            .iter()
            .find(|(n, _)| *n == est.name)
            .map_or(default, |(_, t)| *t)
    };
    let pos = |a: &Vector3<f64>, b: &Vector3<f64>| (a - b).norm();
    match (&est.value, &truth.value) {
        (Value::Unknown, _) => (f64::INFINITY, "unknown".into()),
        (Value::Point(a), Value::Point(b)) => (pos(a, b) / tol(POSITION_TOL), format!("{a:?} vs {b:?}")),
        (Value::Horizontal(a), Value::Horizontal(b)) => (
            (a.xy() - b.xy()).norm() / tol(POSITION_TOL),
            format!("{:?} vs {:?}", a.xy(), b.xy()),
        ),
        (Value::Pose { pose: a, z_period }, Value::Pose { pose: b, .. }) => {
            let d = pos(&a.translation.vector, &b.translation.vector) / tol(POSITION_TOL);
            let t = turn_error(&a.rotation, &b.rotation, *z_period) / ANGLE_TOL;
            (d.max(t), format!("{a:?} vs {b:?}"))
        }
        (Value::Direction { dir: a, signless }, Value::Direction { dir: b, .. }) => {
            let c = if *signless { a.dot(b).abs() } else { a.dot(b) };
            (
                c.clamp(-1.0, 1.0).acos() / tol(ANGLE_TOL),
                format!("{a:?} vs {b:?}"),
            )
        }
        (Value::Angle(a), Value::Angle(b)) => ((a - b).abs() / tol(HINGE_TOL), format!("{a} vs {b}")),
        (Value::Length(a), Value::Length(b)) => ((a - b).abs() / tol(POSITION_TOL), format!("{a} vs {b}")),
        (Value::Label(a), Value::Label(b)) => {
            (if a == b { 0.0 } else { f64::INFINITY }, format!("{a} vs {b}"))
        }
        (a, b) => panic!("field {} is {a:?} estimated and {b:?} in truth", est.name),
    }
}

/// Compares every field of an estimate with the oracle's reading of the true state; an `Unknown` counts as
/// a failure (the views of these tests show every object the expert reads).
pub fn assert_fields_match(est: &[Field], truth: &[Field], loosen: &[(&str, f64)], what: &str) {
    assert_eq!(
        est.iter().map(|f| &f.name).collect::<Vec<_>>(),
        truth.iter().map(|f| &f.name).collect::<Vec<_>>(),
        "{what}: the estimator's fields are the oracle's"
    );
    assert!(!truth.is_empty(), "{what}: the task's expert reads nothing?");
    for (e, t) in est.iter().zip(truth) {
        let (err, how) = field_error(e, t, loosen);
        assert!(
            err <= 1.0,
            "{what}: {} off ({:.2}× its tolerance): {how}",
            e.name,
            err
        );
    }
}

/// The estimator along the expert's own episode: at each keypose until the expert's plan ends (or
/// success), every field of the estimate matches the oracle's reading of the true state. The expert on the
/// true state drives the episode, so a wrong estimate is caught at the step it happens, not through the
/// failures it causes.
pub fn estimates_follow_the_expert(task: &str, eps: std::ops::Range<u64>, loosen: &[(&str, f64)]) {
    estimates_follow_the_expert_with(task, eps, loosen, Unknowns::Fail);
}

/// Whether an estimate may leave a field `Unknown` (`estimates_follow_the_expert_with`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unknowns {
    /// Never: every field is compared at every step (the views of these tests show every object).
    Fail,
    /// Only at a step where the perceiver's expert, given that estimate, still made its keypose (or ended
    /// its plan): it did not need the field then. An expert that reads a field it was given as unknown
    /// fails its keypose naming it (`Estimate::need`), and so does the test. The known fields are compared
    /// as ever, and every field must be known at the first keypose. For estimators that stop following an
    /// object once the expert's plan no longer reads it (a plate or a tray held up between the hands, its
    /// pose fixed in the grasp; the handover item once the left has let go).
    WhereUnneeded,
    /// `WhereUnneeded`, for the fields named only.
    OnlyWhereUnneeded(&'static [&'static str]),
}

/// `estimates_follow_the_expert`, with `unknowns` saying whether a field left unknown fails.
pub fn estimates_follow_the_expert_with(
    task: &str,
    eps: std::ops::Range<u64>,
    loosen: &[(&str, f64)],
    unknowns: Unknowns,
) {
    follow_the_expert(task, eps, &|_| loosen.to_vec(), unknowns);
}

/// The drive of every `estimates_follow_the_expert*`: `loosen_at(step)` gives keypose `step`'s loosened
/// tolerances.
fn follow_the_expert<'a>(
    task: &str,
    eps: std::ops::Range<u64>,
    loosen_at: &dyn Fn(u32) -> Vec<(&'a str, f64)>,
    unknowns: Unknowns,
) {
    let (mut r, mut p) = perceiving(task);
    for ep in eps {
        let (variation, instruction) = r.setup_drawn(ep);
        let mut history = [r.exec.robot.arm_states(&r.state()); 3];
        for step in 0..MAX_KEYPOSES {
            let truth = r.state();
            let got = perceive_step(&mut r, &mut *p, &history, variation, &instruction, step);
            let what = format!("{task} episode {ep} step {step}");
            let fields = got.fields.unwrap_or_else(|e| panic!("{what}: {e}"));
            let truth_fields = r.task.expert_fields(&truth);
            if unknowns != Unknowns::Fail {
                let unknown: Vec<&str> = fields
                    .iter()
                    .filter(|f| f.value == Value::Unknown)
                    .map(|f| f.name.as_str())
                    .collect();
                if let Unknowns::OnlyWhereUnneeded(may) = unknowns {
                    assert!(
                        unknown.iter().all(|u| may.contains(u)),
                        "{what}: unknown: {unknown:?}"
                    );
                }
                assert!(
                    step > 0 || unknown.is_empty(),
                    "{what}: unknown at the first keypose: {unknown:?}"
                );
                if let Err(e) = &got.action {
                    panic!("{what}: the expert could not make its keypose from the estimate: {e}");
                }
                assert_eq!(
                    fields.iter().map(|f| &f.name).collect::<Vec<_>>(),
                    truth_fields.iter().map(|f| &f.name).collect::<Vec<_>>(),
                    "{what}: the estimator's fields are the oracle's"
                );
                let (est, tru): (Vec<Field>, Vec<Field>) = fields
                    .into_iter()
                    .zip(truth_fields)
                    .filter(|(e, _)| e.value != Value::Unknown)
                    .unzip();
                if !est.is_empty() {
                    assert_fields_match(&est, &tru, &loosen_at(step), &what);
                }
            } else {
                assert_fields_match(&fields, &truth_fields, &loosen_at(step), &what);
            }
            let Some(expert) = r.expert(&truth, step) else {
                break;
            };
            let done = r.execute(&expert).1;
            history = [history[1], history[2], r.exec.robot.arm_states(&r.state())];
            if done {
                break;
            }
        }
    }
}

/// Episodes driven by the perceiver's keyposes alone succeed.
pub fn perception_succeeds(task: &str, eps: std::ops::Range<u64>) {
    let (r, p) = perceiving(task);
    perception_succeeds_with(r, p, eps);
}

/// `perception_succeeds` with a given rig and perceiver (one built on another model of the scene).
pub fn perception_succeeds_with(mut r: Rig, mut p: Box<dyn Perceiver>, eps: std::ops::Range<u64>) {
    let task = r.spec.name;
    for ep in eps {
        let (variation, instruction) = r.setup_drawn(ep);
        let mut history = [r.exec.robot.arm_states(&r.state()); 3];
        let mut ok = false;
        for step in 0..MAX_KEYPOSES {
            let got = perceive_step(&mut r, &mut *p, &history, variation, &instruction, step);
            let Some(action) = got
                .action
                .unwrap_or_else(|e| panic!("{task} episode {ep} step {step}: {e}"))
            else {
                break;
            };
            ok = r.execute(&action).1;
            history = [history[1], history[2], r.exec.robot.arm_states(&r.state())];
            if ok {
                break;
            }
        }
        assert!(
            ok,
            "{task}: perception failed episode {ep} (variation {variation})"
        );
    }
}

/// `estimates_follow_the_expert` with tolerances that depend on the keypose: `loosen_at(step)` overrides a
/// field's position or angle tolerance by name at keypose `step` (a field whose estimate is looser at some
/// keyposes only, where the expert does not read it or where it stands on memory; the test says why). Every
/// field is still compared at every keypose, and an `Unknown` still fails.
pub fn estimates_follow_the_expert_loosened_at(
    task: &str,
    eps: std::ops::Range<u64>,
    loosen_at: &dyn Fn(u32) -> Vec<(&'static str, f64)>,
) {
    follow_the_expert(task, eps, loosen_at, Unknowns::Fail);
}
