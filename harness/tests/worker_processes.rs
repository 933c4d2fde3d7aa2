//! `run --worker-mode processes`, end to end with real processes and MuJoCo: the records of a run on worker
//! processes equal those of the same run on worker threads (every field but the wall and stage times:
//! outcomes,
//! keypose logs with every float, depth errors), a resumed run mixes both, and recording on processes is
//! refused up front.

use serde_json::Value;
use std::collections::BTreeMap;
use std::path::Path;

mod common;
use common::{harness, run_ok};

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
    let (threads, processes, mixed) = (
        tmp.path().join("threads"),
        tmp.path().join("processes"),
        tmp.path().join("mixed"),
    );
    // The camera policy with corrupted and repaired depth: renders, segmentation, corruption seeds and
    // the repair all cross the process boundary.
    let common = [
        "run",
        "--task",
        "lift_ball",
        "--policy",
        "perception",
        "--seed",
        "4711",
        "--workers",
        "2",
        "--depth-corruption",
        "paper",
        "--depth-repair",
        "nearest",
        "--no-progress",
    ];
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
    assert!(
        !t[&0]["keypose_log"].as_array().unwrap().is_empty(),
        "the records carry their keypose logs"
    );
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
    // An arm the executor refuses has a NaN position error, which JSON writes as null, and a null does not
    // parse as an f64: the child sends the record as the line the run directory gets, and the parent keeps
    // it.
    // The policy keeps the left arm where it is and sends the right one far outside the workspace.
    let tmp = tempfile::tempdir().unwrap();
    let policy = tmp.path().join("off_workspace.py");
    std::fs::write(
        &policy,
        "import numpy as np\n\
         class OffWorkspace:\n    \
             def reset(self, task, instruction):\n        pass\n    \
             def act(self, obs):\n        \
                 a = np.array(obs['proprio'][-1], dtype=float)\n        \
                 a[1, :3] = [5.0, 5.0, 5.0]\n        \
                 return a\n",
    )
    .unwrap();
    let out = tmp.path().join("run");
    let spec = format!("python:{}:OffWorkspace", policy.display());
    run_ok(&[
        "run",
        "--task",
        "lift_ball",
        "--policy",
        &spec,
        "--episodes",
        "2",
        "--max-keyposes",
        "2",
        "--workers",
        "2",
        "--worker-mode",
        "processes",
        "--no-progress",
        "--out",
        out.to_str().unwrap(),
    ]);
    let r = records(&out);
    assert_eq!(r.len(), 2, "both episodes' records were written");
    for rec in r.values() {
        assert_eq!(rec["success"], Value::Bool(false));
        let log = rec["keypose_log"].as_array().unwrap();
        assert_eq!(log.len(), 2);
        for k in log {
            assert!(k["rejected"][1].is_string(), "the right arm was refused: {k}");
            assert!(
                k["pos_err"][1].is_null(),
                "its position error is NaN, written as null: {k}"
            );
        }
    }
}
