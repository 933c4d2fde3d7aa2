//! take_tray_out_of_oven: the oven, its door and the tray, from the views at every keypose.
//!
//! - The oven's walls are fitted upright (as a solid hull first, then its walls: `fit_walled`, on points
//!   taken evenly from each wall) from three starting yaws over its placements, and kept while its points
//!   still lie on it, or where the arms hide it (it stands on the table and the arms pulling its door do not
//!   shift it).
//! - The door's angle is the value of its hinge (the model's axis in the oven's frame) that best poses the
//!   plate and handle on their points (`fit_joint`'s scan of the hinge's range); the door's pose and the
//!   handle's grasp point follow from the oven's pose and the model's kinematics. Where the hands hide the
//!   door the last angle stands (it is braked: it stays where it was let go); a door never seen is unknown.
//! - The tray's box is fitted to its points at every keypose that shows enough of them: upright while it
//!   rests on the rack; its full pose once a gripper has touched it (a gripper's tool centre, from
//!   proprioception, within `TOUCH_MARGIN` of the tray as last estimated: it then hangs in the hand,
//!   tilted). The frame taken is the box's one whose z points up and whose +x points into the oven (the
//!   expert's front edge is its −x one). A tray seen only in part (a patch of its top face: the wrist
//!   camera's first look in, or the middle of the face as it is carried) fits about as well slid anywhere
//!   its box still covers those points, so the fit is tracked: it starts from the last estimate, carried with
//!   the holding hand's motion since while that hand's gripper stays closed, and is taken unless one from
//!   fresh starts fits clearly better (`PRIOR_SLACK`). A tray no camera shows is where it was last seen while
//!   it rests untouched; once a gripper has touched it, it moves with the hand, and a tray no camera shows
//!   is unknown (the expert reads it only before its grasp).
//!
//! Priors (what is not read from the current or earlier views), each with why a real robot knows it:
//! - The oven stands upright on the table (roll and pitch zero; its fit starts at the table's height,
//!   `TASK_ROOT_Z`, and at three yaws spanning the task's placements, `ROOT_YAW + YAW_OFFSET ± MAX_YAW`;
//!   the fit frees x, y, z and yaw): the scene's fixed layout and the task's randomisation range, both
//!   fixed task knowledge.
//! - The door starts closed (`DOOR_CLOSED`, RLBench's 90°): PerAct2's oven starts closed, as every episode
//!   of the original task does. It is used only where the hinge scan is ambiguous at the episode's start (a
//!   stretch of angles fitting the door's points alike; `fit_joint` takes the one nearest it); an
//!   unambiguous scan decides alone. Measured: the scan at the start was unambiguous in all 20 episodes
//!   tried (the estimator tests check six, and start a door open to see it open). Later, an ambiguous scan
//!   takes the angle nearest the last estimate.
//! - The tray's place on the rack (`TRAY_IN_OVEN` in the oven's frame, where RLBench's model has it and
//!   `setup` puts it): the task's layout, as a closed door's angle. Used only BEFORE a gripper has touched
//!   the tray: as the start of the tracking fit until the tray's first fit (the front camera shows a
//!   corner of it at the first keypose), as its estimate while no camera has shown it yet, and for its
//!   height as the resting fits' starting height. Once the tray has been touched only the camera fits (each
//!   tracked from the last one) decide its pose.
//!
//! The rest is the scene's static model (as a real system knows its objects' CAD models): the oven's, the
//! door's and the tray's shapes, the door's hinge in the oven's frame and the handle's site on the door.

use crate::perception::fit::{
    fit_best, fit_shape, fit_walled, offset_upright_inits, rms_on, turned, upright_inits, Dof, STILL,
};
use crate::perception::joints::{fit_joint, site_in_body, visible_geoms, Jointed};
use crate::perception::shapes::Shape;
use crate::perception::view::{enough_points, Seen};
use crate::perception::Estimator;
use anyhow::Result;
use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use scenes::{ModelInfo, ObjKind};
use tasks::expert::{Estimate, Unknown};
use tasks::geometry::TASK_ROOT_Z;
use tasks::take_tray_out_of_oven::{Inputs, DOOR_CLOSED, MAX_YAW, ROOT_YAW, TRAY_IN_OVEN, YAW_OFFSET};

