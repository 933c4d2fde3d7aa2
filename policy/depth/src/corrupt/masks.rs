//! MV-Actor's two removal masks: sparse random holes (i.i.d. pixel dropout) and block-missing regions
//! (rectangles and star-shaped blobs placed wholly inside the image; blocks may overlap).

use super::spec::BlockShape;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// i.i.d. dropout: each pixel is in the mask with probability `rate`. Sparse rates draw the gaps between
/// holes (geometric, the same distribution as per-pixel draws) instead of one number per pixel.
pub fn holes(n: usize, rate: f32, rng: &mut ChaCha8Rng) -> Vec<bool> {
    let p = rate as f64;
    if p > 0.25 {
        return (0..n).map(|_| rng.random::<f64>() < p).collect();
    }
    let mut m = vec![false; n];
    if p <= 0.0 {
        return m;
    }
    let log_q = (1.0 - p).ln();
    let mut i = 0usize;
    loop {
        // Failures before the next success: floor(ln U / ln(1 − p)), U uniform in (0, 1].
        let u = 1.0 - rng.random::<f64>();
        let gap = (u.ln() / log_q).floor();
        if gap >= (n - i) as f64 {
            break;
        }
        i += gap as usize;
        m[i] = true;
        i += 1;
        if i >= n {
            break;
        }
    }
    m
}

/// One block-missing region: its bounding box (the drawn size) and its shape.
#[derive(Clone, Debug, PartialEq)]
pub struct Block {
    pub shape: BlockShape,
    pub x0: usize,
    pub y0: usize,
    pub width: usize,
    pub height: usize,
    /// Blob outline r(θ) = r0·(1 + Σ_k a_k cos(kθ + φ_k)) for k = 2, 3, 4 (unused for rectangles), with each
    /// harmonic stored as (a_k cos φ_k, a_k sin φ_k).
    r0: f32,
    harmonics: [(f32, f32); 3],
}

impl Block {
    /// Whether pixel (x, y) of the image lies inside the region.
    pub fn contains(&self, x: usize, y: usize) -> bool {
        if x < self.x0 || y < self.y0 || x >= self.x0 + self.width || y >= self.y0 + self.height {
            return false;
        }
        if self.shape == BlockShape::Rect {
            return true;
        }
        let dx = x as f32 - (self.x0 as f32 + (self.width as f32 - 1.0) / 2.0);
        let dy = y as f32 - (self.y0 as f32 + (self.height as f32 - 1.0) / 2.0);
        let d2 = dx * dx + dy * dy;
        if d2 == 0.0 {
            return true;
        }
        // cos kθ and sin kθ by the angle-addition recurrence from cos θ, sin θ (no trigonometric calls):
        // a cos(kθ + φ) = (a cos φ) cos kθ − (a sin φ) sin kθ.
        let d = d2.sqrt();
        let (c1, s1) = (dx / d, dy / d);
        let (mut c, mut s) = (c1 * c1 - s1 * s1, 2.0 * c1 * s1);
        let mut shape = 1.0;
        for &(ac, as_) in &self.harmonics {
            shape += ac * c - as_ * s;
            (c, s) = (c * c1 - s * s1, s * c1 + c * s1);
        }
        d <= self.r0 * shape
    }
}

/// Largest total harmonic amplitude of a blob outline: the blob stays star-shaped (so contiguous) and spans
/// between r0·(1 − 0.45) and r0·(1 + 0.45).
const BLOB_AMPLITUDE: f32 = 0.45;

/// Draws `count` regions. A rectangle's width and height are drawn independently from `size`; a blob is
/// drawn inside a square of side drawn from `size`, scaled so its outline touches at most that square.
pub fn draw_blocks(
    width: usize,
    height: usize,
    count: usize,
    size: [usize; 2],
    shape: BlockShape,
    rng: &mut ChaCha8Rng,
) -> Vec<Block> {
    (0..count)
        .map(|_| {
            let shape = match shape {
                BlockShape::Mixed => {
                    if rng.random::<bool>() {
                        BlockShape::Rect
                    } else {
                        BlockShape::Blob
                    }
                }
                s => s,
            };
            let (bw, bh) = match shape {
                BlockShape::Rect => (
                    rng.random_range(size[0]..=size[1]),
                    rng.random_range(size[0]..=size[1]),
                ),
                _ => {
                    let s = rng.random_range(size[0]..=size[1]);
                    (s, s)
                }
            };
            let polar: [(f32, f32); 3] = std::array::from_fn(|_| {
                (
                    rng.random_range(0.0..BLOB_AMPLITUDE / 3.0),
                    rng.random_range(0.0..std::f32::consts::TAU),
                )
            });
            let total: f32 = polar.iter().map(|h| h.0).sum();
            let harmonics = polar.map(|(a, ph)| (a * ph.cos(), a * ph.sin()));
            let x0 = rng.random_range(0..=width - bw);
            let y0 = rng.random_range(0..=height - bh);
            Block {
                shape,
                x0,
                y0,
                width: bw,
                height: bh,
                r0: (bw as f32 / 2.0) / (1.0 + total),
                harmonics,
            }
        })
        .collect()
}

/// The union of the blocks as an H×W mask.
pub fn rasterize(width: usize, height: usize, blocks: &[Block]) -> Vec<bool> {
    let mut m = vec![false; width * height];
    for b in blocks {
        for y in b.y0..b.y0 + b.height {
            for x in b.x0..b.x0 + b.width {
                if b.contains(x, y) {
                    m[y * width + x] = true;
                }
            }
        }
    }
    m
}
