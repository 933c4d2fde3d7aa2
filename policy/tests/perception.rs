//! The perception policy as the harness holds it: built by name unbound, bound to a worker's loaded scene
//! through `Policy::bind_scene`, and failing an episode with a reason (never falling back to true state)
//! when it is not bound, sees no segmentation, or its task has no estimator.

use contract::{EpisodeInfo, Observation, Policy, PolicyError};
use policy::{make_builtin, Scene};
use scenes::{ObjKind, RenderSettings, RenderWhat, Sim};

fn info(task: &str) -> EpisodeInfo {
    EpisodeInfo {
        task: task.into(),
        variation: 0,
        episode: 0,
        instruction: String::new(),
    }
}

#[test]
fn unbound_it_refuses_episodes_and_it_asks_for_cameras_and_segmentation() {
    let mut p = make_builtin("perception").expect("perception is built in");
    assert!(policy::BUILTIN_POLICIES.contains(&"perception"));
    let needs = p.needs();
    assert!(needs.cameras && needs.segmentation && !needs.expert);
    let err = p.reset(&info("lift_ball")).unwrap_err();
    assert!(
        matches!(&err, PolicyError::Failed(m) if m.contains("not bound")),
        "{err}"
    );
    // Anything but a policy::Scene is refused.
    assert!(p.bind_scene(&42u32).is_err());
}

/// A worker's scene of `task` (rendering the default cameras) and the policy bound to it.
fn bound(task: &str) -> (Sim, Box<dyn Policy>) {
    let spec = tasks::find(task).unwrap();
    let sim = Sim::load(&scenes::scene_path(spec.scene), Some(RenderSettings::default())).unwrap();
    let robot = robot::Robot::from_model(&sim.model).unwrap();
    let mut p = make_builtin("perception").unwrap();
    p.bind_scene(&Scene {
        spec,
        model: sim.model.clone(),
        robot,
    })
    .unwrap();
    (sim, p)
}

fn observe(sim: &mut Sim, task: &str, segmentation: bool) -> Observation {
    let cams: Vec<usize> = ["front", "wrist_left", "wrist_right"]
        .iter()
        .map(|c| sim.model.id(ObjKind::Camera, c).unwrap())
        .collect();
    let mut views = sim
        .render(
            &cams,
            RenderWhat {
                rgb: true,
                depth: true,
                segmentation,
            },
        )
        .unwrap();
    views
        .iter_mut()
        .for_each(contract::CameraObservation::compute_point_cloud);
    let robot = robot::Robot::from_model(&sim.model).unwrap();
    let now = robot.arm_states(&sim.state().unwrap());
    Observation {
        task: task.into(),
        variation: 0,
        episode: 0,
        step: 0,
        instruction: "Lift the ball".into(),
        cameras: views,
        proprio: [now; 3],
        expert: None,
    }
}

#[test]
fn bound_it_acts_from_the_views_and_says_what_it_cannot_do() {
    let (mut sim, mut p) = bound("lift_ball");
    sim.forward().unwrap();
    p.reset(&info("lift_ball")).unwrap();
    assert!(
        p.reset(&info("push_box")).is_err(),
        "bound to lift_ball, asked for push_box"
    );
    // Without segmentation it does not guess.
    let err = p.act(&observe(&mut sim, "lift_ball", false)).unwrap_err();
    assert!(err.to_string().contains("no segmentation"), "{err}");
    // With it, a finite keypose from the ball it sees (the scene's default pose).
    let a = p.act(&observe(&mut sim, "lift_ball", true)).unwrap();
    assert!(a
        .left
        .position
        .iter()
        .chain(&a.right.position)
        .all(|x| x.is_finite()));
}
