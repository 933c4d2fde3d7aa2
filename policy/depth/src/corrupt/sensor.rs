//! Realistic depth-sensor models. Each reads the clean render (`clean`, metres, 0 = no surface) for the
//! scene's geometry and writes into `depth` (what the sensor reports so far); removal models return the
//! region they remove and leave zeroing it to the caller.

use super::material::{MaterialTags, Surface};
use crate::filter::{at, square, Max, Min};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// Pixels whose true depth lies outside [min, max] (no surface at all counts as beyond max).
pub fn range(clean: &[f32], min: f32, max: f32) -> Vec<bool> {
    clean.iter().map(|&z| !(z >= min && z <= max)).collect()
}

/// Pixels of tagged geoms (by segmentation), each dropped with its class's rate.
pub fn material(
    segmentation: &[i32],
    tags: &MaterialTags,
    reflective: f32,
    transparent: f32,
    rng: &mut ChaCha8Rng,
) -> Vec<bool> {
    segmentation
        .iter()
        .map(|&g| {
            let rate = match tags.surface(g) {
                Some(Surface::Reflective) => reflective,
                Some(Surface::Transparent) => transparent,
                None => return false,
            };
            // A rate of exactly 1 removes every tagged pixel without drawing, 0 none.
            rate >= 1.0 || (rate > 0.0 && rng.random::<f32>() < rate)
        })
        .collect()
}

/// The stereo shadow of a left-referenced stereo pair whose second imager sits `baseline` to the right
/// (camera +x). A point at column u with disparity d = f·B/z appears at u − d in the second image; it is
/// hidden there when a pixel further right lands at or left of that position (a nearer surface crosses its
/// line of sight: the band on the left side of foreground objects), and unseen when u − d < 0 (the band along
/// the image's left edge). Exact for the pinhole pair, one right-to-left scan per row.
pub fn shadow(clean: &[f32], width: usize, focal: f32, baseline: f32) -> Vec<bool> {
    let fb = focal * baseline;
    let mut m = vec![false; clean.len()];
    for (row, out) in clean.chunks_exact(width).zip(m.chunks_exact_mut(width)) {
        let mut leftmost = f32::INFINITY;
        for u in (0..width).rev() {
            let z = row[u];
            if z.is_nan() || z <= 0.0 {
                continue;
            }
            let ur = u as f32 - fb / z;
            out[u] = ur < 0.0 || leftmost < ur;
            leftmost = leftmost.min(ur);
        }
    }
    m
}

/// Edge dropout and flying pixels: the band within `width` px of a depth discontinuity of the clean render
/// (a 4-neighbour jump above max(threshold, relative·z)). Each band pixel drops with probability `drop`; else
/// with probability `fly` it reads α·z_near + (1 − α)·z_far, α ~ U(0, 1), from the nearest and farthest
/// surface in its 3×3 neighbourhood. Returns (dropped, flying); flying values are written into `depth`.
#[allow(clippy::too_many_arguments)]
pub fn edges(
    clean: &[f32],
    depth: &mut [f32],
    width: usize,
    threshold: f32,
    relative: f32,
    band: usize,
    drop: f32,
    fly: f32,
    rng: &mut ChaCha8Rng,
) -> (Vec<bool>, Vec<bool>) {
    let n = clean.len();
    let height = n / width;
    let mut edge = vec![false; n];
    for y in 0..height {
        for x in 0..width {
            let i = y * width + x;
            let z = clean[i];
            if z.is_nan() || z <= 0.0 {
                continue;
            }
            let tau = threshold.max(relative * z);
            let jump = |j: usize| clean[j] > 0.0 && (clean[j] - z).abs() > tau;
            edge[i] = (x > 0 && jump(i - 1))
                || (x + 1 < width && jump(i + 1))
                || (y > 0 && jump(i - width))
                || (y + 1 < height && jump(i + width));
        }
    }
    // Widen the band by (band − 1) px with a square max filter.
    let in_band = square(&edge, width, band.saturating_sub(1), Max);
    let (mut dropped, mut flying) = (vec![false; n], vec![false; n]);
    for i in 0..n {
        if !in_band[i] || clean[i].is_nan() || clean[i] <= 0.0 {
            continue;
        }
        let u: f32 = rng.random();
        if u < drop {
            dropped[i] = true;
        } else if u < drop + fly {
            // The nearest and farthest surface in the pixel's 3×3 neighbourhood.
            let (x, y) = (i % width, i / width);
            let near = at(width, height, x, y, 1, Min, |j| {
                if clean[j] > 0.0 {
                    clean[j]
                } else {
                    f32::INFINITY
                }
            });
            let far = at(width, height, x, y, 1, Max, |j| {
                if clean[j] > 0.0 {
                    clean[j]
                } else {
                    0.0
                }
            });
            let a: f32 = rng.random();
            if depth[i] > 0.0 {
                depth[i] = a * near + (1.0 - a) * far;
                flying[i] = true;
            }
        }
    }
    (dropped, flying)
}

/// The D4xx theoretical depth RMS (Intel, "Best-Known-Methods for Tuning D400"): σ = z²·s/(f·B), metres.
pub fn axial_sigma(z: f32, subpixel: f32, focal: f32, baseline: f32) -> f32 {
    z * z * subpixel / (focal * baseline)
}

/// Adds zero-mean Gaussian noise of `axial_sigma` to every valid pixel.
pub fn axial(depth: &mut [f32], subpixel: f32, focal: f32, baseline: f32, rng: &mut ChaCha8Rng) {
    for z in depth.iter_mut() {
        if *z > 0.0 {
            let e: f32 = rng.sample(StandardNormal);
            *z += axial_sigma(*z, subpixel, focal, baseline) * e;
        }
    }
}

/// Rounds every valid pixel's disparity f·B/z to a multiple of `step` pixels.
pub fn quantize(depth: &mut [f32], step: f32, focal: f32, baseline: f32) {
    let fb = focal * baseline;
    for z in depth.iter_mut() {
        if *z > 0.0 {
            let d = (fb / *z / step).round() * step;
            *z = fb / d; // d = 0 (beyond the last disparity step) gives ∞, caught by the caller's final check
        }
    }
}
