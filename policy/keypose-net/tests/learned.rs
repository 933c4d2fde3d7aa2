//! The keypose network's training and weights on small generated scenes (no renderer): training lowers the
//! loss, is deterministic and resumes to the same weights; bad weights files are refused by name; the input
//! of an observation is a fixed function of its views.

use contract::{ArmState, CameraObservation, Observation};
use keypose_net::train::{checkpoint_path, evaluate, initial_weights, EpochLog, TrainConfig};
use keypose_net::{Arch, Input, InputSpec, KeyposeNet, Sample, TensorFile, Weights};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;
use std::path::Path;

const POINTS: usize = 128;

/// A scene of grey points on a table and a red cube at a random place; the left arm's target is 5 cm above
/// the cube, the right arm's 10 cm above a green cube; gripper open when the instruction says "open".
fn samples(n: usize, seed: u64) -> Vec<Sample> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|k| {
            let cube = |rng: &mut ChaCha8Rng| [rng.random_range(0.0..0.5), rng.random_range(-0.4..0.4), 0.78];
            let (red, green) = (cube(&mut rng), cube(&mut rng));
            let (mut points, mut colors) = (Vec::new(), Vec::new());
            for i in 0..POINTS {
                let (c, rgb) = match i % 4 {
                    0 => (red, [220, 30, 30]),
                    1 => (green, [30, 200, 30]),
                    _ => (
                        [rng.random_range(-0.2..0.7), rng.random_range(-0.6..0.6), 0.752],
                        [128, 128, 128],
                    ),
                };
                let j = |rng: &mut ChaCha8Rng| rng.random_range(-0.02f32..0.02);
                points.push([c[0] + j(&mut rng), c[1] + j(&mut rng), c[2] + j(&mut rng) / 2.0]);
                colors.push(rgb);
            }
            let open = k % 2 == 0;
            let arm = |p: [f32; 3], dz: f32| [p[0], p[1], p[2] + dz, 1.0, 0.0, 0.0, 0.0, open as u8 as f32];
            Sample {
                task: "synthetic".into(),
                input: Input {
                    points,
                    colors,
                    proprio: [[
                        [0.2, 0.3, 1.1, 1.0, 0.0, 0.0, 0.0, 1.0],
                        [0.2, -0.3, 1.1, 1.0, 0.0, 0.0, 0.0, 1.0],
                    ]; 3],
                    instruction: if open { "reach and open" } else { "reach and close" }.into(),
                    step: (k % 3) as u32,
                },
                target: [arm(red, 0.05), arm(green, 0.10)],
            }
        })
        .collect()
}

fn small() -> TrainConfig {
    TrainConfig {
        arch: Arch {
            width: 32,
            context: 32,
            word_dim: 8,
            step_dim: 4,
            max_step: 4,
            blocks: 1,
            fourier: 3,
            head: 32,
            input: InputSpec {
                points: POINTS,
                ..InputSpec::default()
            },
            vocabulary: keypose_net::input::vocabulary(["reach and open", "reach and close"]),
        },
        schedule: nn::Schedule {
            seed: 2501,
            epochs: 2,
            steps_per_epoch: 15,
            batch: 4,
            lr: 3e-3,
            lr_final: 3e-3,
            warmup_steps: 1,
            weight_decay: 0.0,
        },
        ..TrainConfig::default()
    }
}

/// `cfg` with its schedule changed by `f`.
fn scheduled(cfg: &TrainConfig, f: impl FnOnce(&mut nn::Schedule)) -> TrainConfig {
    let mut c = cfg.clone();
    f(&mut c.schedule);
    c
}

/// Training without a terminal: the epoch logs, the resume step, a stop after a given step.
type Quiet = nn::Collect<EpochLog>;

fn tensors(path: &Path) -> BTreeMap<String, (Vec<usize>, Vec<f32>)> {
    TensorFile::read(path).unwrap().tensors
}

#[test]
fn a_few_training_steps_lower_the_loss_and_the_position_error() {
    let (data, val) = (samples(24, 1), samples(8, 2));
    let cfg = scheduled(&small(), |s| s.epochs = 4);
    let untrained = evaluate(&initial_weights(&cfg), &val, &cfg);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("w.safetensors");
    let trained =
        keypose_net::train(&cfg, &data, &val, &out, &BTreeMap::new(), &mut Quiet::default()).unwrap();
    let last = trained.log.last().unwrap();
    assert!(
        last.val_loss < 0.8 * untrained.0 && last.val.pos_l2 < untrained.2.pos_l2,
        "validation loss {} → {}, position error {} → {} m",
        untrained.0,
        last.val_loss,
        untrained.2.pos_l2,
        last.val.pos_l2
    );
    let after = evaluate(&trained.weights, &val, &cfg);
    assert!((after.0 - last.val_loss).abs() < 1e-9);
    let file = Weights::from_file(&TensorFile::read(&out).unwrap(), "w").unwrap();
    assert_eq!(file.values, trained.weights.values);
    assert!(
        !checkpoint_path(&out).exists(),
        "the checkpoint outlived the finished training"
    );
    KeyposeNet::load(&out).unwrap();
}

