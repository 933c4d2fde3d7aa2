//! `handover_item` (HO) on real MuJoCo: seeded setup and its ranges, the colour variations, the expert,
//! and the success condition against the wrong outcomes (held by the left only, by both, a distractor
//! handed over).

#[macro_use]
mod task_util;

use harness::observe::{camera_ids, render_cameras};
use harness::timing::Timer;
use harness::episode::Worker;
use nalgebra::Vector3;
use scenes::{ObjKind, SimState};
use task_util::*;

const TASK: &str = "handover_item";

common_task_tests!(TASK);
const COLORS: [(&str, [f64; 3]); 5] = [("red", [1.0, 0.0, 0.0]), ("green", [0.0, 1.0, 0.0]), ("blue", [0.0, 0.0, 1.0]), ("yellow", [1.0, 1.0, 0.0]), ("purple", [0.5, 0.0, 0.5])];
const CUBE_Z: f64 = 0.752 + 0.02;

fn geom(w: &Worker, i: usize) -> usize {
    w.sim.model.id(ObjKind::Geom, &format!("item{i}")).unwrap()
}

fn body(w: &Worker, i: usize) -> usize {
    w.sim.model.id(ObjKind::Body, &format!("item{i}")).unwrap()
}

/// Whether the left (0) or right (1) gripper physically holds cube `i`.
fn held(w: &Worker, s: &SimState, arm: usize, i: usize) -> bool {
    tasks::conditions::grasped(s, &w.exec.robot.arms[arm], &[geom(w, i)])
}

#[test]
fn randomisation_stays_in_range_and_every_variation_is_drawn() {
    let mut seen = [0; 5];
    for_initial_states(TASK, 40, |w, _, q, r| {
        seen[r.variation as usize] += 1;
        let color = COLORS[r.variation as usize].0;
        assert!(r.instruction == format!("bring me the {color} item") || r.instruction == format!("hand over the {color} object"), "{}", r.instruction);
        let poses: Vec<[f64; 7]> = (0..5).map(|i| free_pose(w, q, &format!("item{i}_joint"))).collect();
        for (i, p) in poses.iter().enumerate() {
            // Upright on the table, the rotated footprint inside handover_item_boundary (0.464 × 0.305 at
            // (0.25, 0.225)).
            assert!((p[2] - CUBE_Z).abs() < 1e-9, "cube {i} not on the table: {p:?}");
            let yaw = yaw_of(&p[3..]);
            let extent = 0.02 * (yaw.cos().abs() + yaw.sin().abs());
            assert!((p[0] - 0.25).abs() <= 0.232 - extent + 1e-9 && (p[1] - 0.225).abs() <= 0.1525 - extent + 1e-9, "cube {i} outside the boundary: {p:?}");
            for (j, o) in poses.iter().enumerate().skip(i + 1) {
                let d = ((p[0] - o[0]).powi(2) + (p[1] - o[1]).powi(2)).sqrt();
                assert!(d >= 0.02 * 2f64.sqrt() * 2.0 - 1e-9, "cubes {i} and {j} {d} m apart");
            }
        }
    });
    assert!(seen.iter().all(|&n| n > 0), "variations drawn over 40 episodes: {seen:?}");
}

#[test]
fn a_fixed_variation_is_used_and_recorded() {
    for (k, (color, _)) in COLORS.iter().enumerate() {
        let mut w = worker(TASK, "noop", Some(k as u32));
        let (_, r) = initial_state(&mut w, 7);
        assert_eq!(r.variation, k as u32);
        assert!(r.instruction.contains(color), "variation {k}: {}", r.instruction);
    }
}

#[test]
fn the_target_cube_shows_the_variation_colour_and_the_others_the_rest() {
    let mut w = rendering_worker(TASK);
    let cam = camera_ids(&w.sim, &["front".to_string()]).unwrap();
    for k in 0..5 {
        setup_episode(&mut w, k as u64, k);
        let view = render_cameras(&mut w.sim, &cam, true, &mut Timer::default()).unwrap().remove(0);
        // Each cube's mean colour (shading scales it), matched to the nearest colour direction.
        let shown: Vec<usize> = (0..5)
            .map(|i| {
                let g = geom(&w, i) as i32;
                let px: Vec<usize> = (0..view.width * view.height).filter(|&p| view.segmentation[p] == g).collect();
                assert!(px.len() > 30, "cube {i} barely visible ({} px)", px.len());
                let mean = Vector3::from_fn(|c, _| px.iter().map(|&p| view.rgb[p * 3 + c] as f64).sum::<f64>() / px.len() as f64).normalize();
                (0..5).max_by(|&a, &b| Vector3::from(COLORS[a].1).normalize().dot(&mean).total_cmp(&Vector3::from(COLORS[b].1).normalize().dot(&mean))).unwrap()
            })
            .collect();
        assert_eq!(shown[0], k as usize, "variation {k}: the target cube shows {}", COLORS[shown[0]].0);
        let mut sorted = shown.clone();
        sorted.sort();
        assert_eq!(sorted, vec![0, 1, 2, 3, 4], "variation {k}: colours {shown:?}");
    }
}

#[test]
fn held_by_the_left_or_by_both_is_not_success_and_a_distractor_handed_over_is_not_either() {
    let mut w = worker(TASK, "oracle", None);
    for ep in [1, 2] {
        setup_episode(&mut w, ep, ep as u32);
        // Steps 0-3: the left picks the cube and presents it, well above z 0.8.
        let states = run_expert(&mut w, 0..4);
        assert!(states.iter().all(|(_, ok)| !ok), "episode {ep}: success before the handover");
        let (s, _) = &states[3];
        assert!(held(&w, s, 0, 0) && !held(&w, s, 1, 0) && s.xpos[body(&w, 0)][2] > 1.0, "episode {ep}: the left should hold the cube up high");
        // Step 4: the right closes too; held by both is not a handover.
        let (s, ok) = run_expert(&mut w, 4..5).remove(0);
        assert!(held(&w, &s, 0, 0) && held(&w, &s, 1, 0), "episode {ep}: both should hold the cube");
        assert!(!ok && !w.task.success(&s), "episode {ep}: held by both counted as success");
        // Step 5: the left lets go; that is the success.
        let (s, ok) = run_expert(&mut w, 5..6).remove(0);
        assert!(ok && w.task.success(&s), "episode {ep}: the handover did not count");
        // The same grip on a distractor instead: swap the target and cube 1 (the right's fingers close on
        // cube 1 where the target was, the target goes back to the table).
        let joint = |i: usize| w.sim.model.id(ObjKind::Joint, &format!("item{i}_joint")).unwrap();
        let (j0, j1) = (joint(0), joint(1));
        let q = w.sim.qpos().unwrap();
        let (p0, p1) = (free_pose(&w, &q, "item0_joint"), free_pose(&w, &q, "item1_joint"));
        w.sim.set_free_pose(j1, [p0[0], p0[1], p0[2]], [p0[3], p0[4], p0[5], p0[6]]).unwrap();
        w.sim.set_free_pose(j0, [p1[0], p1[1], p1[2]], [p1[3], p1[4], p1[5], p1[6]]).unwrap();
        w.sim.forward().unwrap();
        let u = w.sim.ctrl().unwrap();
        w.sim.set_ctrl_and_step(&u, 100).unwrap();
        let s = w.sim.state().unwrap();
        assert!(held(&w, &s, 1, 1) && s.xpos[body(&w, 1)][2] > 1.0, "episode {ep}: the right should now hold cube 1");
        assert!(!w.task.success(&s), "episode {ep}: a distractor handed over counted as success");
    }
}
