//! The two Pandas as the harness drives them: ids of joints, actuators, tool sites and finger geoms resolved
//! by name from the scene (`arms`), and PerAct2's keypose control (`control`: validation, the 3DFA re-send
//! protocol, a joint-space path for both arms together, then the grippers) with its inverse kinematics
//! (`ik`). Tasks depend on this crate for the arm ids and the half-turn equivalence of a grasp; the harness
//! for the executor.
pub mod arms;
pub mod control;
mod ik;
pub mod timing;

pub use arms::{
    half_turn, nearest_half_turn, ArmIds, GraspWeld, Robot, FINGER_OPEN, HOME_JOINTS, OPEN_FRACTION,
};
pub use control::{ControlConfig, Executor, GraspMode, KeyposeOutcome, TickObserver};
pub use ik::solve_arm_ik;
pub use timing::{Stage, Timer, Timings};
