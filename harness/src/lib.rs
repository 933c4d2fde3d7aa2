//! The evaluation harness: keypose control, the episode runner, records and summaries, tables, benchmark.
//! The `harness` binary (src/main.rs) is a thin CLI over these modules.
pub mod bench;
pub mod depth;
pub mod depth_eval;
pub mod episode;
pub mod observe;
pub mod records;
pub mod runner;
pub mod seed;
pub mod table;
