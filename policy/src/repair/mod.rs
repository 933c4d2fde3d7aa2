//! Depth repair: fill the invalid pixels of a depth image. A policy chooses whether to repair what it sees
//! (`repair_camera`); the harness's `depth-eval` scores every method against the clean render.
//!
//! Every method takes the depth image, the RGB image and the mask of pixels to fill, and obeys one contract:
//! pixels outside the mask come back bit-for-bit unchanged (a repair must not score by smoothing what the
//! sensor observed), every output is finite and ≥ 0, and every masked pixel gets a positive depth as long as
//! one valid pixel exists. Methods:
//! - `none`: the masked pixels stay 0 (invalid).
//! - `nearest`: each masked pixel takes the depth of the nearest valid pixel (exact Euclidean distance).
//! - `ipbasic`: IP-Basic's morphological fill (Ku et al., CRV 2018) rescaled for tabletop depth.
//! - `rgb`: colorization-style RGB-guided fill (after Levin et al. 2004, the NYUv2 fill) in inverse depth.
mod guided;
mod ipbasic;
mod nearest;

pub use guided::{rgb_guided_fill, GuidedParams};
pub use ipbasic::{ip_basic_fill, IpBasicParams};
pub use nearest::nearest_fill;

use contract::CameraObservation;

/// One depth image to repair; all slices are H×W row-major (RGB H×W×3).
#[derive(Clone, Copy, Debug)]
pub struct RepairInput<'a> {
    pub width: usize,
    pub height: usize,
    /// Metric z-depth; values at masked pixels are ignored.
    pub depth: &'a [f32],
    /// H×W×3 RGB (methods that do not use it ignore it; it may be empty for those).
    pub rgb: &'a [u8],
    /// true = fill this pixel.
    pub invalid: &'a [bool],
}

impl RepairInput<'_> {
    /// A pixel the methods may read: not masked and a positive finite depth.
    pub(crate) fn known(&self, i: usize) -> bool {
        !self.invalid[i] && self.depth[i] > 0.0 && self.depth[i].is_finite()
    }
}

/// A depth-repair method, by its CLI name.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Repair {
    None,
    Nearest,
    IpBasic(IpBasicParams),
    Rgb(GuidedParams),
}

/// The names `Repair::parse` accepts, in the order tables list them.
pub const REPAIR_METHODS: &[&str] = &["none", "nearest", "ipbasic", "rgb"];

impl Repair {
    pub fn parse(name: &str) -> Result<Repair, String> {
        match name.trim() {
            "none" => Ok(Repair::None),
            "nearest" => Ok(Repair::Nearest),
            "ipbasic" => Ok(Repair::IpBasic(IpBasicParams::default())),
            "rgb" => Ok(Repair::Rgb(GuidedParams::default())),
            other => Err(format!("unknown depth-repair method `{other}` (valid: {})", REPAIR_METHODS.join(", "))),
        }
    }

    pub fn name(&self) -> &'static str {
        match self {
            Repair::None => "none",
            Repair::Nearest => "nearest",
            Repair::IpBasic(_) => "ipbasic",
            Repair::Rgb(_) => "rgb",
        }
    }

    /// Whether the method reads the RGB image.
    pub fn uses_rgb(&self) -> bool {
        matches!(self, Repair::Rgb(_))
    }

    /// The repaired depth image.
    pub fn repair(&self, input: &RepairInput<'_>) -> Vec<f32> {
        let n = input.width * input.height;
        assert_eq!(input.depth.len(), n, "depth is not H×W");
        assert_eq!(input.invalid.len(), n, "invalid mask is not H×W");
        if self.uses_rgb() {
            assert_eq!(input.rgb.len(), 3 * n, "rgb is not H×W×3");
        }
        let filled = match self {
            Repair::None => (0..n).map(|i| if input.known(i) { input.depth[i] } else { 0.0 }).collect(),
            Repair::Nearest => nearest_fill(input),
            Repair::IpBasic(p) => ip_basic_fill(input, p),
            Repair::Rgb(p) => rgb_guided_fill(input, p),
        };
        keep_observed(input, filled)
    }
}

