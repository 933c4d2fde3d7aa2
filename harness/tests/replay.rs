//! `harness replay`, end to end with real MuJoCo: an episode re-executed from its record alone reproduces the
//! record (outcome, keyposes, per keypose tries, reached, rejected and position errors) for the oracle, for a
//! camera policy with corrupted and repaired depth, and for a Python policy whose file is gone; a record
//! edited
//! by hand is reported as parting at the edited keypose.

use serde_json::Value;
use std::path::Path;

mod common;
use common::{harness, run_ok};

fn stdout(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stdout).to_string()
}

fn records(dir: &Path) -> Vec<Value> {
    std::fs::read_to_string(dir.join("episodes.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

#[test]
fn an_oracle_run_replays_exactly_and_an_edited_action_is_named_where_it_parts() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    let r = run.to_str().unwrap();
    run_ok(&[
        "run",
        "--task",
        "push_box",
        "--episodes",
        "3",
        "--seed",
        "3131",
        "--workers",
        "1",
        "--no-progress",
        "--out",
        r,
    ]);
    let o = run_ok(&["replay", r, "--episode", "all", "--no-frames"]);
    let text = stdout(&o);
    assert!(text.contains("3/3 episodes reproduce their records"), "{text}");
    assert_eq!(text.matches(": reproduces the record").count(), 3, "{text}");

    // Move episode 1's left target at keypose 2 by 4 cm: from there on the arm goes elsewhere.
    let path = run.join("episodes.jsonl");
    let mut lines: Vec<Value> = records(&run);
    let ep1 = lines.iter_mut().find(|v| v["episode"] == 1).unwrap();
    assert!(
        ep1["keypose_log"].as_array().unwrap().len() > 3,
        "push_box's expert takes more than 3 keyposes"
    );
    let z = ep1["keypose_log"][2]["action"]["left"]["position"][2]
        .as_f64()
        .unwrap();
    ep1["keypose_log"][2]["action"]["left"]["position"][2] = (z + 0.04).into();
    std::fs::write(&path, lines.iter().map(|v| format!("{v}\n")).collect::<String>()).unwrap();
    let o = harness(&["replay", r, "--episode", "all", "--no-frames"]);
    assert!(!o.status.success(), "a diverging replay must fail the command");
    let text = stdout(&o);
    assert!(
        text.contains("push_box episode 1: diverges at keypose 2:"),
        "{text}"
    );
    assert!(
        text.contains("push_box episode 0: reproduces the record")
            && text.contains("push_box episode 2: reproduces the record"),
        "{text}"
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("1 of 3 replayed episodes part from their records"));
}

#[test]
fn a_python_policys_run_replays_after_its_file_is_deleted_with_rejected_keyposes_and_a_raised_error() {
    let tmp = tempfile::tempdir().unwrap();
    let policy = tmp.path().join("wander.py");
    // Hold-and-drift, with an out-of-workspace right target at step 1 (rejected), grippers closing at step
    // 2, and an exception at step 3 of odd episodes (the episode ends there with that reason).
    std::fs::write(
        &policy,
        r#"import numpy as np

class Wander:
    def reset(self, task, instruction):
        pass

    def act(self, obs):
        now = np.asarray(obs["proprio"][-1], dtype=np.float64)
        a = np.concatenate([now, np.ones((2, 1))], axis=1)
        ep, step = int(obs["episode"]), int(obs["step"])
        a[0, 2] -= 0.04 * step
        a[1, 0] += 0.03 * ((ep + step) % 3)
        if step == 1:
            a[1, 2] = 5.0
        if step >= 2:
            a[:, 7] = 0.0
        if step == 3 and ep % 2 == 1:
            raise ValueError("deliberate")
        return a
"#,
    )
    .unwrap();
    let run = tmp.path().join("run");
    let r = run.to_str().unwrap();
    let spec = format!("python:{}:Wander", policy.display());
    run_ok(&[
        "run",
        "--task",
        "lift_ball",
        "--policy",
        &spec,
        "--episodes",
        "4",
        "--seed",
        "3232",
        "--max-keyposes",
        "5",
        "--cameras",
        "front",
        "--image-size",
        "32",
        "--no-progress",
        "--out",
        r,
    ]);
    let recs = records(&run);
    assert!(
        recs.iter().any(|v| v["failure_reason"]
            .as_str()
            .is_some_and(|f| f.contains("deliberate"))),
        "odd episodes end with the raised error"
    );
    assert!(
        recs.iter()
            .any(|v| v["keypose_log"][1]["rejected"][1].is_string()),
        "the out-of-workspace target is rejected"
    );
    std::fs::remove_file(&policy).unwrap();
    let o = run_ok(&["replay", r, "--episode", "all", "--no-frames"]);
    assert!(
        stdout(&o).contains("4/4 episodes reproduce their records"),
        "{}",
        stdout(&o)
    );
}

#[test]
fn a_camera_policys_run_with_corrupted_depth_replays_and_writes_every_keyposes_views() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    let r = run.to_str().unwrap();
    run_ok(&[
        "run",
        "--task",
        "lift_ball",
        "--policy",
        "perception",
        "--episodes",
        "2",
        "--seed",
        "3333",
        "--depth-corruption",
        "paper",
        "--depth-repair",
        "nearest",
        "--no-progress",
        "--out",
        r,
    ]);
    let out = tmp.path().join("views");
    let o = run_ok(&[
        "replay",
        r,
        "--episode",
        "0,1",
        "--cameras",
        "front,wrist_left",
        "--image-size",
        "64",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        stdout(&o).contains("2/2 episodes reproduce their records"),
        "{}",
        stdout(&o)
    );
    for rec in records(&run) {
        let e = rec["episode"].as_u64().unwrap();
        let keyposes = rec["keyposes"].as_u64().unwrap();
        let dir = out.join(format!("ep{e:04}"));
        for camera in ["front", "wrist_left"] {
            let names = (0..keyposes)
                .map(|k| format!("kp{k:02}_{camera}.png"))
                .chain([format!("final_{camera}.png")]);
            for name in names {
                let file = std::fs::File::open(dir.join(&name)).unwrap_or_else(|e| panic!("{name}: {e}"));
                let info = png::Decoder::new(std::io::BufReader::new(file))
                    .read_info()
                    .unwrap()
                    .info()
                    .clone();
                assert_eq!((info.width, info.height), (64, 64), "{name}");
            }
        }
        assert_eq!(
            std::fs::read_dir(&dir).unwrap().count() as u64,
            2 * (keyposes + 1),
            "one view per camera per keypose, and the end"
        );
    }
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("replay.json")).unwrap()).unwrap();
    assert!(report
        .as_array()
        .unwrap()
        .iter()
        .all(|r| r["divergence"].is_null()));
}