#[test]
fn training_is_deterministic_and_a_stopped_training_resumes_to_the_same_weights() {
    let (data, val) = (samples(12, 3), samples(4, 4));
    let cfg = small();
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.safetensors"), dir.path().join("b.safetensors"));
    let mut whole = Quiet::default();
    keypose_net::train(&cfg, &data, &val, &a, &BTreeMap::new(), &mut whole).unwrap();
    // Stopped within the second epoch (step 22 of 30), then run again with the same options.
    let mut first = Quiet::stopping_at(22);
    let err = keypose_net::train(&cfg, &data, &val, &b, &BTreeMap::new(), &mut first)
        .err()
        .unwrap();
    assert!(format!("{err}").contains("stopped at step 22"), "{err}");
    assert!(checkpoint_path(&b).exists() && !b.exists());
    let other = scheduled(&cfg, |s| s.lr = 2e-3);
    let refused = keypose_net::train(&other, &data, &val, &b, &BTreeMap::new(), &mut Quiet::default())
        .err()
        .unwrap();
    assert!(format!("{refused}").contains("another training run"), "{refused}");
    let mut rest = Quiet::default();
    keypose_net::train(&cfg, &data, &val, &b, &BTreeMap::new(), &mut rest).unwrap();
    assert_eq!(rest.resumed_at, Some(22));
    assert_eq!(tensors(&a), tensors(&b), "the resumed training's weights differ");
    let strip = |l: &[EpochLog]| {
        l.iter()
            .map(|e| (e.step, e.train_loss, e.val_loss, e.val.clone()))
            .collect::<Vec<_>>()
    };
    assert_eq!(
        strip(&whole.epochs),
        strip(&[&first.epochs[..], &rest.epochs[..]].concat())
    );
    let c = dir.path().join("c.safetensors");
    let seeded = scheduled(&cfg, |s| s.seed = 2502);
    keypose_net::train(&seeded, &data, &val, &c, &BTreeMap::new(), &mut Quiet::default()).unwrap();
    assert_ne!(tensors(&a), tensors(&c));
}

#[test]
fn a_corrupt_or_foreign_weights_file_is_refused_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = small();
    let good = initial_weights(&cfg).to_file().to_bytes();
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("truncated", good[..good.len() - 100].to_vec(), "truncated"),
        ("garbage", b"not a safetensors file at all".to_vec(), "header"),
        (
            "other-format",
            {
                let mut f = initial_weights(&cfg).to_file();
                f.metadata.insert("format".into(), "harness-repair-net/1".into());
                f.to_bytes()
            },
            "not a keypose-policy weights file",
        ),
        (
            "other-shape",
            {
                let mut f = initial_weights(&TrainConfig::default()).to_file();
                f.metadata
                    .insert("arch".into(), serde_json::to_string(&cfg.arch).unwrap());
                f.to_bytes()
            },
            "has shape",
        ),
    ];
    for (name, bytes, why) in cases {
        let path = dir.path().join(format!("{name}.safetensors"));
        std::fs::write(&path, bytes).unwrap();
        let err = format!("{:#}", KeyposeNet::load(&path).unwrap_err());
        assert!(err.contains(&path.display().to_string()), "{name}: {err}");
        assert!(err.contains(why), "{name}: {err}");
    }
    // The depth repair's committed weights: a file of another network.
    let path = dir.path().join("repair.safetensors");
    std::fs::write(&path, repair_weights()).unwrap();
    let err = format!("{:#}", KeyposeNet::load(&path).unwrap_err());
    assert!(
        err.contains("repair.safetensors") && err.contains("harness-repair-net/1"),
        "{err}"
    );
}

/// A weights file of another format, as the depth repair writes them.
fn repair_weights() -> Vec<u8> {
    let mut f = TensorFile::default();
    f.metadata.insert("format".into(), "harness-repair-net/1".into());
    f.tensors.insert("head.bias".into(), (vec![1], vec![0.0]));
    f.to_bytes()
}

