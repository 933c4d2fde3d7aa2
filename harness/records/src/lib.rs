//! Run configuration, per-episode records and the run summary, and the run directory that holds them.
//!
//! `episodes.jsonl` is append-only: one JSON object per finished episode, written with a single write and
//! flushed before the next episode is reported, so a killed run loses at most the episodes in flight.
//! `config.json` pins the configuration a directory belongs to; a rerun with the same configuration resumes
//! (finished episodes are kept and skipped), a different one is refused rather than mixed in. A run holds the
//! directory's lock (`lock`) while it writes, so one directory has one owner at a time; `merge` joins the
//! directories of `--shard K/N` runs into one.

mod git;
pub mod lock;
pub mod merge;
pub mod provenance;
pub mod shard;

use anyhow::{bail, Context, Result};
use contract::Action;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use types::{ControlConfig, KeyposeOutcome, RenderSettings, Timings};

pub use lock::DirLock;
pub use provenance::Provenance;
pub use shard::Shard;

pub const HARNESS_VERSION: &str = env!("CARGO_PKG_VERSION");

/// Everything that decides an episode's outcome. Two runs with equal configs give equal outcomes per
/// episode, whatever the worker count; so a directory is identified by its config (episode count and
/// workers are not part of it: a run can be extended, and any worker count resumes it).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct RunConfig {
    pub task: String,
    pub policy: String,
    /// A learned policy's weights digest (`fnv1a64:…` of its tensors by name), as `depth_repair_weights`
    /// for the learned repair: a directory is pinned to the weights it ran. Absent for other policies.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub policy_weights: Option<String>,
    /// `--policy-arg` pairs of a python: policy.
    pub policy_args: Vec<(String, String)>,
    pub policy_timeout_s: f64,
    pub seed: u64,
    /// A fixed variation, or None to draw one per episode from its seed (as PerAct2 does).
    pub variation: Option<u32>,
    pub max_keyposes: u32,
    pub cameras: Vec<String>,
    #[serde(with = "render_serde")]
    pub render: RenderSettings,
    pub segmentation: bool,
    /// The `--depth-corruption` spec applied to what the policy sees ("none": clean depth). See `depth`.
    #[serde(default = "no_depth_corruption")]
    pub depth_corruption: String,
    /// The `--depth-repair` method (`depth::repair` names) applied to each view after the corruption and
    /// before the policy sees it ("none": as corrupted). Absent from config.json when "none", so a directory
    /// written before repair existed resumes as it was, and one of another repair is refused.
    #[serde(default = "no_depth_repair", skip_serializing_if = "is_no_depth_repair")]
    pub depth_repair: String,
    /// The learned repair's weights digest (`fnv1a64:…` of its tensors by name): a directory is pinned to
    /// one model, so a retrained `learned` or another file at the same `learned:PATH` is refused, not mixed
    /// in. Absent for the classical repairs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub depth_repair_weights: Option<String>,
    pub control: ControlConfig,
    pub harness_version: String,
    pub mujoco_version: String,
    /// `--shard K/N`: the run holds only episodes i with i mod N = K − 1. Part of a directory's identity (a
    /// shard resumes only as that shard), but not of the configuration `merge` compares (`IDENTITY_EXCEPT`).
    /// Absent for an unsharded run, so its config.json is what it was before sharding existed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard: Option<Shard>,
}

/// The config.json fields that `merge` does not compare: the shards of one run differ in these alone.
pub const IDENTITY_EXCEPT: &[&str] = &["shard"];

/// The fields in which two configurations (as JSON objects) differ, `name: a → b` (`absent` for a missing
/// field), leaving out `except`.
pub fn config_diff(a: &serde_json::Value, b: &serde_json::Value, except: &[&str]) -> Vec<String> {
    let (Some(a), Some(b)) = (a.as_object(), b.as_object()) else {
        return vec!["(not a JSON object)".into()];
    };
    let keys: std::collections::BTreeSet<&String> = a.keys().chain(b.keys()).collect();
    let show = |v: Option<&serde_json::Value>| v.map(|v| v.to_string()).unwrap_or_else(|| "absent".into());
    keys.into_iter()
        .filter(|k| !except.contains(&k.as_str()) && a.get(*k) != b.get(*k))
        .map(|k| format!("{k}: {} → {}", show(a.get(k)), show(b.get(k))))
        .collect()
}

