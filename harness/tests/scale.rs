//! Scaling out, with real `harness` processes: `--shard K/N` runs at once and `harness merge` against an
//! unsharded run, the one-owner lock of a run directory (a second process refused without touching it, a
//! `kill -9`ed run resumable at once), and merges refused with the problem named.

use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::{harness, root, run_ok};

fn refused(args: &[&str]) -> String {
    let o = harness(args);
    assert!(
        !o.status.success(),
        "{args:?} should have been refused:\n{}",
        String::from_utf8_lossy(&o.stdout)
    );
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())))
        .unwrap()
}

/// The records of a run directory in file order; panics on a duplicate episode.
fn records(dir: &Path) -> Vec<Value> {
    let v: Vec<Value> = std::fs::read_to_string(dir.join("episodes.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let mut seen = std::collections::BTreeSet::new();
    for r in &v {
        assert!(
            seen.insert(r["episode"].as_u64().unwrap()),
            "{}: episode {} twice",
            dir.display(),
            r["episode"]
        );
    }
    v
}

/// A record without its timings (wall_s, stage timings): what must not depend on how the run was split.
fn outcome(r: &Value) -> Value {
    let mut r = r.clone();
    let o = r.as_object_mut().unwrap();
    o.remove("wall_s");
    o.remove("timings");
    r
}

fn without_timings(mut summary: Value) -> Value {
    summary.as_object_mut().unwrap().remove("mean_episode_wall_s");
    // When and where the summary was written (its provenance) is the run's own too.
    summary.as_object_mut().unwrap().remove("provenance");
    summary
}

/// Every file under `dir` (relative path → bytes).
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut m = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                m.insert(
                    p.strip_prefix(dir).unwrap().to_path_buf(),
                    std::fs::read(&p).unwrap(),
                );
            }
        }
    }
    m
}

/// `harness table DIR` as CSV, with DIR (the source column) written as `DIR`.
fn table(dir: &Path) -> String {
    String::from_utf8_lossy(&run_ok(&["table", s(dir), "--format", "csv"]).stdout).replace(s(dir), "DIR")
}

const EPISODES: &str = "7";

#[test]
fn three_shards_at_once_merge_into_the_unsharded_run() {
    let tmp = tempfile::tempdir().unwrap();
    for task in ["lift_ball", "push_box"] {
        let base = [
            "run",
            "--task",
            task,
            "--episodes",
            EPISODES,
            "--seed",
            "3",
            "--workers",
            "1",
            "--no-progress",
        ];
        let full = tmp.path().join(format!("{task}-full"));
        run_ok(&[&base[..], &["--out", s(&full)]].concat());
        // Three processes at once, one per shard.
        let shards: Vec<PathBuf> = (1..=3)
            .map(|k| tmp.path().join(format!("{task}-shard{k}")))
            .collect();
        let children: Vec<_> = shards
            .iter()
            .enumerate()
            .map(|(k, dir)| {
                let shard = format!("{}/3", k + 1);
                Command::new(env!("CARGO_BIN_EXE_harness"))
                    .current_dir(root())
                    .args(base)
                    .args(["--shard", &shard, "--out", s(dir)])
                    .stdout(Stdio::null())
                    .stderr(Stdio::piped())
                    .spawn()
                    .unwrap()
            })
            .collect();
        for c in children {
            let o = c.wait_with_output().unwrap();
            assert!(
                o.status.success(),
                "{task} shard: {}",
                String::from_utf8_lossy(&o.stderr)
            );
        }
        // Each shard holds exactly its episodes (i mod 3 = K − 1) and says which shard it is.
        for (k, dir) in shards.iter().enumerate() {
            let eps: Vec<u64> = records(dir)
                .iter()
                .map(|r| r["episode"].as_u64().unwrap())
                .collect();
            let mut sorted = eps.clone();
            sorted.sort();
            assert_eq!(
                sorted,
                (0..7).filter(|i| i % 3 == k as u64).collect::<Vec<_>>(),
                "{task} shard {}",
                k + 1
            );
            assert_eq!(json(&dir.join("config.json"))["shard"], format!("{}/3", k + 1));
            assert_eq!(
                json(&dir.join("summary.json"))["config"]["shard"],
                format!("{}/3", k + 1)
            );
        }
        let merged = tmp.path().join(format!("{task}-merged"));
        let args: Vec<&str> = ["merge"]
            .into_iter()
            .chain(shards.iter().map(|d| s(d)))
            .chain(["--out", s(&merged)])
            .collect();
        run_ok(&args);
        // config.json byte for byte; every record (keypose logs included) in episode order; the summary but
        // for its timing.
        assert_eq!(
            std::fs::read(full.join("config.json")).unwrap(),
            std::fs::read(merged.join("config.json")).unwrap(),
            "{task}: config.json"
        );
        let (a, b) = (records(&full), records(&merged));
        assert_eq!(
            b.iter()
                .map(|r| r["episode"].as_u64().unwrap())
                .collect::<Vec<_>>(),
            (0..7).collect::<Vec<_>>(),
            "{task}: merged order"
        );
        let mut a_sorted = a.clone();
        a_sorted.sort_by_key(|r| r["episode"].as_u64());
        for (x, y) in a_sorted.iter().zip(&b) {
            assert!(!y["keypose_log"].as_array().unwrap().is_empty());
            assert_eq!(outcome(x), outcome(y), "{task}: episode {} differs", x["episode"]);
        }
        assert_eq!(
            without_timings(json(&full.join("summary.json"))),
            without_timings(json(&merged.join("summary.json"))),
            "{task}: summary"
        );
        // `harness table` takes the merged directory as it takes the unsharded one.
        assert_eq!(table(&full), table(&merged), "{task}: table");
        // Merging again into the same place is allowed (an earlier merge of the same run); the inputs are
        // read, never written.
        let before = snapshot(&shards[0]);
        run_ok(&args);
        assert_eq!(snapshot(&shards[0]), before, "merge wrote into an input");
    }
}

