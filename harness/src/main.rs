//! `harness`: evaluate bimanual keypose policies on the PerAct2 tasks in MuJoCo.

mod cli;

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand, ValueEnum};
use harness::observe::{ALL_CAMERAS, DEFAULT_CAMERAS};
use harness::records::merge::{merge, MergeOptions};
use harness::records::{DirLock, RunAllSummary, RunConfig, Shard};
use harness::runner::{run, PolicyFactory, RunRequest};
use harness::table::{load_measured, Layout, Table};
use scenes::RenderSettings;
use std::path::PathBuf;
use std::sync::Arc;

#[derive(Parser)]
#[command(name = "harness", version, about = "Evaluate bimanual keypose policies on the PerAct2 bimanual tasks, rebuilt in MuJoCo (`harness list` names the tasks implemented)")]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run episodes of a task (or all tasks) against a policy; writes episodes.jsonl and summary.json.
    Run(RunArgs),
    /// Join the run directories of `run --shard K/N` runs into one run directory (checks that they are parts
    /// of one configuration and hold every episode exactly once).
    Merge(MergeArgs),
    /// Success-rate table in the layout of the MV-Actor paper's Table 1, cited baselines beside measured rows.
    Table(TableArgs),
    /// Per-episode time split by stage, and the overhead against the same MuJoCo calls made bare.
    Bench(BenchArgs),
    /// Per-step cost of the external-policy adapters (in-process Python, openpi websocket) against a
    /// direct call, on a real 3-view observation.
    BenchPolicy(BenchPolicyArgs),
    /// List tasks, policies and cameras.
    List,
    /// Depth-repair error table (the MV-Actor paper's Table 4 layout) on expert episodes with corrupted depth.
    DepthEval(DepthEvalArgs),
    /// Per-view cost of each depth-corruption model, preset and repair method (one thread).
    BenchDepth(BenchDepthArgs),
    /// Write a task's camera views at the start of an episode as PNGs (RGB, and depth in mm as 16-bit).
    Snapshot(SnapshotArgs),
    /// Run the expert and write its successful demonstrations as a dataset: 3DFA's PerAct2 zarr (keyframe
    /// rows) or LeRobot v2.1 (dense frames with keyframe flags, images embedded as PNG).
    Collect(CollectArgs),
    /// Offline action metrics (the MV-Actor paper's Table 3) of a policy on a collected 3dfa dataset.
    OfflineEval(OfflineEvalArgs),
    /// Success against depth corruption × repair: one resumable run directory per grid cell, then
    /// robustness.{md,csv,json} and a plot robustness.{png,svg}.
    Sweep(SweepArgs),
    /// Wall time of the same episodes on 1 worker, on N worker threads and on N worker processes, and the
    /// speed-ups, measured in one invocation.
    BenchWorkers(BenchWorkersArgs),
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
    let options = clap_markdown::MarkdownOptions::new().title("Command-line reference".into()).show_footer(false);
    let body = clap_markdown::help_markdown_custom::<Cli>(&options);
    format!("<!-- Generated from the clap definitions in harness/src/main.rs; do not edit. Regenerate with\n     cargo run --release -p harness -- cli-reference > docs/cli.md -->\n\n{body}")
}

/// How a run's workers run: threads of one process, or processes (each renders on its own; a process
/// serialises its renders). `auto`: processes on more than one worker, threads on one and with --record.
/// Processes win for every policy, not only camera ones: MuJoCo releases the GIL inside `mj_step`, but each
/// control tick's crossings (the control write, the state read) hold it, and worker threads queue for it
/// (the oracle's whole `run --task all --episodes 100` on 2 cores: 221–254 s on threads, 196–211 s on
/// processes, identical records; README, Speed).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum WorkerMode {
    Auto,
    Threads,
    Processes,
}

/// The worker processes' spawner of a run, or None for threads. `python_path` (`--python-path`) reaches every
/// worker process's sys.path.
fn worker_processes(mode: WorkerMode, workers: usize, recording: bool, python_path: &[PathBuf]) -> Result<Option<harness::worker_process::Spawner>> {
    let processes = match mode {
        WorkerMode::Threads => false,
        WorkerMode::Processes if recording => bail!("--worker-mode processes cannot record (--record): a recorder lives in the parent process; use --worker-mode threads"),
        WorkerMode::Processes => true,
        WorkerMode::Auto => workers > 1 && !recording,
    };
    Ok(processes.then(harness::worker_process::Spawner::current).transpose()?.map(|s| s.with_python_path(python_path)))
}

#[derive(Args)]
struct CollectArgs {
    /// Task name, or `all`.
    #[arg(long)]
    task: String,
    /// Successful demonstrations per task.
    #[arg(long, default_value_t = 10)]
    episodes: u64,
    /// Episodes tried per task at most (default: 4 × --episodes).
    #[arg(long)]
    max_attempts: Option<u64>,
    /// 3dfa (3DFA's PerAct2 zarr) or lerobot (LeRobot v2.1).
    #[arg(long)]
    format: String,
    #[arg(long)]
    out: PathBuf,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// LeRobot frames per second (a divisor of the 50 Hz control rate).
    #[arg(long, default_value_t = 10)]
    fps: u32,
    /// 3DFA split name: the zarr is <out>/<split>.zarr.
    #[arg(long, default_value = "train")]
    split: String,
    #[arg(long)]
    no_progress: bool,
    #[command(flatten)]
    sim: SimArgs,
}

