//! `harness depth-eval`: how well each depth-repair method restores corrupted depth, in the layout of the
//! MV-Actor paper's Table 4 (MAE over all / miss / obs pixels) plus RMSE, AbsRel and the share of pixels
//! within 5, 10 and 20 mm, per camera and pooled, with the paper's cited rows beside.
//!
//! Observations come from expert (oracle) episodes with every camera rendered for an observer (`EpisodeObserver`): it
//! sees each clean view, corrupts it exactly as `harness run --depth-corruption` would (same
//! seed for the same run seed, task, episode, camera and step), repairs it with each method and scores the
//! result against the clean render. Regions, over pixels with a true surface (clean depth > 0):
//! - `all`: every such pixel;
//! - `miss`: inside the block-missing mask (the paper's "miss");
//! - `obs`: valid in the corrupted input, i.e. outside every removal mask (the paper's "obs");
//! - `hole`: sparse holes outside the blocks; `removed`: every pixel the corruption removed.
//!
//! Pooled numbers pool pixels, not per-view means. `Δobs` is the mean change a method made to obs pixels
//! (0 by the repair contract; reported so that no method can score by smoothing what was observed).

use crate::depth::bench::timed;
use crate::depth::{corrupt_view, view_seed, MaterialTags, Spec};
use crate::episode::{EpisodeObserver, Worker};
use crate::records::RunConfig;
use crate::table::{csv_field, Format, DATA};
use anyhow::{bail, Context, Result};
use policy::repair::{Repair, RepairInput};
use contract::{CameraObservation, Observation};
use serde::Serialize;
use std::sync::{Arc, Mutex};
use tasks::TaskSpec;

/// Scored regions, in column order of the CSV.
pub const REGIONS: [&str; 5] = ["all", "miss", "obs", "hole", "removed"];
const ALL: usize = 0;
const MISS: usize = 1;
const OBS: usize = 2;
const HOLE: usize = 3;
const REMOVED: usize = 4;

/// Absolute-error thresholds of the "within" columns, metres (δ < 1.25 saturates at tabletop range).
pub const WITHIN_M: [f64; 3] = [0.005, 0.010, 0.020];

/// Error sums over one region.
#[derive(Clone, Debug, Default, Serialize)]
pub struct RegionStats {
    pub pixels: u64,
    pub sum_abs: f64,
    pub sum_sq: f64,
    pub sum_rel: f64,
    pub within: [u64; 3],
}

impl RegionStats {
    fn add(&mut self, err: f64, truth: f64) {
        self.pixels += 1;
        self.sum_abs += err;
        self.sum_sq += err * err;
        self.sum_rel += err / truth;
        for (w, t) in self.within.iter_mut().zip(WITHIN_M) {
            *w += (err <= t) as u64;
        }
    }
    fn merge(&mut self, o: &RegionStats) {
        self.pixels += o.pixels;
        self.sum_abs += o.sum_abs;
        self.sum_sq += o.sum_sq;
        self.sum_rel += o.sum_rel;
        for (a, b) in self.within.iter_mut().zip(o.within) {
            *a += b;
        }
    }
    fn per_pixel(&self, x: f64) -> Option<f64> {
        (self.pixels > 0).then(|| x / self.pixels as f64)
    }
    pub fn mae(&self) -> Option<f64> {
        self.per_pixel(self.sum_abs)
    }
    pub fn rmse(&self) -> Option<f64> {
        self.per_pixel(self.sum_sq).map(f64::sqrt)
    }
    pub fn absrel(&self) -> Option<f64> {
        self.per_pixel(self.sum_rel)
    }
    /// Percentage of pixels within `WITHIN_M[k]`.
    pub fn within_pct(&self, k: usize) -> Option<f64> {
        self.per_pixel(100.0 * self.within[k] as f64)
    }
}

/// One method on one camera (or pooled).
#[derive(Clone, Debug, Default, Serialize)]
pub struct MethodStats {
    pub regions: [RegionStats; 5],
    pub obs_change_sum: f64,
    pub obs_change_max: f64,
    /// Thread CPU time spent repairing.
    pub cpu_seconds: f64,
    pub views: u64,
}

