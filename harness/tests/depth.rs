//! The depth-corruption stage on real MuJoCo renders (lift_ball, and a test scene with tagged materials):
//! mask statistics, determinism, the axial-noise formula, material dropout, the stereo shadow's geometry,
//! validity of every output, and the hook in the episode loop.

use harness::control::{ControlConfig, Executor};
use harness::depth::masks::{draw_blocks, rasterize};
use harness::depth::sensor::axial_sigma;
use harness::depth::{corrupt_view, view_seed, BlockShape, MaterialTags, Spec, Surface, PRESETS};
use harness::episode::Worker;
use harness::observe::{camera_ids, render_cameras, ALL_CAMERAS};
use harness::records::RunConfig;
use harness::timing::Timer;
use nalgebra::Vector3;
use contract::{Action, CameraObservation, EpisodeInfo, Observation, ObservationNeeds, Policy, PolicyError};
use rand::SeedableRng;
use scenes::{ObjKind, RenderSettings, Robot, Sim};
use std::sync::{Arc, Mutex};

mod task_util;

/// A scene with both arms at home, rendering at 256×256.
fn scene(file: &str) -> Sim {
    let mut sim = Sim::load(&scenes::scene_path(file), Some(RenderSettings::default())).expect("scene loads");
    let robot = Robot::from_model(&sim.model).unwrap();
    Executor::new(robot, ControlConfig::default()).home(&mut sim).unwrap();
    sim
}

fn render(sim: &mut Sim, cameras: &[&str]) -> Vec<CameraObservation> {
    let names: Vec<String> = cameras.iter().map(|s| s.to_string()).collect();
    let ids = camera_ids(sim, &names).unwrap();
    render_cameras(sim, &ids, true, &mut Timer::default()).unwrap()
}

fn spec(s: &str) -> Spec {
    Spec::parse(s, ALL_CAMERAS).unwrap()
}

fn corrupted(v: &CameraObservation, s: &Spec, seed: u64, tags: &MaterialTags) -> CameraObservation {
    let mut c = v.clone();
    corrupt_view(&mut c, s.models_for(&v.name), seed, tags).unwrap();
    c
}

fn count(m: &[bool]) -> usize {
    m.iter().filter(|&&b| b).count()
}

#[test]
fn hole_rate_matches_the_requested_rate_within_sampling_error() {
    let mut sim = scene("lift_ball.xml");
    let views = render(&mut sim, &["front", "wrist_left", "wrist_right"]);
    let tags = MaterialTags::from_model(&sim.model);
    // 0.05 takes the sparse (geometric-gap) path, 0.4 the per-pixel one.
    for rate in [0.05f64, 0.4] {
        let s = spec(&format!("holes:{rate}"));
        let (mut holes, mut pixels) = (0usize, 0usize);
        for seed in 0..10 {
            for v in &views {
                let c = corrupted(v, &s, seed, &tags);
                let m = c.mask("hole").unwrap();
                holes += count(m);
                pixels += m.len();
                for i in 0..m.len() {
                    assert_eq!(c.depth[i] == 0.0, m[i] || v.depth[i] == 0.0, "depth is 0 exactly on holes (and where nothing was hit)");
                }
            }
        }
        let measured = holes as f64 / pixels as f64;
        let sigma = (rate * (1.0 - rate) / pixels as f64).sqrt();
        assert!((measured - rate).abs() < 5.0 * sigma, "rate {rate}: measured {measured} over {pixels} px (σ {sigma})");
    }
}

