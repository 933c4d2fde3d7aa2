//! The depth-corruption stage: between rendering and the policy, each camera's clean depth is degraded by
//! the models of a spec (`spec`: language and presets; `masks`: MV-Actor's removal masks; `sensor`: the
//! realistic models), deterministically from seeds the caller derives. Every model of a view draws from its
//! own stream, seeded by the caller's `seeds(camera, model name)`, so adding a model to a spec does not
//! change the draws of the others. Invalid depth is 0, the point cloud is NaN there, and the view carries
//! one mask per model (see `contract::DepthMask`) so errors can be scored by region.
//!
//! The harness derives the seeds from (run seed, task, episode, camera, keypose step, model name) with its
//! own seed derivation (`harness::corruption::StepKey`); this crate never makes up a seed.
//!
//! Material tagging lives in the scene: a geom whose material name starts with `reflective` (e.g.
//! `reflective_metal`) or `transparent` (e.g. `transparent_glass`) is reflective or transparent for the
//! `material` model (`MaterialTags::from_geom_materials`); the model finds its pixels through segmentation.

pub mod masks;
pub mod material;
pub mod sensor;
pub mod spec;

pub use material::{MaterialTags, Surface};
pub use spec::{level_spec, BlockShape, Model, Spec, LADDERS, PRESETS, SENSORS};

use anyhow::{bail, Result};
use contract::{CameraObservation, DepthMask};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The seed of each model's random stream: `seeds(camera, model)` with the camera's name and the model's
/// name (`Model::name`). Callers derive it from whatever identifies the view (run, episode, step, ...).
pub type Seeds<'a> = dyn Fn(&str, &str) -> u64 + 'a;

/// Applies `models` to one view in place (the clean depth is the view's depth on entry), records the masks
/// and recomputes the point cloud. Afterwards every depth is finite and ≥ 0.
pub fn corrupt_view(
    view: &mut CameraObservation,
    models: &[Model],
    seeds: &Seeds<'_>,
    tags: &MaterialTags,
) -> Result<()> {
    corrupt_depth(view, models, seeds, tags)?;
    view.compute_point_cloud();
    Ok(())
}

