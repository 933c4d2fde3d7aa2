//! Nearest-valid fill: every pixel to fill takes the depth of the nearest known pixel in Euclidean
//! distance. The nearest pixel comes from the exact distance transform of Felzenszwalb & Huttenlocher (2012):
//! a 1-D pass down each column, then the lower envelope of parabolas along each row, O(H·W) in all.

use super::input::RepairInput;

/// Index of the nearest known pixel for every pixel (None when the image has no known pixel).
pub(crate) fn nearest_known(input: &RepairInput<'_>) -> Vec<Option<usize>> {
    let (w, h) = (input.width, input.height);
    // Column pass: the nearest known row in the same column.
    let mut col_near: Vec<Option<usize>> = vec![None; w * h];
    for x in 0..w {
        let mut above = None;
        for y in 0..h {
            if input.known(y * w + x) {
                above = Some(y);
            }
            col_near[y * w + x] = above;
        }
        let mut below = None;
        for y in (0..h).rev() {
            if input.known(y * w + x) {
                below = Some(y);
            }
            let i = y * w + x;
            col_near[i] = match (col_near[i], below) {
                (Some(a), Some(b)) => Some(if y - a <= b - y { a } else { b }),
                (a, b) => a.or(b),
            };
        }
    }
    // Row pass: minimise (x - x')² + g(x')² over columns x' with g the column distance.
    let mut out = vec![None; w * h];
    let mut sites: Vec<usize> = Vec::with_capacity(w);
    let mut bounds: Vec<f64> = Vec::with_capacity(w + 1);
    for y in 0..h {
        let row = &col_near[y * w..(y + 1) * w];
        let g2 = |x: usize| row[x].map(|yy| ((yy as f64) - (y as f64)).powi(2));
        sites.clear();
        bounds.clear();
        for x in 0..w {
            let Some(fx) = g2(x) else { continue };
            loop {
                let Some(&p) = sites.last() else {
                    sites.push(x);
                    bounds.push(f64::NEG_INFINITY);
                    break;
                };
                let fp = g2(p).expect("sites are known columns");
                // Where the parabola of x overtakes the one of p.
                let s = ((fx + (x * x) as f64) - (fp + (p * p) as f64)) / (2.0 * (x - p) as f64);
                if s <= *bounds.last().unwrap() {
                    sites.pop();
                    bounds.pop();
                } else {
                    sites.push(x);
                    bounds.push(s);
                    break;
                }
            }
        }
        if sites.is_empty() {
            continue;
        }
        let mut k = 0;
        for x in 0..w {
            while k + 1 < sites.len() && bounds[k + 1] < x as f64 {
                k += 1;
            }
            let xs = sites[k];
            out[y * w + x] = row[xs].map(|yy| yy * w + xs);
        }
    }
    out
}

/// The `nearest` repair.
pub fn nearest_fill(input: &RepairInput<'_>) -> Vec<f32> {
    nearest_known(input)
        .iter()
        .map(|n| n.map_or(0.0, |j| input.depth[j]))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_brute_force_nearest_distance() {
        let (w, h) = (37, 23);
        let depth: Vec<f32> = (0..w * h).map(|i| 1.0 + i as f32 * 1e-3).collect();
        let invalid: Vec<bool> = (0..w * h).map(|i| (i * 2654435761usize) % 100 > 6).collect();
        let input = RepairInput {
            width: w,
            height: h,
            depth: &depth,
            rgb: &[],
            invalid: &invalid,
        };
        let near = nearest_known(&input);
        let d2 = |a: usize, b: usize| {
            let (ax, ay, bx, by) = ((a % w) as i64, (a / w) as i64, (b % w) as i64, (b / w) as i64);
            (ax - bx).pow(2) + (ay - by).pow(2)
        };
        for (i, n) in near.iter().enumerate() {
            let best = (0..w * h)
                .filter(|&j| !invalid[j])
                .map(|j| d2(i, j))
                .min()
                .unwrap();
            let j = n.unwrap();
            assert!(!invalid[j]);
            assert_eq!(d2(i, j), best, "pixel {i}");
        }
    }
}
