//! IP-Basic-style morphological fill (Ku, Harakeh & Waslander, "In Defense of Classical Image Processing",
//! CRV 2018; kujason/ip_basic), rescaled from KITTI LiDAR to 256×256 tabletop RGB-D.
//!
//! IP-Basic works on inverted depth (max − z, 0 = empty) so that dilation, a max filter, lets the nearer
//! surface win. Its multiscale variant dilates each depth bin with its own kernel (near objects are larger in
//! the image); then it closes small gaps, fills empties from a 7×7 dilation and large holes from a 31×31 one,
//! and smooths with a 5×5 median and a 5×5 Gaussian. Rescaled here: bins at 0.3 and 0.8 m instead of 15 and
//! 30 m, an inversion offset of 4 m instead of 100 m, and a 15×15 large fill repeated until no hole is left
//! (blocks here reach 60 px; one 31×31 pass would leave their centres empty). The "extend the top rows"
//! step is KITTI-specific (the LiDAR does not see the top of the image) and is left out. The smoothing is
//! computed only where it reaches a filled pixel: the caller keeps every observed pixel as it was.

use super::RepairInput;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IpBasicParams {
    /// Bin edges (m) between the near (7×7 diamond), middle (5×5 diamond) and far (3×3 cross) kernels.
    pub bins: [f32; 2],
    /// Inversion offset (m); raised to just beyond the farthest valid pixel when that is farther.
    pub max_depth: f32,
    /// Half-width of the square large-hole dilation (7 = 15×15).
    pub large_fill_radius: usize,
}

impl Default for IpBasicParams {
    fn default() -> Self {
        IpBasicParams { bins: [0.3, 0.8], max_depth: 4.0, large_fill_radius: 7 }
    }
}

/// Values at or below this (in inverted metres) count as empty, as IP-Basic's 0.1 m.
const EMPTY: f32 = 1e-3;

struct Img {
    w: usize,
    h: usize,
}

impl Img {
    /// Max filter with the kernel {(dx, dy) : |dx|,|dy| ≤ r, inside(dx, dy)}.
    fn dilate_kernel(&self, src: &[f32], r: i64, inside: impl Fn(i64, i64) -> bool) -> Vec<f32> {
        let (w, h) = (self.w as i64, self.h as i64);
        let offsets: Vec<(i64, i64)> = (-r..=r).flat_map(|dy| (-r..=r).map(move |dx| (dx, dy))).filter(|&(dx, dy)| inside(dx, dy)).collect();
        let mut out = vec![0f32; src.len()];
        for y in 0..h {
            for x in 0..w {
                let mut m = 0f32;
                for &(dx, dy) in &offsets {
                    let (xx, yy) = (x + dx, y + dy);
                    if xx >= 0 && yy >= 0 && xx < w && yy < h {
                        m = m.max(src[(yy * w + xx) as usize]);
                    }
                }
                out[(y * w + x) as usize] = m;
            }
        }
        out
    }

    /// Separable square max (or min) filter of half-width r; outside the image is ignored.
    fn square(&self, src: &[f32], r: usize, pick: fn(f32, f32) -> f32) -> Vec<f32> {
        let (w, h) = (self.w, self.h);
        let mut tmp = vec![0f32; src.len()];
        for y in 0..h {
            let row = &src[y * w..(y + 1) * w];
            for x in 0..w {
                let (a, b) = (x.saturating_sub(r), (x + r).min(w - 1));
                tmp[y * w + x] = row[a..=b].iter().copied().reduce(pick).unwrap();
            }
        }
        let mut out = vec![0f32; src.len()];
        for y in 0..h {
            let (a, b) = (y.saturating_sub(r), (y + r).min(h - 1));
            for x in 0..w {
                out[y * w + x] = (a..=b).map(|yy| tmp[yy * w + x]).reduce(pick).unwrap();
            }
        }
        out
    }
}

