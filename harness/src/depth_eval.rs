//! `harness depth-eval`: how well each depth-repair method restores corrupted depth, in the layout of the
//! MV-Actor paper's Table 4, with the paper's cited rows beside (the scoring and the report are
//! `depth::score`; regions and metrics are documented there).
//!
//! Observations come from expert (oracle) episodes with every camera rendered for an observer
//! (`EpisodeObserver`): it sees each clean view, corrupts it exactly as `harness run --depth-corruption`
//! would (same seed for the same run seed, task, episode, camera and step), repairs it with each method and
//! scores the result against the clean render.

use crate::corruption::{material_tags, StepKey};
use crate::episode::{EpisodeObserver, Worker};
use anyhow::{Context, Result};
use contract::Observation;
use depth::repair::Repair;
use depth::score::{cited_rows, DepthEvalReport, Markup, Scorer};
use depth::{MaterialTags, Spec};
use records::RunConfig;
use std::path::Path;
use std::sync::{Arc, Mutex};
use tables::{csv_field, Format, DATA};
use tasks::TaskSpec;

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
        self.tags = material_tags(&sim.model);
        Ok(())
    }
    fn on_observation(&mut self, obs: &Observation) -> Result<()> {
        (self.sink)(obs, &self.tags)
    }
}

/// Runs `episodes` expert episodes with every configured camera rendered as clean depth (the config's
/// depth_corruption is ignored) and hands each observation to `sink`. Returns the expert's successes.
pub fn for_each_expert_observation(
    spec: &'static TaskSpec,
    config: &RunConfig,
    episodes: u64,
    sink: ObservationSink,
) -> Result<u64> {
    let mut config = config.clone();
    config.depth_corruption = "none".into();
    let tap = Tap {
        tags: MaterialTags::default(),
        sink,
    };
    let mut worker = Worker::with_observer(
        spec,
        policy::make_builtin("oracle").expect("oracle is built in"),
        &config,
        Some(Box::new(tap)),
    )?;
    let mut successes = 0;
    for ep in 0..episodes {
        let rec = worker
            .run_episode(ep)
            .with_context(|| format!("observation of episode {ep}"))?;
        successes += rec.success as u64;
    }
    Ok(successes)
}

pub struct DepthEvalRequest {
    /// The tasks whose expert episodes are scored, pooled into one report (`all`: the 13).
    pub specs: Vec<&'static TaskSpec>,
    /// Cameras, image size and seed; its depth_corruption is ignored (the worker renders clean depth).
    pub config: RunConfig,
    pub corruption: Spec,
    pub repairs: Vec<Repair>,
    /// Episodes per task.
    pub episodes: u64,
}

pub fn run_depth_eval(req: DepthEvalRequest) -> Result<DepthEvalReport> {
    let mut config = req.config.clone();
    config.segmentation |= req.corruption.needs_segmentation();
    let scorer = Arc::new(Mutex::new(Scorer::new(
        req.corruption.clone(),
        req.repairs.clone(),
        config.cameras.clone(),
    )));
    let run_seed = config.seed;
    let mut successes = 0;
    for spec in &req.specs {
        let (shared, task) = (scorer.clone(), spec.name);
        config.task = task.to_string();
        successes += for_each_expert_observation(
            spec,
            &config,
            req.episodes,
            Box::new(move |obs, tags| {
                let at = StepKey {
                    run_seed,
                    task,
                    episode: obs.episode,
                    step: obs.step,
                };
                let mut scorer = shared.lock().unwrap();
                obs.cameras.iter().try_for_each(|clean| {
                    scorer.add_view(clean, &|camera, model| at.seed(camera, model), tags)
                })
            }),
        )
        .with_context(|| format!("depth-eval of {task}"))?;
    }
    let e = Arc::try_unwrap(scorer)
        .map_err(|_| anyhow::anyhow!("scorer still shared"))?
        .into_inner()
        .unwrap();
    let task = match &req.specs[..] {
        [one] => one.name.to_string(),
        many if many.len() == tasks::REGISTRY.len() => "all".to_string(),
        many => many.iter().map(|s| s.name).collect::<Vec<_>>().join(","),
    };
    Ok(DepthEvalReport {
        task,
        seed: config.seed,
        episodes: req.episodes * req.specs.len() as u64,
        expert_successes: successes,
        image_size: [config.render.width, config.render.height],
        corruption: req.corruption.text.clone(),
        corruption_expanded: req.corruption.canonical(),
        cameras: e.cameras().to_vec(),
        methods: e.method_names(),
        truth: e.truth,
        stats: e.stats,
        harness_version: config.harness_version.clone(),
        mujoco_version: config.mujoco_version.clone(),
    })
}

/// The tables crate's markup, so that the depth-eval tables escape as the success-rate table does.
struct TableMarkup(Format);

impl Markup for TableMarkup {
    fn is_latex(&self) -> bool {
        self.0 == Format::Latex
    }
    fn escape(&self, s: &str) -> String {
        self.0.escape(s)
    }
    fn line(&self, cells: &[String]) -> String {
        self.0.line(cells)
    }
    fn dash(&self) -> &'static str {
        self.0.dash()
    }
}

/// Writes depth_eval.{md,tex,csv,json} into `out` (the tables with the cited rows of the embedded data
/// file) and returns the Markdown.
pub fn write_report(rep: &DepthEvalReport, out: &Path) -> Result<String> {
    let cited = cited_rows(DATA)?;
    let md = rep.render(&TableMarkup(Format::Markdown), &cited);
    std::fs::write(out.join("depth_eval.md"), &md)?;
    std::fs::write(
        out.join("depth_eval.tex"),
        rep.render(&TableMarkup(Format::Latex), &cited),
    )?;
    std::fs::write(out.join("depth_eval.csv"), rep.to_csv(&cited, csv_field))?;
    std::fs::write(out.join("depth_eval.json"), serde_json::to_string_pretty(rep)?)?;
    Ok(md)
}
