//! The built-in `perception` policy: a camera-only policy that shares each task's expert.
//!
//! It sees what any camera policy sees (the views' RGB, depth, point clouds, intrinsics and extrinsics,
//! with per-pixel geom ids standing in for a perfect 2-D detector; proprioception; the variation and the
//! instruction) plus static model knowledge (the shapes, sizes and part names of the scene's MJCF, as a real
//! system knows its objects' CAD models), never simulator state. At every keypose it asks its own instance
//! of the task (built from the worker's loaded scene, whose `setup` it never runs) to estimate from the
//! views what that task's expert reads (`tasks::Task::perceive`, into a belief in which everything not
//! estimated is NaN), then asks the same task's expert for the keypose. The expert's logic is shared with
//! the oracle; only its input differs. A task without an estimator, or an object the estimator cannot see,
//! fails the episode with the reason.

use contract::*;
use robot::Robot;
use scenes::ModelInfo;
use tasks::perceive::Seen;
use tasks::{Task, TaskSpec};

/// What the harness tells a policy about a worker's loaded scene (`contract::Policy::bind_scene`).
pub struct Scene {
    pub spec: &'static TaskSpec,
    pub model: ModelInfo,
    pub robot: Robot,
}

/// The `perception` policy (see the module's documentation).
#[derive(Default)]
pub struct Perception {
    bound: Option<Bound>,
}

struct Bound {
    spec: &'static TaskSpec,
    model: ModelInfo,
    robot: Robot,
    /// The policy's own task instance: its estimator and expert (never set up from the true scene).
    task: Box<dyn Task>,
}

impl Perception {
    pub fn new() -> Perception {
        Perception::default()
    }

    /// Bound to `scene` directly (the tests' route; the harness goes through `bind_scene`).
    pub fn for_scene(scene: &Scene) -> Result<Perception, PolicyError> {
        let mut p = Perception::new();
        p.bind(scene)?;
        Ok(p)
    }

    fn bind(&mut self, scene: &Scene) -> Result<(), PolicyError> {
        let task = (scene.spec.build)(&scene.model, &scene.robot).map_err(|e| {
            PolicyError::Failed(format!("perception: building task {}: {e:#}", scene.spec.name))
        })?;
        self.bound = Some(Bound {
            spec: scene.spec,
            model: scene.model.clone(),
            robot: scene.robot.clone(),
            task,
        });
        Ok(())
    }
}

fn failed(what: impl std::fmt::Display) -> PolicyError {
    PolicyError::Failed(format!("perception: {what}"))
}

impl Policy for Perception {
    fn name(&self) -> String {
        "perception".into()
    }
    fn needs(&self) -> ObservationNeeds {
        ObservationNeeds {
            cameras: true,
            expert: false,
            segmentation: true,
        }
    }
    fn bind_scene(&mut self, scene: &dyn std::any::Any) -> Result<(), PolicyError> {
        let scene = scene
            .downcast_ref::<Scene>()
            .ok_or_else(|| failed("the harness passed no policy::Scene to bind to"))?;
        self.bind(scene)
    }
    fn reset(&mut self, episode: &EpisodeInfo) -> Result<(), PolicyError> {
        let b = self
            .bound
            .as_ref()
            .ok_or_else(|| failed("not bound to a scene (the harness binds it to each worker's)"))?;
        if b.spec.name != episode.task {
            return Err(failed(format!(
                "bound to task {}, asked for an episode of {}",
                b.spec.name, episode.task
            )));
        }
        Ok(())
    }
    fn act(&mut self, obs: &Observation) -> Result<Action, PolicyError> {
        let b = self
            .bound
            .as_mut()
            .ok_or_else(|| failed("not bound to a scene"))?;
        let seen = Seen {
            views: &obs.cameras,
            proprio: &obs.proprio,
            variation: obs.variation,
            instruction: &obs.instruction,
        };
        if !seen.has_segmentation() {
            return Err(failed(
                "the views carry no segmentation (the harness renders it for this policy)",
            ));
        }
        let name = b.spec.name;
        if obs.step == 0 {
            b.task
                .perceive_episode(&seen)
                .map_err(|e| failed(format!("{name}: {e:#}")))?;
        }
        let mut belief = seen.belief(&b.model, &b.robot);
        b.task
            .perceive(&seen, obs.step, &mut belief)
            .map_err(|e| failed(format!("{name} step {}: {e:#}", obs.step)))?;
        let action = b
            .task
            .expert(&belief, obs.step)
            .ok_or_else(|| PolicyError::Stop("expert plan complete".into()))?;
        let finite = |k: &ArmKeypose| k.position.iter().chain(&k.quat_xyzw).all(|x| x.is_finite());
        if !(finite(&action.left) && finite(&action.right)) {
            return Err(failed(format!("{name} step {}: the expert's keypose is not finite (it read something the estimator does not fill)", obs.step)));
        }
        Ok(action)
    }
}