/// How an external (python: or ws://) policy is made: the options `run`, `sweep` and `offline-eval` share.
#[derive(Args)]
struct ExternalPolicyArgs {
    /// Constructor argument of a python: policy, key=value (repeatable).
    #[arg(long = "policy-arg", value_parser = parse_key_value)]
    policy_args: Vec<(String, String)>,
    /// Seconds an external policy may take per action before the episode fails.
    #[arg(long, default_value_t = 300.0)]
    policy_timeout: f64,
    /// Extra directory on the embedded Python's sys.path for a python: policy's packages (repeatable;
    /// PYTHONPATH works too).
    #[arg(long = "python-path")]
    python_path: Vec<PathBuf>,
}

impl ExternalPolicyArgs {
    fn check(&self) -> Result<()> {
        if self.policy_timeout.is_nan() || self.policy_timeout <= 0.0 {
            bail!("--policy-timeout must be positive");
        }
        Ok(())
    }

    /// The policy `policy` with these options, its packages' directories on sys.path.
    fn spec(&self, policy: &str) -> Result<adapters::PolicySpec> {
        self.check()?;
        scenes::extend_sys_path(&self.python_path)?;
        Ok(adapters::PolicySpec { spec: policy.to_string(), args: self.policy_args.clone(), timeout: std::time::Duration::from_secs_f64(self.policy_timeout) })
    }
}

#[derive(Args)]
struct OfflineEvalArgs {
    /// A directory `harness collect --format 3dfa` wrote.
    #[arg(long)]
    dataset: PathBuf,
    /// Policy (as `run --policy`).
    #[arg(long, default_value = "oracle")]
    policy: String,
    #[command(flatten)]
    ext: ExternalPolicyArgs,
    /// Also write the metrics as JSON here.
    #[arg(long)]
    out: Option<PathBuf>,
}

fn cmd_collect(a: CollectArgs) -> Result<()> {
    let format = harness::dataset::Format::parse(&a.format).with_context(|| format!("--format must be 3dfa or lerobot, not `{}`", a.format))?;
    if a.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let specs: Vec<&'static tasks::TaskSpec> = if a.task == "all" { tasks::REGISTRY.iter().collect() } else { vec![find_task(&a.task)?] };
    let tasks = specs.iter().map(|s| Ok((*s, make_config(s.name, "oracle", a.seed, None, &a.sim)?))).collect::<Result<Vec<_>>>()?;
    let info = harness::dataset::collect(harness::dataset::CollectRequest {
        tasks,
        demos: a.episodes,
        max_attempts: a.max_attempts.unwrap_or(4 * a.episodes),
        format,
        out: a.out.clone(),
        fps: a.fps,
        split: a.split.clone(),
        progress: !a.no_progress,
    })?;
    for t in &info.tasks {
        println!("{}: {} demos of {} tried ({} failed)", t.task, t.demos, t.attempts, t.failed);
    }
    println!("dataset ({}) in {}", a.format, a.out.display());
    Ok(())
}

fn cmd_offline_eval(a: OfflineEvalArgs) -> Result<()> {
    let pspec = a.ext.spec(&a.policy)?;
    let make = policy_factory(&pspec)?;
    let rep = harness::offline::offline_eval(&a.dataset, &a.policy, &|| make(0))?;
    print!("{}", rep.to_markdown());
    if let Some(out) = a.out {
        std::fs::write(&out, serde_json::to_string_pretty(&rep)?).with_context(|| format!("cannot write {}", out.display()))?;
    }
    Ok(())
}

#[derive(Args)]
struct SnapshotArgs {
    #[arg(long)]
    task: String,
    /// Cameras to write (default: all six).
    #[arg(long, value_delimiter = ',', default_values_t = ALL_CAMERAS.iter().map(|s| s.to_string()).collect::<Vec<_>>())]
    cameras: Vec<String>,
    #[arg(long, default_value_t = 256)]
    image_size: usize,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[arg(long, default_value_t = 0)]
    episode: u64,
    #[arg(long)]
    variation: Option<u32>,
    /// Output directory (default: results/snapshots/<task>).
    #[arg(long)]
    out: Option<PathBuf>,
}

fn cmd_replay(a: cli::replay::ReplayArgs) -> Result<()> {
    let recorder = RecordArgs { record: a.record.clone(), record_episodes: None }.options()?.map(recorder_factory);
    cli::replay::run(a, recorder)
}

fn cmd_snapshot(a: SnapshotArgs) -> Result<()> {
    let spec = find_task(&a.task)?;
    let mut config = RunConfig::new(spec.name, "noop")?;
    config.cameras = a.cameras.clone();
    config.render = RenderSettings { width: a.image_size, height: a.image_size, ..RenderSettings::default() };
    config.seed = a.seed;
    config.variation = a.variation;
    config.validate()?;
    let out = a.out.unwrap_or_else(|| PathBuf::from("results/snapshots").join(spec.name));
    let files = harness::snapshot::snapshot(spec, &config, a.episode, &out)?;
    println!("{}: {} images in {}", spec.name, files.len(), out.display());
    Ok(())
}

#[derive(Args)]
struct DepthEvalArgs {
    #[arg(long)]
    task: String,
    #[arg(long, default_value_t = 10)]
    episodes: u64,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Corruption spec or preset (see `run --depth-corruption`).
    #[arg(long, default_value = "paper")]
    depth_corruption: String,
    /// Repair methods to score (comma-separated).
    #[arg(long, value_delimiter = ',', default_values_t = policy::repair::REPAIR_METHODS.iter().map(|s| s.to_string()).collect::<Vec<_>>())]
    repair: Vec<String>,
    /// Where depth_eval.{md,tex,csv,json} go (default: results/depth-eval/<task>-seed<S>).
    #[arg(long)]
    out: Option<PathBuf>,
    #[command(flatten)]
    sim: SimArgs,
}