/// Enforces the contract whatever a method computed: unmasked pixels are the input's, the rest finite ≥ 0.
fn keep_observed(input: &RepairInput<'_>, mut out: Vec<f32>) -> Vec<f32> {
    for (i, o) in out.iter_mut().enumerate() {
        if !input.invalid[i] {
            *o = input.depth[i];
        } else if !(o.is_finite() && *o > 0.0) {
            *o = 0.0;
        }
    }
    out
}

/// Repairs a camera view in place: fills every pixel whose depth is 0 (invalid) and recomputes the point
/// cloud. The corruption masks stay as they were, so a policy still knows which points were filled in.
pub fn repair_camera(cam: &mut CameraObservation, method: &Repair) {
    let invalid: Vec<bool> = cam.depth.iter().map(|&z| !(z > 0.0 && z.is_finite())).collect();
    let input = RepairInput { width: cam.width, height: cam.height, depth: &cam.depth, rgb: &cam.rgb, invalid: &invalid };
    cam.depth = method.repair(&input);
    cam.compute_point_cloud();
}

#[cfg(test)]
pub(crate) mod test_images {
    /// A tilted plane seen by a pinhole camera (1/z is affine in the pixel coordinates), with a
    /// rectangular box standing on it drawn in another colour.
    pub fn plane_with_box(w: usize, h: usize) -> (Vec<f32>, Vec<u8>) {
        let mut depth = vec![0f32; w * h];
        let mut rgb = vec![0u8; 3 * w * h];
        for v in 0..h {
            for u in 0..w {
                let i = v * w + u;
                let inv = 1.0 / 1.2 + 0.002 * v as f64 + 0.0005 * u as f64;
                let on_box = (20..36).contains(&u) && (10..30).contains(&v);
                depth[i] = if on_box { 0.6 } else { (1.0 / inv) as f32 };
                let c: [u8; 3] = if on_box { [40, 90, 200] } else { [150, 120, 80] };
                rgb[3 * i..3 * i + 3].copy_from_slice(&c);
            }
        }
        (depth, rgb)
    }

    /// The mask of the rectangle of columns `xs` and rows `ys`.
    pub fn rect_mask(w: usize, h: usize, xs: std::ops::Range<usize>, ys: std::ops::Range<usize>) -> Vec<bool> {
        (0..w * h).map(|i| xs.contains(&(i % w)) && ys.contains(&(i / w))).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::test_images::plane_with_box;
    use super::*;

    fn methods() -> Vec<Repair> {
        REPAIR_METHODS.iter().map(|n| Repair::parse(n).unwrap()).collect()
    }

    #[test]
    fn every_method_keeps_observed_pixels_and_fills_the_rest() {
        let (w, h) = (64, 48);
        let (depth, rgb) = plane_with_box(w, h);
        let invalid: Vec<bool> = (0..w * h).map(|i| (i * 7919) % 13 == 0 || ((i % w) / 10 == 3 && (i / w) / 10 == 2)).collect();
        let input = RepairInput { width: w, height: h, depth: &depth, rgb: &rgb, invalid: &invalid };
        for m in methods() {
            let out = m.repair(&input);
            for i in 0..w * h {
                assert!(out[i].is_finite() && out[i] >= 0.0, "{}: pixel {i} = {}", m.name(), out[i]);
                if !invalid[i] {
                    assert_eq!(out[i].to_bits(), depth[i].to_bits(), "{} changed an observed pixel", m.name());
                } else if m != Repair::None {
                    assert!(out[i] > 0.0, "{} left pixel {i} empty", m.name());
                }
            }
        }
        assert!(Repair::parse("bilateral").unwrap_err().contains("valid: none, nearest, ipbasic, rgb"));
    }

    #[test]
    fn nothing_valid_gives_nothing() {
        let (w, h) = (16, 8);
        let depth = vec![0f32; w * h];
        let rgb = vec![100u8; 3 * w * h];
        let invalid = vec![true; w * h];
        for m in methods() {
            let out = m.repair(&RepairInput { width: w, height: h, depth: &depth, rgb: &rgb, invalid: &invalid });
            assert!(out.iter().all(|&z| z == 0.0), "{}", m.name());
        }
    }
}
