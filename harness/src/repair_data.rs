//! `harness repair-data`: training data for a learned depth repair (the MV-Actor paper's guided metric depth
//! repair). Expert (oracle) episodes run through the ordinary episode loop (`Worker::run_episode`), watched by
//! an observer that keeps each keypose's views (rendered clean for it) and the joint state after every
//! control tick; after the episode the same renderer renders K evenly spaced ticks of every keypose's motion
//! (the state set from the kept joints) and the state the episode ended in. Every view is corrupted C times,
//! each time with a corruption drawn from a pool (the paper preset's severities, the sensor presets, specs),
//! and the views are written as safetensors shards per split (`safetensors`), with `meta.json` describing
//! them. docs/depth.md, "Training data for a learned repair", documents the format.
//!
//! **Determinism.** Every draw is seeded from (run seed, task, episode, keypose step, tick, camera,
//! corruption slot) through `seed::derive`; the episodes are the run's (`seed::episode_seed`). Shards hold
//! the views of their split in one fixed order (task, episode, time, camera), written by one writer that
//! takes the episodes in that order whatever the worker that ran them, so the shards' bytes depend on the
//! inputs alone: not on the worker count, the scheduling, or a resume.
//!
//! **Resume.** `progress.json` records the configuration, each shard written (and where in the view order
//! it ends) and each episode consumed; a shard is written to a temporary file and renamed, then recorded. A
//! rerun with the same configuration deletes what no record names (a temporary file, a shard renamed but
//! not recorded), runs again only the episodes whose views are not all in recorded shards, and skips the
//! views of those already written.

use crate::corruption::{material_tags, parse_for_run};
use crate::dataset::task_id;
use crate::episode::{EpisodeObserver, Worker};
use crate::records::provenance::rfc3339_utc;
use crate::records::{config_diff, DirLock, Provenance, RunConfig};
use crate::safetensors::{self as st, Dtype, TensorInfo};
use crate::seed::{derive, mix, Part};
use anyhow::{anyhow, bail, Context, Result};
use contract::{CameraObservation, Observation};
use depth::{DepthStage, Model, Spec};
use robot::TickObserver;
use scenes::{RenderWhat, Sim};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{mpsc, Arc, Condvar, Mutex};
use std::time::Instant;
use tasks::TaskSpec;

/// The format's name and version, in `meta.json`, `progress.json` and every shard's metadata.
pub const FORMAT: &str = "harness-repair-data/1";
/// The splits, in the order their views are counted.
pub const SPLITS: [&str; 3] = ["train", "val", "test"];
/// A shard's size at most by default (the header aside), bytes.
pub const SHARD_BYTES: usize = 100_000_000;
/// A shard's view count at most by default.
pub const MAX_SHARD_VIEWS: usize = 500;
/// What a view is, in the `kind` tensor.
pub const KIND_KEYPOSE: u8 = 0;
pub const KIND_BETWEEN: u8 = 1;
pub const KIND_END: u8 = 2;

/// One corruption of the pool a view's corruptions are drawn from.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Corruption {
    /// Its index in the pool: the `corruption` tensor's value.
    pub id: usize,
    /// As given: `paper:2`, `d405`, or a spec.
    pub spec: String,
    /// `paper` (a severity of the paper preset), `sensor` (a sensor preset) or `spec` (`--corruption`).
    pub family: String,
    /// The spec with presets expanded and every parameter spelled out (`depth::Spec::canonical`).
    pub expanded: String,
    /// Whether it only removes pixels (then `corrupted` is 0 wherever `mask` is 1); noise, quantization and
    /// flying pixels change values instead.
    pub removes_only: bool,
}

/// Whether every model of a spec only removes pixels.
fn removes_only(spec: &Spec) -> bool {
    spec.sections.iter().flat_map(|s| &s.models).all(|m| match m {
        Model::Axial { .. } | Model::Quant { .. } => false,
        Model::Edge { fly, .. } => *fly == 0.0,
        _ => true,
    })
}

/// The pool: `paper:k` for each severity, then the sensor presets, then the specs, in that order (their
/// ids). Each is checked against the cameras and the image size (blocks must fit).
pub fn corruption_pool(
    severities: &[String],
    sensors: &[String],
    specs: &[String],
    cameras: &[String],
    size: usize,
) -> Result<Vec<Corruption>> {
    // (the corruption's name, its family, the flag and value it came from)
    let mut texts: Vec<(String, &str, &str, String)> = Vec::new();
    for s in severities {
        let k: f64 = s.trim().parse().map_err(|_| {
            anyhow!("bad --severities `{s}`: not a number (severities of the paper preset, e.g. 0.5,1,2,4)")
        })?;
        if k == 0.0 {
            bail!("bad --severities `{s}`: paper:0 is no corruption (a severity is in (0, 100])");
        }
        depth::level_spec("paper", k).map_err(|e| anyhow!("bad --severities `{s}`: {e:#}"))?;
        texts.push((format!("paper:{}", s.trim()), "paper", "--severities", s.clone()));
    }
    for s in sensors {
        let s = s.trim();
        if !["d405", "d435", "realsense"].contains(&s) {
            bail!("bad --sensors `{s}`: the sensor presets are d405, d435 and realsense (other specs: --corruption)");
        }
        texts.push((s.to_string(), "sensor", "--sensors", s.to_string()));
    }
    for s in specs {
        texts.push((s.trim().to_string(), "spec", "--corruption", s.clone()));
    }
    let mut pool: Vec<Corruption> = Vec::new();
    for (text, family, flag, given) in texts {
        let spec =
            depth::parse_for_run(&text, crate::records::ALL_CAMERAS, cameras, size, size).map_err(|e| {
                // The chain below depth's own "bad --depth-corruption" context, under this flag's name.
                let why: Vec<String> = e.chain().skip(1).map(|c| c.to_string()).collect();
                anyhow!("bad {flag} `{given}`: {}", why.join(": "))
            })?;
        if spec.is_none() {
            bail!("bad {flag} `{given}`: it corrupts nothing");
        }
        let expanded = spec.canonical();
        if let Some(same) = pool.iter().find(|c| c.expanded == expanded) {
            bail!(
                "the corruption `{text}` is `{}` again (both expand to `{expanded}`): name each corruption once",
                same.spec
            );
        }
        pool.push(Corruption {
            id: pool.len(),
            spec: text,
            family: family.into(),
            expanded,
            removes_only: removes_only(&spec),
        });
    }
    if pool.is_empty() {
        bail!("no corruption to draw from: give --severities, --sensors or --corruption");
    }
    Ok(pool)
}

