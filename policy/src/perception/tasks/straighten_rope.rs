//! straighten_rope: the two green targets' centres, fitted once at the start; the two end links, fitted
//! while they lie free; which end goes to which target, from where they lie.
//!
//! The rope's two ends look alike (both of material `rope_end`) and so do the two targets (both
//! `target_green`): the estimator takes the points of each kind together, as a detector of rope ends and of
//! green targets would give them, and tells the two of a kind apart only by where they lie (`split_two`),
//! never by which geom they belong to. Each end is paired with a target by geometry: when the ends are
//! first seen (and again after a drag, when the hands let go), the pairing of least total distance; in
//! between, each end keeps its target and is told from the other by being nearer its own last pose.
//!
//! - Targets: each a thin box lying on the table, fitted (position and yaw, four starting yaws over its
//!   half-turn symmetry) to its points at the episode's start, while no hand is over it; they never move.
//! - Ends: each end link's capsule fitted to its points, position and yaw (`Dof::Upright`: a link lies on
//!   the table), from four starting yaws over its half-turn symmetry and its last pose, kept while its
//!   points still lie on it (`track`). An end a hand hides (fewer than `MIN_END_POINTS` of its points:
//!   under the fingers as they close on it) keeps its last pose. While a gripper is closed, and at the
//!   keypose after it opens (the hand still stands over the end it let go), the ends are unknown: a hand
//!   may hold one and move it, and an end half hidden in a pinch fits worse than a free one. Proprioception
//!   says when (a gripper closed at the last or the keypose before); the expert reads only the hands and
//!   the goals then.
//!
//! Priors: the pairing of least total distance is RLBench's (the head with `success_head`'s target): the
//! task lays the rope with each end nearer its own box (its curve is PerAct2's model curve, bent by at most
//! a scale of 0.6–1.15, `tasks::straighten_rope::BEND_SCALE`); tasks/tests/straighten_rope.rs checks it
//! over many starts. A real robot told to straighten a rope whose ends look alike between two targets
//! that look alike has nothing else to go by, and a demonstrator pulls each end to the nearer target. The
//! table's height (the scene's fixed layout) places the first fits' starting poses only.

use crate::perception::fit::{centroid, fit_best, track, upright_inits, Dof};
use crate::perception::shapes::{Primitive, Shape};
use crate::perception::view::{enough_points, Seen};
use crate::perception::Estimator;
use anyhow::{ensure, Result};
use nalgebra::{Isometry3, Vector3};
use scenes::{ModelInfo, ObjKind};
use std::f64::consts::PI;
use tasks::expert::{Estimate, Unknown};
use tasks::geometry::TABLE_TOP;
use tasks::straighten_rope::{left_first, End, EndLink, Inputs};

/// Points of a green target its fit needs (a target shows about 150 in the front view alone).
const MIN_MARKER_POINTS: usize = 20;
/// Points of an end link its fit needs; fewer, and a hand hides it.
const MIN_END_POINTS: usize = 8;
/// Two groups of points of one kind this far apart (table plane) are two objects: more than one object's
/// own extent (a target's diagonal is 0.11 m, an end link 0.023 m long), less than the two lie apart (the
/// targets 0.39 m, the ends at least 0.22 m at 300 starts: tasks/tests/straighten_rope.rs).
const TARGETS_APART: f64 = 0.15;
const ENDS_APART: f64 = 0.04;

pub struct RopeEnds {
    /// The geoms of each kind: the two end links (`rope_end`), the two targets (`target_green`).
    end_geoms: Vec<usize>,
    marker_geoms: Vec<usize>,
    end_shape: Shape,
    end_radius: f64,
    marker_shape: Shape,
    marker_half: [f64; 3],
    /// The targets' centres, fitted at the start.
    targets: Option<[Vector3<f64>; 2]>,
    /// The ends' last poses while they lie free, `[k]` the end that goes to target `k`.
    last: Option<[Isometry3<f64>; 2]>,
}

/// The geoms of material `material`, which must be two of one size (two objects that look alike).
fn look_alike_pair(m: &ModelInfo, material: &str) -> Result<Vec<usize>> {
    let mat = m.id(ObjKind::Material, material)?;
    let geoms: Vec<usize> = (0..m.ngeom).filter(|&g| m.geom_matid[g] == Some(mat)).collect();
    ensure!(
        geoms.len() == 2 && m.geom_size[geoms[0]] == m.geom_size[geoms[1]],
        "straighten_rope: expected two alike geoms of material {material}, found {geoms:?}"
    );
    Ok(geoms)
}

impl RopeEnds {
    pub fn new(m: &ModelInfo) -> Result<RopeEnds> {
        let end_geoms = look_alike_pair(m, "rope_end")?;
        let marker_geoms = look_alike_pair(m, "target_green")?;
        let marker_half = m.geom_size[marker_geoms[0]];
        Ok(RopeEnds {
            end_shape: Shape::of_geoms(m, &end_geoms[..1])?,
            end_radius: m.geom_size[end_geoms[0]][0],
            marker_shape: Shape {
                parts: vec![(
                    Isometry3::identity(),
                    Primitive::Box {
                        half: Vector3::from(marker_half),
                    },
                )],
            },
            marker_half,
            end_geoms,
            marker_geoms,
            targets: None,
            last: None,
        })
    }

