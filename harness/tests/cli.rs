//! The `harness` binary end to end: determinism across runs and worker counts, resuming a killed run,
//! and refusing bad input without touching results already written.

use serde_json::Value;
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn harness(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_harness"))
        .args(args)
        .output()
        .expect("harness runs")
}

fn records(dir: &Path) -> Vec<Value> {
    std::fs::read_to_string(dir.join("episodes.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// Per-episode outcome, sorted by episode: what must not depend on run, order or worker count.
fn outcomes(dir: &Path) -> Vec<(u64, bool, u64, Value, Value)> {
    let mut v: Vec<_> = records(dir)
        .iter()
        .map(|r| {
            (
                r["episode"].as_u64().unwrap(),
                r["success"].as_bool().unwrap(),
                r["keyposes"].as_u64().unwrap(),
                r["failure_reason"].clone(),
                r["keypose_log"].clone(),
            )
        })
        .collect();
    v.sort_by_key(|o| o.0);
    v
}

fn run_ok(args: &[&str]) -> Output {
    let o = harness(args);
    assert!(
        o.status.success(),
        "harness {args:?} failed:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

#[test]
fn same_seed_same_outcomes_whatever_the_worker_count() {
    let tmp = tempfile::tempdir().unwrap();
    let a = tmp.path().join("a");
    let b = tmp.path().join("b");
    let c = tmp.path().join("c");
    for (dir, workers) in [(&a, "1"), (&b, "1"), (&c, "2")] {
        run_ok(&[
            "run",
            "--task",
            "lift_ball",
            "--episodes",
            "6",
            "--seed",
            "3",
            "--workers",
            workers,
            "--no-progress",
            "--out",
            dir.to_str().unwrap(),
        ]);
    }
    let oa = outcomes(&a);
    assert_eq!(oa.len(), 6);
    assert_eq!(oa, outcomes(&b), "two runs with the same seed differ");
    assert_eq!(oa, outcomes(&c), "--workers 1 and --workers 2 differ");
    let s: Value = serde_json::from_str(&std::fs::read_to_string(a.join("summary.json")).unwrap()).unwrap();
    for key in [
        "task",
        "policy",
        "episodes",
        "successes",
        "success_rate",
        "wilson95",
        "harness_version",
        "mujoco_version",
        "config",
    ] {
        assert!(!s[key].is_null(), "summary lacks {key}");
    }
    assert_eq!(s["mujoco_version"], "4.0.1");
    assert_eq!(s["episodes"], 6);
    // A different seed gives different episodes.
    run_ok(&[
        "run",
        "--task",
        "lift_ball",
        "--episodes",
        "2",
        "--seed",
        "4",
        "--no-progress",
        "--out",
        tmp.path().join("d").to_str().unwrap(),
    ]);
    let seeds = |d: &Path| {
        records(d)
            .iter()
            .map(|r| r["seed"].as_u64().unwrap())
            .collect::<std::collections::BTreeSet<_>>()
    };
    assert!(seeds(&a).is_disjoint(&seeds(&tmp.path().join("d"))));
}

#[test]
fn killed_run_resumes_with_every_episode_recorded_once() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    let d = dir.to_str().unwrap();
    let args = [
        "run",
        "--task",
        "lift_ball",
        "--policy",
        "noop",
        "--episodes",
        "8",
        "--workers",
        "2",
        "--no-progress",
        "--out",
        d,
    ];
    let mut child = Command::new(env!("CARGO_BIN_EXE_harness"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Kill it once some, but not all, episodes are written.
    let t0 = Instant::now();
    loop {
        let n = std::fs::read_to_string(dir.join("episodes.jsonl"))
            .map(|s| s.lines().count())
            .unwrap_or(0);
        if n >= 2 {
            break;
        }
        assert!(t0.elapsed() < Duration::from_secs(120), "no episode written");
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let before = records(&dir).len();
    assert!(before < 8, "the run finished before it could be killed");
    let out = run_ok(&args);
    assert!(String::from_utf8_lossy(&out.stdout).contains("resumed"));
    let mut eps: Vec<u64> = records(&dir)
        .iter()
        .map(|r| r["episode"].as_u64().unwrap())
        .collect();
    eps.sort();
    assert_eq!(eps, (0..8).collect::<Vec<_>>(), "every episode exactly once");
    // The resumed run's episodes match an uninterrupted run's.
    let fresh = tmp.path().join("fresh");
    let mut fargs = args.to_vec();
    let last = fargs.len() - 1;
    fargs[last] = fresh.to_str().unwrap();
    run_ok(&fargs);
    assert_eq!(outcomes(&dir), outcomes(&fresh));
}

#[test]
fn bad_input_is_refused_without_touching_results() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    let d = dir.to_str().unwrap();
    run_ok(&[
        "run",
        "--task",
        "lift_ball",
        "--episodes",
        "2",
        "--no-progress",
        "--out",
        d,
    ]);
    let snapshot = |p: &Path| {
        ["episodes.jsonl", "summary.json", "config.json"].map(|f| std::fs::read(p.join(f)).unwrap())
    };
    let before = snapshot(&dir);

    // The error lists the registered tasks.
    let valid_tasks = format!("valid tasks: {}", tasks::names().join(", "));
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["run", "--task", "lift_bal", "--out", d], &valid_tasks),
        (
            vec!["run", "--task", "push_box,lift_bal", "--out", d],
            &valid_tasks,
        ),
        (
            vec!["run", "--task", "lift_ball,push_box,lift_ball", "--out", d],
            "--task names lift_ball twice",
        ),
        (
            vec!["run", "--task", "lift_ball", "--policy", "oracel", "--out", d],
            "valid policies: oracle, noop",
        ),
        (
            vec!["run", "--task", "lift_ball", "--episodes", "0", "--out", d],
            "--episodes must be at least 1",
        ),
        (
            vec![
                "run",
                "--task",
                "lift_ball",
                "--episodes",
                "2",
                "--seed",
                "9",
                "--no-progress",
                "--out",
                d,
            ],
            "different configuration",
        ),
        (
            vec![
                "run",
                "--task",
                "lift_ball",
                "--episodes",
                "2",
                "--policy",
                "noop",
                "--no-progress",
                "--out",
                d,
            ],
            "different configuration",
        ),
        (
            vec![
                "run",
                "--task",
                "lift_ball",
                "--cameras",
                "front,nose",
                "--out",
                d,
            ],
            "unknown camera `nose`",
        ),
        (
            vec!["run", "--task", "lift_ball", "--variation", "3", "--out", d],
            "out of range",
        ),
        (
            vec!["run", "--task", "lift_ball", "--max-keyposes", "0", "--out", d],
            "--max-keyposes must be at least 1",
        ),
        (
            vec![
                "run",
                "--task",
                "lift_ball",
                "--episodes",
                "2",
                "--grasp",
                "rlbench",
                "--no-progress",
                "--out",
                d,
            ],
            "different configuration",
        ),
        (
            vec!["run", "--task", "lift_ball", "--grasp", "glue", "--out", d],
            "valid: physical, rlbench",
        ),
        (
            vec![
                "run",
                "--task",
                "lift_ball",
                "--cameras",
                "front,front",
                "--out",
                d,
            ],
            "camera `front` is named twice",
        ),
        (
            vec!["run", "--task", "lift_ball", "--cameras", "", "--out", d],
            "--cameras names no camera",
        ),
    ];
    for (args, expect) in cases {
        let o = harness(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?} should fail");
        assert!(err.contains(expect), "{args:?}: expected `{expect}` in:\n{err}");
    }
    assert_eq!(
        before,
        snapshot(&dir),
        "a refused command changed existing results"
    );

    // An unwritable --out: a path below a regular file.
    let file = tmp.path().join("plain-file");
    std::fs::write(&file, "x").unwrap();
    let bad = file.join("out");
    let o = harness(&[
        "run",
        "--task",
        "lift_ball",
        "--episodes",
        "1",
        "--no-progress",
        "--out",
        bad.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("writable --out"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn table_of_a_measured_run() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    run_ok(&[
        "run",
        "--task",
        "lift_ball",
        "--episodes",
        "2",
        "--no-progress",
        "--label",
        "oracle (this harness)",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let o = run_ok(&["table", dir.to_str().unwrap()]);
    let md = String::from_utf8_lossy(&o.stdout);
    // The oracle is a reference row: its cells sit in its own section, unmarked, and the paper's marks stay.
    let rows: Vec<&str> = md
        .lines()
        .filter(|l| l.starts_with("| oracle (this harness) |"))
        .collect();
    assert_eq!(
        rows,
        [
            "| oracle (this harness) | Reference (not ranked) | 100.0 (1/13) | - | 100.0 | - | - | - | - |",
            "| oracle (this harness) | Reference (not ranked) | - | - | - | - | - | - | - |"
        ],
        "{md}"
    );
    assert!(
        md.contains("| MV-Actor | RGB-D repaired depth | **87.8** | 89.0 | **100.0** |"),
        "{md}"
    );
    let o = run_ok(&["table", "--format", "csv", dir.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&o.stdout)
        .lines()
        .any(|l| l.starts_with("oracle (this harness),")));
}

#[test]
fn a_task_list_runs_those_tasks_in_its_order_with_a_combined_summary() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("two");
    run_ok(&[
        "run",
        "--task",
        "lift_ball,push_box",
        "--episodes",
        "1",
        "--no-progress",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let all: harness::records::RunAllSummary =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let ran: Vec<&str> = all.tasks.iter().map(|t| t.task.as_str()).collect();
    assert_eq!(ran, ["lift_ball", "push_box"]);
    assert!(dir.join("push_box/episodes.jsonl").exists() && !dir.join("pick_plate").exists());
}

/// The CI smoke evaluation: every registered task, 2 oracle episodes each, with the combined summary that
/// `harness table` turns into one Table 1 row.
#[test]
fn smoke_all_tasks_with_the_oracle() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("all");
    let o = run_ok(&[
        "run",
        "--task",
        "all",
        "--episodes",
        "2",
        "--policy",
        "oracle",
        "--no-progress",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    let all: harness::records::RunAllSummary =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(all.tasks.len(), tasks::REGISTRY.len());
    for t in &all.tasks {
        assert_eq!(t.successes, 2, "oracle failed on {}: {stdout}", t.task);
    }
    // The tasks run in the paper's column order (the data file's task_order; tasks the paper lacks may go
    // anywhere).
    let data: Value = serde_json::from_str(
        &std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("table/data/mv_actor_tables.json"),
        )
        .unwrap(),
    )
    .unwrap();
    let paper: Vec<&str> = data["table1_peract2"]["task_order"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a.as_str().unwrap())
        .collect();
    let ran: Vec<&str> = all
        .tasks
        .iter()
        .map(|t| t.task_abbr.as_str())
        .filter(|a| paper.contains(a))
        .collect();
    let in_paper_order: Vec<&str> = paper.iter().copied().filter(|a| ran.contains(a)).collect();
    assert_eq!(
        ran, in_paper_order,
        "`run --task all` (tasks::REGISTRY) is not in the paper's column order"
    );
    let table = run_ok(&["table", dir.to_str().unwrap()]);
    let md = String::from_utf8_lossy(&table.stdout);
    let row = md
        .lines()
        .find(|l| l.starts_with("| oracle |"))
        .expect("an oracle row");
    assert!(row.contains("100.0"), "{row}");
}

/// Without the `rerun` feature, `--record` is refused before anything runs, naming the build that has it.
#[cfg(not(feature = "rerun"))]
#[test]
fn record_without_the_rerun_feature_names_the_build_that_has_it() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let o = harness(&[
        "run",
        "--task",
        "lift_ball",
        "--episodes",
        "1",
        "--no-progress",
        "--out",
        out.to_str().unwrap(),
        "--record",
        tmp.path().join("rrd").to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("cargo build --release --features rerun"), "{err}");
    assert!(!out.join("episodes.jsonl").exists(), "nothing ran");
}

/// Seconds since the epoch of an RFC 3339 time, as GNU `date` reads it (a parser independent of the
/// harness's), None when `date` refuses it.
fn epoch_secs(rfc3339: &str) -> Option<u64> {
    let o = Command::new("date")
        .args(["-u", "-d", rfc3339, "+%s"])
        .output()
        .ok()?;
    o.status
        .success()
        .then(|| String::from_utf8_lossy(&o.stdout).trim().parse().ok())
        .flatten()
}

#[test]
fn summary_records_the_commit_versions_cpu_and_times_of_the_run() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let now = || {
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap()
            .as_secs()
    };
    let before = now();
    let args = [
        "run",
        "--task",
        "lift_ball",
        "--policy",
        "noop",
        "--episodes",
        "1",
        "--seed",
        "8181",
        "--workers",
        "1",
        "--no-progress",
        "--out",
        out.to_str().unwrap(),
    ];
    run_ok(&args);
    let after = now();
    let s: Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let p = &s["provenance"];
    // The test runs inside the checkout the binary was built from (cargo rebuilds it when HEAD moves).
    let head = Command::new("git")
        .arg("-C")
        .arg(env!("CARGO_MANIFEST_DIR"))
        .args(["rev-parse", "HEAD"])
        .output()
        .unwrap();
    assert!(head.status.success(), "the tests run inside a git checkout");
    let commit = p["git_commit"].as_str().unwrap_or_default();
    assert_eq!(commit, String::from_utf8_lossy(&head.stdout).trim(), "{p}");
    assert!(
        commit.len() == 40 && commit.chars().all(|c| c.is_ascii_hexdigit()),
        "{commit}"
    );
    assert!(p["git_dirty"].is_boolean(), "{p}");
    assert_eq!(p["mujoco_version"], s["mujoco_version"]);
    assert_eq!(p["mujoco_version"], "4.0.1");
    let python = p["python_version"].as_str().unwrap_or_default();
    let parts: Vec<&str> = python.split('.').collect();
    assert!(
        parts.len() == 3 && parts[0] == "3" && parts[1].parse::<u32>().is_ok(),
        "{python}"
    );
    assert!(
        !p["cpu_model"].as_str().unwrap_or_default().trim().is_empty(),
        "{p}"
    );
    assert!(p["cpu_cores"].as_u64().unwrap_or(0) >= 1, "{p}");
    let (start, end) = (
        p["started_at"].as_str().unwrap_or_default(),
        p["finished_at"].as_str().unwrap_or_default(),
    );
    for t in [start, end] {
        // RFC 3339 in UTC to the second: YYYY-MM-DDTHH:MM:SSZ.
        let shape = t.len() == 20
            && t.char_indices().all(|(i, c)| {
                matches!((i, c), (4 | 7, '-') | (10, 'T') | (13 | 16, ':') | (19, 'Z')) || c.is_ascii_digit()
            });
        assert!(shape, "{t} is not RFC 3339 UTC");
    }
    let (a, b) = (
        epoch_secs(start).expect("date reads started_at"),
        epoch_secs(end).expect("date reads finished_at"),
    );
    assert!(
        before <= a && a <= b && b <= after,
        "{before} <= {a} <= {b} <= {after}"
    );
    // A rerun that has nothing left to run keeps the provenance of the invocation that ran the episodes.
    std::thread::sleep(std::time::Duration::from_millis(1100));
    run_ok(&args);
    let again: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(again["provenance"], s["provenance"]);
}
