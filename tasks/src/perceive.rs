//! What a camera-only policy may know, and the fits it estimates object state with (the `perception`
//! policy, `policy::perception`).
//!
//! A policy that sees only cameras gets, per keypose step, a `Seen`: the views (RGB, metric depth, their
//! world-frame point clouds, intrinsics, extrinsics and per-pixel geom ids, the segmentation standing in for
//! a perfect 2-D detector), the arms' proprioception, the variation and the instruction. Besides that it may
//! know what does not change between episodes: the models' shapes and sizes and the names of their parts in
//! the MJCF (as a real system knows its objects' CAD models), the arms' fixed bases. Never simulator state.
//!
//! A task's estimator (`Task::perceive`) turns a `Seen` into a *belief*: a `SimState` shaped like the
//! model's in which every number is NaN (`Seen::belief`) except the arms' tool frames (from proprioception),
//! the arms' fixed bases (the scene's layout) and what the estimator fills from the points. The task's own
//! expert then reads the belief instead of the true state, so a quantity nobody estimated reaches the
//! keypose as NaN and the keypose is refused: the policy cannot silently peek.
//!
//! The fits here work on the segmented, back-projected points of one object: its shape (the union of its
//! geoms' primitives, read from the model) is posed by Levenberg–Marquardt on the points' signed distances
//! to that shape (a Huber loss, so a few points of a shape the primitives model loosely do not pull the
//! pose), over the degrees of freedom the caller frees (a translation for a sphere, position and yaw for an
//! object resting on the table, the full pose for a held or tilted one). Every point a camera sees lies on
//! the object's surface, so a partly occluded object still constrains its pose through the faces that are
//! visible: no centroid of visible points is taken as a centre.

use crate::geometry::ARM_BASES;
use anyhow::{bail, Result};
use contract::{ArmState, CameraObservation};
use nalgebra::{DMatrix, DVector, Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use robot::Robot;
use scenes::{ModelInfo, ObjKind, SimState, GEOM_BOX, GEOM_CAPSULE, GEOM_CYLINDER, GEOM_SPHERE};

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

    /// A belief shaped like `model`'s state with every number NaN except what a policy knows without
    /// looking: both arms' tool frames (proprioception) and bases (their fixed place in the scene). The
    /// task's estimator fills the rest it can see.
    pub fn belief(&self, model: &ModelInfo, robot: &Robot) -> SimState {
        let nan = f64::NAN;
        let mut s = SimState {
            time: nan,
            qpos: vec![nan; model.nq],
            qvel: vec![nan; model.nv],
            xpos: vec![[nan; 3]; model.nbody],
            xquat: vec![[nan; 4]; model.nbody],
            site_xpos: vec![[nan; 3]; model.nsite],
            site_xmat: vec![[nan; 9]; model.nsite],
            contacts: Vec::new(),
            pair_distances: Vec::new(),
            eq_active: vec![false; model.neq],
        };
        for (i, arm) in robot.arms.iter().enumerate() {
            let tip = self.tip(i);
            s.site_xpos[arm.tip_site] = tip.translation.vector.into();
            let m = tip.rotation.to_rotation_matrix();
            s.site_xmat[arm.tip_site] = std::array::from_fn(|k| m[(k / 3, k % 3)]);
            if let Ok(base) = model.id(ObjKind::Body, &format!("{}link0", arm.prefix)) {
                s.xpos[base] = ARM_BASES[i];
            }
        }
        s
    }
}

/// Writes a body's pose into a belief (position, and MuJoCo's w,x,y,z quaternion).
pub fn set_body_pose(belief: &mut SimState, body: usize, pose: &Isometry3<f64>) {
    belief.xpos[body] = pose.translation.vector.into();
    let q = pose.rotation;
    belief.xquat[body] = [q.w, q.i, q.j, q.k];
}

/// A body's pose as a state has it (true state in tests, a belief in estimators).
pub fn body_pose(s: &SimState, body: usize) -> Isometry3<f64> {
    let [w, x, y, z] = s.xquat[body];
    Isometry3::from_parts(
        Translation3::from(Vector3::from(s.xpos[body])),
        UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
    )
}