impl MethodStats {
    fn merge(&mut self, o: &MethodStats) {
        for (a, b) in self.regions.iter_mut().zip(&o.regions) {
            a.merge(b);
        }
        self.obs_change_sum += o.obs_change_sum;
        self.obs_change_max = self.obs_change_max.max(o.obs_change_max);
        self.cpu_seconds += o.cpu_seconds;
        self.views += o.views;
    }
    pub fn obs_change(&self) -> Option<f64> {
        self.regions[OBS].per_pixel(self.obs_change_sum)
    }
    pub fn ms_per_view(&self) -> Option<f64> {
        (self.views > 0).then(|| 1000.0 * self.cpu_seconds / self.views as f64)
    }
}

/// Scores one repaired view against the clean one.
pub fn score_view(clean: &[f32], corrupted: &CameraObservation, repaired: &[f32], stats: &mut MethodStats) {
    let block = corrupted.mask("block");
    let hole = corrupted.mask("hole");
    for i in 0..clean.len() {
        let truth = clean[i] as f64;
        if !(truth > 0.0) {
            continue;
        }
        let err = (repaired[i] as f64 - truth).abs();
        let in_block = block.is_some_and(|m| m[i]);
        stats.regions[ALL].add(err, truth);
        if in_block {
            stats.regions[MISS].add(err, truth);
        }
        if corrupted.depth[i] > 0.0 {
            stats.regions[OBS].add(err, truth);
            let change = (repaired[i] - corrupted.depth[i]).abs() as f64;
            stats.obs_change_sum += change;
            stats.obs_change_max = stats.obs_change_max.max(change);
        } else {
            stats.regions[REMOVED].add(err, truth);
        }
        if hole.is_some_and(|m| m[i]) && !in_block {
            stats.regions[HOLE].add(err, truth);
        }
    }
}

/// What the corruption did to one camera's views.
#[derive(Clone, Debug, Default, Serialize)]
pub struct CameraTruth {
    pub views: u64,
    pub pixels: u64,
    /// Pixels with a true surface, and the sum of their true depth.
    pub surface_pixels: u64,
    pub depth_sum: f64,
    /// Pixels per mask name.
    pub mask_pixels: std::collections::BTreeMap<String, u64>,
    pub removed_pixels: u64,
}

impl CameraTruth {
    fn merge(&mut self, o: &CameraTruth) {
        self.views += o.views;
        self.pixels += o.pixels;
        self.surface_pixels += o.surface_pixels;
        self.depth_sum += o.depth_sum;
        for (k, v) in &o.mask_pixels {
            *self.mask_pixels.entry(k.clone()).or_insert(0) += v;
        }
        self.removed_pixels += o.removed_pixels;
    }
    pub fn mean_depth(&self) -> f64 {
        self.depth_sum / self.surface_pixels.max(1) as f64
    }
    pub fn share(&self, n: u64) -> f64 {
        100.0 * n as f64 / self.pixels.max(1) as f64
    }
}

/// Everything `depth-eval` measured.
#[derive(Clone, Debug, Serialize)]
pub struct DepthEvalReport {
    pub task: String,
    pub seed: u64,
    pub episodes: u64,
    pub expert_successes: u64,
    pub image_size: [usize; 2],
    pub corruption: String,
    pub corruption_expanded: String,
    pub cameras: Vec<String>,
    pub methods: Vec<String>,
    /// [camera]
    pub truth: Vec<CameraTruth>,
    /// [method][camera]
    pub stats: Vec<Vec<MethodStats>>,
    pub harness_version: String,
    pub mujoco_version: String,
}

struct Evaluator {
    corruption: Spec,
    repairs: Vec<Repair>,
    run_seed: u64,
    task: String,
    cameras: Vec<String>,
    truth: Vec<CameraTruth>,
    stats: Vec<Vec<MethodStats>>,
}

impl Evaluator {
    fn observe(&mut self, obs: &Observation, tags: &MaterialTags) -> Result<()> {
        for clean in &obs.cameras {
            let Some(ci) = self.cameras.iter().position(|c| *c == clean.name) else { bail!("unexpected camera {}", clean.name) };
            let mut cor = clean.clone();
            let seed = view_seed(self.run_seed, &self.task, obs.episode, &clean.name, obs.step);
            corrupt_view(&mut cor, self.corruption.models_for(&clean.name), seed, tags)?;
            let t = &mut self.truth[ci];
            t.views += 1;
            t.pixels += clean.depth.len() as u64;
            for &z in &clean.depth {
                if z > 0.0 {
                    t.surface_pixels += 1;
                    t.depth_sum += z as f64;
                }
            }
            for m in &cor.masks {
                *t.mask_pixels.entry(m.name.clone()).or_insert(0) += m.pixels.iter().filter(|&&b| b).count() as u64;
            }
            let invalid: Vec<bool> = cor.depth.iter().map(|&z| z <= 0.0).collect();
            t.removed_pixels += invalid.iter().zip(&clean.depth).filter(|(&inv, &z)| inv && z > 0.0).count() as u64;
            let input = RepairInput { width: cor.width, height: cor.height, depth: &cor.depth, rgb: &cor.rgb, invalid: &invalid };
            for (mi, method) in self.repairs.iter().enumerate() {
                let (repaired, _, cpu) = timed(|| method.repair(&input));
                let s = &mut self.stats[mi][ci];
                s.cpu_seconds += cpu;
                s.views += 1;
                score_view(&clean.depth, &cor, &repaired, s);
            }
        }
        Ok(())
    }
}

