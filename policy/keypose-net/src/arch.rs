//! The network's shape: its hyper-parameters, its input (`InputSpec`: cameras, workspace bounds, points)
//! and its vocabulary (`Arch`, stored as JSON in every weights file), every parameter by name with its shape
//! (`Arch::params`), and the seeded initialisation. Names follow the module tree (`point.in.weight`,
//! `block.1.global.weight`, `rot.left.out.bias`), so a PyTorch user can load the weights by name. A linear
//! layer's weight is [in, out] (`y = x·W + b`); an embedding's [entries, dim].

use nn::ParamSpec;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// The format name written in every weights file's metadata; a file without it is refused.
pub const FORMAT: &str = "harness-keypose-net/1";

/// What the network sees of an observation: the back-projected points of these cameras inside the
/// workspace box, reduced to `points` points on a voxel grid, coarser in the table's layer
/// (`input::sample_points`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InputSpec {
    pub cameras: Vec<String>,
    /// The workspace box, world frame (m): [min, max].
    pub bounds: [[f32; 3]; 2],
    /// Points per observation.
    pub points: usize,
    /// Side of the voxel grid's cells (m): one point (the mean of the cell's) per occupied cell.
    pub voxel: f32,
    /// Points below this height (m) are the table's layer, on a grid of `floor_voxel` cells: the table would
    /// otherwise fill most cells.
    pub floor: f32,
    pub floor_voxel: f32,
}

impl Default for InputSpec {
    fn default() -> InputSpec {
        InputSpec {
            cameras: ["front", "wrist_left", "wrist_right"].map(String::from).to_vec(),
            // The executor's workspace (`ControlConfig::default`: x −0.25…0.75, y ±0.65, z 0.752…1.752) with
            // the table's top (z 0.752) and 1.2 cm below it.
            bounds: [[-0.25, -0.65, 0.74], [0.75, 0.65, 1.75]],
            points: 1024,
            voxel: 0.01,
            // 1 cm above the table's top.
            floor: 0.762,
            floor_voxel: 0.04,
        }
    }
}

/// The network's hyper-parameters, input and vocabulary, stored in the weights file's metadata (`arch`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Arch {
    /// Width of the per-point features.
    pub width: usize,
    /// Width of the context vector (instruction, proprioception, keyframe index).
    pub context: usize,
    /// Width of a word's embedding and of the keyframe index's.
    pub word_dim: usize,
    pub step_dim: usize,
    /// Keyframe indices from this one on share its embedding.
    pub max_step: usize,
    /// Global-feature blocks after the FiLM layer.
    pub blocks: usize,
    /// Frequencies of the points' Fourier features (sin, cos of 2^k·π·x, k < fourier).
    pub fourier: usize,
    /// Width of the rotation and gripper heads.
    pub head: usize,
    pub input: InputSpec,
    /// The instructions' words (lower case); entry 0 of the embedding is the unknown word.
    pub vocabulary: Vec<String>,
}

impl Default for Arch {
    fn default() -> Arch {
        Arch {
            width: 128,
            context: 64,
            word_dim: 32,
            step_dim: 16,
            max_step: 24,
            blocks: 2,
            fourier: 5,
            head: 64,
            input: InputSpec::default(),
            vocabulary: Vec::new(),
        }
    }
}

/// Proprioception values: 3 keyframes × 2 arms × [x, y, z, qx, qy, qz, qw, open].
pub const PROPRIO: usize = 48;
/// Per point and arm, the head's outputs: a score logit and a 3-D offset.
pub const POINT_OUT: usize = 2 * 4;
/// Per arm, the rotation head's outputs: the 6-D rotation (the matrix's first two columns) and the
/// gripper-open logit.
pub const ROT_OUT: usize = 7;
pub const ARMS: [&str; 2] = ["left", "right"];

fn linear(out: &mut Vec<ParamSpec>, prefix: &str, cin: usize, cout: usize, bias: bool) {
    out.push(ParamSpec {
        name: format!("{prefix}.weight"),
        shape: vec![cin, cout],
        fan_in: cin,
    });
    if bias {
        out.push(ParamSpec {
            name: format!("{prefix}.bias"),
            shape: vec![cout],
            fan_in: 0,
        });
    }
}

impl Arch {
    /// Features per point: normalised xyz, its Fourier features, RGB, and its offsets to both grippers.
    pub fn point_features(&self) -> usize {
        3 + 6 * self.fourier + 3 + 6
    }

    /// Entries of the word embedding: the unknown word, then the vocabulary.
    pub fn words(&self) -> usize {
        self.vocabulary.len() + 1
    }
}

impl nn::Architecture for Arch {
    const FORMAT: &'static str = FORMAT;
    const KIND: &'static str = "keypose-policy";
    const WRITER: &'static str = "harness train-policy";

    /// Every parameter in a fixed order (the order of initialisation and of the weights file).
    fn params(&self) -> Vec<ParamSpec> {
        let mut p = Vec::new();
        let (c, k) = (self.width, self.context);
        p.push(ParamSpec {
            name: "ctx.words.weight".into(),
            shape: vec![self.words(), self.word_dim],
            fan_in: 0,
        });
        p.push(ParamSpec {
            name: "ctx.step.weight".into(),
            shape: vec![self.max_step + 1, self.step_dim],
            fan_in: 0,
        });
        linear(&mut p, "ctx.in", self.word_dim + self.step_dim + PROPRIO, k, true);
        linear(&mut p, "ctx.out", k, k, true);
        linear(&mut p, "point.in", self.point_features(), c, true);
        linear(&mut p, "point.mid", c, c, true);
        linear(&mut p, "point.film", k, 2 * c, true);
        for b in 0..self.blocks {
            linear(&mut p, &format!("block.{b}.point"), c, c, true);
            linear(&mut p, &format!("block.{b}.global"), c, c, false);
            linear(&mut p, &format!("block.{b}.ctx"), k, c, false);
            linear(&mut p, &format!("block.{b}.out"), c, c, true);
        }
        linear(&mut p, "head.point", c, c, true);
        linear(&mut p, "head.out", c, POINT_OUT, true);
        for arm in ARMS {
            linear(&mut p, &format!("rot.{arm}.in"), 2 * c + k, self.head, true);
            linear(&mut p, &format!("rot.{arm}.out"), self.head, ROT_OUT, true);
        }
        p
    }
}

/// The initial values, in `params` order: linear weights He-uniform from ChaCha8(seed), embeddings
/// uniform in ±0.1, biases 0; the output layers (`head.out`, `rot.*.out`) scaled by 0.1, so the first scores
/// are nearly uniform and the first offsets small.
pub fn init_values(arch: &Arch, seed: u64) -> Vec<(ParamSpec, Vec<f32>)> {
    use rand::Rng;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    nn::Architecture::params(arch)
        .into_iter()
        .map(|p| {
            let n = p.numel();
            let v = if p.name.ends_with(".bias") {
                vec![0.0; n]
            } else if p.fan_in == 0 {
                (0..n).map(|_| rng.random_range(-0.1f32..0.1)).collect()
            } else {
                let mut v = nn::params::he_uniform(&mut rng, p.fan_in, n);
                if p.name == "head.out.weight"
                    || p.name.ends_with(".out.weight") && p.name.starts_with("rot.")
                {
                    v.iter_mut().for_each(|x| *x *= 0.1);
                }
                v
            };
            (p, v)
        })
        .collect()
}
