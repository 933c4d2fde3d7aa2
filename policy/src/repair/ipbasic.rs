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

use super::RepairInput;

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
        IpBasicParams { bins: [0.3, 0.8], max_depth: 4.0, large_fill_radius: 7, smooth_radius: 1 }
    }
}

/// Values at or below this (in inverted metres) count as empty, as IP-Basic's 0.1 m.
const EMPTY: f32 = 1e-3;

struct Img {
    w: usize,
    h: usize,
}

/// Running max (or min) over windows of 2r+1 samples, outside the signal ignored, in O(n) whatever r (van
/// Herk 1992; Gil & Werman 1993): block-wise prefix and suffix extrema over the padded signal.
struct RunningExtremum {
    x: Vec<f32>,
    g: Vec<f32>,
    h: Vec<f32>,
}

impl RunningExtremum {
    fn run<F: Fn(f32, f32) -> f32>(&mut self, src: &[f32], dst: &mut [f32], r: usize, pick: F, identity: f32) {
        let n = src.len();
        let k = 2 * r + 1;
        let m = n + 2 * r;
        self.x.clear();
        self.x.resize(r, identity);
        self.x.extend_from_slice(src);
        self.x.resize(m, identity);
        self.g.resize(m, identity);
        self.h.resize(m, identity);
        let (x, g, h) = (&self.x, &mut self.g, &mut self.h);
        for start in (0..m).step_by(k) {
            let end = (start + k).min(m);
            g[start] = x[start];
            for i in start + 1..end {
                g[i] = pick(g[i - 1], x[i]);
            }
            h[end - 1] = x[end - 1];
            for i in (start..end - 1).rev() {
                h[i] = pick(h[i + 1], x[i]);
            }
        }
        for (j, d) in dst.iter_mut().enumerate() {
            *d = pick(h[j], g[j + k - 1]);
        }
    }
}

impl Img {
    /// Square max (or min) filter of half-width r, separable, outside the image ignored: van Herk / Gil-
    /// Werman along each row, then the same recurrence down the columns with whole rows as the elements
    /// (contiguous, so the element-wise extrema vectorize).
    fn square<F: Fn(f32, f32) -> f32 + Copy>(&self, src: &[f32], r: usize, pick: F, identity: f32) -> Vec<f32> {
        let (w, h) = (self.w, self.h);
        let r = r.min(w.max(h)); // a wider window sees the whole image anyway
        let mut ext = RunningExtremum { x: Vec::new(), g: Vec::new(), h: Vec::new() };
        let mut tmp = vec![0f32; src.len()];
        for (s, d) in src.chunks_exact(w).zip(tmp.chunks_exact_mut(w)) {
            ext.run(s, d, r, pick, identity);
        }
        // Down the columns: padded row i is tmp row i − r inside the image, identity outside.
        let k = 2 * r + 1;
        let m = h + 2 * r;
        let ident = vec![identity; w];
        let row = |i: usize| if i >= r && i < r + h { &tmp[(i - r) * w..(i - r + 1) * w] } else { &ident[..] };
        let (mut g, mut hh) = (vec![identity; m * w], vec![identity; m * w]);
        let combine = |dst: &mut [f32], a: &[f32], b: &[f32]| dst.iter_mut().zip(a.iter().zip(b)).for_each(|(d, (&x, &y))| *d = pick(x, y));
        for start in (0..m).step_by(k) {
            let end = (start + k).min(m);
            g[start * w..(start + 1) * w].copy_from_slice(row(start));
            for i in start + 1..end {
                let (prev, cur) = g.split_at_mut(i * w);
                combine(&mut cur[..w], &prev[(i - 1) * w..], row(i));
            }
            hh[(end - 1) * w..end * w].copy_from_slice(row(end - 1));
            for i in (start..end - 1).rev() {
                let (cur, next) = hh.split_at_mut((i + 1) * w);
                combine(&mut cur[i * w..], &next[..w], row(i));
            }
        }
        let mut out = vec![0f32; src.len()];
        for (y, o) in out.chunks_exact_mut(w).enumerate() {
            combine(o, &hh[y * w..(y + 1) * w], &g[(y + k - 1) * w..(y + k) * w]);
        }
        out
    }

    fn dilate(&self, src: &[f32], r: usize) -> Vec<f32> {
        self.square(src, r, f32::max, f32::NEG_INFINITY)
    }

    fn erode(&self, src: &[f32], r: usize) -> Vec<f32> {
        self.square(src, r, f32::min, f32::INFINITY)
    }

