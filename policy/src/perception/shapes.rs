//! The shapes of the objects the estimators fit: each geom's primitive (from the scene's model, as a real
//! system knows its objects' CAD models), their union, and its signed distance.

use anyhow::{bail, Result};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use scenes::{ModelInfo, ObjKind, GEOM_BOX, GEOM_CAPSULE, GEOM_CYLINDER, GEOM_SPHERE};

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
