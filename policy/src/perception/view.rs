//! What a camera-only policy sees at one keypose (`Seen`), and the point and colour queries the estimators
//! make of it.

use super::shapes::Shape;
use contract::{ArmState, CameraObservation};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use tasks::expert::Unknown;

/// Points of one object a fit uses at most (an even stride through all it has): enough to fix a pose to
/// well under a millimetre on clean depth, few enough that a fit costs milliseconds.
pub const MAX_FIT_POINTS: usize = 600;

/// A point seen, and where the camera that saw it stands (world).
#[derive(Clone, Copy, Debug)]
pub struct Sighting {
    pub point: Vector3<f64>,
    pub eye: Vector3<f64>,
}

/// What a camera-only policy sees at one keypose step.
pub struct Seen<'a> {
    pub views: &'a [CameraObservation],
    /// The arms' last three keyposes, oldest first (`[2]` is now); inner index [left, right].
    pub proprio: &'a [[ArmState; 2]; 3],
    pub variation: u32,
    pub instruction: &'a str,
}

impl Seen<'_> {
    /// Whether every view carries its per-pixel geom ids.
    pub fn has_segmentation(&self) -> bool {
        !self.views.is_empty()
            && self
                .views
                .iter()
                .all(|v| v.segmentation.len() == v.width * v.height && !v.segmentation.is_empty())
    }

    /// The world points of every pixel of any of `geoms`, over all views; pixels with invalid depth (NaN
    /// points) are skipped.
    pub fn points(&self, geoms: &[usize]) -> Vec<Vector3<f64>> {
        let mut out = Vec::new();
        for v in self.views {
            for (i, &g) in v.segmentation.iter().enumerate() {
                if g >= 0 && geoms.contains(&(g as usize)) {
                    if let Some(p) = v.point_cloud.get(i).filter(|p| p.iter().all(|c| c.is_finite())) {
                        out.push(Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64));
                    }
                }
            }
        }
        out
    }

    /// The points of each of `geoms` (`points`), at most `per_geom` of each (an even stride): a large face
    /// seen in full no longer outweighs a small part (a leg, a plate's edge) that alone fixes the object
    /// along some axis, once the fits thin the points to `MAX_FIT_POINTS`.
    pub fn points_balanced(&self, geoms: &[usize], per_geom: usize) -> Vec<Vector3<f64>> {
        geoms
            .iter()
            .flat_map(|&g| thin(&self.points(&[g]), per_geom))
            .collect()
    }

    /// `points`, each with the position of the camera that saw it (its view's extrinsics): a point seen
    /// lies on a surface that faces that camera, with nothing solid between them.
    pub fn sightings(&self, geoms: &[usize]) -> Vec<Sighting> {
        let mut out = Vec::new();
        for v in self.views {
            let e = &v.extrinsics;
            let eye = Vector3::new(e[0][3], e[1][3], e[2][3]);
            for (i, &g) in v.segmentation.iter().enumerate() {
                if g >= 0 && geoms.contains(&(g as usize)) {
                    if let Some(p) = v.point_cloud.get(i).filter(|p| p.iter().all(|c| c.is_finite())) {
                        out.push(Sighting {
                            point: Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64),
                            eye,
                        });
                    }
                }
            }
        }
        out
    }

    /// The mean colour (0–1 per channel) of the pixels of `geoms` over all views, None when none is seen.
    pub fn mean_rgb(&self, geoms: &[usize]) -> Option<Vector3<f64>> {
        let (mut sum, mut n) = (Vector3::zeros(), 0usize);
        for v in self.views {
            for (i, &g) in v.segmentation.iter().enumerate() {
                if g >= 0 && geoms.contains(&(g as usize)) && v.rgb.len() >= 3 * (i + 1) {
                    sum += Vector3::new(
                        v.rgb[3 * i] as f64,
                        v.rgb[3 * i + 1] as f64,
                        v.rgb[3 * i + 2] as f64,
                    ) / 255.0;
                    n += 1;
                }
            }
        }
        (n > 0).then(|| sum / n as f64)
    }

    /// The per-channel median colour (0–1) of the pixels of `geoms` in the view named `camera`, None when
    /// that view shows none of them. One view's pixels share its lighting geometry (the headlight moves
    /// with the camera), and the median ignores specular highlights, so colours compare better this way
    /// than averaged over views.
    pub fn median_rgb_in(&self, camera: &str, geoms: &[usize]) -> Option<Vector3<f64>> {
        let v = self.views.iter().find(|v| v.name == camera)?;
        let mut ch: [Vec<u8>; 3] = Default::default();
        for (i, &g) in v.segmentation.iter().enumerate() {
            if g >= 0 && geoms.contains(&(g as usize)) && v.rgb.len() >= 3 * (i + 1) {
                (0..3).for_each(|c| ch[c].push(v.rgb[3 * i + c]));
            }
        }
        if ch[0].is_empty() {
            return None;
        }
        Some(Vector3::from_fn(|c, _| {
            ch[c].sort_unstable();
            ch[c][ch[c].len() / 2] as f64 / 255.0
        }))
    }

    /// Arm `arm`'s tool pose now (proprioception: RLBench's tip frame, the robot's `tip` site).
    pub fn tip(&self, arm: usize) -> Isometry3<f64> {
        let s = &self.proprio[2][arm];
        let [x, y, z, w] = s.quat_xyzw;
        Isometry3::from_parts(
            Translation3::from(Vector3::from(s.position)),
            UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
        )
    }

    /// The first arm (0 left, 1 right) whose tool centre (proprioception) lies within `margin` of `shape`
    /// posed at `at`, or inside it: the arm that touches an object as last estimated.
    pub fn touching(&self, shape: &Shape, at: &Isometry3<f64>, margin: f64) -> Option<usize> {
        (0..2).find(|&arm| {
            let tip = self.tip(arm).translation.vector;
            shape.sdf(&at.inverse_transform_point(&tip.into()).coords) < margin
        })
    }

    /// The tool pose now of `arm`, while its gripper is closed (a hand that holds what it touched).
    pub fn closed_tip(&self, arm: Option<usize>) -> Option<Isometry3<f64>> {
        arm.filter(|&a| !self.proprio[2][a].gripper_open)
            .map(|a| self.tip(a))
    }
}

/// The points of `geoms` in `seen`, or `Unknown` naming what could not be seen when fewer than `min`.
pub fn require_points(
    seen: &Seen<'_>,
    geoms: &[usize],
    min: usize,
    what: &str,
) -> Result<Vec<Vector3<f64>>, Unknown> {
    let p = seen.points(geoms);
    enough_points(&p, min, what)?;
    Ok(p)
}

/// Fails, naming `what`, unless `pts` holds at least `min` points: the check of `require_points`, for points
/// already taken (balanced, or of one geom among several).
pub fn enough_points(pts: &[Vector3<f64>], min: usize, what: &str) -> Result<(), Unknown> {
    if pts.len() < min {
        return Err(Unknown(format!(
            "{what} ({} of its points seen, at least {min} needed)",
            pts.len()
        )));
    }
    Ok(())
}

/// At most `max` of `points`, by an even stride.
pub fn thin(points: &[Vector3<f64>], max: usize) -> Vec<Vector3<f64>> {
    if points.len() <= max {
        return points.to_vec();
    }
    let stride = points.len() as f64 / max as f64;
    (0..max).map(|i| points[(i as f64 * stride) as usize]).collect()
}