#[test]
fn run_all_shards_merge_task_by_task() {
    let tmp = tempfile::tempdir().unwrap();
    let base = [
        "run",
        "--task",
        "all",
        "--episodes",
        "2",
        "--workers",
        "1",
        "--no-progress",
    ];
    let full = tmp.path().join("full");
    run_ok(&[&base[..], &["--out", s(&full)]].concat());
    let (a, b, m) = (tmp.path().join("a"), tmp.path().join("b"), tmp.path().join("m"));
    run_ok(&[&base[..], &["--shard", "1/2", "--out", s(&a)]].concat());
    run_ok(&[&base[..], &["--shard", "2/2", "--out", s(&b)]].concat());
    run_ok(&["merge", s(&a), s(&b), "--out", s(&m)]);
    let (x, y) = (json(&full.join("summary.json")), json(&m.join("summary.json")));
    assert_eq!(
        x["tasks"].as_array().unwrap().len(),
        y["tasks"].as_array().unwrap().len()
    );
    for (sx, sy) in x["tasks"]
        .as_array()
        .unwrap()
        .iter()
        .zip(y["tasks"].as_array().unwrap())
    {
        assert_eq!(without_timings(sx.clone()), without_timings(sy.clone()));
    }
    assert_eq!(table(&full), table(&m));
}