fn no_depth_corruption() -> String {
    "none".into()
}

fn no_depth_repair() -> String {
    "none".into()
}

fn is_no_depth_repair(s: &String) -> bool {
    s == "none"
}

/// The six PerAct2 cameras; 3DFA and MV-Actor use the first three.
pub const ALL_CAMERAS: &[&str] = &[
    "front",
    "wrist_left",
    "wrist_right",
    "overhead",
    "over_shoulder_left",
    "over_shoulder_right",
];
pub const DEFAULT_CAMERAS: &[&str] = &["front", "wrist_left", "wrist_right"];

impl RunConfig {
    /// The one place a run's configuration is made (the CLI and the tests both start here): the defaults of
    /// `harness run` for `task` and `policy`, with the versions of this harness and of the mujoco it loads
    /// (`mujoco_version`: the caller asks the simulator, which this crate does not link).
    pub fn new(task: &str, policy: &str, mujoco_version: &str) -> RunConfig {
        RunConfig {
            task: task.into(),
            policy: policy.into(),
            policy_weights: None,
            policy_args: Vec::new(),
            policy_timeout_s: 300.0,
            seed: 0,
            variation: None,
            max_keyposes: 25,
            cameras: DEFAULT_CAMERAS.iter().map(|s| s.to_string()).collect(),
            render: RenderSettings::default(),
            segmentation: false,
            depth_corruption: no_depth_corruption(),
            depth_repair: no_depth_repair(),
            depth_repair_weights: None,
            control: ControlConfig::default(),
            harness_version: HARNESS_VERSION.into(),
            mujoco_version: mujoco_version.into(),
            shard: None,
        }
    }

    /// Checks what a user can get wrong, with messages that name the fix.
    pub fn validate(&self) -> Result<()> {
        if self.cameras.iter().all(|c| c.trim().is_empty()) {
            bail!(
                "--cameras names no camera; valid cameras: {}",
                ALL_CAMERAS.join(", ")
            );
        }
        for (i, c) in self.cameras.iter().enumerate() {
            if !ALL_CAMERAS.contains(&c.as_str()) {
                bail!("unknown camera `{c}`; valid cameras: {}", ALL_CAMERAS.join(", "));
            }
            if self.cameras[..i].contains(c) {
                bail!("camera `{c}` is named twice in --cameras");
            }
        }
        let size = self.render.width;
        if size == 0 || size > 1024 || self.render.height != size {
            bail!("--image-size must be between 1 and 1024 (got {size})");
        }
        if self.max_keyposes == 0 {
            bail!("--max-keyposes must be at least 1");
        }
        if self.policy_timeout_s.is_nan() || self.policy_timeout_s <= 0.0 {
            bail!("--policy-timeout must be positive");
        }
        Ok(())
    }
}

mod render_serde {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};
    use types::RenderSettings;
    #[derive(Serialize, Deserialize)]
    struct R {
        width: usize,
        height: usize,
        shadows: bool,
        reflections: bool,
        multisample: bool,
    }
    pub fn serialize<S: Serializer>(r: &RenderSettings, s: S) -> Result<S::Ok, S::Error> {
        R {
            width: r.width,
            height: r.height,
            shadows: r.shadows,
            reflections: r.reflections,
            multisample: r.multisample,
        }
        .serialize(s)
    }
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<RenderSettings, D::Error> {
        let r = R::deserialize(d)?;
        Ok(RenderSettings {
            width: r.width,
            height: r.height,
            shadows: r.shadows,
            reflections: r.reflections,
            multisample: r.multisample,
        })
    }
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct EpisodeRecord {
    pub task: String,
    pub episode: u64,
    pub seed: u64,
    pub variation: u32,
    pub instruction: String,
    pub policy: String,
    pub success: bool,
    pub keyposes: u32,
    /// Staged score (MV-Actor's Table 2): stages of the task the episode reached, of `stages` declared (the
    /// task's `Task::stages`, in order; a task that declares none has the one stage `success`), the name of
    /// the furthest reached (None for none) and its partial score.
    #[serde(default)]
    pub stage: u32,
    #[serde(default)]
    pub stages: u32,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stage_name: Option<String>,
    #[serde(default)]
    pub staged_score: f64,
    pub failure_reason: Option<String>,
    pub wall_s: f64,
    #[serde(default, skip_deserializing)]
    pub timings: Timings,
    #[serde(default, skip_deserializing)]
    pub keypose_log: Vec<KeyposeRecord>,
    /// The policy server that ran this episode (runs over several servers only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub server: Option<String>,
    /// Earlier attempts of this episode that a lost policy server ended; the episode was then run again from
    /// its start (same seed) on another server. Empty (and absent from the JSON) for a first-attempt episode.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub lost_attempts: Vec<LostAttempt>,
    /// The error of the depth the policy saw (after corruption and repair) against the clean render, summed
    /// over every view of the episode (camera policies only; absent otherwise and in older records).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub depth_error: Option<DepthError>,
}

