#![allow(deprecated)] // burn-candle is deprecated in burn 0.21 (removed in 0.22)
#[path = "../../spec.rs"]
mod spec;

use anyhow::Result;
use burn::module::Param;
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::PaddingConfig2d;
use burn::optim::{AdamWConfig, GradientsParams, Optimizer};
use burn::prelude::*;
use burn::tensor::activation::{relu, softplus};
use burn::tensor::module::{avg_pool2d, conv2d, interpolate};
use burn::tensor::ops::{ConvOptions, InterpolateMode, InterpolateOptions, PadMode};
use burn::tensor::backend::{AutodiffBackend, Backend};
use burn::backend::{Autodiff, Candle, candle::CandleDevice};
use spec::Cfg;
use std::collections::HashMap;
use std::time::Instant;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Dw {
    /// three burn conv2d with groups = channels
    Grouped,
    /// the three kernels summed into one 5x5 depthwise kernel (exact), one conv2d groups = channels
    Merged,
}

#[derive(Module, Debug)]
struct Enc<B: Backend> {
    c1: Conv2d<B>,
    c2: Conv2d<B>,
}

#[derive(Module, Debug)]
struct Fuse<B: Backend> {
    reduce: Conv2d<B>,
    dw3: Conv2d<B>,
    dw5: Conv2d<B>,
    dwd: Conv2d<B>,
    proj: Conv2d<B>,
}

#[derive(Module, Debug)]
struct Refine<B: Backend> {
    c1: Conv2d<B>,
    c2: Conv2d<B>,
}

#[derive(Module, Debug)]
struct Net<B: Backend> {
    rgb: Vec<Enc<B>>,
    dep: Vec<Enc<B>>,
    fuse: Vec<Fuse<B>>,
    dec: Vec<Conv2d<B>>,
    head: Conv2d<B>,
    refine: Option<Refine<B>>,
}

struct Builder<'a, B: Backend> {
    vals: HashMap<String, (Vec<usize>, Vec<f32>)>,
    dev: &'a B::Device,
}

impl<B: Backend> Builder<'_, B> {
    fn conv(&self, name: &str, cin: usize, cout: usize, k: usize, stride: usize, pad: usize, dil: usize, groups: usize) -> Conv2d<B> {
        let mut c = Conv2dConfig::new([cin, cout], [k, k])
            .with_stride([stride, stride])
            .with_padding(PaddingConfig2d::Explicit(pad, pad, pad, pad))
            .with_dilation([dil, dil])
            .with_groups(groups)
            .init(self.dev);
        let (ws, wv) = self.vals.get(&format!("{name}.weight")).unwrap().clone();
        let (bs, bv) = self.vals.get(&format!("{name}.bias")).unwrap().clone();
        c.weight = Param::from_tensor(Tensor::<B, 4>::from_data(TensorData::new(wv, ws), self.dev));
        c.bias = Some(Param::from_tensor(Tensor::<B, 1>::from_data(TensorData::new(bv, bs), self.dev)));
        c
    }
}

fn build<B: Backend>(cfg: &Cfg, seed: u64, dev: &B::Device) -> Net<B> {
    let vals = spec::init_values(cfg, seed).into_iter().map(|(p, v)| (p.name, (p.shape, v))).collect();
    let b = Builder::<B> { vals, dev };
    let w = cfg.widths;
    let enc = |branch: &str, cin0: usize| {
        let mut cin = cin0;
        (0..5)
            .map(|i| {
                let e = Enc {
                    c1: b.conv(&format!("{branch}.{i}.c1"), cin, w[i], 3, 2, 1, 1, 1),
                    c2: b.conv(&format!("{branch}.{i}.c2"), w[i], w[i], 3, 1, 1, 1, 1),
                };
                cin = w[i];
                e
            })
            .collect::<Vec<_>>()
    };
    let rgb = enc("rgb", 3);
    let dep = enc("dep", 2);
    let fuse = (0..5)
        .map(|i| Fuse {
            reduce: b.conv(&format!("fuse.{i}.reduce"), 2 * w[i], w[i], 1, 1, 0, 1, 1),
            dw3: b.conv(&format!("fuse.{i}.dw3"), w[i], w[i], 3, 1, 1, 1, w[i]),
            dw5: b.conv(&format!("fuse.{i}.dw5"), w[i], w[i], 5, 1, 2, 1, w[i]),
            dwd: b.conv(&format!("fuse.{i}.dwd"), w[i], w[i], 3, 1, 2, 2, w[i]),
            proj: b.conv(&format!("fuse.{i}.proj"), w[i], w[i], 1, 1, 0, 1, 1),
        })
        .collect();
    let mut cin = w[4];
    let dec = (0..4)
        .map(|k| {
            let j = 3 - k;
            let c = b.conv(&format!("dec.{k}"), cin + w[j], w[j], 3, 1, 1, 1, 1);
            cin = w[j];
            c
        })
        .collect();
    let head = b.conv("head", w[0], 1, 3, 1, 1, 1, 1);
    let refine = cfg.half.then(|| Refine {
        c1: b.conv("refine.c1", 6, cfg.refine, 3, 1, 1, 1, 1),
        c2: b.conv("refine.c2", cfg.refine, 1, 3, 1, 1, 1, 1),
    });
    Net { rgb, dep, fuse, dec, head, refine }
}

