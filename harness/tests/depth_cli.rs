//! `--depth-corruption` and `depth-eval` through the binary: bad specs are refused before anything runs, the
//! run records the spec, and the depth-eval table has the paper's structure.

use serde_json::Value;
use std::process::{Command, Output};

fn harness(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_harness"))
        .args(args)
        .output()
        .expect("harness runs")
}

#[test]
fn bad_specs_are_refused_before_any_episode_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("never");
    let o = out.to_str().unwrap();
    for (spec, message) in [
        ("blur:3", "unknown model or preset `blur` in token `blur:3`"),
        ("holes:1.5", "token `holes:1.5`: hole rate 1.5 is outside [0, 1]"),
        ("paper,holes:-0.2", "hole rate -0.2 is outside [0, 1]"),
        (
            "blocks:2x(100-300px)",
            "a block of up to 300 px does not fit a 256×256 image",
        ),
        ("material:reflective=2", "reflective rate 2 is outside [0, 1]"),
        ("axial:d999", "unknown sensor `d999`"),
        (
            "wrist=d405",
            "camera pattern `wrist` in `wrist=d405` matches no camera",
        ),
    ] {
        for cmd in [
            vec![
                "run",
                "--task",
                "lift_ball",
                "--episodes",
                "1",
                "--no-progress",
                "--out",
                o,
            ],
            vec!["depth-eval", "--task", "lift_ball", "--episodes", "1", "--out", o],
        ] {
            let mut args = cmd.clone();
            args.extend(["--depth-corruption", spec]);
            let r = harness(&args);
            let err = String::from_utf8_lossy(&r.stderr);
            assert_eq!(r.status.code(), Some(2), "{args:?} should fail");
            assert!(
                err.contains(message) && err.contains(&format!("bad --depth-corruption `{spec}`")),
                "{args:?}: {err}"
            );
            assert!(!out.exists(), "{args:?} touched the output directory");
        }
    }
    let r = harness(&[
        "depth-eval",
        "--task",
        "lift_ball",
        "--repair",
        "none,bilateral",
        "--out",
        o,
    ]);
    assert!(
        !r.status.success()
            && String::from_utf8_lossy(&r.stderr).contains("unknown depth-repair method `bilateral`")
    );
    assert!(!out.exists());
}

