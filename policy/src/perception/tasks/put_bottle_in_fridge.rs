//! put_bottle_in_fridge: the top door's angle and the bottle's position, from the views at every keypose.
//!
//! - The door's angle is the value of its hinge (the model's axis in the fridge's frame) that best poses its
//!   plate, handle and handle mounts on their points (`fit_joint`'s scan of the hinge's range, with the
//!   seen-through-solid penalty); its orientation and the handle's grasp point follow from the fridge's
//!   pose and the model's kinematics. Where the hands hide the door the last angle stands; a door never
//!   seen is unknown.
//! - The bottle (capsule, base and neck, round about its axis) is fitted upright by its position alone at
//!   every keypose that shows enough of it: standing, from its points' centroid at its standing height; once
//!   a gripper has touched it (a gripper's tool centre, from proprioception, within `TOUCH_MARGIN` of the
//!   bottle as last fitted), tracked: from its last fit carried with the holding hand's motion while that
//!   hand's gripper stays closed, unless the fit from its points' centroid fits clearly better. Unseen, it is
//!   where it was last seen while it stands untouched, and unknown once a gripper has touched it (it moves
//!   with the hand) or before it was ever seen (the expert reads it only before its grasp).
//!
//! Priors (what is not read from the current or earlier views), each with why a real robot knows it:
//! - The fridge's pose and its hinge's position (`fixed_in_parent`: the fridge is welded to the world,
//!   which the estimator checks): the scene's fixed layout, as the arms' bases are.
//! - The door starts closed (0): PerAct2's fridge starts closed, as every episode of the original task does
//!   (RLBench's model is saved so). It is used only where the hinge scan is ambiguous at the episode's start
//!   (a stretch of angles fitting the door's points alike; `fit_joint` takes the one nearest it); an
//!   unambiguous scan decides alone. Measured: the scan at the start was unambiguous in all 20 episodes
//!   tried (the estimator tests check six, and start a door open to see it open). Later, an ambiguous scan
//!   takes the angle nearest the last estimate.
//! - The bottle stands on the table until a gripper has touched it: its fit starts at its standing height on
//!   the table (`TABLE_TOP`, the scene's layout); the fit frees all three coordinates.
//!
//! The rest is the scene's static model (CAD knowledge): the door's and the bottle's shapes, the hinge in
//! the fridge's frame, the handle's site on the door.

use crate::perception::fit::{centroid, fit_best, fit_shape, Dof};
use crate::perception::joints::{fit_joint, fixed_in_parent, site_in_body, visible_geoms, Jointed};
use crate::perception::shapes::Shape;
use crate::perception::view::Seen;
use crate::perception::Estimator;
use anyhow::Result;
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use scenes::{ModelInfo, ObjKind};
use tasks::expert::{Estimate, Unknown};
use tasks::geometry::TABLE_TOP;
use tasks::put_bottle_in_fridge::{Inputs, BOTTLE_HALF_HEIGHT};

/// Fewer points than these of the bottle or the door and it counts as unseen.
const MIN_BOTTLE_POINTS: usize = 30;
const MIN_DOOR_POINTS: usize = 40;
/// The door's hinge is scanned every 0.75° of its 90° before the golden-section refinement.
const HINGE_SAMPLES: usize = 121;
/// The door at the episode's start (the module's documentation: PerAct2's fridge starts closed).
const DOOR_AT_START: f64 = 0.0;
/// A gripper's tool centre this close to the bottle's shape (or inside it) touches the bottle: the left's
/// grasp puts it on the bottle's axis; its pre-grasp stands 10 cm back.
const TOUCH_MARGIN: f64 = 0.02;
/// How much worse (rms, metres) the held bottle's tracked fit may be than the one from its points' centroid
/// and still be taken.
const PRIOR_SLACK: f64 = 0.0005;

pub struct FridgeDoorBottle {
    fridge_pose: Isometry3<f64>,
    door_geoms: Vec<usize>,
    door_shape: Shape,
    door_hinge: Jointed,
    handle_in_door: Isometry3<f64>,
    hinge_in_fridge: Isometry3<f64>,
    bottle_geoms: Vec<usize>,
    bottle_shape: Shape,
    /// The last estimates: the door's angle, the bottle's last fit.
    seen_angle: Option<f64>,
    /// The bottle's last fit, and the tool frame of the arm that held it closed then (if one did).
    fitted_bottle: Option<(Isometry3<f64>, Option<Isometry3<f64>>)>,
    /// The arm that touched the bottle this episode, if one has.
    holder: Option<usize>,
}