/// A 32×32 camera 1 m above the table looking down, seeing a flat grey table with a red square.
fn camera(name: &str) -> CameraObservation {
    let (w, h) = (32, 32);
    let f = 32.0;
    let mut rgb = vec![128u8; 3 * w * h];
    for y in 12..20 {
        for x in 12..20 {
            rgb[3 * (x + y * w)..3 * (x + y * w) + 3].copy_from_slice(&[220, 30, 30]);
        }
    }
    let mut view = CameraObservation {
        name: name.into(),
        width: w,
        height: h,
        rgb,
        depth: vec![1.0; w * h],
        intrinsics: [[f, 0.0, 15.5], [0.0, f, 15.5], [0.0, 0.0, 1.0]],
        // Looking down (camera z = world −z), x right = world x, y down = world −y.
        extrinsics: [
            [1.0, 0.0, 0.0, 0.25],
            [0.0, -1.0, 0.0, 0.0],
            [0.0, 0.0, -1.0, 1.76],
            [0.0, 0.0, 0.0, 1.0],
        ],
        ..Default::default()
    };
    view.compute_point_cloud();
    view
}

fn observation(cameras: Vec<CameraObservation>) -> Observation {
    let arm = ArmState {
        position: [0.2, 0.3, 1.1],
        quat_xyzw: [1.0, 0.0, 0.0, 0.0],
        gripper_open: true,
    };
    Observation {
        task: "synthetic".into(),
        variation: 0,
        episode: 0,
        step: 1,
        instruction: "Reach and OPEN".into(),
        cameras,
        proprio: [[arm, arm]; 3],
        expert: None,
    }
}

#[test]
fn an_observation_gives_a_fixed_input_of_its_views_and_the_network_acts_on_it() {
    let spec = InputSpec {
        cameras: vec!["front".into()],
        points: 64,
        voxel: 0.02,
        ..InputSpec::default()
    };
    let obs = observation(vec![camera("wrist_left"), camera("front")]);
    let a = Input::of_observation(&obs, &spec).unwrap();
    assert_eq!(a.points.len(), 64);
    // The table at z 0.76 (1 m below the camera), inside the box; some red points among the grey.
    assert!(
        a.points.iter().all(|p| (p[2] - 0.76).abs() < 1e-4),
        "{:?}",
        &a.points[..4]
    );
    assert!(a.colors.contains(&[220, 30, 30]) && a.colors.contains(&[128, 128, 128]));
    // Without a computed point cloud (a view built by hand), the same points.
    let mut bare = obs.clone();
    bare.cameras.iter_mut().for_each(|c| c.point_cloud.clear());
    assert_eq!(Input::of_observation(&bare, &spec).unwrap(), a);
    // A camera the model needs is missing: named.
    let err = Input::of_observation(&observation(vec![camera("wrist_left")]), &spec).unwrap_err();
    assert!(err.contains("no `front` view"), "{err}");
    // All depth invalid: no point in the workspace.
    let mut dark = observation(vec![camera("front")]);
    dark.cameras[0].depth.iter_mut().for_each(|z| *z = 0.0);
    dark.cameras[0].compute_point_cloud();
    assert!(Input::of_observation(&dark, &spec)
        .unwrap_err()
        .contains("no point"));
    // An untrained network of that input gives a finite action with unit quaternions.
    let cfg = TrainConfig {
        arch: Arch {
            input: spec,
            ..small().arch
        },
        ..small()
    };
    let net = KeyposeNet::from_weights(&initial_weights(&cfg), "untrained");
    let act = net.act(&obs).unwrap();
    for k in [act.left, act.right] {
        let n: f64 = k.quat_xyzw.iter().map(|v| v * v).sum();
        assert!(
            (n - 1.0).abs() < 1e-9 && k.position.iter().all(|v| v.is_finite()),
            "{k:?}"
        );
    }
    assert_eq!(
        net.act(&obs).unwrap(),
        act,
        "the same observation, another action"
    );
}

#[test]
fn the_committed_model_loads_when_the_build_has_one_and_is_refused_saying_how_to_train_one_when_not() {
    match keypose_net::committed_model() {
        Ok(net) => {
            assert!(keypose_net::has_committed_model());
            assert_eq!(net.source, "learned");
        }
        Err(e) => {
            assert!(!keypose_net::has_committed_model());
            let msg = format!("{e:#}");
            assert!(
                msg.contains("no committed learned policy") && msg.contains("train-policy"),
                "{msg}"
            );
        }
    }
}
