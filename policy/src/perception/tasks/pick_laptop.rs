//! pick_laptop: the laptop base's pose at keyposes 0–5 (the plan, the push, the pre-grasp and the pinch);
//! from the pinch on the expert holds the grip and the pivot it fixed then, so the laptop is unknown there
//! (it is tilted and lifted in the hand, which no upright fit follows).
//!
//! The base with its closed lid on it is fitted upright from four starting yaws over its half-turn
//! symmetry (points taken evenly from the base and the lid: the lid's top fills most pixels, the base's
//! 1.5 cm sides fix the laptop across; a fit on the lid's top alone slid 4.7 mm after the push), and kept
//! while its points still lie on it (`track`). Which of its two ends is the front (−y, the edge the expert
//! pinches) the box does not say; the holder does (the laptop rests toward its front, and the push takes it
//! further that way): of the two frames, the one whose front points from the holder's centre (its box
//! fitted upright, kept when a hand hides it) toward the laptop's.
//!
//! Priors:
//! - the lid lies closed on the base, at its joint's reference angle in the model (the MJCF's `ref`, the
//!   closed laptop the model is written as): the laptop's shape is the base with the lid closed on it. A
//!   real robot knows the object it is asked to pick (its model, closed: the task starts from a closed
//!   laptop, and the lid is seen lying on the base).
//! - the laptop rests toward its holder's front (their front edges flush, the holder reaching 4 cm behind
//!   it): the task's fixed arrangement of the two, which tells the front of a box that looks the same
//!   either way (a real laptop's hinge side, which a camera tells apart, says the same).
//! - the table's height and the holder's and the base's thicknesses (the scene's fixed layout and the
//!   model), as the fits' starting heights only (the fits free them).

use crate::perception::fit::{track, turned, upright_inits, Dof};
use crate::perception::joints::Jointed;
use crate::perception::shapes::Shape;
use crate::perception::view::{enough_points, Seen};
use crate::perception::Estimator;
use anyhow::Result;
use nalgebra::{Isometry3, Vector3};
use scenes::{ModelInfo, ObjKind};
use tasks::expert::{Estimate, Unknown};
use tasks::geometry::TABLE_TOP;
use tasks::pick_laptop::Inputs;

/// Fewer points than these of the laptop or its holder and they count as unseen.
const MIN_POINTS: usize = 60;
/// At most this many points of the base and of the lid (`Seen::points_balanced`).
const POINTS_PER_PART: usize = 300;
/// The last keypose at which the expert reads the laptop (its pinch).
const LAST_READ: u32 = 5;

pub struct Laptop {
    /// The base's and the lid's geoms, the holder's.
    laptop_geoms: Vec<usize>,
    holder_geoms: Vec<usize>,
    /// The base with the closed lid on it, and the holder (from the MJCF).
    laptop_shape: Shape,
    holder_shape: Shape,
    /// Half extents of the base and the holder.
    base_half: [f64; 3],
    holder_half: [f64; 3],
    /// The last estimates.
    laptop: Option<Isometry3<f64>>,
    holder: Option<Isometry3<f64>>,
}

impl Laptop {
    pub fn new(m: &ModelInfo) -> Result<Laptop> {
        // The laptop as a camera sees it before it is lifted: the base, and the lid closed on it (its geom
        // placed by the lid's hinge at the joint's reference, the model's kinematics).
        let base = m.id(ObjKind::Geom, "base")?;
        let lid = m.id(ObjKind::Geom, "lid")?;
        let mut laptop_shape = Shape::of_geoms(m, &[base])?;
        let hinge = Jointed::of_body(m, m.id(ObjKind::Body, "lid")?)?;
        let lid_in_base = hinge.in_parent(hinge.reference());
        laptop_shape.parts.extend(
            Shape::of_geoms(m, &[lid])?
                .parts
                .into_iter()
                .map(|(pose, prim)| (lid_in_base * pose, prim)),
        );
        let holder = m.id(ObjKind::Geom, "laptop_holder")?;
        Ok(Laptop {
            laptop_geoms: vec![base, lid],
            holder_geoms: vec![holder],
            laptop_shape,
            holder_shape: Shape::of_geoms(m, &[holder])?,
            base_half: m.geom_size_of("base")?,
            holder_half: m.geom_size_of("laptop_holder")?,
            laptop: None,
            holder: None,
        })
    }
}

impl Estimator for Laptop {
    type Inputs = Inputs;
    fn reset(&mut self) {
        self.laptop = None;
        self.holder = None;
    }
    fn estimate(&mut self, seen: &Seen<'_>, step: u32) -> Result<Inputs, Unknown> {
        if step > LAST_READ {
            return Ok(Inputs {
                laptop: Estimate::Unknown,
            });
        }
        let rest = TABLE_TOP + 2.0 * self.holder_half[2] + self.base_half[2];
        let pts = seen.points_balanced(&self.laptop_geoms, POINTS_PER_PART);
        enough_points(&pts, MIN_POINTS, "the laptop")?;
        let inits = upright_inits(&pts, Some(rest), std::f64::consts::PI, 4);
        let mut laptop = track(&self.laptop_shape, &pts, self.laptop, &inits, Dof::Upright);
        let hpts = seen.points(&self.holder_geoms);
        let holder = match self.holder {
            Some(last) if hpts.len() < MIN_POINTS => last,
            last => {
                enough_points(&hpts, MIN_POINTS, "the laptop's holder")?;
                let inits = upright_inits(
                    &hpts,
                    Some(TABLE_TOP + self.holder_half[2]),
                    std::f64::consts::PI,
                    4,
                );
                track(&self.holder_shape, &hpts, last, &inits, Dof::Upright)
            }
        };
        self.holder = Some(holder);
        let forward = laptop.translation.vector - holder.translation.vector;
        if (laptop.rotation * -Vector3::y()).dot(&forward) < 0.0 {
            laptop = turned(&laptop, std::f64::consts::PI);
        }
        self.laptop = Some(laptop);
        Ok(Inputs {
            laptop: Estimate::Known(laptop),
        })
    }
}
