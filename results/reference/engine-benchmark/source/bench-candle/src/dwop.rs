//! Depthwise 2-D convolution (groups = channels, stride 1, "same" padding d*(k-1)/2, no bias) as a
//! candle CustomOp2 with a hand-written CPU forward and backward (plain loops, single-threaded).
use candle_core::{CpuStorage, CustomOp2, Layout, Result, Shape, Tensor};

pub struct DwConv {
    pub dil: usize,
}

/// out[n,c] += sum_taps w[c,ky,kx] * x[n,c, y + ky*d - p, x + kx*d - p]
pub fn dw_fwd(x: &[f32], w: &[f32], n: usize, c: usize, h: usize, wd: usize, k: usize, dil: usize) -> Vec<f32> {
    let p = (dil * (k - 1) / 2) as isize;
    let mut out = vec![0f32; n * c * h * wd];
    let plane = h * wd;
    for b in 0..n {
        for ch in 0..c {
            let xin = &x[(b * c + ch) * plane..(b * c + ch + 1) * plane];
            let o = &mut out[(b * c + ch) * plane..(b * c + ch + 1) * plane];
            for ky in 0..k {
                let dy = (ky * dil) as isize - p;
                for kx in 0..k {
                    let dx = (kx * dil) as isize - p;
                    let wv = w[ch * k * k + ky * k + kx];
                    let x0 = (-dx).max(0) as usize;
                    let x1 = ((wd as isize) - dx).min(wd as isize).max(0) as usize;
                    if x0 >= x1 {
                        continue;
                    }
                    for y in 0..h {
                        let iy = y as isize + dy;
                        if iy < 0 || iy >= h as isize {
                            continue;
                        }
                        let orow = &mut o[y * wd + x0..y * wd + x1];
                        let irow = &xin[(iy as usize) * wd + (x0 as isize + dx) as usize..(iy as usize) * wd + (x1 as isize + dx) as usize];
                        for (a, &bv) in orow.iter_mut().zip(irow) {
                            *a += wv * bv;
                        }
                    }
                }
            }
        }
    }
    out
}

/// grad_w[c,ky,kx] = sum_{n,y,x} g[n,c,y,x] * x[n,c,y+dy,x+dx]
fn dw_wgrad(x: &[f32], g: &[f32], n: usize, c: usize, h: usize, wd: usize, k: usize, dil: usize) -> Vec<f32> {
    let p = (dil * (k - 1) / 2) as isize;
    let plane = h * wd;
    let mut gw = vec![0f32; c * k * k];
    for b in 0..n {
        for ch in 0..c {
            let xin = &x[(b * c + ch) * plane..(b * c + ch + 1) * plane];
            let gp = &g[(b * c + ch) * plane..(b * c + ch + 1) * plane];
            for ky in 0..k {
                let dy = (ky * dil) as isize - p;
                for kx in 0..k {
                    let dx = (kx * dil) as isize - p;
                    let x0 = (-dx).max(0) as usize;
                    let x1 = ((wd as isize) - dx).min(wd as isize).max(0) as usize;
                    let mut acc = 0f32;
                    for y in 0..h {
                        let iy = y as isize + dy;
                        if iy < 0 || iy >= h as isize || x0 >= x1 {
                            continue;
                        }
                        let grow = &gp[y * wd + x0..y * wd + x1];
                        let irow = &xin[(iy as usize) * wd + (x0 as isize + dx) as usize..(iy as usize) * wd + (x1 as isize + dx) as usize];
                        acc += grow.iter().zip(irow).map(|(a, b)| a * b).sum::<f32>();
                    }
                    gw[ch * k * k + ky * k + kx] += acc;
                }
            }
        }
    }
    gw
}

fn contiguous_f32<'a>(s: &'a CpuStorage, l: &Layout) -> Result<&'a [f32]> {
    let v = match s {
        CpuStorage::F32(v) => v,
        _ => candle_core::bail!("dwconv: f32 only"),
    };
    if !l.is_contiguous() {
        candle_core::bail!("dwconv: contiguous input required");
    }
    Ok(&v[l.start_offset()..l.start_offset() + l.shape().elem_count()])
}

impl CustomOp2 for DwConv {
    fn name(&self) -> &'static str {
        "dwconv"
    }
    fn cpu_fwd(&self, s1: &CpuStorage, l1: &Layout, s2: &CpuStorage, l2: &Layout) -> Result<(CpuStorage, Shape)> {
        let (n, c, h, w) = l1.shape().dims4()?;
        let (c2, one, k, k2) = l2.shape().dims4()?;
        if c2 != c || one != 1 || k != k2 {
            candle_core::bail!("dwconv: kernel shape");
        }
        let x = contiguous_f32(s1, l1)?;
        let wk = contiguous_f32(s2, l2)?;
        let out = dw_fwd(x, wk, n, c, h, w, k, self.dil);
        Ok((CpuStorage::F32(out), l1.shape().clone()))
    }
    fn bwd(&self, x: &Tensor, w: &Tensor, _res: &Tensor, g: &Tensor) -> Result<(Option<Tensor>, Option<Tensor>)> {
        let (n, c, h, wd) = x.dims4()?;
        let k = w.dim(2)?;
        let xv = x.flatten_all()?.to_vec1::<f32>()?;
        let gv = g.flatten_all()?.to_vec1::<f32>()?;
        let wv = w.flatten_all()?.to_vec1::<f32>()?;
        // input gradient: correlation of g with the flipped kernel (same padding, stride 1)
        let mut wf = vec![0f32; wv.len()];
        for ch in 0..c {
            for i in 0..k * k {
                wf[ch * k * k + i] = wv[ch * k * k + (k * k - 1 - i)];
            }
        }
        let gx = dw_fwd(&gv, &wf, n, c, h, wd, k, self.dil);
        let gw = dw_wgrad(&xv, &gv, n, c, h, wd, k, self.dil);
        Ok((
            Some(Tensor::from_vec(gx, (n, c, h, wd), x.device())?),
            Some(Tensor::from_vec(gw, (c, 1, k, k), x.device())?),
        ))
    }
}
