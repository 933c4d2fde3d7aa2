//! Colour matching: which of the objects seen has which of the colours an instruction or a variation names.

use nalgebra::Vector3;

/// Which of `candidates` (each a mean colour seen) is which of `expected` (the colours they were given, as
/// RGB albedo): the assignment over all permutations whose colours a common lighting (seen ≈ a + k·albedo
/// per channel pair, least squares) explains best. Returns, for each expected colour in order, the index of
/// its candidate. Needs as many candidates as expected colours, and at most 8.
pub fn match_colours(candidates: &[Vector3<f64>], expected: &[Vector3<f64>]) -> Option<Vec<usize>> {
    let n = expected.len();
    if candidates.len() != n || n == 0 || n > 8 {
        return None;
    }
    let mut best: Option<(f64, Vec<usize>)> = None;
    let mut perm: Vec<usize> = (0..n).collect();
    permutations(&mut perm, 0, &mut |p| {
        // Fit seen = a + k·albedo over every channel of every pair, then the residual.
        let pairs: Vec<(f64, f64)> = (0..n)
            .flat_map(|i| (0..3).map(move |c| (i, c)))
            .map(|(i, c)| (expected[i][c], candidates[p[i]][c]))
            .collect();
        let m = pairs.len() as f64;
        let (sx, sy) = pairs.iter().fold((0.0, 0.0), |(a, b), (x, y)| (a + x, b + y));
        let (mx, my) = (sx / m, sy / m);
        let sxx: f64 = pairs.iter().map(|(x, _)| (x - mx) * (x - mx)).sum();
        let sxy: f64 = pairs.iter().map(|(x, y)| (x - mx) * (y - my)).sum();
        let k = if sxx > 1e-12 { (sxy / sxx).max(0.0) } else { 0.0 };
        let a = my - k * mx;
        let res: f64 = pairs.iter().map(|(x, y)| (y - a - k * x).powi(2)).sum();
        if best.as_ref().is_none_or(|(b, _)| res < *b) {
            best = Some((res, p.to_vec()));
        }
    });
    best.map(|(_, p)| p)
}

fn permutations(v: &mut Vec<usize>, k: usize, f: &mut dyn FnMut(&[usize])) {
    if k == v.len() {
        f(v);
        return;
    }
    for i in k..v.len() {
        v.swap(k, i);
        permutations(v, k + 1, f);
        v.swap(k, i);
    }
}