/// The split of episode index `episode`: with `val_every` M, index i goes to val when i mod M = M − 2, to test
/// when i mod M = M − 1, to train otherwise (M = 0: everything to train). Indices into `SPLITS`.
pub fn split_of(episode: u64, val_every: u64) -> usize {
    if val_every == 0 {
        return 0;
    }
    match episode % val_every {
        r if r == val_every - 2 => 1,
        r if r == val_every - 1 => 2,
        _ => 0,
    }
}

/// The split rule in words, as `meta.json` states it.
pub fn split_rule(val_every: u64) -> String {
    if val_every == 0 {
        "every episode to train (--val-every 0)".into()
    } else {
        format!(
            "by episode index i (its seed is the run's episode seed for the task and i): val when i mod {val_every} = {}, test when i mod {val_every} = {}, train otherwise",
            val_every - 2,
            val_every - 1
        )
    }
}

/// A view's bytes in a shard: rgb, depth, C corrupted depths and masks, and the index tensors.
pub fn view_bytes(size: usize, per_view: usize) -> usize {
    size * size * (3 + 4 + 5 * per_view) + 4 * (5 + per_view) + 1 + 64
}

/// The default shard size: as many views as fit in `SHARD_BYTES`, at most `MAX_SHARD_VIEWS`, at least 1.
pub fn default_shard_views(size: usize, per_view: usize) -> usize {
    (SHARD_BYTES / view_bytes(size, per_view)).clamp(1, MAX_SHARD_VIEWS)
}

/// Everything that decides the data: two invocations with equal configurations write equal shards, and a
/// directory is resumed only with its own.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct RepairDataConfig {
    pub format: String,
    pub tasks: Vec<String>,
    pub episodes: u64,
    pub seed: u64,
    pub cameras: Vec<String>,
    pub image_size: usize,
    /// K: views at this many evenly spaced control ticks of each keypose's motion.
    pub views_between: u32,
    pub corruptions: Vec<Corruption>,
    /// C: corruptions drawn per view, without replacement.
    pub corruptions_per_view: usize,
    pub val_every: u64,
    pub shard_views: usize,
    /// The episodes' run configuration (`harness run`'s config.json without its `task`): the oracle policy,
    /// grasp mode, render settings, keypose limit, versions.
    pub episode_config: serde_json::Value,
}

/// What `repair_data` needs besides the configuration.
pub struct RepairDataRequest {
    pub tasks: Vec<&'static TaskSpec>,
    /// The run configuration of the episodes (its task is replaced per task).
    pub base: RunConfig,
    pub config: RepairDataConfig,
    pub out: PathBuf,
    pub workers: usize,
    pub progress: bool,
    /// The command line, for `meta.json`.
    pub command: Vec<String>,
}

