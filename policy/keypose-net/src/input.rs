//! What the network is given of an observation (`Input`): a fixed number of coloured points, the
//! proprioception history, the instruction and the keyframe index; and a training sample (`Sample`): an
//! input with the keypose the expert commanded. The same function (`Input::of_observation`) makes the input
//! of a run's observation and of a dataset row, so the network trains on what it is later shown.
//!
//! **Points.** The world-frame points of `InputSpec::cameras` (back-projected from their depth) inside the
//! workspace box go into a voxel grid of `voxel` cells (`floor_voxel` cells below the height `floor`: the
//! table's layer, which would otherwise fill most cells); each occupied cell gives one point, the mean of
//! its points' positions and colours. Of more cells than `points`, those of the smallest hash of their cell
//! index (SplitMix64) are kept: a fixed pseudo-random choice that is spatially uniform, and the same cell
//! is kept or dropped whatever else is in view. Of fewer cells, the cells repeat in order. Nothing depends
//! on a random state: the same views give the same points.

use crate::arch::{Arch, InputSpec};
use crate::geometry::YawShift;
use contract::{CameraObservation, Observation};
use serde::{Deserialize, Serialize};

/// One observation as the network sees it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Input {
    /// World frame (m), `InputSpec::points` of them.
    pub points: Vec<[f32; 3]>,
    pub colors: Vec<[u8; 3]>,
    /// Keyframes k−2, k−1, k × arms (left, right) × [x, y, z, qx, qy, qz, qw, open], as 3DFA's rows.
    pub proprio: [[[f32; 8]; 2]; 3],
    pub instruction: String,
    /// The keyframe index (`Observation::step`).
    pub step: u32,
}

/// A training example: the input and, per arm (left, right), the keypose to predict as
/// [x, y, z, qx, qy, qz, qw, open].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    pub task: String,
    pub input: Input,
    pub target: [[f32; 8]; 2],
}

/// An observation's points (world frame, m) and their colours.
pub type Points = (Vec<[f32; 3]>, Vec<[u8; 3]>);

/// SplitMix64's finaliser: the hash that orders the voxel cells.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The points and colours of `views` (in `spec.cameras` order) as the module's doc describes; an error when
/// no point of any view is inside the workspace.
pub fn sample_points(views: &[&CameraObservation], spec: &InputSpec) -> Result<Points, String> {
    let [lo, hi] = spec.bounds;
    let grid =
        |side: f32| -> [u64; 3] { std::array::from_fn(|k| ((hi[k] - lo[k]) / side).ceil().max(1.0) as u64) };
    let (cells, floor_cells) = (grid(spec.voxel), grid(spec.floor_voxel));
    // A point's cell: its index on the fine grid, or on the floor's grid with the top bit set.
    let cell_of = |p: &[f32; 3]| -> u64 {
        let (side, n, flag) = if p[2] < spec.floor {
            (spec.floor_voxel, floor_cells, 1u64 << 63)
        } else {
            (spec.voxel, cells, 0)
        };
        let c: [u64; 3] = std::array::from_fn(|k| (((p[k] - lo[k]) / side) as u64).min(n[k] - 1));
        flag | ((c[0] * n[1] + c[1]) * n[2] + c[2])
    };
    // Each view's points: its own point cloud, or back-projected here for a view that has none.
    let clouds: Vec<std::borrow::Cow<'_, [[f32; 3]]>> = views
        .iter()
        .map(|view| {
            if view.point_cloud.len() == view.depth.len() {
                std::borrow::Cow::Borrowed(&view.point_cloud[..])
            } else {
                let mut copy = (*view).clone();
                copy.compute_point_cloud();
                std::borrow::Cow::Owned(copy.point_cloud)
            }
        })
        .collect();
    // (cell, view, pixel): sorted, each cell's points are summed in one fixed order.
    let mut hits: Vec<(u64, u32, u32)> = Vec::new();
    for (v, cloud) in clouds.iter().enumerate() {
        for (i, p) in cloud.iter().enumerate() {
            if !(0..3).all(|k| p[k] >= lo[k] && p[k] < hi[k]) {
                continue; // NaN (no depth) fails the comparison too
            }
            hits.push((cell_of(p), v as u32, i as u32));
        }
    }
    if hits.is_empty() {
        return Err(format!(
            "no point of the views {} is inside the workspace {:?}…{:?}",
            spec.cameras.join(", "),
            lo,
            hi
        ));
    }
    hits.sort_unstable();
    // (cell, position sum, colour sum, count)
    let mut voxels: Vec<(u64, [f64; 3], [u32; 3], u32)> = Vec::new();
    for &(cell, v, i) in &hits {
        let p = clouds[v as usize][i as usize];
        let rgb = views[v as usize]
            .rgb
            .get(3 * i as usize..3 * i as usize + 3)
            .unwrap_or(&[0, 0, 0]);
        if voxels.last().is_none_or(|l| l.0 != cell) {
            voxels.push((cell, [0.0; 3], [0; 3], 0));
        }
        let last = voxels.last_mut().unwrap();
        for k in 0..3 {
            last.1[k] += p[k] as f64;
            last.2[k] += rgb[k] as u32;
        }
        last.3 += 1;
    }
    if voxels.len() > spec.points {
        voxels.sort_by_key(|v| (mix(v.0), v.0));
        voxels.truncate(spec.points);
        voxels.sort_by_key(|v| v.0);
    }
    let (mut points, mut colors) = (Vec::with_capacity(spec.points), Vec::with_capacity(spec.points));
    for k in 0..spec.points {
        let (_, s, c, n) = voxels[k % voxels.len()];
        points.push(s.map(|x| (x / n as f64) as f32));
        colors.push(c.map(|x| ((x as f64 / n as f64).round()) as u8));
    }
    Ok((points, colors))
}

