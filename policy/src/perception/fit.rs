//! The fitting solver: an object's shape posed on its segmented, back-projected points by
//! Levenberg–Marquardt on the points' signed distances to the shape (a Huber loss, so a few points of a
//! shape the primitives model loosely do not pull the pose), over the degrees of freedom the caller frees
//! (a translation for a sphere, position and yaw for an object resting on the table, the full pose for a
//! held or tilted one). Every point a camera sees lies on the object's surface, so a partly occluded object
//! still constrains its pose through the faces that are visible: no centroid of visible points is taken as
//! a centre.

use super::shapes::{parts_centre, Shape};
use super::view::{thin, MAX_FIT_POINTS};
use nalgebra::{DMatrix, DVector, Isometry3, Translation3, UnitQuaternion, Vector3};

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

/// Huber threshold of the fits (metres): residuals beyond it count linearly.
pub(crate) const HUBER: f64 = 0.004;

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::perception::colour::match_colours;
    use crate::perception::shapes::Primitive;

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
