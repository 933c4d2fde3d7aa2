//! The built-in `perception` policy: a camera-only policy that shares each task's expert.
//!
//! It sees what any camera policy sees (`view::Seen`: the views' RGB, depth, point clouds, intrinsics and
//! extrinsics, with per-pixel geom ids standing in for a perfect 2-D detector, as RLBench's per-shape masks
//! do; proprioception; the variation and the instruction) plus static model knowledge (the shapes, sizes and
//! part names of the scene's MJCF, as a real system knows its objects' CAD models), never simulator state.
//! At every keypose the task's estimator (`tasks/`, one file per task) turns the views into the task's
//! expert inputs (`tasks::<task>::Inputs`), and the task's own expert makes the keypose from them. The
//! expert's logic is shared with the oracle; only who fills its inputs differs, and an estimator has no
//! simulator state to fill them with: it is given none. What an estimator cannot see fails the episode
//! with the reason.
//!
//! The modules, by job: `view` (what is seen, and its point and colour queries), `shapes` (the objects'
//! primitives and their signed distance), `fit` (posing a shape on points), `joints` (articulated parts),
//! `colour` (matching seen colours to named ones), `tasks` (one estimator per task).

pub mod colour;
pub mod fit;
pub mod joints;
pub mod shapes;
pub mod tasks;
pub mod view;

use ::tasks::expert::{Arms, Expert, ExpertInputs, Field, Unknown};
use ::tasks::TaskSpec;
use contract::*;
use robot::Robot;
use scenes::ModelInfo;
use view::Seen;

/// What the harness tells a policy about a worker's loaded scene (`contract::Policy::bind_scene`).
pub struct Scene {
    pub spec: &'static TaskSpec,
    pub model: ModelInfo,
    pub robot: Robot,
}