/// `corrupt_view` without the point cloud, for callers that back-project once afterwards.
fn corrupt_depth(
    view: &mut CameraObservation,
    models: &[Model],
    seeds: &Seeds<'_>,
    tags: &MaterialTags,
) -> Result<()> {
    if models.is_empty() {
        return Ok(());
    }
    let (w, h) = (view.width, view.height);
    let n = w * h;
    let clean = std::mem::take(&mut view.depth);
    let fx = view.intrinsics[0][0] as f32;
    let mut depth = clean.clone();
    let mut out_masks: Vec<DepthMask> = Vec::new();
    let remove = |depth: &mut Vec<f32>, masks: &mut Vec<DepthMask>, name: &str, m: Vec<bool>| {
        for (z, &r) in depth.iter_mut().zip(&m) {
            if r {
                *z = 0.0;
            }
        }
        masks.push(DepthMask {
            name: name.into(),
            pixels: m,
        });
    };
    for model in models {
        let mut rng = ChaCha8Rng::seed_from_u64(seeds(&view.name, model.name()));
        match *model {
            Model::Range { min, max } => remove(
                &mut depth,
                &mut out_masks,
                "range",
                sensor::range(&clean, min, max),
            ),
            Model::Material {
                reflective,
                transparent,
            } => {
                if view.segmentation.len() != n {
                    bail!("the material model needs segmentation of camera {}", view.name);
                }
                let m = sensor::material(&view.segmentation, tags, reflective, transparent, &mut rng);
                remove(&mut depth, &mut out_masks, "material", m);
            }
            Model::Shadow { baseline, focal } => remove(
                &mut depth,
                &mut out_masks,
                "shadow",
                sensor::shadow(&clean, w, focal.unwrap_or(fx), baseline),
            ),
            Model::Edge {
                threshold,
                relative,
                width,
                drop,
                fly,
            } => {
                let (dropped, flying) = sensor::edges(
                    &clean, &mut depth, w, threshold, relative, width, drop, fly, &mut rng,
                );
                remove(&mut depth, &mut out_masks, "edge", dropped);
                if fly > 0.0 {
                    out_masks.push(DepthMask {
                        name: "flying".into(),
                        pixels: flying,
                    });
                }
            }
            Model::Axial {
                subpixel,
                baseline,
                focal,
            } => sensor::axial(&mut depth, subpixel, focal.unwrap_or(fx), baseline, &mut rng),
            Model::Quant {
                step,
                baseline,
                focal,
            } => sensor::quantize(&mut depth, step, focal.unwrap_or(fx), baseline),
            Model::Holes { rate } => remove(
                &mut depth,
                &mut out_masks,
                "hole",
                masks::holes(n, rate, &mut rng),
            ),
            Model::Blocks { count, size, shape } => {
                let blocks = masks::draw_blocks(w, h, count, size, shape, &mut rng);
                remove(
                    &mut depth,
                    &mut out_masks,
                    "block",
                    masks::rasterize(w, h, &blocks),
                );
            }
        }
    }
    // Noise or quantization far beyond the working range could leave a value no sensor reports; such a pixel
    // is out of range, so it joins (or forms) the range mask.
    // Finite and ≥ +0 ⇔ the bit pattern is below +∞'s (negatives have the sign bit; NaN and ∞ lie above), a
    // form the compiler vectorizes.
    if depth.iter().map(|z| z.to_bits()).max().unwrap_or(0) >= f32::INFINITY.to_bits() {
        let bad: Vec<bool> = depth.iter().map(|z| !(z.is_finite() && *z >= 0.0)).collect();
        match out_masks.iter_mut().find(|m| m.name == "range") {
            Some(m) => m.pixels.iter_mut().zip(&bad).for_each(|(p, &b)| *p |= b),
            None => out_masks.push(DepthMask {
                name: "range".into(),
                pixels: bad.clone(),
            }),
        }
        depth
            .iter_mut()
            .zip(&bad)
            .filter(|(_, &b)| b)
            .for_each(|(z, _)| *z = 0.0);
    }
    view.depth = depth;
    view.masks = out_masks;
    Ok(())
}

/// The corruption stage of one worker: the parsed spec and the scene's material tags.
#[derive(Clone, Debug)]
pub struct DepthStage {
    pub spec: Spec,
    pub tags: MaterialTags,
}

impl DepthStage {
    pub fn new(spec: Spec, tags: MaterialTags) -> DepthStage {
        DepthStage { spec, tags }
    }

    pub fn needs_segmentation(&self) -> bool {
        self.spec.needs_segmentation()
    }

    /// Corrupts the depth of every view of one keypose step, each with its camera's models; the caller
    /// back-projects afterwards.
    pub fn apply(&self, views: &mut [CameraObservation], seeds: &Seeds<'_>) -> Result<()> {
        for v in views.iter_mut() {
            corrupt_depth(v, self.spec.models_for(&v.name), seeds, &self.tags)?;
        }
        Ok(())
    }
}

/// Parses a `--depth-corruption` spec for a run: camera patterns may name any of `valid_cameras`, the run's
/// `cameras` must be among them, and blocks must fit a `width`×`height` image. The error quotes the spec.
pub fn parse_for_run(
    text: &str,
    valid_cameras: &[&str],
    cameras: &[String],
    width: usize,
    height: usize,
) -> Result<Spec> {
    let run = || -> Result<Spec> {
        let spec = Spec::parse(text, valid_cameras)?;
        for c in cameras {
            if !valid_cameras.contains(&c.as_str()) {
                bail!("unknown camera `{c}`");
            }
        }
        spec.check_image(width, height)?;
        Ok(spec)
    };
    run().map_err(|e| e.context(format!("bad --depth-corruption `{text}`")))
}
