//! The observation and action contract shared by the external-policy adapters (in-process Python and the
//! openpi websocket client): one list of named arrays for the observation, one parser for what comes back.
//! docs/policy-interface.md's observation table documents exactly what `encode_observation` produces.

use contract::{Action, ArmKeypose, Observation, PolicyError};

/// Element type of an array, with numpy's dtype string (`np.dtype(s)` round-trips it).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DType {
    U8,
    I32,
    F32,
    F64,
}

impl DType {
    pub fn numpy(self) -> &'static str {
        match self {
            DType::U8 => "|u1",
            DType::I32 => "<i4",
            DType::F32 => "<f4",
            DType::F64 => "<f8",
        }
    }
    pub fn from_numpy(s: &str) -> Option<DType> {
        match s {
            "|u1" | "<u1" | "u1" | "uint8" => Some(DType::U8),
            "<i4" | "i4" | "int32" => Some(DType::I32),
            "<f4" | "f4" | "float32" => Some(DType::F32),
            "<f8" | "f8" | "float64" => Some(DType::F64),
            _ => None,
        }
    }
    pub fn size(self) -> usize {
        match self {
            DType::U8 => 1,
            DType::I32 | DType::F32 => 4,
            DType::F64 => 8,
        }
    }
}

/// A dense, C-ordered, little-endian array.
#[derive(Clone, Debug, PartialEq)]
pub struct Array {
    pub dtype: DType,
    pub shape: Vec<usize>,
    pub data: Vec<u8>,
}

impl Array {
    /// Concatenates the raw bytes of per-camera slices: one memcpy each (the wire format is little-endian,
    /// as are the machines this runs on).
    fn concat<'a, T: bytemuck::Pod>(
        dtype: DType,
        shape: Vec<usize>,
        parts: impl Iterator<Item = &'a [T]>,
    ) -> Array {
        let mut data = Vec::with_capacity(shape.iter().product::<usize>() * dtype.size());
        parts.for_each(|p| data.extend_from_slice(bytemuck::cast_slice(p)));
        Array { dtype, shape, data }
    }
    pub fn f32(shape: Vec<usize>, v: &[f32]) -> Array {
        Self::concat(DType::F32, shape, std::iter::once(v))
    }
    pub fn f64(shape: Vec<usize>, v: &[f64]) -> Array {
        Self::concat(DType::F64, shape, std::iter::once(v))
    }
    /// The values as f64, whatever the dtype.
    pub fn to_f64(&self) -> Vec<f64> {
        let s = self.dtype.size();
        self.data
            .chunks_exact(s)
            .map(|c| match self.dtype {
                DType::U8 => c[0] as f64,
                DType::I32 => i32::from_le_bytes(c.try_into().unwrap()) as f64,
                DType::F32 => f32::from_le_bytes(c.try_into().unwrap()) as f64,
                DType::F64 => f64::from_le_bytes(c.try_into().unwrap()),
            })
            .collect()
    }
}

/// One observation field.
#[derive(Clone, Debug, PartialEq)]
pub enum Field {
    Array(Array),
    Str(String),
    Int(i64),
    StrList(Vec<String>),
}