/// One geom's primitive in its body's frame.
#[derive(Clone, Debug)]
pub enum Primitive {
    Sphere {
        radius: f64,
    },
    /// Half extents.
    Box {
        half: Vector3<f64>,
    },
    /// Along the local z axis.
    Cylinder {
        radius: f64,
        half_length: f64,
    },
    Capsule {
        radius: f64,
        half_length: f64,
    },
}

impl Primitive {
    /// Signed distance of `p` (the primitive's own frame) to its surface: negative inside.
    pub fn sdf(&self, p: &Vector3<f64>) -> f64 {
        match *self {
            Primitive::Sphere { radius } => p.norm() - radius,
            Primitive::Box { half } => {
                let d = p.abs() - half;
                let outside = Vector3::new(d.x.max(0.0), d.y.max(0.0), d.z.max(0.0)).norm();
                outside + d.max().min(0.0)
            }
            Primitive::Cylinder { radius, half_length } => {
                let d = [p.xy().norm() - radius, p.z.abs() - half_length];
                (d[0].max(0.0).hypot(d[1].max(0.0))) + d[0].max(d[1]).min(0.0)
            }
            Primitive::Capsule { radius, half_length } => {
                Vector3::new(p.x, p.y, (p.z.abs() - half_length).max(0.0)).norm() - radius
            }
        }
    }
}

/// An object's shape: the primitives of some of its geoms, posed in the frame of their body.
#[derive(Clone, Debug)]
pub struct Shape {
    pub parts: Vec<(Isometry3<f64>, Primitive)>,
}

impl Shape {
    /// The shape of `geoms` (all of one body) as the model has them.
    pub fn of_geoms(m: &ModelInfo, geoms: &[usize]) -> Result<Shape> {
        let mut parts = Vec::new();
        for &g in geoms {
            if m.geom_bodyid[g] != m.geom_bodyid[geoms[0]] {
                bail!(
                    "geoms {} and {} belong to different bodies",
                    m.name(ObjKind::Geom, geoms[0]),
                    m.name(ObjKind::Geom, g)
                );
            }
            let s = m.geom_size[g];
            let prim = match m.geom_type[g] {
                GEOM_SPHERE => Primitive::Sphere { radius: s[0] },
                GEOM_BOX => Primitive::Box {
                    half: Vector3::from(s),
                },
                GEOM_CYLINDER => Primitive::Cylinder {
                    radius: s[0],
                    half_length: s[1],
                },
                GEOM_CAPSULE => Primitive::Capsule {
                    radius: s[0],
                    half_length: s[1],
                },
                t => bail!(
                    "geom {} is of type {t}, which the fits do not model",
                    m.name(ObjKind::Geom, g)
                ),
            };
            let [w, x, y, z] = m.geom_quat[g];
            let pose = Isometry3::from_parts(
                Translation3::from(Vector3::from(m.geom_pos[g])),
                UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
            );
            parts.push((pose, prim));
        }
        Ok(Shape { parts })
    }

    /// The solid box (in the body's frame, axis-aligned) that bounds every part: a shell of plates as one
    /// block. Each part is bounded by its primitive's box (a sphere's or a cylinder's cube, a capsule's
    /// with its caps), turned with the part.
    pub fn hull(&self) -> Shape {
        let (mut lo, mut hi) = (Vector3::repeat(f64::INFINITY), Vector3::repeat(f64::NEG_INFINITY));
        for (pose, prim) in &self.parts {
            let half = match *prim {
                Primitive::Sphere { radius } => Vector3::repeat(radius),
                Primitive::Box { half } => half,
                Primitive::Cylinder { radius, half_length } => Vector3::new(radius, radius, half_length),
                Primitive::Capsule { radius, half_length } => {
                    Vector3::new(radius, radius, half_length + radius)
                }
            };
            for k in 0..8 {
                let corner = Vector3::new(
                    if k & 1 == 0 { -half.x } else { half.x },
                    if k & 2 == 0 { -half.y } else { half.y },
                    if k & 4 == 0 { -half.z } else { half.z },
                );
                let p = pose * nalgebra::Point3::from(corner);
                lo = lo.inf(&p.coords);
                hi = hi.sup(&p.coords);
            }
        }
        Shape {
            parts: vec![(
                Isometry3::translation((lo.x + hi.x) / 2.0, (lo.y + hi.y) / 2.0, (lo.z + hi.z) / 2.0),
                Primitive::Box {
                    half: (hi - lo) / 2.0,
                },
            )],
        }
    }

