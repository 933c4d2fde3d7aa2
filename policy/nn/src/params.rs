//! A network's parameters by name: the architecture that lists them (`Architecture`), the values checked
//! against it (`Weights`), and the tensors they become on a device.
//!
//! A weights file's metadata holds `format` (`Architecture::FORMAT`) and `arch` (the architecture as JSON);
//! a checkpoint also holds the optimizer's moments (`adam.m.<name>`, `adam.v.<name>`) and its own metadata.

use crate::safetensors::TensorFile;
use anyhow::{anyhow, bail, Result};
use burn_tensor::{Device, Tensor, TensorData};
use serde::{de::DeserializeOwned, Serialize};
use std::collections::BTreeMap;

/// One parameter: its name, shape and fan-in (0 for a bias).
#[derive(Clone, Debug)]
pub struct ParamSpec {
    pub name: String,
    pub shape: Vec<usize>,
    pub fan_in: usize,
}

impl ParamSpec {
    /// Its number of values.
    pub fn numel(&self) -> usize {
        self.shape.iter().product()
    }
}

/// A network's hyper-parameters, stored as JSON in its weights files' metadata (`arch`).
pub trait Architecture: Clone + PartialEq + std::fmt::Debug + Serialize + DeserializeOwned {
    /// The format name in every weights file's metadata; a file without it is refused.
    const FORMAT: &'static str;
    /// What the weights are, for errors: "… is not a {KIND} weights file".
    const KIND: &'static str;
    /// The command that writes them, for errors.
    const WRITER: &'static str;
    /// Every parameter in a fixed order (the order of initialisation and of the weights file).
    fn params(&self) -> Vec<ParamSpec>;
    fn n_params(&self) -> usize {
        self.params().iter().map(ParamSpec::numel).sum()
    }
}

/// The network's weights as values by name, checked against the architecture the file declares.
#[derive(Clone, Debug, PartialEq)]
pub struct Weights<A> {
    pub arch: A,
    /// In `Architecture::params` order.
    pub values: Vec<(String, Vec<usize>, Vec<f32>)>,
    /// The file's metadata (training provenance among it).
    pub metadata: BTreeMap<String, String>,
}

impl<A: Architecture> Weights<A> {
    pub fn from_values(arch: &A, values: Vec<(String, Vec<usize>, Vec<f32>)>) -> Weights<A> {
        Weights {
            arch: arch.clone(),
            values,
            metadata: BTreeMap::new(),
        }
    }

    /// FNV-1a (64-bit) over the architecture and every tensor's name, shape and values in order: equal
    /// digests, equal networks (the metadata, e.g. the training log, is left out). A run records it, so a
    /// directory is pinned to the weights it ran.
    pub fn digest(&self) -> String {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut eat = |bytes: &[u8]| {
            for &b in bytes {
                h = (h ^ b as u64).wrapping_mul(0x0100_0000_01b3);
            }
        };
        eat(serde_json::to_string(&self.arch).unwrap().as_bytes());
        for (name, shape, values) in &self.values {
            eat(name.as_bytes());
            for &d in shape {
                eat(&(d as u64).to_le_bytes());
            }
            for v in values {
                eat(&v.to_le_bytes());
            }
        }
        format!("fnv1a64:{h:016x}")
    }

    /// Reads the network's weights from a tensor file: its format and architecture from the metadata, then
    /// every parameter by name with its shape. Extra tensors (a checkpoint's optimizer state) are ignored.
    pub fn from_file(file: &TensorFile, what: &str) -> Result<Weights<A>> {
        let format = file.metadata.get("format").map(String::as_str);
        if format != Some(A::FORMAT) {
            bail!(
                "{what} is not a {} weights file: its metadata `format` is {} (want `{}`; `{}` writes them)",
                A::KIND,
                format.map_or("missing".to_string(), |f| format!("`{f}`")),
                A::FORMAT,
                A::WRITER
            );
        }
        let arch: A = file
            .metadata
            .get("arch")
            .and_then(|a| serde_json::from_str(a).ok())
            .ok_or_else(|| anyhow!("{what}: its metadata has no valid `arch`"))?;
        let mut values = Vec::new();
        for p in arch.params() {
            let Some((shape, v)) = file.tensors.get(&p.name) else {
                bail!(
                    "{what}: tensor `{}` is missing (a file of another architecture?)",
                    p.name
                )
            };
            if *shape != p.shape {
                bail!(
                    "{what}: tensor `{}` has shape {shape:?}, the architecture needs {:?}",
                    p.name,
                    p.shape
                );
            }
            values.push((p.name, shape.clone(), v.clone()));
        }
        Ok(Weights {
            arch,
            values,
            metadata: file.metadata.clone(),
        })
    }

    /// The weights as a tensor file, with `format`, `arch` and the extra metadata.
    pub fn to_file(&self) -> TensorFile {
        let mut metadata = self.metadata.clone();
        metadata.insert("format".into(), A::FORMAT.into());
        metadata.insert("arch".into(), serde_json::to_string(&self.arch).unwrap());
        TensorFile {
            tensors: self
                .values
                .iter()
                .map(|(n, s, v)| (n.clone(), (s.clone(), v.clone())))
                .collect(),
            metadata,
        }
    }
}

/// A tensor of rank D on `device` from values and a shape of D dimensions.
pub fn tensor<const D: usize>(values: Vec<f32>, shape: &[usize], device: &Device) -> Tensor<D> {
    Tensor::<D>::from_data(TensorData::new(values, shape.to_vec()), device)
}

/// A float tensor's values.
pub fn values<const D: usize>(t: &Tensor<D>) -> Vec<f32> {
    t.clone().into_data().try_to_vec::<f32>().unwrap()
}

/// The same tensors as leaves that record gradients.
pub fn tracked<const D: usize>(m: &BTreeMap<String, Tensor<D>>) -> BTreeMap<String, Tensor<D>> {
    m.iter()
        .map(|(n, t)| (n.clone(), t.clone().autodiff().require_grad()))
        .collect()
}

/// He-uniform values for a layer of fan-in `fan_in`: uniform in ±√(6 / fan_in).
pub fn he_uniform(rng: &mut impl rand::Rng, fan_in: usize, n: usize) -> Vec<f32> {
    let bound = (6.0 / fan_in as f64).sqrt() as f32;
    (0..n).map(|_| rng.random_range(-bound..bound)).collect()
}