    /// The two targets' centres, in no particular order.
    fn see_targets(&self, seen: &Seen<'_>) -> Result<[Vector3<f64>; 2], Unknown> {
        let what = "the two green targets";
        let pts = seen.points(&self.marker_geoms);
        let groups = split_two(&pts, TARGETS_APART).ok_or_else(|| Unknown::of(what))?;
        let mut centres = [Vector3::zeros(); 2];
        for (c, pts) in centres.iter_mut().zip(&groups) {
            enough_points(pts, MIN_MARKER_POINTS, what)?;
            let inits = upright_inits(pts, Some(TABLE_TOP + self.marker_half[2]), PI, 4);
            *c = fit_best(&self.marker_shape, pts, &inits, Dof::Upright)
                .expect("four starts")
                .pose
                .translation
                .vector;
        }
        Ok(centres)
    }

    fn fit_end(&self, pts: &[Vector3<f64>], last: Option<Isometry3<f64>>) -> Isometry3<f64> {
        let inits = upright_inits(pts, Some(TABLE_TOP + self.end_radius), PI, 4);
        track(&self.end_shape, pts, last, &inits, Dof::Upright)
    }

    /// The two ends, `[k]` the one that goes to target `k`.
    fn see_ends(&self, seen: &Seen<'_>, targets: &[Vector3<f64>; 2]) -> Result<[Isometry3<f64>; 2], Unknown> {
        let what = "the rope's two ends";
        let pts = seen.points(&self.end_geoms);
        match self.last {
            // Each point to the end whose last pose is nearer; an end with too few keeps its last pose.
            Some(last) => {
                let mut groups: [Vec<Vector3<f64>>; 2] = Default::default();
                let d = |p: &Vector3<f64>, k: usize| (p - last[k].translation.vector).xy().norm();
                for p in pts {
                    groups[usize::from(d(&p, 1) < d(&p, 0))].push(p);
                }
                Ok([0, 1].map(|k| {
                    if groups[k].len() < MIN_END_POINTS {
                        last[k]
                    } else {
                        self.fit_end(&groups[k], Some(last[k]))
                    }
                }))
            }
            // First seen (or again after the hands let go): two groups apart, each paired with a target so
            // that the two lie nearest in all.
            None => {
                let groups = split_two(&pts, ENDS_APART).ok_or_else(|| Unknown::of(what))?;
                for g in &groups {
                    enough_points(g, MIN_END_POINTS, what)?;
                }
                let [a, b] = [0, 1].map(|i| self.fit_end(&groups[i], None));
                let d = |e: &Isometry3<f64>, t: usize| (e.translation.vector - targets[t]).xy().norm();
                Ok(if d(&a, 0) + d(&b, 1) <= d(&a, 1) + d(&b, 0) {
                    [a, b]
                } else {
                    [b, a]
                })
            }
        }
    }
}

/// Splits points of two objects that look alike into the two: seeded by the point farthest from the
/// points' centroid and the point farthest from that one, then each point to the nearer of the two
/// groups' centroids (table plane), a few times over. None when the seeds lie less than `apart` from each
/// other (one object seen, or none).
fn split_two(pts: &[Vector3<f64>], apart: f64) -> Option<[Vec<Vector3<f64>>; 2]> {
    let d = |a: &Vector3<f64>, b: &Vector3<f64>| (a - b).xy().norm();
    let farthest = |from: &Vector3<f64>| {
        pts.iter()
            .copied()
            .max_by(|a, b| d(a, from).total_cmp(&d(b, from)))
    };
    let a = farthest(&centroid(pts))?;
    let b = farthest(&a)?;
    if d(&a, &b) < apart {
        return None;
    }
    let mut seeds = [a, b];
    let mut groups: [Vec<Vector3<f64>>; 2] = Default::default();
    for _ in 0..4 {
        groups = Default::default();
        for p in pts {
            groups[usize::from(d(p, &seeds[1]) < d(p, &seeds[0]))].push(*p);
        }
        seeds = [centroid(&groups[0]), centroid(&groups[1])];
    }
    Some(groups)
}

impl Estimator for RopeEnds {
    type Inputs = Inputs;
    fn reset(&mut self) {
        self.targets = None;
        self.last = None;
    }
    fn estimate(&mut self, seen: &Seen<'_>, _step: u32) -> Result<Inputs, Unknown> {
        let targets = match self.targets {
            Some(t) => t,
            None => *self.targets.insert(self.see_targets(seen)?),
        };
        let held = seen.proprio[1..].iter().flatten().any(|arm| !arm.gripper_open);
        let links = if held {
            self.last = None;
            [Estimate::Unknown; 2]
        } else {
            let ends = self.see_ends(seen, &targets)?;
            self.last = Some(ends);
            ends.map(|e| {
                Estimate::Known(EndLink {
                    centre: e.translation.vector,
                    axis: e.rotation * Vector3::x(),
                })
            })
        };
        Ok(Inputs {
            ends: left_first([0, 1].map(|k| End {
                link: links[k],
                target: targets[k],
            })),
        })
    }
}