#[test]
fn replay_names_what_is_missing() {
    let tmp = tempfile::tempdir().unwrap();
    let o = harness(&["replay", tmp.path().to_str().unwrap(), "--episode", "0"]);
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("has no config.json"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let run = tmp.path().join("run");
    run_ok(&[
        "run",
        "--task",
        "lift_ball",
        "--episodes",
        "1",
        "--seed",
        "3434",
        "--no-progress",
        "--out",
        run.to_str().unwrap(),
    ]);
    let o = harness(&["replay", run.to_str().unwrap(), "--episode", "7"]);
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("holds no record of episode 7"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn run_names_its_report_and_writes_it_with_report() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    let r = run.to_str().unwrap();
    let args = [
        "run",
        "--task",
        "lift_ball",
        "--policy",
        "noop",
        "--episodes",
        "1",
        "--max-keyposes",
        "1",
        "--seed",
        "3737",
        "--no-progress",
        "--out",
        r,
    ];
    let text = stdout(&run_ok(&args));
    assert!(
        text.lines()
            .last()
            .unwrap()
            .starts_with(&format!("report: harness report {r} --out {r}/report")),
        "{text}"
    );
    assert!(!run.join("report").exists());
    let mut with: Vec<&str> = args.to_vec();
    with.push("--report");
    let text = stdout(&run_ok(&with));
    assert!(
        text.lines().last().unwrap().starts_with(&format!(
            "report: {r}/report/index.html (1 runs, 0 sweeps, 1 task pages, 1 filmstrips of 2 images"
        )),
        "{text}"
    );
    let page = std::fs::read_to_string(run.join("report/run/lift_ball.html")).unwrap();
    assert!(
        page.contains("data-successes=\"0\" data-episodes=\"1\""),
        "the page's counts are the run's"
    );
}
