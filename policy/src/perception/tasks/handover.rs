//! What the two handover tasks' estimators share (`handover_item`, `handover_item_easy`): the items on the
//! table, which of them is the item to hand over (told apart once, at the episode's start, by the task's
//! own rule: `Identify`), and the item's pose along the episode.
//!
//! Resting items (keyposes 0 and 1, before the left closes): the model box fitted upright from four
//! starting yaws over its quarter-turn symmetry; an other item that the descending hand hides at keypose 1
//! is where it was seen at keypose 0 (nothing has touched it yet). The item once the left has closed on it:
//! the full pose, fitted from the last estimate carried along by the left hand's motion since (a held item
//! moves with the hand); when the fingers hide it, that carried estimate stands. The expert reads the
//! others only at keyposes 0 and 1 and the item last when the right takes it (the left still closed), so
//! the others are unknown from keypose 2 on and the item once the left has let go.
//!
//! Priors: the table's height (the scene's fixed layout), as the resting items' starting height for their
//! fits only (the fit frees it).

use crate::perception::fit::{fit_best, fit_shape, upright_inits, Dof};
use crate::perception::shapes::Shape;
use crate::perception::view::{require_points, Seen};
use anyhow::Result;
use nalgebra::Isometry3;
use scenes::ModelInfo;
use tasks::expert::{Estimate, Unknown};
use tasks::geometry::TABLE_TOP;
use tasks::handover::Inputs;

/// Fewer of an item's points than this and it counts as unseen (resting; a held item follows the left's
/// hand when the fingers hide it).
const MIN_POINTS: usize = 20;

/// Which of the items seen (their geoms, in the model's order) is the one to hand over, from what a
/// camera policy sees at the episode's start (the views and the instruction).
pub type Identify = fn(&Seen<'_>, &[usize]) -> Result<usize, Unknown>;

pub struct HandoverItems {
    /// The geoms of the items on the table (all alike), in the model's order.
    geoms: Vec<usize>,
    identify: Identify,
    /// The items' shape (from the MJCF) and their origin's height when resting.
    item_shape: Shape,
    rest_z: f64,
    /// The geoms taken for the item and for the others at the start.
    ids: Option<(usize, Vec<usize>)>,
    /// The last estimate of the item, with the left's tool pose then when the left held it.
    item: Option<(Isometry3<f64>, Option<Isometry3<f64>>)>,
    /// The others as last seen (keyposes 0 and 1).
    others: Vec<Isometry3<f64>>,
}

impl HandoverItems {
    /// The items of `geoms` (one geom each, all of the same shape), the item among them told by `identify`.
    pub fn new(m: &ModelInfo, geoms: Vec<usize>, identify: Identify) -> Result<HandoverItems> {
        anyhow::ensure!(!geoms.is_empty(), "a handover task has an item");
        Ok(HandoverItems {
            item_shape: Shape::of_geoms(m, &geoms[..1])?,
            rest_z: TABLE_TOP + m.geom_size[geoms[0]][2],
            geoms,
            identify,
            ids: None,
            item: None,
            others: Vec::new(),
        })
    }

    pub fn reset(&mut self) {
        self.ids = None;
        self.item = None;
        self.others.clear();
    }

    /// The item's geom and the others', told apart at the episode's start and kept (the detector's
    /// instance ids) for the rest of it.
    fn ids(&mut self, seen: &Seen<'_>) -> Result<(usize, Vec<usize>), Unknown> {
        if let Some(ids) = &self.ids {
            return Ok(ids.clone());
        }
        let k = (self.identify)(seen, &self.geoms)?;
        let item = self.geoms[k];
        let others = self.geoms.iter().copied().filter(|&g| g != item).collect();
        Ok(self.ids.insert((item, others)).clone())
    }

    pub fn estimate(&mut self, seen: &Seen<'_>, step: u32) -> Result<Inputs, Unknown> {
        let (item_geom, others) = self.ids(seen)?;
        let left_closed = !seen.proprio[2][0].gripper_open;
        let upright = |geom: usize, what: &str| -> Result<Isometry3<f64>, Unknown> {
            let pts = require_points(seen, &[geom], MIN_POINTS, what)?;
            let inits = upright_inits(&pts, Some(self.rest_z), std::f64::consts::FRAC_PI_2, 4);
            Ok(fit_best(&self.item_shape, &pts, &inits, Dof::Upright)
                .expect("four starts")
                .pose)
        };
        let item = match self.item {
            Some((prev, then)) if left_closed && step > 1 => {
                let tip = seen.tip(0);
                let carried = match then {
                    Some(then) => tip * then.inverse() * prev,
                    None => prev,
                };
                let pts = seen.points(&[item_geom]);
                Estimate::Known(if pts.len() >= MIN_POINTS {
                    fit_shape(&self.item_shape, &pts, carried, Dof::Full).pose
                } else {
                    carried
                })
            }
            _ if step <= 1 => Estimate::Known(upright(item_geom, "the item")?),
            // The left has let go (the right holds the item, or it is on its way): the expert reads its
            // take, fixed when the right closed, not the item.
            _ => Estimate::Unknown,
        };
        if let Estimate::Known(pose) = item {
            self.item = Some((pose, left_closed.then(|| seen.tip(0))));
        }
        let others = if step <= 1 {
            for (k, &geom) in others.iter().enumerate() {
                // An item the descending hand hides at keypose 1 is where it was seen at keypose 0 (nothing
                // has touched it yet).
                let pose = match self.others.get(k) {
                    Some(&last) if step == 1 && seen.points(&[geom]).len() < MIN_POINTS => last,
                    _ => upright(geom, &format!("other item {k}"))?,
                };
                if self.others.len() <= k {
                    self.others.push(pose);
                }
                self.others[k] = pose;
            }
            self.others.iter().map(|&p| Estimate::Known(p)).collect()
        } else {
            vec![Estimate::Unknown; others.len()]
        };
        Ok(Inputs { item, others })
    }
}
