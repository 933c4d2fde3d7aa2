//! Depth repair: fill the invalid pixels of a depth image. A policy chooses whether to repair what it sees
//! (`repair_camera`; the `policy` crate re-exports this module); `score` and the harness's `depth-eval`
//! score every method against the clean render.
//!
//! Every method takes the depth image, the RGB image and the mask of pixels to fill, and obeys one contract:
//! pixels outside the mask come back bit-for-bit unchanged (a repair must not score by smoothing what the
//! sensor observed), every output is finite and ≥ 0, and every masked pixel gets a positive depth as long as
//! one valid pixel exists. Methods:
//! - `none`: the masked pixels stay 0 (invalid).
//! - `nearest`: each masked pixel takes the depth of the nearest valid pixel (exact Euclidean distance).
//! - `ipbasic`: IP-Basic's morphological fill (Ku et al., CRV 2018) rescaled for tabletop depth.
//! - `rgb`: colorization-style RGB-guided fill (after Levin et al. 2004, the NYUv2 fill) in inverse depth.
//! - `learned`: a trained network (`LearnedFill`; the `repair-net` crate implements it, and
//!   `policy::repair::parse` loads it for `learned` and `learned:PATH`).
mod guided;
mod input;
mod ipbasic;
mod nearest;

pub use guided::{rgb_guided_fill, GuidedParams};
pub use input::RepairInput;
pub use ipbasic::{ip_basic_fill, IpBasicParams};
pub use nearest::nearest_fill;

use contract::CameraObservation;
use std::sync::Arc;

/// A learned repair: a network's output at every pixel of a view (the contract is enforced by `Repair`).
/// It lives above this crate (no tensor library here); `spec` is its name on the command line.
pub trait LearnedFill: Send + Sync + std::fmt::Debug {
    fn fill(&self, input: &RepairInput<'_>) -> Vec<f32>;
    /// `learned` (the committed model) or `learned:PATH`.
    fn spec(&self) -> &str;
    /// A digest of the weights (not of the file's name): a run records it, so a directory of one model is
    /// not resumed with another of the same name.
    fn weights_digest(&self) -> String;
}

/// A depth-repair method, by its CLI name.
#[derive(Clone, Debug)]
pub enum Repair {
    None,
    Nearest,
    IpBasic(IpBasicParams),
    Rgb(GuidedParams),
    Learned(Arc<dyn LearnedFill>),
}

impl PartialEq for Repair {
    fn eq(&self, other: &Repair) -> bool {
        match (self, other) {
            (Repair::None, Repair::None) | (Repair::Nearest, Repair::Nearest) => true,
            (Repair::IpBasic(a), Repair::IpBasic(b)) => a == b,
            (Repair::Rgb(a), Repair::Rgb(b)) => a == b,
            (Repair::Learned(a), Repair::Learned(b)) => a.spec() == b.spec(),
            _ => false,
        }
    }
}

/// The classical methods' names `Repair::parse` accepts, in the order tables list them.
pub const REPAIR_METHODS: &[&str] = &["none", "nearest", "ipbasic", "rgb"];
/// Every name a run accepts (`policy::repair::parse` loads the learned ones).
pub const ALL_REPAIR_NAMES: &str = "none, nearest, ipbasic, rgb, learned, learned:PATH";

impl Repair {
    /// A classical method by name (the learned ones need their weights: `policy::repair::parse`).
    pub fn parse(name: &str) -> Result<Repair, String> {
        match name.trim() {
            "none" => Ok(Repair::None),
            "nearest" => Ok(Repair::Nearest),
            "ipbasic" => Ok(Repair::IpBasic(IpBasicParams::default())),
            "rgb" => Ok(Repair::Rgb(GuidedParams::default())),
            other => Err(format!(
                "unknown depth-repair method `{other}` (valid: {ALL_REPAIR_NAMES})"
            )),
        }
    }

