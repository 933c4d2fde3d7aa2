//! sweep_to_dustpan: the broom's full pose and its head's centre, the dustpan's pose and the dirt pieces'
//! centres, fitted at every keypose (the dirt until the sweep begins).
//!
//! - Broom (stick and head boxes): the full pose, as it leans on its holder and then swings in the left's
//!   hand. First from upright and from leaning `BROOM_LEAN` either way about x and y at the stick's
//!   points; then from its last pose, kept while its points still lie on it (`track`), and from where it
//!   would be had it moved with the left's hand since (it does once held: a sweep moves it 8 cm between
//!   keyposes, farther than a fit from its last pose reaches). The stick and the head count alike
//!   (`points_balanced`): near the left's wrist camera the stick shows forty times the head's points, and
//!   the stick alone leaves the broom free to slide along it. Its head's centre is the broom's pose times
//!   the head site's place in the broom (the model's).
//! - Dustpan (its bottom, walls and handle; the success sensor never renders): position and yaw, from its
//!   points' centre at four starting yaws, then tracked.
//! - Dirt: each cube's position and yaw on the table, from its points' centre, tracked; a piece no camera
//!   shows now (under a hand or the broom) keeps its last pose. Once the broom, having been lifted off the
//!   table, is seen down at it again (its head within `DOWN` of its resting height: the sweep has begun),
//!   the pieces move under it and are left unknown for the rest of the episode; the expert reads them only
//!   before, to place the sweep's start behind them.
//!
//! Priors: the broom's lean on its holder (`BROOM_LEAN`, 24°), for the first fit's starting poses only: the
//! scene's fixed layout (the broom stands in its holder), as a robot working at a fixed station knows it;
//! the fit frees the full pose from there. The table's height (the scene's fixed layout) places the starting
//! poses of the dustpan's and the dirt's fits and the broom's resting height that `DOWN` is measured from.
//! Not the estimator's but the expert's, and the oracle's alike: the sweep's line and its end stand at fixed
//! places of the static task root (`tasks::sweep_to_dustpan`: the dustpan never moves in this task), not
//! at the dustpan as estimated.

use crate::perception::fit::{centroid, track, upright_inits, Dof};
use crate::perception::joints::{site_in_body, visible_geoms};
use crate::perception::shapes::Shape;
use crate::perception::view::{enough_points, require_points, Seen, MAX_FIT_POINTS};
use crate::perception::Estimator;
use anyhow::Result;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use scenes::{ModelInfo, ObjKind};
use std::f64::consts::PI;
use tasks::expert::{Estimate, Unknown};
use tasks::geometry::TABLE_TOP;
use tasks::sweep_to_dustpan::{Inputs, DIRT};

/// Points the broom's and the dustpan's fits need at least.
const MIN_POINTS: usize = 40;
/// Points of a dirt cube its fit needs (a 1 cm cube shows a few to a few dozen per view).
const MIN_DIRT_POINTS: usize = 3;
/// The broom's lean at the first fit's starts (it rests 24° off upright on its holder).
const BROOM_LEAN: f64 = 24.0;
/// The dustpan's frame stands this far above the table (the MJCF's: its bottom plate's underside).
const DUSTPAN_ABOVE_TABLE: f64 = 0.002;
/// The broom's head counts as down at the table when its centre lies within this of its height resting
/// on it (the carry holds it 3 cm up, the sweep 4 mm).
const DOWN: f64 = 0.015;

pub struct BroomDustpanDirt {
    broom_geoms: Vec<usize>,
    broom_shape: Shape,
    /// The head site in the broom's frame, and the head's half height.
    head_in_broom: Isometry3<f64>,
    head_half_z: f64,
    dustpan_geoms: Vec<usize>,
    dustpan_shape: Shape,
    dirt_geoms: [usize; DIRT],
    dirt_shape: Shape,
    dirt_half: f64,
    /// The last estimates, and the left's tool pose when the broom was last estimated (a held broom moves
    /// with it).
    broom: Option<Isometry3<f64>>,
    left_tip: Option<Isometry3<f64>>,
    dustpan: Option<Isometry3<f64>>,
    dirt: [Option<Isometry3<f64>>; DIRT],
    /// The broom's head seen lifted off the table; then seen down at it again (the sweep has begun).
    lifted: bool,
    sweeping: bool,
}

