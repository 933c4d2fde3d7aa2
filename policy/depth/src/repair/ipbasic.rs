//! IP-Basic-style morphological fill (Ku, Harakeh & Waslander, "In Defense of Classical Image Processing",
//! CRV 2018; kujason/ip_basic), rescaled from KITTI LiDAR to 256×256 tabletop RGB-D.
//!
//! IP-Basic works on inverted depth (max − z, 0 = empty) so that dilation, a max filter, lets the nearer
//! surface win. Its multiscale variant dilates each depth bin with its own kernel (near objects are larger in
//! the image); then it closes small gaps, fills empties from a 7×7 dilation and large holes from a 31×31 one,
//! and smooths with a 5×5 median and a 5×5 Gaussian. Rescaled here: bins at 0.3 and 0.8 m instead of 15 and
//! 30 m, an inversion offset of 4 m instead of 100 m, a 15×15 large fill whose window doubles until no hole
//! is left (blocks here reach 60 px; one 31×31 pass would leave their centres empty), and a 3×3 median and
//! Gaussian for images about a fifth of KITTI's width. The "extend the top rows"
//! step is KITTI-specific (the LiDAR does not see the top of the image) and is left out. The smoothing is
//! computed only where it reaches a filled pixel: the caller keeps every observed pixel as it was.

use super::input::RepairInput;
use crate::filter::{dilate, dilate_diamond, erode, square, Max};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IpBasicParams {
    /// Bin edges (m) between the near (7×7 diamond), middle (5×5 diamond) and far (3×3 cross) kernels.
    pub bins: [f32; 2],
    /// Inversion offset (m); raised to just beyond the farthest valid pixel when that is farther.
    pub max_depth: f32,
    /// Half-width of the first square large-hole dilation (7 = 15×15); it doubles on each further pass.
    pub large_fill_radius: usize,
    /// Half-width of the final median and Gaussian (IP-Basic: 2, i.e. 5×5, at KITTI's 1242 px width).
    pub smooth_radius: usize,
}

impl Default for IpBasicParams {
    fn default() -> Self {
        IpBasicParams {
            bins: [0.3, 0.8],
            max_depth: 4.0,
            large_fill_radius: 7,
            smooth_radius: 1,
        }
    }
}

/// Values at or below this (in inverted metres) count as empty, as IP-Basic's 0.1 m.
const EMPTY: f32 = 1e-3;

/// The `ipbasic` repair.
pub fn ip_basic_fill(input: &RepairInput<'_>, p: &IpBasicParams) -> Vec<f32> {
    let (w, h) = (input.width, input.height);
    let n = w * h;
    let known: Vec<bool> = (0..n).map(|i| input.known(i)).collect();
    let far_most = (0..n)
        .filter(|&i| known[i])
        .map(|i| input.depth[i])
        .fold(0f32, f32::max);
    if far_most == 0.0 {
        return vec![0.0; n];
    }
    let max_d = p.max_depth.max(far_most + 0.1);
    let inv: Vec<f32> = (0..n)
        .map(|i| if known[i] { max_d - input.depth[i] } else { 0.0 })
        .collect();

    // Multiscale dilation by depth bin; nearer bins are applied last, so they win.
    // Kernels: far 3×3 cross (diamond of radius 1), middle 5×5 diamond, near 7×7 diamond.
    let mut s = inv.clone();
    for (lo, hi, radius) in [
        (p.bins[1], f32::INFINITY, 1),
        (p.bins[0], p.bins[1], 2),
        (0.0, p.bins[0], 3),
    ] {
        let in_bin = |i: usize| known[i] && input.depth[i] >= lo && input.depth[i] < hi;
        if !(0..n).any(in_bin) {
            continue;
        }
        let layer: Vec<f32> = (0..n).map(|i| if in_bin(i) { inv[i] } else { 0.0 }).collect();
        for (si, li) in s.iter_mut().zip(dilate_diamond(&layer, w, radius)) {
            if li > EMPTY {
                *si = li;
            }
        }
    }

    // Close small gaps (5×5), then fill empties from a 7×7 dilation, then large holes: a 15×15 dilation whose
    // window doubles on each further pass (the filter's cost does not depend on its size), so a hole of any
    // size closes in a few passes.
    s = erode(&dilate(&s, w, 2), w, 2);
    let fill_from = |s: &mut Vec<f32>, r: usize| {
        let d = dilate(s, w, r);
        for (si, di) in s.iter_mut().zip(d) {
            if *si <= EMPTY {
                *si = di;
            }
        }
    };
    fill_from(&mut s, 3);
    let mut r = p.large_fill_radius.max(1);
    while s.iter().any(|&v| v <= EMPTY) && r < 2 * w.max(h) {
        fill_from(&mut s, r);
        r *= 2;
    }

    // Median, then Gaussian (OpenCV's default σ for the size), both of side 2·smooth_radius + 1 and only
    // where they reach a pixel to fill: the median within smooth_radius of one, the Gaussian at it.
    let sr = p.smooth_radius;
    let to_fill = input.invalid;
    let near_fill = square(to_fill, w, sr, Max);
    let window = |y: usize, x: usize| {
        (y.saturating_sub(sr)..=(y + sr).min(h - 1))
            .flat_map(move |yy| (x.saturating_sub(sr)..=(x + sr).min(w - 1)).map(move |xx| (yy, xx)))
    };
    let mut med = s.clone();
    let mut win = Vec::with_capacity((2 * sr + 1).pow(2));
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            if !near_fill[i] || s[i] <= EMPTY {
                continue;
            }
            win.clear();
            win.extend(window(y, x).map(|(yy, xx)| s[yy * w + xx]));
            let k = win.len() / 2;
            med[i] = *win.select_nth_unstable_by(k, f32::total_cmp).1;
        }
    }
    let ksize = 2 * sr + 1;
    let sigma = 0.3 * ((ksize as f32 - 1.0) * 0.5 - 1.0) + 0.8;
    let taps: Vec<f32> = (0..=sr)
        .map(|d| (-((d as f32).powi(2)) / (2.0 * sigma * sigma)).exp())
        .collect();
    let gauss = |d: usize| taps[d];
    let mut out = vec![0f32; n];
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            if !to_fill[i] {
                continue;
            }
            let (mut acc, mut wsum) = (0f32, 0f32);
            for (yy, xx) in window(y, x) {
                let v = med[yy * w + xx];
                if v > EMPTY {
                    let g = gauss(yy.abs_diff(y)) * gauss(xx.abs_diff(x));
                    acc += g * v;
                    wsum += g;
                }
            }
            out[i] = if wsum > 0.0 { max_d - acc / wsum } else { 0.0 };
        }
    }
    out
}
