//! The network's forward pass over named parameter tensors (`Params`), its loss, and the keyposes read
//! from its outputs.
//!
//! After Act3D / 3D Diffuser Actor / PerAct: a position is chosen among the scene's points and refined,
//! not regressed from a global feature.
//! - **Context** (per observation): the mean of the instruction's word embeddings, the keyframe index's
//!   embedding and the proprioception (positions normalised to the workspace box), through two ReLU layers.
//! - **Points**: per point [normalised xyz, its Fourier features, RGB, its offsets to both grippers] through
//!   two layers; the second is FiLM-modulated by the context (`h·(1 + γ) + β`). Then `blocks` blocks, each
//!   mixing into every point the max-pool over the points and the context (`relu(W_p·h + W_g·max h + W_c·ctx)`)
//!   and adding a layer's output to the features (residual).
//! - **Position head** (per point): a score logit and a 3-D offset per arm. Prediction: the arm's
//!   best-scoring point plus its offset.
//! - **Rotation and gripper head** (per arm): on [the points' features pooled with the arm's score softmax,
//!   the max-pool, the context], the 6-D rotation and the gripper-open logit.
//!
//! **Loss** (per sample, summed over both arms): the cross-entropy of the score softmax against soft labels
//! ∝ exp(−d²/2σ²) of each point's distance d to the target position; the L1 (in cm) of the offset against
//! (target − point), weighted by the labels; the L1 of the 6-D rotation against the target's; the binary
//! cross-entropy of the gripper logit. Each weighted by the training's config.

use crate::arch::{Arch, ARMS, POINT_OUT, PROPRIO};
use crate::geometry::{quat_from_6d, quat_to_6d};
use crate::input::{tokens, Input};
use burn_tensor::activation::{log_sigmoid, log_softmax, relu, softmax};
use burn_tensor::{Device, Tensor};
use std::collections::BTreeMap;

/// Metres per unit of the offset head's output.
pub const OFFSET_SCALE: f32 = 0.1;
/// Metres per unit of the gripper offsets in the point features.
const RELATIVE_SCALE: f32 = 0.5;

/// The network's parameters by name: matrices (linear weights [in, out], embeddings) and biases.
#[derive(Clone, Debug)]
pub struct Params {
    pub arch: Arch,
    pub matrices: BTreeMap<String, Tensor<2>>,
    pub biases: BTreeMap<String, Tensor<1>>,
}

/// A batch of inputs as tensors.
pub struct Batch {
    pub b: usize,
    pub n: usize,
    /// [B·N, point_features]
    pub features: Tensor<2>,
    /// [B, words]: each word's share of its instruction (a row sums to 1).
    pub words: Tensor<2>,
    /// [B, max_step + 1]: one-hot.
    pub step: Tensor<2>,
    /// [B, 48]
    pub proprio: Tensor<2>,
}

/// The network's outputs of a batch.
pub struct Outputs {
    /// [B, N, 2]: per point and arm, the score logit.
    pub scores: Tensor<3>,
    /// [B, N, 6]: per point, each arm's offset (in `OFFSET_SCALE` units).
    pub offsets: Tensor<3>,
    /// [B, 2, 7]: per arm the 6-D rotation and the gripper-open logit.
    pub heads: Tensor<3>,
}

/// What a batch's loss compares against.
pub struct Targets {
    /// [B, N, 2]: per arm, the soft labels (a distribution over the points).
    pub labels: Tensor<3>,
    /// [B, N, 6]: the labels repeated per coordinate.
    pub label_weights: Tensor<3>,
    /// [B, N, 6]: per arm, (target − point) in `OFFSET_SCALE` units.
    pub offsets: Tensor<3>,
    /// [B, 2, 6]
    pub rotations: Tensor<3>,
    /// [B, 2, 1]: 1 open.
    pub open: Tensor<3>,
}

/// The weights of the loss's terms and the labels' σ.
#[derive(Clone, Copy, Debug)]
pub struct LossWeights {
    pub sigma: f32,
    pub offset: f32,
    pub rotation: f32,
    pub gripper: f32,
}

fn t2(v: Vec<f32>, shape: [usize; 2], device: &Device) -> Tensor<2> {
    nn::params::tensor(v, &shape, device)
}
fn t3(v: Vec<f32>, shape: [usize; 3], device: &Device) -> Tensor<3> {
    nn::params::tensor(v, &shape, device)
}