/// Absolute depth error summed over a region's pixels (metres).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct ErrorSum {
    pub pixels: u64,
    pub sum_abs_m: f64,
}

impl ErrorSum {
    pub fn add(&mut self, err: f64) {
        self.pixels += 1;
        self.sum_abs_m += err;
    }
    pub fn merge(&mut self, o: &ErrorSum) {
        self.pixels += o.pixels;
        self.sum_abs_m += o.sum_abs_m;
    }
    /// Mean absolute error, metres (None over no pixels).
    pub fn mae(&self) -> Option<f64> {
        (self.pixels > 0).then(|| self.sum_abs_m / self.pixels as f64)
    }
}

/// The error of the depth a policy saw against the clean render, over the pixels with a true surface:
/// `all` of them, `miss` those the corruption left invalid (what a repair fills) and `obs` those it left
/// valid. Pixel sums, so episodes and cells pool by adding.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct DepthError {
    pub views: u64,
    /// Pixels of the views (with a true surface or not).
    pub pixels: u64,
    pub all: ErrorSum,
    pub miss: ErrorSum,
    pub obs: ErrorSum,
}

impl DepthError {
    pub fn merge(&mut self, o: &DepthError) {
        self.views += o.views;
        self.pixels += o.pixels;
        self.all.merge(&o.all);
        self.miss.merge(&o.miss);
        self.obs.merge(&o.obs);
    }
    /// The share of surface pixels the corruption removed (0..1).
    pub fn missing_share(&self) -> Option<f64> {
        (self.all.pixels > 0).then(|| self.miss.pixels as f64 / self.all.pixels as f64)
    }
}

/// An attempt of an episode that ended because its policy server was lost.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct LostAttempt {
    pub server: String,
    pub failure_reason: String,
}

/// One keypose of an episode: the action the policy returned (ignore_collisions included), then what the
/// executor made of it.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct KeyposeRecord {
    pub action: Action,
    #[serde(flatten)]
    pub outcome: KeyposeOutcome,
}

/// Wilson score interval for a binomial proportion at 95%.
pub fn wilson95(successes: u64, n: u64) -> [f64; 2] {
    if n == 0 {
        return [0.0, 1.0];
    }
    let z = 1.959_963_984_540_054_f64;
    let n = n as f64;
    let p = successes as f64 / n;
    let denom = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / denom;
    let half = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / denom;
    [(centre - half).max(0.0), (centre + half).min(1.0)]
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct VariationStats {
    pub episodes: u64,
    pub successes: u64,
    pub success_rate: f64,
    /// Mean staged score of the variation's episodes (see `EpisodeRecord::staged_score`).
    #[serde(default)]
    pub mean_staged_score: f64,
}

/// A run's `summary.json`. Read back by `harness table`: only the fields that place a cell (task, policy,
/// counts) are required, so a summary written by hand or by an older harness loads too.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Summary {
    pub task: String,
    #[serde(default)]
    pub task_abbr: String,
    pub policy: String,
    /// Row name in tables (default: the policy).
    #[serde(default)]
    pub label: String,
    pub episodes: u64,
    pub successes: u64,
    pub success_rate: f64,
    #[serde(default)]
    pub wilson95: [f64; 2],
    /// Mean staged score over the episodes (MV-Actor's Table 2 scoring, in [0, 1]).
    #[serde(default)]
    pub mean_staged_score: f64,
    /// How many episodes reached each number of stages (index k: k stages reached).
    #[serde(default)]
    pub stage_counts: Vec<u64>,
    /// The task's stages in order (`Task::stages`), as the episodes of this run declared them.
    #[serde(default)]
    pub stage_names: Vec<String>,
    #[serde(default)]
    pub per_variation: BTreeMap<u32, VariationStats>,
    #[serde(default)]
    pub mean_keyposes: f64,
    #[serde(default)]
    pub failure_reasons: BTreeMap<String, u64>,
    #[serde(default)]
    pub harness_version: String,
    #[serde(default)]
    pub mujoco_version: String,
    #[serde(default)]
    pub mean_episode_wall_s: f64,
    #[serde(default)]
    pub config: serde_json::Value,
    #[serde(default)]
    pub policy_metadata: serde_json::Value,
    /// The depth error of what the policy saw, pooled over the episodes that record one (`DepthError`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub depth_error: Option<DepthError>,
    /// The harness's commit, the MuJoCo and Python versions, the CPU, and when the run started and this
    /// summary was written (`Provenance`; a merged summary's is the merge's, with its inputs' as `parts`).
    /// Absent from summaries written before it existed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub provenance: Option<Provenance>,
}