#[derive(Args)]
struct BenchDepthArgs {
    #[arg(long, default_value = "lift_ball")]
    task: String,
    /// Expert episodes whose views are timed.
    #[arg(long, default_value_t = 2)]
    episodes: u64,
    #[arg(long, default_value_t = 5)]
    reps: usize,
    /// Corruption of the views the repairs are timed on.
    #[arg(long, default_value = "paper")]
    depth_corruption: String,
    #[command(flatten)]
    sim: SimArgs,
}

#[derive(Args, Clone)]
struct SimArgs {
    /// Cameras rendered per observation (comma-separated).
    #[arg(long, value_delimiter = ',', default_values_t = DEFAULT_CAMERAS.iter().map(|s| s.to_string()).collect::<Vec<_>>())]
    cameras: Vec<String>,
    /// Image width and height in pixels.
    #[arg(long, default_value_t = 256)]
    image_size: usize,
    /// Render shadows (slow on software GL).
    #[arg(long)]
    shadows: bool,
    #[arg(long)]
    reflections: bool,
    /// 4× multisampling.
    #[arg(long)]
    multisample: bool,
    /// Also render per-pixel geom segmentation.
    #[arg(long)]
    segmentation: bool,
    /// How closed grippers hold objects: `physical` (friction alone) or `rlbench` (a registered graspable
    /// inside the attach volume is welded to the closing gripper and released when it opens, as RLBench does).
    #[arg(long, default_value = "physical", value_parser = parse_grasp)]
    grasp: robot::GraspMode,
    /// Maximum keyposes per episode (PerAct2, 3DFA and MV-Actor use 25).
    #[arg(long, default_value_t = 25)]
    max_keyposes: u32,
}

#[derive(Args)]
struct RunArgs {
    /// Task name (see `harness list`), or `all`.
    #[arg(long)]
    task: String,
    #[arg(long, default_value_t = 100)]
    episodes: u64,
    /// Policy: oracle (the task expert), noop, perception (the task expert on what the cameras show:
    /// estimated from segmented depth, never from simulator state; renders segmentation), python:PATH.py:ClassName, python:module.path:ClassName,
    /// ws://HOST:PORT (an openpi-protocol policy server), or ws://HOST1:PORT,ws://HOST2:PORT (several servers
    /// of one policy: worker w uses server w mod S; a lost server's episodes are run again on another).
    #[arg(long, default_value = "oracle")]
    policy: String,
    #[command(flatten)]
    ext: ExternalPolicyArgs,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Fixed variation for every episode (default: drawn per episode from its seed).
    #[arg(long)]
    variation: Option<u32>,
    /// Workers (default: number of cores).
    #[arg(long)]
    workers: Option<usize>,
    /// Workers as threads or processes (auto: processes on several workers, threads with --record).
    #[arg(long, value_enum, default_value_t = WorkerMode::Auto)]
    worker_mode: WorkerMode,
    /// Output directory (default: results/runs/<task>-<policy>-seed<S>[-shard<K>of<N>]).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Run only shard K of N (counted from 1): the episodes i with i mod N = K − 1, into a directory of its
    /// own; `harness merge` joins the N directories.
    #[arg(long, value_parser = Shard::parse)]
    shard: Option<Shard>,
    /// Row label in tables (default: the policy name).
    #[arg(long)]
    label: Option<String>,
    #[arg(long)]
    no_progress: bool,
    /// Depth corruption of what the policy sees: a preset (none, paper, d405, d435, realsense), paper:N (N ×
    /// the paper preset: the sweep's `--severity paper` cell at level N) or a spec such as
    /// "holes:0.05,blocks:4x(20-48px),axial:d405" (README, "Depth corruption").
    #[arg(long, default_value = "none")]
    depth_corruption: String,
    /// Depth repair of each view after the corruption, before the policy sees it: none, nearest, ipbasic or
    /// rgb (README, "Robustness to depth corruption"); the point cloud is back-projected from the repair.
    #[arg(long, default_value = "none")]
    depth_repair: String,
    #[command(flatten)]
    record: RecordArgs,
    /// After the run, write its HTML report to DIR/report (`harness report`: per-task pages, filmstrips of
    /// failed episodes made by replay).
    #[arg(long)]
    report: bool,
    #[command(flatten)]
    sim: SimArgs,
}

#[derive(Args, Clone)]
struct RecordArgs {
    /// Write a Rerun recording of each recorded episode to DIR/<task>/epNNNN.rrd (needs a build with
    /// `--features rerun`; README, "Recordings").
    #[arg(long, value_name = "DIR")]
    record: Option<PathBuf>,
    /// Which episodes --record writes: all (the default), failures, or indices such as 0,3,7.
    #[arg(long, value_parser = harness::recording::RecordWhich::parse, requires = "record")]
    record_episodes: Option<harness::recording::RecordWhich>,
}

impl RecordArgs {
    /// The recording options, or None without --record; an error in a build without the `rerun` feature.
    fn options(&self) -> Result<Option<harness::recording::RecordOptions>> {
        let Some(dir) = &self.record else { return Ok(None) };
        harness::recording::check_available()?;
        Ok(Some(harness::recording::RecordOptions { dir: dir.clone(), which: self.record_episodes.clone().unwrap_or(harness::recording::RecordWhich::All) }))
    }
}

/// The observer factory of a run with `--record`.
#[cfg(feature = "rerun")]
fn recorder_factory(opts: harness::recording::RecordOptions) -> harness::runner::ObserverFactory {
    Arc::new(move |config: &RunConfig| Box::new(harness::recording::EpisodeRecorder::new(opts.clone(), config)) as Box<dyn harness::episode::EpisodeObserver>)
}