#[test]
fn blocks_have_the_requested_count_and_sizes() {
    for shape in [BlockShape::Rect, BlockShape::Blob, BlockShape::Mixed] {
        for seed in 0..50 {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let (count_req, size) = (6, [20usize, 48]);
            let blocks = draw_blocks(256, 256, count_req, size, shape, &mut rng);
            assert_eq!(blocks.len(), count_req);
            let mask = rasterize(256, 256, &blocks);
            for b in &blocks {
                assert!(b.x0 + b.width <= 256 && b.y0 + b.height <= 256, "block leaves the image: {b:?}");
                assert!((size[0]..=size[1]).contains(&b.width) && (size[0]..=size[1]).contains(&b.height), "{b:?}");
                if shape != BlockShape::Mixed {
                    assert_eq!(b.shape, shape);
                }
                // The region's pixels: all inside its box, all in the mask; a rectangle fills its box, a blob
                // spans at least half of its box each way and covers at least a quarter of it.
                let px: Vec<(usize, usize)> = (b.y0..b.y0 + b.height).flat_map(|y| (b.x0..b.x0 + b.width).map(move |x| (x, y))).filter(|&(x, y)| b.contains(x, y)).collect();
                assert!(px.iter().all(|&(x, y)| mask[y * 256 + x]));
                let (xs, ys) = (px.iter().map(|p| p.0), px.iter().map(|p| p.1));
                let span_x = xs.clone().max().unwrap() - xs.min().unwrap() + 1;
                let span_y = ys.clone().max().unwrap() - ys.min().unwrap() + 1;
                if b.shape == BlockShape::Rect {
                    assert_eq!(px.len(), b.width * b.height);
                } else {
                    assert!(2 * span_x >= b.width && 2 * span_y >= b.height && 4 * px.len() >= b.width * b.height, "{b:?}: {span_x}×{span_y}, {} px", px.len());
                    assert!(blob_is_connected(&px), "{b:?} is not contiguous");
                }
            }
            // The mask is exactly the union of the regions.
            assert_eq!(count(&mask), (0..256 * 256).filter(|&i| blocks.iter().any(|b| b.contains(i % 256, i / 256))).count());
        }
    }
    // Through the spec, on a real view: the block mask is what the model's own stream draws.
    let mut sim = scene("lift_ball.xml");
    let v = &render(&mut sim, &["front"])[0];
    let c = corrupted(v, &spec("blocks:3x(30-40px):shape=rect"), 9, &MaterialTags::default());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(harness::seed::derive(9, &[harness::seed::Part::Str("blocks")]));
    let expected = rasterize(256, 256, &draw_blocks(256, 256, 3, [30, 40], BlockShape::Rect, &mut rng));
    assert!(c.mask("block").unwrap() == expected.as_slice());
    let n = count(&expected);
    assert!((900..=3 * 1600).contains(&n), "{n} px");
}

fn blob_is_connected(px: &[(usize, usize)]) -> bool {
    let set: std::collections::HashSet<(usize, usize)> = px.iter().copied().collect();
    let mut seen = std::collections::HashSet::new();
    let mut stack = vec![px[0]];
    while let Some(p) = stack.pop() {
        if !seen.insert(p) {
            continue;
        }
        for (dx, dy) in [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)] {
            let q = ((p.0 as i64 + dx) as usize, (p.1 as i64 + dy) as usize);
            if set.contains(&q) && !seen.contains(&q) {
                stack.push(q);
            }
        }
    }
    seen.len() == set.len()
}

#[test]
fn the_same_seed_gives_the_same_corruption_and_another_view_another() {
    let mut sim = scene("lift_ball.xml");
    let views = render(&mut sim, &["front", "wrist_left"]);
    let tags = MaterialTags::from_model(&sim.model);
    let s = spec("d435,paper");
    let v = &views[0];
    let seed = view_seed(0, "lift_ball", 3, "front", 1);
    let a = corrupted(v, &s, seed, &tags);
    let b = corrupted(v, &s, seed, &tags);
    assert!(a.masks == b.masks);
    assert!(a.depth.iter().zip(&b.depth).all(|(x, y)| x.to_bits() == y.to_bits()));
    let names: Vec<&str> = a.masks.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["range", "material", "shadow", "edge", "flying", "hole", "block"]);
    // Another episode, step, camera or run seed: other masks.
    for other in [view_seed(0, "lift_ball", 4, "front", 1), view_seed(0, "lift_ball", 3, "front", 2), view_seed(0, "lift_ball", 3, "wrist_left", 1), view_seed(1, "lift_ball", 3, "front", 1)] {
        assert_ne!(other, seed);
        let c = corrupted(v, &s, other, &tags);
        assert!(c.mask("hole") != a.mask("hole") && c.mask("block") != a.mask("block"));
    }
    // Adding a model does not change the draws of the others (each has its own stream).
    let holes_only = corrupted(v, &spec("holes:0.01"), seed, &tags);
    assert!(holes_only.mask("hole") == a.mask("hole"));
}

