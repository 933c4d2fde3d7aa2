//! The network's forward pass, one function per block, over named parameter tensors (`Params`).
//!
//! After the MV-Actor paper's guided metric depth repair (appendix, "Depth Repair Network Architecture"):
//! - two encoders, RGB (3 channels) and depth (the pre-filled depth and its validity mask), of five scales of
//!   the paper's widths 24, 48, 48, 96, 96; each scale halves the resolution (a stride-2 3×3 convolution and a
//!   3×3 convolution, each with ReLU). The paper's third stream, a feed-forward depth prior (Pi3X / MoGe), is
//!   left out: no such weights are reachable here (README, "Learned depth repair").
//! - at every scale a fusion block: the streams concatenated, a 1×1 reduction (2w → w) with ReLU, the sum
//!   of parallel depthwise 3×3, 5×5 and dilation-2 3×3 convolutions, ReLU, and a 1×1 projection; its output
//!   is the decoder's skip connection;
//! - a four-stage decoder (nearest ×2, concatenated skip, 3×3 convolution, ReLU) and a 3×3 head.
//!
//! Two choices of this harness's keep the cost within 100 ms per 256² view on one core
//! (results/reference/engine-benchmark): the U-Net runs at half resolution (its inputs 2×2 average-pooled),
//! and a full-resolution refinement (3×3 6 → 16, ReLU, 3×3 16 → 1) on [corrected depth, RGB, pre-filled
//! depth, validity] sharpens its ×2-upsampled output. The depth stream's input is the sensor depth with its
//! holes pre-filled by the classical RGB-guided fill, and the network predicts a correction of it: the
//! output is `relu(prefill + up(unet) + refine)`, metric and non-negative.
//!
//! The three depthwise kernels act on one input and are summed, so they are computed as one 5×5 depthwise
//! convolution of kernel `dw5 + pad(dw3) + dilate(dwd)` (biases summed): exactly the same function, one
//! pass instead of three; the parameters stay the three kernels.

use crate::arch::Arch;
use burn_tensor::activation::relu;
use burn_tensor::module::{avg_pool2d, conv2d, interpolate};
use burn_tensor::ops::{AvgPoolOptions, ConvOptions, InterpolateMode, InterpolateOptions, PadMode};
use burn_tensor::Tensor;
use std::collections::BTreeMap;

/// The network's parameters by name: weights [out, in/groups, k, k] and biases [out].
#[derive(Clone, Debug)]
pub struct Params {
    pub arch: Arch,
    pub weights: BTreeMap<String, Tensor<4>>,
    pub biases: BTreeMap<String, Tensor<1>>,
}

impl Params {
    fn w(&self, layer: &str) -> Tensor<4> {
        self.weights[&format!("{layer}.weight")].clone()
    }
    fn b(&self, layer: &str) -> Tensor<1> {
        self.biases[&format!("{layer}.bias")].clone()
    }

    fn conv(&self, x: Tensor<4>, layer: &str, stride: usize, pad: usize) -> Tensor<4> {
        conv2d(
            x,
            self.w(layer),
            Some(self.b(layer)),
            ConvOptions::new([stride, stride], [pad, pad], [1, 1], 1),
        )
    }

    /// One encoder scale: stride-2 3×3, ReLU, 3×3, ReLU.
    fn encode(&self, x: Tensor<4>, branch: &str, scale: usize) -> Tensor<4> {
        let x = relu(self.conv(x, &format!("{branch}.{scale}.c1"), 2, 1));
        relu(self.conv(x, &format!("{branch}.{scale}.c2"), 1, 1))
    }

    /// The fusion block of one scale.
    fn fuse(&self, rgb: Tensor<4>, depth: Tensor<4>, scale: usize) -> Tensor<4> {
        let l = |s: &str| format!("fuse.{scale}.{s}");
        let t = relu(self.conv(Tensor::cat(vec![rgb, depth], 1), &l("reduce"), 1, 0));
        let channels = self.w(&l("dw5")).dims()[0];
        let kernel = self.w(&l("dw5"))
            + self.w(&l("dw3")).pad((1, 1, 1, 1), PadMode::Constant(0.0))
            + dilate_3x3(self.w(&l("dwd")));
        let bias = self.b(&l("dw5")) + self.b(&l("dw3")) + self.b(&l("dwd"));
        let s = conv2d(
            t,
            kernel,
            Some(bias),
            ConvOptions::new([1, 1], [2, 2], [1, 1], channels),
        );
        self.conv(relu(s), &l("proj"), 1, 0)
    }

    /// The U-Net on (RGB, depth stream): a one-channel correction at the inputs' resolution.
    fn unet(&self, rgb: Tensor<4>, depth: Tensor<4>) -> Tensor<4> {
        let (mut r, mut d) = (rgb, depth);
        let mut skips = Vec::with_capacity(5);
        for i in 0..5 {
            r = self.encode(r, "rgb", i);
            d = self.encode(d, "dep", i);
            skips.push(self.fuse(r.clone(), d.clone(), i));
        }
        let mut x = skips[4].clone();
        for k in 0..4 {
            x = relu(self.conv(
                Tensor::cat(vec![up2(x), skips[3 - k].clone()], 1),
                &format!("dec.{k}"),
                1,
                1,
            ));
        }
        self.conv(up2(x), "head", 1, 1)
    }

    /// The repaired depth [N, 1, H, W] from RGB in [0, 1] [N, 3, H, W], the pre-filled depth (metres) and the
    /// validity mask (1 = the sensor measured the pixel) [N, 1, H, W]; H and W multiples of `SIDE_MULTIPLE`.
    pub fn forward(&self, rgb: Tensor<4>, prefill: Tensor<4>, valid: Tensor<4>) -> Tensor<4> {
        let pool = || AvgPoolOptions::new([2, 2]);
        let rgb_half = avg_pool2d(rgb.clone(), pool());
        let depth_half = avg_pool2d(Tensor::cat(vec![prefill.clone(), valid.clone()], 1), pool());
        let corrected = prefill.clone() + up2(self.unet(rgb_half, depth_half));
        let x = Tensor::cat(vec![corrected.clone(), rgb, prefill, valid], 1);
        let residual = self.conv(relu(self.conv(x, "refine.c1", 1, 1)), "refine.c2", 1, 1);
        relu(corrected + residual)
    }
}

fn up2(x: Tensor<4>) -> Tensor<4> {
    let [_, _, h, w] = x.dims();
    interpolate(
        x,
        InterpolateOptions::new(InterpolateMode::Nearest).with_output_size([2 * h, 2 * w]),
    )
}

/// A 3×3 kernel [C, 1, 3, 3] as the 5×5 kernel of the same dilation-2 convolution (taps at even offsets).
fn dilate_3x3(w: Tensor<4>) -> Tensor<4> {
    let [c, _, _, _] = w.dims();
    let zeros = w.zeros_like();
    let cols = Tensor::stack::<5>(vec![w, zeros], 4)
        .reshape([c, 1, 3, 6])
        .narrow(3, 0, 5);
    let zeros = cols.zeros_like();
    Tensor::stack::<5>(vec![cols, zeros], 3)
        .reshape([c, 1, 6, 5])
        .narrow(2, 0, 5)
}
