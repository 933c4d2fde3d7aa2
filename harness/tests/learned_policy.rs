//! The learned keypose policy end to end on a real export (`collect --format 3dfa`, lift_ball, 2 demos at
//! 64 px): `train-policy` lowers the loss and writes its weights and log; a 1-step-trained model runs
//! episodes on worker processes and offline-eval scores it; a stopped training resumes to the weights of an
//! uninterrupted one; a file of another network, a corrupt file, a missing one and the absent committed
//! model are refused before any episode, naming the file.

mod common;

use common::{harness, root, run_ok};
use serde_json::Value;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// The export the tests train on, collected once per test process.
fn export() -> PathBuf {
    static DIR: std::sync::OnceLock<(tempfile::TempDir, PathBuf)> = std::sync::OnceLock::new();
    DIR.get_or_init(|| {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("lb");
        run_ok(&[
            "collect",
            "--task",
            "lift_ball",
            "--episodes",
            "2",
            "--format",
            "3dfa",
            "--image-size",
            "64",
            "--seed",
            "2541",
            "--no-progress",
            "--out",
            dir.to_str().unwrap(),
        ]);
        (tmp, dir)
    })
    .1
    .clone()
}

/// `train-policy` of a small network on the export (demo 1 validates), with `extra` options.
fn train_args(out: &Path, extra: &[&str]) -> Vec<String> {
    let mut a: Vec<String> = [
        "train-policy",
        "--dataset",
        export().to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--val-every",
        "2",
        "--points",
        "256",
        "--width",
        "32",
        "--blocks",
        "1",
        "--batch",
        "4",
        "--warmup-steps",
        "2",
        "--seed",
        "2541",
        "--no-progress",
    ]
    .map(String::from)
    .to_vec();
    a.extend(extra.iter().map(|s| s.to_string()));
    a
}

fn train(out: &Path, extra: &[&str]) -> std::process::Output {
    let a = train_args(out, extra);
    harness(&a.iter().map(String::as_str).collect::<Vec<_>>())
}

fn log_of(out: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(out.with_extension("json")).unwrap()).unwrap()
}

fn tensors(path: &Path) -> std::collections::BTreeMap<String, (Vec<usize>, Vec<f32>)> {
    keypose_net::TensorFile::read(path).unwrap().tensors
}

#[test]
fn training_on_a_real_export_lowers_the_loss_and_writes_its_provenance() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("m.safetensors");
    let o = train(
        &out,
        &["--epochs", "4", "--steps-per-epoch", "10", "--lr", "3e-3"],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert_eq!(err.matches("epoch ").count(), 4, "{err}");
    let log = log_of(&out);
    let epochs = log["epochs"].as_array().unwrap();
    let (first, last) = (&epochs[0], &epochs[3]);
    let f = |e: &Value, k: &str| e[k].as_f64().unwrap();
    assert!(
        f(last, "train_loss") < 0.8 * f(first, "train_loss") && f(last, "val_loss") < f(first, "val_loss"),
        "losses: {epochs:?}"
    );
    // 4 rows per lift_ball demo: one demo trains, one validates.
    assert_eq!(log["samples"], serde_json::json!({"train": 4, "val": 4}));
    assert!(log["targets"].as_str().unwrap().starts_with("action_commanded"));
    assert!(log["collect"]["command"]
        .as_str()
        .unwrap()
        .contains("collect --task lift_ball"));
    assert!(log["command"].as_str().unwrap().contains("train-policy"));
    assert_eq!(
        log["config"]["arch"]["vocabulary"],
        serde_json::json!(["ball", "lift", "the"])
    );
    assert_eq!(log["config"]["arch"]["input"]["points"], 256);
    let file = keypose_net::TensorFile::read(&out).unwrap();
    assert_eq!(file.metadata["format"], "harness-keypose-net/1");
    assert!(!tmp.path().join("m.safetensors.train").exists());
    // The same options and seed: the same weights.
    let again = tmp.path().join("again.safetensors");
    let o = train(
        &again,
        &["--epochs", "4", "--steps-per-epoch", "10", "--lr", "3e-3"],
    );
    assert!(o.status.success());
    assert_eq!(
        tensors(&out),
        tensors(&again),
        "the same training gave other weights"
    );
}