/// Moves the ball so that its nearest point lies `dist` in front of the camera of `view`, on its axis.
fn put_ball_in_front(sim: &mut Sim, view: &CameraObservation, dist: f64) {
    let t = view.extrinsics;
    let origin = Vector3::new(t[0][3], t[1][3], t[2][3]);
    let forward = Vector3::new(t[0][2], t[1][2], t[2][2]);
    let c = origin + forward * (dist + 0.15);
    let j = sim.model.id(ObjKind::Joint, "ball_joint").unwrap();
    sim.set_free_pose(j, [c.x, c.y, c.z], [1.0, 0.0, 0.0, 0.0]).unwrap();
    sim.forward().unwrap();
}

#[test]
fn axial_noise_has_the_standard_deviation_of_the_d4xx_formula() {
    let mut sim = scene("lift_ball.xml");
    let ball = sim.model.id(ObjKind::Geom, "ball").unwrap() as i32;
    let tags = MaterialTags::from_model(&sim.model);
    let probe = render(&mut sim, &["front"]).remove(0);
    let fx = probe.intrinsics[0][0] as f32;
    for dist in [0.3f64, 1.0] {
        put_ball_in_front(&mut sim, &probe, dist);
        let v = render(&mut sim, &["front"]).remove(0);
        let (mut sq, mut pred_sq, mut n) = (0f64, 0f64, 0usize);
        for seed in 0..8 {
            let c = corrupted(&v, &spec("axial:d435"), seed, &tags);
            for i in 0..v.depth.len() {
                let z = v.depth[i];
                if v.segmentation[i] == ball && (z as f64 - dist).abs() < 0.02 {
                    let e = (c.depth[i] - z) as f64;
                    sq += e * e;
                    pred_sq += (axial_sigma(z, 0.08, fx, 0.05) as f64).powi(2);
                    n += 1;
                }
            }
        }
        assert!(n > 2000, "only {n} ball pixels near {dist} m");
        let (measured, predicted) = ((sq / n as f64).sqrt(), (pred_sq / n as f64).sqrt());
        // The formula at the nominal distance, as a sanity check of the constants: z²·s/(f·B).
        let nominal = dist * dist * 0.08 / (fx as f64 * 0.05);
        assert!((predicted / nominal - 1.0).abs() < 0.15, "{predicted} vs {nominal}");
        assert!((measured / predicted - 1.0).abs() < 0.10, "at {dist} m: σ measured {measured:.6} m, formula {predicted:.6} m ({n} px)");
    }
}

