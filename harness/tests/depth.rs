//! The depth-corruption stage on real MuJoCo renders (lift_ball, and a test scene with tagged materials):
//! material tags from the MJCF, the stereo shadow's geometry, validity of every output on real views, and the
//! hook in the episode loop with its documented seeds. The models themselves are tested without a renderer
//! in the depth crate (policy/depth/tests).

use contract::{Action, CameraObservation, EpisodeInfo, Observation, ObservationNeeds, Policy, PolicyError};
use depth::{corrupt_view, MaterialTags, Spec, Surface, PRESETS};
use harness::corruption::{material_tags, model_seed, view_seed};
use harness::episode::Worker;
use harness::observe::{camera_ids, render_cameras, ALL_CAMERAS};
use harness::records::RunConfig;
use nalgebra::{UnitQuaternion, Vector3};
use robot::{ControlConfig, Executor, Robot, Timer};
use scenes::{ObjKind, RenderSettings, Sim};
use std::sync::{Arc, Mutex};

/// A scene with both arms at home, rendering at 256×256.
fn scene(file: &str) -> Sim {
    let mut sim = Sim::load(&scenes::scene_path(file), Some(RenderSettings::default())).expect("scene loads");
    let robot = Robot::from_model(&sim.model).unwrap();
    Executor::new(robot, ControlConfig::default())
        .home(&mut sim)
        .unwrap();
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

/// The view corrupted with the streams of view seed `seed`.
fn corrupted(v: &CameraObservation, s: &Spec, seed: u64, tags: &MaterialTags) -> CameraObservation {
    let mut c = v.clone();
    corrupt_view(
        &mut c,
        s.models_for(&v.name),
        &|_, model| model_seed(seed, model),
        tags,
    )
    .unwrap();
    c
}

fn count(m: &[bool]) -> usize {
    m.iter().filter(|&&b| b).count()
}

#[test]
fn material_tags_come_from_the_mjcf_and_drop_exactly_the_tagged_geoms_pixels() {
    let mut sim = scene("test/depth_materials.xml");
    let tags = material_tags(&sim.model);
    let plate = sim.model.id(ObjKind::Geom, "metal_plate").unwrap();
    let glass = sim.model.id(ObjKind::Geom, "glass_box").unwrap();
    assert_eq!(tags.geoms(Surface::Reflective), vec![plate]);
    assert_eq!(tags.geoms(Surface::Transparent), vec![glass]);
    for v in render(&mut sim, &["front", "overhead"]) {
        let on = |i: usize, g: usize| v.segmentation[i] == g as i32;
        assert!(
            (0..v.depth.len()).filter(|&i| on(i, plate)).count() > 200,
            "{}: plate not in view",
            v.name
        );
        assert!(
            (0..v.depth.len()).filter(|&i| on(i, glass)).count() > 200,
            "{}: glass not in view",
            v.name
        );
        // The model at its default rates (1) removes exactly the tagged geoms' pixels.
        let c = corrupted(&v, &spec("material"), 5, &tags);
        let m = c.mask("material").unwrap();
        assert!(
            (0..m.len()).all(|i| m[i] == (on(i, plate) || on(i, glass))),
            "{}: the mask is not the tagged geoms' pixels",
            v.name
        );
    }
}

#[test]
fn stereo_shadow_is_where_the_second_imager_cannot_see() {
    let mut sim = scene("lift_ball.xml");
    let ball = sim.model.id(ObjKind::Geom, "ball").unwrap() as i32;
    let bj = sim.model.id(ObjKind::Joint, "ball_joint").unwrap();
    let center = Vector3::new(0.3, 0.0, 0.752 + 0.15);
    sim.set_free_pose(bj, [center.x, center.y, center.z], &UnitQuaternion::identity())
        .unwrap();
    sim.forward().unwrap();
    let v = render(&mut sim, &["front"]).remove(0);
    // A wide baseline makes the band several pixels wide (about f·B·(1/z_ball − 1/z_table) per row).
    let baseline = 0.12;
    let c = corrupted(
        &v,
        &spec(&format!("shadow:b={baseline}")),
        0,
        &MaterialTags::default(),
    );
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
        let first = (0..left_edge)
            .rev()
            .take_while(|&x| v.segmentation[y * w + x] == table)
            .last()
            .unwrap_or(left_edge);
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
            assert_eq!(
                shadow[i],
                miss < 0.0,
                "row {y}, column {x}: ray passes {miss:.4} m from the ball surface"
            );
        }
    }
    assert!(
        checked > 1000 && shadowed > 100,
        "{checked} pixels checked, {shadowed} in the shadow"
    );
    // The left-edge band: columns whose point the second imager sees outside its image.
    for y in 0..h {
        let i = y * w;
        if v.depth[i] > 0.0 {
            assert!(
                shadow[i],
                "row {y}: the leftmost column is outside the second imager's view"
            );
        }
    }
}