impl BroomDustpanDirt {
    pub fn new(m: &ModelInfo) -> Result<BroomDustpanDirt> {
        let broom_geoms = vec![
            m.id(ObjKind::Geom, "broom_stick")?,
            m.id(ObjKind::Geom, "broom_head")?,
        ];
        let dustpan_geoms = visible_geoms(
            m,
            m.id(ObjKind::Body, "dustpan")?,
            &[m.id(ObjKind::Geom, "success")?],
        );
        let dirt_geoms: [usize; DIRT] = (0..DIRT)
            .map(|i| m.id(ObjKind::Geom, &format!("dirt{i}")))
            .collect::<Result<Vec<_>>>()?
            .try_into()
            .expect("DIRT pieces");
        Ok(BroomDustpanDirt {
            broom_shape: Shape::of_geoms(m, &broom_geoms)?,
            head_in_broom: site_in_body(m, m.id(ObjKind::Site, "broom_head")?),
            head_half_z: m.geom_size_of("broom_head")?[2],
            broom_geoms,
            dustpan_shape: Shape::of_geoms(m, &dustpan_geoms)?,
            dustpan_geoms,
            dirt_shape: Shape::of_geoms(m, &dirt_geoms[..1])?,
            dirt_half: m.geom_size[dirt_geoms[0]][0],
            dirt_geoms,
            broom: None,
            left_tip: None,
            dustpan: None,
            dirt: [None; DIRT],
            lifted: false,
            sweeping: false,
        })
    }

    fn see_broom(&mut self, seen: &Seen<'_>) -> Result<Isometry3<f64>, Unknown> {
        // At least MIN_POINTS balanced points is at least MIN_POINTS seen (each part keeps up to half the
        // cap).
        let pts = seen.points_balanced(&self.broom_geoms, MAX_FIT_POINTS / 2);
        enough_points(&pts, MIN_POINTS, "the broom")?;
        let tip = seen.tip(0);
        let inits: Vec<Isometry3<f64>> = match (self.broom, self.left_tip) {
            (Some(last), Some(last_tip)) => vec![tip * (last_tip.inverse() * last)],
            (Some(_), None) => Vec::new(),
            (None, _) => {
                let stick = seen.points(&self.broom_geoms[..1]);
                let c = centroid(if stick.len() >= MIN_POINTS { &stick } else { &pts });
                let lean = BROOM_LEAN.to_radians();
                [
                    Vector3::zeros(),
                    Vector3::x() * lean,
                    -Vector3::x() * lean,
                    Vector3::y() * lean,
                    -Vector3::y() * lean,
                ]
                .iter()
                .map(|a| Isometry3::from_parts(Translation3::from(c), UnitQuaternion::from_scaled_axis(*a)))
                .collect()
            }
        };
        let broom = track(&self.broom_shape, &pts, self.broom, &inits, Dof::Full);
        self.broom = Some(broom);
        self.left_tip = Some(tip);
        Ok(broom)
    }

    fn see_dustpan(&mut self, seen: &Seen<'_>) -> Result<Isometry3<f64>, Unknown> {
        let pts = require_points(seen, &self.dustpan_geoms, MIN_POINTS, "the dustpan")?;
        let inits = upright_inits(&pts, Some(TABLE_TOP + DUSTPAN_ABOVE_TABLE), 2.0 * PI, 4);
        let d = track(&self.dustpan_shape, &pts, self.dustpan, &inits, Dof::Upright);
        self.dustpan = Some(d);
        Ok(d)
    }

    fn see_dirt(&mut self, seen: &Seen<'_>, i: usize) -> Result<Vector3<f64>, Unknown> {
        let pts = seen.points(&[self.dirt_geoms[i]]);
        let pose = match self.dirt[i] {
            Some(last) if pts.len() < MIN_DIRT_POINTS => last,
            last => {
                enough_points(&pts, MIN_DIRT_POINTS, &format!("dirt piece {i}"))?;
                let inits = upright_inits(&pts, Some(TABLE_TOP + self.dirt_half), PI / 2.0, 3);
                track(&self.dirt_shape, &pts, last, &inits, Dof::Upright)
            }
        };
        self.dirt[i] = Some(pose);
        Ok(pose.translation.vector)
    }
}

impl Estimator for BroomDustpanDirt {
    type Inputs = Inputs;
    fn reset(&mut self) {
        self.broom = None;
        self.left_tip = None;
        self.dustpan = None;
        self.dirt = [None; DIRT];
        self.lifted = false;
        self.sweeping = false;
    }
    fn estimate(&mut self, seen: &Seen<'_>, _step: u32) -> Result<Inputs, Unknown> {
        let broom = self.see_broom(seen)?;
        let broom_head = (broom * self.head_in_broom).translation.vector;
        let down = broom_head.z < TABLE_TOP + self.head_half_z + DOWN;
        self.sweeping |= self.lifted && down;
        self.lifted |= !down;
        let dustpan = self.see_dustpan(seen)?;
        let mut dirt = [Estimate::Unknown; DIRT];
        if !self.sweeping {
            for (i, d) in dirt.iter_mut().enumerate() {
                *d = Estimate::Known(self.see_dirt(seen, i)?);
            }
        }
        Ok(Inputs {
            broom,
            broom_head,
            dustpan,
            dirt,
        })
    }
}
