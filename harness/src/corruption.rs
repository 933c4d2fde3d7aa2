//! The depth-corruption stage of a run, wired to the simulator and the run's seeds; the stage itself (spec,
//! models, masks) is the `depth` crate. The harness owns the seeds: a view's corruption seed is derived from
//! (run seed, task, episode, camera, keypose step), and each model's stream from that and the model's name.

use crate::seed::{derive, Part};
use anyhow::Result;
use depth::{DepthStage, MaterialTags, Spec};
use records::{RunConfig, ALL_CAMERAS};
use scenes::{ModelInfo, ObjKind};

/// The scene's material tags, from each geom's material name.
pub fn material_tags(model: &ModelInfo) -> MaterialTags {
    let names = model.names(ObjKind::Material);
    MaterialTags::from_geom_materials(
        model
            .geom_matid
            .iter()
            .map(|m| m.and_then(|i| names.get(i)).map(String::as_str)),
    )
}

/// Parses a `--depth-corruption` spec for the given cameras and image size, with the spec in the error.
pub fn parse_for_run(text: &str, cameras: &[String], width: usize, height: usize) -> Result<Spec> {
    depth::parse_for_run(text, ALL_CAMERAS, cameras, width, height)
}

/// The stage a worker applies: the run's spec and the scene's material tags.
pub fn stage_for_run(config: &RunConfig, model: &ModelInfo) -> Result<DepthStage> {
    Ok(DepthStage::new(
        parse_for_run(
            &config.depth_corruption,
            &config.cameras,
            config.render.width,
            config.render.height,
        )?,
        material_tags(model),
    ))
}

/// The `--depth-repair` method of a run, with the valid names in the error.
pub fn repair_for_run(name: &str) -> Result<policy::repair::Repair> {
    policy::repair::parse(name).map_err(|e| anyhow::anyhow!("bad --depth-repair: {e}"))
}

/// What a run's table row says about the depth its policy saw (None for clean, unrepaired depth):
/// "RGB-D corrupted depth (paper)", "RGB-D repaired depth (rgb) of corrupted depth (paper)", or for a repair
/// of clean depth "RGB-D repaired depth (rgb) of clean depth".
pub fn depth_label(corruption: &str, repair: &str) -> Option<String> {
    let corrupted = corruption.trim() != "none";
    match (corrupted, repair.trim()) {
        (false, "none") => None,
        (true, "none") => Some(format!("RGB-D corrupted depth ({corruption})")),
        (true, r) => Some(format!(
            "RGB-D repaired depth ({r}) of corrupted depth ({corruption})"
        )),
        (false, r) => Some(format!("RGB-D repaired depth ({r}) of clean depth")),
    }
}

/// The seed of one view's corruption.
pub fn view_seed(run_seed: u64, task: &str, episode: u64, camera: &str, step: u32) -> u64 {
    derive(
        run_seed,
        &[
            Part::Str("depth-corruption"),
            Part::Str(task),
            Part::U64(episode),
            Part::Str(camera),
            Part::U64(step as u64),
        ],
    )
}

/// The seed of one model's stream within a view.
pub fn model_seed(view_seed: u64, model: &str) -> u64 {
    derive(view_seed, &[Part::Str(model)])
}

/// Which keypose step of which episode a set of views belongs to (with the camera, what seeds a view).
#[derive(Clone, Copy, Debug)]
pub struct StepKey<'a> {
    pub run_seed: u64,
    pub task: &'a str,
    pub episode: u64,
    pub step: u32,
}

impl StepKey<'_> {
    /// The seed of `model`'s stream on `camera`'s view at this step (the `depth::Seeds` of the step).
    pub fn seed(&self, camera: &str, model: &str) -> u64 {
        model_seed(
            view_seed(self.run_seed, self.task, self.episode, camera, self.step),
            model,
        )
    }
}