/// The configuration of a request: `base` is the episodes' run configuration (cameras, image size and
/// render settings, grasp mode; segmentation is set here when a corruption needs it).
#[allow(clippy::too_many_arguments)]
pub fn make_config(
    tasks: &[&'static TaskSpec],
    episodes: u64,
    base: &mut RunConfig,
    views_between: u32,
    pool: Vec<Corruption>,
    corruptions_per_view: usize,
    val_every: u64,
    shard_views: Option<usize>,
) -> Result<RepairDataConfig> {
    if episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    if episodes > i32::MAX as u64 {
        bail!("--episodes must be below 2^31");
    }
    if corruptions_per_view == 0 || corruptions_per_view > pool.len() {
        bail!(
            "--corruptions-per-view must be between 1 and the {} corruptions of the pool ({})",
            pool.len(),
            pool.iter()
                .map(|c| c.spec.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    if val_every == 1 || val_every == 2 {
        bail!("--val-every must be 0 (no val or test split) or at least 3 (val and test take one episode index in M each)");
    }
    if shard_views == Some(0) {
        bail!("--shard-views must be at least 1");
    }
    for t in tasks {
        if task_id(t.name).is_none() {
            bail!(
                "{} is not one of PerAct2's 13 tasks, so it has no task id",
                t.name
            );
        }
    }
    let size = base.render.width;
    base.segmentation |= pool
        .iter()
        .any(|c| parse_for_run(&c.spec, &base.cameras, size, size).is_ok_and(|s| s.needs_segmentation()));
    let mut episode_config = serde_json::to_value(&*base)?;
    if let Some(o) = episode_config.as_object_mut() {
        o.remove("task");
    }
    Ok(RepairDataConfig {
        format: FORMAT.into(),
        tasks: tasks.iter().map(|t| t.name.to_string()).collect(),
        episodes,
        seed: base.seed,
        cameras: base.cameras.clone(),
        image_size: size,
        views_between,
        shard_views: shard_views.unwrap_or_else(|| default_shard_views(size, corruptions_per_view)),
        corruptions: pool,
        corruptions_per_view,
        val_every,
        episode_config,
    })
}

/// One episode as `progress.json` and `meta.json` list it.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct EpisodeEntry {
    pub task: String,
    pub task_id: u8,
    pub episode: u64,
    /// The episode's seed (`seed::episode_seed` of the run seed, task and index).
    pub seed: u64,
    pub split: String,
    pub variation: u32,
    /// Whether the expert succeeded (its views are kept either way).
    pub success: bool,
    pub keyposes: u32,
    /// Control ticks the episode ran.
    pub ticks: u64,
    /// States rendered: keypose observations, ticks between them, the end state.
    pub time_points: u32,
    pub views: u64,
    /// Its views' first index among its split's views.
    #[serde(default)]
    pub first_view: u64,
    /// How often each corruption of the pool was drawn for its views.
    pub corruption_draws: Vec<u64>,
}

/// One shard written.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ShardEntry {
    pub split: String,
    pub index: usize,
    pub file: String,
    pub views: usize,
    pub bytes: u64,
    /// Its first view's index among its split's views.
    pub first_view: u64,
    /// Where it ends in the run's order: the episode (its ordinal, task index × episodes + episode) of its
    /// last view, and how many of that episode's views are written up to and including it.
    pub end_unit: usize,
    pub end_offset: u64,
}

/// `progress.json`: the resume state.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Progress {
    config: RepairDataConfig,
    invocations: Vec<Vec<String>>,
    shards: Vec<ShardEntry>,
    /// Episodes consumed (their views all written, or in a shard not yet written), by ordinal.
    episodes: BTreeMap<usize, EpisodeEntry>,
    /// Each camera's intrinsics, from its first view.
    intrinsics: BTreeMap<String, [[f64; 3]; 3]>,
}

const PROGRESS: &str = "progress.json";
const META: &str = "meta.json";

fn write_atomic(path: &Path, text: &str) -> Result<()> {
    let tmp = path.with_extension("json.tmp");
    std::fs::write(&tmp, text).with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}

fn is_ours(name: &str) -> bool {
    name == crate::records::lock::LOCK_FILE
        || name == PROGRESS
        || name == META
        || name.ends_with(".tmp")
        || (name.ends_with(".safetensors") && SPLITS.iter().any(|s| name.starts_with(&format!("{s}-"))))
}

/// What the kept views of one keypose (or of the end state) are: the views as rendered, at a step and tick.
struct TimePoint {
    step: u32,
    tick: u64,
    kind: u8,
    views: Vec<CameraObservation>,
}

/// A view without its point cloud and masks (what the corruption and the shard need).
fn light(v: &CameraObservation) -> CameraObservation {
    CameraObservation {
        name: v.name.clone(),
        width: v.width,
        height: v.height,
        rgb: v.rgb.clone(),
        depth: v.depth.clone(),
        segmentation: v.segmentation.clone(),
        intrinsics: v.intrinsics,
        extrinsics: v.extrinsics,
        point_cloud: Vec::new(),
        masks: Vec::new(),
    }
}

/// What the observers keep of an episode: the joints after every control tick (index 0: the start), and the
/// views of each keypose observation with the tick it came at.
#[derive(Default)]
struct Capture {
    ticks: u64,
    qpos: Vec<Vec<f64>>,
    keyposes: Vec<TimePoint>,
}

#[derive(Clone, Default)]
struct Shared(Arc<Mutex<Capture>>);

impl EpisodeObserver for Shared {
    fn wants_views(&self) -> bool {
        true
    }
    fn on_start(&mut self, sim: &Sim) -> Result<()> {
        let q = sim.qpos()?;
        let mut c = self.0.lock().unwrap();
        *c = Capture {
            ticks: 0,
            qpos: vec![q],
            keyposes: Vec::new(),
        };
        Ok(())
    }
    fn on_observation(&mut self, obs: &Observation) -> Result<()> {
        let mut c = self.0.lock().unwrap();
        let tick = c.ticks;
        c.keyposes.push(TimePoint {
            step: obs.step,
            tick,
            kind: KIND_KEYPOSE,
            views: obs.cameras.iter().map(light).collect(),
        });
        Ok(())
    }
}

impl TickObserver for Shared {
    fn on_tick(&mut self, _ctrl: &[f64], _steps: usize) {}
    fn after_tick(&mut self, sim: &mut Sim) -> Result<()> {
        let q = sim.qpos()?;
        let mut c = self.0.lock().unwrap();
        c.ticks += 1;
        c.qpos.push(q);
        Ok(())
    }
}

/// The ticks strictly between `from` and `to` at which the views between two keyposes are rendered: `k`
/// evenly spaced, `from + round(j·(to − from)/(k + 1))` for j = 1..k, without repeats (a short motion has
/// fewer).
pub fn ticks_between(from: u64, to: u64, k: u32) -> Vec<u64> {
    let (k, d) = (k as u64, to.saturating_sub(from));
    let mut out: Vec<u64> = Vec::new();
    for j in 1..=k {
        let t = from + (2 * j * d + k + 1) / (2 * (k + 1));
        if t > from && t < to && out.last() != Some(&t) {
            out.push(t);
        }
    }
    out
}

/// The seed of one view: run seed, task, episode, keypose step, tick and camera.
pub fn view_seed(run_seed: u64, task: &str, episode: u64, step: u32, tick: u64, camera: &str) -> u64 {
    derive(
        run_seed,
        &[
            Part::Str("repair-data"),
            Part::Str(task),
            Part::U64(episode),
            Part::U64(step as u64),
            Part::U64(tick),
            Part::Str(camera),
        ],
    )
}

/// The `per_view` corruptions of a view, drawn from a pool of `pool` without replacement (a partial
/// Fisher–Yates shuffle on the view's seed).
pub fn draw_corruptions(view_seed: u64, pool: usize, per_view: usize) -> Vec<usize> {
    let mut ids: Vec<usize> = (0..pool).collect();
    for i in 0..per_view.min(pool) {
        let r = mix(derive(view_seed, &[Part::Str("draw"), Part::U64(i as u64)]));
        let j = i + (r % (pool - i) as u64) as usize;
        ids.swap(i, j);
    }
    ids.truncate(per_view.min(pool));
    ids
}

/// The seed of model `model`'s stream in corruption slot `slot` of a view.
pub fn model_seed(view_seed: u64, slot: usize, model: &str) -> u64 {
    derive(view_seed, &[Part::U64(slot as u64), Part::Str(model)])
}

/// One view as a shard stores it.
struct Row {
    task: i32,
    episode: i32,
    step: i32,
    tick: i32,
    camera: i32,
    kind: u8,
    extrinsics: [f32; 16],
    rgb: Vec<u8>,
    depth: Vec<f32>,
    corrupted: Vec<f32>,
    mask: Vec<u8>,
    corruption: Vec<i32>,
}

/// One thread's simulation of one task, with the corruption stages of its scene.
struct TaskWorker {
    task: usize,
    worker: Worker,
    shared: Shared,
    stages: Vec<DepthStage>,
}

impl TaskWorker {
    fn new(task: usize, spec: &'static TaskSpec, req: &RepairDataRequest) -> Result<TaskWorker> {
        let mut config = req.base.clone();
        config.task = spec.name.into();
        let shared = Shared::default();
        let oracle = policy::make_builtin("oracle").expect("oracle is built in");
        let mut worker = Worker::with_observer(spec, oracle, &config, Some(Box::new(shared.clone())))?;
        worker.set_tick_observer(Some(Box::new(shared.clone())));
        let tags = material_tags(&worker.sim_mut().model);
        let cfg = &req.config;
        let stages = cfg
            .corruptions
            .iter()
            .map(|c| {
                Ok(DepthStage::new(
                    parse_for_run(&c.spec, &cfg.cameras, cfg.image_size, cfg.image_size)?,
                    tags.clone(),
                ))
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(TaskWorker {
            task,
            worker,
            shared,
            stages,
        })
    }
}

/// An episode's output: its entry, its views in order, and its cameras' intrinsics.
type UnitOutput = (EpisodeEntry, Vec<Row>, BTreeMap<String, [[f64; 3]; 3]>);

/// Runs one episode and turns its kept states into rows: the keypose views, the views between keyposes and
/// at the end, each corrupted `corruptions_per_view` times.
fn run_unit(tw: &mut TaskWorker, req: &RepairDataRequest, episode: u64) -> Result<UnitOutput> {
    let cfg = &req.config;
    let spec = req.tasks[tw.task];
    let record = tw
        .worker
        .run_episode(episode)
        .with_context(|| format!("{} episode {episode}", spec.name))?;
    let cap = std::mem::take(&mut *tw.shared.0.lock().unwrap());
    let what = RenderWhat {
        rgb: true,
        depth: true,
        segmentation: req.base.segmentation,
    };
    let cameras = tw.worker.cameras().to_vec();
    let sim = tw.worker.sim_mut();
    // The state the episode ended in, rendered as a keypose observation would be (unless the last
    // observation already showed it: an action that failed before any tick).
    let end = match cap.keyposes.last() {
        Some(last) if cap.ticks > last.tick => Some(TimePoint {
            step: cap.keyposes.len() as u32,
            tick: cap.ticks,
            kind: KIND_END,
            views: sim.render(&cameras, what)?,
        }),
        _ => None,
    };
    // The motion of each keypose, from its observation to the next (or the end).
    let mut points: Vec<TimePoint> = Vec::new();
    let mut keyposes = cap.keyposes.into_iter().peekable();
    while let Some(kp) = keyposes.next() {
        let to = keyposes.peek().map_or(cap.ticks, |n| n.tick);
        let (step, from) = (kp.step, kp.tick);
        points.push(kp);
        for t in ticks_between(from, to, cfg.views_between) {
            let q = cap
                .qpos
                .get(t as usize)
                .ok_or_else(|| anyhow!("no joint state kept for tick {t}"))?;
            sim.set_qpos(q)?;
            sim.forward()?;
            points.push(TimePoint {
                step,
                tick: t,
                kind: KIND_BETWEEN,
                views: sim.render(&cameras, what)?,
            });
        }
    }
    points.extend(end);
    let tid = task_id(spec.name).expect("checked in make_config");
    let split = SPLITS[split_of(episode, cfg.val_every)];
    let mut draws = vec![0u64; cfg.corruptions.len()];
    let mut intrinsics = BTreeMap::new();
    let mut rows = Vec::with_capacity(points.len() * cameras.len());
    let n = cfg.image_size * cfg.image_size;
    for p in &points {
        for v in &p.views {
            let camera = cfg
                .cameras
                .iter()
                .position(|c| *c == v.name)
                .ok_or_else(|| anyhow!("camera {} rendered but not configured", v.name))?;
            if v.width != cfg.image_size || v.height != cfg.image_size {
                bail!(
                    "camera {} rendered {}×{}, not {}",
                    v.name,
                    v.width,
                    v.height,
                    cfg.image_size
                );
            }
            intrinsics.entry(v.name.clone()).or_insert(v.intrinsics);
            let vs = view_seed(cfg.seed, spec.name, episode, p.step, p.tick, &v.name);
            let ids = draw_corruptions(vs, cfg.corruptions.len(), cfg.corruptions_per_view);
            let mut corrupted = Vec::with_capacity(ids.len() * n);
            let mut mask = Vec::with_capacity(ids.len() * n);
            for (slot, &id) in ids.iter().enumerate() {
                draws[id] += 1;
                let mut c = CameraObservation {
                    name: v.name.clone(),
                    width: v.width,
                    height: v.height,
                    depth: v.depth.clone(),
                    segmentation: v.segmentation.clone(),
                    intrinsics: v.intrinsics,
                    extrinsics: v.extrinsics,
                    ..Default::default()
                };
                tw.stages[id].apply(std::slice::from_mut(&mut c), &|_, model| {
                    model_seed(vs, slot, model)
                })?;
                mask.extend(v.depth.iter().zip(&c.depth).map(|(a, b)| (a != b) as u8));
                corrupted.extend_from_slice(&c.depth);
            }
            let e = &v.extrinsics;
            rows.push(Row {
                task: tid as i32,
                episode: episode as i32,
                step: p.step as i32,
                tick: i32::try_from(p.tick).context("tick count beyond 2^31")?,
                camera: camera as i32,
                kind: p.kind,
                extrinsics: std::array::from_fn(|i| e[i / 4][i % 4] as f32),
                rgb: v.rgb.clone(),
                depth: v.depth.clone(),
                corrupted,
                mask,
                corruption: ids.iter().map(|&i| i as i32).collect(),
            });
        }
    }
    let entry = EpisodeEntry {
        task: spec.name.into(),
        task_id: tid,
        episode,
        seed: record.seed,
        split: split.into(),
        variation: record.variation,
        success: record.success,
        keyposes: record.keyposes,
        ticks: cap.ticks,
        time_points: points.len() as u32,
        views: rows.len() as u64,
        first_view: 0,
        corruption_draws: draws,
    };
    Ok((entry, rows, intrinsics))
}

/// The tensors of a shard of `n` views, in file order (4-byte types first, so every tensor is aligned).
pub fn shard_tensors(n: usize, size: usize, per_view: usize) -> Vec<TensorInfo> {
    let (h, w, c) = (size, size, per_view);
    vec![
        TensorInfo::new("depth", Dtype::F32, &[n, h, w]),
        TensorInfo::new("corrupted", Dtype::F32, &[n, c, h, w]),
        TensorInfo::new("extrinsics", Dtype::F32, &[n, 4, 4]),
        TensorInfo::new("task", Dtype::I32, &[n]),
        TensorInfo::new("episode", Dtype::I32, &[n]),
        TensorInfo::new("step", Dtype::I32, &[n]),
        TensorInfo::new("tick", Dtype::I32, &[n]),
        TensorInfo::new("camera", Dtype::I32, &[n]),
        TensorInfo::new("corruption", Dtype::I32, &[n, c]),
        TensorInfo::new("rgb", Dtype::U8, &[n, h, w, 3]),
        TensorInfo::new("mask", Dtype::U8, &[n, c, h, w]),
        TensorInfo::new("kind", Dtype::U8, &[n]),
    ]
}

fn write_shard(path: &Path, cfg: &RepairDataConfig, split: &str, index: usize, rows: &[&Row]) -> Result<u64> {
    let tensors = shard_tensors(rows.len(), cfg.image_size, cfg.corruptions_per_view);
    let names: Vec<&str> = cfg.corruptions.iter().map(|c| c.spec.as_str()).collect();
    let metadata = BTreeMap::from([
        ("format".to_string(), FORMAT.to_string()),
        ("split".to_string(), split.to_string()),
        ("shard".to_string(), index.to_string()),
        ("cameras".to_string(), serde_json::to_string(&cfg.cameras)?),
        ("corruptions".to_string(), serde_json::to_string(&names)?),
        (
            "tasks".to_string(),
            serde_json::to_string(&crate::dataset::PERACT2_TASKS)?,
        ),
    ]);
    let tmp = path.with_extension("safetensors.tmp");
    let bytes = st::write_file(&tmp, &metadata, &tensors, |i, w: &mut dyn Write| {
        let ints = |f: &dyn Fn(&Row) -> i32| rows.iter().map(|r| f(r)).collect::<Vec<i32>>();
        match tensors[i].name.as_str() {
            "depth" => rows.iter().try_for_each(|r| st::write_f32(w, &r.depth)),
            "corrupted" => rows.iter().try_for_each(|r| st::write_f32(w, &r.corrupted)),
            "extrinsics" => rows.iter().try_for_each(|r| st::write_f32(w, &r.extrinsics)),
            "task" => st::write_i32(w, &ints(&|r| r.task)),
            "episode" => st::write_i32(w, &ints(&|r| r.episode)),
            "step" => st::write_i32(w, &ints(&|r| r.step)),
            "tick" => st::write_i32(w, &ints(&|r| r.tick)),
            "camera" => st::write_i32(w, &ints(&|r| r.camera)),
            "corruption" => rows.iter().try_for_each(|r| st::write_i32(w, &r.corruption)),
            "rgb" => rows.iter().try_for_each(|r| w.write_all(&r.rgb)),
            "mask" => rows.iter().try_for_each(|r| w.write_all(&r.mask)),
            "kind" => w.write_all(&rows.iter().map(|r| r.kind).collect::<Vec<u8>>()),
            other => unreachable!("tensor {other}"),
        }
    })?;
    std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(bytes)
}

/// The views of one split waiting for their shard, each with the episode it came from and its position
/// there (1-based: the count written once it is).
#[derive(Default)]
struct Pending {
    rows: Vec<(usize, u64, Row)>,
}

/// The one writer: takes episodes in the run's order, fills each split's shards and records them.
struct ShardWriter<'a> {
    dir: &'a Path,
    cfg: &'a RepairDataConfig,
    progress: Progress,
    pending: [Pending; 3],
    /// Per split: the views written or waiting (the next view's index in the split).
    counted: [u64; 3],
    /// Per split: where the recorded shards end (episode ordinal, views of it written).
    resume: [Option<(usize, u64)>; 3],
}

impl ShardWriter<'_> {
    fn save(&self) -> Result<()> {
        write_atomic(
            &self.dir.join(PROGRESS),
            &serde_json::to_string_pretty(&self.progress)?,
        )
    }

    fn split_index(name: &str) -> usize {
        SPLITS.iter().position(|s| *s == name).expect("a known split")
    }

    /// Takes one episode's output; returns how many of its views are new (not in a shard already).
    fn consume(&mut self, unit: usize, out: UnitOutput) -> Result<u64> {
        let (mut entry, rows, intrinsics) = out;
        let s = Self::split_index(&entry.split);
        let skip = match self.resume[s] {
            Some((u, written)) if u == unit => written,
            _ => 0,
        };
        if skip > rows.len() as u64 {
            bail!(
                "{} episode {} gave {} views, fewer than the {skip} of it written before: the episodes are not reproducible here",
                entry.task,
                entry.episode,
                rows.len()
            );
        }
        entry.first_view = self.counted[s] - skip;
        self.counted[s] += rows.len() as u64 - skip;
        for (k, v) in intrinsics {
            self.progress.intrinsics.entry(k).or_insert(v);
        }
        self.progress.episodes.insert(unit, entry);
        let new = rows.len() as u64 - skip;
        for (i, row) in rows.into_iter().enumerate().skip(skip as usize) {
            self.pending[s].rows.push((unit, i as u64 + 1, row));
        }
        while self.pending[s].rows.len() >= self.cfg.shard_views {
            self.flush(s, self.cfg.shard_views)?;
        }
        Ok(new)
    }

    /// Writes the first `n` waiting views of split `s` as its next shard, then records it.
    fn flush(&mut self, s: usize, n: usize) -> Result<()> {
        let split = SPLITS[s];
        let index = self.progress.shards.iter().filter(|x| x.split == split).count();
        let first_view = self
            .progress
            .shards
            .iter()
            .filter(|x| x.split == split)
            .map(|x| x.views as u64)
            .sum();
        let file = format!("{split}-{index:05}.safetensors");
        let rows: Vec<&Row> = self.pending[s].rows[..n].iter().map(|r| &r.2).collect();
        let bytes = write_shard(&self.dir.join(&file), self.cfg, split, index, &rows)?;
        let (end_unit, end_offset, _) = &self.pending[s].rows[n - 1];
        self.progress.shards.push(ShardEntry {
            split: split.into(),
            index,
            file,
            views: n,
            bytes,
            first_view,
            end_unit: *end_unit,
            end_offset: *end_offset,
        });
        self.pending[s].rows.drain(..n);
        self.save()
    }

    fn finish(&mut self) -> Result<()> {
        for s in 0..SPLITS.len() {
            let n = self.pending[s].rows.len();
            if n > 0 {
                self.flush(s, n)?;
            }
        }
        Ok(())
    }
}

/// Where the recorded shards of each split end, and so which episodes are done: an episode is done when
/// its split's shards end after it, or at its last view.
fn resume_points(progress: &Progress) -> [Option<(usize, u64)>; 3] {
    std::array::from_fn(|s| {
        progress
            .shards
            .iter()
            .filter(|x| x.split == SPLITS[s])
            .max_by_key(|x| x.index)
            .map(|x| (x.end_unit, x.end_offset))
    })
}

fn is_done(progress: &Progress, resume: &[Option<(usize, u64)>; 3], unit: usize) -> bool {
    let Some(e) = progress.episodes.get(&unit) else {
        return false;
    };
    match resume[ShardWriter::split_index(&e.split)] {
        Some((u, written)) => unit < u || (unit == u && written == e.views),
        None => false,
    }
}

/// Opens `out`: a new directory (empty, or only a lock), or one holding repair data of this configuration to
/// resume. Anything else is refused before a file is changed.
fn open(out: &Path, cfg: &RepairDataConfig, command: &[String]) -> Result<(DirLock, Progress)> {
    let foreign = |dir: &Path| -> Result<Option<String>> {
        if !dir.exists() {
            return Ok(None);
        }
        for e in std::fs::read_dir(dir).with_context(|| format!("cannot read {}", dir.display()))? {
            let name = e?.file_name().to_string_lossy().to_string();
            if !is_ours(&name) {
                return Ok(Some(name));
            }
        }
        Ok(None)
    };
    if let Some(name) = foreign(out)? {
        bail!(
            "{} holds other data (`{name}`): repair-data writes into an empty directory or resumes its own; choose another --out",
            out.display()
        );
    }
    DirLock::check_free(out)?;
    let lock = DirLock::acquire(out)?;
    let path = out.join(PROGRESS);
    let mut progress = if path.exists() {
        let text = std::fs::read_to_string(&path)?;
        let p: Progress = serde_json::from_str(&text)
            .with_context(|| format!("{} is not the progress of repair-data", path.display()))?;
        if p.config != *cfg {
            let diff = config_diff(
                &serde_json::to_value(&p.config)?,
                &serde_json::to_value(cfg)?,
                &[],
            );
            bail!(
                "{} holds repair data of another configuration ({}); refusing to mix them: choose another --out or delete that directory",
                out.display(),
                diff.join("; ")
            );
        }
        p
    } else {
        for e in std::fs::read_dir(out)? {
            let name = e?.file_name().to_string_lossy().to_string();
            if name != crate::records::lock::LOCK_FILE {
                bail!(
                    "{} holds `{name}` but no progress.json; refusing to write over it: choose another --out",
                    out.display()
                );
            }
        }
        Progress {
            config: cfg.clone(),
            invocations: Vec::new(),
            shards: Vec::new(),
            episodes: BTreeMap::new(),
            intrinsics: BTreeMap::new(),
        }
    };
    // Every recorded shard must be there as written; whatever no record names goes (a temporary file, or a
    // shard renamed just before a kill and not yet recorded: it will be written again, the same).
    for s in &progress.shards {
        let p = out.join(&s.file);
        let len = std::fs::metadata(&p).map(|m| m.len()).ok();
        if len != Some(s.bytes) {
            bail!(
                "{} is recorded ({} bytes) but {}; the directory was changed by hand: delete it and start again",
                p.display(),
                s.bytes,
                len.map_or("missing".to_string(), |l| format!("{l} bytes"))
            );
        }
    }
    for e in std::fs::read_dir(out)? {
        let name = e?.file_name().to_string_lossy().to_string();
        let recorded = progress.shards.iter().any(|s| s.file == name);
        if (name.ends_with(".tmp") || name.ends_with(".safetensors")) && !recorded {
            std::fs::remove_file(out.join(&name))?;
        }
    }
    progress.invocations.push(command.to_vec());
    Ok((lock, progress))
}

/// What `repair_data` reports.
pub struct RepairDataResult {
    pub views: [u64; 3],
    pub shards: usize,
    pub bytes: u64,
    /// Episodes run by this invocation, and those a previous one had finished.
    pub ran: usize,
    pub resumed: usize,
    /// Views this invocation wrote, and its wall time.
    pub new_views: u64,
    pub wall_s: f64,
}

pub fn repair_data(req: RepairDataRequest) -> Result<RepairDataResult> {
    let started = std::time::SystemTime::now();
    let t0 = Instant::now();
    let cfg = &req.config;
    let (_lock, progress) = open(&req.out, cfg, &req.command)?;
    let resume = resume_points(&progress);
    let units = cfg.tasks.len() * cfg.episodes as usize;
    let pending: Vec<usize> = (0..units).filter(|u| !is_done(&progress, &resume, *u)).collect();
    let resumed = units - pending.len();
    // Episodes a previous invocation consumed but whose views are not all written are run again: forget them.
    let mut progress = progress;
    let is_pending: std::collections::BTreeSet<usize> = pending.iter().copied().collect();
    progress.episodes.retain(|u, _| !is_pending.contains(u));
    let mut counted = [0u64; 3];
    for e in progress.episodes.values() {
        counted[ShardWriter::split_index(&e.split)] += e.views;
    }
    // An episode partly written: the views of it written count, its entry comes again.
    for (s, r) in resume.iter().enumerate() {
        if let Some((u, written)) = r {
            if is_pending.contains(u) {
                counted[s] += written;
            }
        }
    }
    let mut writer = ShardWriter {
        dir: &req.out,
        cfg,
        progress,
        pending: Default::default(),
        counted,
        resume,
    };
    writer.save()?;
    if req.progress && resumed > 0 {
        eprintln!(
            "repair-data: resuming {}: {resumed} of {units} episodes written, {} to run",
            req.out.display(),
            pending.len()
        );
    }
    let new_views = if pending.is_empty() {
        0
    } else {
        run_pending(&req, &pending, &mut writer)?
    };
    writer.finish()?;
    let progress = writer.progress;
    let meta_path = req.out.join(META);
    if !pending.is_empty() || !meta_path.exists() {
        let meta = meta_json(&req, &progress, started)?;
        write_atomic(&meta_path, &serde_json::to_string_pretty(&meta)?)?;
    }
    let mut views = [0u64; 3];
    for s in &progress.shards {
        views[ShardWriter::split_index(&s.split)] += s.views as u64;
    }
    Ok(RepairDataResult {
        views,
        shards: progress.shards.len(),
        bytes: progress.shards.iter().map(|s| s.bytes).sum(),
        ran: pending.len(),
        resumed,
        new_views,
        wall_s: t0.elapsed().as_secs_f64(),
    })
}

/// Runs the pending episodes on the workers and hands their outputs to the writer in the run's order.
/// Returns the views written.
fn run_pending(req: &RepairDataRequest, pending: &[usize], writer: &mut ShardWriter<'_>) -> Result<u64> {
    let cfg = &req.config;
    let episodes = cfg.episodes as usize;
    let workers = req.workers.clamp(1, pending.len());
    // A worker starts the i-th pending episode only once the writer has taken all but `ahead` of those
    // before it, so finished episodes waiting for an earlier one stay few (each holds all its views).
    let ahead = workers + 1;
    let next = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let gate = (Mutex::new(0usize), Condvar::new());
    let (tx, rx) = mpsc::channel::<(usize, Result<UnitOutput>)>();
    let mut first_error: Option<anyhow::Error> = None;
    let mut new_views = 0u64;
    std::thread::scope(|scope| {
        for _ in 0..workers {
            let tx = tx.clone();
            let (next, stop, gate) = (&next, &stop, &gate);
            scope.spawn(move || {
                let mut current: Option<TaskWorker> = None;
                loop {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    let Some(&unit) = pending.get(i) else { break };
                    {
                        let mut taken = gate.0.lock().unwrap();
                        while i >= *taken + ahead && !stop.load(Ordering::SeqCst) {
                            taken = gate.1.wait(taken).unwrap();
                        }
                    }
                    if stop.load(Ordering::SeqCst) {
                        break;
                    }
                    let (task, episode) = (unit / episodes, (unit % episodes) as u64);
                    let out = (|| -> Result<UnitOutput> {
                        if current.as_ref().is_none_or(|c| c.task != task) {
                            // One simulation at a time per thread: the last task's goes first.
                            current = None;
                            current = Some(TaskWorker::new(task, req.tasks[task], req)?);
                        }
                        run_unit(current.as_mut().unwrap(), req, episode)
                    })();
                    let failed = out.is_err();
                    if tx.send((i, out)).is_err() || failed {
                        break;
                    }
                }
            });
        }
        drop(tx);
        let mut waiting: BTreeMap<usize, UnitOutput> = BTreeMap::new();
        let mut taken = 0usize;
        for (i, out) in rx {
            match out {
                Ok(o) if first_error.is_none() => {
                    waiting.insert(i, o);
                }
                Ok(_) => {}
                Err(e) => {
                    first_error.get_or_insert(e);
                }
            }
            while first_error.is_none() {
                let Some(o) = waiting.remove(&taken) else { break };
                let unit = pending[taken];
                let line = req.progress.then(|| {
                    let e = &o.0;
                    format!(
                        "repair-data: {} episode {} ({}): {} views at {} states, {} keyposes{} [{}/{}]",
                        e.task,
                        e.episode,
                        e.split,
                        e.views,
                        e.time_points,
                        e.keyposes,
                        if e.success { "" } else { ", the expert failed" },
                        taken + 1,
                        pending.len()
                    )
                });
                match writer.consume(unit, o) {
                    Ok(n) => new_views += n,
                    Err(e) => {
                        first_error = Some(e);
                        break;
                    }
                }
                if let Some(l) = line {
                    eprintln!("{l}");
                }
                taken += 1;
                *gate.0.lock().unwrap() = taken;
                gate.1.notify_all();
            }
            if first_error.is_some() {
                stop.store(true, Ordering::SeqCst);
                gate.1.notify_all();
            }
        }
    });
    match first_error {
        Some(e) => Err(e.context(format!(
            "repair-data stopped; the shards recorded in {} are kept and a rerun resumes",
            req.out.display()
        ))),
        None => Ok(new_views),
    }
}

/// `meta.json`: what the data is and how it was made.
fn meta_json(
    req: &RepairDataRequest,
    p: &Progress,
    started: std::time::SystemTime,
) -> Result<serde_json::Value> {
    let cfg = &req.config;
    let mut splits = serde_json::Map::new();
    let mut per_task: BTreeMap<String, u64> = BTreeMap::new();
    let mut draws = vec![0u64; cfg.corruptions.len()];
    for name in SPLITS {
        let episodes: Vec<&EpisodeEntry> = p.episodes.values().filter(|e| e.split == *name).collect();
        let shards: Vec<&ShardEntry> = p.shards.iter().filter(|x| x.split == *name).collect();
        let views: u64 = shards.iter().map(|x| x.views as u64).sum();
        for e in &episodes {
            *per_task.entry(e.task.clone()).or_default() += e.views;
            draws
                .iter_mut()
                .zip(&e.corruption_draws)
                .for_each(|(a, b)| *a += b);
        }
        splits.insert(
            name.to_string(),
            serde_json::json!({
                "views": views,
                "episodes": episodes,
                "shards": shards,
            }),
        );
    }
    let tensors = shard_tensors(0, cfg.image_size, cfg.corruptions_per_view);
    let meaning = |name: &str| -> &'static str {
        match name {
            "rgb" => "the rendered colour image",
            "depth" => "the clean rendered depth: metres along the optical axis (z), 0 where the render has no surface (nothing within the far plane)",
            "corrupted" => "for each of the view's C corruptions, the corrupted depth (metres; 0 = invalid, as a sensor reports no depth)",
            "mask" => "1 where that corruption removed or changed the pixel (corrupted != depth), else 0; removed pixels are those with mask 1 and corrupted 0",
            "corruption" => "the id of each of the view's C corruptions (meta.json `corruptions`), distinct within a view",
            "extrinsics" => "camera-to-world 4x4 in the OpenCV convention (x right, y down, z forward)",
            "task" => "the task's index in `tasks` (PerAct2's order, 3DFA's task_id)",
            "episode" => "the episode's index in the run (its seed: meta.json splits)",
            "step" => "the keypose step: a keypose view is its observation, a view between shows its motion; the end view's step is the keypose count",
            "tick" => "control ticks (50 Hz) since the episode's start",
            "camera" => "the camera's index in `cameras`",
            "kind" => "0 a keypose observation, 1 a tick between keyposes, 2 the state the episode ended in",
            _ => "",
        }
    };
    let tensor_doc: serde_json::Map<String, serde_json::Value> = tensors
        .iter()
        .map(|t| {
            let mut shape: Vec<serde_json::Value> = vec!["N".into()];
            shape.extend(t.shape[1..].iter().map(|&d| serde_json::Value::from(d)));
            (
                t.name.clone(),
                serde_json::json!({"dtype": t.dtype.name(), "shape": shape, "meaning": meaning(&t.name)}),
            )
        })
        .collect();
    let provenance = Provenance::collect(started, crate::config::versions()?);
    Ok(serde_json::json!({
        "format": FORMAT,
        "command": req.command,
        "invocations": p.invocations,
        "harness_version": crate::records::HARNESS_VERSION,
        "provenance": provenance,
        "written_at": rfc3339_utc(std::time::SystemTime::now()),
        "config": cfg,
        "tasks": crate::dataset::PERACT2_TASKS.iter().map(|t| t.trim_start_matches("bimanual_")).collect::<Vec<_>>(),
        "cameras": cfg.cameras,
        "image_size": [cfg.image_size, cfg.image_size],
        "intrinsics": p.intrinsics,
        "depth_units": "metres along the optical axis; 0 where there is no surface (clean) or no measurement (corrupted)",
        "corruptions": cfg.corruptions,
        "corruptions_per_view": cfg.corruptions_per_view,
        "corruption_draw": "each view draws corruptions_per_view distinct corruptions of the pool, uniformly; seeds from (run seed, task, episode, step, tick, camera, slot)",
        "views_between": cfg.views_between,
        "split_rule": split_rule(cfg.val_every),
        "splits": splits,
        "counts": {
            "views": p.shards.iter().map(|x| x.views as u64).sum::<u64>(),
            "episodes": p.episodes.len(),
            "shards": p.shards.len(),
            "bytes": p.shards.iter().map(|x| x.bytes).sum::<u64>(),
            "views_per_task": per_task,
            "corruption_draws": draws,
        },
        "tensors": tensor_doc,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_between_are_evenly_spaced_and_strictly_inside() {
        assert_eq!(ticks_between(10, 40, 2), [20, 30]);
        assert_eq!(ticks_between(0, 9, 2), [3, 6]);
        assert_eq!(ticks_between(5, 7, 3), [6]);
        assert!(ticks_between(5, 6, 3).is_empty());
        assert!(ticks_between(5, 5, 2).is_empty());
        assert!(ticks_between(0, 100, 0).is_empty());
    }

    #[test]
    fn splits_follow_the_rule() {
        let s: Vec<usize> = (0..10).map(|e| split_of(e, 5)).collect();
        assert_eq!(s, [0, 0, 0, 1, 2, 0, 0, 0, 1, 2]);
        assert!((0..10).all(|e| split_of(e, 0) == 0));
        assert_eq!((0..3).map(|e| split_of(e, 3)).collect::<Vec<_>>(), [0, 1, 2]);
    }

    #[test]
    fn draws_are_distinct_reproducible_and_cover_the_pool() {
        let mut seen = [0u32; 7];
        for v in 0..2000u64 {
            let d = draw_corruptions(v, 7, 3);
            assert_eq!(d, draw_corruptions(v, 7, 3));
            let mut s = d.clone();
            s.sort();
            s.dedup();
            assert_eq!(s.len(), 3, "{d:?}");
            d.iter().for_each(|&i| seen[i] += 1);
        }
        // Uniform: each id about 2000 · 3/7 ≈ 857 times.
        assert!(seen.iter().all(|&n| (757..957).contains(&n)), "{seen:?}");
    }
}