    /// Signed distance of `p` (the body's frame) to the union of the parts.
    pub fn sdf(&self, p: &Vector3<f64>) -> f64 {
        self.parts
            .iter()
            .map(|(pose, prim)| prim.sdf(&pose.inverse_transform_vector(&(p - pose.translation.vector))))
            .fold(f64::INFINITY, f64::min)
    }
}

/// The degrees of freedom a fit frees. World-frame increments, the rotation about the body's origin.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dof {
    /// x, y, z (a sphere).
    Translation,
    /// x, y, z and yaw: an object standing on the table (its roll and pitch those of the initial pose).
    Upright,
    /// x, y, z, and rotation about all three axes.
    Full,
}

impl Dof {
    fn count(self) -> usize {
        match self {
            Dof::Translation => 3,
            Dof::Upright => 4,
            Dof::Full => 6,
        }
    }
    fn apply(self, pose: &Isometry3<f64>, d: &[f64]) -> Isometry3<f64> {
        let t = Vector3::new(d[0], d[1], d[2]);
        let r = match self {
            Dof::Translation => UnitQuaternion::identity(),
            Dof::Upright => UnitQuaternion::from_axis_angle(&Vector3::z_axis(), d[3]),
            Dof::Full => UnitQuaternion::from_scaled_axis(Vector3::new(d[3], d[4], d[5])),
        };
        Isometry3::from_parts(Translation3::from(pose.translation.vector + t), r * pose.rotation)
    }
}

/// A fitted pose and how well the points lie on the shape there.
#[derive(Clone, Copy, Debug)]
pub struct Fit {
    pub pose: Isometry3<f64>,
    /// Root mean square of the points' distances to the posed shape (metres).
    pub rms: f64,
    pub points: usize,
}

/// At most `max` of `points`, by an even stride.
pub fn thin(points: &[Vector3<f64>], max: usize) -> Vec<Vector3<f64>> {
    if points.len() <= max {
        return points.to_vec();
    }
    let stride = points.len() as f64 / max as f64;
    (0..max).map(|i| points[(i as f64 * stride) as usize]).collect()
}

/// Huber threshold of the fits (metres): residuals beyond it count linearly.
const HUBER: f64 = 0.004;

