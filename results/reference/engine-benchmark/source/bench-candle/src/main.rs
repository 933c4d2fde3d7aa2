#[path = "../../spec.rs"]
mod spec;
mod dwop;

use anyhow::Result;
use candle_core::{DType, Device, Tensor, Var, D};
use candle_nn::{AdamW, Optimizer, ParamsAdamW};
use spec::Cfg;
use std::collections::HashMap;
use std::time::Instant;

/// How the three parallel depthwise convolutions of a fusion block are computed.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Dw {
    /// candle conv2d with groups = channels, three convolutions (3x3, 5x5, 3x3 dil 2)
    Grouped,
    /// per-channel taps: sum over kernel offsets of (shifted input view * per-channel weight)
    Shift,
    /// the three kernels summed into one 5x5 depthwise kernel (exact, linear), then `Shift`
    Merged,
    /// merged 5x5 kernel, computed by conv2d with groups = channels
    MergedGrouped,
    /// merged 5x5 kernel, hand-written depthwise CustomOp2 (forward + backward loops, dwop.rs)
    Custom,
    /// three kernels, each by the hand-written CustomOp2
    Custom3,
}

struct Net {
    cfg: Cfg,
    p: HashMap<String, Tensor>,
    dw: Dw,
}

fn dilate3(w: &Tensor) -> Result<Tensor> {
    // [c,1,3,3] -> [c,1,5,5] with the taps at even offsets (a dilation-2 3x3 kernel as a 5x5 kernel)
    let (c, _, _, _) = w.dims4()?;
    let z = w.zeros_like()?;
    let cols = Tensor::stack(&[w, &z], 4)?.reshape((c, 1, 3, 6))?.narrow(3, 0, 5)?; // [c,1,3,5]
    let z2 = cols.zeros_like()?;
    let rows = Tensor::stack(&[&cols, &z2], 3)?.reshape((c, 1, 6, 5))?.narrow(2, 0, 5)?;
    Ok(rows)
}

impl Net {
    fn w(&self, name: &str) -> &Tensor {
        self.p.get(name).unwrap_or_else(|| panic!("missing {name}"))
    }

    fn conv(&self, x: &Tensor, name: &str, pad: usize, stride: usize, dil: usize, groups: usize) -> Result<Tensor> {
        let w = self.w(&format!("{name}.weight"));
        let b = self.w(&format!("{name}.bias"));
        let y = x.conv2d(w, pad, stride, dil, groups)?;
        Ok(y.broadcast_add(&b.reshape((1, b.dim(0)?, 1, 1))?)?)
    }

    /// depthwise conv by taps, weight [c,1,k,k], bias [c]
    fn dw_shift(x: &Tensor, w: &Tensor, b: &Tensor, dil: usize) -> Result<Tensor> {
        let (_n, c, h, wd) = x.dims4()?;
        let k = w.dim(2)?;
        let pad = dil * (k - 1) / 2;
        let xp = x.pad_with_zeros(2, pad, pad)?.pad_with_zeros(3, pad, pad)?;
        let wf = w.reshape((c, k * k))?;
        let mut acc = b.reshape((1, c, 1, 1))?.broadcast_as(x.shape())?.contiguous()?;
        for ky in 0..k {
            let row = xp.narrow(2, ky * dil, h)?;
            for kx in 0..k {
                let tap = row.narrow(3, kx * dil, wd)?;
                let wk = wf.narrow(1, ky * k + kx, 1)?.reshape((1, c, 1, 1))?;
                acc = (acc + tap.broadcast_mul(&wk)?)?;
            }
        }
        Ok(acc)
    }