#[test]
fn a_one_step_model_runs_on_worker_processes_and_offline_eval_scores_it() {
    let tmp = tempfile::tempdir().unwrap();
    let model = tmp.path().join("one.safetensors");
    let o = train(&model, &["--epochs", "1", "--steps-per-epoch", "1"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let policy = format!("learned:{}", model.display());
    let run = tmp.path().join("run");
    run_ok(&[
        "run",
        "--task",
        "lift_ball",
        "--episodes",
        "2",
        "--workers",
        "2",
        "--worker-mode",
        "processes",
        "--image-size",
        "64",
        "--seed",
        "2542",
        "--policy",
        &policy,
        "--no-progress",
        "--out",
        run.to_str().unwrap(),
    ]);
    let records: Vec<Value> = std::fs::read_to_string(run.join("episodes.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(records.len(), 2);
    for r in &records {
        // The policy acted: its first keypose was executed or refused by the executor, not by the policy.
        assert!(!r["keypose_log"].as_array().unwrap().is_empty(), "{r}");
        let reason = r["failure_reason"].as_str().unwrap_or("");
        assert!(!reason.contains("policy error"), "{reason}");
    }
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    assert!(summary.to_string().contains("harness-keypose-net/1"), "{summary}");
    let config: Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("config.json")).unwrap()).unwrap();
    let digest = config["policy_weights"].as_str().unwrap().to_string();
    assert!(digest.starts_with("fnv1a64:"), "{config}");

    let report = tmp.path().join("offline.json");
    run_ok(&[
        "offline-eval",
        "--dataset",
        export().to_str().unwrap(),
        "--policy",
        &policy,
        "--against",
        "commanded",
        "--out",
        report.to_str().unwrap(),
    ]);
    let rep: Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(rep["pooled"]["rows"], 8, "{rep}");
    assert_eq!(rep["pooled"]["failed"], 0, "{rep}");

    // Other weights at the same path (another learning rate's) do not resume the run directory: it is pinned to the
    // weights it ran, by digest, and its records stay as they were.
    let o = train(
        &model,
        &["--epochs", "1", "--steps-per-epoch", "1", "--lr", "3e-3"],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let again = harness(&[
        "run",
        "--task",
        "lift_ball",
        "--episodes",
        "3",
        "--image-size",
        "64",
        "--seed",
        "2542",
        "--policy",
        &policy,
        "--no-progress",
        "--out",
        run.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&again.stderr);
    assert!(
        !again.status.success() && err.contains("policy_weights") && err.contains(&digest),
        "{err}"
    );
    let kept = std::fs::read_to_string(run.join("episodes.jsonl")).unwrap();
    assert_eq!(kept.lines().count(), 2, "the refused run touched the records");
}

#[test]
fn a_stopped_training_resumes_to_the_weights_of_an_uninterrupted_one() {
    let tmp = tempfile::tempdir().unwrap();
    let (whole, stopped) = (
        tmp.path().join("whole.safetensors"),
        tmp.path().join("stopped.safetensors"),
    );
    let opts = ["--epochs", "3", "--steps-per-epoch", "150"];
    let o = train(&whole, &opts);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // SIGINT once the first epoch is logged: the training stops after the step in flight, with a
    // checkpoint, and exits 130.
    let mut child = Command::new(env!("CARGO_BIN_EXE_harness"))
        .current_dir(root())
        .args(train_args(&stopped, &opts))
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut seen = String::new();
    for line in BufReader::new(child.stderr.take().unwrap()).lines() {
        let line = line.unwrap();
        seen.push_str(&line);
        seen.push('\n');
        if line.starts_with("epoch   1") {
            unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
        }
    }
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "{seen}");
    assert!(seen.contains("training stopped at step"), "{seen}");
    assert!(
        !stopped.exists()
            && tmp
                .path()
                .join("stopped.safetensors.train/checkpoint.safetensors")
                .exists()
    );
    // Other options do not resume it.
    let o = train(
        &stopped,
        &["--epochs", "3", "--steps-per-epoch", "150", "--lr", "2e-3"],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("another training run"),
        "{err}"
    );
    let o = train(&stopped, &opts);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        o.status.success() && err.contains("resumed from the checkpoint at step"),
        "{err}"
    );
    assert_eq!(
        tensors(&whole),
        tensors(&stopped),
        "the resumed training's weights differ"
    );
}

#[test]
fn bad_models_are_refused_before_any_episode_naming_the_file() {
    let tmp = tempfile::tempdir().unwrap();
    let good = tmp.path().join("good.safetensors");
    let o = train(&good, &["--epochs", "1", "--steps-per-epoch", "1"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let bytes = std::fs::read(&good).unwrap();
    let corrupt = tmp.path().join("corrupt.safetensors");
    std::fs::write(&corrupt, &bytes[..bytes.len() / 2]).unwrap();
    // A file of another network: the committed depth-repair weights.
    let other = root().join("policy/repair-net/weights/default.safetensors");
    // Another architecture of this network: the file's `arch` claims other widths than its tensors have.
    let mut file = keypose_net::TensorFile::read(&good).unwrap();
    let mut arch: Value = serde_json::from_str(&file.metadata["arch"]).unwrap();
    arch["width"] = 48.into();
    file.metadata.insert("arch".into(), arch.to_string());
    let wider = tmp.path().join("wider.safetensors");
    file.write(&wider).unwrap();
    let missing = tmp.path().join("missing.safetensors");
    let cases = [
        (corrupt.clone(), "truncated"),
        (other.clone(), "not a keypose-policy weights file"),
        (wider.clone(), "has shape"),
        (missing.clone(), "cannot read"),
    ];
    for (path, why) in &cases {
        let policy = format!("learned:{}", path.display());
        let run = tmp
            .path()
            .join(format!("run-{}", path.file_stem().unwrap().to_str().unwrap()));
        let o = harness(&[
            "run",
            "--task",
            "lift_ball",
            "--episodes",
            "1",
            "--workers",
            "2",
            "--image-size",
            "64",
            "--policy",
            &policy,
            "--no-progress",
            "--out",
            run.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{policy} ran");
        assert!(
            err.contains(&path.display().to_string()) && err.contains(why),
            "{policy}: {err}"
        );
        assert!(!run.join("episodes.jsonl").exists(), "{policy}: an episode ran");
        let o = harness(&[
            "offline-eval",
            "--dataset",
            export().to_str().unwrap(),
            "--policy",
            &policy,
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success() && err.contains(&path.display().to_string()),
            "{policy}: {err}"
        );
    }
}

#[test]
fn the_committed_model_acts_on_a_real_observation_or_its_absence_says_how_to_train_one() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    let o = harness(&[
        "run",
        "--task",
        "lift_ball",
        "--episodes",
        "1",
        "--seed",
        "2543",
        "--policy",
        "learned",
        "--no-progress",
        "--out",
        run.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    if keypose_net::has_committed_model() {
        assert!(o.status.success(), "{err}");
        let record: Value = serde_json::from_str(
            std::fs::read_to_string(run.join("episodes.jsonl"))
                .unwrap()
                .lines()
                .next()
                .unwrap(),
        )
        .unwrap();
        // The committed model lifts the ball (it does in 100 of 100 episodes at its measurement seed:
        // docs/learned-policy.md), from the cameras alone: the record names the policy and its weights.
        assert_eq!(record["success"], true, "{record}");
        let config: Value =
            serde_json::from_str(&std::fs::read_to_string(run.join("config.json")).unwrap()).unwrap();
        assert_eq!(config["policy"], "learned");
        assert!(
            config["policy_weights"].as_str().is_some_and(|d| !d.is_empty()),
            "{config}"
        );
    } else {
        assert!(
            !o.status.success()
                && err.contains("no committed learned policy")
                && err.contains("train-policy"),
            "{err}"
        );
        assert!(!run.join("episodes.jsonl").exists());
    }
}