/// Poses `shape` on `points` from `init`, freeing `dof` (Levenberg–Marquardt on the points' signed distances,
/// Huber-weighted).
pub fn fit_shape(shape: &Shape, points: &[Vector3<f64>], init: Isometry3<f64>, dof: Dof) -> Fit {
    let pts = thin(points, MAX_FIT_POINTS);
    let n = dof.count();
    let residuals = |pose: &Isometry3<f64>| -> Vec<f64> {
        pts.iter()
            .map(|p| shape.sdf(&pose.inverse_transform_point(&(*p).into()).coords))
            .collect()
    };
    let weight = |r: f64| if r.abs() <= HUBER { 1.0 } else { HUBER / r.abs() };
    let cost = |r: &[f64]| -> f64 {
        r.iter()
            .map(|&x| {
                if x.abs() <= HUBER {
                    0.5 * x * x
                } else {
                    HUBER * (x.abs() - 0.5 * HUBER)
                }
            })
            .sum()
    };
    let mut pose = init;
    let mut r = residuals(&pose);
    let mut c = cost(&r);
    let mut lambda = 1e-3;
    const EPS: f64 = 1e-6;
    for _ in 0..60 {
        let mut j = DMatrix::<f64>::zeros(pts.len(), n);
        for k in 0..n {
            let mut d = [0.0; 6];
            d[k] = EPS;
            let rk = residuals(&dof.apply(&pose, &d));
            for i in 0..pts.len() {
                j[(i, k)] = (rk[i] - r[i]) / EPS;
            }
        }
        let w = DVector::from_iterator(pts.len(), r.iter().map(|&x| weight(x)));
        let rv = DVector::from_column_slice(&r);
        let jt_w = {
            let mut m = j.transpose();
            for i in 0..pts.len() {
                m.column_mut(i).scale_mut(w[i]);
            }
            m
        };
        let h = &jt_w * &j;
        let g = &jt_w * &rv;
        let mut improved = false;
        for _ in 0..8 {
            let mut a = h.clone();
            for k in 0..n {
                a[(k, k)] += lambda * (h[(k, k)] + 1e-9);
            }
            let Some(step) = a.cholesky().map(|ch| ch.solve(&(-&g))) else {
                lambda *= 10.0;
                continue;
            };
            let next = dof.apply(&pose, step.as_slice());
            let rn = residuals(&next);
            let cn = cost(&rn);
            if cn < c {
                let small = step.norm() < 1e-7;
                pose = next;
                r = rn;
                c = cn;
                lambda = (lambda / 3.0).max(1e-9);
                improved = !small;
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    let rms = (r.iter().map(|x| x * x).sum::<f64>() / r.len().max(1) as f64).sqrt();
    Fit {
        pose,
        rms,
        points: points.len(),
    }
}

/// The best of several fits from different initial poses (the one whose points lie closest to its shape).
pub fn fit_best(shape: &Shape, points: &[Vector3<f64>], inits: &[Isometry3<f64>], dof: Dof) -> Option<Fit> {
    inits
        .iter()
        .map(|i| fit_shape(shape, points, *i, dof))
        .min_by(|a, b| a.rms.total_cmp(&b.rms))
}

/// The distance (rms, metres) below which an object's points count as still lying on its last estimated
/// pose: it has not moved, and that pose stands.
pub const STILL: f64 = 0.001;

/// The rms distance of `points` (thinned as the fits thin them) to `shape` posed at `pose`.
pub fn rms_on(shape: &Shape, points: &[Vector3<f64>], pose: &Isometry3<f64>) -> f64 {
    let pts = thin(points, MAX_FIT_POINTS);
    (pts.iter()
        .map(|p| {
            shape
                .sdf(&pose.inverse_transform_point(&(*p).into()).coords)
                .powi(2)
        })
        .sum::<f64>()
        / pts.len().max(1) as f64)
        .sqrt()
}

/// Tracks an object that is often still: its last pose when the points it shows now still lie on it there
/// (rms below `STILL`), else the best fit from `inits` and the last pose. A still object keeps its pose
/// however much of it a hand hides now: a face seen only in part constrains the pose one-sidedly (the
/// shape may slide while it still covers the points), so a fit of a mostly hidden object can wander where
/// its last pose, fitted while it was in full view, does not.
pub fn track(
    shape: &Shape,
    points: &[Vector3<f64>],
    last: Option<Isometry3<f64>>,
    inits: &[Isometry3<f64>],
    dof: Dof,
) -> Isometry3<f64> {
    if let Some(last) = last {
        if rms_on(shape, points, &last) < STILL {
            return last;
        }
    }
    let all: Vec<Isometry3<f64>> = inits.iter().copied().chain(last).collect();
    fit_best(shape, points, &all, dof)
        .expect("at least one start")
        .pose
}

pub fn centroid(points: &[Vector3<f64>]) -> Vector3<f64> {
    points.iter().sum::<Vector3<f64>>() / points.len().max(1) as f64
}

/// Initial poses of an upright object whose visible points are `points`: centred under their centroid at
/// height `z` (its origin's height when resting, or None to take the centroid's), and yawed at `starts`
/// evenly spread angles over `period` (its footprint's symmetry: π for a rectangle, π/2 for a square).
pub fn upright_inits(
    points: &[Vector3<f64>],
    z: Option<f64>,
    period: f64,
    starts: usize,
) -> Vec<Isometry3<f64>> {
    let mut c = centroid(points);
    if let Some(z) = z {
        c.z = z;
    }
    (0..starts)
        .map(|k| {
            Isometry3::from_parts(
                Translation3::from(c),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), period * k as f64 / starts as f64),
            )
        })
        .collect()
}

/// The yaw of a pose's x axis about world z.
pub fn yaw_of(pose: &Isometry3<f64>) -> f64 {
    let x = pose.rotation * Vector3::x();
    x.y.atan2(x.x)
}

/// A pose turned about its own z axis by `angle` (to pick, among a symmetric shape's equivalent poses, the
/// one a task's frame conventions want).
pub fn turned(pose: &Isometry3<f64>, angle: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        pose.translation,
        pose.rotation * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), angle),
    )
}

