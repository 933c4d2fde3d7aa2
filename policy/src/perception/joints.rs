//! Articulated objects: a body on one hinge or slide of its parent, as the model places it, and the fit of
//! that joint's value to the points seen of the moving part.

use super::fit::HUBER;
use super::shapes::Shape;
use super::view::{Sighting, MAX_FIT_POINTS};
use anyhow::{bail, Result};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use scenes::{ModelInfo, ObjKind};

/// MuJoCo's `mjtJoint` values of the one-degree-of-freedom joints (`ModelInfo::jnt_type`).
/// MuJoCo's `mjtJoint` values of the one-degree-of-freedom joints (`ModelInfo::jnt_type`).
const JNT_SLIDE: i64 = 2;
const JNT_HINGE: i64 = 3;

fn frame(pos: [f64; 3], quat: [f64; 4]) -> Isometry3<f64> {
    let [w, x, y, z] = quat;
    Isometry3::from_parts(
        Translation3::from(Vector3::from(pos)),
        UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
    )
}

/// A body on one joint (a hinge or a slide) of its parent, as the MJCF places it: what a camera policy may
/// know of an articulated object's kinematics (its CAD model); the joint's value is what it estimates.
#[derive(Clone, Debug)]
pub struct Jointed {
    /// The body's frame in its parent's at the joint's reference position.
    reference: Isometry3<f64>,
    /// The joint's axis and anchor in the body's frame, whether it turns (hinge) or shifts (slide), and its
    /// reference position (`qpos0`, a hinge's `ref`).
    axis: nalgebra::Unit<Vector3<f64>>,
    anchor: Vector3<f64>,
    hinge: bool,
    q0: f64,
    /// The joint's range.
    pub range: [f64; 2],
}

impl Jointed {
    /// `body` and its one hinge or slide joint, from the model.
    pub fn of_body(m: &ModelInfo, body: usize) -> Result<Jointed> {
        let joints: Vec<usize> = (0..m.jnt_bodyid.len())
            .filter(|&j| m.jnt_bodyid[j] == body)
            .collect();
        let [j] = joints[..] else {
            bail!(
                "body {} has {} joints (one hinge or slide expected)",
                m.name(ObjKind::Body, body),
                joints.len()
            )
        };
        let hinge = match m.jnt_type[j] {
            JNT_SLIDE => false,
            JNT_HINGE => true,
            t => bail!(
                "joint of body {} is of type {t} (a hinge or slide expected)",
                m.name(ObjKind::Body, body)
            ),
        };
        Ok(Jointed {
            reference: frame(m.body_pos[body], m.body_quat[body]),
            axis: nalgebra::Unit::new_normalize(Vector3::from(m.jnt_axis[j])),
            anchor: Vector3::from(m.jnt_pos[j]),
            hinge,
            q0: m.qpos0[m.jnt_qposadr[j]],
            range: m.jnt_range[j],
        })
    }

    /// The joint's reference value (the MJCF's `ref`, 0 unless given: where the model is written).
    pub fn reference(&self) -> f64 {
        self.q0
    }

    /// The body's frame in its parent's with the joint at `q`, as MuJoCo composes it: the reference frame,
    /// then the joint's displacement from its reference (a turn about the axis through the anchor, or a
    /// shift along the axis, in the body's frame).
    pub fn in_parent(&self, q: f64) -> Isometry3<f64> {
        let d = q - self.q0;
        let motion = if self.hinge {
            let r = UnitQuaternion::from_axis_angle(&self.axis, d);
            Isometry3::from_parts(Translation3::from(self.anchor - r * self.anchor), r)
        } else {
            Isometry3::from_parts(
                Translation3::from(self.axis.into_inner() * d),
                UnitQuaternion::identity(),
            )
        };
        self.reference * motion
    }
}

/// A welded body's frame in its parent's (the MJCF's).
pub fn fixed_in_parent(m: &ModelInfo, body: usize) -> Isometry3<f64> {
    frame(m.body_pos[body], m.body_quat[body])
}

/// A site's frame in its body's (the MJCF's).
pub fn site_in_body(m: &ModelInfo, site: usize) -> Isometry3<f64> {
    frame(m.site_pos[site], m.site_quat[site])
}

/// The geoms of `body` that a camera sees: every geom of it except those of `hidden` (sensor boxes, which
/// never render).
pub fn visible_geoms(m: &ModelInfo, body: usize, hidden: &[usize]) -> Vec<usize> {
    (0..m.ngeom)
        .filter(|&g| m.geom_bodyid[g] == body && !hidden.contains(&g))
        .collect()
}

/// How far toward its camera a seen point is checked for lying in free space (`fit_joint`).
const LOOK_BACK: f64 = 0.002;

fn huber(r: f64) -> f64 {
    if r.abs() <= HUBER {
        0.5 * r * r
    } else {
        HUBER * (r.abs() - 0.5 * HUBER)
    }
}