#[cfg(not(feature = "rerun"))]
fn recorder_factory(_opts: harness::recording::RecordOptions) -> harness::runner::ObserverFactory {
    unreachable!("RecordArgs::options refuses --record in a build without the rerun feature")
}

#[derive(Args)]
struct SweepArgs {
    /// Task name, or `all`.
    #[arg(long)]
    task: String,
    /// A camera policy (as `run --policy`; the oracle and noop see no cameras).
    #[arg(long)]
    policy: String,
    #[command(flatten)]
    ext: ExternalPolicyArgs,
    /// Corruption specs, comma-separated (a spec with commas of its own in braces:
    /// `none,paper,{holes:0.1,blocks:4}`); repeatable. Or use --severity.
    #[arg(long)]
    depth_corruption: Vec<String>,
    /// A ladder of specs: holes (rates 0, 0.1, 0.2, 0.3), blocks (0, 4, 8, 12 blocks of 28-60 px), paper
    /// (0, 1, 2, 3 × the paper preset); levels of your own as e.g. holes:0,0.05,0.1.
    #[arg(long)]
    severity: Option<String>,
    /// Repair methods, comma-separated (none, nearest, ipbasic, rgb).
    #[arg(long, value_delimiter = ',', default_value = "none")]
    depth_repair: Vec<String>,
    /// Episodes per task and cell.
    #[arg(long, default_value_t = 10)]
    episodes: u64,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[arg(long)]
    workers: Option<usize>,
    /// Workers as threads or processes (auto: processes on several workers, threads with --record).
    #[arg(long, value_enum, default_value_t = WorkerMode::Auto)]
    worker_mode: WorkerMode,
    /// The sweep's directory: DIR/<cell>/<task>/ run directories and DIR/robustness.{md,csv,json,png,svg}.
    #[arg(long)]
    out: PathBuf,
    /// Row label before the depth part (default: the policy name).
    #[arg(long)]
    label: Option<String>,
    #[arg(long)]
    no_progress: bool,
    #[command(flatten)]
    sim: SimArgs,
}

fn cmd_sweep(a: SweepArgs) -> Result<()> {
    use harness::sweep::{run_sweep, split_specs, Ladder, SweepRequest};
    if a.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let specs: Vec<&'static tasks::TaskSpec> = if a.task == "all" { tasks::REGISTRY.iter().collect() } else { vec![find_task(&a.task)?] };
    let ladder = match (&a.severity, a.depth_corruption.is_empty()) {
        (Some(s), true) => Ladder::severity(s)?,
        (None, false) => Ladder::specs(&split_specs(&a.depth_corruption)?),
        (Some(_), false) => bail!("give --severity or --depth-corruption, not both"),
        (None, true) => bail!("a sweep needs --severity (holes, blocks, paper) or --depth-corruption SPEC1,SPEC2,..."),
    };
    // Specs and repairs are checked before the policy loads or anything is written.
    for (_, s) in &ladder.levels {
        harness::corruption::parse_for_run(s, &a.sim.cameras, a.sim.image_size, a.sim.image_size)?;
    }
    for r in &a.depth_repair {
        harness::corruption::repair_for_run(r)?;
    }
    let mut base = make_config(specs[0].name, &a.policy, a.seed, None, &a.sim)?;
    base.policy_args = a.ext.policy_args.clone();
    base.policy_timeout_s = a.ext.policy_timeout;
    DirLock::check_free(&a.out)?;
    if policy::make_builtin(&a.policy).is_some_and(|p| !p.needs().cameras) {
        eprintln!("harness: note: policy {} sees no cameras, so every cell of this sweep measures the same thing (use a camera policy such as python:policy/examples/lift_ball_pointcloud.py)", a.policy);
    }
    let pspec = a.ext.spec(&a.policy)?;
    let make_policy = policy_factory(&pspec)?;
    let servers = adapters::servers(&a.policy).map_err(anyhow::Error::msg)?.map_or(1, |s| s.len());
    let workers = a.workers.unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)).max(1);
    let label = a.label.clone().unwrap_or_else(|| default_label(&a.policy, a.sim.grasp, "none", "none"));
    let extra = serde_json::json!({ "episodes": a.episodes, "workers": workers });
    let out = a.out.clone();
    let processes = worker_processes(a.worker_mode, workers, false, &a.ext.python_path)?;
    let rep = match run_sweep(SweepRequest {
        processes,
        tasks: specs,
        base,
        make_policy,
        servers,
        ladder,
        repairs: a.depth_repair.clone(),
        episodes: a.episodes,
        workers,
        out: a.out,
        progress: !a.no_progress,
        label,
        extra,
    }) {
        Ok(rep) => rep,
        Err(e) => return Err(stopped(e, "sweep", &out)),
    };
    print!("{}", harness::sweep::to_markdown(&rep));
    eprintln!("wrote robustness.md, .csv, .json, .png, .svg to {}", out.display());
    Ok(())
}

#[derive(Args)]
struct MergeArgs {
    /// The run directories to join (one task's shards, or the directories of `run --task all` shards).
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// The merged run directory (new, or an earlier merge of the same run).
    #[arg(long)]
    out: PathBuf,
    /// The run's episode count (default: the inputs' summaries say it).
    #[arg(long)]
    episodes: Option<u64>,
    /// Row label in tables (default: the inputs').
    #[arg(long)]
    label: Option<String>,
}

#[derive(Clone, Copy, ValueEnum, PartialEq)]
enum Format {
    Markdown,
    Latex,
    Csv,
    /// Every row and cell with its per-seed runs (seed, success rate, episodes).
    Json,
    /// Markdown, LaTeX and CSV.
    All,
}