/// Fewer points than these of the oven, its door or the tray and it counts as unseen; at most
/// `POINTS_PER_PART` of each of the oven's walls are fitted (`Seen::points_balanced`).
const MIN_OVEN_POINTS: usize = 100;
const MIN_DOOR_POINTS: usize = 40;
const MIN_TRAY_POINTS: usize = 40;
const POINTS_PER_PART: usize = 100;
/// The door's hinge is scanned every 0.75° of its 90° before the golden-section refinement.
const HINGE_SAMPLES: usize = 121;
/// How much worse (rms, metres) the tray's fit from its last estimate may be than the best from fresh
/// starts and still be taken.
const PRIOR_SLACK: f64 = 0.0005;
/// A gripper's tool centre this close to the tray's box (or inside it) touches the tray: the left's grasp
/// puts it 2.2 cm inside the front edge; its pre-grasp stands 10 cm back, the right never comes nearer
/// than 5 cm.
const TOUCH_MARGIN: f64 = 0.02;

pub struct OvenDoorTray {
    oven_geoms: Vec<usize>,
    oven_shape: Shape,
    door_geoms: Vec<usize>,
    door_shape: Shape,
    door_hinge: Jointed,
    handle_in_door: Isometry3<f64>,
    tray_geoms: Vec<usize>,
    tray_shape: Shape,
    /// The last estimates: the oven's pose, the door's angle, the tray's last camera fit.
    seen_oven: Option<Isometry3<f64>>,
    seen_angle: Option<f64>,
    /// The tray's last camera fit, and the tool frame of the arm that held it closed then (if one did).
    fitted_tray: Option<(Isometry3<f64>, Option<Isometry3<f64>>)>,
    /// The arm that touched the tray this episode, if one has (from then on the prior is never used).
    holder: Option<usize>,
}

impl OvenDoorTray {
    pub fn new(m: &ModelInfo) -> Result<OvenDoorTray> {
        let oven_geoms = visible_geoms(m, m.id(ObjKind::Body, "oven")?, &[]);
        let door_body = m.id(ObjKind::Body, "oven_door")?;
        let door_geoms = visible_geoms(m, door_body, &[]);
        let tray_geoms = vec![m.id(ObjKind::Geom, "tray")?];
        Ok(OvenDoorTray {
            oven_shape: Shape::of_geoms(m, &oven_geoms)?,
            oven_geoms,
            door_shape: Shape::of_geoms(m, &door_geoms)?,
            door_geoms,
            door_hinge: Jointed::of_body(m, door_body)?,
            handle_in_door: site_in_body(m, m.id(ObjKind::Site, "oven_handle_grasp")?),
            tray_shape: Shape::of_geoms(m, &tray_geoms)?,
            tray_geoms,
            seen_oven: None,
            seen_angle: None,
            fitted_tray: None,
            holder: None,
        })
    }

    fn see_oven(&mut self, seen: &Seen<'_>) -> Result<Isometry3<f64>, Unknown> {
        let pts = seen.points_balanced(&self.oven_geoms, POINTS_PER_PART);
        let oven = match self.seen_oven {
            Some(last) if pts.len() < MIN_OVEN_POINTS || rms_on(&self.oven_shape, &pts, &last) < STILL => {
                last
            }
            _ => {
                enough_points(&pts, MIN_OVEN_POINTS, "the oven")?;
                let mid = ROOT_YAW + YAW_OFFSET;
                let inits = offset_upright_inits(
                    &self.oven_shape,
                    &pts,
                    TASK_ROOT_Z,
                    &[mid - MAX_YAW, mid, mid + MAX_YAW],
                );
                fit_walled(&self.oven_shape, &pts, &inits, Dof::Upright)
                    .expect("three starts")
                    .pose
            }
        };
        self.seen_oven = Some(oven);
        Ok(oven)
    }