fn wait_for_lines(dir: &Path, n: usize) {
    let t0 = Instant::now();
    while std::fs::read_to_string(dir.join("episodes.jsonl"))
        .map(|s| s.lines().count())
        .unwrap_or(0)
        < n
    {
        assert!(t0.elapsed() < Duration::from_secs(120), "the run stalled");
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn a_locked_directory_refuses_a_second_process_untouched_and_a_killed_run_resumes_at_once() {
    let tmp = tempfile::tempdir().unwrap();
    let gate = tmp.path().join("gate");
    std::fs::write(&gate, "closed").unwrap();
    let parent = tmp.path().join("all");
    let dir = parent.join("lift_ball");
    let policy_arg = format!("gate={}", gate.display());
    let args = |out: &Path| -> Vec<String> {
        [
            "run",
            "--task",
            "lift_ball",
            "--episodes",
            "3",
            "--workers",
            "1",
            "--no-progress",
            "--max-keyposes",
            "2",
            "--cameras",
            "front",
            "--image-size",
            "32",
        ]
        .into_iter()
        .map(String::from)
        .chain([
            "--policy".into(),
            "python:harness/tests/policies/gate.py:Gate".into(),
            "--policy-arg".into(),
            policy_arg.clone(),
            "--out".into(),
            s(out).into(),
        ])
        .collect()
    };
    // The holder: finishes episode 0, then sits in episode 1 (the gate is closed) holding the directory.
    let mut holder = Command::new(env!("CARGO_BIN_EXE_harness"))
        .current_dir(root())
        .args(args(&dir))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    wait_for_lines(&dir, 1);
    std::thread::sleep(Duration::from_millis(300));
    let before = snapshot(&parent);
    assert!(
        before.contains_key(Path::new("lift_ball/lock"))
            && before.contains_key(Path::new("lift_ball/config.json"))
    );
    let same: Vec<String> = args(&dir);
    let same: Vec<&str> = same.iter().map(|s| s.as_str()).collect();
    let pid = format!("pid {}", holder.id());
    for second in [
        same.clone(),
        vec![
            "run",
            "--task",
            "lift_ball",
            "--episodes",
            "3",
            "--seed",
            "9",
            "--no-progress",
            "--out",
            s(&dir),
        ],
        vec![
            "run",
            "--task",
            "all",
            "--episodes",
            "1",
            "--no-progress",
            "--out",
            s(&parent),
        ],
    ] {
        let err = refused(&second);
        assert!(
            err.contains("is in use by another harness process") && err.contains(&pid),
            "{second:?}: {err}"
        );
        assert!(err.contains(s(&dir)), "the message names the directory: {err}");
        assert_eq!(
            snapshot(&parent),
            before,
            "{second:?} touched the locked run's files"
        );
    }
    // `--task all` into the parent was refused before creating any other task's directory.
    assert_eq!(std::fs::read_dir(&parent).unwrap().count(), 1);
    // kill -9: the kernel releases the lock with the process, and the directory resumes at once.
    holder.kill().unwrap();
    holder.wait().unwrap();
    std::fs::remove_file(&gate).unwrap();
    let o = run_ok(&same);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("2 run now, 1 resumed"), "{out}");
    let r = records(&dir);
    assert_eq!(r.len(), 3, "every episode exactly once");
    // A finished run leaves its lock file (unlocked): the next run takes it as if it were not there.
    let o = run_ok(&same);
    assert!(String::from_utf8_lossy(&o.stdout).contains("0 run now, 3 resumed"));
}

#[test]
fn merges_of_different_runs_missing_or_overlapping_shards_or_into_a_full_out_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let t = |n: &str| tmp.path().join(n);
    let base = [
        "run",
        "--task",
        "lift_ball",
        "--episodes",
        "6",
        "--workers",
        "1",
        "--no-progress",
    ];
    for (name, extra) in [
        ("s1", vec!["--shard", "1/3"]),
        ("s2", vec!["--shard", "2/3"]),
        ("s3", vec!["--shard", "3/3"]),
        (
            "s3-seed",
            vec!["--shard", "3/3", "--seed", "5", "--max-keyposes", "20"],
        ),
        ("other", vec![]),
        ("other-seed", vec!["--seed", "5"]),
    ] {
        run_ok(&[&base[..], &extra[..], &["--out", s(&t(name))]].concat());
    }
    // Shard 3/3 of a shorter run: only episode 2 of 0..6.
    run_ok(&[
        "run",
        "--task",
        "lift_ball",
        "--episodes",
        "3",
        "--workers",
        "1",
        "--no-progress",
        "--shard",
        "3/3",
        "--out",
        s(&t("s3-short")),
    ]);
    let out = t("merged");
    let cases: Vec<(Vec<PathBuf>, Vec<&str>, Vec<&str>)> = vec![
        (
            vec![t("s1"), t("s2"), t("s3-seed")],
            vec![],
            vec![
                "different configurations",
                "s3-seed",
                "seed: 0 → 5",
                "max_keyposes: 25 → 20",
            ],
        ),
        (
            vec![t("s1"), t("s2")],
            vec![],
            vec![
                "2 of the run's 6 episode(s) are missing: 2, 5",
                "shard(s) 3/3 not among the inputs",
            ],
        ),
        (
            vec![t("s1"), t("s2"), t("s3"), t("other")],
            vec![],
            vec![
                "6 episode(s) are held by more than one input",
                "0, 3 in",
                "s1 (shard 1/3) and",
                "other (unsharded)",
            ],
        ),
        (
            vec![t("s1"), t("s2"), t("s3"), t("s1")],
            vec![],
            vec!["held by more than one input", "or one given twice"],
        ),
        (
            vec![t("s1"), t("s2"), t("s3-short")],
            vec![],
            vec!["different --episodes", "s3-short: 3"],
        ),
        (
            vec![t("s1"), t("s2"), t("s3-short")],
            vec!["--episodes", "6"],
            vec![
                "missing: 5",
                "s3-short (shard 3/3) lacks its episode(s) 5: not finished",
            ],
        ),
    ];
    for (dirs, extra, expect) in cases {
        let mut args: Vec<&str> = vec!["merge"];
        args.extend(dirs.iter().map(|d| s(d)));
        args.extend(["--out", s(&out)]);
        args.extend(extra);
        let err = refused(&args);
        for e in expect {
            assert!(err.contains(e), "{args:?}: `{e}` not in: {err}");
        }
        assert!(!out.exists(), "a refused merge created its --out");
    }
    // An --out holding anything but an earlier merge of this run is refused, and left as it was.
    let before = snapshot(&t("other"));
    let err = refused(&[
        "merge",
        s(&t("s1")),
        s(&t("s2")),
        s(&t("s3")),
        "--out",
        s(&t("other")),
    ]);
    assert!(
        err.contains("already holds something else (config.json, episodes.jsonl, summary.json)"),
        "{err}"
    );
    assert_eq!(snapshot(&t("other")), before);
    std::fs::create_dir_all(t("junk")).unwrap();
    std::fs::write(t("junk/notes.txt"), "mine").unwrap();
    assert!(refused(&[
        "merge",
        s(&t("s1")),
        s(&t("s2")),
        s(&t("s3")),
        "--out",
        s(&t("junk"))
    ])
    .contains("(notes.txt)"));
    assert!(refused(&[
        "merge",
        s(&t("s1")),
        s(&t("s2")),
        s(&t("s3")),
        "--out",
        s(&t("s1"))
    ])
    .contains("is one of the inputs"));
    // The three shards do merge, and the merge equals the unsharded run but for timings.
    run_ok(&["merge", s(&t("s1")), s(&t("s2")), s(&t("s3")), "--out", s(&out)]);
    assert_eq!(
        without_timings(json(&out.join("summary.json"))),
        without_timings(json(&t("other").join("summary.json")))
    );
    // A merge of another run is not overwritten by this one (one unsharded run "merges" as a copy of it).
    let before = snapshot(&out);
    let err = refused(&["merge", s(&t("other-seed")), "--out", s(&out)]);
    assert!(
        err.contains("already holds a merge of another configuration (seed: 0 → 5)"),
        "{err}"
    );
    assert_eq!(snapshot(&out), before);
    // A shard resumes only as that shard.
    let err = refused(&[&base[..], &["--shard", "2/3", "--out", s(&t("s1"))]].concat());
    assert!(err.contains("shard: \"1/3\" → \"2/3\""), "{err}");
    let err = refused(&[&base[..], &["--out", s(&t("s1"))]].concat());
    assert!(err.contains("shard: \"1/3\" → absent"), "{err}");
}

#[test]
fn bad_shard_arguments_are_clear_errors() {
    for (bad, says) in [
        ("2", "expected K/N"),
        ("x/3", "`x` is not a whole number"),
        ("1/0", "N must be at least 1"),
        ("0/3", "shards count from 1"),
        ("4/3", "K (4) must be at most N (3)"),
    ] {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("x");
        let err = refused(&[
            "run",
            "--task",
            "lift_ball",
            "--episodes",
            "2",
            "--shard",
            bad,
            "--out",
            s(&out),
        ]);
        assert!(err.contains(says), "{bad}: {err}");
        assert!(!out.exists());
    }
}