    fn fuse(&self, r: &Tensor, d: &Tensor, i: usize) -> Result<Tensor> {
        let c = self.cfg.widths[i];
        let x = Tensor::cat(&[r, d], 1)?;
        let t = self.conv(&x, &format!("fuse.{i}.reduce"), 0, 1, 1, 1)?.relu()?;
        let pre = format!("fuse.{i}");
        let s = match self.dw {
            Dw::Grouped => {
                let a = self.conv(&t, &format!("{pre}.dw3"), 1, 1, 1, c)?;
                let b = self.conv(&t, &format!("{pre}.dw5"), 2, 1, 1, c)?;
                let e = self.conv(&t, &format!("{pre}.dwd"), 2, 1, 2, c)?;
                ((a + b)? + e)?
            }
            Dw::Shift => {
                let a = Self::dw_shift(&t, self.w(&format!("{pre}.dw3.weight")), self.w(&format!("{pre}.dw3.bias")), 1)?;
                let b = Self::dw_shift(&t, self.w(&format!("{pre}.dw5.weight")), self.w(&format!("{pre}.dw5.bias")), 1)?;
                let e = Self::dw_shift(&t, self.w(&format!("{pre}.dwd.weight")), self.w(&format!("{pre}.dwd.bias")), 2)?;
                ((a + b)? + e)?
            }
            Dw::Custom3 => {
                let mut acc: Option<Tensor> = None;
                for (nm, dil) in [("dw3", 1usize), ("dw5", 1), ("dwd", 2)] {
                    let w = self.w(&format!("{pre}.{nm}.weight"));
                    let b = self.w(&format!("{pre}.{nm}.bias"));
                    let y = t.contiguous()?.apply_op2(&w.contiguous()?, dwop::DwConv { dil })?.broadcast_add(&b.reshape((1, c, 1, 1))?)?;
                    acc = Some(match acc { None => y, Some(a) => (a + y)? });
                }
                acc.unwrap()
            }
            Dw::Merged | Dw::MergedGrouped | Dw::Custom => {
                let w3 = self.w(&format!("{pre}.dw3.weight")).pad_with_zeros(2, 1, 1)?.pad_with_zeros(3, 1, 1)?;
                let w5 = self.w(&format!("{pre}.dw5.weight"));
                let wd = dilate3(self.w(&format!("{pre}.dwd.weight")))?;
                let wk = ((w5 + w3)? + wd)?;
                let bk = ((self.w(&format!("{pre}.dw3.bias")) + self.w(&format!("{pre}.dw5.bias")))?
                    + self.w(&format!("{pre}.dwd.bias")))?;
                if self.dw == Dw::Merged {
                    Self::dw_shift(&t, &wk, &bk, 1)?
                } else if self.dw == Dw::Custom {
                    t.contiguous()?.apply_op2(&wk.contiguous()?, dwop::DwConv { dil: 1 })?.broadcast_add(&bk.reshape((1, c, 1, 1))?)?
                } else {
                    t.conv2d(&wk, 2, 1, 1, c)?.broadcast_add(&bk.reshape((1, c, 1, 1))?)?
                }
            }
        };
        self.conv(&s.relu()?, &format!("{pre}.proj"), 0, 1, 1, 1)
    }

    fn unet(&self, rgb: &Tensor, dep: &Tensor) -> Result<Tensor> {
        let mut r = rgb.clone();
        let mut d = dep.clone();
        let mut skips = Vec::new();
        for i in 0..5 {
            r = self.conv(&r, &format!("rgb.{i}.c1"), 1, 2, 1, 1)?.relu()?;
            r = self.conv(&r, &format!("rgb.{i}.c2"), 1, 1, 1, 1)?.relu()?;
            d = self.conv(&d, &format!("dep.{i}.c1"), 1, 2, 1, 1)?.relu()?;
            d = self.conv(&d, &format!("dep.{i}.c2"), 1, 1, 1, 1)?.relu()?;
            skips.push(self.fuse(&r, &d, i)?);
        }
        let mut x = skips[4].clone();
        for k in 0..4 {
            let j = 3 - k;
            let (_, _, h, w) = x.dims4()?;
            x = x.upsample_nearest2d(2 * h, 2 * w)?;
            x = Tensor::cat(&[&x, &skips[j]], 1)?;
            x = self.conv(&x, &format!("dec.{k}"), 1, 1, 1, 1)?.relu()?;
        }
        let (_, _, h, w) = x.dims4()?;
        let x = x.upsample_nearest2d(2 * h, 2 * w)?;
        self.conv(&x, "head", 1, 1, 1, 1) // pre-activation
    }

