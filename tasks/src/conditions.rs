//! Success conditions as small composable objects, after RLBench's `conditions.py`: each reads a
//! `SimState` and says whether it holds; `All` combines, `Ordered` adds RLBench's sequential, latched
//! semantics (each condition must hold for the first time no earlier than the previous one, and once met
//! stays met).

use nalgebra::{UnitQuaternion, Vector3};
use robot::ArmIds;
use scenes::SimState;

pub trait Condition: Send {
    fn check(&mut self, s: &SimState) -> bool;
    /// Clears latched state at the start of an episode.
    fn reset(&mut self) {}
}

/// The object's origin is at or above world height `z` (RLBench's `LiftedCondition`).
pub struct LiftedAbove {
    pub body: usize,
    pub z: f64,
}

impl Condition for LiftedAbove {
    fn check(&mut self, s: &SimState) -> bool {
        s.xpos[self.body][2] >= self.z
    }
}

/// The object's origin lies inside an oriented box (RLBench's `DetectedCondition` with a proximity sensor
/// volume): centre, half extents, and yaw of the box about world z.
pub struct DetectedInRegion {
    pub body: usize,
    pub center: Vector3<f64>,
    pub half_extents: Vector3<f64>,
    pub yaw: f64,
    pub negated: bool,
}

impl Condition for DetectedInRegion {
    fn check(&mut self, s: &SimState) -> bool {
        let p = Vector3::from(s.xpos[self.body]) - self.center;
        let local = UnitQuaternion::from_euler_angles(0.0, 0.0, -self.yaw) * p;
        let inside = (0..3).all(|i| local[i].abs() <= self.half_extents[i]);
        inside != self.negated
    }
}

/// Whether `geoms` of an object touch each finger of a gripper that is not fully open: grasping here is
/// physical, so "held" means squeezed by both fingers.
pub fn grasped(s: &SimState, arm: &ArmIds, object_geoms: &[usize]) -> bool {
    if arm.gripper_is_open(&s.qpos) {
        return false;
    }
    arm.finger_geoms.iter().all(|finger| {
        s.contacts.iter().any(|c| {
            (finger.contains(&c.geom1) && object_geoms.contains(&c.geom2)) || (finger.contains(&c.geom2) && object_geoms.contains(&c.geom1))
        })
    })
}

/// The object is held by this gripper (both fingers in contact, fingers closed on it).
pub struct GraspedBy {
    pub arm: ArmIds,
    pub object_geoms: Vec<usize>,
}

impl Condition for GraspedBy {
    fn check(&mut self, s: &SimState) -> bool {
        grasped(s, &self.arm, &self.object_geoms)
    }
}

/// The gripper holds none of the listed graspable objects (RLBench's `NothingGrasped`).
pub struct NothingGrasped {
    pub arm: ArmIds,
    pub graspables: Vec<Vec<usize>>,
}

impl Condition for NothingGrasped {
    fn check(&mut self, s: &SimState) -> bool {
        !self.graspables.iter().any(|g| grasped(s, &self.arm, g))
    }
}

/// A joint has moved more than `delta` from where it started (RLBench's `JointCondition`).
pub struct JointMoved {
    pub qpos_adr: usize,
    pub initial: f64,
    pub delta: f64,
}

impl Condition for JointMoved {
    fn check(&mut self, s: &SimState) -> bool {
        (s.qpos[self.qpos_adr] - self.initial).abs() > self.delta
    }
}

/// All conditions at the same moment.
pub struct All(pub Vec<Box<dyn Condition>>);

impl Condition for All {
    fn check(&mut self, s: &SimState) -> bool {
        // Evaluate every condition (no short circuit) so latched members see every state: `all` would stop
        // at the first false one.
        #[allow(clippy::unnecessary_fold)]
        self.0.iter_mut().fold(true, |acc, c| c.check(s) && acc)
    }
    fn reset(&mut self) {
        self.0.iter_mut().for_each(|c| c.reset());
    }
}

/// RLBench's `ConditionSet(order_matters=True)`: conditions must become true in order (several may become
/// true at the same check), and each one latches once met. Met when all have latched.
pub struct Ordered {
    conditions: Vec<Box<dyn Condition>>,
    met: usize,
}

impl Ordered {
    pub fn new(conditions: Vec<Box<dyn Condition>>) -> Ordered {
        Ordered { conditions, met: 0 }
    }
}

impl Condition for Ordered {
    fn check(&mut self, s: &SimState) -> bool {
        let states: Vec<bool> = self.conditions.iter_mut().map(|c| c.check(s)).collect();
        // A later condition that is true while an earlier one has not latched breaks the order for good:
        // RLBench returns failure as soon as a condition is met out of order.
        for (i, &ok) in states.iter().enumerate() {
            if i == self.met && ok {
                self.met += 1;
            } else if i > self.met && ok {
                self.met = usize::MAX / 2; // poisoned: out of order
                break;
            }
        }
        self.met == self.conditions.len()
    }
    fn reset(&mut self) {
        self.met = 0;
        self.conditions.iter_mut().for_each(|c| c.reset());
    }
}

/// Negation of a condition.
pub struct Not(pub Box<dyn Condition>);

impl Condition for Not {
    fn check(&mut self, s: &SimState) -> bool {
        !self.0.check(s)
    }
    fn reset(&mut self) {
        self.0.reset()
    }
}
