//! handover_item: five cubes alike but for their colours; the item is the cube of the colour the
//! instruction names. At the episode's start the five cubes seen in one view (the first that shows all
//! five: their median colours, `Seen::median_rgb_in`) are given the task's five colours in the way a common
//! lighting explains best (`match_colours`), and the named colour's cube is the item; the pixels' geom ids
//! only group each cube's pixels (a detector's instances), never say which cube is which. Then as
//! `handover` (the item along the episode, the others at keyposes 0 and 1).
//!
//! Priors: the five colour names and their RGB (`tasks::handover_item::COLORS`: what the instruction's
//! colour word means, the task's vocabulary); that the five cubes wear the five colours once each (the
//! task's layout: RLBench colours them so), which makes the colours an assignment rather than five
//! nearest-colour guesses; the table's height (`handover`).

use super::handover::HandoverItems;
use crate::perception::colour::match_colours;
use crate::perception::view::Seen;
use crate::perception::Estimator;
use anyhow::Result;
use nalgebra::Vector3;
use scenes::{ModelInfo, ObjKind};
use tasks::expert::Unknown;
use tasks::handover_item::{Inputs, COLORS};

pub struct Cubes(HandoverItems);

impl Cubes {
    pub fn new(m: &ModelInfo) -> Result<Cubes> {
        let geoms = (0..COLORS.len())
            .map(|i| m.id(ObjKind::Geom, &format!("item{i}")))
            .collect::<Result<Vec<_>>>()?;
        Ok(Cubes(HandoverItems::new(m, geoms, named_cube)?))
    }
}

/// Which of the cubes `geoms` wears the colour the instruction names, from their colours seen.
fn named_cube(seen: &Seen<'_>, geoms: &[usize]) -> Result<usize, Unknown> {
    let named = COLORS
        .iter()
        .position(|(n, _)| {
            seen.instruction
                .split(|c: char| !c.is_alphanumeric())
                .any(|w| w == *n)
        })
        .ok_or_else(|| {
            Unknown::of(format!(
                "the colour (the instruction `{}` names none)",
                seen.instruction
            ))
        })?;
    let rgb = seen
        .views
        .iter()
        .find_map(|v| {
            geoms
                .iter()
                .map(|&g| seen.median_rgb_in(&v.name, &[g]))
                .collect::<Option<Vec<_>>>()
        })
        .ok_or_else(|| Unknown::of("the cubes' colours (no view shows all five)"))?;
    let expected: Vec<Vector3<f64>> = COLORS
        .iter()
        .map(|(_, c)| Vector3::new(c[0] as f64, c[1] as f64, c[2] as f64))
        .collect();
    let which = match_colours(&rgb, &expected).expect("five cubes, five colours");
    Ok(which[named])
}

impl Estimator for Cubes {
    type Inputs = Inputs;
    fn reset(&mut self) {
        self.0.reset()
    }
    fn estimate(&mut self, seen: &Seen<'_>, step: u32) -> Result<Inputs, Unknown> {
        self.0.estimate(seen, step)
    }
}
