//! The evaluation harness: keypose control, the episode runner, records and summaries, tables, benchmark.
//! The `harness` binary (src/main.rs) is a thin CLI over these modules.
pub mod bench;
pub mod config;
pub mod corruption;
pub mod dataset;
pub mod depth_bench;
pub mod depth_eval;
pub mod episode;
pub mod keypose_data;
pub mod observe;
pub mod offline;
pub mod policies;
pub mod recording;
pub mod repair_data;
pub mod replay;
pub mod report;
pub mod runner;
pub mod safetensors;
pub mod seed;
pub mod snapshot;
pub mod stop;
pub mod sweep;
pub mod sweep_plot;
pub mod sweep_report;
pub mod worker_process;

// The run directory's types and the tables are crates of their own; these paths keep `harness::records` and
// `harness::table` for the binary and the tests.
pub use records;
pub use tables as table;