/// The combined `summary.json` of `harness run --task all`: every task's summary, in registry order.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunAllSummary {
    #[serde(default)]
    pub policy: String,
    #[serde(default)]
    pub label: String,
    pub tasks: Vec<Summary>,
}

impl Summary {
    pub fn from_records(
        records: &[EpisodeRecord],
        config: &RunConfig,
        abbr: &str,
        full_config: serde_json::Value,
        policy_metadata: serde_json::Value,
    ) -> Summary {
        let n = records.len() as u64;
        let s = records.iter().filter(|r| r.success).count() as u64;
        let mut per_variation: BTreeMap<u32, VariationStats> = BTreeMap::new();
        let mut failure_reasons = BTreeMap::new();
        let mut stage_counts: Vec<u64> = Vec::new();
        for r in records {
            let v = per_variation.entry(r.variation).or_insert(VariationStats {
                episodes: 0,
                successes: 0,
                success_rate: 0.0,
                mean_staged_score: 0.0,
            });
            v.episodes += 1;
            v.successes += r.success as u64;
            v.mean_staged_score += r.staged_score;
            let k = r.stage as usize;
            if stage_counts.len() <= k {
                stage_counts.resize(k + 1, 0);
            }
            stage_counts[k] += 1;
            if let Some(f) = &r.failure_reason {
                // Group by the reason's kind, not its numbers.
                let key: String = f.split(':').next().unwrap_or(f).trim().to_string();
                *failure_reasons.entry(key).or_insert(0) += 1;
            }
        }
        for v in per_variation.values_mut() {
            v.success_rate = v.successes as f64 / v.episodes as f64;
            v.mean_staged_score /= v.episodes as f64;
        }
        let mean = |f: &dyn Fn(&EpisodeRecord) -> f64| {
            if n == 0 {
                0.0
            } else {
                records.iter().map(f).sum::<f64>() / n as f64
            }
        };
        Summary {
            task: config.task.clone(),
            task_abbr: abbr.into(),
            policy: config.policy.clone(),
            label: config.policy.clone(),
            episodes: n,
            successes: s,
            success_rate: if n == 0 { 0.0 } else { s as f64 / n as f64 },
            wilson95: wilson95(s, n),
            mean_staged_score: mean(&|r| r.staged_score),
            stage_counts,
            stage_names: Vec::new(),
            per_variation,
            mean_keyposes: mean(&|r| r.keyposes as f64),
            failure_reasons,
            harness_version: config.harness_version.clone(),
            mujoco_version: config.mujoco_version.clone(),
            mean_episode_wall_s: mean(&|r| r.wall_s),
            config: full_config,
            policy_metadata,
            depth_error: records.iter().filter_map(|r| r.depth_error).reduce(|mut a, b| {
                a.merge(&b);
                a
            }),
            provenance: None,
        }
    }
}

/// A run directory: config.json, episodes.jsonl (append-only), summary.json, and the `lock` its owner holds.
pub struct RunDir {
    pub path: PathBuf,
    file: File,
    /// Records already in the file, by episode index.
    pub done: BTreeMap<u64, EpisodeRecord>,
    _lock: DirLock,
}

pub(crate) fn write_atomic(path: &Path, text: &str) -> Result<()> {
    let tmp = path.with_extension("json.tmp");
    std::fs::write(&tmp, text).with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}