#[derive(Args)]
struct TableArgs {
    /// Result directories (or summary.json files) to add as measured rows. Several directories of one row
    /// (label) and task that differ only in the seed are averaged: mean ± sample standard deviation (n − 1)
    /// of the per-seed success rates; directories that differ in anything else, or repeat a seed, are refused.
    dirs: Vec<PathBuf>,
    #[arg(long, value_enum, default_value_t = Format::Markdown)]
    format: Format,
    /// Also write table.md, table.tex, table.csv and table.json into this directory.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Also print the staged scores in the layout of the MV-Actor paper's Table 2 beside the success table
    /// (and write table_staged.md with --out).
    #[arg(long)]
    staged: bool,
}

#[derive(Args)]
struct BenchArgs {
    #[arg(long, default_value = "lift_ball")]
    task: String,
    #[arg(long, default_value_t = 10)]
    episodes: usize,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Also run every episode with a Rerun recording written to DIR (needs `--features rerun`) and report
    /// the recording's cost against the same episode unrecorded.
    #[arg(long, value_name = "DIR")]
    record: Option<PathBuf>,
    /// Depth corruption of the views (see `run --depth-corruption`); recorded with its clean depth and masks.
    #[arg(long, default_value = "none")]
    depth_corruption: String,
    #[command(flatten)]
    sim: SimArgs,
}

#[derive(Args)]
struct BenchPolicyArgs {
    /// A running openpi-protocol server to include, e.g. one started with
    /// `python policy/examples/serve_policy.py --policy policy/examples/hold_policy.py:Hold --port 8765`.
    #[arg(long)]
    ws: Option<String>,
    #[arg(long, default_value_t = 200)]
    iters: usize,
    #[command(flatten)]
    sim: SimArgs,
}

fn cmd_bench_policy(a: BenchPolicyArgs) -> Result<()> {
    let config = make_config("lift_ball", "noop", 0, None, &a.sim)?;
    let r = harness::bench::bench_adapters(&config, a.ws.as_deref(), a.iters.max(1))?;
    let views = a.sim.cameras.len();
    println!("bench-policy: {} views of {}×{} RGB-D + point clouds per observation, {} calls each", views, a.sim.image_size, a.sim.image_size, a.iters);
    for (name, s, bytes) in &r.rows {
        let b = if *bytes > 0 { format!("  ({:.2} MB per request)", *bytes as f64 / 1e6) } else { String::new() };
        println!("  {name:<72} {:>8.3} ms per step{b}", 1e3 * s);
    }
    Ok(())
}

fn find_task(name: &str) -> Result<&'static tasks::TaskSpec> {
    tasks::find(name).with_context(|| format!("unknown task `{name}`; valid tasks: {}", tasks::names().join(", ")))
}

fn parse_grasp(s: &str) -> Result<robot::GraspMode, String> {
    robot::GraspMode::parse(s).ok_or_else(|| format!("`{s}` is not a grasp mode; valid: physical, rlbench"))
}

fn parse_key_value(s: &str) -> Result<(String, String), String> {
    s.split_once('=').map(|(k, v)| (k.trim().to_string(), v.to_string())).filter(|(k, _)| !k.is_empty()).ok_or_else(|| format!("`{s}` is not key=value"))
}

/// Checks the policy by building it once (a python: class is loaded, every server is reached), then returns
/// a factory that builds one instance per worker.
fn policy_factory(spec: &adapters::PolicySpec) -> Result<PolicyFactory> {
    // A python: policy needs the interpreter, with the pinned packages on its path, before it loads.
    scenes::init_python()?;
    match adapters::servers(&spec.spec).map_err(anyhow::Error::msg)? {
        Some(urls) if urls.len() > 1 => {
            for url in urls {
                adapters::make(&adapters::PolicySpec { spec: url, ..spec.clone() }).map_err(anyhow::Error::msg)?;
            }
        }
        _ => drop(adapters::make(spec).map_err(anyhow::Error::msg)?),
    }
    let spec = spec.clone();
    Ok(Arc::new(move |w| adapters::make_for_worker(&spec, w).map_err(anyhow::Error::msg)))
}

/// A table row's name when `--label` is not given: the policy, the grasp mode when it is RLBench's, and the
/// depth the policy saw when it was corrupted or repaired (`corruption::depth_label`).
fn default_label(policy: &str, grasp: robot::GraspMode, corruption: &str, repair: &str) -> String {
    let mut label = match grasp {
        robot::GraspMode::Physical => policy.to_string(),
        robot::GraspMode::Rlbench => format!("{policy} (rlbench grasp)"),
    };
    if let Some(d) = harness::corruption::depth_label(corruption, repair) {
        label = format!("{label}, {d}");
    }
    label
}

/// `RunConfig::new` with the simulation flags applied, validated.
fn make_config(task: &str, policy: &str, seed: u64, variation: Option<u32>, sim: &SimArgs) -> Result<RunConfig> {
    let mut c = RunConfig::new(task, policy)?;
    c.seed = seed;
    c.variation = variation;
    c.max_keyposes = sim.max_keyposes;
    c.cameras = sim.cameras.clone();
    c.render = RenderSettings { width: sim.image_size, height: sim.image_size, shadows: sim.shadows, reflections: sim.reflections, multisample: sim.multisample };
    // A policy that needs segmentation (perception) gets it, and the configuration records it.
    c.segmentation = sim.segmentation || policy::make_builtin(policy).is_some_and(|p| p.needs().segmentation);
    c.control.grasp = sim.grasp;
    c.validate()?;
    Ok(c)
}

