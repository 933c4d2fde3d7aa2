//! `harness run --depth-repair`, end to end with real processes and MuJoCo: the depth an external Python
//! policy receives is the policy crate's repair of the corrupted view, with its point cloud back-projected
//! from the repair and the masks beside it; the repair is part of the run's configuration and label.

use contract::CameraObservation;
use policy::repair::{repair_camera, Repair};
use serde_json::Value;
use std::path::{Path, PathBuf};

mod common;
use common::{harness, run_ok};

const DUMP: &str = "python:harness/tests/policies/dump_depth.py:DumpDepth";

/// What the dump policy wrote at step 0.
struct Dump {
    cameras: Vec<String>,
    h: usize,
    w: usize,
    depth: Vec<f32>,
    rgb: Vec<u8>,
    pcd: Vec<f32>,
    meta: Value,
    dir: PathBuf,
}

impl Dump {
    fn read(dir: &Path) -> Dump {
        let meta: Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("meta.json")).unwrap()).unwrap();
        let shape: Vec<usize> = meta["shape"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_u64().unwrap() as usize)
            .collect();
        let f32s = |name: &str| {
            std::fs::read(dir.join(name))
                .unwrap()
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
                .collect::<Vec<f32>>()
        };
        Dump {
            cameras: meta["cameras"]
                .as_array()
                .unwrap()
                .iter()
                .map(|c| c.as_str().unwrap().to_string())
                .collect(),
            h: shape[1],
            w: shape[2],
            depth: f32s("depth.f32"),
            rgb: std::fs::read(dir.join("rgb.u8")).unwrap(),
            pcd: f32s("pcd.f32"),
            meta,
            dir: dir.to_path_buf(),
        }
    }
    fn mask(&self, name: &str) -> Option<Vec<u8>> {
        std::fs::read(self.dir.join(format!("mask_{name}.u8"))).ok()
    }
    /// Camera `v` as a `CameraObservation` (depth, RGB, intrinsics, extrinsics as received).
    fn camera(&self, v: usize) -> CameraObservation {
        let n = self.h * self.w;
        let at = |key: &str, i: usize, j: usize| self.meta[key][v][i][j].as_f64().unwrap();
        CameraObservation {
            name: self.cameras[v].clone(),
            width: self.w,
            height: self.h,
            rgb: self.rgb[3 * n * v..3 * n * (v + 1)].to_vec(),
            depth: self.depth[n * v..n * (v + 1)].to_vec(),
            intrinsics: std::array::from_fn(|i| std::array::from_fn(|j| at("intrinsics", i, j))),
            extrinsics: std::array::from_fn(|i| std::array::from_fn(|j| at("extrinsics", i, j))),
            ..Default::default()
        }
    }
}

