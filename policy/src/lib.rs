//! The built-in policies (`oracle`, the task expert's upper bound; `noop`, the floor; `perception`, the
//! camera-only policy that estimates what each expert reads from the views; `learned`, the keypose network
//! of the `keypose-net` crate) and the depth-repair
//! methods a camera policy applies before back-projecting (`repair`, implemented in the `depth` crate). The
//! contract they implement is the `contract` crate; adapters for external policies are the `adapters` crate.
pub mod perception;
pub mod policies;
pub mod repair;

pub use perception::{Perception, Scene};
pub use policies::{build_builtin, builtin_forms, make_builtin, weights_digest, BUILTIN_POLICIES};