fn cmd_run(a: RunArgs) -> Result<()> {
    // Validate everything before touching the output directory.
    if a.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let specs: Vec<&'static tasks::TaskSpec> = if a.task == "all" { tasks::REGISTRY.iter().collect() } else { vec![find_task(&a.task)?] };
    a.ext.check()?;
    // The simulation flags are checked before a policy is loaded or a server is reached.
    make_config(specs[0].name, &a.policy, a.seed, a.variation, &a.sim)?;
    let workers = a.workers.unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1));
    if workers == 0 {
        bail!("--workers must be at least 1");
    }
    // Before the recording's own checks: a build without the rerun feature still names the worker-mode clash.
    let processes = worker_processes(a.worker_mode, workers, a.record.record.is_some(), &a.ext.python_path)?;
    let record = a.record.options()?;
    let repair = harness::corruption::repair_for_run(&a.depth_repair)?;
    let servers = adapters::servers(&a.policy).map_err(anyhow::Error::msg)?.map_or(1, |s| s.len());
    let policy_slug: String = a.policy.chars().map(|c| if c.is_ascii_alphanumeric() || c == '_' || c == '.' { c } else { '_' }).collect();
    let shard_slug = a.shard.map(|s| format!("-shard{}of{}", s.index, s.count)).unwrap_or_default();
    let out = a.out.clone().unwrap_or_else(|| PathBuf::from("results/runs").join(format!("{}-{}-seed{}{shard_slug}", a.task, policy_slug, a.seed)));
    let dirs: Vec<PathBuf> = if specs.len() > 1 { specs.iter().map(|s| out.join(s.name)).collect() } else { vec![out.clone()] };
    // A directory another run holds is refused before the policy loads (and before anything is written).
    for d in std::iter::once(&out).chain(&dirs) {
        DirLock::check_free(d)?;
    }
    let pspec = a.ext.spec(&a.policy)?;
    let make_policy = policy_factory(&pspec)?;
    if let Some(v) = a.variation {
        for s in &specs {
            if v >= s.variations {
                bail!("--variation {v} is out of range for {} (it has {} variation(s): 0..{})", s.name, s.variations, s.variations - 1);
            }
        }
    }
    let depth_spec = harness::corruption::parse_for_run(&a.depth_corruption, &a.sim.cameras, a.sim.image_size, a.sim.image_size)?;
    // Only a built-in policy is asked (an external one may be a server to connect to).
    if !(depth_spec.is_none() && repair == policy::repair::Repair::None) && policy::make_builtin(&a.policy).is_some_and(|p| !p.needs().cameras) {
        eprintln!("harness: note: policy {} sees no cameras, so --depth-corruption and --depth-repair change nothing it sees (recorded all the same)", a.policy);
    }
    if depth_spec.is_none() && repair != policy::repair::Repair::None {
        eprintln!(
            "harness: note: --depth-repair {} without --depth-corruption fills only the pixels the clean render leaves invalid (no surface within the camera's range)",
            repair.name()
        );
    }
    if servers > 1 && workers < servers {
        eprintln!("harness: note: {workers} worker(s) for {servers} policy servers: only the first {workers} are used until one is lost (--workers {servers} uses them all)");
    }
    // One owner per directory: the combined summary's directory and every task's, all taken before any runs.
    let top_lock = if specs.len() > 1 { Some(DirLock::acquire(&out)?) } else { None };
    let mut locks = dirs.iter().map(|d| DirLock::acquire(d).map(Some)).collect::<Result<Vec<_>>>()?;
    let mut summaries = Vec::new();
    for (k, spec) in specs.iter().enumerate() {
        let mut config = make_config(spec.name, &a.policy, a.seed, a.variation, &a.sim)?;
        config.policy_args = a.ext.policy_args.clone();
        config.policy_timeout_s = a.ext.policy_timeout;
        config.depth_corruption = depth_spec.text.clone();
        config.depth_repair = repair.name().to_string();
        config.shard = a.shard;
        let extra = serde_json::json!({ "episodes": a.episodes, "workers": workers, "depth_corruption_expanded": depth_spec.canonical() });
        let label = a.label.clone().unwrap_or_else(|| default_label(&a.policy, a.sim.grasp, &depth_spec.text, repair.name()));
        let (make_policy, dir, lock) = (make_policy.clone(), dirs[k].clone(), locks[k].take());
        let observe = record.clone().map(recorder_factory);
        let processes = processes.clone();
        let res = run(RunRequest { spec, config, make_policy, episodes: a.episodes, workers, out: dir, lock, servers, progress: !a.no_progress, label, extra, observe, processes })
            .map_err(|e| stopped(e, "run", &out))?;
        let w = &res.summary.wilson95;
        let shard = a.shard.map(|s| format!(" (shard {s} of episodes 0..{})", a.episodes)).unwrap_or_default();
        println!(
            "{}{shard}: {}/{} successes ({:.1}%, Wilson 95% [{:.1}, {:.1}]) with {}; {} run now, {} resumed; results in {}",
            spec.name,
            res.summary.successes,
            res.summary.episodes,
            100.0 * res.summary.success_rate,
            100.0 * w[0],
            100.0 * w[1],
            a.policy,
            res.newly_run,
            res.resumed,
            res.out.display()
        );
        summaries.push(res.summary);
    }
    if let Some(_held) = top_lock {
        let all = RunAllSummary {
            policy: a.policy.clone(),
            label: a.label.clone().unwrap_or_else(|| default_label(&a.policy, a.sim.grasp, &depth_spec.text, repair.name())),
            tasks: summaries,
        };
        std::fs::write(out.join("summary.json"), serde_json::to_string_pretty(&all)?)?;
        println!("per-task summaries combined in {}", out.join("summary.json").display());
    }
    let report_dir = out.join("report");
    if a.report {
        let stats = harness::report::write_report(std::slice::from_ref(&out), &harness::report::ReportOptions::new(report_dir.clone()), &mut |_| {})?;
        println!("{}", cli::report::describe(&report_dir, &stats));
    } else {
        println!("report: harness report {} --out {} (or run with --report)", out.display(), report_dir.display());
    }
    Ok(())
}