    fn see_door(&mut self, seen: &Seen<'_>, oven: &Isometry3<f64>) -> Result<f64, Unknown> {
        let sightings = seen.sightings(&self.door_geoms);
        let angle = if sightings.len() >= MIN_DOOR_POINTS {
            // The prior only breaks an ambiguous scan's tie: the last angle, at the start the task's.
            let prior = self.seen_angle.unwrap_or(DOOR_CLOSED);
            fit_joint(
                &self.door_shape,
                &sightings,
                &|q| oven * self.door_hinge.in_parent(q),
                self.door_hinge.range,
                HINGE_SAMPLES,
                prior,
            )
            .0
        } else {
            self.seen_angle.ok_or_else(|| {
                Unknown(format!(
                    "the oven's door ({} of its points seen, at least {MIN_DOOR_POINTS} needed)",
                    sightings.len()
                ))
            })?
        };
        self.seen_angle = Some(angle);
        Ok(angle)
    }

    /// The tray (the module's documentation).
    fn see_tray(&mut self, seen: &Seen<'_>, oven: &Isometry3<f64>) -> Estimate<Isometry3<f64>> {
        let placed = oven * Isometry3::translation(TRAY_IN_OVEN[0], TRAY_IN_OVEN[1], TRAY_IN_OVEN[2]);
        // Touched yet? Against the tray as last estimated: its last fit, or before any (so before a touch),
        // the rack's place.
        if self.holder.is_none() {
            let last = self.fitted_tray.map_or(placed, |f| f.0);
            self.holder = seen.touching(&self.tray_shape, &last, TOUCH_MARGIN);
        }
        let pts = seen.points(&self.tray_geoms);
        if pts.len() < MIN_TRAY_POINTS {
            // Unseen: resting untouched, it is where it was last seen (or, before it was ever seen, on the
            // rack); touched, it has moved with the hand since.
            return match self.holder {
                Some(_) => Estimate::Unknown,
                None => Estimate::Known(self.fitted_tray.map_or(placed, |f| f.0)),
            };
        }
        let (dof, z) = match self.holder {
            Some(_) => (Dof::Full, None),
            None => (Dof::Upright, Some(oven.translation.vector.z + TRAY_IN_OVEN[2])),
        };
        let inits = upright_inits(&pts, z, std::f64::consts::PI, 4);
        let best = fit_best(&self.tray_shape, &pts, &inits, dof).expect("four starts");
        // Tracking: from the last fit, carried as the hand that holds the tray moved since (a fit of a tray
        // seen only in part slides along its plane as far as its points allow, from wherever it starts);
        // before the first fit, and only before a touch, from the rack's place.
        let last = match (self.fitted_tray, self.holder) {
            (Some((fit, Some(tip))), Some(arm)) if !seen.proprio[2][arm].gripper_open => {
                Some(seen.tip(arm) * tip.inverse() * fit)
            }
            (Some((fit, _)), _) => Some(fit),
            (None, None) => Some(placed),
            (None, Some(_)) => None,
        };
        let mut tray = match last.map(|last| fit_shape(&self.tray_shape, &pts, last, dof)) {
            Some(near) if near.rms <= best.rms + PRIOR_SLACK => near.pose,
            _ => best.pose,
        };
        // The box looks the same turned by a half turn about any of its axes: the frame taken is the one
        // whose z points up (a fit of its full pose may settle upside down) and whose +x points into the oven.
        if (tray.rotation * Vector3::z()).z < 0.0 {
            tray.rotation *= UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
        }
        if (tray.rotation * Vector3::x()).dot(&(oven.rotation * Vector3::x())) < 0.0 {
            tray = turned(&tray, std::f64::consts::PI);
        }
        let tip = seen.closed_tip(self.holder);
        self.fitted_tray = Some((tray, tip));
        Estimate::Known(tray)
    }
}

impl Estimator for OvenDoorTray {
    type Inputs = Inputs;
    fn reset(&mut self) {
        self.seen_oven = None;
        self.seen_angle = None;
        self.fitted_tray = None;
        self.holder = None;
    }
    fn estimate(&mut self, seen: &Seen<'_>, _step: u32) -> Result<Inputs, Unknown> {
        let oven = self.see_oven(seen)?;
        let door_angle = self.see_door(seen, &oven)?;
        let door = oven * self.door_hinge.in_parent(door_angle);
        let tray = self.see_tray(seen, &oven);
        Ok(Inputs {
            oven,
            door_angle,
            door,
            handle: (door * self.handle_in_door).translation.vector,
            tray,
        })
    }
}