fn up2<B: Backend>(x: Tensor<B, 4>) -> Tensor<B, 4> {
    // burn-candle has no interpolate_backward: nearest x2 as reshape + expand + reshape instead
    // (same values as interpolate(Nearest), differentiable through generic ops)
    let [n, c, h, w] = x.dims();
    let _ = (interpolate::<B>, InterpolateOptions::new(InterpolateMode::Nearest));
    x.reshape([n, c, h, 1, w, 1]).expand([n, c, h, 2, w, 2]).reshape([n, c, 2 * h, 2 * w])
}

fn dilate3<B: Backend>(w: Tensor<B, 4>) -> Tensor<B, 4> {
    let [c, _, _, _] = w.dims();
    let z = w.zeros_like();
    let cols = Tensor::<B, 4>::stack::<5>(vec![w, z], 4).reshape([c, 1, 3, 6]).narrow(3, 0, 5);
    let z2 = cols.zeros_like();
    Tensor::<B, 4>::stack::<5>(vec![cols, z2], 3).reshape([c, 1, 6, 5]).narrow(2, 0, 5)
}

impl<B: Backend> Fuse<B> {
    fn forward(&self, r: Tensor<B, 4>, d: Tensor<B, 4>, dw: Dw) -> Tensor<B, 4> {
        let t = relu(self.reduce.forward(Tensor::cat(vec![r, d], 1)));
        let s = match dw {
            Dw::Grouped => self.dw3.forward(t.clone()) + self.dw5.forward(t.clone()) + self.dwd.forward(t),
            Dw::Merged => {
                let c = self.dw5.weight.dims()[0];
                let w3 = self.dw3.weight.val().pad((1, 1, 1, 1), PadMode::Constant(0.0));
                let wk = self.dw5.weight.val() + w3 + dilate3(self.dwd.weight.val());
                let bk = self.dw3.bias.as_ref().unwrap().val()
                    + self.dw5.bias.as_ref().unwrap().val()
                    + self.dwd.bias.as_ref().unwrap().val();
                conv2d(t, wk, Some(bk), ConvOptions::new([1, 1], [2, 2], [1, 1], c))
            }
        };
        self.proj.forward(relu(s))
    }
}

impl<B: Backend> Net<B> {
    fn unet(&self, rgb: Tensor<B, 4>, dep: Tensor<B, 4>, dw: Dw) -> Tensor<B, 4> {
        let (mut r, mut d) = (rgb, dep);
        let mut skips = Vec::new();
        for i in 0..5 {
            r = relu(self.rgb[i].c2.forward(relu(self.rgb[i].c1.forward(r))));
            d = relu(self.dep[i].c2.forward(relu(self.dep[i].c1.forward(d))));
            skips.push(self.fuse[i].forward(r.clone(), d.clone(), dw));
        }
        let mut x = skips[4].clone();
        for k in 0..4 {
            let j = 3 - k;
            x = relu(self.dec[k].forward(Tensor::cat(vec![up2(x), skips[j].clone()], 1)));
        }
        self.head.forward(up2(x))
    }

    fn forward(&self, rgb: Tensor<B, 4>, depth: Tensor<B, 4>, mask: Tensor<B, 4>, dw: Dw) -> Tensor<B, 4> {
        match &self.refine {
            None => softplus(self.unet(rgb, Tensor::cat(vec![depth, mask], 1), dw), 1.0),
            Some(rf) => {
                                let rs = avg_pool2d(rgb.clone(), [2, 2], [2, 2], [0, 0], true, false);
                let ds = Tensor::cat(vec![avg_pool2d(depth.clone(), [2, 2], [2, 2], [0, 0], true, false), avg_pool2d(mask.clone(), [2, 2], [2, 2], [0, 0], true, false)], 1);
                let coarse = softplus(self.unet(rs, ds, dw), 1.0);
                let up = up2(coarse);
                let x = Tensor::cat(vec![up.clone(), rgb, depth, mask], 1);
                let res = rf.c2.forward(relu(rf.c1.forward(x)));
                softplus(up + res, 1.0)
            }
        }
    }
}

struct Inputs<B: Backend> {
    rgb: Tensor<B, 4>,
    depth: Tensor<B, 4>,
    mask: Tensor<B, 4>,
    gt: Tensor<B, 4>,
    weight: Tensor<B, 4>,
}

fn inputs<B: Backend>(n: usize, h: usize, w: usize, seed: u64, dev: &B::Device) -> Inputs<B> {
    let b = spec::batch(n, h, w, seed);
    let t = |v: Vec<f32>, c: usize| Tensor::<B, 4>::from_data(TensorData::new(v, [n, c, h, w]), dev);
    Inputs { rgb: t(b.rgb, 3), depth: t(b.depth, 1), mask: t(b.mask, 1), gt: t(b.gt, 1), weight: t(b.weight, 1) }
}