/// A task's estimator: the task expert's inputs from what a camera policy sees. It is built from the
/// scene's static model (shapes, sizes, part names) and never receives simulator state.
pub trait Estimator: Send {
    type Inputs: ExpertInputs;
    /// Forgets the last episode (called before an episode's first estimate).
    fn reset(&mut self) {}
    /// The expert's inputs at keypose `step`, or what could not be seen.
    fn estimate(&mut self, seen: &Seen<'_>, step: u32) -> Result<Self::Inputs, Unknown>;
}

/// One keypose of the perception policy: what the estimator made of the views (as the inputs' fields),
/// and the expert's keypose on it.
pub struct Perceived {
    pub fields: Result<Vec<Field>, Unknown>,
    pub action: Result<Option<Action>, Unknown>,
}

/// A task's estimator joined to that task's expert, behind one object per task.
pub trait Perceiver: Send {
    /// Keypose `step` from `seen` (step 0 starts an episode: both sides forget the last one).
    fn step(&mut self, seen: &Seen<'_>, step: u32) -> Perceived;
}

struct Paired<E, X> {
    estimator: E,
    expert: X,
}

impl<E, X> Perceiver for Paired<E, X>
where
    E: Estimator,
    X: Expert<Inputs = E::Inputs>,
{
    fn step(&mut self, seen: &Seen<'_>, step: u32) -> Perceived {
        if step == 0 {
            self.estimator.reset();
            self.expert.reset();
        }
        match self.estimator.estimate(seen, step) {
            Err(u) => Perceived {
                fields: Err(u.clone()),
                action: Err(u),
            },
            Ok(inputs) => Perceived {
                fields: Ok(inputs.fields()),
                action: self
                    .expert
                    .keypose(&inputs, &Arms::from_proprio(&seen.proprio[2]), step),
            },
        }
    }
}

fn paired<E, X>(estimator: E, expert: X) -> Box<dyn Perceiver>
where
    E: Estimator + 'static,
    X: Expert<Inputs = E::Inputs> + 'static,
{
    Box::new(Paired { estimator, expert })
}

/// The perceiver of task `spec` on a loaded scene's model: its estimator and its expert.
pub fn perceiver(spec: &TaskSpec, m: &ModelInfo, _robot: &Robot) -> anyhow::Result<Box<dyn Perceiver>> {
    use ::tasks as t;
    Ok(match spec.name {
        "lift_ball" => paired(
            tasks::lift_ball::Ball::new(m)?,
            t::lift_ball::LiftBallExpert::new(m)?,
        ),
        "push_box" => paired(
            tasks::push_box::BoxAndTarget::new(m)?,
            t::push_box::PushBoxExpert::new(m)?,
        ),
        "dual_push_buttons" => paired(
            tasks::dual_push_buttons::Buttons::new(m)?,
            t::dual_push_buttons::DualPushButtonsExpert::new(m)?,
        ),
        "pick_plate" => paired(
            tasks::pick_plate::Plate::new(m)?,
            t::pick_plate::PickPlateExpert::new(m)?,
        ),
        "lift_tray" => paired(
            tasks::lift_tray::Tray::new(m)?,
            t::lift_tray::LiftTrayExpert::new(m)?,
        ),
        "handover_item" => paired(
            tasks::handover_item::Cubes::new(m)?,
            t::handover_item::HandoverItemExpert::new(m)?,
        ),
        "handover_item_easy" => paired(
            tasks::handover_item_easy::Cuboid::new(m)?,
            t::handover_item_easy::HandoverItemEasyExpert::new(m)?,
        ),
        "pick_laptop" => paired(
            tasks::pick_laptop::Laptop::new(m)?,
            t::pick_laptop::PickLaptopExpert::new(m)?,
        ),
        "straighten_rope" => paired(
            tasks::straighten_rope::RopeEnds::new(m)?,
            t::straighten_rope::StraightenRopeExpert::new(m)?,
        ),
        "sweep_to_dustpan" => paired(
            tasks::sweep_to_dustpan::BroomDustpanDirt::new(m)?,
            t::sweep_to_dustpan::SweepToDustpanExpert::new(m)?,
        ),
        "put_bottle_in_fridge" => paired(
            tasks::put_bottle_in_fridge::FridgeDoorBottle::new(m)?,
            t::put_bottle_in_fridge::PutBottleInFridgeExpert::new(m)?,
        ),
        "put_item_in_drawer" => paired(
            tasks::put_item_in_drawer::ChestDrawerItem::new(m)?,
            t::put_item_in_drawer::PutItemInDrawerExpert::new(m)?,
        ),
        "take_tray_out_of_oven" => paired(
            tasks::take_tray_out_of_oven::OvenDoorTray::new(m)?,
            t::take_tray_out_of_oven::TakeTrayOutOfOvenExpert::new(m)?,
        ),
        other => anyhow::bail!("task {other} has no estimator"),
    })
}

/// The `perception` policy (see the module's documentation).
#[derive(Default)]
pub struct Perception {
    bound: Option<Bound>,
}

struct Bound {
    spec: &'static TaskSpec,
    perceiver: Box<dyn Perceiver>,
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
        let perceiver = perceiver(scene.spec, &scene.model, &scene.robot)
            .map_err(|e| failed(format!("{}: {e:#}", scene.spec.name)))?;
        self.bound = Some(Bound {
            spec: scene.spec,
            perceiver,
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
        let action = b
            .perceiver
            .step(&seen, obs.step)
            .action
            .map_err(|u| failed(format!("{name} step {}: {u}", obs.step)))?
            .ok_or_else(|| PolicyError::Stop("expert plan complete".into()))?;
        let finite = |k: &ArmKeypose| k.position.iter().chain(&k.quat_xyzw).all(|x| x.is_finite());
        if !(finite(&action.left) && finite(&action.right)) {
            return Err(failed(format!(
                "{name} step {}: the expert's keypose is not finite",
                obs.step
            )));
        }
        Ok(action)
    }
}
