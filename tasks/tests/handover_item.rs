//! `handover_item` (HO) on real MuJoCo: seeded setup and its ranges, the colour variations, the expert,
//! and the success condition against the wrong outcomes (held by the left only, by both, a distractor
//! handed over).

#[macro_use]
mod common;

use common::*;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use scenes::ObjKind;

const TASK: &str = "handover_item";

common_task_tests!(TASK);
const COLORS: [(&str, [f64; 3]); 5] = [
    ("red", [1.0, 0.0, 0.0]),
    ("green", [0.0, 1.0, 0.0]),
    ("blue", [0.0, 0.0, 1.0]),
    ("yellow", [1.0, 1.0, 0.0]),
    ("purple", [0.5, 0.0, 0.5]),
];

fn item(i: usize) -> String {
    format!("item{i}")
}

#[test]
fn randomisation_stays_in_range_and_every_variation_is_drawn() {
    let mut r = rig(TASK);
    // The five cubes are alike (half side from the MJCF).
    let half = r.sim.model.geom_size_of("item0").unwrap()[0];
    let mut seen = [0; 5];
    for ep in 0..40 {
        let (variation, instruction) = r.setup_drawn(ep);
        let q = r.sim.qpos().unwrap();
        seen[variation as usize] += 1;
        let color = COLORS[variation as usize].0;
        assert!(
            instruction == format!("bring me the {color} item")
                || instruction == format!("hand over the {color} object"),
            "{instruction}"
        );
        let poses: Vec<[f64; 7]> = (0..5)
            .map(|i| r.free_pose(&q, &format!("item{i}_joint")))
            .collect();
        for (i, p) in poses.iter().enumerate() {
            // Upright on the table, the rotated footprint inside handover_item_boundary (0.464 × 0.305 at
            // (0.25, 0.225)).
            let yaw = yaw_of(&p[3..]);
            let extent = half * (yaw.cos().abs() + yaw.sin().abs());
            assert!(
                (p[0] - 0.25).abs() <= 0.232 - extent + 1e-9
                    && (p[1] - 0.225).abs() <= 0.1525 - extent + 1e-9,
                "episode {ep}: cube {i} outside the boundary: {p:?}"
            );
            for (j, o) in poses.iter().enumerate().skip(i + 1) {
                // Centres at least the circumscribed diameter apart: two cubes cannot overlap.
                let d = ((p[0] - o[0]).powi(2) + (p[1] - o[1]).powi(2)).sqrt();
                assert!(
                    d >= half * 2f64.sqrt() * 2.0 - 1e-9,
                    "episode {ep}: cubes {i} and {j} {d} m apart"
                );
            }
        }
    }
    assert!(
        seen.iter().all(|&n| n > 0),
        "variations drawn over 40 episodes: {seen:?}"
    );
}

#[test]
fn a_fixed_variation_is_used_and_recorded() {
    let mut r = rig(TASK);
    for (k, (color, _)) in COLORS.iter().enumerate() {
        let (variation, instruction) = r.setup(7, k as u32);
        assert_eq!(variation, k as u32);
        assert!(instruction.contains(color), "variation {k}: {instruction}");
    }
}

#[test]
fn the_target_cube_shows_the_variation_colour_and_the_others_the_rest() {
    let mut r = rendering_rig(TASK);
    for k in 0..5 {
        r.setup(k as u64, k);
        let view = r.view("front");
        // Each cube's mean colour (shading scales it), matched to the nearest colour direction.
        let shown: Vec<usize> = (0..5)
            .map(|i| {
                let g = r.id(ObjKind::Geom, &item(i)) as i32;
                let px: Vec<usize> = (0..view.width * view.height)
                    .filter(|&p| view.segmentation[p] == g)
                    .collect();
                assert!(px.len() > 30, "cube {i} barely visible ({} px)", px.len());
                let mean = Vector3::from_fn(|c, _| {
                    px.iter().map(|&p| view.rgb[p * 3 + c] as f64).sum::<f64>() / px.len() as f64
                })
                .normalize();
                (0..5)
                    .max_by(|&a, &b| {
                        Vector3::from(COLORS[a].1)
                            .normalize()
                            .dot(&mean)
                            .total_cmp(&Vector3::from(COLORS[b].1).normalize().dot(&mean))
                    })
                    .unwrap()
            })
            .collect();
        assert_eq!(
            shown[0], k as usize,
            "variation {k}: the target cube shows {}",
            COLORS[shown[0]].0
        );
        let mut sorted = shown.clone();
        sorted.sort();
        assert_eq!(sorted, vec![0, 1, 2, 3, 4], "variation {k}: colours {shown:?}");
    }
}

#[test]
fn held_by_the_left_or_by_both_is_not_success_and_a_distractor_handed_over_is_not_either() {
    let mut r = rig(TASK);
    let body = |r: &Rig, i: usize| r.id(ObjKind::Body, &item(i));
    for ep in [1, 2] {
        r.setup(ep, ep as u32);
        // Steps 0-3: the left picks the cube and presents it, well above z 0.8.
        let states = r.run_expert(0..4);
        assert!(
            states.iter().all(|(_, ok)| !ok),
            "episode {ep}: success before the handover"
        );
        let (s, _) = &states[3];
        assert!(
            r.holds(s, 0, "item0") && !r.holds(s, 1, "item0") && s.xpos[body(&r, 0)][2] > 1.0,
            "episode {ep}: the left should hold the cube up high"
        );
        // Step 4: the right closes too; held by both is not a handover.
        let (s, ok) = r.run_expert(4..5).remove(0);
        assert!(
            r.holds(&s, 0, "item0") && r.holds(&s, 1, "item0"),
            "episode {ep}: both should hold the cube"
        );
        assert!(
            !ok && !r.success(&s),
            "episode {ep}: held by both counted as success"
        );
        // Step 5: the left lets go, but the cube is still between its open fingers (RLBench's attach volume):
        // not yet. Step 6: the left withdraws; that is the success.
        let (s, ok) = r.run_expert(5..6).remove(0);
        assert!(
            !ok && !r.success(&s),
            "episode {ep}: the cube still inside the left's open fingers counted as handed over"
        );
        let (s, ok) = r.run_expert(6..7).remove(0);
        assert!(ok && r.success(&s), "episode {ep}: the handover did not count");
        // The same grip on a distractor instead: swap the target and cube 1 (the right's fingers close on
        // cube 1 where the target was, the target goes back to the table).
        let (j0, j1) = (
            r.id(ObjKind::Joint, "item0_joint"),
            r.id(ObjKind::Joint, "item1_joint"),
        );
        let q = r.sim.qpos().unwrap();
        let (p0, p1) = (r.free_pose(&q, "item0_joint"), r.free_pose(&q, "item1_joint"));
        let rot = |p: &[f64; 7]| UnitQuaternion::from_quaternion(Quaternion::new(p[3], p[4], p[5], p[6]));
        r.sim.set_free_pose(j1, [p0[0], p0[1], p0[2]], &rot(&p0)).unwrap();
        r.sim.set_free_pose(j0, [p1[0], p1[1], p1[2]], &rot(&p1)).unwrap();
        r.sim.forward().unwrap();
        r.hold(100.0 * r.sim.model.timestep);
        let s = r.state();
        assert!(
            r.holds(&s, 1, "item1") && s.xpos[body(&r, 1)][2] > 1.0,
            "episode {ep}: the right should now hold cube 1"
        );
        assert!(
            !r.success(&s),
            "episode {ep}: a distractor handed over counted as success"
        );
    }
}
