//! RGB-guided fill, colorization-style (Levin, Lischinski & Weiss, SIGGRAPH 2004; the fill that produced
//! NYUv2's dense depth). Each pixel to fill must equal the weighted mean of its 8 neighbours, with weights
//! exp(−‖c_i − c_j‖² / 2σ²) from the RGB image, so depth spreads freely within a colour region and hardly
//! crosses a colour edge; known pixels are pinned. Two choices of ours:
//! - The unknown is inverse depth 1/z, not z: for a plane seen by a pinhole camera 1/z is affine in the pixel
//!   coordinates, and a discrete harmonic fill reproduces affine data exactly, so table and box faces come
//!   back without the bowing that filling z leaves.
//! - The sparse system is solved coarse to fine instead of by a direct solver: a pyramid of 2×2 averages of
//!   the known pixels, solved by Gauss–Seidel with over-relaxation at the coarsest level, each solution
//!   upsampled as the starting point of the next finer level. Large blocks then converge in a few sweeps per
//!   level and a 256×256 view costs milliseconds.

use super::input::RepairInput;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GuidedParams {
    /// Colour scale σ of the affinity, in 8-bit levels (Euclidean over R, G, B).
    pub sigma_color: f32,
    /// Weight floor so that a pixel unlike all its neighbours still takes their mean.
    pub min_weight: f32,
    /// Gauss–Seidel sweeps at each level finer than the coarsest.
    pub sweeps: usize,
    /// Sweeps at the coarsest level.
    pub coarse_sweeps: usize,
    /// Over-relaxation factor (1 = plain Gauss–Seidel).
    pub omega: f32,
}

impl Default for GuidedParams {
    fn default() -> Self {
        GuidedParams {
            sigma_color: 6.0,
            min_weight: 1e-4,
            sweeps: 8,
            coarse_sweeps: 200,
            omega: 1.6,
        }
    }
}

/// One pyramid level: inverse depth (meaningful where known), known flags, colour.
struct Level {
    w: usize,
    h: usize,
    q: Vec<f32>,
    known: Vec<bool>,
    rgb: Vec<[f32; 3]>,
}

impl Level {
    fn down(&self) -> Level {
        let (w, h) = (self.w.div_ceil(2), self.h.div_ceil(2));
        let mut l = Level {
            w,
            h,
            q: vec![0.0; w * h],
            known: vec![false; w * h],
            rgb: vec![[0.0; 3]; w * h],
        };
        for y in 0..h {
            for x in 0..w {
                let (mut qs, mut nq, mut c, mut nc) = (0f32, 0u32, [0f32; 3], 0f32);
                for yy in 2 * y..(2 * y + 2).min(self.h) {
                    for xx in 2 * x..(2 * x + 2).min(self.w) {
                        let j = yy * self.w + xx;
                        if self.known[j] {
                            qs += self.q[j];
                            nq += 1;
                        }
                        c.iter_mut().zip(self.rgb[j]).for_each(|(a, b)| *a += b);
                        nc += 1.0;
                    }
                }
                let i = y * w + x;
                l.known[i] = nq > 0;
                l.q[i] = if nq > 0 { qs / nq as f32 } else { 0.0 };
                l.rgb[i] = c.map(|v| v / nc);
            }
        }
        l
    }

    /// Solves for the unknown pixels with `sweeps` over-relaxed Gauss–Seidel sweeps from the current q, kept
    /// within `bounds`: the exact solution obeys the maximum principle (it lies between the smallest and
    /// largest known value), and clamping stops over-relaxation from overshooting to a near-zero 1/z.
    fn solve(&mut self, p: &GuidedParams, sweeps: usize, bounds: [f32; 2]) {
        const NEIGHBOURS: [(i64, i64, f32); 8] = [
            (-1, 0, 1.0),
            (1, 0, 1.0),
            (0, -1, 1.0),
            (0, 1, 1.0),
            (-1, -1, 0.5),
            (1, -1, 0.5),
            (-1, 1, 0.5),
            (1, 1, 0.5),
        ];
        let inv2s2 = 1.0 / (2.0 * p.sigma_color * p.sigma_color);
        // Stencils of the unknown pixels: (pixel, 8 neighbours, their weights normalised to sum 1). Missing
        // neighbours at the border get weight 0 (pointing at the pixel itself), so every stencil has 8 taps
        // and the sweep has no branches.
        let mut stencils: Vec<(u32, [u32; 8], [f32; 8])> = Vec::new();
        for y in 0..self.h as i64 {
            for x in 0..self.w as i64 {
                let i = (y * self.w as i64 + x) as usize;
                if self.known[i] {
                    continue;
                }
                let (mut idx, mut wts) = ([i as u32; 8], [0f32; 8]);
                for (k, &(dx, dy, sw)) in NEIGHBOURS.iter().enumerate() {
                    let (xx, yy) = (x + dx, y + dy);
                    if xx < 0 || yy < 0 || xx >= self.w as i64 || yy >= self.h as i64 {
                        continue;
                    }
                    let j = (yy * self.w as i64 + xx) as usize;
                    let d2: f32 = (0..3).map(|c| (self.rgb[i][c] - self.rgb[j][c]).powi(2)).sum();
                    idx[k] = j as u32;
                    wts[k] = sw * (-d2 * inv2s2).exp().max(p.min_weight);
                }
                let sum: f32 = wts.iter().sum();
                wts.iter_mut().for_each(|w| *w /= sum);
                stencils.push((i as u32, idx, wts));
            }
        }
        for _ in 0..sweeps {
            for (i, idx, wts) in &stencils {
                let avg: f32 = idx
                    .iter()
                    .zip(wts)
                    .map(|(&j, &wgt)| wgt * self.q[j as usize])
                    .sum();
                let q = &mut self.q[*i as usize];
                *q = (*q + p.omega * (avg - *q)).clamp(bounds[0], bounds[1]);
            }
        }
    }
}