/// The observation as named fields, in a fixed order (the observation table of docs/policy-interface.md).
pub fn encode_observation(obs: &Observation) -> Vec<(String, Field)> {
    let v = obs.cameras.len();
    let (h, w) = obs.cameras.first().map(|c| (c.height, c.width)).unwrap_or((0, 0));
    let cams = &obs.cameras;
    let proprio: Vec<f64> = obs
        .proprio
        .iter()
        .flat_map(|t| t.iter().flat_map(|a| a.to_vec8()))
        .collect();
    let fixed = vec![
        (
            "rgb",
            Field::Array(Array::concat(
                DType::U8,
                vec![v, h, w, 3],
                cams.iter().map(|c| c.rgb.as_slice()),
            )),
        ),
        (
            "depth",
            Field::Array(Array::concat(
                DType::F32,
                vec![v, h, w],
                cams.iter().map(|c| c.depth.as_slice()),
            )),
        ),
        (
            "pcd",
            Field::Array(Array::concat(
                DType::F32,
                vec![v, h, w, 3],
                cams.iter().map(|c| c.point_cloud.as_slice()),
            )),
        ),
        (
            "intrinsics",
            Field::Array(Array::concat(
                DType::F64,
                vec![v, 3, 3],
                cams.iter().map(|c| c.intrinsics.as_slice()),
            )),
        ),
        (
            "extrinsics",
            Field::Array(Array::concat(
                DType::F64,
                vec![v, 4, 4],
                cams.iter().map(|c| c.extrinsics.as_slice()),
            )),
        ),
        (
            "camera_names",
            Field::StrList(cams.iter().map(|c| c.name.clone()).collect()),
        ),
        ("proprio", Field::Array(Array::f64(vec![3, 2, 8], &proprio))),
        ("instruction", Field::Str(obs.instruction.clone())),
        ("task", Field::Str(obs.task.clone())),
        ("variation", Field::Int(obs.variation as i64)),
        ("episode", Field::Int(obs.episode as i64)),
        ("step", Field::Int(obs.step as i64)),
    ];
    let mut out: Vec<(String, Field)> = fixed.into_iter().map(|(k, f)| (k.to_string(), f)).collect();
    // Depth-corruption masks (`--depth-corruption`): one (V,H,W) uint8 array per mask name, 1 where that
    // model removed or altered the pixel; a camera without that mask contributes zeros.
    let mut mask_names: Vec<&str> = Vec::new();
    for m in cams.iter().flat_map(|c| &c.masks) {
        if !mask_names.contains(&m.name.as_str()) {
            mask_names.push(&m.name);
        }
    }
    for name in mask_names {
        let mut data = Vec::with_capacity(v * h * w);
        for c in cams {
            match c.mask(name) {
                Some(px) => data.extend(px.iter().map(|&b| b as u8)),
                None => data.resize(data.len() + h * w, 0),
            }
        }
        out.push((
            format!("mask_{name}"),
            Field::Array(Array {
                dtype: DType::U8,
                shape: vec![v, h, w],
                data,
            }),
        ));
    }
    if cams.iter().all(|c| !c.segmentation.is_empty()) && v > 0 {
        out.push((
            "segmentation".into(),
            Field::Array(Array::concat(
                DType::I32,
                vec![v, h, w],
                cams.iter().map(|c| c.segmentation.as_slice()),
            )),
        ));
    }
    out
}

/// Tolerated deviation of a returned quaternion from unit norm before it is called invalid rather than
/// normalised (the executor normalises and notes anything off by more than 1e-3).
const QUAT_NORM_MIN: f64 = 1e-6;

fn bad(msg: String) -> PolicyError {
    PolicyError::Failed(format!("invalid action: {msg}"))
}

/// Parses an action array: (2, 8) or (2, 9) for (left, right) × [x, y, z, qx, qy, qz, qw, open(,
/// ignore_collisions)]; `open` and `ignore_collisions` are true above 0.5.
pub fn action_from_array(shape: &[usize], values: &[f64]) -> Result<Action, PolicyError> {
    let cols = match shape {
        [2, c @ (8 | 9)] => *c,
        _ => return Err(bad(format!("expected an array of shape (2, 8) or (2, 9) for (left, right) × [x, y, z, qx, qy, qz, qw, open(, ignore_collisions)], got shape {shape:?}"))),
    };
    if values.len() != 2 * cols {
        return Err(bad(format!("shape {shape:?} but {} values", values.len())));
    }
    let row = |r: usize| -> Result<ArmKeypose, PolicyError> {
        let v = &values[r * cols..(r + 1) * cols];
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(bad(format!(
                "non-finite value {} at [{r}, {i}] ({} arm)",
                v[i],
                ["left", "right"][r]
            )));
        }
        let q = [v[3], v[4], v[5], v[6]];
        if q.iter().map(|x| x * x).sum::<f64>().sqrt() < QUAT_NORM_MIN {
            return Err(bad(format!(
                "zero quaternion for the {} arm",
                ["left", "right"][r]
            )));
        }
        Ok(ArmKeypose {
            position: [v[0], v[1], v[2]],
            quat_xyzw: q,
            gripper_open: v[7] > 0.5,
            ignore_collisions: cols == 9 && v[8] > 0.5,
        })
    };
    Ok(Action {
        left: row(0)?,
        right: row(1)?,
    })
}

