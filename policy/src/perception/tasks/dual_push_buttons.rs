//! dual_push_buttons: the caps of the two buttons the instruction names, in its order. Which base is which
//! is told at the episode's start, from the colours: the instruction names two (the first is the right
//! arm's button, the second the left's); in one view that shows all three bases, of the six ways to give
//! the two named colours to two of the three bases, the one whose seen colours a common lighting (seen ≈
//! a + k·albedo, `lighting_residual`) explains best is taken. The third base, the distractor, is whatever
//! is left: its colour is neither known nor needed. The bases' geoms (the detector's instance ids) are
//! kept for the episode. At every keypose each named base is its model box fitted upright to its points
//! (four starting yaws over its quarter-turn symmetry), kept where it was last seen while its points still
//! lie there or while the hands hide it (`track`: the hands above it hide most of its top at keypose 1,
//! and a box seen in part can slide in a fit); its cap rides its travel joint straight above the base's
//! centre, at the base's top.
//!
//! Priors:
//! - the colour names' RGB albedos (`tasks::dual_push_buttons::COLOURS`, PerAct2's list): what the words
//!   of the instruction mean, fixed task knowledge as a vocabulary is;
//! - the bases rest on the table (the fits start at the table's height plus the base's half height): the
//!   table's height is the scene's fixed layout, the base's size its model.

use crate::perception::fit::{track, upright_inits, Dof};
use crate::perception::shapes::Shape;
use crate::perception::view::{require_points, Seen};
use crate::perception::Estimator;
use anyhow::Result;
use nalgebra::{Isometry3, Vector3};
use scenes::{ModelInfo, ObjKind};
use tasks::dual_push_buttons::{Inputs, COLOURS};
use tasks::expert::Unknown;
use tasks::geometry::TABLE_TOP;

/// Fewer points of a base than this and it counts as unseen (or, once seen, as hidden by the hands).
const MIN_POINTS: usize = 40;

pub struct Buttons {
    base_geoms: [usize; 3],
    /// A base's model box (all three are alike) and its half extents.
    base_shape: Shape,
    base_half: [f64; 3],
    /// The base geoms of the first and the second named button, told apart at the episode's start.
    named: Option<[usize; 2]>,
    /// Where each named base was last seen.
    last: [Option<Isometry3<f64>>; 2],
}

impl Buttons {
    pub fn new(m: &ModelInfo) -> Result<Buttons> {
        let base = |i: usize| m.id(ObjKind::Geom, &format!("button{i}_base"));
        let base_geoms = [base(0)?, base(1)?, base(2)?];
        Ok(Buttons {
            base_geoms,
            base_shape: Shape::of_geoms(m, &[base_geoms[0]])?,
            base_half: m.geom_size[base_geoms[0]],
            named: None,
            last: [None; 2],
        })
    }

    /// The base geoms of the two buttons the instruction names, in its order (see the module's
    /// documentation). Colours compare within one view (`Seen::median_rgb_in`: one view's pixels share its
    /// lighting): the front camera's when it shows all three bases, else the first view that does.
    fn tell_apart(&self, seen: &Seen<'_>) -> Result<[usize; 2], Unknown> {
        let named = named_colours(seen.instruction)?;
        let rgb: Vec<Vector3<f64>> = seen
            .views
            .iter()
            .find_map(|v| {
                self.base_geoms
                    .iter()
                    .map(|&g| seen.median_rgb_in(&v.name, &[g]))
                    .collect::<Option<Vec<_>>>()
            })
            .ok_or_else(|| Unknown::of("which button has which colour (no view shows all three bases)"))?;
        let [first, second] = which_have(&rgb, &named);
        Ok([self.base_geoms[first], self.base_geoms[second]])
    }
}

/// The albedos of the two colours the instruction names, in its order.
fn named_colours(instruction: &str) -> Result<[Vector3<f64>; 2], Unknown> {
    let named: Vec<Vector3<f64>> = instruction
        .split(|c: char| !c.is_alphabetic())
        .filter_map(|w| COLOURS.iter().find(|(name, _)| w.eq_ignore_ascii_case(name)))
        .map(|(_, rgb)| Vector3::from(rgb.map(|x| x as f64)))
        .collect();
    match named[..] {
        [a, b] => Ok([a, b]),
        _ => Err(Unknown(format!(
            "the buttons' colours (the instruction \"{instruction}\" names {} of them, not two)",
            named.len()
        ))),
    }
}