/// The `rgb` repair.
pub fn rgb_guided_fill(input: &RepairInput<'_>, p: &GuidedParams) -> Vec<f32> {
    let (w, h) = (input.width, input.height);
    let n = w * h;
    let known: Vec<bool> = (0..n).map(|i| input.known(i)).collect();
    if !known.iter().any(|&k| k) {
        return vec![0.0; n];
    }
    let known_inv = (0..n).filter(|&i| known[i]).map(|i| 1.0 / input.depth[i]);
    let bounds = known_inv.fold([f32::INFINITY, 0f32], |b, q| [b[0].min(q), b[1].max(q)]);
    let base = Level {
        w,
        h,
        q: (0..n)
            .map(|i| if known[i] { 1.0 / input.depth[i] } else { 0.0 })
            .collect(),
        known,
        rgb: (0..n)
            .map(|i| {
                [
                    input.rgb[3 * i] as f32,
                    input.rgb[3 * i + 1] as f32,
                    input.rgb[3 * i + 2] as f32,
                ]
            })
            .collect(),
    };
    let mut levels = vec![base];
    // Coarsen until nothing is unknown or the image is small; the coarsest level then starts from the mean.
    while levels.last().unwrap().known.iter().any(|&k| !k)
        && levels.last().unwrap().w.max(levels.last().unwrap().h) > 8
    {
        let next = levels.last().unwrap().down();
        levels.push(next);
    }
    let coarsest = levels.last_mut().unwrap();
    let known_q: Vec<f32> = coarsest
        .q
        .iter()
        .zip(&coarsest.known)
        .filter(|(_, &k)| k)
        .map(|(&q, _)| q)
        .collect();
    let mean = known_q.iter().sum::<f32>() / known_q.len().max(1) as f32;
    for i in 0..coarsest.q.len() {
        if !coarsest.known[i] {
            coarsest.q[i] = mean;
        }
    }
    coarsest.solve(p, p.coarse_sweeps, bounds);
    for l in (0..levels.len() - 1).rev() {
        let (upper, lower) = levels.split_at_mut(l + 1);
        let (fine, coarse) = (&mut upper[l], &lower[0]);
        for y in 0..fine.h {
            for x in 0..fine.w {
                let i = y * fine.w + x;
                if !fine.known[i] {
                    fine.q[i] = coarse.q[(y / 2) * coarse.w + x / 2];
                }
            }
        }
        fine.solve(p, p.sweeps, bounds);
    }
    let fine = &levels[0];
    (0..n)
        .map(|i| if fine.q[i] > 0.0 { 1.0 / fine.q[i] } else { 0.0 })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::super::input::RepairInput;
    use super::super::nearest::nearest_fill;
    use super::super::test_images::rect_mask;
    use super::*;
    use crate::synthetic::tabletop_view;

    #[test]
    fn restores_a_plane_and_stops_at_the_colour_edge() {
        let (w, h) = (64, 48);
        let v = tabletop_view("front", w, h);
        let (depth, rgb) = (&v.depth, &v.rgb);
        // A block over the box's right edge and the plane beside it.
        let invalid = rect_mask(w, h, 28..48, 20..28);
        let input = RepairInput {
            width: w,
            height: h,
            depth,
            rgb,
            invalid: &invalid,
        };
        let out = rgb_guided_fill(&input, &GuidedParams::default());
        let near = nearest_fill(&input);
        let mae = |o: &[f32]| {
            (0..w * h)
                .filter(|&i| invalid[i])
                .map(|i| (o[i] - depth[i]).abs() as f64)
                .sum::<f64>()
                / invalid.iter().filter(|&&b| b).count() as f64
        };
        let worst = (0..w * h)
            .filter(|&i| invalid[i])
            .map(|i| (out[i] - depth[i]).abs())
            .fold(0f32, f32::max);
        assert!(worst < 0.01, "worst error {worst} m");
        assert!(
            mae(&out) < 0.25 * mae(&near),
            "rgb {} vs nearest {}",
            mae(&out),
            mae(&near)
        );
    }
}
