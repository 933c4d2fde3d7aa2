//! What a new user meets first, end to end with the real harness binary and MuJoCo: `--python-path` on
//! worker processes (run and sweep), the policy template acting validly, and a robustness-table column name
//! (`paper:4`) as a `run --depth-corruption` spec.

use serde_json::Value;
use std::path::Path;
use std::process::{Command, Output};

mod common;
use common::{harness, run_ok};

fn records(dir: &Path) -> Vec<Value> {
    std::fs::read_to_string(dir.join("episodes.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// A policy file that imports a module found only on `--python-path lib`, in a fresh directory:
/// `pol/usepath.py:P` and `lib/mymod.py`.
fn python_path_project(dir: &Path) {
    std::fs::create_dir_all(dir.join("pol")).unwrap();
    std::fs::create_dir_all(dir.join("lib")).unwrap();
    std::fs::write(
        dir.join("lib/mymod.py"),
        "import numpy as np\n\ndef hold(obs):\n    return np.asarray(obs['proprio'][-1], dtype=np.float64)\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("pol/usepath.py"),
        "import mymod\n\nclass P:\n    def reset(self, task, instruction):\n        pass\n\n    def act(self, obs):\n        return mymod.hold(obs)\n",
    )
    .unwrap();
}

/// The harness run from `dir` (relative paths as a user types them).
fn harness_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_harness"))
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn python_path_reaches_every_worker_process_of_run_and_sweep() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    python_path_project(d);
    let common = [
        "--task",
        "lift_ball",
        "--episodes",
        "4",
        "--workers",
        "2",
        "--worker-mode",
        "processes",
        "--max-keyposes",
        "2",
        "--seed",
        "9071",
        "--no-progress",
    ];
    let policy = ["--policy", "python:pol/usepath.py:P", "--python-path", "lib"];
    let mut args = vec!["run", "--out", "run"];
    args.extend(common);
    args.extend(policy);
    let o = harness_in(d, &args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(!err.contains("ModuleNotFoundError"), "{err}");
    let r = records(&d.join("run"));
    assert_eq!(r.len(), 4, "every episode recorded");
    for rec in &r {
        assert!(!rec["failure_reason"].to_string().contains("mymod"), "{rec}");
        assert!(
            !rec["keypose_log"].as_array().unwrap().is_empty(),
            "the policy acted: {rec}"
        );
    }
    // The sweep spawns its worker processes the same way.
    let mut args = vec!["sweep", "--out", "sweep", "--depth-corruption", "none"];
    args.extend(common);
    args.extend(policy);
    let o = harness_in(d, &args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(!err.contains("ModuleNotFoundError"), "{err}");
    let cells: Vec<_> = std::fs::read_dir(d.join("sweep"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.join("lift_ball/episodes.jsonl").is_file())
        .collect();
    assert_eq!(cells.len(), 1, "{cells:?}");
    assert_eq!(records(&cells[0].join("lift_ball")).len(), 4);
}

#[test]
fn the_policy_template_acts_and_no_keypose_is_rejected() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    run_ok(&[
        "run",
        "--task",
        "lift_ball",
        "--episodes",
        "2",
        "--workers",
        "1",
        "--max-keyposes",
        "3",
        "--seed",
        "9072",
        "--policy",
        "python:policy/examples/template_policy.py:TemplatePolicy",
        "--no-progress",
        "--out",
        out.to_str().unwrap(),
    ]);
    let r = records(&out);
    assert_eq!(r.len(), 2);
    for rec in &r {
        let log = rec["keypose_log"].as_array().unwrap();
        assert_eq!(log.len(), 3, "every keypose was taken: {rec}");
        for k in log {
            assert_eq!(
                k["rejected"],
                serde_json::json!([null, null]),
                "a keypose of the template was rejected: {k}"
            );
        }
    }
}

/// Records without what depends on the machine's speed.
fn outcomes(dir: &Path) -> Vec<Value> {
    records(dir)
        .into_iter()
        .map(|mut v| {
            let o = v.as_object_mut().unwrap();
            o.remove("wall_s");
            o.remove("timings");
            v
        })
        .collect()
}

#[test]
fn a_robustness_table_column_runs_alone_as_its_depth_corruption_spec() {
    let tmp = tempfile::tempdir().unwrap();
    let (run, sweep) = (tmp.path().join("run"), tmp.path().join("sweep"));
    let common = [
        "--task",
        "lift_ball",
        "--episodes",
        "2",
        "--workers",
        "1",
        "--policy",
        "perception",
        "--seed",
        "9073",
        "--no-progress",
    ];
    let mut args = vec![
        "run",
        "--depth-corruption",
        "paper:4",
        "--out",
        run.to_str().unwrap(),
    ];
    args.extend(common);
    run_ok(&args);
    // The sweep's cell of the same name.
    let mut args = vec!["sweep", "--severity", "paper:4", "--out", sweep.to_str().unwrap()];
    args.extend(common);
    run_ok(&args);
    let cell = sweep.join("holes_0.04_blocks_20x_28-60px___none/lift_ball");
    let (a, b) = (outcomes(&run), outcomes(&cell));
    assert_eq!(a.len(), 2);
    assert_eq!(
        a, b,
        "run --depth-corruption paper:4 differs from the sweep's paper:4 cell"
    );
    for r in &a {
        let miss = r["depth_error"]["miss"]["pixels"].as_u64().unwrap();
        assert!(miss > 0, "paper:4 removed no depth: {}", r["depth_error"]);
    }
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["config"]["depth_corruption"], "paper:4");
    assert_eq!(
        summary["config"]["depth_corruption_expanded"],
        "holes:0.04,blocks:20x(28-60px):shape=mixed"
    );
    // A bad level is refused before anything is written, naming the token.
    for (bad, expect) in [
        ("paper:x", "token `paper:x`: `x` is not a severity level"),
        (
            "paper:-2",
            "token `paper:-2`: level -2 of `paper` is out of range",
        ),
    ] {
        let out = tmp.path().join("bad");
        let o = harness(&[
            "run",
            "--task",
            "lift_ball",
            "--episodes",
            "1",
            "--policy",
            "perception",
            "--depth-corruption",
            bad,
            "--no-progress",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(!o.status.success(), "{bad} was accepted");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(expect), "{bad}: `{expect}` not in {err}");
        assert!(!out.exists(), "a refused run created its output directory");
    }
}
