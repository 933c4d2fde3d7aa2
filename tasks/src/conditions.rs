//! Success conditions as small composable objects, after RLBench's `conditions.py`: each reads a
//! `SimState` and says whether it holds; `All` combines, `Ordered` is RLBench's ordered `ConditionSet`.
//! RLBench's proximity sensors are geoms of the scene (group 5, never rendered or colliding): `Detected`
//! holds when any geom of the object overlaps the sensor's (MuJoCo's signed geom distance ≤ 0), as a
//! CoppeliaSim proximity sensor detects any part of an object's mesh inside its volume. A condition names
//! the geom pairs it needs (`pairs`); the harness asks the simulator to report them with every state.

use robot::ArmIds;
use scenes::SimState;

pub trait Condition: Send {
    fn check(&mut self, s: &SimState) -> bool;
    /// Clears latched state at the start of an episode.
    fn reset(&mut self) {}
    /// Geom pairs whose distances `check` reads from the state (`SimState::distance`).
    fn pairs(&self, _out: &mut Vec<(usize, usize)>) {}
}

/// RLBench's `DetectedCondition(obj, sensor)`: some geom of the object overlaps the sensor's volume (a geom
/// of the scene). `negated`: holds when none does.
pub struct Detected {
    pub object_geoms: Vec<usize>,
    pub sensor: usize,
    pub negated: bool,
}

impl Detected {
    pub fn new(object_geoms: Vec<usize>, sensor: usize) -> Detected {
        Detected {
            object_geoms,
            sensor,
            negated: false,
        }
    }
    pub fn not(object_geoms: Vec<usize>, sensor: usize) -> Detected {
        Detected {
            object_geoms,
            sensor,
            negated: true,
        }
    }
}

/// Whether any of `geoms` overlaps `sensor` in this state. A pair the state does not report counts as apart
/// (it was not watched: a programming error that the tests of every task would show).
pub fn overlaps(s: &SimState, geoms: &[usize], sensor: usize) -> bool {
    geoms
        .iter()
        .any(|&g| s.distance(g, sensor).is_some_and(|d| d <= 0.0))
}

impl Condition for Detected {
    fn check(&mut self, s: &SimState) -> bool {
        overlaps(s, &self.object_geoms, self.sensor) != self.negated
    }
    fn pairs(&self, out: &mut Vec<(usize, usize)>) {
        out.extend(self.object_geoms.iter().map(|&g| (g, self.sensor)));
    }
}

/// RLBench's "held by" (`DetectedCondition(obj, Panda_*_gripper_attachProxSensor)`): the object is inside the
/// gripper's attach volume, between the fingers; the gripper need not be closed.
pub fn held_by(arm: &ArmIds, object_geoms: Vec<usize>) -> Detected {
    Detected::new(object_geoms, arm.attach_geom)
}