/// Called with every observation an expert episode produces, and the scene's material tags.
pub type ObservationSink = Box<dyn FnMut(&Observation, &MaterialTags) -> Result<()> + Send>;

/// Hands every observation (with clean views rendered for it) to a sink.
struct Tap {
    tags: MaterialTags,
    sink: ObservationSink,
}

impl EpisodeObserver for Tap {
    fn wants_views(&self) -> bool {
        true
    }
    fn on_start(&mut self, sim: &scenes::Sim) -> Result<()> {
        self.tags = MaterialTags::from_model(&sim.model);
        Ok(())
    }
    fn on_observation(&mut self, obs: &Observation) -> Result<()> {
        (self.sink)(obs, &self.tags)
    }
}

/// Runs `episodes` expert episodes with every configured camera rendered as clean depth (the config's
/// depth_corruption is ignored) and hands each observation to `sink`. Returns the expert's successes.
pub fn for_each_expert_observation(spec: &'static TaskSpec, config: &RunConfig, episodes: u64, sink: ObservationSink) -> Result<u64> {
    let mut config = config.clone();
    config.depth_corruption = "none".into();
    let tap = Tap { tags: MaterialTags::default(), sink };
    let mut worker = Worker::with_observer(spec, policy::make_builtin("oracle").expect("oracle is built in"), &config, Some(Box::new(tap)))?;
    let mut successes = 0;
    for ep in 0..episodes {
        let rec = worker.run_episode(ep).with_context(|| format!("observation of episode {ep}"))?;
        successes += rec.success as u64;
    }
    Ok(successes)
}

pub struct DepthEvalRequest {
    pub spec: &'static TaskSpec,
    /// Cameras, image size and seed; its depth_corruption is ignored (the worker renders clean depth).
    pub config: RunConfig,
    pub corruption: Spec,
    pub repairs: Vec<Repair>,
    pub episodes: u64,
}

pub fn run_depth_eval(req: DepthEvalRequest) -> Result<DepthEvalReport> {
    let mut config = req.config.clone();
    config.segmentation |= req.corruption.needs_segmentation();
    let n_cam = config.cameras.len();
    let eval = Arc::new(Mutex::new(Evaluator {
        corruption: req.corruption.clone(),
        repairs: req.repairs.clone(),
        run_seed: config.seed,
        task: req.spec.name.to_string(),
        cameras: config.cameras.clone(),
        truth: vec![CameraTruth::default(); n_cam],
        stats: vec![vec![MethodStats::default(); n_cam]; req.repairs.len()],
    }));
    let shared = eval.clone();
    let successes = for_each_expert_observation(req.spec, &config, req.episodes, Box::new(move |obs, tags| shared.lock().unwrap().observe(obs, tags)))?;
    let e = Arc::try_unwrap(eval).map_err(|_| anyhow::anyhow!("evaluator still shared"))?.into_inner().unwrap();
    Ok(DepthEvalReport {
        task: req.spec.name.into(),
        seed: config.seed,
        episodes: req.episodes,
        expert_successes: successes,
        image_size: [config.render.width, config.render.height],
        corruption: req.corruption.text.clone(),
        corruption_expanded: req.corruption.canonical(),
        cameras: e.cameras,
        methods: req.repairs.iter().map(|r| r.name().to_string()).collect(),
        truth: e.truth,
        stats: e.stats,
        harness_version: config.harness_version.clone(),
        mujoco_version: config.mujoco_version.clone(),
    })
}

// ---------------------------------------------------------------------------------------------------------
// Tables

/// A cited row of the paper's Table 4: setting, MAE all, miss, obs (metres).
pub struct CitedRow {
    pub setting: String,
    pub mae: [f64; 3],
}