#[test]
fn a_run_records_its_depth_corruption() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    let r = harness(&[
        "run",
        "--task",
        "lift_ball",
        "--episodes",
        "1",
        "--no-progress",
        "--depth-corruption",
        "realsense",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    // The oracle sees no cameras: said, and recorded all the same.
    assert!(String::from_utf8_lossy(&r.stderr).contains("sees no cameras"));
    let s: Value = serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["config"]["depth_corruption"], "realsense");
    let expanded = s["config"]["depth_corruption_expanded"].as_str().unwrap();
    assert!(
        expanded.starts_with("wrist_*=range:0.07-1,") && expanded.contains(";range:0.11-3,"),
        "{expanded}"
    );
    // A clean run defaults to "none", and the two configurations do not mix in one directory.
    let r = harness(&[
        "run",
        "--task",
        "lift_ball",
        "--episodes",
        "1",
        "--no-progress",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(!r.status.success() && String::from_utf8_lossy(&r.stderr).contains("depth_corruption"));
}

#[test]
fn depth_eval_prints_the_table_with_the_papers_structure() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("eval");
    let r = harness(&[
        "depth-eval",
        "--task",
        "lift_ball",
        "--episodes",
        "2",
        "--depth-corruption",
        "paper",
        "--repair",
        "none,nearest,ipbasic,rgb",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let md = String::from_utf8_lossy(&r.stdout);
    assert!(
        md.contains("| Method | Camera | MAE all (m) | MAE miss (m) | MAE obs (m) |"),
        "{md}"
    );
    assert!(
        md.contains("| Sensor only (MV-Actor, cited) | - | 0.150 | 1.146 | 0.010 |"),
        "{md}"
    );
    for f in [
        "depth_eval.md",
        "depth_eval.tex",
        "depth_eval.csv",
        "depth_eval.json",
    ] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    let tex = std::fs::read_to_string(dir.join("depth_eval.tex")).unwrap();
    assert!(
        tex.contains("\\toprule")
            && tex.contains("Sensor only (MV-Actor, cited) & -- & 0.150 & 1.146 & 0.010")
    );
    let csv = std::fs::read_to_string(dir.join("depth_eval.csv")).unwrap();
    assert!(csv.lines().any(|l| l.starts_with("rgb,pooled,miss,")));
    let rep: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("depth_eval.json")).unwrap()).unwrap();
    assert_eq!(rep["expert_successes"], 2);
    let methods: Vec<&str> = rep["methods"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m.as_str().unwrap())
        .collect();
    let pooled = |m: &str, region: usize| {
        let mi = methods.iter().position(|x| *x == m).unwrap();
        let mut sum = 0.0;
        let mut n = 0.0;
        for cam in rep["stats"][mi].as_array().unwrap() {
            let r = &cam["regions"][region];
            sum += r["sum_abs"].as_f64().unwrap();
            n += r["pixels"].as_f64().unwrap();
        }
        sum / n
    };
    let truth = rep["truth"].as_array().unwrap();
    let mean_depth = truth
        .iter()
        .map(|t| t["depth_sum"].as_f64().unwrap())
        .sum::<f64>()
        / truth
            .iter()
            .map(|t| t["surface_pixels"].as_f64().unwrap())
            .sum::<f64>();
    // The 'none' row has the structure of the paper's 'sensor only' row: the miss error is the depth that is
    // missing (the mean scene depth, blocks being placed at random), the observed pixels are exact.
    let (none_miss, none_obs) = (pooled("none", 1), pooled("none", 2));
    assert!(
        (none_miss / mean_depth - 1.0).abs() < 0.15,
        "none miss {none_miss} vs mean depth {mean_depth}"
    );
    assert_eq!(none_obs, 0.0);
    for m in &methods {
        assert_eq!(pooled(m, 2), 0.0, "{m} changed observed pixels");
        assert!(pooled(m, 1) <= none_miss);
    }
    assert!(
        pooled("rgb", 1) < pooled("nearest", 1),
        "rgb {} vs nearest {}",
        pooled("rgb", 1),
        pooled("nearest", 1)
    );
}

/// Per-episode outcome and keypose log (positions reached, errors), sorted by episode.
fn logs(dir: &std::path::Path) -> Vec<(u64, bool, String)> {
    let mut v: Vec<(u64, bool, String)> = std::fs::read_to_string(dir.join("episodes.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str::<Value>(l).unwrap())
        .map(|r| {
            (
                r["episode"].as_u64().unwrap(),
                r["success"].as_bool().unwrap(),
                r["keypose_log"].to_string(),
            )
        })
        .collect();
    v.sort_by_key(|o| o.0);
    v
}

#[test]
fn a_camera_policy_sees_the_same_corruption_whatever_the_worker_count() {
    // The repository's camera-only example policy (it fits a sphere to the ball's points), run from the
    // repository root where its path is relative.
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf();
    let tmp = tempfile::tempdir().unwrap();
    let run = |name: &str, corruption: &str, workers: &str| {
        let dir = tmp.path().join(name);
        let args = [
            "run",
            "--task",
            "lift_ball",
            "--episodes",
            "4",
            "--workers",
            workers,
            "--no-progress",
            "--policy",
            "python:policy/examples/lift_ball_pointcloud.py:PointCloudLiftBall",
            "--depth-corruption",
            corruption,
            "--out",
            dir.to_str().unwrap(),
        ];
        let o = Command::new(env!("CARGO_BIN_EXE_harness"))
            .current_dir(&root)
            .args(args)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        logs(&dir)
    };
    let one = run("w1", "realsense", "1");
    assert_eq!(one.len(), 4);
    assert_eq!(
        one,
        run("w2", "realsense", "2"),
        "--workers 1 and 2 saw different corrupted views"
    );
    // The corruption reaches the policy: its keyposes move.
    let clean = run("clean", "none", "2");
    assert!(one.iter().zip(&clean).all(|(a, b)| a.2 != b.2));
}
