//! `run --worker-mode processes`, end to end with real processes and MuJoCo: the records of a run on worker
//! processes equal those of the same run on worker threads (every field but the wall and stage times: outcomes,
//! keypose logs with every float, depth errors), a resumed run mixes both, and recording on processes is
//! refused up front.

use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

fn harness(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_harness")).current_dir(root()).args(args).output().unwrap()
}

fn run_ok(args: &[&str]) {
    let o = harness(args);
    assert!(o.status.success(), "{args:?}:\n{}", String::from_utf8_lossy(&o.stderr));
}

/// Each episode's record without what depends on the machine's speed.
fn records(dir: &Path) -> BTreeMap<u64, Value> {
    std::fs::read_to_string(dir.join("episodes.jsonl"))
        .unwrap()
        .lines()
        .map(|l| {
            let mut v: Value = serde_json::from_str(l).unwrap();
            let o = v.as_object_mut().unwrap();
            o.remove("wall_s");
            o.remove("timings");
            (o["episode"].as_u64().unwrap(), v)
        })
        .collect()
}

#[test]
fn worker_processes_give_the_records_of_worker_threads() {
    let tmp = tempfile::tempdir().unwrap();
    let (threads, processes, mixed) = (tmp.path().join("threads"), tmp.path().join("processes"), tmp.path().join("mixed"));
    // The camera policy with corrupted and repaired depth: renders, segmentation, corruption seeds and
    // the repair all cross the process boundary.
    let common =
        ["run", "--task", "lift_ball", "--policy", "perception", "--seed", "4711", "--workers", "2", "--depth-corruption", "paper", "--depth-repair", "nearest", "--no-progress"];
    let with = |mode: &str, episodes: &str, out: &Path| {
        let mut a: Vec<&str> = common.to_vec();
        a.extend(["--episodes", episodes, "--worker-mode", mode, "--out"]);
        let out = out.to_str().unwrap().to_string();
        let mut a: Vec<String> = a.into_iter().map(String::from).collect();
        a.push(out);
        run_ok(&a.iter().map(String::as_str).collect::<Vec<_>>());
    };
    with("threads", "4", &threads);
    with("processes", "4", &processes);
    let (t, p) = (records(&threads), records(&processes));
    assert_eq!(t.len(), 4);
    assert!(!t[&0]["keypose_log"].as_array().unwrap().is_empty(), "the records carry their keypose logs");
    assert_eq!(t, p, "worker processes changed a record");
    // A run begun on threads and extended on processes is the same run.
    with("threads", "2", &mixed);
    with("processes", "4", &mixed);
    assert_eq!(records(&mixed), t);
}

#[test]
fn recording_on_worker_processes_is_refused_before_anything_is_written() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let rec = tmp.path().join("rec");
    let o = harness(&[
        "run",
        "--task",
        "lift_ball",
        "--policy",
        "perception",
        "--episodes",
        "1",
        "--workers",
        "2",
        "--worker-mode",
        "processes",
        "--record",
        rec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--worker-mode threads"), "{err}");
    assert!(!out.join("episodes.jsonl").exists());
}

#[test]
fn a_garbage_action_on_a_worker_process_fails_its_episode_not_the_run() {
    // A policy returning NaN fails its episode (odd episodes) with the reason, on processes as on threads.
    let tmp = tempfile::tempdir().unwrap();
    let (threads, processes) = (tmp.path().join("threads"), tmp.path().join("processes"));
    for (mode, out) in [("threads", &threads), ("processes", &processes)] {
        run_ok(&[
            "run",
            "--task",
            "lift_ball",
            "--policy",
            "python:harness/tests/policies/misbehaving.py:Misbehaving",
            "--policy-arg",
            "mode=nan",
            "--episodes",
            "2",
            "--workers",
            "2",
            "--worker-mode",
            mode,
            "--no-progress",
            "--out",
            out.to_str().unwrap(),
        ]);
    }
    let (t, p) = (records(&threads), records(&processes));
    assert_eq!(t.len(), 2);
    assert_eq!(t, p);
    assert_eq!(p[&1]["success"], Value::Bool(false));
    assert!(p[&1]["failure_reason"].as_str().is_some_and(|r| !r.is_empty()));
}

#[test]
fn a_record_with_a_nan_in_its_keypose_log_crosses_the_pipe() {
    // An arm the executor refused has a NaN position error, which JSON writes as null: the parent parses
    // the child's line (as `WorkerProcess::run_episode` does) although a null is no f64.
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    run_ok(&["run", "--task", "lift_ball", "--policy", "oracle", "--episodes", "1", "--workers", "1", "--no-progress", "--out", out.to_str().unwrap()]);
    let line = std::fs::read_to_string(out.join("episodes.jsonl")).unwrap();
    let mut v: Value = serde_json::from_str(line.lines().next().unwrap()).unwrap();
    v["keypose_log"][0]["pos_err"][1] = Value::Null;
    let line = serde_json::to_string(&v).unwrap();
    let r: harness::records::EpisodeRecord = serde_json::from_str(&line).unwrap();
    assert_eq!(r.episode, 0);
}