/// Which of `seen` (three bases' colours) have the two `named` albedos: the ordered pair of distinct bases
/// whose colours one lighting explains best (`lighting_residual`), as indices into `seen`.
fn which_have(seen: &[Vector3<f64>], named: &[Vector3<f64>; 2]) -> [usize; 2] {
    let n = seen.len();
    (0..n)
        .flat_map(|i| (0..n).filter(move |&j| j != i).map(move |j| [i, j]))
        .map(|pair| {
            (
                lighting_residual(&[(named[0], seen[pair[0]]), (named[1], seen[pair[1]])]),
                pair,
            )
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .expect("three bases")
        .1
}

/// How far `(albedo, seen)` colour pairs are from one lighting: the least-squares residual of seen = a +
/// k·albedo (k ≥ 0: a brighter albedo never looks darker) over every channel of every pair, as
/// `colour::match_colours` fits it.
fn lighting_residual(pairs: &[(Vector3<f64>, Vector3<f64>)]) -> f64 {
    let xy: Vec<(f64, f64)> = pairs
        .iter()
        .flat_map(|(x, y)| (0..3).map(move |c| (x[c], y[c])))
        .collect();
    let m = xy.len() as f64;
    let (mx, my) = (
        xy.iter().map(|p| p.0).sum::<f64>() / m,
        xy.iter().map(|p| p.1).sum::<f64>() / m,
    );
    let sxx: f64 = xy.iter().map(|(x, _)| (x - mx) * (x - mx)).sum();
    let sxy: f64 = xy.iter().map(|(x, y)| (x - mx) * (y - my)).sum();
    let k = if sxx > 1e-12 { (sxy / sxx).max(0.0) } else { 0.0 };
    let a = my - k * mx;
    xy.iter().map(|(x, y)| (y - a - k * x).powi(2)).sum()
}

impl Estimator for Buttons {
    type Inputs = Inputs;
    fn reset(&mut self) {
        self.named = None;
        self.last = [None; 2];
    }
    fn estimate(&mut self, seen: &Seen<'_>, _step: u32) -> Result<Inputs, Unknown> {
        let bases = match self.named {
            Some(b) => b,
            None => *self.named.insert(self.tell_apart(seen)?),
        };
        let mut caps = [Vector3::zeros(); 2];
        for (button, &base) in bases.iter().enumerate() {
            let pts = seen.points(&[base]);
            let pose = match self.last[button] {
                Some(last) if pts.len() < MIN_POINTS => last,
                last => {
                    let what = ["the first named button's base", "the second named button's base"][button];
                    let pts = require_points(seen, &[base], MIN_POINTS, what)?;
                    let inits = upright_inits(
                        &pts,
                        Some(TABLE_TOP + self.base_half[2]),
                        std::f64::consts::FRAC_PI_2,
                        4,
                    );
                    track(&self.base_shape, &pts, last, &inits, Dof::Upright)
                }
            };
            self.last[button] = Some(pose);
            caps[button] = pose.translation.vector + Vector3::z() * self.base_half[2];
        }
        Ok(Inputs { caps })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_instruction_names_two_colours_in_order() {
        let [a, b] = named_colours("push down the buttons with the teal and the the gray base").unwrap();
        assert_eq!(a, Vector3::new(0.0, 0.5, 0.5));
        assert_eq!(b, Vector3::new(0.5, 0.5, 0.5));
        assert!(named_colours("push the buttons").is_err());
    }

    #[test]
    fn the_named_colours_are_found_among_three_under_a_common_lighting() {
        // Teal and gray named; the distractor, navy, is seen but never named. Seen darker, with ambient
        // light, in another order.
        let albedo = [
            Vector3::new(0.0, 0.0, 0.5),
            Vector3::new(0.5, 0.5, 0.5),
            Vector3::new(0.0, 0.5, 0.5),
        ];
        let seen: Vec<Vector3<f64>> = albedo.iter().map(|a| a * 0.6 + Vector3::repeat(0.1)).collect();
        assert_eq!(which_have(&seen, &[albedo[2], albedo[1]]), [2, 1]);
    }
}
