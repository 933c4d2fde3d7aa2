//! put_item_in_drawer: the chest, the chosen drawer's opening and the item, from the views at every
//! keypose, and which drawer from the variation.
//!
//! - The drawer is RLBench's `['bottom', 'middle', 'top'][variation]`, checked against the instruction,
//!   which names it.
//! - The chest's shell and legs are fitted upright (as a solid hull first, then its plates: `fit_walled`,
//!   on points taken evenly from each part) from three starting yaws over RLBench's ±π/8, and kept while
//!   its points still lie on it, or where the arms hide it (40 kg, it does not move).
//! - The drawer's opening is the value of its slide (the model's axis in the chest's frame) that best poses
//!   the drawer's walls and handle on their points (`fit_joint`'s scan of the slide's travel); its pose and
//!   the handle's frame follow from the chest's and the model's kinematics. A drawer the left's hand hides
//!   keeps its last opening; a drawer never seen is unknown.
//! - The item's cube is fitted at every keypose that shows enough of it: upright over its quarter-turn
//!   symmetry while it lies untouched (the yaw nearest the chest's taken); once a gripper has touched it (a
//!   gripper's tool centre, from proprioception, within `TOUCH_MARGIN` of the cube as last fitted), its full
//!   pose, tracked: from its last fit carried with the holding hand's motion while that hand's gripper stays
//!   closed (the cube turns in the pinch; the tracked frame follows it), unless a fit from fresh starts fits
//!   clearly better (then its equivalent frame nearest the tracked one). Unseen, it is where it was last
//!   seen while it lies untouched, and unknown once a gripper has touched it (it moves with the hand) or
//!   before it was ever seen (the expert reads it only at its first two keyposes, before the pick).
//!
//! Priors (what is not read from the current or earlier views), each with why a real robot knows it:
//! - The chest stands upright on the table (roll and pitch zero; its fit starts at the table's height,
//!   `TASK_ROOT_Z`, and at yaws spanning RLBench's ±π/8 `base_rotation_bounds`; the fit frees x, y, z and
//!   yaw): the scene's layout and the task's randomisation range.
//! - The drawers start closed (0): RLBench's model saves them at 0 and the task never opens one at its
//!   start, in every episode of the original task. It is used only where the slide scan is ambiguous at the
//!   episode's start: a drawer seen only along its slide (closed, only a side's edge showing between the
//!   drawers, its front facing away from every camera) fits a stretch of openings alike, and `fit_joint`
//!   takes the one nearest it. Measured: that happened at the start of 3 of 20 episodes tried (the scan from
//!   the range's far end took the drawer fully open there), where this prior decides the opening until the
//!   left's approach shows the drawer's front; elsewhere the scan decides alone (the estimator tests start
//!   a drawer open and see it open). Later, an ambiguous scan takes the opening nearest the last estimate.
//!
//! The rest is the scene's static model (CAD knowledge): the chest's, the drawers' and the item's shapes,
//! each drawer's slide in the chest's frame, the handle's site on its drawer.

