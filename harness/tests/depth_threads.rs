//! Renders stay exact when several workers render at once and one of them finishes (drops its Sim) while
//! the others still render: the depth-corruption stage is seeded per view, so `--workers N` gives the same
//! corrupted observations as one worker only if every render is the same. (Freed by the garbage collector,
//! a renderer used to delete GL objects in another thread's context and corrupt its next frames.)

use harness::observe::{camera_ids, render_cameras};
use robot::Timer;
use scenes::{RenderSettings, Sim};

/// Renders the front camera `n` times and counts renders that differ from the first.
fn differing_renders(n: usize) -> usize {
    let mut sim = Sim::load(
        &scenes::scene_path("lift_ball.xml"),
        Some(RenderSettings::default()),
    )
    .unwrap();
    sim.forward().unwrap();
    let ids = camera_ids(&sim, &["front".to_string()]).unwrap();
    let reference = render_cameras(&mut sim, &ids, true, &mut Timer::default())
        .unwrap()
        .remove(0);
    (0..n)
        .filter(|_| {
            let v = render_cameras(&mut sim, &ids, true, &mut Timer::default())
                .unwrap()
                .remove(0);
            v.depth != reference.depth || v.rgb != reference.rgb || v.segmentation != reference.segmentation
        })
        .count()
}

#[test]
fn concurrent_renders_are_exact_while_other_renderers_are_freed() {
    let handles: Vec<_> = [5, 10, 60, 60]
        .into_iter()
        .map(|n| std::thread::spawn(move || differing_renders(n)))
        .collect();
    let bad: Vec<usize> = handles.into_iter().map(|h| h.join().unwrap()).collect();
    assert_eq!(bad, vec![0; 4], "renders that differ from the thread's first one");
}