/// The cost of `sightings` on `shape` posed at `pose`, and the points' rms distance to it: each point's
/// Huber cost of its signed distance, plus that of how deep inside the shape the point `LOOK_BACK` toward
/// its camera lies (a point seen through solid matter: on a wall's inner face, seen from outside).
fn sighting_cost(shape: &Shape, sightings: &[Sighting], pose: &Isometry3<f64>) -> (f64, f64) {
    let (mut c, mut sq) = (0.0, 0.0);
    for s in sightings {
        let local = |p: Vector3<f64>| pose.inverse_transform_point(&p.into()).coords;
        let r = shape.sdf(&local(s.point));
        let toward = (s.eye - s.point)
            .try_normalize(1e-9)
            .unwrap_or_else(Vector3::zeros);
        let through = shape.sdf(&local(s.point + toward * LOOK_BACK)).min(0.0);
        c += huber(r) + huber(through);
        sq += r * r;
    }
    (c, (sq / sightings.len().max(1) as f64).sqrt())
}

/// The value of one joint (a drawer's slide, a door's hinge) that best poses a moving part's shape on the
/// points seen of it, the part at `pose_of(q)` (its parent's estimated pose and the model's kinematics,
/// `Jointed`): the joint's range scanned at `samples` values, then the best refined by golden-section
/// search between its neighbours. The cost is the Huber cost of the points' signed distances (as
/// `fit_shape`'s) plus a penalty for a point seen through the part's solid (`sighting_cost`): a thin wall
/// (a drawer's 7 mm front) otherwise fits its points as well on its inner face as on its outer one. Returns
/// the value and the points' rms distance to the part there. Where the points fit a stretch of values alike
/// (a part seen only along its motion), the value of that stretch nearest `prior` (the last estimate, or
/// at an episode's start the model's reference: `Jointed::reference`).
pub fn fit_joint(
    shape: &Shape,
    sightings: &[Sighting],
    pose_of: &dyn Fn(f64) -> Isometry3<f64>,
    range: [f64; 2],
    samples: usize,
    prior: f64,
) -> (f64, f64) {
    let pts: Vec<Sighting> = if sightings.len() <= MAX_FIT_POINTS {
        sightings.to_vec()
    } else {
        let stride = sightings.len() as f64 / MAX_FIT_POINTS as f64;
        (0..MAX_FIT_POINTS)
            .map(|i| sightings[(i as f64 * stride) as usize])
            .collect()
    };
    let cost = |q: f64| sighting_cost(shape, &pts, &pose_of(q));
    let n = samples.max(2);
    let step = (range[1] - range[0]) / (n - 1) as f64;
    let qs: Vec<f64> = (0..n).map(|k| range[0] + step * k as f64).collect();
    let costs: Vec<f64> = qs.iter().map(|&q| cost(q).0).collect();
    // The scan's local minima, best first: a thin part's true basin is narrow, so the best sample may lie
    // in a wider false one; the few best are refined and the best refinement taken.
    let mut minima: Vec<usize> = (0..n)
        .filter(|&k| (k == 0 || costs[k] <= costs[k - 1]) && (k + 1 == n || costs[k] <= costs[k + 1]))
        .collect();
    minima.sort_by(|&a, &b| costs[a].total_cmp(&costs[b]));
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let refine = |k: usize| -> (f64, f64) {
        let (mut lo, mut hi) = ((qs[k] - step).max(range[0]), (qs[k] + step).min(range[1]));
        let (mut a, mut b) = (hi - g * (hi - lo), lo + g * (hi - lo));
        let (mut ca, mut cb) = (cost(a).0, cost(b).0);
        for _ in 0..30 {
            if ca < cb {
                hi = b;
                b = a;
                cb = ca;
                a = hi - g * (hi - lo);
                ca = cost(a).0;
            } else {
                lo = a;
                a = b;
                ca = cb;
                b = lo + g * (hi - lo);
                cb = cost(b).0;
            }
        }
        let q = (lo + hi) / 2.0;
        (q, cost(q).0)
    };
    let (q, c) = minima
        .iter()
        .take(REFINED_MINIMA)
        .map(|&k| refine(k))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .expect("a minimum");
    // Points that do not fix the joint (a closed drawer of which only a side's edge shows slides freely
    // along its slide): every value whose cost is within AMBIGUOUS rms of the best fits them alike, and of
    // those the one nearest `prior` is taken.
    let margin = 0.5 * AMBIGUOUS * AMBIGUOUS * pts.len() as f64;
    let near: Vec<usize> = (0..n).filter(|&k| costs[k] <= c + margin).collect();
    if near.iter().all(|&k| (qs[k] - q).abs() <= 2.0 * step) {
        return (q, cost(q).1);
    }
    let (p, pc) = (
        prior.clamp(range[0], range[1]),
        cost(prior.clamp(range[0], range[1])),
    );
    if pc.0 <= c + margin {
        return (p, pc.1);
    }
    let k = near
        .into_iter()
        .min_by(|&a, &b| (qs[a] - p).abs().total_cmp(&(qs[b] - p).abs()))
        .expect("the best's samples");
    let (q, _) = refine(k);
    (q, cost(q).1)
}

/// The rms (metres) within which `fit_joint` counts two joint values as fitting the points alike.
const AMBIGUOUS: f64 = 0.0003;

/// How many of a joint scan's best local minima `fit_joint` refines.
const REFINED_MINIMA: usize = 4;