/// A position normalised to the workspace box: [−1, 1] inside.
fn normalised(p: &[f32], bounds: &[[f32; 3]; 2]) -> [f32; 3] {
    std::array::from_fn(|k| 2.0 * (p[k] - bounds[0][k]) / (bounds[1][k] - bounds[0][k]) - 1.0)
}

/// The inputs as tensors (`Batch`), their features computed here.
pub fn batch(arch: &Arch, inputs: &[&Input], device: &Device) -> Batch {
    let (b, n, f) = (inputs.len(), arch.input.points, arch.point_features());
    let bounds = &arch.input.bounds;
    let mut features = Vec::with_capacity(b * n * f);
    let mut words = vec![0f32; b * arch.words()];
    let mut step = vec![0f32; b * (arch.max_step + 1)];
    let mut proprio = Vec::with_capacity(b * PROPRIO);
    for (i, input) in inputs.iter().enumerate() {
        assert_eq!(input.points.len(), n, "an input of another number of points");
        let grippers = [input.proprio[2][0], input.proprio[2][1]];
        for (p, c) in input.points.iter().zip(&input.colors) {
            let u = normalised(p, bounds);
            features.extend_from_slice(&u);
            for k in 0..arch.fourier {
                let w = std::f32::consts::PI * (1u32 << k) as f32;
                for x in u {
                    features.push((w * x).sin());
                    features.push((w * x).cos());
                }
            }
            features.extend(c.iter().map(|&v| v as f32 / 255.0 - 0.5));
            for g in &grippers {
                features.extend((0..3).map(|k| (p[k] - g[k]) / RELATIVE_SCALE));
            }
        }
        let t = tokens(arch, &input.instruction);
        for &w in &t {
            words[i * arch.words() + w] += 1.0 / t.len() as f32;
        }
        step[i * (arch.max_step + 1) + (input.step as usize).min(arch.max_step)] = 1.0;
        for arms in &input.proprio {
            for a in arms {
                proprio.extend_from_slice(&normalised(&a[..3], bounds));
                proprio.extend_from_slice(&a[3..8]);
            }
        }
    }
    Batch {
        b,
        n,
        features: t2(features, [b * n, f], device),
        words: t2(words, [b, arch.words()], device),
        step: t2(step, [b, arch.max_step + 1], device),
        proprio: t2(proprio, [b, PROPRIO], device),
    }
}

/// The targets of a batch of inputs (after any augmentation) and their keyposes per arm.
pub fn targets(inputs: &[&Input], keyposes: &[[[f32; 8]; 2]], sigma: f32, device: &Device) -> Targets {
    let b = inputs.len();
    let n = inputs.first().map_or(0, |i| i.points.len());
    let (mut labels, mut weights, mut offsets) = (
        Vec::with_capacity(b * n * 2),
        Vec::with_capacity(b * n * 6),
        Vec::with_capacity(b * n * 6),
    );
    let (mut rotations, mut open) = (Vec::with_capacity(b * 12), Vec::with_capacity(b * 2));
    for (input, target) in inputs.iter().zip(keyposes) {
        // Per arm: −d²/2σ², then a softmax over the points (stable: minus the largest).
        let logits: Vec<[f32; 2]> = input
            .points
            .iter()
            .map(|p| {
                std::array::from_fn(|a| {
                    let d2: f32 = (0..3).map(|k| (p[k] - target[a][k]).powi(2)).sum();
                    -d2 / (2.0 * sigma * sigma)
                })
            })
            .collect();
        let q: Vec<[f32; 2]> = {
            let max: [f32; 2] =
                std::array::from_fn(|a| logits.iter().map(|l| l[a]).fold(f32::NEG_INFINITY, f32::max));
            let e: Vec<[f32; 2]> = logits
                .iter()
                .map(|l| std::array::from_fn(|a| (l[a] - max[a]).exp()))
                .collect();
            let sum: [f32; 2] = std::array::from_fn(|a| e.iter().map(|v| v[a]).sum());
            e.iter().map(|v| std::array::from_fn(|a| v[a] / sum[a])).collect()
        };
        for (p, w) in input.points.iter().zip(&q) {
            labels.extend_from_slice(w);
            for a in 0..2 {
                for k in 0..3 {
                    weights.push(w[a]);
                    offsets.push((target[a][k] - p[k]) / OFFSET_SCALE);
                }
            }
        }
        for t in target {
            let r = quat_to_6d([t[3], t[4], t[5], t[6]].map(|v| v as f64));
            rotations.extend(r.iter().map(|&v| v as f32));
            open.push(if t[7] >= 0.5 { 1.0 } else { 0.0 });
        }
    }
    Targets {
        labels: t3(labels, [b, n, 2], device),
        label_weights: t3(weights, [b, n, 6], device),
        offsets: t3(offsets, [b, n, 6], device),
        rotations: t3(rotations, [b, 2, 6], device),
        open: t3(open, [b, 2, 1], device),
    }
}

