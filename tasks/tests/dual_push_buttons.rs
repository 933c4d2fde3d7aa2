//! dual_push_buttons (DB) on real MuJoCo: seeded placement inside PerAct2's boundaries, the variation's
//! colours on the bases and in the instruction, the expert presses both buttons, noop none, and RLBench's
//! ordered set wants button0 registered before or together with button1 (an early button1 press is ignored,
//! not fatal) and is not fooled by the distractor.

#[macro_use]
mod common;

use common::*;
use contract::Action;
use scenes::ObjKind;

const TASK: &str = "dual_push_buttons";

common_task_tests!(TASK);

fn buttons(r: &Rig) -> [usize; 3] {
    std::array::from_fn(|i| r.id(ObjKind::Body, &format!("button{i}")))
}

#[test]
fn setup_is_reproducible_and_stays_in_its_boundaries() {
    // With the variation fixed, so that episodes 3 and 4 differ by their seed alone (the common test draws
    // it).
    setup_is_reproducible(TASK, Some(7));
    let mut r = rig(TASK);
    let ids = buttons(&r);
    // The three bases are alike: a square block (half side, half height from the MJCF).
    let base_half = r.sim.model.geom_size_of("button0_base").unwrap();
    assert!(
        (base_half[0] - base_half[1]).abs() < 1e-12,
        "square bases: {base_half:?}"
    );
    for ep in 0..60 {
        r.setup(ep, (ep % 50) as u32);
        let s = r.state();
        let p: Vec<[f64; 2]> = ids.iter().map(|&id| offset_from_center(&s, id)).collect();
        for (i, &id) in ids.iter().enumerate() {
            // The rotated base's bounding box stays inside its boundary (task frame; the workspace is
            // static).
            let a = yaw_of(&s.xquat[id]);
            let reach = base_half[0] * (a.cos().abs() + a.sin().abs());
            let (y_lo, y_hi) = [(-0.4035, 0.0035), (0.0215, 0.4285), (-0.339, 0.339)][i];
            assert!(
                p[i][0].abs() <= 0.258 - reach + 1e-9,
                "episode {ep} button{i} x {}",
                p[i][0]
            );
            assert!(
                p[i][1] >= y_lo + reach - 1e-9 && p[i][1] <= y_hi - reach + 1e-9,
                "episode {ep} button{i} y {}",
                p[i][1]
            );
        }
        for j in 0..2 {
            // Centres at least a base's diagonal apart: the distractor's base cannot overlap button j's.
            let d = ((p[2][0] - p[j][0]).powi(2) + (p[2][1] - p[j][1]).powi(2)).sqrt();
            assert!(
                d >= 2.0 * base_half[0] * std::f64::consts::SQRT_2 - 1e-9,
                "episode {ep}: the distractor overlaps button{j}"
            );
        }
    }
}

#[test]
fn variation_names_the_colours_in_the_instruction() {
    let mut r = rig(TASK);
    // PerAct2's draws, np.random.default_rng(v).choice(colours, 3, replace=False), for a few variations.
    let expected = [
        (0, "olive", "orange"),
        (1, "gray", "silver"),
        (13, "black", "violet"),
        (34, "maroon", "green"),
        (49, "rose", "maroon"),
    ];
    let mut templates = std::collections::BTreeSet::new();
    for (ep, &(v, c0, c1)) in expected.iter().cycle().take(30).enumerate() {
        let (variation, i) = r.setup(ep as u64, v);
        assert_eq!(variation, v);
        let ok = [
            format!("push the {c0} and the {c1} buttons"),
            format!("press the {c0} and the {c1} buttons"),
            format!("push down the buttons with the {c0} and the the {c1} base"),
        ];
        let t = ok
            .iter()
            .position(|o| *o == i)
            .unwrap_or_else(|| panic!("variation {v}: unexpected instruction `{i}`"));
        templates.insert(t);
    }
    assert_eq!(templates.len(), 3, "every template is drawn");
}