    /// The learned repair's weights digest (`LearnedFill::weights_digest`); None for the classical methods,
    /// which the name alone identifies.
    pub fn weights_digest(&self) -> Option<String> {
        match self {
            Repair::Learned(l) => Some(l.weights_digest()),
            _ => None,
        }
    }

    /// The name on the command line and in tables (`learned:PATH` for a learned model from a file).
    pub fn name(&self) -> String {
        match self {
            Repair::None => "none".into(),
            Repair::Nearest => "nearest".into(),
            Repair::IpBasic(_) => "ipbasic".into(),
            Repair::Rgb(_) => "rgb".into(),
            Repair::Learned(l) => l.spec().to_string(),
        }
    }

    /// Whether the method reads the RGB image.
    pub fn uses_rgb(&self) -> bool {
        matches!(self, Repair::Rgb(_) | Repair::Learned(_))
    }

    /// The repaired depth image: `fill` with the contract enforced (observed pixels bit-for-bit the input's,
    /// every output finite and ≥ 0).
    pub fn repair(&self, input: &RepairInput<'_>) -> Vec<f32> {
        keep_observed(input, self.fill(input))
    }

    /// What the method computes before the contract is enforced: its value at every pixel to fill (values
    /// at observed pixels are unspecified). For testing a method's own output; policies use `repair`.
    pub fn fill(&self, input: &RepairInput<'_>) -> Vec<f32> {
        let n = input.width * input.height;
        assert_eq!(input.depth.len(), n, "depth is not H×W");
        assert_eq!(input.invalid.len(), n, "invalid mask is not H×W");
        if self.uses_rgb() {
            assert_eq!(input.rgb.len(), 3 * n, "rgb is not H×W×3");
        }
        match self {
            Repair::None => (0..n)
                .map(|i| if input.known(i) { input.depth[i] } else { 0.0 })
                .collect(),
            Repair::Nearest => nearest_fill(input),
            Repair::IpBasic(p) => ip_basic_fill(input, p),
            Repair::Rgb(p) => rgb_guided_fill(input, p),
            Repair::Learned(l) => l.fill(input),
        }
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
    let input = RepairInput {
        width: cam.width,
        height: cam.height,
        depth: &cam.depth,
        rgb: &cam.rgb,
        invalid: &invalid,
    };
    cam.depth = method.repair(&input);
    cam.compute_point_cloud();
}

#[cfg(test)]
pub(crate) mod test_images {
    /// The mask of the rectangle of columns `xs` and rows `ys`.
    pub fn rect_mask(
        w: usize,
        h: usize,
        xs: std::ops::Range<usize>,
        ys: std::ops::Range<usize>,
    ) -> Vec<bool> {
        (0..w * h)
            .map(|i| xs.contains(&(i % w)) && ys.contains(&(i / w)))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::test_images::rect_mask;
    use super::*;
    use crate::synthetic::{box_rect, tabletop_view};

    fn methods() -> Vec<Repair> {
        REPAIR_METHODS.iter().map(|n| Repair::parse(n).unwrap()).collect()
    }

    /// What each method's own fill (before `keep_observed`) must achieve on the synthetic tabletop: fill
    /// every
    /// pixel it is asked to, and come within `tol` metres of the truth wherever the pixel lies at least
    /// `bleed` px (Chebyshev) from the other surface across the box outline. IP-Basic's dilations let the
    /// nearer surface grow into a hole by a few pixels, so it is held to that only beyond them, but its box
    /// never recedes; nearest may take the other surface where a hole touches the outline.
    struct Expect {
        name: &'static str,
        bleed: usize,
        tol: f32,
        box_kept: bool,
    }

    const EXPECT: [Expect; 3] = [
        Expect {
            name: "nearest",
            bleed: 2,
            tol: 0.05,
            box_kept: false,
        },
        Expect {
            name: "ipbasic",
            bleed: 7,
            tol: 0.06,
            box_kept: true,
        },
        Expect {
            name: "rgb",
            bleed: 0,
            tol: 0.015,
            box_kept: true,
        },
    ];

    #[test]
    fn each_method_fills_every_hole_and_reconstructs_the_plane_and_the_box_edge() {
        let (w, h) = (64, 48);
        let v = tabletop_view("front", w, h);
        let (bx, by) = box_rect(w, h);
        let on_box = |x: usize, y: usize| bx.contains(&x) && by.contains(&y);
        // Distance to the nearest pixel on the other side of the box outline.
        let gap = |i: usize| {
            let (x, y) = (i % w, i / w);
            (1..w.max(h))
                .find(|&r| {
                    (y.saturating_sub(r)..=(y + r).min(h - 1)).any(|yy| {
                        (x.saturating_sub(r)..=(x + r).min(w - 1)).any(|xx| on_box(xx, yy) != on_box(x, y))
                    })
                })
                .unwrap_or(usize::MAX)
        };
        let sparse: Vec<bool> = (0..w * h)
            .map(|i| v.depth[i] > 0.0 && (i * 7919) % 13 == 0)
            .collect();
        // 1-px holes everywhere; a 9×9 block in the plane; a block across the box's right edge and the plane.
        let cases = [
            ("sparse holes", sparse),
            ("plane block", rect_mask(w, h, 44..53, 32..41)),
            ("box-edge block", rect_mask(w, h, 28..48, 20..28)),
        ];
        for (case, mask) in &cases {
            let input = RepairInput {
                width: w,
                height: h,
                depth: &v.depth,
                rgb: &v.rgb,
                invalid: mask,
            };
            let holes: Vec<usize> = (0..w * h).filter(|&i| mask[i]).collect();
            let none = Repair::None.fill(&input);
            assert!(
                holes.iter().all(|&i| none[i] == 0.0),
                "none filled a pixel of the {case}"
            );
            for e in &EXPECT {
                let out = Repair::parse(e.name).unwrap().fill(&input);
                for &i in &holes {
                    let (z, truth) = (out[i], v.depth[i]);
                    let err = (z - truth).abs();
                    assert!(
                        z.is_finite() && z > 0.0,
                        "{} left pixel {i} of the {case} empty ({z})",
                        e.name
                    );
                    if gap(i) >= e.bleed {
                        assert!(
                            err <= e.tol,
                            "{} on the {case}: pixel ({}, {}) is {z} m, truth {truth} m",
                            e.name,
                            i % w,
                            i / w
                        );
                    }
                    if e.box_kept && on_box(i % w, i / w) {
                        assert!(
                            err <= 0.01,
                            "{} on the {case}: box pixel ({}, {}) receded to {z} m",
                            e.name,
                            i % w,
                            i / w
                        );
                    }
                }
            }
        }
        assert!(Repair::parse("bilateral")
            .unwrap_err()
            .contains("valid: none, nearest, ipbasic, rgb, learned"));
    }

    #[test]
    fn repair_keeps_observed_pixels_bit_for_bit() {
        let (w, h) = (64, 48);
        let v = tabletop_view("front", w, h);
        let invalid = rect_mask(w, h, 28..48, 20..28);
        let input = RepairInput {
            width: w,
            height: h,
            depth: &v.depth,
            rgb: &v.rgb,
            invalid: &invalid,
        };
        for m in methods() {
            let out = m.repair(&input);
            assert!(
                (0..w * h)
                    .filter(|&i| !invalid[i])
                    .all(|i| out[i].to_bits() == v.depth[i].to_bits()),
                "{}",
                m.name()
            );
        }
    }

    #[test]
    fn nothing_valid_gives_nothing() {
        let (w, h) = (16, 8);
        let depth = vec![0f32; w * h];
        let rgb = vec![100u8; 3 * w * h];
        let invalid = vec![true; w * h];
        for m in methods() {
            let out = m.repair(&RepairInput {
                width: w,
                height: h,
                depth: &depth,
                rgb: &rgb,
                invalid: &invalid,
            });
            assert!(out.iter().all(|&z| z == 0.0), "{}", m.name());
        }
    }
}