/// Wraps an angle into (−period/2, period/2].
pub fn wrap(angle: f64, period: f64) -> f64 {
    let a = angle.rem_euclid(period);
    if a > period / 2.0 {
        a - period
    } else {
        a
    }
}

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

/// Writes a site's pose into a belief (position, and MuJoCo's row-major rotation matrix).
pub fn set_site_pose(belief: &mut SimState, site: usize, pose: &Isometry3<f64>) {
    belief.site_xpos[site] = pose.translation.vector.into();
    let r = pose.rotation.to_rotation_matrix();
    belief.site_xmat[site] = std::array::from_fn(|k| r[(k / 3, k % 3)]);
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

/// The centre of a shape's parts (their frames' mean position in the body's frame): where a body's
/// visible bulk lies relative to its origin, to start a fit of a body whose origin is off its geoms.
pub fn parts_centre(shape: &Shape) -> Vector3<f64> {
    shape
        .parts
        .iter()
        .map(|(p, _)| p.translation.vector)
        .sum::<Vector3<f64>>()
        / shape.parts.len().max(1) as f64
}

/// Initial poses of an upright body whose origin lies off its geoms: yawed at each of `yaws`, placed so
/// that its parts' centre (`parts_centre`) lies under the points' centroid, the origin at height `z`.
pub fn offset_upright_inits(
    shape: &Shape,
    points: &[Vector3<f64>],
    z: f64,
    yaws: &[f64],
) -> Vec<Isometry3<f64>> {
    let c = centroid(points);
    let local = parts_centre(shape);
    yaws.iter()
        .map(|&a| {
            let r = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), a);
            let mut o = c - r * local;
            o.z = z;
            Isometry3::from_parts(Translation3::from(o), r)
        })
        .collect()
}

/// A thin-walled body (a chest's or an oven's plates) fitted from a start inside it can settle with its
/// points on a wall's inner face, a local minimum a wall's thickness off. So from each of `inits` the body
/// is first posed as its hull (`Shape::hull`: one solid box, no inner faces, over `dof`), then its own
/// shape is fitted from there; and its shape is fitted from the start itself too (a nearly square hull
/// can settle a quarter turn off). Returns the fit of the shape whose points lie closest to it.
pub fn fit_walled(shape: &Shape, points: &[Vector3<f64>], inits: &[Isometry3<f64>], dof: Dof) -> Option<Fit> {
    let hull = shape.hull();
    inits
        .iter()
        .flat_map(|i| {
            [
                fit_shape(shape, points, fit_shape(&hull, points, *i, dof).pose, dof),
                fit_shape(shape, points, *i, dof),
            ]
        })
        .min_by(|a, b| a.rms.total_cmp(&b.rms))
}

/// The points of `geoms` in `seen`, or an error naming what could not be seen when fewer than `min`.
pub fn require_points(seen: &Seen<'_>, geoms: &[usize], min: usize, what: &str) -> Result<Vec<Vector3<f64>>> {
    let p = seen.points(geoms);
    enough_points(&p, min, what)?;
    Ok(p)
}

