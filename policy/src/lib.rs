//! The built-in policies (`oracle`, the task expert's upper bound; `noop`, the floor) and the depth-repair
//! methods a camera policy applies before back-projecting. The contract they implement is the `contract`
//! crate; adapters for external policies are the `adapters` crate.
pub mod policies;
pub mod repair;

pub use policies::{make_builtin, BUILTIN_POLICIES};