#[test]
fn material_dropout_removes_exactly_the_tagged_geoms_pixels() {
    let mut sim = scene("test/depth_materials.xml");
    let tags = MaterialTags::from_model(&sim.model);
    let plate = sim.model.id(ObjKind::Geom, "metal_plate").unwrap();
    let glass = sim.model.id(ObjKind::Geom, "glass_box").unwrap();
    assert_eq!(tags.geoms(Surface::Reflective), vec![plate]);
    assert_eq!(tags.geoms(Surface::Transparent), vec![glass]);
    for v in render(&mut sim, &["front", "overhead"]) {
        let on = |i: usize, g: usize| v.segmentation[i] == g as i32;
        assert!((0..v.depth.len()).filter(|&i| on(i, plate)).count() > 200, "{}: plate not in view", v.name);
        assert!((0..v.depth.len()).filter(|&i| on(i, glass)).count() > 200, "{}: glass not in view", v.name);
        for (text, drops_plate, drops_glass) in [("material", true, true), ("material:reflective=0:transparent=1", false, true), ("material:reflective=1:transparent=0", true, false)] {
            let c = corrupted(&v, &spec(text), 5, &tags);
            let m = c.mask("material").unwrap();
            for i in 0..m.len() {
                let expected = (drops_plate && on(i, plate)) || (drops_glass && on(i, glass));
                assert_eq!(m[i], expected, "{} {text}: pixel {i}", v.name);
                if expected {
                    assert_eq!(c.depth[i], 0.0);
                    assert!(c.point_cloud[i][0].is_nan());
                } else {
                    assert_eq!(c.depth[i].to_bits(), v.depth[i].to_bits(), "an untagged pixel changed");
                }
            }
        }
    }
}

#[test]
fn stereo_shadow_is_where_the_second_imager_cannot_see() {
    let mut sim = scene("lift_ball.xml");
    let ball = sim.model.id(ObjKind::Geom, "ball").unwrap() as i32;
    let bj = sim.model.id(ObjKind::Joint, "ball_joint").unwrap();
    let center = Vector3::new(0.3, 0.0, 0.752 + 0.15);
    sim.set_free_pose(bj, [center.x, center.y, center.z], [1.0, 0.0, 0.0, 0.0]).unwrap();
    sim.forward().unwrap();
    let v = render(&mut sim, &["front"]).remove(0);
    // A wide baseline makes the band several pixels wide (about f·B·(1/z_ball − 1/z_table) per row).
    let baseline = 0.12;
    let c = corrupted(&v, &spec(&format!("shadow:b={baseline}")), 0, &MaterialTags::default());
    let shadow = c.mask("shadow").unwrap();
    let t = v.extrinsics;
    let origin = Vector3::new(t[0][3], t[1][3], t[2][3]);
    let right = origin + Vector3::new(t[0][0], t[1][0], t[2][0]) * baseline;
    let k = v.intrinsics;
    let (w, h) = (v.width, v.height);
    let table = sim.model.id(ObjKind::Geom, "table").unwrap() as i32;
    let (mut checked, mut shadowed) = (0, 0);
    for y in 0..h {
        let row: Vec<usize> = (0..w).filter(|&x| v.segmentation[y * w + x] == ball).collect();
        let Some(&left_edge) = row.first() else { continue };
        // Table pixels left of the ball in this row with nothing but table between them and the ball (so the
        // ball is the only possible occluder), not in the image's left-edge band.
        let first = (0..left_edge).rev().take_while(|&x| v.segmentation[y * w + x] == table).last().unwrap_or(left_edge);
        for x in first..left_edge {
            let i = y * w + x;
            let z = v.depth[i] as f64;
            if z <= 0.0 || (x as f64) < k[0][0] * baseline / z + 1.0 {
                continue;
            }
            let p = Vector3::from(v.point_cloud[i].map(|a| a as f64));
            // Does the segment from the second imager to the surface point pass through the ball?
            let d = p - right;
            let s = ((center - right).dot(&d) / d.norm_squared()).clamp(0.0, 1.0);
            let miss = (right + d * s - center).norm() - 0.15;
            if miss.abs() < 0.003 {
                continue; // grazing: the pixel's footprint straddles the silhouette
            }
            checked += 1;
            shadowed += shadow[i] as usize;
            assert_eq!(shadow[i], miss < 0.0, "row {y}, column {x}: ray passes {miss:.4} m from the ball surface");
        }
    }
    assert!(checked > 1000 && shadowed > 100, "{checked} pixels checked, {shadowed} in the shadow");
    // The left-edge band: columns whose point the second imager sees outside its image.
    for y in 0..h {
        let i = y * w;
        if v.depth[i] > 0.0 {
            assert!(shadow[i], "row {y}: the leftmost column is outside the second imager's view");
        }
    }
}