impl Params {
    fn m(&self, name: &str) -> Tensor<2> {
        self.matrices[&format!("{name}.weight")].clone()
    }

    /// A linear layer on rows [M, in] → [M, out] (with its bias when it has one).
    fn linear(&self, x: Tensor<2>, layer: &str) -> Tensor<2> {
        let y = x.matmul(self.m(layer));
        match self.biases.get(&format!("{layer}.bias")) {
            Some(b) => y + b.clone().unsqueeze_dim(0),
            None => y,
        }
    }

    /// A linear layer on every point: [B, N, in] → [B, N, out].
    fn linear3(&self, x: Tensor<3>, layer: &str) -> Tensor<3> {
        let [b, n, c] = x.dims();
        let y = self.linear(x.reshape([b * n, c]), layer);
        let out = y.dims()[1];
        y.reshape([b, n, out])
    }

    /// The context vectors [B, context].
    fn context(&self, x: &Batch) -> Tensor<2> {
        let words = x.words.clone().matmul(self.m("ctx.words"));
        let step = x.step.clone().matmul(self.m("ctx.step"));
        let c = relu(self.linear(Tensor::cat(vec![words, step, x.proprio.clone()], 1), "ctx.in"));
        relu(self.linear(c, "ctx.out"))
    }

    pub fn forward(&self, x: &Batch) -> Outputs {
        let (b, n, c) = (x.b, x.n, self.arch.width);
        let ctx = self.context(x);
        let h = relu(self.linear(x.features.clone(), "point.in"));
        let h = self.linear(h, "point.mid").reshape([b, n, c]);
        let film = self.linear(ctx.clone(), "point.film");
        let gamma = film.clone().narrow(1, 0, c).unsqueeze_dim::<3>(1);
        let beta = film.narrow(1, c, c).unsqueeze_dim::<3>(1);
        let mut h = relu(h * gamma.add_scalar(1.0) + beta);
        for k in 0..self.arch.blocks {
            let l = |s: &str| format!("block.{k}.{s}");
            let global = h.clone().max_dim(1).reshape([b, c]);
            let mix = self.linear(global, &l("global")) + self.linear(ctx.clone(), &l("ctx"));
            let t = relu(self.linear3(h.clone(), &l("point")) + mix.unsqueeze_dim::<3>(1));
            h = relu(h + self.linear3(t, &l("out")));
        }
        let out = self.linear3(relu(self.linear3(h.clone(), "head.point")), "head.out");
        let scores = out.clone().narrow(2, 0, 2);
        let offsets = out.narrow(2, 2, POINT_OUT - 2);
        let global = h.clone().max_dim(1).reshape([b, c]);
        let heads = ARMS
            .iter()
            .enumerate()
            .map(|(a, arm)| {
                let w = softmax(scores.clone().narrow(2, a, 1).reshape([b, 1, n]), 2);
                let pooled = w.matmul(h.clone()).reshape([b, c]);
                let r = relu(self.linear(
                    Tensor::cat(vec![pooled, global.clone(), ctx.clone()], 1),
                    &format!("rot.{arm}.in"),
                ));
                self.linear(r, &format!("rot.{arm}.out"))
            })
            .collect();
        Outputs {
            scores,
            offsets,
            heads: Tensor::stack(heads, 1),
        }
    }
}