/// The `ipbasic` repair.
pub fn ip_basic_fill(input: &RepairInput<'_>, p: &IpBasicParams) -> Vec<f32> {
    let (w, h) = (input.width, input.height);
    let n = w * h;
    let img = Img { w, h };
    let known: Vec<bool> = (0..n).map(|i| input.known(i)).collect();
    let far_most = (0..n).filter(|&i| known[i]).map(|i| input.depth[i]).fold(0f32, f32::max);
    if far_most == 0.0 {
        return vec![0.0; n];
    }
    let max_d = p.max_depth.max(far_most + 0.1);
    let inv: Vec<f32> = (0..n).map(|i| if known[i] { max_d - input.depth[i] } else { 0.0 }).collect();

    // Multiscale dilation by depth bin; nearer bins are applied last, so they win.
    let bin = |lo: f32, hi: f32| -> Vec<f32> { (0..n).map(|i| if known[i] && input.depth[i] >= lo && input.depth[i] < hi { inv[i] } else { 0.0 }).collect() };
    let far = img.dilate_kernel(&bin(p.bins[1], f32::INFINITY), 1, |dx, dy| dx.abs() + dy.abs() <= 1);
    let mid = img.dilate_kernel(&bin(p.bins[0], p.bins[1]), 2, |dx, dy| dx.abs() + dy.abs() <= 2);
    let near = img.dilate_kernel(&bin(0.0, p.bins[0]), 3, |dx, dy| dx.abs() + dy.abs() <= 3);
    let mut s = inv.clone();
    for layer in [&far, &mid, &near] {
        for (si, &li) in s.iter_mut().zip(layer.iter()) {
            if li > EMPTY {
                *si = li;
            }
        }
    }

    // Close small gaps (5×5), then fill empties from a 7×7 dilation, then large holes until none is left.
    let closed = img.square(&img.square(&s, 2, f32::max), 2, f32::min);
    s = closed;
    let fill_from = |s: &mut Vec<f32>, r: usize| {
        let d = img.square(s, r, f32::max);
        for (si, di) in s.iter_mut().zip(d) {
            if *si <= EMPTY {
                *si = di;
            }
        }
    };
    fill_from(&mut s, 3);
    for _ in 0..(w.max(h) / p.large_fill_radius.max(1) + 1) {
        if !s.iter().any(|&v| v <= EMPTY) {
            break;
        }
        fill_from(&mut s, p.large_fill_radius.max(1));
    }

    // 5×5 median, then 5×5 Gaussian (σ 1.1, OpenCV's default for that size), both only where they reach a
    // pixel to fill: the median is needed within 2 px of one, the Gaussian at the pixel itself.
    let to_fill: Vec<bool> = (0..n).map(|i| input.invalid[i]).collect();
    let near_fill = {
        let f: Vec<f32> = to_fill.iter().map(|&b| if b { 1.0 } else { 0.0 }).collect();
        img.square(&f, 2, f32::max)
    };
    let mut med = s.clone();
    let mut win = Vec::with_capacity(25);
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            if near_fill[i] == 0.0 || s[i] <= EMPTY {
                continue;
            }
            win.clear();
            for yy in y.saturating_sub(2)..=(y + 2).min(h - 1) {
                for xx in x.saturating_sub(2)..=(x + 2).min(w - 1) {
                    win.push(s[yy * w + xx]);
                }
            }
            let k = win.len() / 2;
            med[i] = *win.select_nth_unstable_by(k, f32::total_cmp).1;
        }
    }
    let g = [0.0856f32, 0.2417, 0.3453, 0.2417, 0.0856]; // 5-tap Gaussian, σ = 1.1, normalised
    let mut out = vec![0f32; n];
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            if !to_fill[i] {
                continue;
            }
            let (mut acc, mut wsum) = (0f32, 0f32);
            for (ky, gy) in g.iter().enumerate() {
                let yy = y as i64 + ky as i64 - 2;
                if yy < 0 || yy >= h as i64 {
                    continue;
                }
                for (kx, gx) in g.iter().enumerate() {
                    let xx = x as i64 + kx as i64 - 2;
                    if xx < 0 || xx >= w as i64 {
                        continue;
                    }
                    let v = med[yy as usize * w + xx as usize];
                    if v > EMPTY {
                        acc += gy * gx * v;
                        wsum += gy * gx;
                    }
                }
            }
            out[i] = if wsum > 0.0 { max_d - acc / wsum } else { 0.0 };
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::super::test_images::plane_with_box;
    use super::*;

    #[test]
    fn fills_a_hole_in_a_plane_closely() {
        let (w, h) = (64, 48);
        let (depth, rgb) = plane_with_box(w, h);
        // A 9×9 hole in the plane, away from the box.
        let invalid: Vec<bool> = (0..w * h).map(|i| (44..53).contains(&(i % w)) && (30..39).contains(&(i / w))).collect();
        let out = ip_basic_fill(&RepairInput { width: w, height: h, depth: &depth, rgb: &rgb, invalid: &invalid }, &IpBasicParams::default());
        for i in (0..w * h).filter(|&i| invalid[i]) {
            assert!((out[i] - depth[i]).abs() < 0.02, "pixel {i}: {} vs {}", out[i], depth[i]);
        }
    }
}
