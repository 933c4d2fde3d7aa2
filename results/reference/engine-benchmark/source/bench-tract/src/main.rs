//! tract (inference only). The network is written as an ONNX graph (ModelProto) directly from Rust
//! with tract-onnx's own protobuf types (no Python / torch), saved as .onnx, and loaded by tract.
//! Weights come from the shared seeded init (spec.rs) or, with `--load file.safetensors`, from a
//! safetensors file by name (e.g. one written by the candle or burn bench).
#[path = "../../spec.rs"]
mod spec;

use anyhow::Result;
use prost::Message;
use spec::Cfg;
use std::collections::HashMap;
use std::time::Instant;
use tract_onnx::pb;
use tract_onnx::prelude::*;

struct G {
    nodes: Vec<pb::NodeProto>,
    inits: Vec<pb::TensorProto>,
    w: HashMap<String, (Vec<usize>, Vec<f32>)>,
    n: usize,
    merged: bool,
}

fn ints(name: &str, v: &[i64]) -> pb::AttributeProto {
    pb::AttributeProto { name: name.into(), r#type: 7, ints: v.to_vec(), ..Default::default() }
}
fn int(name: &str, v: i64) -> pb::AttributeProto {
    pb::AttributeProto { name: name.into(), r#type: 2, i: v, ..Default::default() }
}
fn string(name: &str, v: &str) -> pb::AttributeProto {
    pb::AttributeProto { name: name.into(), r#type: 3, s: v.as_bytes().to_vec(), ..Default::default() }
}
fn tensor(name: &str, dims: &[usize], v: Vec<f32>) -> pb::TensorProto {
    pb::TensorProto { name: name.into(), dims: dims.iter().map(|&d| d as i64).collect(), data_type: 1, float_data: v, ..Default::default() }
}

impl G {
    fn node(&mut self, op: &str, inputs: &[&str], attrs: Vec<pb::AttributeProto>) -> String {
        self.n += 1;
        let out = format!("{op}_{}", self.n);
        self.nodes.push(pb::NodeProto {
            input: inputs.iter().map(|s| s.to_string()).collect(),
            output: vec![out.clone()],
            name: out.clone(),
            op_type: op.into(),
            attribute: attrs,
            ..Default::default()
        });
        out
    }
    fn init(&mut self, name: &str, dims: &[usize], v: Vec<f32>) {
        self.inits.push(tensor(name, dims, v));
    }
    fn conv_w(&mut self, x: &str, wname: &str, wshape: &[usize], wv: Vec<f32>, bv: Vec<f32>, pad: usize, stride: usize, dil: usize, groups: usize) -> String {
        let k = wshape[2] as i64;
        self.init(&format!("{wname}.weight"), wshape, wv);
        self.init(&format!("{wname}.bias"), &[wshape[0]], bv);
        let (wn, bn) = (format!("{wname}.weight"), format!("{wname}.bias"));
        let p = pad as i64;
        self.node(
            "Conv",
            &[x, &wn, &bn],
            vec![ints("kernel_shape", &[k, k]), ints("pads", &[p, p, p, p]), ints("strides", &[stride as i64; 2]), ints("dilations", &[dil as i64; 2]), int("group", groups as i64)],
        )
    }
    fn conv(&mut self, x: &str, name: &str, pad: usize, stride: usize, dil: usize, groups: usize) -> String {
        let (ws, wv) = self.w[&format!("{name}.weight")].clone();
        let (_, bv) = self.w[&format!("{name}.bias")].clone();
        self.conv_w(x, name, &ws, wv, bv, pad, stride, dil, groups)
    }
    fn relu(&mut self, x: &str) -> String {
        self.node("Relu", &[x], vec![])
    }
    fn cat(&mut self, xs: &[&str]) -> String {
        self.node("Concat", xs, vec![int("axis", 1)])
    }
    fn add(&mut self, a: &str, b: &str) -> String {
        self.node("Add", &[a, b], vec![])
    }
    fn up2(&mut self, x: &str) -> String {
        if !self.inits.iter().any(|t| t.name == "scales2") {
            self.init("scales2", &[4], vec![1.0, 1.0, 2.0, 2.0]);
        }
        self.node(
            "Resize",
            &[x, "", "scales2"],
            vec![string("mode", "nearest"), string("coordinate_transformation_mode", "asymmetric"), string("nearest_mode", "floor")],
        )
    }
    fn pool2(&mut self, x: &str) -> String {
        self.node("AveragePool", &[x], vec![ints("kernel_shape", &[2, 2]), ints("strides", &[2, 2])])
    }

    fn fuse(&mut self, r: &str, d: &str, i: usize, c: usize) -> String {
        let x = self.cat(&[r, d]);
        let t = self.conv(&x, &format!("fuse.{i}.reduce"), 0, 1, 1, 1);
        let t = self.relu(&t);
        let s = if !self.merged {
            let a = self.conv(&t, &format!("fuse.{i}.dw3"), 1, 1, 1, c);
            let b = self.conv(&t, &format!("fuse.{i}.dw5"), 2, 1, 1, c);
            let e = self.conv(&t, &format!("fuse.{i}.dwd"), 2, 1, 2, c);
            let ab = self.add(&a, &b);
            self.add(&ab, &e)
        } else {
            // exact re-parameterisation: one 5x5 depthwise kernel = dw5 + pad(dw3) + dilate(dwd)
            let (_, w3) = &self.w[&format!("fuse.{i}.dw3.weight")];
            let (_, w5) = &self.w[&format!("fuse.{i}.dw5.weight")];
            let (_, wd) = &self.w[&format!("fuse.{i}.dwd.weight")];
            let mut k = w5.clone();
            for ch in 0..c {
                for y in 0..3 {
                    for x in 0..3 {
                        k[ch * 25 + (y + 1) * 5 + (x + 1)] += w3[ch * 9 + y * 3 + x];
                        k[ch * 25 + (2 * y) * 5 + 2 * x] += wd[ch * 9 + y * 3 + x];
                    }
                }
            }
            let b: Vec<f32> = (0..c)
                .map(|ch| {
                    self.w[&format!("fuse.{i}.dw3.bias")].1[ch] + self.w[&format!("fuse.{i}.dw5.bias")].1[ch] + self.w[&format!("fuse.{i}.dwd.bias")].1[ch]
                })
                .collect();
            self.conv_w(&t, &format!("fuse.{i}.dwmerged"), &[c, 1, 5, 5], k, b, 2, 1, 1, c)
        };
        let s = self.relu(&s);
        self.conv(&s, &format!("fuse.{i}.proj"), 0, 1, 1, 1)
    }

    fn unet(&mut self, rgb: &str, dep: &str, w: [usize; 5]) -> String {
        let (mut r, mut d) = (rgb.to_string(), dep.to_string());
        let mut skips = Vec::new();
        for i in 0..5 {
            for (branch, x) in [("rgb", &mut r), ("dep", &mut d)] {
                let y = self.conv(x, &format!("{branch}.{i}.c1"), 1, 2, 1, 1);
                let y = self.relu(&y);
                let y = self.conv(&y, &format!("{branch}.{i}.c2"), 1, 1, 1, 1);
                *x = self.relu(&y);
            }
            let (rr, dd) = (r.clone(), d.clone());
            skips.push(self.fuse(&rr, &dd, i, w[i]));
        }
        let mut x = skips[4].clone();
        for k in 0..4 {
            let j = 3 - k;
            let u = self.up2(&x);
            let c = self.cat(&[&u, &skips[j].clone()]);
            let y = self.conv(&c, &format!("dec.{k}"), 1, 1, 1, 1);
            x = self.relu(&y);
        }
        let u = self.up2(&x);
        self.conv(&u, "head", 1, 1, 1, 1)
    }
}

fn vi(name: &str, dims: &[usize]) -> pb::ValueInfoProto {
    use pb::tensor_shape_proto::{dimension::Value as DV, Dimension};
    pb::ValueInfoProto {
        name: name.into(),
        r#type: Some(pb::TypeProto {
            value: Some(pb::type_proto::Value::TensorType(pb::type_proto::Tensor {
                elem_type: 1,
                shape: Some(pb::TensorShapeProto {
                    dim: dims.iter().map(|&d| Dimension { value: Some(DV::DimValue(d as i64)), ..Default::default() }).collect(),
                }),
            })),
            ..Default::default()
        }),
        ..Default::default()
    }
}

fn build_proto(cfg: &Cfg, w: HashMap<String, (Vec<usize>, Vec<f32>)>, size: usize, merged: bool) -> pb::ModelProto {
    let mut g = G { nodes: vec![], inits: vec![], w, n: 0, merged };
    let out = if !cfg.half {
        let dep = g.cat(&["depth", "mask"]);
        let pre = g.unet("rgb", &dep, cfg.widths);
        g.node("Softplus", &[&pre], vec![])
    } else {
        let rs = g.pool2("rgb");
        let d2 = g.pool2("depth");
        let m2 = g.pool2("mask");
        let ds = g.cat(&[&d2, &m2]);
        let pre = g.unet(&rs, &ds, cfg.widths);
        let coarse = g.node("Softplus", &[&pre], vec![]);
        let up = g.up2(&coarse);
        let x = g.cat(&[&up, "rgb", "depth", "mask"]);
        let y = g.conv(&x, "refine.c1", 1, 1, 1, 1);
        let y = g.relu(&y);
        let res = g.conv(&y, "refine.c2", 1, 1, 1, 1);
        let s = g.add(&up, &res);
        g.node("Softplus", &[&s], vec![])
    };
    let graph = pb::GraphProto {
        name: format!("depth_repair_{}", cfg.name),
        node: g.nodes,
        initializer: g.inits,
        input: vec![vi("rgb", &[1, 3, size, size]), vi("depth", &[1, 1, size, size]), vi("mask", &[1, 1, size, size])],
        output: vec![vi(&out, &[1, 1, size, size])],
        ..Default::default()
    };
    pb::ModelProto {
        ir_version: 8,
        opset_import: vec![pb::OperatorSetIdProto { domain: String::new(), version: 13 }],
        producer_name: "engine-bench".into(),
        graph: Some(graph),
        ..Default::default()
    }
}

fn median(v: &mut Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

fn main() -> Result<()> {
    let model = spec::arg("model", "a");
    let dwarg = spec::arg("dw", "merged");
    let merged = match dwarg.as_str() {
        "grouped" => false,
        "merged" => true,
        s => panic!("dw {s}"),
    };
    let iters: usize = spec::arg("iters", "5").parse()?;
    let size: usize = spec::arg("size", "256").parse()?;
    let seed: u64 = spec::arg("seed", "0").parse()?;
    let load = spec::arg("load", "");
    let cfg = Cfg::by_name(&model);
    let w: HashMap<String, (Vec<usize>, Vec<f32>)> = if load.is_empty() {
        spec::init_values(&cfg, seed).into_iter().map(|(p, v)| (p.name, (p.shape, v))).collect()
    } else {
        // weights by name from a safetensors file
        let bytes = std::fs::read(&load)?;
        let st = safetensors::SafeTensors::deserialize(&bytes)?;
        spec::params(&cfg)
            .into_iter()
            .map(|p| {
                let t = st.tensor(&p.name).unwrap_or_else(|_| panic!("{} missing in {load}", p.name));
                assert_eq!(t.shape(), &p.shape[..], "{}", p.name);
                let v: Vec<f32> = t.data().chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
                (p.name, (p.shape, v))
            })
            .collect()
    };
    let t_load = Instant::now();
    let proto = build_proto(&cfg, w, size, merged);
    let path = format!("/var/tmp/engine-bench/out/depth_repair_{model}_{dwarg}_{size}.onnx");
    std::fs::write(&path, proto.encode_to_vec())?;
    let plan = tract_onnx::onnx().model_for_path(&path)?.into_optimized()?.into_runnable()?;
    let prep_ms = t_load.elapsed().as_secs_f64() * 1e3;
    let b = spec::batch(1, size, size, 1);
    let rgb = tract_ndarray::Array4::from_shape_vec((1, 3, size, size), b.rgb)?;
    let depth = tract_ndarray::Array4::from_shape_vec((1, 1, size, size), b.depth)?;
    let mask = tract_ndarray::Array4::from_shape_vec((1, 1, size, size), b.mask)?;
    let ins: TVec<TValue> = tvec!(Tensor::from(rgb).into(), Tensor::from(depth).into(), Tensor::from(mask).into());
    let mut out = plan.run(ins.clone())?; // warm-up
    let (mut walls, mut cpus) = (Vec::new(), Vec::new());
    for _ in 0..iters {
        let t0 = Instant::now();
        let c0 = spec::cpu_time();
        out = plan.run(ins.clone())?;
        walls.push(t0.elapsed().as_secs_f64() * 1e3);
        cpus.push((spec::cpu_time() - c0) * 1e3);
    }
    let v: Vec<f32> = out[0].to_plain_array_view::<f32>()?.iter().cloned().collect();
    let (m, r) = spec::checksum(&v);
    println!(
        "engine=tract model={model} dw={dwarg} mode=fwd params={} threads_env={} load=\"{}\" size={size} iters={iters} wall_ms_med={:.1} wall_ms_min={:.1} cpu_ms_med={:.1} cpu_ms_min={:.1} gmacs={:.3} out_mean={m:.6} out_rms={r:.6} prep_ms={prep_ms:.0} onnx={path} weights={} {}",
        spec::n_params(&cfg),
        std::env::var("RAYON_NUM_THREADS").unwrap_or_default(),
        spec::loadavg(),
        median(&mut walls.clone()),
        walls.iter().cloned().fold(f64::MAX, f64::min),
        median(&mut cpus.clone()),
        cpus.iter().cloned().fold(f64::MAX, f64::min),
        spec::macs(&cfg, size, size) / 1e9,
        if load.is_empty() { "spec-init" } else { &load },
        spec::threads_of_process()
    );
    Ok(())
}
