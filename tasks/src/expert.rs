//! What a task's expert reads, as a type.
//!
//! Each task declares the inputs of its expert as a plain struct (`Inputs` in the task's module: object
//! poses, joint openings, end points, colours, whatever that expert's plan is computed from) and its expert
//! as a value implementing [`Expert`]: a function of those inputs and the arms' proprioception only. Two
//! parties fill the inputs:
//! - the task itself, from true simulator state (the oracle: `Task::expert`);
//! - the `perception` policy's estimator for the task (`policy::perception`), from what a camera policy
//!   sees.
//!
//! The expert never sees a `SimState`, so an estimator cannot hand it simulator state, and an estimator
//! that does not fill a field does not compile. A quantity that an estimator may legitimately not know at
//! some step (an object not yet in view that the expert reads only later) is an [`Estimate`], whose
//! `Unknown` the expert turns into an error when it needs the value: never a NaN.

use contract::{Action, ArmState};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use robot::{ArmIds, Robot};
use scenes::SimState;

/// The arms' proprioception at a keypose: each tool frame (RLBench's tip), `[left, right]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Arms {
    pub tips: [Isometry3<f64>; 2],
}

impl Arms {
    /// From a proprioceptive reading (what every policy receives).
    pub fn from_proprio(now: &[ArmState; 2]) -> Arms {
        Arms {
            tips: now.each_ref().map(|s| {
                let [x, y, z, w] = s.quat_xyzw;
                Isometry3::from_parts(
                    Translation3::from(Vector3::from(s.position)),
                    UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
                )
            }),
        }
    }

    /// From true state (the oracle): `from_arms` with the robot's arms.
    pub fn from_state(state: &SimState, robot: &Robot) -> Arms {
        Arms::from_arms(state, &robot.arms)
    }

    /// From true state: each arm's tip site's frame exactly as the kinematics has it, the tool frame the
    /// proprioception reports (`Robot::arm_states`) before it is written out as numbers. Not through
    /// `from_proprio`, which re-normalises the quaternion it reads: that moves its last bits, and the
    /// oracle's expert must see exactly the orientation the experts read from state before (an arm held
    /// where it is, an orientation's nearest half turn), or its records would change.
    pub fn from_arms(state: &SimState, arms: &[ArmIds; 2]) -> Arms {
        Arms {
            tips: arms
                .each_ref()
                .map(|a| Isometry3::from_parts(Translation3::from(a.tip_pos(state)), a.tip_quat(state))),
        }
    }
}

/// Something the expert needed that its inputs did not hold, named.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("cannot tell {0}")]
pub struct Unknown(pub String);

impl Unknown {
    pub fn of(what: impl Into<String>) -> Unknown {
        Unknown(what.into())
    }
}

/// A quantity an estimator may not know yet: explicit, never a NaN.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Estimate<T> {
    Known(T),
    Unknown,
}

impl<T> Estimate<T> {
    /// The value, or `Unknown` naming `what`.
    pub fn need(&self, what: &str) -> Result<&T, Unknown> {
        match self {
            Estimate::Known(v) => Ok(v),
            Estimate::Unknown => Err(Unknown::of(what)),
        }
    }
}

/// A task's expert: a keypose from the task's inputs and the arms, for step `step` of the episode.
pub trait Expert: Send {
    /// What this expert reads (the task's `Inputs`).
    type Inputs: ExpertInputs;
    /// Clears what the expert remembers between keyposes (the start of an episode).
    fn reset(&mut self) {}
    /// The keypose of step `step`, `Ok(None)` when the plan is complete, or what it needed and did not
    /// know.
    fn keypose(&mut self, inputs: &Self::Inputs, arms: &Arms, step: u32) -> Result<Option<Action>, Unknown>;
}

/// An expert's inputs as named fields: how tests compare an estimate with the oracle's reading, field by
/// field, and how a reader inspects what an estimator saw.
pub trait ExpertInputs {
    fn fields(&self) -> Vec<Field>;
}

/// One named input of an expert.
#[derive(Clone, Debug, PartialEq)]
pub struct Field {
    pub name: String,
    pub value: Value,
}

impl Field {
    pub fn new(name: impl Into<String>, value: Value) -> Field {
        Field {
            name: name.into(),
            value,
        }
    }
}

/// What kind of quantity a field is, which says how two values of it compare.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// A point in the world (metres).
    Point(Vector3<f64>),
    /// A point of which the expert reads only x and y.
    Horizontal(Vector3<f64>),
    /// A pose; equal up to turns about its own z axis by multiples of `z_period` (an object's symmetry;
    /// `None`: no symmetry).
    Pose {
        pose: Isometry3<f64>,
        z_period: Option<f64>,
    },
    /// A horizontal direction or axis (unit vector), equal up to sign when `signless`.
    Direction {
        dir: Vector3<f64>,
        signless: bool,
    },
    /// A joint's opening: a hinge's angle (rad) or a slide's travel (m).
    Angle(f64),
    Length(f64),
    /// A discrete choice (which drawer, which colour, which end).
    Label(String),
    /// A field not known (an `Estimate::Unknown`).
    Unknown,
}

impl<T: Clone> Estimate<T> {
    /// The field's value through `f`, or `Value::Unknown`.
    pub fn value(&self, f: impl Fn(T) -> Value) -> Value {
        match self {
            Estimate::Known(v) => f(v.clone()),
            Estimate::Unknown => Value::Unknown,
        }
    }
}

/// Runs an expert on inputs the oracle read from true state. The oracle's reader fills every input, so an
/// `Unknown` here is a bug in that reader (and says which input).
pub fn oracle_keypose<E: Expert>(
    expert: &mut E,
    inputs: &E::Inputs,
    arms: &Arms,
    step: u32,
) -> Option<Action> {
    expert
        .keypose(inputs, arms, step)
        .unwrap_or_else(|u| panic!("the oracle's reading of true state left an input unknown: {u}"))
}
