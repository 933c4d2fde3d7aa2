//! The one square max/min filter (dilation/erosion with a (2r+1)×(2r+1) window, outside the image ignored)
//! that every user shares: IP-Basic's dilations and closing, the edge model's band (`square`), and the same
//! window at single pixels for the edge model's flying pixels (`at`). Also the diamond dilation IP-Basic's
//! multiscale step uses.
//!
//! The square filter is separable and O(H·W) whatever r (van Herk 1992; Gil & Werman 1993): block-wise
//! prefix and suffix extrema over the padded signal along each row, then the same recurrence down the
//! columns with whole rows as the elements (contiguous, so the element-wise extrema vectorize).

/// Which extremum a filter takes: `pick` combines two samples, `identity` is the value outside the image
/// (`pick(identity, x) == x`).
pub trait Extremum<T>: Copy {
    fn pick(self, a: T, b: T) -> T;
    fn identity(self) -> T;
}

/// The maximum (dilation).
#[derive(Clone, Copy, Debug)]
pub struct Max;
/// The minimum (erosion).
#[derive(Clone, Copy, Debug)]
pub struct Min;

impl Extremum<f32> for Max {
    fn pick(self, a: f32, b: f32) -> f32 {
        a.max(b)
    }
    fn identity(self) -> f32 {
        f32::NEG_INFINITY
    }
}

impl Extremum<f32> for Min {
    fn pick(self, a: f32, b: f32) -> f32 {
        a.min(b)
    }
    fn identity(self) -> f32 {
        f32::INFINITY
    }
}

impl Extremum<bool> for Max {
    fn pick(self, a: bool, b: bool) -> bool {
        a | b
    }
    fn identity(self) -> bool {
        false
    }
}

impl Extremum<bool> for Min {
    fn pick(self, a: bool, b: bool) -> bool {
        a & b
    }
    fn identity(self) -> bool {
        true
    }
}

/// Running extremum over windows of 2r+1 samples along one signal, with scratch buffers reused across rows.
struct Running<T> {
    x: Vec<T>,
    g: Vec<T>,
    h: Vec<T>,
}

impl<T: Copy> Running<T> {
    fn run<E: Extremum<T>>(&mut self, src: &[T], dst: &mut [T], r: usize, e: E) {
        let n = src.len();
        let k = 2 * r + 1;
        let m = n + 2 * r;
        let id = e.identity();
        self.x.clear();
        self.x.resize(r, id);
        self.x.extend_from_slice(src);
        self.x.resize(m, id);
        self.g.resize(m, id);
        self.h.resize(m, id);
        let (x, g, h) = (&self.x, &mut self.g, &mut self.h);
        for start in (0..m).step_by(k) {
            let end = (start + k).min(m);
            g[start] = x[start];
            for i in start + 1..end {
                g[i] = e.pick(g[i - 1], x[i]);
            }
            h[end - 1] = x[end - 1];
            for i in (start..end - 1).rev() {
                h[i] = e.pick(h[i + 1], x[i]);
            }
        }
        for (j, d) in dst.iter_mut().enumerate() {
            *d = e.pick(h[j], g[j + k - 1]);
        }
    }
}

/// The extremum `e` over the (2r+1)×(2r+1) square around every pixel of a `width`-wide row-major image,
/// pixels outside the image ignored.
pub fn square<T: Copy, E: Extremum<T>>(src: &[T], width: usize, r: usize, e: E) -> Vec<T> {
    let w = width;
    assert!(
        w > 0 && src.chunks_exact(w).remainder().is_empty(),
        "image is not {w} pixels wide"
    );
    let h = src.len() / w;
    if src.is_empty() || r == 0 {
        return src.to_vec();
    }
    let r = r.min(w.max(h)); // a wider window sees the whole image anyway
    let id = e.identity();
    let mut ext = Running {
        x: Vec::new(),
        g: Vec::new(),
        h: Vec::new(),
    };
    let mut tmp = vec![id; src.len()];
    for (s, d) in src.chunks_exact(w).zip(tmp.chunks_exact_mut(w)) {
        ext.run(s, d, r, e);
    }
    // Down the columns: padded row i is tmp row i − r inside the image, identity outside.
    let k = 2 * r + 1;
    let m = h + 2 * r;
    let ident = vec![id; w];
    let row = |i: usize| {
        if i >= r && i < r + h {
            &tmp[(i - r) * w..(i - r + 1) * w]
        } else {
            &ident[..]
        }
    };
    let (mut g, mut hh) = (vec![id; m * w], vec![id; m * w]);
    let combine = |dst: &mut [T], a: &[T], b: &[T]| {
        dst.iter_mut()
            .zip(a.iter().zip(b))
            .for_each(|(d, (&x, &y))| *d = e.pick(x, y))
    };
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
    let mut out = vec![id; src.len()];
    for (y, o) in out.chunks_exact_mut(w).enumerate() {
        combine(o, &hh[y * w..(y + 1) * w], &g[(y + k - 1) * w..(y + k) * w]);
    }
    out
}