/// Its negation: the object is out of the gripper's attach volume.
pub fn not_held_by(arm: &ArmIds, object_geoms: Vec<usize>) -> Detected {
    Detected::not(object_geoms, arm.attach_geom)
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

/// Whether `geoms` of an object touch each finger of a gripper that is not fully open: grasping here is
/// physical, so "held" means squeezed by both fingers.
pub fn grasped(s: &SimState, arm: &ArmIds, object_geoms: &[usize]) -> bool {
    if arm.gripper_is_open(&s.qpos) {
        return false;
    }
    arm.finger_geoms.iter().all(|finger| {
        s.contacts.iter().any(|c| {
            (finger.contains(&c.geom1) && object_geoms.contains(&c.geom2))
                || (finger.contains(&c.geom2) && object_geoms.contains(&c.geom1))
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

/// RLBench's `NothingGrasped(gripper)`: the gripper holds none of the listed graspable objects. RLBench
/// means "has no attached object": in the rlbench grasp mode, none of this gripper's grasp welds is on; a
/// friction grasp (both fingers on it, gripper closed) of a graspable counts as holding it in either mode.
pub struct NothingGrasped {
    pub arm: ArmIds,
    pub graspables: Vec<Vec<usize>>,
}

impl NothingGrasped {
    /// Neither arm holds any of `graspables`: RLBench's pair of `NothingGrasped` conditions, one per gripper.
    pub fn both(arms: &[ArmIds; 2], graspables: Vec<Vec<usize>>) -> [Box<dyn Condition>; 2] {
        let [left, right] = arms.clone();
        [
            Box::new(NothingGrasped {
                arm: right,
                graspables: graspables.clone(),
            }),
            Box::new(NothingGrasped {
                arm: left,
                graspables,
            }),
        ]
    }
}

impl Condition for NothingGrasped {
    fn check(&mut self, s: &SimState) -> bool {
        let welded = self
            .arm
            .grasp_welds
            .iter()
            .any(|w| s.eq_active.get(w.eq).copied().unwrap_or(false));
        !welded && !self.graspables.iter().any(|g| grasped(s, &self.arm, g))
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
    fn pairs(&self, out: &mut Vec<(usize, usize)>) {
        self.0.iter().for_each(|c| c.pairs(out));
    }
}

/// RLBench's `ConditionSet(order_matters=True)`: at each check the set advances over consecutive conditions
/// that hold, starting from the first not yet met, and stops at the first that does not; what it passed
/// stays met. A later condition that holds early is ignored, not fatal (if it still holds when the ones
/// before it are met, it is passed at that same check). Met when all are.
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
        while self.met < self.conditions.len() && self.conditions[self.met].check(s) {
            self.met += 1;
        }
        self.met == self.conditions.len()
    }
    fn reset(&mut self) {
        self.met = 0;
        self.conditions.iter_mut().for_each(|c| c.reset());
    }
    fn pairs(&self, out: &mut Vec<(usize, usize)>) {
        self.conditions.iter().for_each(|c| c.pairs(out));
    }
}

/// Any of the conditions at the same moment (each is evaluated, so latched members see every state).
pub struct Any(pub Vec<Box<dyn Condition>>);

impl Condition for Any {
    fn check(&mut self, s: &SimState) -> bool {
        #[allow(clippy::unnecessary_fold)]
        self.0.iter_mut().fold(false, |acc, c| c.check(s) || acc)
    }
    fn reset(&mut self) {
        self.0.iter_mut().for_each(|c| c.reset());
    }
    fn pairs(&self, out: &mut Vec<(usize, usize)>) {
        self.0.iter().for_each(|c| c.pairs(out));
    }
}

/// Some geom of the arm's gripper (hand and fingers) touches one of `object_geoms` (a contact in this state):
/// a gripper pressing or pushing an object it does not hold (a stage of the staged score; RLBench has no such
/// condition).
pub struct TouchedBy {
    pub gripper_geoms: Vec<usize>,
    pub object_geoms: Vec<usize>,
}

/// The geoms of an arm's gripper: its hand and both fingers.
pub fn gripper_geoms(m: &scenes::ModelInfo, arm: &ArmIds) -> Vec<usize> {
    (0..m.ngeom)
        .filter(|&g| m.body_is_under(m.geom_bodyid[g], arm.hand_body))
        .collect()
}

impl Condition for TouchedBy {
    fn check(&mut self, s: &SimState) -> bool {
        let (a, b) = (&self.gripper_geoms, &self.object_geoms);
        s.contacts.iter().any(|c| {
            (a.contains(&c.geom1) && b.contains(&c.geom2)) || (a.contains(&c.geom2) && b.contains(&c.geom1))
        })
    }
}

/// The geoms of a body (an object's collision and visual geoms), for conditions on the whole object.
pub fn body_geoms(m: &scenes::ModelInfo, body: usize) -> Vec<usize> {
    (0..m.ngeom).filter(|&g| m.geom_bodyid[g] == body).collect()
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
    fn pairs(&self, out: &mut Vec<(usize, usize)>) {
        self.0.pairs(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A state in which joint `i`'s qpos is `pressed[i]` (1 = moved past the threshold).
    fn state(pressed: [bool; 2]) -> SimState {
        SimState {
            qpos: pressed.iter().map(|&p| if p { 0.005 } else { 0.0 }).collect(),
            ..Default::default()
        }
    }

    fn buttons() -> Ordered {
        let moved = |i: usize| -> Box<dyn Condition> {
            Box::new(JointMoved {
                qpos_adr: i,
                initial: 0.0,
                delta: 0.001,
            })
        };
        Ordered::new(vec![moved(0), moved(1)])
    }

    /// Feeds the states in order; returns whether the set was met after each.
    fn run(states: &[[bool; 2]]) -> Vec<bool> {
        let mut c = buttons();
        states.iter().map(|s| c.check(&state(*s))).collect()
    }

    #[test]
    fn ordered_set_advances_in_order_and_latches() {
        assert_eq!(
            run(&[[true, false], [false, false], [false, true]]),
            [false, false, true],
            "first, released, then second"
        );
        assert_eq!(run(&[[true, true]]), [true], "both at the same check");
    }

    #[test]
    fn ordered_set_ignores_a_later_condition_met_early() {
        // The second held before the first, and still held when the first registers: both pass at that check.
        assert_eq!(run(&[[false, true], [true, true]]), [false, true]);
        // The second pressed first and released, then the first alone: not yet (the second must hold again).
        assert_eq!(
            run(&[[false, true], [false, false], [true, false]]),
            [false, false, false]
        );
        assert_eq!(
            run(&[[false, true], [false, false], [true, false], [false, true]]),
            [false, false, false, true]
        );
    }

    #[test]
    fn detected_reads_the_watched_distance_and_negation_inverts_it() {
        let s = SimState {
            pair_distances: vec![((3, 9), -0.001), ((4, 9), 0.004)],
            ..Default::default()
        };
        assert!(Detected::new(vec![3], 9).check(&s), "overlapping by 1 mm");
        assert!(!Detected::new(vec![4], 9).check(&s), "4 mm apart");
        assert!(Detected::new(vec![4, 3], 9).check(&s), "any geom of the object");
        assert!(!Detected::not(vec![3], 9).check(&s));
        assert!(
            !Detected::new(vec![5], 9).check(&s),
            "an unwatched pair is not detected"
        );
        let mut pairs = Vec::new();
        All(vec![Box::new(Detected::new(vec![3, 4], 9))]).pairs(&mut pairs);
        assert_eq!(pairs, [(3, 9), (4, 9)]);
    }
}
