//! The built-in policies (`oracle`, the task expert's upper bound; `noop`, the floor) and the depth-repair
//! methods a camera policy applies before back-projecting (`repair`, implemented in the `depth` crate). The
//! contract they implement is the `contract` crate; adapters for external policies are the `adapters` crate.
pub mod policies;
pub use depth::repair;

pub use policies::{make_builtin, BUILTIN_POLICIES};