    fn forward(&self, rgb: &Tensor, depth: &Tensor, mask: &Tensor) -> Result<Tensor> {
        if !self.cfg.half {
            let dep = Tensor::cat(&[depth, mask], 1)?;
            return softplus(&self.unet(rgb, &dep)?);
        }
        let rs = rgb.avg_pool2d(2)?;
        let ds = Tensor::cat(&[&depth.avg_pool2d(2)?, &mask.avg_pool2d(2)?], 1)?;
        let coarse = softplus(&self.unet(&rs, &ds)?)?;
        let (_, _, h, w) = coarse.dims4()?;
        let up = coarse.upsample_nearest2d(2 * h, 2 * w)?;
        let x = Tensor::cat(&[&up, rgb, depth, mask], 1)?;
        let x = self.conv(&x, "refine.c1", 1, 1, 1, 1)?.relu()?;
        let res = self.conv(&x, "refine.c2", 1, 1, 1, 1)?;
        softplus(&(up + res)?)
    }
}

fn softplus(x: &Tensor) -> Result<Tensor> {
    // relu(x) + log(1 + exp(-|x|))
    Ok((x.relu()? + x.abs()?.neg()?.exp()?.affine(1.0, 1.0)?.log()?)?)
}

fn t4(v: &[f32], n: usize, c: usize, h: usize, w: usize, dev: &Device) -> Result<Tensor> {
    Ok(Tensor::from_slice(v, (n, c, h, w), dev)?)
}

struct Inputs {
    rgb: Tensor,
    depth: Tensor,
    mask: Tensor,
    gt: Tensor,
    weight: Tensor,
}

fn inputs(n: usize, h: usize, w: usize, seed: u64, dev: &Device) -> Result<Inputs> {
    let b = spec::batch(n, h, w, seed);
    Ok(Inputs {
        rgb: t4(&b.rgb, n, 3, h, w, dev)?,
        depth: t4(&b.depth, n, 1, h, w, dev)?,
        mask: t4(&b.mask, n, 1, h, w, dev)?,
        gt: t4(&b.gt, n, 1, h, w, dev)?,
        weight: t4(&b.weight, n, 1, h, w, dev)?,
    })
}

fn init_vars(cfg: &Cfg, seed: u64, dev: &Device) -> Result<Vec<(String, Var)>> {
    spec::init_values(cfg, seed)
        .into_iter()
        .map(|(p, v)| Ok((p.name.clone(), Var::from_tensor(&Tensor::from_vec(v, p.shape.clone(), dev)?)?)))
        .collect()
}