#[test]
fn bases_are_rendered_in_the_variations_colours() {
    let mut r = rendering_rig(TASK);
    // Variation 0 is olive (0.5, 0.5, 0), orange (1, 0.5, 0) and azure (0, 0.5, 1).
    r.setup(0, 0);
    let bases: [usize; 3] = std::array::from_fn(|i| r.id(ObjKind::Geom, &format!("button{i}_base")));
    // The static view that sees all three bases best (the arms at home hide part of the table from each
    // camera), so that the three colours are compared under the same lighting.
    let pixels = |view: &contract::CameraObservation, geom: usize| -> Vec<usize> {
        (0..view.segmentation.len())
            .filter(|&i| view.segmentation[i] == geom as i32)
            .collect()
    };
    let view = ["front", "overhead", "over_shoulder_left", "over_shoulder_right"]
        .iter()
        .map(|cam| r.view(cam))
        .max_by_key(|v| bases.iter().map(|&g| pixels(v, g).len()).min().unwrap())
        .unwrap();
    let mean = |geom: usize| {
        let px = pixels(&view, geom);
        assert!(px.len() > 20, "base geom {geom} is in view");
        let m: Vec<f64> = (0..3)
            .map(|c| px.iter().map(|&i| view.rgb[3 * i + c] as f64).sum::<f64>() / px.len() as f64)
            .collect();
        m
    };
    // Lighting scales and saturates the channels, so compare their order, not their values.
    let (olive, orange, azure) = (mean(bases[0]), mean(bases[1]), mean(bases[2]));
    assert!(
        (olive[0] - olive[1]).abs() < 0.1 * olive[0] && olive[2] < 0.3 * olive[0],
        "olive {olive:?}"
    );
    assert!(
        orange[0] > 1.15 * orange[1] && orange[1] > 3.0 * orange[2].max(1.0),
        "orange {orange:?}"
    );
    assert!(
        azure[2] > 1.15 * azure[1] && azure[1] > 3.0 * azure[0].max(1.0),
        "azure {azure:?}"
    );
    assert!(
        olive[0] < 0.9 * orange[0],
        "olive is the darker of the two: {olive:?} {orange:?}"
    );
}

/// Drives the arms with the expert's hover and press keyposes, mixed per arm: each element says, for
/// (right, left), whether that arm presses in that keypose. Returns whether the task succeeded at the end.
fn presses(r: &mut Rig, episode: u64, sequence: &[(bool, bool)]) -> bool {
    r.setup(episode, 0);
    let s = r.state();
    let hover = r.expert(&s, 0).unwrap();
    let press = r.expert(&s, 1).unwrap();
    let mut success = r.execute(&hover).1;
    for &(right, left) in sequence {
        let a = Action {
            right: if right { press.right } else { hover.right },
            left: if left { press.left } else { hover.left },
        };
        success = r.execute(&a).1;
    }
    success
}

#[test]
fn success_wants_the_right_button_first_or_together() {
    let mut r = rig(TASK);
    let travel: Vec<usize> = (0..3)
        .map(|i| r.sim.model.jnt_qposadr[r.id(ObjKind::Joint, &format!("button{i}_joint"))])
        .collect();
    for ep in 0..2 {
        assert!(
            presses(&mut r, ep, &[(true, true)]),
            "episode {ep}: both together"
        );
        assert!(
            presses(&mut r, ep, &[(true, false), (true, true)]),
            "episode {ep}: right, then left"
        );
        assert!(
            !presses(&mut r, ep, &[(true, false), (true, false)]),
            "episode {ep}: the right button alone"
        );
        assert!(
            !presses(&mut r, ep, &[(false, true), (false, true)]),
            "episode {ep}: the left button alone"
        );
        // RLBench's ConditionSet ignores a condition met out of order: the left button pressed first counts
        // once the right one registers while it is still held...
        assert!(
            presses(&mut r, ep, &[(false, true), (true, true)]),
            "episode {ep}: left first, held as the right registers"
        );
        // ...but it is not remembered: released before the right press, it has to come again.
        assert!(
            !presses(&mut r, ep, &[(false, true), (false, false), (true, false)]),
            "episode {ep}: left, released, then right alone"
        );
        assert!(
            presses(
                &mut r,
                ep,
                &[(false, true), (false, false), (true, false), (true, true)]
            ),
            "episode {ep}: left, released, right, both"
        );
        // The right button, once registered, is latched: released, the left press completes the set.
        assert!(
            presses(&mut r, ep, &[(true, false), (false, false), (false, true)]),
            "episode {ep}: right, released, then left"
        );
    }
    // The distractor is not button1: button0 and button2 down (set directly in the state) is no success.
    r.setup(0, 0);
    let mut q = r.sim.qpos().unwrap();
    let check = |r: &mut Rig, q: &[f64]| {
        r.sim.set_qpos(q).unwrap();
        r.sim.forward().unwrap();
        let s = r.state();
        r.success(&s)
    };
    q[travel[0]] = -0.005;
    q[travel[2]] = -0.005;
    assert!(!check(&mut r, &q), "button0 and the distractor pressed");
    // A press shallower than 1 mm does not count.
    q[travel[2]] = 0.0;
    q[travel[1]] = -0.0008;
    assert!(!check(&mut r, &q), "button1 moved 0.8 mm");
    q[travel[1]] = -0.002;
    assert!(check(&mut r, &q), "button1 pressed 2 mm after button0");
}
