//! The depth-corruption stage: between rendering and the policy, each camera's clean depth is degraded by
//! the models of a spec (`spec`: language and presets; `masks`: MV-Actor's removal masks; `sensor`: the
//! realistic models), deterministically from a seed derived from (run seed, task, episode, camera, keypose
//! step). Every model gets its own stream derived from that seed and its name, so adding a model to a spec
//! does not change the draws of the others. Invalid depth is 0, the point cloud is NaN there, and the view
//! carries one mask per model (see `contract::DepthMask`) so errors can be scored by region.
//!
//! Material tagging lives in the MJCF: a geom whose material name starts with `reflective` (e.g.
//! `reflective_metal`) or `transparent` (e.g. `transparent_glass`) is reflective or transparent for the
//! `material` model; the model finds its pixels through segmentation.

pub mod bench;
pub mod masks;
pub mod sensor;
pub mod spec;

pub use spec::{BlockShape, Model, Spec, PRESETS, SENSORS};

use anyhow::{bail, Result};
use crate::seed::{derive, Part};
use contract::{CameraObservation, DepthMask};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use scenes::{ModelInfo, ObjKind};

/// Material classes the `material` model knows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Surface {
    Reflective,
    Transparent,
}

/// The surface class of every geom, from its material's name.
#[derive(Clone, Debug, Default)]
pub struct MaterialTags {
    per_geom: Vec<Option<Surface>>,
}

impl MaterialTags {
    pub fn from_model(model: &ModelInfo) -> MaterialTags {
        let names = model.names(ObjKind::Material);
        let per_geom = model
            .geom_matid
            .iter()
            .map(|m| {
                let name = m.and_then(|i| names.get(i)).map(String::as_str).unwrap_or("");
                if name.starts_with("reflective") {
                    Some(Surface::Reflective)
                } else if name.starts_with("transparent") {
                    Some(Surface::Transparent)
                } else {
                    None
                }
            })
            .collect();
        MaterialTags { per_geom }
    }

    /// The class of a segmentation id (−1 = background: none).
    pub fn surface(&self, geom: i32) -> Option<Surface> {
        usize::try_from(geom).ok().and_then(|g| self.per_geom.get(g).copied().flatten())
    }

    /// Geom ids tagged with `s`.
    pub fn geoms(&self, s: Surface) -> Vec<usize> {
        self.per_geom.iter().enumerate().filter(|(_, t)| **t == Some(s)).map(|(i, _)| i).collect()
    }
}

/// The seed of one view's corruption.
pub fn view_seed(run_seed: u64, task: &str, episode: u64, camera: &str, step: u32) -> u64 {
    derive(run_seed, &[Part::Str("depth-corruption"), Part::Str(task), Part::U64(episode), Part::Str(camera), Part::U64(step as u64)])
}

/// Applies `models` to one view in place (the clean depth is the view's depth on entry), records the masks
/// and recomputes the point cloud. Afterwards every depth is finite and ≥ 0.
pub fn corrupt_view(view: &mut CameraObservation, models: &[Model], seed: u64, tags: &MaterialTags) -> Result<()> {
    corrupt_depth(view, models, seed, tags)?;
    view.compute_point_cloud();
    Ok(())
}

/// `corrupt_view` without the point cloud, for callers that back-project once afterwards.
fn corrupt_depth(view: &mut CameraObservation, models: &[Model], seed: u64, tags: &MaterialTags) -> Result<()> {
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
        masks.push(DepthMask { name: name.into(), pixels: m });
    };
    for model in models {
        let mut rng = ChaCha8Rng::seed_from_u64(derive(seed, &[Part::Str(model.name())]));
        match *model {
            Model::Range { min, max } => remove(&mut depth, &mut out_masks, "range", sensor::range(&clean, min, max)),
            Model::Material { reflective, transparent } => {
                if view.segmentation.len() != n {
                    bail!("the material model needs segmentation of camera {}", view.name);
                }
                let m = sensor::material(&view.segmentation, tags, reflective, transparent, &mut rng);
                remove(&mut depth, &mut out_masks, "material", m);
            }
            Model::Shadow { baseline, focal } => remove(&mut depth, &mut out_masks, "shadow", sensor::shadow(&clean, w, focal.unwrap_or(fx), baseline)),
            Model::Edge { threshold, relative, width, drop, fly } => {
                let (dropped, flying) = sensor::edges(&clean, &mut depth, w, threshold, relative, width, drop, fly, &mut rng);
                remove(&mut depth, &mut out_masks, "edge", dropped);
                if fly > 0.0 {
                    out_masks.push(DepthMask { name: "flying".into(), pixels: flying });
                }
            }
            Model::Axial { subpixel, baseline, focal } => sensor::axial(&mut depth, subpixel, focal.unwrap_or(fx), baseline, &mut rng),
            Model::Quant { step, baseline, focal } => sensor::quantize(&mut depth, step, focal.unwrap_or(fx), baseline),
            Model::Holes { rate } => remove(&mut depth, &mut out_masks, "hole", masks::holes(n, rate, &mut rng)),
            Model::Blocks { count, size, shape } => {
                let blocks = masks::draw_blocks(w, h, count, size, shape, &mut rng);
                remove(&mut depth, &mut out_masks, "block", masks::rasterize(w, h, &blocks));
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
            None => out_masks.push(DepthMask { name: "range".into(), pixels: bad.clone() }),
        }
        depth.iter_mut().zip(&bad).filter(|(_, &b)| b).for_each(|(z, _)| *z = 0.0);
    }
    view.depth = depth;
    view.masks = out_masks;
    Ok(())
}

/// Which keypose step of which episode a set of views belongs to (with the camera, what seeds a view).
pub struct StepKey<'a> {
    pub run_seed: u64,
    pub task: &'a str,
    pub episode: u64,
    pub step: u32,
}

/// The corruption stage of one worker: the parsed spec and the scene's material tags.
#[derive(Clone, Debug)]
pub struct DepthStage {
    pub spec: Spec,
    pub tags: MaterialTags,
}

impl DepthStage {
    pub fn new(spec: Spec, model: &ModelInfo) -> DepthStage {
        DepthStage { spec, tags: MaterialTags::from_model(model) }
    }

    pub fn needs_segmentation(&self) -> bool {
        self.spec.needs_segmentation()
    }

    /// Corrupts the depth of every view of one keypose step; the caller back-projects afterwards
    /// (`observe::observe_cameras`).
    pub fn apply(&self, views: &mut [CameraObservation], at: &StepKey<'_>) -> Result<()> {
        for v in views.iter_mut() {
            let seed = view_seed(at.run_seed, at.task, at.episode, &v.name, at.step);
            corrupt_depth(v, self.spec.models_for(&v.name), seed, &self.tags)?;
        }
        Ok(())
    }
}

/// Parses a `--depth-corruption` spec for the given cameras and image size, with the spec in the error.
pub fn parse_for_run(text: &str, cameras: &[String], width: usize, height: usize) -> Result<Spec> {
    let run = || -> Result<Spec> {
        let spec = Spec::parse(text, crate::observe::ALL_CAMERAS)?;
        for c in cameras {
            if !crate::observe::ALL_CAMERAS.contains(&c.as_str()) {
                bail!("unknown camera `{c}`");
            }
        }
        spec.check_image(width, height)?;
        Ok(spec)
    };
    run().map_err(|e| e.context(format!("bad --depth-corruption `{text}`")))
}