impl RunDir {
    /// Opens (creating, or resuming) a run directory for `config`, taking its lock first. Refuses a directory
    /// that another process holds or that holds a run of another configuration, and never rewrites records
    /// already written.
    pub fn open(path: &Path, config: &RunConfig) -> Result<RunDir> {
        Self::open_locked(DirLock::acquire(path)?, config)
    }

    /// `open` with the directory's lock already taken (`harness run --task all` takes all of them first).
    pub fn open_locked(lock: DirLock, config: &RunConfig) -> Result<RunDir> {
        let path = lock.dir().to_path_buf();
        let path = path.as_path();
        let cfg_path = path.join("config.json");
        let episodes_path = path.join("episodes.jsonl");
        if cfg_path.exists() {
            let text = std::fs::read_to_string(&cfg_path)?;
            let existing: serde_json::Value = serde_json::from_str(&text)
                .with_context(|| format!("{} is not valid JSON", cfg_path.display()))?;
            let ours = serde_json::to_value(config)?;
            if existing != ours {
                let diff = config_diff(&existing, &ours, &[]);
                bail!(
                    "{} already holds a run with a different configuration ({}); refusing to mix runs: choose another --out or delete that directory",
                    path.display(),
                    diff.join("; ")
                );
            }
        } else if episodes_path.exists() {
            bail!("{} holds episodes.jsonl but no config.json; refusing to append to a run of unknown configuration", path.display());
        } else {
            write_atomic(&cfg_path, &serde_json::to_string_pretty(config)?).with_context(|| {
                format!(
                    "the output directory {} is not writable (choose a writable --out)",
                    path.display()
                )
            })?;
        }
        let done = Self::load_records(&episodes_path)?;
        let file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(&episodes_path)
            .with_context(|| format!("cannot open {} for appending", episodes_path.display()))?;
        Ok(RunDir {
            path: path.to_path_buf(),
            file,
            done,
            _lock: lock,
        })
    }

    /// Reads the finished episodes. A trailing partial line (a run killed mid-write) is cut off; any other
    /// unreadable line is an error, since silently skipping it would lose or duplicate an episode.
    pub(crate) fn load_records(path: &Path) -> Result<BTreeMap<u64, EpisodeRecord>> {
        let mut done = BTreeMap::new();
        if !path.exists() {
            return Ok(done);
        }
        let bytes = std::fs::read(path)?;
        let complete = bytes
            .iter()
            .rposition(|&b| b == b'\n')
            .map(|i| i + 1)
            .unwrap_or(0);
        if complete < bytes.len() {
            eprintln!(
                "harness: {}: dropping a partial last line ({} bytes) left by an interrupted run",
                path.display(),
                bytes.len() - complete
            );
            let f = OpenOptions::new().write(true).open(path)?;
            f.set_len(complete as u64)?;
        }
        for (i, line) in BufReader::new(&bytes[..complete]).lines().enumerate() {
            let line = line?;
            if line.trim().is_empty() {
                continue;
            }
            let r: EpisodeRecord = serde_json::from_str(&line)
                .with_context(|| format!("{} line {} is not an episode record", path.display(), i + 1))?;
            if done.insert(r.episode, r).is_some() {
                bail!(
                    "{} records episode twice (line {}); the file was edited by hand?",
                    path.display(),
                    i + 1
                );
            }
        }
        Ok(done)
    }

    /// Appends one record and flushes it to the OS before returning.
    pub fn append(&mut self, r: &EpisodeRecord) -> Result<()> {
        let mut line = serde_json::to_string(r)?;
        line.push('\n');
        self.file.write_all(line.as_bytes())?;
        self.file.flush()?;
        self.done.insert(r.episode, r.clone());
        Ok(())
    }

    /// Appends a record as it was already serialised (`line`, one JSON object: a worker process's), keeping
    /// `r` (the same record parsed back) as done. The line is written as it came, so a field a read-back
    /// record leaves out (the keypose log, NaN written as null) stays as the worker wrote it.
    pub fn append_line(&mut self, r: &EpisodeRecord, line: &str) -> Result<()> {
        anyhow::ensure!(!line.contains('\n'), "a record line holds a newline");
        self.file.write_all(format!("{line}\n").as_bytes())?;
        self.file.flush()?;
        self.done.insert(r.episode, r.clone());
        Ok(())
    }

    pub fn write_summary(&self, summary: &Summary) -> Result<()> {
        write_atomic(
            &self.path.join("summary.json"),
            &serde_json::to_string_pretty(summary)?,
        )
    }
}
