//! The trained network as a depth-repair method: `RepairNet` loads weights (a file, or the bytes of the
//! committed default model) and repairs one view, as the classical methods do.

use crate::arch::SIDE_MULTIPLE;
use crate::net::Params;
use crate::{TensorFile, Weights};
use anyhow::Result;
use burn_tensor::{Device, Tensor, TensorData};
use depth::repair::{GuidedParams, Repair, RepairInput};
use std::collections::BTreeMap;
use std::path::Path;

pub use nn::cpu;

impl Params {
    /// Tensors on `device` from checked weights.
    pub fn from_weights(w: &Weights, device: &Device) -> Params {
        let (mut weights, mut biases) = (BTreeMap::new(), BTreeMap::new());
        for (name, shape, values) in &w.values {
            let data = TensorData::new(values.clone(), shape.clone());
            if shape.len() == 4 {
                weights.insert(name.clone(), Tensor::<4>::from_data(data, device));
            } else {
                biases.insert(name.clone(), Tensor::<1>::from_data(data, device));
            }
        }
        Params {
            arch: w.arch.clone(),
            weights,
            biases,
        }
    }

    /// The values back, in `Arch::params` order.
    pub fn to_weights(&self) -> Weights {
        let values = self
            .arch
            .params()
            .into_iter()
            .map(|p| {
                let v: Vec<f32> = if p.shape.len() == 4 {
                    self.weights[&p.name]
                        .clone()
                        .into_data()
                        .try_to_vec::<f32>()
                        .unwrap()
                } else {
                    self.biases[&p.name]
                        .clone()
                        .into_data()
                        .try_to_vec::<f32>()
                        .unwrap()
                };
                (p.name, p.shape, v)
            })
            .collect();
        Weights::from_values(&self.arch, values)
    }
}

impl nn::Parameters for Params {
    type Arch = crate::Arch;
    fn to_weights(&self) -> Weights {
        Params::to_weights(self)
    }
    fn from_weights(w: &Weights, device: &Device) -> Params {
        Params::from_weights(w, device)
    }
}

/// The depth stream's inputs of one view: the sensor depth pre-filled by the classical RGB-guided fill
/// (observed pixels unchanged) and the validity mask (1 where the sensor measured the pixel).
pub fn prefill(input: &RepairInput<'_>) -> (Vec<f32>, Vec<f32>) {
    let filled = Repair::Rgb(GuidedParams::default()).repair(input);
    let valid = (0..input.width * input.height)
        .map(|i| {
            let z = input.depth[i];
            (!input.invalid[i] && z > 0.0 && z.is_finite()) as u8 as f32
        })
        .collect();
    (filled, valid)
}

/// A loaded network, ready to repair views. Its forward pass runs on a thread of its own (a one-thread
/// pool): a view costs one core, whatever else runs, and worker processes do not oversubscribe the cores.
#[derive(Debug)]
pub struct RepairNet {
    params: Params,
    device: Device,
    pool: rayon::ThreadPool,
    /// Where the weights came from (`learned` for the committed model, else the path).
    pub source: String,
    /// `Weights::digest` of the network.
    pub digest: String,
    pub metadata: BTreeMap<String, String>,
}

impl RepairNet {
    pub fn from_weights(w: &Weights, source: &str) -> RepairNet {
        let device = cpu();
        RepairNet {
            params: Params::from_weights(w, &device),
            device,
            pool: rayon::ThreadPoolBuilder::new()
                .num_threads(1)
                .thread_name(|_| "repair-net".into())
                .build()
                .expect("a one-thread pool starts"),
            source: source.to_string(),
            digest: w.digest(),
            metadata: w.metadata.clone(),
        }
    }

    /// Loads a weights file; every error names it.
    pub fn load(path: &Path) -> Result<RepairNet> {
        let file = TensorFile::read(path)?;
        let what = format!("{}", path.display());
        Ok(RepairNet::from_weights(&Weights::from_file(&file, &what)?, &what))
    }

    /// Loads weights from bytes (the committed default model is compiled in).
    pub fn from_bytes(bytes: &[u8], source: &str) -> Result<RepairNet> {
        let file = TensorFile::from_bytes(bytes, source)?;
        Ok(RepairNet::from_weights(
            &Weights::from_file(&file, source)?,
            source,
        ))
    }

    pub fn arch(&self) -> &crate::arch::Arch {
        &self.params.arch
    }

    /// The network's output at every pixel of one view (before the repair contract keeps the observed
    /// pixels). Sides that are not multiples of `SIDE_MULTIPLE` are edge-padded and cropped back.
    pub fn predict(&self, input: &RepairInput<'_>) -> Vec<f32> {
        let (w, h) = (input.width, input.height);
        let (fill, valid) = prefill(input);
        let (pw, ph) = (
            w.div_ceil(SIDE_MULTIPLE) * SIDE_MULTIPLE,
            h.div_ceil(SIDE_MULTIPLE) * SIDE_MULTIPLE,
        );
        let at = |x: usize, y: usize| x.min(w - 1) + y.min(h - 1) * w;
        let mut rgb = vec![0f32; 3 * pw * ph];
        let (mut d, mut m) = (vec![0f32; pw * ph], vec![0f32; pw * ph]);
        for y in 0..ph {
            for x in 0..pw {
                let (i, o) = (at(x, y), x + y * pw);
                d[o] = fill[i];
                m[o] = valid[i];
                for c in 0..3 {
                    rgb[c * pw * ph + o] = input.rgb.get(3 * i + c).map_or(0.0, |&v| v as f32 / 255.0);
                }
            }
        }
        let t =
            |v: Vec<f32>, c: usize| Tensor::<4>::from_data(TensorData::new(v, [1, c, ph, pw]), &self.device);
        let out: Vec<f32> = self.pool.install(|| {
            let out = self.params.forward(t(rgb, 3), t(d, 1), t(m, 1));
            out.into_data().try_to_vec::<f32>().unwrap()
        });
        let mut res = vec![0f32; w * h];
        for y in 0..h {
            res[y * w..(y + 1) * w].copy_from_slice(&out[y * pw..y * pw + w]);
        }
        res
    }
}

impl depth::repair::LearnedFill for RepairNet {
    fn fill(&self, input: &RepairInput<'_>) -> Vec<f32> {
        self.predict(input)
    }
    fn spec(&self) -> &str {
        &self.source
    }
    fn weights_digest(&self) -> String {
        self.digest.clone()
    }
}