/// The paper's Table 4 rows and source line, from the embedded data file.
pub fn cited_rows() -> Result<(String, Vec<CitedRow>)> {
    let v: serde_json::Value = serde_json::from_str(DATA)?;
    let t = &v["table4_depth_repair"];
    let cols: Vec<&str> = t["columns"].as_array().map(|c| c.iter().filter_map(|x| x.as_str()).collect()).unwrap_or_default();
    let col = |name: &str| cols.iter().position(|c| *c == name).ok_or_else(|| anyhow::anyhow!("table4_depth_repair has no column {name}"));
    let (s, a, m, o) = (col("setting")?, col("mae_all")?, col("mae_miss")?, col("mae_obs")?);
    let rows = t["rows"].as_array().ok_or_else(|| anyhow::anyhow!("table4_depth_repair has no rows"))?;
    let num = |r: &serde_json::Value, i: usize| r[i].as_f64().ok_or_else(|| anyhow::anyhow!("table4_depth_repair: non-numeric cell"));
    let rows = rows.iter().map(|r| Ok(CitedRow { setting: r[s].as_str().unwrap_or_default().to_string(), mae: [num(r, a)?, num(r, m)?, num(r, o)?] })).collect::<Result<Vec<_>>>()?;
    Ok((t["source"].as_str().unwrap_or("MV-Actor paper, Table 4").to_string(), rows))
}

const HEADER: [&str; 12] = ["Method", "Camera", "MAE all (m)", "MAE miss (m)", "MAE obs (m)", "RMSE all (m)", "AbsRel all", "≤5 mm (%)", "≤10 mm (%)", "≤20 mm (%)", "Δobs (m)", "CPU ms/view"];

impl DepthEvalReport {
    /// Pooled statistics of one method over every camera.
    pub fn pooled(&self, method: usize) -> MethodStats {
        let mut p = MethodStats::default();
        for s in &self.stats[method] {
            p.merge(s);
        }
        p
    }

    pub fn pooled_truth(&self) -> CameraTruth {
        let mut t = CameraTruth::default();
        for c in &self.truth {
            t.merge(c);
        }
        t
    }

    /// (method, camera label, stats) in table order: each method pooled, then per camera.
    fn measured_rows(&self) -> Vec<(String, String, MethodStats)> {
        let mut rows = Vec::new();
        for (mi, m) in self.methods.iter().enumerate() {
            rows.push((m.clone(), "pooled".to_string(), self.pooled(mi)));
            for (ci, c) in self.cameras.iter().enumerate() {
                rows.push((m.clone(), c.clone(), self.stats[mi][ci].clone()));
            }
        }
        rows
    }

    fn cells(s: &MethodStats, dash: &str) -> Vec<String> {
        let f = |x: Option<f64>, p: usize| x.map(|v| format!("{v:.p$}")).unwrap_or_else(|| dash.to_string());
        let (all, miss, obs) = (&s.regions[ALL], &s.regions[MISS], &s.regions[OBS]);
        vec![
            f(all.mae(), 3),
            f(miss.mae(), 3),
            f(obs.mae(), 3),
            f(all.rmse(), 3),
            f(all.absrel(), 3),
            f(all.within_pct(0), 1),
            f(all.within_pct(1), 1),
            f(all.within_pct(2), 1),
            f(s.obs_change(), 4),
            f(s.ms_per_view(), 2),
        ]
    }

    fn caption(&self) -> Vec<String> {
        let t = self.pooled_truth();
        let mut lines = vec![format!(
            "Depth repair on {}: {} expert episodes ({} succeeded), {} views of {}×{} px from {}, seed {}; corruption \"{}\" = {}.",
            self.task,
            self.episodes,
            self.expert_successes,
            t.views,
            self.image_size[0],
            self.image_size[1],
            self.cameras.join(", "),
            self.seed,
            self.corruption,
            self.corruption_expanded
        )];
        let per_cam: Vec<String> = self.cameras.iter().zip(&self.truth).map(|(c, t)| format!("{c} {:.3}", t.mean_depth())).collect();
        lines.push(format!("Mean true depth (m): pooled {:.3}; {}.", t.mean_depth(), per_cam.join(", ")));
        let masks: Vec<String> = t.mask_pixels.iter().map(|(k, v)| format!("{k} {:.1}%", t.share(*v))).collect();
        lines.push(format!("Mask coverage (share of all pixels): {}; removed in all {:.1}%.", if masks.is_empty() { "none".into() } else { masks.join(", ") }, t.share(t.removed_pixels)));
        lines.push("Regions over pixels with a true surface: all; miss = inside the block mask; obs = valid in the corrupted input. RMSE, AbsRel and ≤k mm are over all. Δobs = mean change to obs pixels. Cited rows: MV-Actor Table 4 (its own scenes and masks; MAE only).".into());
        lines
    }

