//! The network's shape: its hyper-parameters (`Arch`), every parameter by name with its shape and fan-in
//! (`params`), and the seeded initialisation. Names follow the module tree (`rgb.0.c1.weight`,
//! `fuse.3.dw5.bias`, `refine.c2.weight`), so a PyTorch user can load the weights by name.

pub use nn::ParamSpec;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// The format name written in every weights file's metadata; a file without it is refused.
pub const FORMAT: &str = "harness-repair-net/1";

/// The network's hyper-parameters, stored in the weights file's metadata.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Arch {
    /// Encoder widths of the five scales (the paper's: 24, 48, 48, 96, 96).
    pub widths: [usize; 5],
    /// Hidden width of the full-resolution refinement.
    pub refine: usize,
}

impl Default for Arch {
    fn default() -> Arch {
        Arch {
            widths: [24, 48, 48, 96, 96],
            refine: 16,
        }
    }
}

impl nn::Architecture for Arch {
    const FORMAT: &'static str = FORMAT;
    const KIND: &'static str = "depth-repair";
    const WRITER: &'static str = "harness train-repair";
    fn params(&self) -> Vec<ParamSpec> {
        Arch::params(self)
    }
}

/// Input channels of the RGB stream and of the depth stream (pre-filled depth, validity).
pub const RGB_IN: usize = 3;
pub const DEPTH_IN: usize = 2;
/// Input channels of the refinement: corrected depth, RGB, pre-filled depth, validity.
pub const REFINE_IN: usize = 6;
/// The image side must be a multiple of this (a 2× pooling, then five halvings); other sizes are padded.
pub const SIDE_MULTIPLE: usize = 64;

fn conv(out: &mut Vec<ParamSpec>, prefix: &str, cin_per_group: usize, cout: usize, k: usize) {
    out.push(ParamSpec {
        name: format!("{prefix}.weight"),
        shape: vec![cout, cin_per_group, k, k],
        fan_in: cin_per_group * k * k,
    });
    out.push(ParamSpec {
        name: format!("{prefix}.bias"),
        shape: vec![cout],
        fan_in: 0,
    });
}

impl Arch {
    /// Every parameter in a fixed order (the order of initialisation and of the weights file).
    pub fn params(&self) -> Vec<ParamSpec> {
        let mut p = Vec::new();
        let w = self.widths;
        for (branch, cin0) in [("rgb", RGB_IN), ("dep", DEPTH_IN)] {
            let mut cin = cin0;
            for (i, &wi) in w.iter().enumerate() {
                conv(&mut p, &format!("{branch}.{i}.c1"), cin, wi, 3);
                conv(&mut p, &format!("{branch}.{i}.c2"), wi, wi, 3);
                cin = wi;
            }
        }
        for (i, &wi) in w.iter().enumerate() {
            conv(&mut p, &format!("fuse.{i}.reduce"), 2 * wi, wi, 1);
            conv(&mut p, &format!("fuse.{i}.dw3"), 1, wi, 3);
            conv(&mut p, &format!("fuse.{i}.dw5"), 1, wi, 5);
            conv(&mut p, &format!("fuse.{i}.dwd"), 1, wi, 3);
            conv(&mut p, &format!("fuse.{i}.proj"), wi, wi, 1);
        }
        let mut cin = w[4];
        for k in 0..4 {
            let j = 3 - k;
            conv(&mut p, &format!("dec.{k}"), cin + w[j], w[j], 3);
            cin = w[j];
        }
        conv(&mut p, "head", w[0], 1, 3);
        conv(&mut p, "refine.c1", REFINE_IN, self.refine, 3);
        conv(&mut p, "refine.c2", self.refine, 1, 3);
        p
    }

    pub fn n_params(&self) -> usize {
        nn::Architecture::n_params(self)
    }

    /// Multiply-accumulates of one forward pass on an H×W view (the U-Net at H/2×W/2, the refinement at
    /// H×W).
    pub fn macs(&self, height: usize, width: usize) -> f64 {
        let (mut h, mut w) = (height / 2, width / 2);
        let mut total = 0.0;
        let widths = self.widths;
        let conv =
            |cin: usize, cout: usize, k: usize, h: usize, w: usize| (cin * cout * k * k * h * w) as f64;
        let mut sizes = Vec::new();
        for branch_in in [RGB_IN, DEPTH_IN] {
            let (mut hh, mut ww, mut cin) = (h, w, branch_in);
            for &wi in &widths {
                hh /= 2;
                ww /= 2;
                total += conv(cin, wi, 3, hh, ww) + conv(wi, wi, 3, hh, ww);
                cin = wi;
            }
        }
        for &wi in &widths {
            h /= 2;
            w /= 2;
            sizes.push((h, w));
            total += conv(2 * wi, wi, 1, h, w) + (wi * (9 + 25 + 9) * h * w) as f64 + conv(wi, wi, 1, h, w);
        }
        let mut cin = widths[4];
        for k in 0..4 {
            let j = 3 - k;
            let (hh, ww) = sizes[j];
            total += conv(cin + widths[j], widths[j], 3, hh, ww);
            cin = widths[j];
        }
        total += conv(widths[0], 1, 3, height / 2, width / 2);
        total += conv(REFINE_IN, self.refine, 3, height, width) + conv(self.refine, 1, 3, height, width);
        total
    }
}

/// The initial values, in `params` order: weights He-uniform from ChaCha8(seed), biases 0, and the two
/// layers that write the depth correction (`head`, `refine.c2`) zero, so the untrained network returns its
/// pre-filled input and training starts from the classical fill.
pub fn init_values(arch: &Arch, seed: u64) -> Vec<(ParamSpec, Vec<f32>)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    arch.params()
        .into_iter()
        .map(|p| {
            let n = p.numel();
            let zero = p.fan_in == 0 || p.name == "head.weight" || p.name == "refine.c2.weight";
            let v = if zero {
                vec![0.0; n]
            } else {
                nn::params::he_uniform(&mut rng, p.fan_in, n)
            };
            (p, v)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_width_network_has_the_parameters_counted_by_hand() {
        // Encoders: rgb 3→24 … and depth 2→24 …, each conv 3×3 with bias; fusion, decoder, head, refinement.
        let a = Arch::default();
        let names: Vec<String> = a.params().into_iter().map(|p| p.name).collect();
        let unique: std::collections::BTreeSet<&String> = names.iter().collect();
        assert_eq!(unique.len(), names.len(), "a parameter name repeats");
        let enc = |cin: usize| {
            let mut c = cin;
            let mut n = 0;
            for w in [24, 48, 48, 96, 96] {
                n += c * w * 9 + w + w * w * 9 + w;
                c = w;
            }
            n
        };
        let fuse: usize = [24, 48, 48, 96, 96]
            .iter()
            .map(|&w| 2 * w * w + w + w * 9 + w + w * 25 + w + w * 9 + w + w * w + w)
            .sum();
        let dec = (96 + 96) * 96 * 9
            + 96
            + (96 + 48) * 48 * 9
            + 48
            + (48 + 48) * 48 * 9
            + 48
            + (48 + 24) * 24 * 9
            + 24;
        let head = 24 * 9 + 1;
        let refine = 6 * 16 * 9 + 16 + 16 * 9 + 1;
        assert_eq!(a.n_params(), enc(3) + enc(2) + fuse + dec + head + refine);
        // The engine benchmark's own count of this design (results/reference/engine-benchmark: "(c)").
        assert_eq!(a.n_params(), 1_110_858);
        let gmac = a.macs(256, 256) / 1e9;
        assert!((gmac - 0.381).abs() < 0.0005, "{gmac}");
    }
}