use crate::perception::fit::{
    fit_best, fit_shape, fit_walled, offset_upright_inits, rms_on, turned, upright_inits, wrap, yaw_of, Dof,
    STILL,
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
use tasks::put_item_in_drawer::{Inputs, MAX_YAW, OPTIONS};

/// Fewer points than these of the chest, the chosen drawer or the item and it counts as unseen (a drawer's
/// front seen at a handful of pixels does not fix its opening).
const MIN_CHEST_POINTS: usize = 100;
const MIN_DRAWER_POINTS: usize = 40;
const MIN_ITEM_POINTS: usize = 30;
/// At most this many points of each of the chest's plates and legs (`Seen::points_balanced`).
const POINTS_PER_PART: usize = 60;
/// The drawer's slide is scanned every 2.5 mm of its 0.30 travel before the golden-section refinement.
const SLIDE_SAMPLES: usize = 121;
/// The drawers at the episode's start (the module's documentation: RLBench's drawers start closed).
const DRAWER_AT_START: f64 = 0.0;
/// A gripper's tool centre this close to the item's cube (or inside it) touches the item: the right's grasp
/// puts it at the cube's centre; the keypose before stands it 10 cm above.
const TOUCH_MARGIN: f64 = 0.02;
/// How much worse (rms, metres) the held item's tracked fit may be than the best from fresh starts and
/// still be taken.
const PRIOR_SLACK: f64 = 0.0005;

struct Drawer {
    geoms: Vec<usize>,
    shape: Shape,
    slide: Jointed,
    handle_in_drawer: Isometry3<f64>,
}

pub struct ChestDrawerItem {
    drawers: Vec<Drawer>,
    chest_geoms: Vec<usize>,
    chest_shape: Shape,
    item_geoms: Vec<usize>,
    item_shape: Shape,
    /// The last estimates: the chest's pose, the chosen drawer's opening, the item's last fit.
    seen_chest: Option<Isometry3<f64>>,
    seen_q: Option<f64>,
    /// The item's last fit, and the tool frame of the arm that held it closed then (if one did).
    fitted_item: Option<(Isometry3<f64>, Option<Isometry3<f64>>)>,
    /// The arm that touched the item this episode, if one has.
    holder: Option<usize>,
}

impl ChestDrawerItem {
    pub fn new(m: &ModelInfo) -> Result<ChestDrawerItem> {
        let drawers = OPTIONS
            .iter()
            .map(|o| {
                let body = m.id(ObjKind::Body, &format!("drawer_{o}"))?;
                let sensor = m.id(ObjKind::Geom, &format!("success_{o}"))?;
                let geoms = visible_geoms(m, body, &[sensor]);
                Ok(Drawer {
                    shape: Shape::of_geoms(m, &geoms)?,
                    geoms,
                    slide: Jointed::of_body(m, body)?,
                    handle_in_drawer: site_in_body(m, m.id(ObjKind::Site, &format!("handle_{o}"))?),
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let chest_geoms = visible_geoms(m, m.id(ObjKind::Body, "chest")?, &[]);
        let item_geoms = vec![m.id(ObjKind::Geom, "item")?];
        Ok(ChestDrawerItem {
            drawers,
            chest_shape: Shape::of_geoms(m, &chest_geoms)?,
            chest_geoms,
            item_shape: Shape::of_geoms(m, &item_geoms)?,
            item_geoms,
            seen_chest: None,
            seen_q: None,
            fitted_item: None,
            holder: None,
        })
    }

    /// The episode's drawer: the variation's, which the instruction must name.
    fn chosen(seen: &Seen<'_>) -> Result<usize, Unknown> {
        let chosen = seen.variation as usize;
        let Some(name) = OPTIONS.get(chosen) else {
            return Err(Unknown(format!(
                "which drawer: variation {} of {} drawers",
                seen.variation,
                OPTIONS.len()
            )));
        };
        if !seen.instruction.contains(name) {
            return Err(Unknown(format!(
                "which drawer: variation {chosen} is the {name} drawer, the instruction says {:?}",
                seen.instruction
            )));
        }
        Ok(chosen)
    }

    /// The chest: a chest the arms hide from every camera (it happened at keypose 6 of 100 episodes) is where
    /// it was last seen. The points are taken evenly from each of its parts: its top and a side fill most
    /// pixels, while along the slide the chest is fixed only by its legs and its plates' edges (at one
    /// placement the top and the side alone let the fit slide 8 mm along it).
    fn see_chest(&mut self, seen: &Seen<'_>) -> Result<Isometry3<f64>, Unknown> {
        let pts = seen.points_balanced(&self.chest_geoms, POINTS_PER_PART);
        let chest = match self.seen_chest {
            Some(last) if pts.len() < MIN_CHEST_POINTS || rms_on(&self.chest_shape, &pts, &last) < STILL => {
                last
            }
            _ => {
                enough_points(&pts, MIN_CHEST_POINTS, "the chest")?;
                let a = MAX_YAW;
                let inits =
                    offset_upright_inits(&self.chest_shape, &pts, TASK_ROOT_Z, &[-a / 2.0, 0.0, a / 2.0]);
                fit_walled(&self.chest_shape, &pts, &inits, Dof::Upright)
                    .expect("three starts")
                    .pose
            }
        };
        self.seen_chest = Some(chest);
        Ok(chest)
    }

    fn see_drawer(&mut self, seen: &Seen<'_>, chest: &Isometry3<f64>, chosen: usize) -> Result<f64, Unknown> {
        let d = &self.drawers[chosen];
        let dpts = seen.sightings(&d.geoms);
        let q = if dpts.len() >= MIN_DRAWER_POINTS {
            // The prior only breaks an ambiguous scan's tie: the last opening, at the start the task's.
            fit_joint(
                &d.shape,
                &dpts,
                &|q| chest * d.slide.in_parent(q),
                d.slide.range,
                SLIDE_SAMPLES,
                self.seen_q.unwrap_or(DRAWER_AT_START),
            )
            .0
        } else {
            self.seen_q.ok_or_else(|| {
                Unknown(format!(
                    "the {} drawer ({} of its points seen, at least {MIN_DRAWER_POINTS} needed)",
                    OPTIONS[chosen],
                    dpts.len()
                ))
            })?
        };
        self.seen_q = Some(q);
        Ok(q)
    }

    /// The item (the module's documentation).
    fn see_item(&mut self, seen: &Seen<'_>, chest: &Isometry3<f64>) -> Estimate<Isometry3<f64>> {
        if self.holder.is_none() {
            if let Some((last, _)) = self.fitted_item {
                self.holder = seen.touching(&self.item_shape, &last, TOUCH_MARGIN);
            }
        }
        let pts = seen.points(&self.item_geoms);
        if pts.len() < MIN_ITEM_POINTS {
            return match (self.fitted_item, self.holder) {
                (Some((last, _)), None) => Estimate::Known(last),
                _ => Estimate::Unknown,
            };
        }
        let item = match (self.fitted_item, self.holder) {
            (Some((last, tip)), Some(arm)) => {
                // Tracked: from the last fit, carried as the hand that holds the cube moved since (while its
                // gripper stayed closed), its full pose; a fit from fresh starts only where it fits clearly
                // better, turned to the cube's equivalent frame nearest the tracked one.
                let closed = !seen.proprio[2][arm].gripper_open;
                let init = match tip {
                    Some(tip) if closed => seen.tip(arm) * tip.inverse() * last,
                    _ => last,
                };
                let near = fit_shape(&self.item_shape, &pts, init, Dof::Full);
                let inits = upright_inits(&pts, None, std::f64::consts::FRAC_PI_2, 3);
                let best = fit_best(&self.item_shape, &pts, &inits, Dof::Full).expect("three starts");
                if near.rms <= best.rms + PRIOR_SLACK {
                    near.pose
                } else {
                    nearest_cube_frame(&best.pose, &init.rotation)
                }
            }
            _ => {
                let inits = upright_inits(&pts, None, std::f64::consts::FRAC_PI_2, 3);
                let fit = fit_best(&self.item_shape, &pts, &inits, Dof::Upright)
                    .expect("three starts")
                    .pose;
                // Any of the cube's four yaws is the same cube: the one nearest the chest's.
                let d = yaw_of(&fit) - yaw_of(chest);
                turned(&fit, wrap(d, std::f64::consts::FRAC_PI_2) - d)
            }
        };
        let tip = seen.closed_tip(self.holder);
        self.fitted_item = Some((item, tip));
        Estimate::Known(item)
    }
}

/// Of the 24 frames of a cube at `pose` (its quarter and half turns), the one whose rotation is nearest
/// `near`.
fn nearest_cube_frame(pose: &Isometry3<f64>, near: &UnitQuaternion<f64>) -> Isometry3<f64> {
    let quarter = |axis: nalgebra::Unit<Vector3<f64>>, k: u32| {
        UnitQuaternion::from_axis_angle(&axis, std::f64::consts::FRAC_PI_2 * k as f64)
    };
    let rotation = (0..4)
        .flat_map(|i| (0..4).flat_map(move |j| (0..4).map(move |k| (i, j, k))))
        .map(|(i, j, k)| {
            pose.rotation
                * quarter(Vector3::x_axis(), i)
                * quarter(Vector3::y_axis(), j)
                * quarter(Vector3::z_axis(), k)
        })
        .min_by(|a, b| a.angle_to(near).total_cmp(&b.angle_to(near)))
        .expect("64 turns");
    Isometry3::from_parts(pose.translation, rotation)
}

impl Estimator for ChestDrawerItem {
    type Inputs = Inputs;
    fn reset(&mut self) {
        self.seen_chest = None;
        self.seen_q = None;
        self.fitted_item = None;
        self.holder = None;
    }
    fn estimate(&mut self, seen: &Seen<'_>, _step: u32) -> Result<Inputs, Unknown> {
        let chosen = Self::chosen(seen)?;
        let chest = self.see_chest(seen)?;
        let drawer_q = self.see_drawer(seen, &chest, chosen)?;
        let d = &self.drawers[chosen];
        let drawer_pose = chest * d.slide.in_parent(drawer_q);
        let handle = drawer_pose * d.handle_in_drawer;
        let item = self.see_item(seen, &chest);
        Ok(Inputs {
            chest_z: chest.translation.vector.z,
            drawer: chosen,
            drawer_q,
            drawer_pose,
            handle: (
                handle.translation.vector,
                handle.rotation.to_rotation_matrix().into_inner(),
            ),
            item,
        })
    }
}