/// Fails, naming `what`, unless `pts` holds at least `min` points: the check of `require_points`, for points
/// already taken (balanced, or of one geom among several).
pub fn enough_points(pts: &[Vector3<f64>], min: usize, what: &str) -> Result<()> {
    if pts.len() < min {
        bail!("{} points of {what} (at least {min} needed)", pts.len());
    }
    Ok(())
}

/// Which of `candidates` (each a mean colour seen) is which of `expected` (the colours they were given, as
/// RGB albedo): the assignment over all permutations whose colours a common lighting (seen ≈ a + k·albedo
/// per channel pair, least squares) explains best. Returns, for each expected colour in order, the index of
/// its candidate. Needs as many candidates as expected colours, and at most 8.
pub fn match_colours(candidates: &[Vector3<f64>], expected: &[Vector3<f64>]) -> Option<Vec<usize>> {
    let n = expected.len();
    if candidates.len() != n || n == 0 || n > 8 {
        return None;
    }
    let mut best: Option<(f64, Vec<usize>)> = None;
    let mut perm: Vec<usize> = (0..n).collect();
    permutations(&mut perm, 0, &mut |p| {
        // Fit seen = a + k·albedo over every channel of every pair, then the residual.
        let pairs: Vec<(f64, f64)> = (0..n)
            .flat_map(|i| (0..3).map(move |c| (i, c)))
            .map(|(i, c)| (expected[i][c], candidates[p[i]][c]))
            .collect();
        let m = pairs.len() as f64;
        let (sx, sy) = pairs.iter().fold((0.0, 0.0), |(a, b), (x, y)| (a + x, b + y));
        let (mx, my) = (sx / m, sy / m);
        let sxx: f64 = pairs.iter().map(|(x, _)| (x - mx) * (x - mx)).sum();
        let sxy: f64 = pairs.iter().map(|(x, y)| (x - mx) * (y - my)).sum();
        let k = if sxx > 1e-12 { (sxy / sxx).max(0.0) } else { 0.0 };
        let a = my - k * mx;
        let res: f64 = pairs.iter().map(|(x, y)| (y - a - k * x).powi(2)).sum();
        if best.as_ref().is_none_or(|(b, _)| res < *b) {
            best = Some((res, p.to_vec()));
        }
    });
    best.map(|(_, p)| p)
}