    fn render(&self, f: Format) -> Result<String> {
        let (source, cited) = cited_rows()?;
        let mut out = String::new();
        let header: Vec<String> = HEADER.iter().map(|h| f.escape(h)).collect();
        match f {
            Format::Markdown => {
                for l in self.caption() {
                    out.push_str(&format!("{}\n", f.escape(&l)));
                }
                out.push('\n');
                out.push_str(&f.line(&header));
                out.push_str(&format!("|:---|:---|{}\n", "---:|".repeat(HEADER.len() - 2)));
            }
            Format::Latex => {
                out.push_str("% Generated by `harness depth-eval`; requires \\usepackage{booktabs}.\n");
                out.push_str(&format!("\\begin{{tabular}}{{@{{}}ll{}@{{}}}}\n\\toprule\n", "r".repeat(HEADER.len() - 2)));
                out.push_str(&f.line(&header));
                out.push_str("\\midrule\n");
            }
        }
        let mut prev = String::new();
        for (m, c, s) in self.measured_rows() {
            if f == Format::Latex && !prev.is_empty() && prev != m {
                out.push_str("\\midrule\n");
            }
            let mut cells = vec![f.escape(if prev == m { "" } else { &m }), f.escape(&c)];
            prev = m;
            cells.extend(Self::cells(&s, f.dash()));
            out.push_str(&f.line(&cells));
        }
        if f == Format::Latex {
            out.push_str("\\midrule\n");
        }
        for r in &cited {
            let mut cells = vec![f.escape(&format!("{} (MV-Actor, cited)", r.setting)), f.dash().to_string()];
            cells.extend(r.mae.iter().map(|v| format!("{v:.3}")));
            cells.extend((0..HEADER.len() - 5).map(|_| f.dash().to_string()));
            out.push_str(&f.line(&cells));
        }
        match f {
            Format::Markdown => out.push_str(&format!("\nCited rows: {}.\n", f.escape(&source))),
            Format::Latex => {
                out.push_str("\\bottomrule\n\\end{tabular}\n");
                for l in self.caption() {
                    out.push_str(&format!("\n\\par\\smallskip\\noindent{{\\footnotesize {}}}\n", f.escape(&l)));
                }
                out.push_str(&format!("\n\\par\\noindent{{\\footnotesize Cited rows: {}.}}\n", f.escape(&source)));
            }
        }
        Ok(out)
    }

    pub fn to_markdown(&self) -> Result<String> {
        self.render(Format::Markdown)
    }

    pub fn to_latex(&self) -> Result<String> {
        self.render(Format::Latex)
    }

    /// One line per (method, camera, region), every metric; then the cited rows (region all/miss/obs MAE).
    pub fn to_csv(&self) -> Result<String> {
        let (source, cited) = cited_rows()?;
        let mut out = String::from("method,camera,region,pixels,mae_m,rmse_m,absrel,within_5mm_pct,within_10mm_pct,within_20mm_pct,obs_change_m,ms_per_view,source\n");
        let opt = |x: Option<f64>| x.map(|v| format!("{v:.6}")).unwrap_or_default();
        for (m, c, s) in self.measured_rows() {
            for (ri, r) in REGIONS.iter().enumerate() {
                let g = &s.regions[ri];
                let fields =
                    [m.clone(), c.clone(), r.to_string(), g.pixels.to_string(), opt(g.mae()), opt(g.rmse()), opt(g.absrel()), opt(g.within_pct(0)), opt(g.within_pct(1)), opt(g.within_pct(2)), opt(s.obs_change()), opt(s.ms_per_view()), "measured".into()];
                out.push_str(&fields.iter().map(|x| csv_field(x)).collect::<Vec<_>>().join(","));
                out.push('\n');
            }
        }
        for r in &cited {
            for (ri, region) in ["all", "miss", "obs"].iter().enumerate() {
                let fields = [r.setting.clone(), String::new(), region.to_string(), String::new(), format!("{:.3}", r.mae[ri]), String::new(), String::new(), String::new(), String::new(), String::new(), String::new(), String::new(), source.clone()];
                out.push_str(&fields.iter().map(|x| csv_field(x)).collect::<Vec<_>>().join(","));
                out.push('\n');
            }
        }
        Ok(out)
    }
}