fn cmd_merge(a: MergeArgs) -> Result<()> {
    let merged = merge(&a.dirs, &a.out, &MergeOptions { episodes: a.episodes, label: a.label })?;
    for m in &merged {
        let s = &m.summary;
        println!("{}: {}/{} successes ({:.1}%) merged from {} directories into {}", s.task, s.successes, s.episodes, 100.0 * s.success_rate, m.inputs, m.out.display());
    }
    Ok(())
}

fn cmd_table(a: TableArgs) -> Result<()> {
    let layout = Layout::registry()?;
    let measured = load_measured(&layout, &a.dirs)?;
    let table = Table::build(&layout, &measured)?;
    let md = table.to_markdown();
    let tex = table.to_latex();
    let csv = table.to_csv();
    let json = table.to_json();
    match a.format {
        Format::Markdown => print!("{md}"),
        Format::Latex => print!("{tex}"),
        Format::Csv => print!("{csv}"),
        Format::Json => print!("{json}"),
        Format::All => print!("{md}\n{tex}\n{csv}"),
    }
    let staged = if a.staged { Some(harness::table::staged_markdown(&layout, &harness::table::load_staged(&layout, &a.dirs)?)?) } else { None };
    if let Some(s) = &staged {
        print!("\n{s}");
    }
    if let Some(dir) = a.out {
        std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
        if let Some(s) = &staged {
            std::fs::write(dir.join("table_staged.md"), s)?;
        }
        std::fs::write(dir.join("table.md"), &md)?;
        std::fs::write(dir.join("table.tex"), &tex)?;
        std::fs::write(dir.join("table.csv"), &csv)?;
        std::fs::write(dir.join("table.json"), &json)?;
        eprintln!("wrote table.md, table.tex, table.csv, table.json to {}", dir.display());
    }
    Ok(())
}

fn cmd_bench(a: BenchArgs) -> Result<()> {
    let spec = find_task(&a.task)?;
    let mut config = make_config(spec.name, "oracle", a.seed, None, &a.sim)?;
    config.depth_corruption = harness::corruption::parse_for_run(&a.depth_corruption, &a.sim.cameras, a.sim.image_size, a.sim.image_size)?.text;
    let record = RecordArgs { record: a.record.clone(), record_episodes: None }.options()?;
    let observe = record.map(recorder_factory);
    let mut rep = harness::bench::run_bench(spec, &config, a.episodes.max(1), observe)?;
    if let (Some(cost), Some(dir)) = (&mut rep.recording, &a.record) {
        for e in 0..rep.episodes as u64 {
            if let Ok(m) = std::fs::metadata(harness::recording::episode_path(dir, spec.name, e)) {
                cost.files += 1;
                cost.bytes += m.len();
            }
        }
    }
    rep.print(spec.name);
    Ok(())
}

#[derive(Args)]
struct BenchWorkersArgs {
    #[arg(long, default_value = "lift_ball")]
    task: String,
    #[arg(long, default_value = "perception")]
    policy: String,
    #[arg(long, default_value_t = 20)]
    episodes: u64,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Workers of the parallel runs (default: number of cores).
    #[arg(long)]
    workers: Option<usize>,
    #[command(flatten)]
    sim: SimArgs,
}

/// Runs the same episodes three times into fresh temporary run directories (removed afterwards): 1 worker,
/// N worker threads, N worker processes. Checks the three agree on every outcome.
fn cmd_bench_workers(a: BenchWorkersArgs) -> Result<()> {
    let spec = find_task(&a.task)?;
    let workers = a.workers.unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)).max(2);
    let config = make_config(spec.name, &a.policy, a.seed, None, &a.sim)?;
    let make_policy = policy_factory(&harness::worker_process::policy_spec(&config))?;
    let tmp = std::env::temp_dir().join(format!("harness-bench-workers-{}", std::process::id()));
    let mut rows = Vec::new();
    for (name, n, processes) in [("1 worker", 1, false), ("threads", workers, false), ("processes", workers, true)] {
        let out = tmp.join(name.replace(' ', "-"));
        let processes = if processes { Some(harness::worker_process::Spawner::current()?) } else { None };
        let t0 = std::time::Instant::now();
        let res = run(RunRequest {
            spec,
            config: config.clone(),
            make_policy: make_policy.clone(),
            episodes: a.episodes,
            workers: n,
            out,
            lock: None,
            servers: 1,
            progress: false,
            label: a.policy.clone(),
            extra: serde_json::Value::Null,
            observe: None,
            processes,
        });
        let wall = t0.elapsed().as_secs_f64();
        let res = res?;
        rows.push((name, n, wall, res.summary.successes));
    }
    let _ = std::fs::remove_dir_all(&tmp);
    println!("bench-workers: {} × {} episodes with {}, {} views of {}²", spec.name, a.episodes, a.policy, a.sim.cameras.len(), a.sim.image_size);
    let base = rows[0].2;
    for (name, n, wall, successes) in &rows {
        println!(
            "  {name:<10} {n} worker(s)  {wall:>8.2} s wall  {:>6.3} s/episode  speed-up {:.2}×  ({successes}/{} successes)",
            wall / a.episodes as f64,
            base / wall,
            a.episodes
        );
    }
    if rows.iter().any(|r| r.3 != rows[0].3) {
        bail!("the three runs disagree on the successes: a worker mode changed an outcome");
    }
    Ok(())
}

