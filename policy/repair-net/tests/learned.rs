//! The learned repair's training and weights on small generated views (no renderer): training lowers the
//! loss, is deterministic and resumes to the same weights; bad weights files are refused by name.

use depth::synthetic::tabletop_view;
use repair_net::data::{input_of, Split, View};
use repair_net::train::{checkpoint_path, evaluate, initial_weights, EpochLog, TrainConfig};
use repair_net::{Arch, RepairNet, TensorFile, Weights};
use std::collections::BTreeMap;
use std::path::Path;

/// Tabletop views of 128² whose depth lost a block and sparse holes (a different block per view); inside
/// each block stands a red cube whose depth the sensor lost entirely: the RGB-guided pre-fill fills it with
/// the table behind, and only the colour says that something nearer is there.
fn split(views: usize) -> Split {
    let (w, h) = (128, 128);
    let views = (0..views)
        .map(|k| {
            let mut v = tabletop_view("front", w, h);
            let (bx, by) = (20 + 17 * k % 60, 30 + 11 * k % 50);
            for y in by + 6..by + 18 {
                for x in bx + 8..bx + 20 {
                    let i = x + y * w;
                    v.depth[i] = 0.6;
                    v.rgb[3 * i..3 * i + 3].copy_from_slice(&[220, 30, 30]);
                }
            }
            let corrupted: Vec<f32> = (0..w * h)
                .map(|i| {
                    let (x, y) = (i % w, i / w);
                    let block = (bx..bx + 28).contains(&x) && (by..by + 24).contains(&y);
                    if block || (i * 7919 + k) % 53 == 0 {
                        0.0
                    } else {
                        v.depth[i]
                    }
                })
                .collect();
            View {
                inputs: vec![input_of(&corrupted, &v.rgb, w, h)],
                rgb: v.rgb,
                truth: v.depth,
            }
        })
        .collect();
    Split {
        width: w,
        height: h,
        views,
        meta: serde_json::json!({}),
    }
}

