//! Engine-independent description of the benchmark network: configuration, the ordered list of
//! parameters (name, shape), their seeded initial values and the seeded synthetic data.
//! Every engine crate includes this file with `#[path = "../../spec.rs"] mod spec;` so all engines
//! build the same function with the same weights (outputs can be compared across engines).
//!
//! Architecture (three-branch U-Net of the MV-Actor depth-repair appendix, prior branch dropped
//! because the prior stays empty):
//!  - two encoders (RGB: 3 ch; depth: 2 ch = depth, validity mask), five scales of widths `w[0..5]`,
//!    every scale halves the resolution: conv3x3 stride 2 + ReLU, conv3x3 + ReLU;
//!  - fusion at every scale: concat(rgb_i, dep_i) -> 1x1 (2w->w) + ReLU -> sum of depthwise 3x3,
//!    depthwise 5x5 and depthwise dilation-2 3x3 -> ReLU -> 1x1 (w->w) = skip_i;
//!  - four-stage decoder from skip_5 (H/32): nearest x2, concat skip_j, conv3x3 + ReLU (-> w_j), j=4..1;
//!  - head at H/2 -> nearest x2 -> conv3x3 (w_1 -> 1) -> softplus = metric depth at H.
//! Design "c" (half): the inputs are 2x2-average-pooled, the U-Net above runs at H/2 (its output is at
//! H/2), then nearest x2 and a full-resolution refinement on [up, rgb, depth, mask] (6 ch):
//! conv3x3 6->r + ReLU, conv3x3 r->1, out = softplus(up + residual).
//! Loss: mean((1 + 4 * corrupted) * |pred - gt|).

#![allow(dead_code)]

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[derive(Clone, Debug)]
pub struct Cfg {
    pub name: String,
    pub widths: [usize; 5],
    /// design c: run the U-Net on 2x2-pooled inputs and refine at full resolution
    pub half: bool,
    /// refinement width (design c)
    pub refine: usize,
}

impl Cfg {
    pub fn by_name(name: &str) -> Cfg {
        let (widths, half) = match name {
            "a" => ([24, 48, 48, 96, 96], false),
            "b" => ([12, 24, 24, 48, 48], false),
            "c" => ([24, 48, 48, 96, 96], true),
            "d" => ([12, 24, 24, 48, 48], true),
            "e" => ([16, 32, 32, 64, 64], true),
            _ => panic!("unknown model {name} (a, b, c, d, e)"),
        };
        Cfg { name: name.to_string(), widths, half, refine: 16 }
    }
}

#[derive(Clone, Debug)]
pub struct ParamSpec {
    pub name: String,
    pub shape: Vec<usize>,
    /// fan-in used for the init (0 for biases -> zeros)
    pub fan_in: usize,
}

fn conv(out: &mut Vec<ParamSpec>, prefix: &str, cin_per_group: usize, cout: usize, k: usize) {
    out.push(ParamSpec {
        name: format!("{prefix}.weight"),
        shape: vec![cout, cin_per_group, k, k],
        fan_in: cin_per_group * k * k,
    });
    out.push(ParamSpec { name: format!("{prefix}.bias"), shape: vec![cout], fan_in: 0 });
}

/// Ordered parameter list. Names follow the burn module tree (`rgb.0.c1.weight`, ...).
pub fn params(cfg: &Cfg) -> Vec<ParamSpec> {
    let mut p = Vec::new();
    let w = cfg.widths;
    for (branch, cin0) in [("rgb", 3usize), ("dep", 2usize)] {
        let mut cin = cin0;
        for i in 0..5 {
            conv(&mut p, &format!("{branch}.{i}.c1"), cin, w[i], 3);
            conv(&mut p, &format!("{branch}.{i}.c2"), w[i], w[i], 3);
            cin = w[i];
        }
    }
    for i in 0..5 {
        conv(&mut p, &format!("fuse.{i}.reduce"), 2 * w[i], w[i], 1);
        conv(&mut p, &format!("fuse.{i}.dw3"), 1, w[i], 3);
        conv(&mut p, &format!("fuse.{i}.dw5"), 1, w[i], 5);
        conv(&mut p, &format!("fuse.{i}.dwd"), 1, w[i], 3);
        conv(&mut p, &format!("fuse.{i}.proj"), w[i], w[i], 1);
    }
    // decoder stage k (k = 0 is the deepest): input w[4-k] (upsampled) + skip w[3-k] -> w[3-k]
    let mut cin = w[4];
    for k in 0..4 {
        let j = 3 - k;
        conv(&mut p, &format!("dec.{k}"), cin + w[j], w[j], 3);
        cin = w[j];
    }
    conv(&mut p, "head", w[0], 1, 3);
    if cfg.half {
        conv(&mut p, "refine.c1", 6, cfg.refine, 3);
        conv(&mut p, "refine.c2", cfg.refine, 1, 3);
    }
    p
}

pub fn n_params(cfg: &Cfg) -> usize {
    params(cfg).iter().map(|p| p.shape.iter().product::<usize>()).sum()
}

/// He-uniform weights (bound sqrt(6 / fan_in)), zero biases, drawn in list order from ChaCha8(seed).
/// The head / refine.c2 biases start at 0.5 so the initial softplus output is a plausible depth.
pub fn init_values(cfg: &Cfg, seed: u64) -> Vec<(ParamSpec, Vec<f32>)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    params(cfg)
        .into_iter()
        .map(|p| {
            let n: usize = p.shape.iter().product();
            let v: Vec<f32> = if p.fan_in == 0 {
                let b = if p.name == "head.bias" { 0.5 } else { 0.0 };
                vec![b; n]
            } else {
                let bound = (6.0 / p.fan_in as f64).sqrt() as f32;
                (0..n).map(|_| rng.random_range(-bound..bound)).collect()
            };
            (p, v)
        })
        .collect()
}