fn permutations(v: &mut Vec<usize>, k: usize, f: &mut dyn FnMut(&[usize])) {
    if k == v.len() {
        f(v);
        return;
    }
    for i in k..v.len() {
        v.swap(k, i);
        permutations(v, k + 1, f);
        v.swap(k, i);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample_box(pose: &Isometry3<f64>, half: Vector3<f64>, faces: &[(usize, f64)]) -> Vec<Vector3<f64>> {
        // Points on the given faces (axis, sign) on a 10 × 10 grid each, from edge to edge: with two faces
        // seen, the face edges are all that pins the box along their common edge (a grid stopping 10% short
        // of the edges leaves it free to slide by that much, and the fit may land anywhere in it).
        let mut out = Vec::new();
        for &(axis, sign) in faces {
            let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
            for i in 0..10 {
                for j in 0..10 {
                    let mut p = Vector3::zeros();
                    p[axis] = sign * half[axis];
                    p[u] = half[u] * (-1.0 + 2.0 * i as f64 / 9.0);
                    p[v] = half[v] * (-1.0 + 2.0 * j as f64 / 9.0);
                    out.push(pose.transform_point(&p.into()).coords);
                }
            }
        }
        out
    }

    #[test]
    fn the_box_sdf_is_signed_distance() {
        let b = Primitive::Box {
            half: Vector3::new(0.1, 0.2, 0.3),
        };
        assert!((b.sdf(&Vector3::new(0.15, 0.0, 0.0)) - 0.05).abs() < 1e-12);
        assert!((b.sdf(&Vector3::new(0.0, 0.0, 0.0)) + 0.1).abs() < 1e-12);
        assert!((b.sdf(&Vector3::new(0.13, 0.24, 0.0)) - 0.05).abs() < 1e-12);
        let c = Primitive::Cylinder {
            radius: 0.05,
            half_length: 0.01,
        };
        assert!((c.sdf(&Vector3::new(0.0, 0.0, 0.03)) - 0.02).abs() < 1e-12);
        assert!((c.sdf(&Vector3::new(0.08, 0.0, 0.0)) - 0.03).abs() < 1e-12);
        let s = Primitive::Capsule {
            radius: 0.01,
            half_length: 0.1,
        };
        assert!((s.sdf(&Vector3::new(0.0, 0.0, 0.12)) - 0.01).abs() < 1e-12);
    }

    #[test]
    fn a_box_seen_from_two_sides_is_posed_to_a_tenth_of_a_millimetre() {
        let half = Vector3::new(0.19, 0.096, 0.064);
        let shape = Shape {
            parts: vec![(Isometry3::identity(), Primitive::Box { half })],
        };
        let truth = Isometry3::from_parts(
            Translation3::new(0.3, -0.2, 0.814),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.12),
        );
        // Top and one side only, as a camera in front sees it.
        let pts = sample_box(&truth, half, &[(2, 1.0), (0, -1.0)]);
        let fit = fit_best(
            &shape,
            &pts,
            &upright_inits(&pts, None, std::f64::consts::PI, 4),
            Dof::Upright,
        )
        .unwrap();
        let d = (fit.pose.translation.vector - truth.translation.vector).norm();
        assert!(d < 1e-4, "centre off by {d}");
        assert!(
            wrap(yaw_of(&fit.pose) - 0.12, std::f64::consts::PI).abs() < 1e-3,
            "yaw {}",
            yaw_of(&fit.pose)
        );
        // A full fit from a pose turned and shifted finds it too.
        let init = Isometry3::from_parts(
            Translation3::new(0.31, -0.19, 0.80),
            UnitQuaternion::from_euler_angles(0.05, -0.05, 0.2),
        );
        let full = fit_shape(&shape, &pts, init, Dof::Full);
        assert!(
            (full.pose.translation.vector - truth.translation.vector).norm() < 1e-4,
            "{:?}",
            full.pose
        );
    }

    #[test]
    fn a_sphere_cap_gives_the_centre() {
        let shape = Shape {
            parts: vec![(Isometry3::identity(), Primitive::Sphere { radius: 0.15 })],
        };
        let c = Vector3::new(0.2, 0.1, 0.9);
        // Only the quarter facing +x and up.
        let pts: Vec<Vector3<f64>> = (0..20)
            .flat_map(|i| (0..20).map(move |j| (i, j)))
            .map(|(i, j)| {
                let (th, ph) = (0.05 + 0.07 * i as f64, -0.7 + 0.07 * j as f64);
                c + 0.15 * Vector3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos())
            })
            .collect();
        let init = Isometry3::translation(pts[0].x, pts[0].y, pts[0].z);
        let fit = fit_shape(&shape, &pts, init, Dof::Translation);
        assert!((fit.pose.translation.vector - c).norm() < 1e-5);
    }

    #[test]
    fn colours_are_matched_under_a_common_lighting() {
        let albedo = [
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(0.0, 1.0, 0.0),
            Vector3::new(0.5, 0.0, 0.5),
        ];
        // Seen darker and with ambient light, in another order.
        let seen: Vec<Vector3<f64>> = [2, 0, 1]
            .iter()
            .map(|&i| albedo[i] * 0.6 + Vector3::repeat(0.1))
            .collect();
        assert_eq!(match_colours(&seen, &albedo), Some(vec![1, 2, 0]));
    }

    #[test]
    fn wrap_keeps_angles_in_the_period() {
        assert!((wrap(3.0, std::f64::consts::PI) - (3.0 - std::f64::consts::PI)).abs() < 1e-12);
        assert!((wrap(-0.2, std::f64::consts::FRAC_PI_2) + 0.2).abs() < 1e-12);
    }
}