/// Parses the named-field form: `position` (2,3), `quat_xyzw` (2,4), `gripper_open` (2,), optional
/// `ignore_collisions` (2,); `get` looks a field up as (shape, values).
/// Looks a named field up as (shape, values as f64).
pub type FieldLookup<'a> = dyn Fn(&str) -> Option<(Vec<usize>, Vec<f64>)> + 'a;

pub fn action_from_fields(get: &FieldLookup<'_>) -> Result<Action, PolicyError> {
    let field = |name: &str, n: usize| -> Result<Option<Vec<f64>>, PolicyError> {
        match get(name) {
            None => Ok(None),
            Some((shape, v)) if v.len() == 2 * n && (shape == [2, n] || (n == 1 && shape == [2])) => {
                Ok(Some(v))
            }
            Some((shape, _)) => Err(bad(format!(
                "field `{name}` must have shape (2, {n}) for (left, right), got {shape:?}"
            ))),
        }
    };
    let need = |name: &str, n: usize| {
        field(name, n)?.ok_or_else(|| bad(format!("missing field `{name}` (expected position, quat_xyzw, gripper_open[, ignore_collisions], or an array)")))
    };
    let p = need("position", 3)?;
    let q = need("quat_xyzw", 4)?;
    let g = need("gripper_open", 1)?;
    let ic = field("ignore_collisions", 1)?.unwrap_or(vec![0.0, 0.0]);
    let mut flat = Vec::with_capacity(18);
    for r in 0..2 {
        flat.extend_from_slice(&p[r * 3..r * 3 + 3]);
        flat.extend_from_slice(&q[r * 4..r * 4 + 4]);
        flat.push(g[r]);
        flat.push(ic[r]);
    }
    action_from_array(&[2, 9], &flat)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arrays_and_fields_parse_alike() {
        let v = [
            0.3, 0.2, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.3, -0.2, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0,
        ];
        let a = action_from_array(&[2, 8], &v).unwrap();
        assert!(a.left.gripper_open && !a.right.gripper_open);
        let get = |k: &str| -> Option<(Vec<usize>, Vec<f64>)> {
            match k {
                "position" => Some((vec![2, 3], vec![0.3, 0.2, 1.0, 0.3, -0.2, 1.0])),
                "quat_xyzw" => Some((vec![2, 4], vec![1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0])),
                "gripper_open" => Some((vec![2], vec![1.0, 0.0])),
                _ => None,
            }
        };
        assert_eq!(action_from_fields(&get).unwrap(), a);
    }

    #[test]
    fn bad_actions_have_precise_reasons() {
        let e = action_from_array(&[3, 8], &[0.0; 24]).unwrap_err().to_string();
        assert!(
            e.contains("shape (2, 8) or (2, 9)") && e.contains("[3, 8]"),
            "{e}"
        );
        let mut v = [0.0; 16];
        v[3] = 1.0;
        v[11] = 1.0;
        v[9] = f64::NAN;
        let e = action_from_array(&[2, 8], &v).unwrap_err().to_string();
        assert!(
            e.contains("non-finite") && e.contains("[1, 1]") && e.contains("right"),
            "{e}"
        );
    }
}
