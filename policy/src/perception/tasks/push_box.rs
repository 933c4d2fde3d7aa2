//! push_box: the box's centre fitted at every keypose; the target marker, flat on the table and fixed
//! there, fitted once at the start while nothing stands over it (the box covers it at the end); the task
//! frame's yaw from the box's yaw as first seen, turned by the half turn (the box looks the same either
//! way) that makes the push axis point from the box to the marker. Priors: none (both objects rest on the
//! table, whose height is the scene's fixed layout).

use crate::perception::fit::{fit_best, upright_inits, yaw_of, Dof};
use crate::perception::shapes::Shape;
use crate::perception::view::{require_points, Seen};
use crate::perception::Estimator;
use anyhow::Result;
use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use scenes::{ModelInfo, ObjKind};
use tasks::expert::Unknown;
use tasks::geometry::{yaw, TABLE_TOP};
use tasks::push_box::Inputs;

/// Fewer points of the box or the marker than this and it counts as unseen.
const MIN_POINTS: usize = 40;

pub struct BoxAndTarget {
    box_geom: usize,
    box_shape: Shape,
    box_half: [f64; 3],
    target_geom: usize,
    target_shape: Shape,
    target_half: [f64; 3],
    /// The marker's centre and the task frame's yaw, as seen at the episode's start.
    start: Option<(Vector3<f64>, UnitQuaternion<f64>)>,
}

impl BoxAndTarget {
    pub fn new(m: &ModelInfo) -> Result<BoxAndTarget> {
        let box_geom = m.id(ObjKind::Geom, "box")?;
        let target_geom = m.id(ObjKind::Geom, "target")?;
        Ok(BoxAndTarget {
            box_geom,
            box_shape: Shape::of_geoms(m, &[box_geom])?,
            box_half: m.geom_size_of("box")?,
            target_geom,
            target_shape: Shape::of_geoms(m, &[target_geom])?,
            target_half: m.geom_size_of("target")?,
            start: None,
        })
    }

    /// The box's pose from its points: its model box fitted upright (position and yaw; it rests on the
    /// table), from four starting yaws over its half-turn symmetry. The box's faces that the hands hide
    /// while pushing leave the others to fit.
    fn see_box(&self, seen: &Seen<'_>) -> Result<Isometry3<f64>, Unknown> {
        let pts = require_points(seen, &[self.box_geom], MIN_POINTS, "the box")?;
        let inits = upright_inits(&pts, Some(TABLE_TOP + self.box_half[2]), std::f64::consts::PI, 4);
        Ok(fit_best(&self.box_shape, &pts, &inits, Dof::Upright)
            .expect("four starts")
            .pose)
    }
}

impl Estimator for BoxAndTarget {
    type Inputs = Inputs;
    fn reset(&mut self) {
        self.start = None;
    }
    fn estimate(&mut self, seen: &Seen<'_>, _step: u32) -> Result<Inputs, Unknown> {
        let b = self.see_box(seen)?;
        let (target, task_yaw) = match self.start {
            Some(s) => s,
            None => {
                let pts = require_points(seen, &[self.target_geom], MIN_POINTS, "the target marker")?;
                let inits = upright_inits(
                    &pts,
                    Some(TABLE_TOP + self.target_half[2]),
                    std::f64::consts::PI,
                    4,
                );
                let target = fit_best(&self.target_shape, &pts, &inits, Dof::Upright)
                    .expect("four starts")
                    .pose
                    .translation
                    .vector;
                let mut a = yaw_of(&b);
                if (yaw(a) * Vector3::y()).dot(&(target - b.translation.vector)) < 0.0 {
                    a += std::f64::consts::PI;
                }
                *self.start.insert((target, yaw(a)))
            }
        };
        Ok(Inputs {
            box_centre: b.translation.vector,
            target,
            task_yaw,
        })
    }
}
