//! lift_ball: the ball's centre, from a sphere of the model's radius fitted to the ball's points (a cap of
//! it fixes the centre; the grippers hide part of the ball while they squeeze it). Priors: none.

use crate::perception::fit::{centroid, fit_shape, Dof};
use crate::perception::shapes::{Primitive, Shape};
use crate::perception::view::{require_points, Seen};
use crate::perception::Estimator;
use anyhow::Result;
use nalgebra::Isometry3;
use scenes::{ModelInfo, ObjKind};
use tasks::conditions::body_geoms;
use tasks::expert::Unknown;
use tasks::lift_ball::Inputs;

/// Fewer of the ball's points than this and the ball counts as unseen.
const MIN_POINTS: usize = 30;

pub struct Ball {
    geoms: Vec<usize>,
    shape: Shape,
}

impl Ball {
    pub fn new(m: &ModelInfo) -> Result<Ball> {
        Ok(Ball {
            geoms: body_geoms(m, m.id(ObjKind::Body, "ball")?),
            shape: Shape {
                parts: vec![(
                    Isometry3::identity(),
                    Primitive::Sphere {
                        radius: m.geom_size_of("ball")?[0],
                    },
                )],
            },
        })
    }
}

impl Estimator for Ball {
    type Inputs = Inputs;
    fn estimate(&mut self, seen: &Seen<'_>, _step: u32) -> Result<Inputs, Unknown> {
        let pts = require_points(seen, &self.geoms, MIN_POINTS, "the ball")?;
        let c = centroid(&pts);
        let fit = fit_shape(
            &self.shape,
            &pts,
            Isometry3::translation(c.x, c.y, c.z),
            Dof::Translation,
        );
        Ok(Inputs {
            ball_centre: fit.pose.translation.vector,
        })
    }
}