    /// Max filter with the diamond |dx| + |dy| ≤ r, as r dilations by the 3×3 cross (their Minkowski sum):
    /// each a horizontal 3-max per row, then the max with the rows above and below.
    fn dilate_diamond(&self, src: &[f32], r: usize) -> Vec<f32> {
        let w = self.w;
        let mut cur = src.to_vec();
        let mut next = vec![0f32; src.len()];
        for _ in 0..r {
            for (row_in, row_out) in cur.chunks_exact(w).zip(next.chunks_exact_mut(w)) {
                row_out[0] = row_in[0].max(*row_in.get(1).unwrap_or(&row_in[0]));
                for x in 1..w - 1 {
                    row_out[x] = row_in[x - 1].max(row_in[x]).max(row_in[x + 1]);
                }
                if w > 1 {
                    row_out[w - 1] = row_in[w - 2].max(row_in[w - 1]);
                }
            }
            let rows = cur.len() / w;
            for y in 0..rows {
                let out = &mut next[y * w..(y + 1) * w];
                if y > 0 {
                    out.iter_mut().zip(&cur[(y - 1) * w..y * w]).for_each(|(o, &a)| *o = o.max(a));
                }
                if y + 1 < rows {
                    out.iter_mut().zip(&cur[(y + 1) * w..(y + 2) * w]).for_each(|(o, &b)| *o = o.max(b));
                }
            }
            std::mem::swap(&mut cur, &mut next);
        }
        cur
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
    // Kernels: far 3×3 cross (diamond of radius 1), middle 5×5 diamond, near 7×7 diamond.
    let mut s = inv.clone();
    for (lo, hi, radius) in [(p.bins[1], f32::INFINITY, 1), (p.bins[0], p.bins[1], 2), (0.0, p.bins[0], 3)] {
        let in_bin = |i: usize| known[i] && input.depth[i] >= lo && input.depth[i] < hi;
        if !(0..n).any(in_bin) {
            continue;
        }
        let layer: Vec<f32> = (0..n).map(|i| if in_bin(i) { inv[i] } else { 0.0 }).collect();
        for (si, li) in s.iter_mut().zip(img.dilate_diamond(&layer, radius)) {
            if li > EMPTY {
                *si = li;
            }
        }
    }

    // Close small gaps (5×5), then fill empties from a 7×7 dilation, then large holes: a 15×15 dilation whose
    // window doubles on each further pass (the filter's cost does not depend on its size), so a hole of any
    // size closes in a few passes.
    s = img.erode(&img.dilate(&s, 2), 2);
    let fill_from = |s: &mut Vec<f32>, r: usize| {
        let d = img.dilate(s, r);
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
    let near_fill = img.dilate(&to_fill.iter().map(|&b| if b { 1.0 } else { 0.0 }).collect::<Vec<f32>>(), sr);
    let window = |y: usize, x: usize| (y.saturating_sub(sr)..=(y + sr).min(h - 1)).flat_map(move |yy| (x.saturating_sub(sr)..=(x + sr).min(w - 1)).map(move |xx| (yy, xx)));
    let mut med = s.clone();
    let mut win = Vec::with_capacity((2 * sr + 1).pow(2));
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            if near_fill[i] == 0.0 || s[i] <= EMPTY {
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
    let taps: Vec<f32> = (0..=sr).map(|d| (-((d as f32).powi(2)) / (2.0 * sigma * sigma)).exp()).collect();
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

#[cfg(test)]
mod tests {
    use super::super::test_images::{plane_with_box, rect_mask};
    use super::*;

    #[test]
    fn square_and_diamond_filters_match_brute_force() {
        let (w, h) = (23, 17);
        let img = Img { w, h };
        let src: Vec<f32> = (0..w * h).map(|i| ((i * 7919) % 101) as f32).collect();
        let brute = |r: i64, inside: &dyn Fn(i64, i64) -> bool, max: bool| -> Vec<f32> {
            (0..w * h)
                .map(|i| {
                    let (x, y) = ((i % w) as i64, (i / w) as i64);
                    let vals = (-r..=r).flat_map(|dy| (-r..=r).map(move |dx| (dx, dy))).filter(|&(dx, dy)| inside(dx, dy)).filter_map(|(dx, dy)| {
                        let (xx, yy) = (x + dx, y + dy);
                        (xx >= 0 && yy >= 0 && xx < w as i64 && yy < h as i64).then(|| src[yy as usize * w + xx as usize])
                    });
                    if max { vals.fold(f32::NEG_INFINITY, f32::max) } else { vals.fold(f32::INFINITY, f32::min) }
                })
                .collect()
        };
        for r in [1usize, 2, 3, 7, 40] {
            assert_eq!(img.dilate(&src, r), brute(r as i64, &|_, _| true, true), "dilate r={r}");
            assert_eq!(img.erode(&src, r), brute(r as i64, &|_, _| true, false), "erode r={r}");
        }
        for r in [1usize, 2, 3] {
            assert_eq!(img.dilate_diamond(&src, r), brute(r as i64, &|dx, dy| dx.abs() + dy.abs() <= r as i64, true), "diamond r={r}");
        }
    }

    #[test]
    fn fills_a_hole_in_a_plane_closely() {
        let (w, h) = (64, 48);
        let (depth, rgb) = plane_with_box(w, h);
        // A 9×9 hole in the plane, away from the box.
        let invalid = rect_mask(w, h, 44..53, 30..39);
        let out = ip_basic_fill(&RepairInput { width: w, height: h, depth: &depth, rgb: &rgb, invalid: &invalid }, &IpBasicParams::default());
        for i in (0..w * h).filter(|&i| invalid[i]) {
            assert!((out[i] - depth[i]).abs() < 0.02, "pixel {i}: {} vs {}", out[i], depth[i]);
        }
    }
}