fn small() -> TrainConfig {
    TrainConfig {
        arch: Arch {
            widths: [8, 8, 8, 16, 16],
            refine: 8,
        },
        schedule: nn::Schedule {
            seed: 3,
            epochs: 2,
            steps_per_epoch: 20,
            batch: 4,
            lr: 1e-3,
            lr_final: 1e-3,
            warmup_steps: 1,
            weight_decay: 0.0,
        },
        crop: 64,
        corrupted_weight: 4.0,
        train_stride: 1,
        val_stride: 1,
        corruptions: Vec::new(),
        init: None,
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
fn a_few_training_steps_lower_the_loss() {
    let (data, cfg) = (split(4), scheduled(&small(), |s| s.epochs = 3));
    let untrained = evaluate(&initial_weights(&cfg).unwrap(), &data, &cfg);
    // The untrained network returns its pre-fill: its error on removed pixels is the pre-fill's.
    assert!((untrained.1 - untrained.2).abs() < 1e-9, "{untrained:?}");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("w.safetensors");
    let trained =
        repair_net::train(&cfg, &data, &data, &out, &BTreeMap::new(), &mut Quiet::default()).unwrap();
    let losses: Vec<f64> = trained.log.iter().map(|e| e.val_loss).collect();
    // Adam's first steps move every weight by about the learning rate, so the loss rises from the
    // pre-fill's before it falls; from the first epoch on it falls.
    assert!(
        losses.windows(2).all(|w| w[1] < w[0]) && losses[2] < 0.9 * losses[0],
        "validation losses {losses:?} (untrained {})",
        untrained.0
    );
    let after = evaluate(&trained.weights, &data, &cfg);
    assert!((after.0 - losses[2]).abs() < 1e-9);
    // The file holds what training returned, by name, and loads as a repair method.
    let file = Weights::from_file(&TensorFile::read(&out).unwrap(), "w").unwrap();
    assert_eq!(file.values, trained.weights.values);
    assert!(
        !checkpoint_path(&out).exists(),
        "the checkpoint outlived the finished training"
    );
    RepairNet::load(&out).unwrap();
}

#[test]
fn a_fine_tune_starts_from_its_init_weights_and_refuses_another_architecture() {
    let (data, cfg) = (split(3), small());
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.safetensors"), dir.path().join("b.safetensors"));
    repair_net::train(&cfg, &data, &data, &a, &BTreeMap::new(), &mut Quiet::default()).unwrap();
    // At learning rate 0 a fine-tune changes nothing: its output is its start, the trained weights (the
    // seed's initialisation would differ from them).
    let frozen = TrainConfig {
        init: Some(a.clone()),
        ..scheduled(&cfg, |s| (s.lr, s.lr_final, s.epochs) = (0.0, 0.0, 1))
    };
    repair_net::train(&frozen, &data, &data, &b, &BTreeMap::new(), &mut Quiet::default()).unwrap();
    assert_eq!(tensors(&a), tensors(&b));
    assert_ne!(
        tensors(&a),
        initial_weights(&cfg).unwrap().to_file().tensors,
        "training did not move the weights"
    );
    let wider = TrainConfig {
        arch: Arch {
            widths: [8, 8, 8, 16, 24],
            refine: 8,
        },
        ..frozen
    };
    let err = repair_net::train(&wider, &data, &data, &b, &BTreeMap::new(), &mut Quiet::default())
        .err()
        .unwrap();
    let msg = format!("{err}");
    assert!(
        msg.contains(&a.display().to_string()) && msg.contains("another architecture"),
        "{msg}"
    );
}

#[test]
fn training_is_deterministic_and_a_stopped_training_resumes_to_the_same_weights() {
    let (data, cfg) = (split(3), small());
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.safetensors"), dir.path().join("b.safetensors"));
    let mut whole = Quiet::default();
    repair_net::train(&cfg, &data, &data, &a, &BTreeMap::new(), &mut whole).unwrap();
    // Stopped within the second epoch (step 28 of 40), then run again with the same options.
    let mut first = Quiet::stopping_at(28);
    let err = repair_net::train(&cfg, &data, &data, &b, &BTreeMap::new(), &mut first)
        .err()
        .unwrap();
    assert!(format!("{err}").contains("stopped at step 28"), "{err}");
    assert!(checkpoint_path(&b).exists() && !b.exists());
    // Other options do not resume it.
    let other = scheduled(&cfg, |s| s.lr = 2e-3);
    let refused = repair_net::train(&other, &data, &data, &b, &BTreeMap::new(), &mut Quiet::default())
        .err()
        .unwrap();
    assert!(format!("{refused}").contains("another training run"), "{refused}");
    let mut rest = Quiet::default();
    repair_net::train(&cfg, &data, &data, &b, &BTreeMap::new(), &mut rest).unwrap();
    assert_eq!(rest.resumed_at, Some(28));
    assert_eq!(tensors(&a), tensors(&b), "the resumed training's weights differ");
    let strip = |l: &[EpochLog]| {
        l.iter()
            .map(|e| (e.step, e.train_loss, e.val_loss))
            .collect::<Vec<_>>()
    };
    assert_eq!(
        strip(&whole.epochs),
        strip(&[&first.epochs[..], &rest.epochs[..]].concat())
    );
    // Another seed, other weights.
    let c = dir.path().join("c.safetensors");
    let seeded = scheduled(&cfg, |s| s.seed = 4);
    repair_net::train(&seeded, &data, &data, &c, &BTreeMap::new(), &mut Quiet::default()).unwrap();
    assert_ne!(tensors(&a), tensors(&c));
}

#[test]
fn a_corrupt_or_foreign_weights_file_is_refused_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = small();
    let good = initial_weights(&cfg).unwrap().to_file().to_bytes();
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("truncated", good[..good.len() - 100].to_vec(), "truncated"),
        ("garbage", b"not a safetensors file at all".to_vec(), "header"),
        ("empty", Vec::new(), "shorter than"),
        (
            "other-format",
            {
                let mut f = initial_weights(&cfg).unwrap().to_file();
                f.metadata.insert("format".into(), "something-else/1".into());
                f.to_bytes()
            },
            "not a depth-repair weights file",
        ),
        (
            "missing-tensor",
            {
                let mut f = initial_weights(&cfg).unwrap().to_file();
                f.tensors.remove("fuse.2.dw5.weight");
                f.to_bytes()
            },
            "`fuse.2.dw5.weight` is missing",
        ),
        (
            "other-shape",
            {
                // Claims the small architecture but holds the paper-width tensors.
                let mut f = initial_weights(&TrainConfig::default()).unwrap().to_file();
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
        let err = format!("{:#}", RepairNet::load(&path).unwrap_err());
        assert!(err.contains(&path.display().to_string()), "{name}: {err}");
        assert!(err.contains(why), "{name}: {err}");
    }
    let missing = dir.path().join("nowhere.safetensors");
    let err = format!("{:#}", RepairNet::load(&missing).unwrap_err());
    assert!(err.contains("nowhere.safetensors"), "{err}");
}
