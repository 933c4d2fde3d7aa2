//! handover_item_easy: the one cuboid on the table is the item; as `handover` (its pose along the episode).
//!
//! Priors: the table's height (`handover`).

use super::handover::HandoverItems;
use crate::perception::view::Seen;
use crate::perception::Estimator;
use anyhow::Result;
use scenes::{ModelInfo, ObjKind};
use tasks::expert::Unknown;
use tasks::handover_item_easy::Inputs;

pub struct Cuboid(HandoverItems);

impl Cuboid {
    pub fn new(m: &ModelInfo) -> Result<Cuboid> {
        Ok(Cuboid(HandoverItems::new(
            m,
            vec![m.id(ObjKind::Geom, "item")?],
            |_, _| Ok(0),
        )?))
    }
}

impl Estimator for Cuboid {
    type Inputs = Inputs;
    fn reset(&mut self) {
        self.0.reset()
    }
    fn estimate(&mut self, seen: &Seen<'_>, step: u32) -> Result<Inputs, Unknown> {
        self.0.estimate(seen, step)
    }
}
