//! lift_tray: the tray's pose at keyposes 0–2, the ones whose pinches the expert places on it; the lift
//! holds the pinches fixed, and the tray, between the hands, is left unknown then. The tray's model box is
//! fitted upright to its points (the item on it hides the middle, the plate's edges and the rest of its top
//! fix it) from four starting yaws over its half-turn symmetry, and kept while its points still lie where
//! it was last seen (`track`: the approaching hands hide its ends). Of the two frames that look alike, the
//! one whose +y end lies on the left arm's side of the table (world +y) is taken: the expert gives the
//! left arm the tray's +y end.
//!
//! Priors:
//! - the tray stands on its stand on the table (the fits start at the table's height plus the stand's,
//!   `tasks::lift_tray::TRAY_HEIGHT`): the table's height is the scene's fixed layout, the stand's its
//!   model;
//! - the tray is presented with its ends toward the two arms, turned less than a quarter turn from the
//!   task's frame (PerAct2 yaws it by at most 22.5°), so its end on the left arm's side is the +y end of
//!   the task's frame: the task's layout, as a robot set up for it knows which arm stands at which end.

use crate::perception::fit::{track, turned, upright_inits, Dof};
use crate::perception::shapes::Shape;
use crate::perception::view::{require_points, Seen};
use crate::perception::Estimator;
use anyhow::Result;
use nalgebra::{Isometry3, Vector3};
use scenes::{ModelInfo, ObjKind};
use tasks::expert::{Estimate, Unknown};
use tasks::geometry::TABLE_TOP;
use tasks::lift_tray::{Inputs, TRAY_HEIGHT};

/// Fewer of the tray's points than this and the tray counts as unseen.
const MIN_POINTS: usize = 60;

pub struct Tray {
    geom: usize,
    shape: Shape,
    /// The tray's last estimated pose.
    last: Option<Isometry3<f64>>,
}

impl Tray {
    pub fn new(m: &ModelInfo) -> Result<Tray> {
        let geom = m.id(ObjKind::Geom, "tray")?;
        Ok(Tray {
            geom,
            shape: Shape::of_geoms(m, &[geom])?,
            last: None,
        })
    }
}

impl Estimator for Tray {
    type Inputs = Inputs;
    fn reset(&mut self) {
        self.last = None;
    }
    fn estimate(&mut self, seen: &Seen<'_>, step: u32) -> Result<Inputs, Unknown> {
        if step > 2 {
            return Ok(Inputs {
                tray: Estimate::Unknown,
            });
        }
        let pts = require_points(seen, &[self.geom], MIN_POINTS, "the tray")?;
        let inits = upright_inits(&pts, Some(TABLE_TOP + TRAY_HEIGHT), std::f64::consts::PI, 4);
        let mut pose = track(
            &self.shape,
            &pts,
            if step == 0 { None } else { self.last },
            &inits,
            Dof::Upright,
        );
        if (pose.rotation * Vector3::y()).y < 0.0 {
            pose = turned(&pose, std::f64::consts::PI);
        }
        self.last = Some(pose);
        Ok(Inputs {
            tray: Estimate::Known(pose),
        })
    }
}
