//! The perception policy's estimators for straighten_rope (SR) and sweep_to_dustpan (SW) on real MuJoCo
//! (rendered views: clean depth, segmentation, the harness's default cameras front, wrist_left and
//! wrist_right at 256²): every field of each estimate against the oracle's reading of the true state along
//! the expert's own episode (tolerances in `perceiving`), and episodes driven by the expert on the
//! estimates alone succeeding. SR's ends, which look alike, are told apart by where they lie: the same
//! episodes succeed with a perceiver built on a model whose two ends' geom ids are exchanged.

mod perceiving;

use perceiving::*;
use policy::perception::perceiver;
use scenes::{ObjKind, Sim};
use std::path::PathBuf;

const SR: &str = "straighten_rope";
const SW: &str = "sweep_to_dustpan";

/// SR's end fields (its ends and their axes), unknown from the pinch to the rise after the release (a hand
/// may hold the end, and the expert reads only the hands and the goals then).
const SR_HELD: [&str; 4] = ["end 0", "end 0 axis", "end 1", "end 1 axis"];

#[test]
fn straighten_rope_estimates() {
    estimates_follow_the_expert_with(SR, 0..3, &[], Unknowns::OnlyWhereUnneeded(&SR_HELD));
}

#[test]
fn straighten_rope_perception_succeeds() {
    perception_succeeds(SR, 0..3);
}

/// The scene's MJCF with the names of its two rope ends' geoms (`head`, `tail`) exchanged, and so their
/// ids, written with the file it includes to a directory of its own; returns the scene's path.
fn scene_with_ends_exchanged() -> PathBuf {
    let original = scenes::scene_path("straighten_rope.xml");
    let text = std::fs::read_to_string(&original).unwrap();
    let (head, tail) = (r#"<geom name="head" "#, r#"<geom name="tail" "#);
    assert_eq!(
        (text.matches(head).count(), text.matches(tail).count()),
        (1, 1),
        "one geom of each end"
    );
    let swapped = text
        .replace(head, "\u{0}")
        .replace(tail, head)
        .replace('\u{0}', tail);
    let dir = std::env::temp_dir().join(format!("sr-ends-exchanged-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let include = "bimanual_panda.xml";
    assert!(text.contains(&format!(r#"<include file="{include}"/>"#)));
    std::fs::copy(original.with_file_name(include), dir.join(include)).unwrap();
    let path = dir.join("straighten_rope.xml");
    std::fs::write(&path, swapped).unwrap();
    path
}

/// The ends look alike, and the estimator must not tell them apart by their geoms: a perceiver built on a
/// model whose two end geoms' ids are exchanged (the geom named `head` is the tail link's, and the other
/// way round; the geoms' pixels in the views are the scene's own) makes the same episodes succeed. An
/// estimator that took the geom named `head` for the end that goes to `success_head`'s target (and the
/// marker named `head_target` for that target, as the estimator before these pairs did) drags each end to
/// the other's target here, and fails (checked: with that assignment this test fails at episode 0, the
/// other SR tests pass).
#[test]
fn straighten_rope_succeeds_with_its_ends_ids_exchanged() {
    let path = scene_with_ends_exchanged();
    let exchanged = Sim::load(&path, None).unwrap();
    std::fs::remove_dir_all(path.parent().unwrap()).unwrap();
    let r = rendering_rig(SR);
    let ids = |m: &scenes::ModelInfo| {
        [
            m.id(ObjKind::Geom, "head").unwrap(),
            m.id(ObjKind::Geom, "tail").unwrap(),
        ]
    };
    let [head, tail] = ids(&r.sim.model);
    assert_eq!(ids(&exchanged.model), [tail, head], "the ends' ids are exchanged");
    assert_eq!(exchanged.model.ngeom, r.sim.model.ngeom, "and nothing else moved");
    let p = perceiver(r.spec, &exchanged.model, &r.exec.robot).unwrap();
    perception_succeeds_with(r, p, 0..3);
}

/// SW's dirt, unknown once the sweep has begun (the pieces move under the broom, and the expert reads them
/// only before, to place the sweep's start).
const SW_SWEPT: [&str; 5] = ["dirt 0", "dirt 1", "dirt 2", "dirt 3", "dirt 4"];

#[test]
fn sweep_to_dustpan_estimates() {
    estimates_follow_the_expert_with(SW, 0..3, &[], Unknowns::OnlyWhereUnneeded(&SW_SWEPT));
}

#[test]
fn sweep_to_dustpan_perception_succeeds() {
    perception_succeeds(SW, 0..3);
}
