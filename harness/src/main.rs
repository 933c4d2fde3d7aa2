//! `harness`: evaluate bimanual keypose policies on the PerAct2 tasks in MuJoCo.

mod cli;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "harness",
    version,
    about = "Evaluate bimanual keypose policies on the PerAct2 bimanual tasks, rebuilt in MuJoCo (`harness list` names the tasks implemented)"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run episodes of a task (or all tasks) against a policy; writes episodes.jsonl and summary.json.
    Run(cli::run::RunArgs),
    /// Join the run directories of `run --shard K/N` runs into one run directory (checks that they are parts
    /// of one configuration and hold every episode exactly once).
    Merge(cli::merge::MergeArgs),
    /// Success-rate table in the layout of the MV-Actor paper's Table 1, cited baselines beside measured
    /// rows.
    Table(cli::table::TableArgs),
    /// Per-episode time split by stage, and the overhead against the same MuJoCo calls made bare.
    Bench(cli::bench::BenchArgs),
    /// Per-step cost of the external-policy adapters (in-process Python, openpi websocket) against a
    /// direct call, on a real 3-view observation; with --policy, given policies' cost per keypose and per
    /// episode on the expert's observations.
    BenchPolicy(cli::bench_policy::BenchPolicyArgs),
    /// List tasks, policies and cameras.
    List,
    /// Depth-repair error table (the MV-Actor paper's Table 4 layout) on expert episodes with corrupted
    /// depth.
    DepthEval(cli::depth_eval::DepthEvalArgs),
    /// Per-view cost of each depth-corruption model, preset and repair method (one thread).
    BenchDepth(cli::bench_depth::BenchDepthArgs),
    /// Write a task's camera views at the start of an episode as PNGs (RGB, and depth in mm as 16-bit).
    Snapshot(cli::snapshot::SnapshotArgs),
    /// Run the expert and write its successful demonstrations as a dataset: 3DFA's PerAct2 zarr (keyframe
    /// rows) or LeRobot v2.1 (dense frames with keyframe flags, images embedded as PNG).
    Collect(cli::collect::CollectArgs),
    /// Training data for a learned depth repair: expert episodes' views from every camera at and between
    /// keyposes, each with its clean depth and several corruptions of it (masks and corrupted depth), as
    /// safetensors shards split by episode into train, val and test (docs/depth.md).
    RepairData(cli::repair_data::RepairDataArgs),
    /// Train the learned depth repair (an RGB-guided U-Net) on `repair-data`'s views: AdamW on random crops,
    /// validation and a checkpoint after every epoch, resumable; weights in safetensors.
    TrainRepair(cli::train_repair::TrainRepairArgs),
    /// Train the learned keypose policy (a point-cloud network scoring the scene's points per arm) on a
    /// `collect --format 3dfa` export: AdamW on augmented samples, validation (loss and offline metrics) and
    /// a checkpoint after every epoch, resumable; weights in safetensors (docs/learned-policy.md).
    TrainPolicy(cli::train_policy::TrainPolicyArgs),
    /// Offline action metrics (the MV-Actor paper's Table 3) of a policy on a collected 3dfa dataset.
    OfflineEval(cli::offline_eval::OfflineEvalArgs),
    /// Success against depth corruption × repair: one resumable run directory per grid cell, then
    /// robustness.{md,csv,json} and a plot robustness.{png,svg}.
    Sweep(cli::sweep::SweepArgs),
    /// Wall time of the same episodes on 1 worker, on N worker threads and on N worker processes, and the
    /// speed-ups, measured in one invocation.
    BenchWorkers(cli::bench_workers::BenchWorkersArgs),
    /// Re-execute recorded episodes from their records alone (no policy), write the views at every keypose as
    /// PNGs and check each replay against its record.
    Replay(cli::replay::ReplayArgs),
    /// A static HTML report (index.html) of run and sweep directories: Table 1 rows, per-task success,
    /// variations, stages, failure reasons and filmstrips of failed episodes made by replay.
    Report(cli::report::ReportArgs),
    /// A worker process of `run` or `sweep` (`--worker-mode processes`): started by them, not by hand.
    #[command(hide = true)]
    WorkerProcess,
    /// Print the command-line reference (docs/cli.md) as Markdown, generated from these definitions:
    /// `cargo run --release -p harness -- cli-reference > docs/cli.md`.
    #[command(hide = true)]
    CliReference,
}

/// The command-line reference, docs/cli.md: every (visible) subcommand, argument and default, from the clap
/// definitions themselves, so it says what the binary accepts (a test compares the committed file).
fn cli_reference() -> String {
    let options = clap_markdown::MarkdownOptions::new()
        .title("Command-line reference".into())
        .show_footer(false);
    let body = clap_markdown::help_markdown_custom::<Cli>(&options);
    format!("<!-- Generated from the clap definitions (harness/src/main.rs, harness/src/cli/); do not edit. Regenerate with\n     cargo run --release -p harness -- cli-reference > docs/cli.md -->\n\n{body}")
}

fn main() {
    let cli = Cli::parse();
    // Run and sweep stop on SIGINT and SIGTERM after their episodes in flight (harness::stop), the trainings
    // after their step in flight, with a checkpoint; the handlers go in before anything starts Python, whose
    // own SIGINT handler is then never installed. Other commands keep the signals' usual effect (a worker
    // process installs its own: worker_process::serve).
    if matches!(
        cli.cmd,
        Cmd::Run(_) | Cmd::Sweep(_) | Cmd::TrainRepair(_) | Cmd::TrainPolicy(_)
    ) {
        harness::stop::install();
    }
    let r = match cli.cmd {
        Cmd::Run(a) => cli::run::run(a),
        Cmd::Merge(a) => cli::merge::run(a),
        Cmd::Table(a) => cli::table::run(a),
        Cmd::Bench(a) => cli::bench::run(a),
        Cmd::BenchPolicy(a) => cli::bench_policy::run(a),
        Cmd::List => {
            cli::list::run();
            Ok(())
        }
        Cmd::DepthEval(a) => cli::depth_eval::run(a),
        Cmd::BenchDepth(a) => cli::bench_depth::run(a),
        Cmd::Snapshot(a) => cli::snapshot::run(a),
        Cmd::Replay(a) => cli::replay::run(a),
        Cmd::Report(a) => cli::report::run(a),
        Cmd::Collect(a) => cli::collect::run(a),
        Cmd::OfflineEval(a) => cli::offline_eval::run(a),
        Cmd::RepairData(a) => cli::repair_data::run(a),
        Cmd::TrainRepair(a) => cli::train_repair::run(a),
        Cmd::TrainPolicy(a) => cli::train_policy::run(a),
        Cmd::Sweep(a) => cli::sweep::run(a),
        Cmd::BenchWorkers(a) => cli::bench_workers::run(a),
        Cmd::WorkerProcess => harness::worker_process::serve(),
        Cmd::CliReference => {
            print!("{}", cli_reference());
            Ok(())
        }
    };
    if let Err(e) = r {
        if let Some(s) = e.downcast_ref::<cli::StoppedReport>() {
            eprintln!("{}", s.line);
            std::process::exit(s.status);
        }
        eprintln!("harness: error: {e:#}");
        std::process::exit(2);
    }
}