impl Input {
    /// The network's input of an observation: its views named in `spec.cameras` (an error names one that is
    /// missing), proprioception, instruction and step.
    pub fn of_observation(obs: &Observation, spec: &InputSpec) -> Result<Input, String> {
        let views = spec
            .cameras
            .iter()
            .map(|name| {
                obs.cameras.iter().find(|c| &c.name == name).ok_or_else(|| {
                    format!(
                        "the observation has no `{name}` view (it has: {}); the model was trained on {} (run with \
                         --cameras {})",
                        obs.cameras
                            .iter()
                            .map(|c| c.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", "),
                        spec.cameras.join(", "),
                        spec.cameras.join(",")
                    )
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let (points, colors) = sample_points(&views, spec)?;
        Ok(Input {
            points,
            colors,
            proprio: obs.proprio.map(|t| t.map(|a| a.to_vec8().map(|v| v as f32))),
            instruction: obs.instruction.clone(),
            step: obs.step,
        })
    }
}

/// An instruction's words: lower case, split at every character that is not a letter or a digit.
pub fn words(instruction: &str) -> Vec<String> {
    instruction
        .to_lowercase()
        .split(|c: char| !c.is_alphanumeric())
        .filter(|w| !w.is_empty())
        .map(String::from)
        .collect()
}

/// The vocabulary of a set of instructions: their words, sorted, each once.
pub fn vocabulary<'a>(instructions: impl IntoIterator<Item = &'a str>) -> Vec<String> {
    let set: std::collections::BTreeSet<String> = instructions.into_iter().flat_map(words).collect();
    set.into_iter().collect()
}

/// The embedding rows of an instruction's words (0: a word the vocabulary lacks); [0] for no word.
pub fn tokens(arch: &Arch, instruction: &str) -> Vec<usize> {
    let t: Vec<usize> = words(instruction)
        .iter()
        .map(|w| arch.vocabulary.binary_search(w).map_or(0, |i| i + 1))
        .collect();
    if t.is_empty() {
        vec![0]
    } else {
        t
    }
}

/// The same scene turned and shifted (`YawShift`): points, proprioception and, of a sample, the targets.
pub fn transform_input(input: &Input, t: &YawShift) -> Input {
    Input {
        points: input
            .points
            .iter()
            .map(|p| t.point(p.map(|v| v as f64)).map(|v| v as f32))
            .collect(),
        colors: input.colors.clone(),
        proprio: input.proprio.map(|k| k.map(|a| turned_pose(&a, t))),
        instruction: input.instruction.clone(),
        step: input.step,
    }
}

impl Sample {
    pub fn transformed(&self, t: &YawShift) -> Sample {
        Sample {
            task: self.task.clone(),
            input: transform_input(&self.input, t),
            target: self.target.map(|a| turned_pose(&a, t)),
        }
    }
}

/// A pose [x, y, z, qx, qy, qz, qw, open] turned and shifted.
fn turned_pose(v: &[f32; 8], t: &YawShift) -> [f32; 8] {
    let p = t.point([v[0] as f64, v[1] as f64, v[2] as f64]);
    let q = t.quat([v[3] as f64, v[4] as f64, v[5] as f64, v[6] as f64]);
    [
        p[0] as f32,
        p[1] as f32,
        p[2] as f32,
        q[0] as f32,
        q[1] as f32,
        q[2] as f32,
        q[3] as f32,
        v[7],
    ]
}
