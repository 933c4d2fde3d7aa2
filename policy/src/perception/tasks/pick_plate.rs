//! pick_plate: the plate's pose at keyposes 0–2, the ones whose keyposes the expert aims at it (the press
//! at the plate lying flat, the grasp at the plate as it tilted); later keyposes hold the grasp fixed then,
//! and the plate, held up by its rim, is left unknown. The plate's model (foot and rim boxes) is fitted to
//! its points: lying flat (keyposes 0 and 1), upright from three starting yaws over its eighth-turn
//! symmetry, the yaw then taken within ±22.5° (the plate's frame that the expert's rim azimuths refer to is
//! any of the eight that look alike; the nearest to the world's is as good as the true one), and kept while
//! the plate's points still lie on it (`track`); tilted (keypose 2, pressed down on one side), the full
//! pose from the last estimate and from the tilt the expert's press predicts (`tasks::pick_plate::tilted`,
//! the plate pivoted about its foot's face opposite the pressed rim), whichever fits better.
//!
//! Priors:
//! - the plate lies flat on the table at the start (the upright fits start at the table's height plus the
//!   height of the plate's origin above its foot): the table's height is the scene's fixed layout, the
//!   plate's shape its model;
//! - the tilt a press gives the plate (`tilted`: the plate's foot and rim, from its model, and the rim the
//!   expert presses, its own plan), as one starting pose of the tilted fit.

use crate::perception::fit::{fit_best, track, turned, upright_inits, wrap, yaw_of, Dof};
use crate::perception::shapes::Shape;
use crate::perception::view::{require_points, Seen};
use crate::perception::Estimator;
use anyhow::Result;
use nalgebra::{Isometry3, Translation3};
use scenes::{ModelInfo, ObjKind};
use tasks::conditions::body_geoms;
use tasks::expert::{Estimate, Unknown};
use tasks::geometry::TABLE_TOP;
use tasks::pick_plate::{tilted, Inputs, ORIGIN_HEIGHT, PLATE_SYMMETRY, RAISED};

/// Fewer of the plate's points than this and the plate counts as unseen.
const MIN_POINTS: usize = 60;

pub struct Plate {
    geoms: Vec<usize>,
    shape: Shape,
    /// The plate's last estimated pose.
    last: Option<Isometry3<f64>>,
}

impl Plate {
    pub fn new(m: &ModelInfo) -> Result<Plate> {
        let geoms = body_geoms(m, m.id(ObjKind::Body, "plate")?);
        Ok(Plate {
            shape: Shape::of_geoms(m, &geoms)?,
            geoms,
            last: None,
        })
    }
}

impl Estimator for Plate {
    type Inputs = Inputs;
    fn reset(&mut self) {
        self.last = None;
    }
    fn estimate(&mut self, seen: &Seen<'_>, step: u32) -> Result<Inputs, Unknown> {
        if step > 2 {
            return Ok(Inputs {
                plate: Estimate::Unknown,
            });
        }
        let pts = require_points(seen, &self.geoms, MIN_POINTS, "the plate")?;
        let pose = match (step, self.last) {
            (0 | 1, last) | (_, last @ None) => {
                let inits = upright_inits(&pts, Some(TABLE_TOP + ORIGIN_HEIGHT), PLATE_SYMMETRY, 3);
                let fit = track(&self.shape, &pts, last.filter(|_| step > 0), &inits, Dof::Upright);
                turned(&fit, wrap(yaw_of(&fit), PLATE_SYMMETRY) - yaw_of(&fit))
            }
            (_, Some(prev)) => {
                let (p, r) = tilted(prev.translation.vector, &prev.rotation, RAISED);
                let inits = [prev, Isometry3::from_parts(Translation3::from(p), r)];
                fit_best(&self.shape, &pts, &inits, Dof::Full)
                    .expect("two starts")
                    .pose
            }
        };
        self.last = Some(pose);
        Ok(Inputs {
            plate: Estimate::Known(pose),
        })
    }
}