#[test]
fn no_corruption_ever_produces_negative_nan_or_infinite_depth() {
    let mut texts: Vec<String> = PRESETS.iter().map(|(n, _)| n.to_string()).collect();
    texts.extend(
        ["axial:s=50:b=0.001", "quant:step=20:b=0.001", "quant:step=0.001:b=10", "edge:0.001:drop=0.1:fly=0.9:width=3", "range:0.5-0.6,shadow:b=0.5,axial:d405,quant:step=5:b=0.01", "holes:1,blocks:8x(256px)", "range:d405,axial:s=10:b=0.002,quant:d405,paper"]
            .map(String::from),
    );
    for file in ["lift_ball.xml", "test/depth_materials.xml"] {
        let mut sim = scene(file);
        let tags = MaterialTags::from_model(&sim.model);
        let views = render(&mut sim, &ALL_CAMERAS.to_vec());
        for text in &texts {
            let s = spec(text);
            for seed in 0..3 {
                for v in &views {
                    let c = corrupted(v, &s, seed, &tags);
                    let t = c.extrinsics;
                    let origin = [t[0][3] as f32, t[1][3] as f32, t[2][3] as f32];
                    for (i, &z) in c.depth.iter().enumerate() {
                        assert!(z.is_finite() && z >= 0.0, "{text} on {}: depth {z} at {i}", v.name);
                        let p = c.point_cloud[i];
                        assert_eq!(z == 0.0, p[0].is_nan(), "{text}: point/depth validity disagree");
                        assert!(z == 0.0 || p != origin, "{text}: a point at the camera origin");
                    }
                    // Flying pixels lie between the surfaces around them.
                    if let Some(fly) = c.mask("flying") {
                        for i in (0..fly.len()).filter(|&i| fly[i]) {
                            assert!(c.depth[i] > 0.0);
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn range_gate_and_edges_act_where_they_should() {
    let mut sim = scene("lift_ball.xml");
    let tags = MaterialTags::from_model(&sim.model);
    for v in render(&mut sim, &["front", "wrist_left"]) {
        let c = corrupted(&v, &spec("range:0.2-1.2"), 0, &tags);
        let m = c.mask("range").unwrap();
        for i in 0..m.len() {
            let z = v.depth[i];
            assert_eq!(m[i], !(0.2..=1.2).contains(&z), "{}: pixel at {z} m", v.name);
        }
        let c = corrupted(&v, &spec("edge:0.05:rel=0:drop=0.5:fly=0.5"), 0, &tags);
        let (drop, fly) = (c.mask("edge").unwrap(), c.mask("flying").unwrap());
        assert!(count(drop) > 0 && count(fly) > 0, "{}: no edge pixels", v.name);
        let w = v.width;
        for i in 0..drop.len() {
            let (x, y) = (i % w, i / w);
            let nb: Vec<f32> = [(x > 0).then(|| i - 1), (x + 1 < w).then(|| i + 1), (y > 0).then(|| i - w), (i + w < drop.len()).then(|| i + w)].into_iter().flatten().map(|j| v.depth[j]).collect();
            let on_edge = nb.iter().any(|&zj| zj > 0.0 && (zj - v.depth[i]).abs() > 0.05);
            if drop[i] || fly[i] {
                assert!(on_edge && !(drop[i] && fly[i]), "{}: pixel {i} is not at a discontinuity", v.name);
            }
            if fly[i] {
                let (near, far) = (y.saturating_sub(1)..=(y + 1).min(v.height - 1))
                    .flat_map(|yy| (x.saturating_sub(1)..=(x + 1).min(w - 1)).map(move |xx| yy * w + xx))
                    .map(|j| v.depth[j])
                    .filter(|&z| z > 0.0)
                    .fold((f32::INFINITY, 0f32), |(a, b), z| (a.min(z), b.max(z)));
                assert!(c.depth[i] >= near - 1e-6 && c.depth[i] <= far + 1e-6, "flying pixel outside [{near}, {far}]");
            }
        }
    }
}

/// The oracle's plan, but declaring that it sees the cameras, and keeping every observation it is given.
struct Recording {
    seen: Arc<Mutex<Vec<Observation>>>,
}

impl Policy for Recording {
    fn name(&self) -> String {
        "recording".into()
    }
    fn needs(&self) -> ObservationNeeds {
        ObservationNeeds { cameras: true, expert: true }
    }
    fn reset(&mut self, _: &EpisodeInfo) -> Result<(), PolicyError> {
        Ok(())
    }
    fn act(&mut self, obs: &Observation) -> Result<Action, PolicyError> {
        self.seen.lock().unwrap().push(obs.clone());
        obs.expert.ok_or_else(|| PolicyError::Stop("plan complete".into()))
    }
}

fn config(depth: &str, seed: u64) -> RunConfig {
    let mut c = task_util::config("lift_ball", "recording", None);
    c.seed = seed;
    c.cameras = vec!["front".into(), "wrist_right".into()];
    c.depth_corruption = depth.into();
    c
}

fn observe_episode(depth: &str, seed: u64) -> Vec<Observation> {
    let spec = tasks::find("lift_ball").unwrap();
    let seen = Arc::new(Mutex::new(Vec::new()));
    let mut w = Worker::new(spec, Box::new(Recording { seen: seen.clone() }), &config(depth, seed), false).unwrap();
    let r = w.run_episode(2).unwrap();
    assert!(r.success, "{r:?}");
    let v = seen.lock().unwrap().clone();
    v
}

#[test]
fn the_episode_loop_corrupts_what_a_camera_policy_sees() {
    let clean = observe_episode("none", 0);
    let a = observe_episode("d435,paper", 0);
    let b = observe_episode("d435,paper", 0);
    let other_seed = observe_episode("d435,paper", 1);
    assert_eq!(clean.len(), a.len());
    for (k, (oc, oa)) in clean.iter().zip(&a).enumerate() {
        for (vc, va) in oc.cameras.iter().zip(&oa.cameras) {
            assert!(vc.masks.is_empty());
            // Segmentation was rendered for the material model but the configuration did not ask for it.
            assert!(va.segmentation.is_empty());
            let (holes, blocks) = (va.mask("hole").unwrap(), va.mask("block").unwrap());
            assert!(count(blocks) > 1000);
            for i in 0..va.depth.len() {
                if holes[i] || blocks[i] {
                    assert_eq!(va.depth[i], 0.0);
                    assert!(va.point_cloud[i][0].is_nan());
                }
            }
            // Same run seed, task, episode, camera and step: the same corruption.
            let vb = &b[k].cameras.iter().find(|v| v.name == va.name).unwrap();
            for (ma, mb) in va.masks.iter().zip(&vb.masks) {
                let differ = ma.pixels.iter().zip(&mb.pixels).filter(|(x, y)| x != y).count();
                assert!(ma.name == mb.name && differ == 0, "step {k}, {}: mask {} differs in {differ} px", va.name, ma.name);
            }
            assert!(va.depth.iter().zip(&vb.depth).all(|(x, y)| x.to_bits() == y.to_bits()));
            // The stage's seed is the documented one.
            let mut again = vc.clone();
            again.segmentation = Vec::new();
            let spec = spec("d435,paper");
            let no_material: Vec<_> = spec.models_for(&va.name).iter().filter(|m| m.name() != "material").cloned().collect();
            corrupt_view(&mut again, &no_material, view_seed(0, "lift_ball", 2, &va.name, k as u32), &MaterialTags::default()).unwrap();
            assert!(again.mask("block") == va.mask("block"), "the block mask is not the one of the documented seed");
        }
    }
    assert!(a[0].cameras[0].mask("block") != other_seed[0].cameras[0].mask("block"), "another run seed gives other masks");
}
