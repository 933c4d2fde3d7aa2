//! Depth corruption, depth repair and depth-repair scoring, in pure Rust over `contract`'s camera views: no
//! simulator, so all of it is unit-testable and benchmarkable on any image.
//!
//! - `corrupt`: the `--depth-corruption` spec language and presets, MV-Actor's removal masks, the sensor
//!   models, and the stage that corrupts the views a policy sees.
//! - `repair`: the depth-repair methods a camera policy may apply (re-exported as `policy::repair`).
//! - `score`: per-region error statistics of repaired against clean depth, and the `depth-eval` report
//!   (Markdown, LaTeX, CSV; JSON through serde).
//! - `filter`: the one square max/min filter, shared by the edge model and IP-Basic.
//! - `bench`: per-view timing of every model, preset and repair method.
//! - `synthetic`: a small analytic tabletop view for tests and benchmarks without renders.
//!
//! Randomness is always passed in: every model's stream is seeded by the caller (`corrupt::Seeds`), which
//! owns seed derivation (the harness derives them from the run seed, task, episode, camera and step).

pub mod bench;
pub mod corrupt;
pub mod filter;
pub mod repair;
pub mod score;
pub mod synthetic;

pub use corrupt::{
    corrupt_view, level_spec, parse_for_run, BlockShape, DepthStage, MaterialTags, Model, Seeds, Spec,
    Surface, PRESETS, SENSORS,
};
