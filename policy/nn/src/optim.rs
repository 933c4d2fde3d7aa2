//! AdamW (decoupled weight decay, bias-corrected moments) and the learning-rate schedule: a linear warm-up,
//! then a cosine decay to a final rate.

use crate::safetensors::TensorFile;
use anyhow::{bail, Result};
use burn_tensor::{Device, Gradients, Tensor};
use std::collections::BTreeMap;

/// The learning rate at step `s` (0-based) of `total`: linear from `lr / warmup` up to `lr` over `warmup`
/// steps, then a cosine from `lr` down to `lr_final` at the last step.
pub fn lr_at(lr: f64, lr_final: f64, warmup: usize, total: usize, s: usize) -> f64 {
    if s < warmup {
        return lr * (s + 1) as f64 / warmup as f64;
    }
    let t = (s - warmup) as f64 / (total - warmup).max(1) as f64;
    lr_final + 0.5 * (lr - lr_final) * (1.0 + (std::f64::consts::PI * t.min(1.0)).cos())
}

/// AdamW's moments of every parameter (flat, by the parameter's name) with β₁ 0.9, β₂ 0.999, ε 1e-8.
#[derive(Clone, Debug, Default)]
pub struct AdamW {
    m: BTreeMap<String, Tensor<1>>,
    v: BTreeMap<String, Tensor<1>>,
}

const B1: f64 = 0.9;
const B2: f64 = 0.999;
const EPS: f64 = 1e-8;

impl AdamW {
    pub fn new() -> AdamW {
        AdamW::default()
    }

    /// Parameter `p`'s value after one step with gradient `g` at step `s` (0-based: the bias corrections
    /// use s + 1), learning rate `lr` and weight decay `decay` (0 for biases). The moments of a parameter
    /// seen for the first time start at zero.
    pub fn update<const D: usize>(
        &mut self,
        name: &str,
        p: Tensor<D>,
        g: Tensor<D>,
        s: usize,
        lr: f64,
        decay: f64,
    ) -> Tensor<D> {
        let dims = p.dims();
        let n: usize = dims.iter().product();
        let (p, g) = (p.reshape([n]), g.reshape([n]));
        let t = (s + 1) as i32;
        let (c1, c2) = (1.0 - B1.powi(t), 1.0 - B2.powi(t));
        let m0 = self.m.get(name).cloned().unwrap_or_else(|| p.zeros_like());
        let v0 = self.v.get(name).cloned().unwrap_or_else(|| p.zeros_like());
        let m = m0.mul_scalar(B1 as f32) + g.clone().mul_scalar((1.0 - B1) as f32);
        let v = v0.mul_scalar(B2 as f32) + (g.clone() * g).mul_scalar((1.0 - B2) as f32);
        let update =
            m.clone().div_scalar(c1 as f32) / (v.clone().div_scalar(c2 as f32).sqrt().add_scalar(EPS as f32));
        let np = p.clone() - (update + p.mul_scalar(decay as f32)).mul_scalar(lr as f32);
        self.m.insert(name.to_string(), m);
        self.v.insert(name.to_string(), v);
        np.reshape(dims)
    }

    /// Every parameter of `params` after one step (`update`), its gradient that of the parameter of the same
    /// name in `tracked` (the parameters as leaves that recorded `grads`), its weight decay `decay(name)`.
    pub fn update_all<const D: usize>(
        &mut self,
        params: &BTreeMap<String, Tensor<D>>,
        tracked: &BTreeMap<String, Tensor<D>>,
        grads: &Gradients,
        s: usize,
        lr: f64,
        decay: impl Fn(&str) -> f64,
    ) -> BTreeMap<String, Tensor<D>> {
        params
            .iter()
            .map(|(name, p)| {
                let g = tracked[name]
                    .grad(grads)
                    .unwrap_or_else(|| panic!("parameter {name} has no gradient"));
                (name.clone(), self.update(name, p.clone(), g, s, lr, decay(name)))
            })
            .collect()
    }

    /// The moments into `file` as `adam.m.<name>` and `adam.v.<name>`, shaped as the parameters of the same
    /// name in `file`.
    pub fn write_into(&self, file: &mut TensorFile) {
        for (kind, map) in [("m", &self.m), ("v", &self.v)] {
            for (n, t) in map {
                let shape = file
                    .tensors
                    .get(n)
                    .map_or_else(|| t.dims().to_vec(), |(s, _)| s.clone());
                file.tensors
                    .insert(format!("adam.{kind}.{n}"), (shape, crate::params::values(t)));
            }
        }
    }

    /// The moments of the parameters `names` from a checkpoint file (`what` names it in errors); the
    /// tensors' shapes are not checked, their lengths are.
    pub fn read_from(
        file: &TensorFile,
        names: &[(String, usize)],
        what: &str,
        device: &Device,
    ) -> Result<AdamW> {
        let mut adam = AdamW::new();
        for (n, len) in names {
            for (kind, map) in [("m", &mut adam.m), ("v", &mut adam.v)] {
                let Some((_, values)) = file.tensors.get(&format!("adam.{kind}.{n}")) else {
                    bail!("{what} has no optimizer state for {n}")
                };
                if values.len() != *len {
                    bail!(
                        "{what}: the optimizer state of {n} has {} values, the parameter {len}",
                        values.len()
                    );
                }
                map.insert(n.clone(), crate::params::tensor(values.clone(), &[*len], device));
            }
        }
        Ok(adam)
    }
}
