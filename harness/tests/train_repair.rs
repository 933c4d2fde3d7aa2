//! `harness train-repair` end to end: on views `harness repair-data` wrote (lift_ball, 64 px), a small
//! network trains for a few steps and writes its weights and log; a run repairs its corrupted depth with
//! them (`--depth-repair learned:PATH`); bad input is refused naming the fix.

mod common;

use common::{harness, run_ok};
use serde_json::Value;

#[test]
fn trained_weights_repair_a_run_and_bad_input_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let (data, out) = (tmp.path().join("data"), tmp.path().join("w.safetensors"));
    let data_s = data.to_str().unwrap();
    run_ok(&[
        "repair-data",
        "--task",
        "lift_ball",
        "--episodes",
        "3",
        "--val-every",
        "3",
        "--image-size",
        "64",
        "--cameras",
        "front",
        "--seed",
        "32",
        "--no-progress",
        "--out",
        data_s,
    ]);
    let train = |extra: &[&str]| {
        let mut a = vec![
            "train-repair",
            "--data",
            data_s,
            "--out",
            out.to_str().unwrap(),
            "--epochs",
            "2",
            "--steps-per-epoch",
            "3",
            "--batch",
            "2",
            "--crop",
            "64",
            "--widths",
            "8,8,8,16,16",
            "--warmup-steps",
            "1",
            "--no-progress",
        ];
        a.extend_from_slice(extra);
        harness(&a)
    };
    let o = train(&["--corruptions", "paper:1,paper:4"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.matches("epoch ").count(), 2, "{err}");
    let log: Value =
        serde_json::from_str(&std::fs::read_to_string(out.with_extension("json")).unwrap()).unwrap();
    assert_eq!(log["epochs"].as_array().unwrap().len(), 2);
    assert_eq!(
        log["config"]["corruptions"],
        serde_json::json!(["paper:1", "paper:4"])
    );
    assert!(log["metadata"]["data_command"]
        .as_str()
        .unwrap()
        .contains("repair-data"));
    assert!(
        !tmp.path().join("w.safetensors.train").exists(),
        "the working directory outlived the training"
    );

    // The weights repair a run's corrupted depth, and the run's configuration names them.
    let run_dir = tmp.path().join("run");
    let repair = format!("learned:{}", out.display());
    run_ok(&[
        "run",
        "--task",
        "lift_ball",
        "--episodes",
        "1",
        "--image-size",
        "64",
        "--policy",
        "oracle",
        "--depth-corruption",
        "paper",
        "--depth-repair",
        &repair,
        "--no-progress",
        "--out",
        run_dir.to_str().unwrap(),
    ]);
    let config: Value =
        serde_json::from_str(&std::fs::read_to_string(run_dir.join("config.json")).unwrap()).unwrap();
    assert_eq!(config["depth_repair"], repair.as_str());
    let digest = config["depth_repair_weights"].as_str().unwrap().to_string();
    assert!(digest.starts_with("fnv1a64:"), "{digest}");

    // Other weights at the same path (another seed's) do not resume that directory: it is pinned to the
    // model it ran, by digest.
    let o = train(&["--corruptions", "paper:1,paper:4", "--seed", "33"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let again = harness(&[
        "run",
        "--task",
        "lift_ball",
        "--episodes",
        "2",
        "--image-size",
        "64",
        "--policy",
        "oracle",
        "--depth-corruption",
        "paper",
        "--depth-repair",
        &repair,
        "--no-progress",
        "--out",
        run_dir.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&again.stderr);
    assert!(
        !again.status.success() && err.contains("depth_repair_weights") && err.contains(&digest),
        "{err}"
    );
    let kept = std::fs::read_to_string(run_dir.join("episodes.jsonl")).unwrap();
    assert_eq!(kept.lines().count(), 1, "the refused run touched the records");

    // Bad input: a corruption the data lacks, a directory repair-data did not write.
    let o = train(&["--corruptions", "paper:3"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("no corruption `paper:3`") && err.contains("paper:0.5"),
        "{err}"
    );
    let o = harness(&[
        "train-repair",
        "--data",
        tmp.path().to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("has no meta.json"), "{err}");
}