fn median(v: &mut Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

fn train<B: AutodiffBackend>(cfg: &Cfg, dev: &B::Device, dw: Dw, steps: usize, batch: usize, size: usize, seed: u64, report: bool) -> (Net<B>, Vec<f64>, Vec<f64>, Vec<f32>) {
    B::seed(dev, seed);
    let mut net = build(cfg, seed, dev);
    let mut opt = AdamWConfig::new().with_weight_decay(1e-4).init::<B, Net<B>>();
    let (mut walls, mut cpus, mut losses) = (Vec::new(), Vec::new(), Vec::new());
    for s in 0..steps {
        let x = inputs::<B>(batch, size, size, 1000 + seed * 7919 + s as u64, dev);
        let t0 = Instant::now();
        let c0 = spec::cpu_time();
        let pred = net.forward(x.rgb, x.depth, x.mask, dw);
        let loss = (pred - x.gt).abs().mul(x.weight).mean();
        let grads = loss.backward();
        let grads = GradientsParams::from_grads(grads, &net);
        net = opt.step(1e-3, net, grads);
        let l: f32 = loss.into_scalar().elem();
        walls.push(t0.elapsed().as_secs_f64());
        cpus.push(spec::cpu_time() - c0);
        losses.push(l);
        if report {
            eprintln!("step {s} loss {l:.5} wall {:.3}s cpu {:.3}s", walls[s], cpus[s]);
        }
    }
    (net, walls, cpus, losses)
}

type Fw = Candle<f32, i64>;
type Ad = Autodiff<Fw>;

fn main() -> Result<()> {
    let backend = "candle".to_string();
    let mode = spec::arg("mode", "fwd");
    let model = spec::arg("model", "a");
    let dw = match spec::arg("dw", "merged").as_str() {
        "grouped" => Dw::Grouped,
        "merged" => Dw::Merged,
        s => panic!("dw {s}"),
    };
    let iters: usize = spec::arg("iters", "5").parse()?;
    let size: usize = spec::arg("size", "256").parse()?;
    let batch: usize = spec::arg("batch", "8").parse()?;
    let seed: u64 = spec::arg("seed", "0").parse()?;
    let cfg = Cfg::by_name(&model);
    let dev = CandleDevice::Cpu;
    let tag = format!(
        "engine=burn021-{backend} model={model} dw={:?} mode={mode} params={} threads_env={} load=\"{}\"",
        dw,
        spec::n_params(&cfg),
        std::env::var("RAYON_NUM_THREADS").unwrap_or_default(),
        spec::loadavg()
    );
    match mode.as_str() {
        "fwd" => {
            let net = build::<Fw>(&cfg, seed, &dev);
            let x = inputs::<Fw>(1, size, size, 1, &dev);
            let mut out = net.forward(x.rgb.clone(), x.depth.clone(), x.mask.clone(), dw);
            let _ = out.clone().into_data();
            let (mut walls, mut cpus) = (Vec::new(), Vec::new());
            for _ in 0..iters {
                let t0 = Instant::now();
                let c0 = spec::cpu_time();
                out = net.forward(x.rgb.clone(), x.depth.clone(), x.mask.clone(), dw);
                let _: f32 = out.clone().sum().into_scalar().elem();
                walls.push(t0.elapsed().as_secs_f64() * 1e3);
                cpus.push((spec::cpu_time() - c0) * 1e3);
            }
            let v: Vec<f32> = out.into_data().to_vec().unwrap();
            let (m, r) = spec::checksum(&v);
            println!(
                "{tag} size={size} iters={iters} wall_ms_med={:.1} wall_ms_min={:.1} cpu_ms_med={:.1} cpu_ms_min={:.1} gmacs={:.3} out_mean={m:.6} out_rms={r:.6} {}",
                median(&mut walls.clone()),
                walls.iter().cloned().fold(f64::MAX, f64::min),
                median(&mut cpus.clone()),
                cpus.iter().cloned().fold(f64::MAX, f64::min),
                spec::macs(&cfg, size, size) / 1e9,
                spec::threads_of_process()
            );
        }
        "train" => {
            let (_net, walls, cpus, losses) = train::<Ad>(&cfg, &dev, dw, iters + 1, batch, size, seed, true);
            let mut w = walls[1..].to_vec();
            let mut c = cpus[1..].to_vec();
            println!(
                "{tag} size={size} batch={batch} steps={iters} wall_s_med={:.3} wall_s_min={:.3} cpu_s_med={:.3} cpu_s_min={:.3} first_loss={:.5} last_loss={:.5} {}",
                median(&mut w),
                w.iter().cloned().fold(f64::MAX, f64::min),
                median(&mut c),
                c.iter().cloned().fold(f64::MAX, f64::min),
                losses[0],
                losses[losses.len() - 1],
                spec::threads_of_process()
            );
        }
        _ => panic!("mode"),
    }
    Ok(())
}