impl FridgeDoorBottle {
    pub fn new(m: &ModelInfo) -> Result<FridgeDoorBottle> {
        let fridge_body = m.id(ObjKind::Body, "fridge")?;
        anyhow::ensure!(
            m.body_parentid[fridge_body] == 0 && !m.jnt_bodyid.contains(&fridge_body),
            "put_bottle_in_fridge: the fridge is no longer welded to the world"
        );
        let door_body = m.id(ObjKind::Body, "door_top")?;
        let door_geoms = visible_geoms(m, door_body, &[]);
        let bottle_geoms = vec![
            m.id(ObjKind::Geom, "bottle_body")?,
            m.id(ObjKind::Geom, "bottle_base")?,
            m.id(ObjKind::Geom, "bottle_neck")?,
        ];
        Ok(FridgeDoorBottle {
            fridge_pose: fixed_in_parent(m, fridge_body),
            door_shape: Shape::of_geoms(m, &door_geoms)?,
            door_geoms,
            door_hinge: Jointed::of_body(m, door_body)?,
            handle_in_door: site_in_body(m, m.id(ObjKind::Site, "handle_top_grasp")?),
            hinge_in_fridge: site_in_body(m, m.id(ObjKind::Site, "fridge_hinge")?),
            bottle_shape: Shape::of_geoms(m, &bottle_geoms)?,
            bottle_geoms,
            seen_angle: None,
            fitted_bottle: None,
            holder: None,
        })
    }

    fn see_door(&mut self, seen: &Seen<'_>) -> Result<f64, Unknown> {
        let sightings = seen.sightings(&self.door_geoms);
        let angle = if sightings.len() >= MIN_DOOR_POINTS {
            // The prior only breaks an ambiguous scan's tie: the last angle, at the start the task's.
            let prior = self.seen_angle.unwrap_or(DOOR_AT_START);
            fit_joint(
                &self.door_shape,
                &sightings,
                &|q| self.fridge_pose * self.door_hinge.in_parent(q),
                self.door_hinge.range,
                HINGE_SAMPLES,
                prior,
            )
            .0
        } else {
            self.seen_angle.ok_or_else(|| {
                Unknown(format!(
                    "the top door ({} of its points seen, at least {MIN_DOOR_POINTS} needed)",
                    sightings.len()
                ))
            })?
        };
        self.seen_angle = Some(angle);
        Ok(angle)
    }

    /// The bottle (the module's documentation).
    fn see_bottle(&mut self, seen: &Seen<'_>) -> Estimate<Isometry3<f64>> {
        if self.holder.is_none() {
            if let Some((last, _)) = self.fitted_bottle {
                self.holder = seen.touching(&self.bottle_shape, &last, TOUCH_MARGIN);
            }
        }
        let pts = seen.points(&self.bottle_geoms);
        if pts.len() < MIN_BOTTLE_POINTS {
            return match (self.fitted_bottle, self.holder) {
                (Some((last, _)), None) => Estimate::Known(last),
                _ => Estimate::Unknown,
            };
        }
        let c = centroid(&pts);
        let fit = match (self.fitted_bottle, self.holder) {
            (Some((last, tip)), Some(arm)) => {
                // Tracked: from the last fit, carried as the hand that holds the bottle moved since (while its
                // gripper stayed closed; its position only, the bottle's model stays upright), or from its
                // points' centroid where that fits clearly better.
                let init = match tip {
                    Some(tip) if !seen.proprio[2][arm].gripper_open => {
                        let moved = seen.tip(arm).translation.vector - tip.translation.vector;
                        Isometry3::from_parts(
                            Translation3::from(last.translation.vector + moved),
                            last.rotation,
                        )
                    }
                    _ => last,
                };
                let near = fit_shape(&self.bottle_shape, &pts, init, Dof::Translation);
                let fresh = Isometry3::from_parts(Translation3::from(c), UnitQuaternion::identity());
                let best = fit_shape(&self.bottle_shape, &pts, fresh, Dof::Translation);
                if near.rms <= best.rms + PRIOR_SLACK {
                    near.pose
                } else {
                    best.pose
                }
            }
            _ => {
                // Standing: its origin at its half height above the table.
                let init = Isometry3::from_parts(
                    Translation3::new(c.x, c.y, TABLE_TOP + BOTTLE_HALF_HEIGHT),
                    UnitQuaternion::identity(),
                );
                fit_best(&self.bottle_shape, &pts, &[init], Dof::Translation)
                    .expect("one start")
                    .pose
            }
        };
        let tip = seen.closed_tip(self.holder);
        self.fitted_bottle = Some((fit, tip));
        Estimate::Known(fit)
    }
}

impl Estimator for FridgeDoorBottle {
    type Inputs = Inputs;
    fn reset(&mut self) {
        self.seen_angle = None;
        self.fitted_bottle = None;
        self.holder = None;
    }
    fn estimate(&mut self, seen: &Seen<'_>, _step: u32) -> Result<Inputs, Unknown> {
        let door_angle = self.see_door(seen)?;
        let door = self.fridge_pose * self.door_hinge.in_parent(door_angle);
        let bottle = self.see_bottle(seen);
        Ok(Inputs {
            fridge: self.fridge_pose,
            door_angle,
            door_rot: door.rotation,
            hinge: (self.fridge_pose * self.hinge_in_fridge).translation.vector,
            handle: (door * self.handle_in_door).translation.vector,
            bottle: match bottle {
                Estimate::Known(b) => Estimate::Known(b.translation.vector),
                Estimate::Unknown => Estimate::Unknown,
            },
        })
    }
}