/// One synthetic batch: rgb [n,3,h,w], depth [n,1,h,w] (0 where corrupted), mask [n,1,h,w]
/// (1 = valid input depth), gt [n,1,h,w], weight [n,1,h,w] = 1 + 4 * corrupted.
pub struct Batch {
    pub n: usize,
    pub h: usize,
    pub w: usize,
    pub rgb: Vec<f32>,
    pub depth: Vec<f32>,
    pub mask: Vec<f32>,
    pub gt: Vec<f32>,
    pub weight: Vec<f32>,
}

pub fn batch(n: usize, h: usize, w: usize, seed: u64) -> Batch {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let hw = h * w;
    let rgb: Vec<f32> = (0..n * 3 * hw).map(|_| rng.random::<f32>()).collect();
    let mut gt = vec![0f32; n * hw];
    let mut depth = vec![0f32; n * hw];
    let mut mask = vec![0f32; n * hw];
    let mut weight = vec![0f32; n * hw];
    for b in 0..n {
        // a smooth ramp plus noise, so that the task is not pure noise
        let a: f32 = rng.random_range(0.4..1.5);
        let gx: f32 = rng.random_range(-0.5..0.5);
        let gy: f32 = rng.random_range(-0.5..0.5);
        for y in 0..h {
            for x in 0..w {
                let i = b * hw + y * w + x;
                let g = a + gx * x as f32 / w as f32 + gy * y as f32 / h as f32 + 0.02 * rng.random::<f32>();
                gt[i] = g.max(0.05);
                let corrupted = rng.random::<f32>() < 0.3;
                if corrupted {
                    depth[i] = 0.0;
                    mask[i] = 0.0;
                    weight[i] = 5.0;
                } else {
                    depth[i] = gt[i];
                    mask[i] = 1.0;
                    weight[i] = 1.0;
                }
            }
        }
    }
    Batch { n, h, w, rgb, depth, mask, gt, weight }
}

/// CPU time (user + system) of this process, in seconds.
pub fn cpu_time() -> f64 {
    unsafe {
        let mut ru: libc::rusage = std::mem::zeroed();
        libc::getrusage(libc::RUSAGE_SELF, &mut ru);
        ru.ru_utime.tv_sec as f64
            + ru.ru_utime.tv_usec as f64 * 1e-6
            + ru.ru_stime.tv_sec as f64
            + ru.ru_stime.tv_usec as f64 * 1e-6
    }
}

pub fn threads_of_process() -> String {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| s.lines().find(|l| l.starts_with("Threads:")).map(|l| l.trim().to_string()))
        .unwrap_or_default()
}

pub fn loadavg() -> String {
    std::fs::read_to_string("/proc/loadavg").unwrap_or_default().split_whitespace().take(3).collect::<Vec<_>>().join(" ")
}

/// Simple argument parsing: `--key value` pairs.
pub fn arg(key: &str, default: &str) -> String {
    let args: Vec<String> = std::env::args().collect();
    for i in 0..args.len() {
        if args[i] == format!("--{key}") && i + 1 < args.len() {
            return args[i + 1].clone();
        }
    }
    default.to_string()
}

pub fn checksum(v: &[f32]) -> (f64, f64) {
    let s: f64 = v.iter().map(|&x| x as f64).sum();
    let s2: f64 = v.iter().map(|&x| (x as f64) * (x as f64)).sum();
    (s / v.len() as f64, (s2 / v.len() as f64).sqrt())
}

/// FNV-1a over the bit patterns of all weights, in list order.
pub fn weight_hash(vals: &[(String, Vec<f32>)]) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    for (name, v) in vals {
        for b in name.bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x100000001b3);
        }
        for x in v {
            for b in x.to_bits().to_le_bytes() {
                h ^= b as u64;
                h = h.wrapping_mul(0x100000001b3);
            }
        }
    }
    h
}

/// Multiply-accumulate count of one forward pass at h x w (batch 1), convs only.
pub fn macs(cfg: &Cfg, h: usize, w: usize) -> f64 {
    let (mut h0, mut w0) = (h, w);
    if cfg.half {
        h0 /= 2;
        w0 /= 2;
    }
    let mut total = 0f64;
    let wd = cfg.widths;
    // encoders + fusion
    let (mut hh, mut ww) = (h0, w0);
    let mut cins = [3usize, 2usize];
    for i in 0..5 {
        hh /= 2;
        ww /= 2;
        let px = (hh * ww) as f64;
        for c in cins.iter_mut() {
            total += px * (*c * 9 * wd[i] + wd[i] * 9 * wd[i]) as f64;
            *c = wd[i];
        }
        total += px * (2 * wd[i] * wd[i] + 43 * wd[i] + wd[i] * wd[i]) as f64;
    }
    // decoder: stage k output at h0 / 2^(4-k)
    let mut cin = wd[4];
    for k in 0..4 {
        let j = 3 - k;
        let px = ((h0 >> (j + 1)) * (w0 >> (j + 1))) as f64;
        total += px * ((cin + wd[j]) * 9 * wd[j]) as f64;
        cin = wd[j];
    }
    total += (h0 * w0) as f64 * (wd[0] * 9) as f64;
    if cfg.half {
        total += (h * w) as f64 * (6 * 9 * cfg.refine + cfg.refine * 9) as f64;
    }
    total
}
