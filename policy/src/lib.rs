//! The contract between the harness and a policy: what a policy sees (`Observation`), what it returns
//! (`Action`, one keypose per arm), and the `Policy` trait. Tasks and the harness depend on these types, not
//! on each other. The built-in policies live in `policies`, adapters for external ones in `adapters`.
pub mod adapters;
pub mod contract;
pub mod policies;
pub mod repair;
pub mod seed;
pub mod types;

pub use adapters::{make, PolicySpec};
pub use policies::{make_builtin, BUILTIN_POLICIES};
pub use types::*;