fn cmd_depth_eval(a: DepthEvalArgs) -> Result<()> {
    let spec = find_task(&a.task)?;
    if a.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let corruption = harness::corruption::parse_for_run(&a.depth_corruption, &a.sim.cameras, a.sim.image_size, a.sim.image_size)?;
    let repairs = a.repair.iter().map(|r| policy::repair::Repair::parse(r).map_err(anyhow::Error::msg)).collect::<Result<Vec<_>>>()?;
    let config = make_config(spec.name, "oracle", a.seed, None, &a.sim)?;
    let out = a.out.unwrap_or_else(|| PathBuf::from("results/depth-eval").join(format!("{}-seed{}", spec.name, a.seed)));
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    let rep = harness::depth_eval::run_depth_eval(harness::depth_eval::DepthEvalRequest { spec, config, corruption, repairs, episodes: a.episodes })?;
    let md = harness::depth_eval::write_report(&rep, &out)?;
    print!("{md}");
    eprintln!("wrote depth_eval.md, .tex, .csv, .json to {}", out.display());
    Ok(())
}

fn cmd_bench_depth(a: BenchDepthArgs) -> Result<()> {
    let spec = find_task(&a.task)?;
    let corruption = harness::corruption::parse_for_run(&a.depth_corruption, &a.sim.cameras, a.sim.image_size, a.sim.image_size)?;
    let config = make_config(spec.name, "oracle", 0, None, &a.sim)?;
    harness::depth_bench::run_depth_bench(spec, &config, a.episodes.max(1), a.reps.max(1), &corruption)?.print();
    Ok(())
}

fn cmd_list() {
    println!("tasks:");
    for t in tasks::REGISTRY {
        println!("  {:<24} {}  ({} variation(s))", t.name, t.abbr, t.variations);
    }
    println!("policies: {}, python:PATH.py:ClassName, python:module.path:ClassName, ws://HOST:PORT", policy::BUILTIN_POLICIES.join(", "));
    println!("cameras: {} (default: {})", ALL_CAMERAS.join(", "), DEFAULT_CAMERAS.join(","));
}

/// A run or sweep a stop signal ended (`harness::stop`): the one line it prints, and its exit status.
#[derive(Debug)]
struct StoppedReport {
    line: String,
    status: i32,
}

impl std::fmt::Display for StoppedReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.line)
    }
}

impl std::error::Error for StoppedReport {}

/// `e`, or its report when a stop signal ended the `what` (run, sweep) writing into `dir`.
fn stopped(e: anyhow::Error, what: &str, dir: &std::path::Path) -> anyhow::Error {
    match e.downcast_ref::<harness::stop::Stopped>() {
        Some(s) => StoppedReport { line: harness::stop::report(s, what, dir), status: s.0.exit_status() }.into(),
        None => e,
    }
}

fn main() {
    let cli = Cli::parse();
    // Run and sweep stop on SIGINT and SIGTERM after their episodes in flight (harness::stop); the handlers
    // go in before anything starts Python, whose own SIGINT handler is then never installed. Other commands
    // keep the signals' usual effect (a worker process installs its own: worker_process::serve).
    if matches!(cli.cmd, Cmd::Run(_) | Cmd::Sweep(_)) {
        harness::stop::install();
    }
    let r = match cli.cmd {
        Cmd::Run(a) => cmd_run(a),
        Cmd::Merge(a) => cmd_merge(a),
        Cmd::Table(a) => cmd_table(a),
        Cmd::Bench(a) => cmd_bench(a),
        Cmd::BenchPolicy(a) => cmd_bench_policy(a),
        Cmd::List => {
            cmd_list();
            Ok(())
        }
        Cmd::DepthEval(a) => cmd_depth_eval(a),
        Cmd::BenchDepth(a) => cmd_bench_depth(a),
        Cmd::Snapshot(a) => cmd_snapshot(a),
        Cmd::Replay(a) => cmd_replay(a),
        Cmd::Report(a) => cli::report::run(a),
        Cmd::Collect(a) => cmd_collect(a),
        Cmd::OfflineEval(a) => cmd_offline_eval(a),
        Cmd::Sweep(a) => cmd_sweep(a),
        Cmd::BenchWorkers(a) => cmd_bench_workers(a),
        Cmd::WorkerProcess => harness::worker_process::serve(),
        Cmd::CliReference => {
            print!("{}", cli_reference());
            Ok(())
        }
    };
    if let Err(e) = r {
        if let Some(s) = e.downcast_ref::<StoppedReport>() {
            eprintln!("{}", s.line);
            std::process::exit(s.status);
        }
        eprintln!("harness: error: {e:#}");
        std::process::exit(2);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_runs_several_workers_as_processes_for_every_policy_and_threads_to_record_or_on_one() {
        assert!(worker_processes(WorkerMode::Auto, 2, false, &[]).unwrap().is_some(), "several workers: processes");
        assert!(worker_processes(WorkerMode::Auto, 1, false, &[]).unwrap().is_none(), "one worker: a thread");
        assert!(worker_processes(WorkerMode::Auto, 2, true, &[]).unwrap().is_none(), "a recording: threads");
        assert!(worker_processes(WorkerMode::Threads, 2, false, &[]).unwrap().is_none());
        assert!(worker_processes(WorkerMode::Processes, 1, false, &[]).unwrap().is_some());
        let refused = worker_processes(WorkerMode::Processes, 2, true, &[]).unwrap_err().to_string();
        assert!(refused.contains("--worker-mode threads"), "{refused}");
    }
}