#[test]
fn every_preset_keeps_real_views_valid() {
    // Extreme parameters are tried on synthetic views in the depth crate; here the presets on every real
    // view.
    for file in ["lift_ball.xml", "test/depth_materials.xml"] {
        let mut sim = scene(file);
        let tags = material_tags(&sim.model);
        let views = render(&mut sim, ALL_CAMERAS);
        for (preset, _) in PRESETS {
            for v in &views {
                let c = corrupted(v, &spec(preset), 1, &tags);
                let valid = c
                    .depth
                    .iter()
                    .zip(&c.point_cloud)
                    .all(|(&z, p)| z.is_finite() && z >= 0.0 && (z == 0.0) == p[0].is_nan());
                assert!(
                    valid,
                    "{preset} on {} of {file}: an invalid depth, or a point that disagrees with its depth",
                    v.name
                );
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
        ObservationNeeds {
            cameras: true,
            expert: true,
            segmentation: false,
        }
    }
    fn reset(&mut self, _: &EpisodeInfo) -> Result<(), PolicyError> {
        Ok(())
    }
    fn act(&mut self, obs: &Observation) -> Result<Action, PolicyError> {
        self.seen.lock().unwrap().push(obs.clone());
        obs.expert
            .ok_or_else(|| PolicyError::Stop("plan complete".into()))
    }
}

fn config(depth: &str, seed: u64) -> RunConfig {
    let mut c = harness::config::run_config("lift_ball", "recording").unwrap();
    c.seed = seed;
    c.cameras = vec!["front".into(), "wrist_right".into()];
    c.depth_corruption = depth.into();
    c
}

fn observe_episode(depth: &str, seed: u64) -> Vec<Observation> {
    let spec = tasks::find("lift_ball").unwrap();
    let seen = Arc::new(Mutex::new(Vec::new()));
    let mut w = Worker::new(
        spec,
        Box::new(Recording { seen: seen.clone() }),
        &config(depth, seed),
    )
    .unwrap();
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
                assert!(
                    ma.name == mb.name && differ == 0,
                    "step {k}, {}: mask {} differs in {differ} px",
                    va.name,
                    ma.name
                );
            }
            assert!(va
                .depth
                .iter()
                .zip(&vb.depth)
                .all(|(x, y)| x.to_bits() == y.to_bits()));
            // The stage's seed is the documented one.
            let mut again = vc.clone();
            again.segmentation = Vec::new();
            let spec = spec("d435,paper");
            let no_material: Vec<_> = spec
                .models_for(&va.name)
                .iter()
                .filter(|m| m.name() != "material")
                .cloned()
                .collect();
            let seed = view_seed(0, "lift_ball", 2, &va.name, k as u32);
            corrupt_view(
                &mut again,
                &no_material,
                &|_, model| model_seed(seed, model),
                &MaterialTags::default(),
            )
            .unwrap();
            assert!(
                again.mask("block") == va.mask("block"),
                "the block mask is not the one of the documented seed"
            );
        }
    }
    assert!(
        a[0].cameras[0].mask("block") != other_seed[0].cameras[0].mask("block"),
        "another run seed gives other masks"
    );
}