/// Checks that each camera of `got` is `method`'s repair of `raw`'s (depth and point cloud) and that only
/// removed pixels changed; returns the pixels filled.
fn assert_received_repair(raw: &Dump, got_dump: &Dump, method: &Repair) -> usize {
    let n = raw.h * raw.w;
    let mut filled_total = 0;
    for v in 0..raw.cameras.len() {
        let mut expect = raw.camera(v);
        let corrupted = expect.depth.clone();
        assert!(
            corrupted.iter().filter(|&&z| z == 0.0).count() > n / 50,
            "{}: the paper corruption removed almost nothing",
            raw.cameras[v]
        );
        repair_camera(&mut expect, method);
        let got = &got_dump.depth[n * v..n * (v + 1)];
        for (i, (&g, &e)) in got.iter().zip(&expect.depth).enumerate() {
            assert!(
                (g - e).abs() <= 1e-6,
                "{} pixel {i}: received {g} m, the policy crate's {} gives {e} m",
                raw.cameras[v],
                method.name()
            );
            for c in 0..3 {
                let (g, e) = (got_dump.pcd[3 * (n * v + i) + c], expect.point_cloud[i][c]);
                assert!(
                    (g.is_nan() && e.is_nan()) || (g - e).abs() <= 1e-5,
                    "{} pixel {i}: point {g} vs back-projected repair {e}",
                    raw.cameras[v]
                );
            }
        }
        let differs = (0..n).filter(|&i| got[i] != corrupted[i]).count();
        assert!(
            differs > 0 && (0..n).all(|i| corrupted[i] == 0.0 || got[i] == corrupted[i]),
            "{}: the repair must change the holes only ({differs} pixels changed)",
            raw.cameras[v]
        );
        filled_total += differs;
    }
    filled_total
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn first_record(dir: &Path) -> Value {
    serde_json::from_str(
        std::fs::read_to_string(dir.join("episodes.jsonl"))
            .unwrap()
            .lines()
            .next()
            .unwrap(),
    )
    .unwrap()
}

#[test]
fn an_external_policy_receives_the_policy_crates_repair_of_the_corrupted_view() {
    let tmp = tempfile::tempdir().unwrap();
    let (raw_dump, fixed_dump) = (tmp.path().join("dump-none"), tmp.path().join("dump-nearest"));
    let (raw_run, fixed_run) = (tmp.path().join("run-none"), tmp.path().join("run-nearest"));
    let (learned_dump, learned_run) = (tmp.path().join("dump-learned"), tmp.path().join("run-learned"));
    // The same run (seed, task, episode, step 0, spec) three times: step 0 comes before any action, so the
    // runs corrupt the same rendered views with the same seeds; one hands them over as corrupted, two
    // repaired (the classical nearest fill, and the committed learned model).
    for (repair, dump, out) in [
        ("none", &raw_dump, &raw_run),
        ("nearest", &fixed_dump, &fixed_run),
        ("learned", &learned_dump, &learned_run),
    ] {
        let arg = format!("out={}", dump.display());
        run_ok(&[
            "run",
            "--task",
            "lift_ball",
            "--episodes",
            "1",
            "--seed",
            "4242",
            "--workers",
            "1",
            "--policy",
            DUMP,
            "--policy-arg",
            &arg,
            "--depth-corruption",
            "paper",
            "--depth-repair",
            repair,
            "--no-progress",
            "--out",
            out.to_str().unwrap(),
        ]);
    }
    let (raw, fixed) = (Dump::read(&raw_dump), Dump::read(&fixed_dump));
    assert_eq!(raw.cameras, ["front", "wrist_left", "wrist_right"]);
    let n = raw.h * raw.w;
    assert_eq!(raw.depth.len(), 3 * n);
    let filled_total = assert_received_repair(&raw, &fixed, &Repair::Nearest);
    let learned = policy::repair::parse("learned").unwrap();
    let learned_filled = assert_received_repair(&raw, &Dump::read(&learned_dump), &learned);
    assert!(
        learned_filled > filled_total / 2,
        "{learned_filled} of {filled_total}"
    );
    assert_eq!(json(&learned_run.join("config.json"))["depth_repair"], "learned");
    // The corruption's masks reach the policy unchanged, and the repaired mask names the filled pixels.
    for name in ["hole", "block"] {
        assert_eq!(raw.mask(name).unwrap(), fixed.mask(name).unwrap(), "mask_{name}");
    }
    assert!(raw.mask("repaired").is_none());
    let repaired = fixed.mask("repaired").expect("mask_repaired");
    let expect: Vec<u8> = (0..3 * n)
        .map(|i| (raw.depth[i] == 0.0 && fixed.depth[i] > 0.0) as u8)
        .collect();
    assert_eq!(repaired, expect);
    assert_eq!(repaired.iter().filter(|&&m| m == 1).count(), filled_total);

    // The repair is in the configuration (absent when none, so older directories read as before), in the
    // label, and the records carry the depth error of what the policy saw.
    assert!(json(&raw_run.join("config.json")).get("depth_repair").is_none());
    assert_eq!(json(&fixed_run.join("config.json"))["depth_repair"], "nearest");
    let s = json(&fixed_run.join("summary.json"));
    assert_eq!(
        s["label"],
        format!("{DUMP}, RGB-D repaired depth (nearest) of corrupted depth (paper)")
    );
    assert_eq!(
        json(&raw_run.join("summary.json"))["label"],
        format!("{DUMP}, RGB-D corrupted depth (paper)")
    );
    let (e_raw, e_fixed) = (
        first_record(&raw_run)["depth_error"].clone(),
        first_record(&fixed_run)["depth_error"].clone(),
    );
    assert_eq!(e_raw["views"], 3);
    assert_eq!(e_raw["miss"]["pixels"], e_fixed["miss"]["pixels"]);
    assert!(
        e_raw["miss"]["pixels"].as_u64().unwrap() > 0 && e_raw["obs"]["sum_abs_m"].as_f64().unwrap() == 0.0,
        "{e_raw}"
    );
    let mae = |e: &Value| e["miss"]["sum_abs_m"].as_f64().unwrap() / e["miss"]["pixels"].as_f64().unwrap();
    assert!(
        mae(&e_fixed) < 0.5 * mae(&e_raw),
        "nearest should cut the missing pixels' error: {e_fixed} vs {e_raw}"
    );
    assert_eq!(s["depth_error"]["views"], 3);
}

#[test]
fn depth_repair_is_part_of_a_runs_identity_and_bad_names_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    let arg = format!("out={}", tmp.path().join("dump").display());
    let args = |repair: &'static str| -> Vec<String> {
        [
            "run",
            "--task",
            "lift_ball",
            "--episodes",
            "1",
            "--policy",
            DUMP,
            "--policy-arg",
            &arg,
            "--depth-corruption",
            "holes:0.2",
            "--depth-repair",
            repair,
            "--no-progress",
            "--out",
            dir.to_str().unwrap(),
        ]
        .iter()
        .map(|s| s.to_string())
        .collect()
    };
    let call = |repair| harness(&args(repair).iter().map(|s| s.as_str()).collect::<Vec<_>>());
    assert!(call("rgb").status.success());
    // Resuming with the same repair resumes; another repair is refused like any other configuration change.
    let again = call("rgb");
    assert!(
        again.status.success() && String::from_utf8_lossy(&again.stdout).contains("1 resumed"),
        "{}",
        String::from_utf8_lossy(&again.stdout)
    );
    let other = call("nearest");
    let err = String::from_utf8_lossy(&other.stderr);
    assert!(
        !other.status.success() && err.contains("different configuration") && err.contains("depth_repair"),
        "{err}"
    );
    // An unknown name, and a weights file that is missing or not one, are refused before any episode runs
    // and before the directory is made, naming the method or the file.
    let bad_dir = tmp.path().join("bad");
    let junk = tmp.path().join("junk.safetensors");
    std::fs::write(&junk, b"\x10\x00\x00\x00\x00\x00\x00\x00{not json at all}").unwrap();
    let missing = tmp.path().join("missing.safetensors");
    let refused: [(String, Vec<String>); 3] = [
        (
            "bilateral".into(),
            vec![
                "unknown depth-repair method `bilateral`".into(),
                "valid: none, nearest, ipbasic, rgb".into(),
            ],
        ),
        (
            format!("learned:{}", junk.display()),
            vec![
                junk.display().to_string(),
                "is not a valid safetensors file".into(),
            ],
        ),
        (
            format!("learned:{}", missing.display()),
            vec![
                missing.display().to_string(),
                "cannot read the weights file".into(),
            ],
        ),
    ];
    for (repair, says) in &refused {
        let o = harness(&[
            "run",
            "--task",
            "lift_ball",
            "--episodes",
            "1",
            "--policy",
            DUMP,
            "--depth-corruption",
            "paper",
            "--depth-repair",
            repair,
            "--no-progress",
            "--out",
            bad_dir.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success() && says.iter().all(|s| err.contains(s.as_str())),
            "{err}"
        );
        assert!(!bad_dir.exists());
    }
    // A repair of clean depth is allowed, with a note of what it fills.
    let clean = tmp.path().join("clean");
    let o = harness(&[
        "run",
        "--task",
        "lift_ball",
        "--episodes",
        "1",
        "--policy",
        DUMP,
        "--policy-arg",
        &arg,
        "--depth-repair",
        "nearest",
        "--no-progress",
        "--out",
        clean.to_str().unwrap(),
    ]);
    assert!(
        o.status.success()
            && String::from_utf8_lossy(&o.stderr).contains("without --depth-corruption fills only"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}