/// `square` at the one pixel (x, y) of a `width`×`height` image whose pixel j is `value(j)`: for callers that
/// need the window at a few pixels only (it costs (2r+1)² reads there, where `square` costs a few per pixel
/// everywhere).
pub fn at<T: Copy, E: Extremum<T>>(
    width: usize,
    height: usize,
    x: usize,
    y: usize,
    r: usize,
    e: E,
    value: impl Fn(usize) -> T,
) -> T {
    let mut acc = e.identity();
    for yy in y.saturating_sub(r)..=(y + r).min(height - 1) {
        for xx in x.saturating_sub(r)..=(x + r).min(width - 1) {
            acc = e.pick(acc, value(yy * width + xx));
        }
    }
    acc
}

/// Square max filter (dilation) of half-width r.
pub fn dilate(src: &[f32], width: usize, r: usize) -> Vec<f32> {
    square(src, width, r, Max)
}

/// Square min filter (erosion) of half-width r.
pub fn erode(src: &[f32], width: usize, r: usize) -> Vec<f32> {
    square(src, width, r, Min)
}

/// Max filter with the diamond |dx| + |dy| ≤ r, as r dilations by the 3×3 cross (their Minkowski sum):
/// each a horizontal 3-max per row, then the max with the rows above and below.
pub fn dilate_diamond(src: &[f32], width: usize, r: usize) -> Vec<f32> {
    let w = width;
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
                out.iter_mut()
                    .zip(&cur[(y - 1) * w..y * w])
                    .for_each(|(o, &a)| *o = o.max(a));
            }
            if y + 1 < rows {
                out.iter_mut()
                    .zip(&cur[(y + 1) * w..(y + 2) * w])
                    .for_each(|(o, &b)| *o = o.max(b));
            }
        }
        std::mem::swap(&mut cur, &mut next);
    }
    cur
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The extremum over the window `inside` selects, by brute force.
    fn brute<T: Copy, E: Extremum<T>>(
        src: &[T],
        w: usize,
        r: i64,
        inside: &dyn Fn(i64, i64) -> bool,
        e: E,
    ) -> Vec<T> {
        let h = src.len() / w;
        (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as i64, (i / w) as i64);
                let vals = (-r..=r)
                    .flat_map(|dy| (-r..=r).map(move |dx| (dx, dy)))
                    .filter(|&(dx, dy)| inside(dx, dy))
                    .filter_map(|(dx, dy)| {
                        let (xx, yy) = (x + dx, y + dy);
                        (xx >= 0 && yy >= 0 && xx < w as i64 && yy < h as i64)
                            .then(|| src[yy as usize * w + xx as usize])
                    });
                vals.fold(e.identity(), |a, b| e.pick(a, b))
            })
            .collect()
    }

    #[test]
    fn square_and_diamond_filters_match_brute_force() {
        let (w, h) = (23, 17);
        let src: Vec<f32> = (0..w * h).map(|i| ((i * 7919) % 101) as f32).collect();
        let bits: Vec<bool> = (0..w * h).map(|i| (i * 7919) % 37 == 0).collect();
        for r in [0usize, 1, 2, 3, 7, 40] {
            assert_eq!(
                dilate(&src, w, r),
                brute(&src, w, r as i64, &|_, _| true, Max),
                "dilate r={r}"
            );
            assert_eq!(
                erode(&src, w, r),
                brute(&src, w, r as i64, &|_, _| true, Min),
                "erode r={r}"
            );
            assert_eq!(
                square(&bits, w, r, Max),
                brute(&bits, w, r as i64, &|_, _| true, Max),
                "bool max r={r}"
            );
            assert_eq!(
                square(&bits, w, r, Min),
                brute(&bits, w, r as i64, &|_, _| true, Min),
                "bool min r={r}"
            );
            let (max, min) = (dilate(&src, w, r), erode(&src, w, r));
            for i in 0..w * h {
                assert_eq!(
                    at(w, h, i % w, i / w, r, Max, |j| src[j]),
                    max[i],
                    "at, max r={r}, pixel {i}"
                );
                assert_eq!(
                    at(w, h, i % w, i / w, r, Min, |j| src[j]),
                    min[i],
                    "at, min r={r}, pixel {i}"
                );
            }
        }
        for r in [1usize, 2, 3] {
            assert_eq!(
                dilate_diamond(&src, w, r),
                brute(&src, w, r as i64, &|dx, dy| dx.abs() + dy.abs() <= r as i64, Max),
                "diamond r={r}"
            );
        }
        // One row, one column.
        assert_eq!(dilate(&[1.0, 5.0, 2.0], 3, 1), vec![5.0, 5.0, 5.0]);
        assert_eq!(erode(&[1.0, 5.0, 2.0], 1, 1), vec![1.0, 1.0, 2.0]);
    }
}