/// The batch's loss (a scalar tensor: the mean over the batch of each sample's sum over arms) and its four
/// terms' values (score cross-entropy, offset L1 in cm, rotation L1, gripper BCE), each unweighted.
pub fn loss(out: &Outputs, t: &Targets, w: &LossWeights) -> (Tensor<1>, [f64; 4]) {
    let b = t.labels.dims()[0] as f32;
    let ce = (t.labels.clone() * log_softmax(out.scores.clone(), 1))
        .sum()
        .neg()
        .div_scalar(b);
    let off = ((out.offsets.clone() - t.offsets.clone()).abs() * t.label_weights.clone())
        .sum()
        .mul_scalar(100.0 * OFFSET_SCALE / b);
    let rot = (out.heads.clone().narrow(2, 0, 6) - t.rotations.clone())
        .abs()
        .sum()
        .div_scalar(b);
    let z = out.heads.clone().narrow(2, 6, 1);
    let y = t.open.clone();
    let bce = (y.clone() * log_sigmoid(z.clone()) + (y.neg().add_scalar(1.0)) * log_sigmoid(z.neg()))
        .sum()
        .neg()
        .div_scalar(b);
    let terms = [&ce, &off, &rot, &bce].map(|x| x.clone().into_scalar::<f32>() as f64);
    let total = ce + off.mul_scalar(w.offset) + rot.mul_scalar(w.rotation) + bce.mul_scalar(w.gripper);
    (total, terms)
}

/// One arm's keypose as [x, y, z, qx, qy, qz, qw, open] (open: the gripper-open probability).
pub type Keypose = [f64; 8];

/// The keyposes of a batch's outputs: per arm its best-scoring point plus that point's offset, the 6-D
/// rotation as a quaternion, the gripper-open probability.
pub fn keyposes(inputs: &[&Input], out: &Outputs) -> Vec<[Keypose; 2]> {
    let [b, n, _] = out.scores.dims();
    let scores = nn::params::values(&out.scores);
    let offsets = nn::params::values(&out.offsets);
    let heads = nn::params::values(&out.heads);
    (0..b)
        .map(|i| {
            std::array::from_fn(|a| {
                let best = (0..n)
                    .max_by(|&x, &y| {
                        let (sx, sy) = (scores[(i * n + x) * 2 + a], scores[(i * n + y) * 2 + a]);
                        sx.total_cmp(&sy).then(y.cmp(&x))
                    })
                    .unwrap();
                let p = inputs[i].points[best];
                let o = &offsets[(i * n + best) * 6 + 3 * a..(i * n + best) * 6 + 3 * a + 3];
                let h = &heads[(i * 2 + a) * 7..(i * 2 + a + 1) * 7];
                let q = quat_from_6d(std::array::from_fn(|k| h[k] as f64));
                let open = 1.0 / (1.0 + (-h[6] as f64).exp());
                [
                    (p[0] + OFFSET_SCALE * o[0]) as f64,
                    (p[1] + OFFSET_SCALE * o[1]) as f64,
                    (p[2] + OFFSET_SCALE * o[2]) as f64,
                    q[0],
                    q[1],
                    q[2],
                    q[3],
                    open,
                ]
            })
        })
        .collect()
}

impl Params {
    /// Tensors on `device` from checked weights.
    pub fn from_weights(w: &nn::Weights<Arch>, device: &Device) -> Params {
        let (mut matrices, mut biases) = (BTreeMap::new(), BTreeMap::new());
        for (name, shape, values) in &w.values {
            if shape.len() == 2 {
                matrices.insert(name.clone(), nn::params::tensor(values.clone(), shape, device));
            } else {
                biases.insert(name.clone(), nn::params::tensor(values.clone(), shape, device));
            }
        }
        Params {
            arch: w.arch.clone(),
            matrices,
            biases,
        }
    }

    /// The values back, in `Arch::params` order.
    pub fn to_weights(&self) -> nn::Weights<Arch> {
        let values = nn::Architecture::params(&self.arch)
            .into_iter()
            .map(|p| {
                let v = match self.matrices.get(&p.name) {
                    Some(t) => nn::params::values(t),
                    None => nn::params::values(&self.biases[&p.name]),
                };
                (p.name, p.shape, v)
            })
            .collect();
        nn::Weights::from_values(&self.arch, values)
    }

    /// The same parameters as leaves that record gradients.
    pub fn tracked(&self) -> Params {
        Params {
            arch: self.arch.clone(),
            matrices: nn::params::tracked(&self.matrices),
            biases: nn::params::tracked(&self.biases),
        }
    }
}

impl nn::Parameters for Params {
    type Arch = Arch;
    fn to_weights(&self) -> nn::Weights<Arch> {
        Params::to_weights(self)
    }
    fn from_weights(w: &nn::Weights<Arch>, device: &Device) -> Params {
        Params::from_weights(w, device)
    }
}