fn median(v: &mut Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

fn loss_fn(net: &Net, x: &Inputs) -> Result<Tensor> {
    let pred = net.forward(&x.rgb, &x.depth, &x.mask)?;
    Ok((pred - &x.gt)?.abs()?.mul(&x.weight)?.mean_all()?)
}

fn train(cfg: &Cfg, dw: Dw, steps: usize, batch: usize, size: usize, seed: u64, report: bool) -> Result<(Vec<(String, Var)>, Vec<f64>, Vec<f64>, Vec<f32>)> {
    let dev = Device::Cpu;
    let vars = init_vars(cfg, seed, &dev)?;
    let net = Net { cfg: cfg.clone(), p: vars.iter().map(|(n, v)| (n.clone(), v.as_tensor().clone())).collect(), dw };
    let mut opt = AdamW::new(vars.iter().map(|(_, v)| v.clone()).collect(), ParamsAdamW { lr: 1e-3, weight_decay: 1e-4, ..Default::default() })?;
    let mut walls = Vec::new();
    let mut cpus = Vec::new();
    let mut losses = Vec::new();
    for s in 0..steps {
        let x = inputs(batch, size, size, 1000 + seed * 7919 + s as u64, &dev)?;
        let t0 = Instant::now();
        let c0 = spec::cpu_time();
        let loss = loss_fn(&net, &x)?;
        opt.backward_step(&loss)?;
        let l = loss.to_scalar::<f32>()?;
        walls.push(t0.elapsed().as_secs_f64());
        cpus.push(spec::cpu_time() - c0);
        losses.push(l);
        if report {
            eprintln!("step {s} loss {l:.5} wall {:.3}s cpu {:.3}s", walls[s], cpus[s]);
        }
    }
    Ok((vars, walls, cpus, losses))
}

fn main() -> Result<()> {
    let mode = spec::arg("mode", "fwd");
    let model = spec::arg("model", "a");
    let dw = match spec::arg("dw", "custom").as_str() {
        "grouped" => Dw::Grouped,
        "shift" => Dw::Shift,
        "merged" => Dw::Merged,
        "merged-grouped" => Dw::MergedGrouped,
        "custom" => Dw::Custom,
        "custom3" => Dw::Custom3,
        s => panic!("dw {s}"),
    };
    let iters: usize = spec::arg("iters", "5").parse()?;
    let size: usize = spec::arg("size", "256").parse()?;
    let batch: usize = spec::arg("batch", "8").parse()?;
    let seed: u64 = spec::arg("seed", "0").parse()?;
    let cfg = Cfg::by_name(&model);
    let dev = Device::Cpu;
    let tag = format!(
        "engine=candle model={model} dw={:?} mode={mode} params={} threads_env={} load=\"{}\"",
        dw,
        spec::n_params(&cfg),
        std::env::var("RAYON_NUM_THREADS").unwrap_or_default(),
        spec::loadavg()
    );
    match mode.as_str() {
        "fwd" => {
            let vals = spec::init_values(&cfg, seed);
            let p = vals.into_iter().map(|(p, v)| Ok((p.name, Tensor::from_vec(v, p.shape, &dev)?))).collect::<Result<HashMap<_, _>>>()?;
            let net = Net { cfg: cfg.clone(), p, dw };
            let x = inputs(1, size, size, 1, &dev)?;
            let mut out = net.forward(&x.rgb, &x.depth, &x.mask)?; // warm-up
            let (mut walls, mut cpus) = (Vec::new(), Vec::new());
            for _ in 0..iters {
                let t0 = Instant::now();
                let c0 = spec::cpu_time();
                out = net.forward(&x.rgb, &x.depth, &x.mask)?;
                let _ = out.sum_all()?.to_scalar::<f32>()?;
                walls.push(t0.elapsed().as_secs_f64() * 1e3);
                cpus.push((spec::cpu_time() - c0) * 1e3);
            }
            let v = out.flatten_all()?.to_vec1::<f32>()?;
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
            let (_vars, walls, cpus, losses) = train(&cfg, dw, iters + 1, batch, size, seed, true)?;
            // the first step is a warm-up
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
        "det" => {
            // a short training; weights saved by name to safetensors, hash of all weight bits printed
            let out = spec::arg("out", "/var/tmp/engine-bench/out/candle-det.safetensors");
            let (vars, _, _, losses) = train(&cfg, dw, iters, batch, size, seed, false)?;
            let named: Vec<(String, Vec<f32>)> =
                vars.iter().map(|(n, v)| Ok((n.clone(), v.as_tensor().flatten_all()?.to_vec1::<f32>()?))).collect::<Result<_>>()?;
            let map: HashMap<String, Tensor> = vars.iter().map(|(n, v)| (n.clone(), v.as_tensor().clone())).collect();
            candle_core::safetensors::save(&map, &out)?;
            println!("{tag} steps={iters} losses={:?} weight_hash={:016x} saved={out}", losses, spec::weight_hash(&named));
        }
        "st" => {
            // safetensors round trip by name: save init weights, load them into a fresh net, compare outputs
            let out = spec::arg("out", "/var/tmp/engine-bench/out/candle-init.safetensors");
            let vals = spec::init_values(&cfg, seed);
            let p = vals.into_iter().map(|(p, v)| Ok((p.name, Tensor::from_vec(v, p.shape, &dev)?))).collect::<Result<HashMap<_, _>>>()?;
            candle_core::safetensors::save(&p, &out)?;
            let net = Net { cfg: cfg.clone(), p, dw };
            let loaded = candle_core::safetensors::load(&out, &dev)?;
            let net2 = Net { cfg: cfg.clone(), p: loaded, dw };
            let x = inputs(1, size, size, 1, &dev)?;
            let a = net.forward(&x.rgb, &x.depth, &x.mask)?;
            let b = net2.forward(&x.rgb, &x.depth, &x.mask)?;
            let diff = (a - b)?.abs()?.max_all()?.to_scalar::<f32>()?;
            println!("{tag} safetensors_roundtrip_max_abs_diff={diff} saved={out}");
        }
        "dwcheck" => {
            // all depthwise paths give the same function
            let vals = spec::init_values(&cfg, seed);
            let p = vals.into_iter().map(|(p, v)| Ok((p.name, Tensor::from_vec(v, p.shape, &dev)?))).collect::<Result<HashMap<_, _>>>()?;
            let x = inputs(1, size, size, 1, &dev)?;
            let mut outs = Vec::new();
            for d in [Dw::Grouped, Dw::Shift, Dw::Merged, Dw::MergedGrouped, Dw::Custom, Dw::Custom3] {
                let net = Net { cfg: cfg.clone(), p: p.clone(), dw: d };
                outs.push(net.forward(&x.rgb, &x.depth, &x.mask)?);
            }
            for (i, o) in outs.iter().enumerate() {
                let diff = (o - &outs[0])?.abs()?.max_all()?.to_scalar::<f32>()?;
                println!("dw variant {i} max_abs_diff_vs_grouped={diff}");
            }
            let _ = D::Minus1;
            let _ = DType::F32;
        }
        "gradcheck" => {
            // gradients of the loss w.r.t. every parameter: built-in grouped conv vs the other paths
            let x = inputs(2, size, size, 3, &dev)?;
            let vars = init_vars(&cfg, seed, &dev)?;
            let mut grads_by = Vec::new();
            for d in [Dw::Grouped, Dw::Shift, Dw::Merged, Dw::Custom, Dw::Custom3] {
                let net = Net { cfg: cfg.clone(), p: vars.iter().map(|(n, v)| (n.clone(), v.as_tensor().clone())).collect(), dw: d };
                let loss = loss_fn(&net, &x)?;
                let g = loss.backward()?;
                let mut gs = Vec::new();
                for (n, v) in vars.iter() {
                    gs.push((n.clone(), g.get(v.as_tensor()).unwrap().flatten_all()?.to_vec1::<f32>()?));
                }
                grads_by.push((d, loss.to_scalar::<f32>()?, gs));
            }
            let (_, l0, g0) = &grads_by[0];
            for (d, l, g) in &grads_by {
                let mut worst = 0f32;
                let mut worst_name = String::new();
                for ((n, a), (_, b)) in g0.iter().zip(g.iter()) {
                    let scale = a.iter().map(|v| v.abs()).fold(0f32, f32::max).max(1e-12);
                    let e = a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0f32, f32::max) / scale;
                    if e > worst {
                        worst = e;
                        worst_name = n.clone();
                    }
                }
                println!("gradcheck {d:?}: loss {l} (grouped {l0}) worst relative grad diff {worst:.2e} at {worst_name}");
            }
        }
        _ => panic!("mode"),
    }
    Ok(())
}
