//! `harness collect` and `harness offline-eval` end to end: lift_ball demos in both formats, read back by the
//! real readers in their own Python environment (zarr-python 2.18 as 3DFA's loader opens it, pyarrow for
//! LeRobot v2.1), checked against a `harness run` of the same episodes, with 3DFA's chain (action = next
//! proprioception); the offline metrics of a policy a known offset from the demo (that offset), the oracle
//! against what the arms reached and noop on the 3DFA export; staged scores in a run's records and summary.

use contract::{Action, EpisodeInfo, Observation, ObservationNeeds, Policy, PolicyError};
use harness::offline::Against;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

fn harness(args: &[&str]) -> Output {
    let o = Command::new(env!("CARGO_BIN_EXE_harness"))
        .args(args)
        .output()
        .expect("harness runs");
    assert!(
        o.status.success(),
        "harness {args:?} failed:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

fn readers_env() -> PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let cache = std::env::var_os("HARNESS_CACHE_DIR")
            .map(PathBuf::from)
            .unwrap_or_else(|| PathBuf::from(std::env::var("HOME").unwrap()).join(".cache/bimanual-harness"));
        let dir = cache.join("dataset-readers-zarr2.18.7-pyarrow22");
        let st = Command::new("bash")
            .arg(root().join("harness/tests/datasets/setup_readers_env.sh"))
            .arg(&dir)
            .status()
            .unwrap();
        assert!(st.success(), "could not install the readers' environment");
        dir
    })
    .clone()
}

fn check(script: &str, dataset: &Path, run: &Path) {
    let o = Command::new("python3")
        .env("PYTHONPATH", readers_env())
        .arg(root().join("harness/tests/datasets").join(script))
        .arg(dataset)
        .arg(run.join("episodes.jsonl"))
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{script} failed:\n{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    eprintln!("{}", String::from_utf8_lossy(&o.stdout));
}

/// Two lift_ball episodes at 128 px: the run they are checked against (same seed, oracle) and the dataset.
fn collected(format: &str, tmp: &Path) -> (PathBuf, PathBuf) {
    let run = tmp.join("run");
    if !run.join("summary.json").exists() {
        harness(&[
            "run",
            "--task",
            "lift_ball",
            "--episodes",
            "2",
            "--seed",
            "11",
            "--policy",
            "oracle",
            "--workers",
            "1",
            "--no-progress",
            "--out",
            run.to_str().unwrap(),
        ]);
    }
    let out = tmp.join(format);
    harness(&[
        "collect",
        "--task",
        "lift_ball",
        "--episodes",
        "2",
        "--seed",
        "11",
        "--format",
        format,
        "--image-size",
        "128",
        "--no-progress",
        "--out",
        out.to_str().unwrap(),
    ]);
    (out, run)
}

#[test]
fn lift_ball_3dfa_export_loads_as_3dfa_reads_it_and_scores_offline() {
    let tmp = tempfile::tempdir().unwrap();
    let (data, run) = collected("3dfa", tmp.path());
    check("check_3dfa.py", &data, &run);
    // 3DFA's chain: a row's action is the next row's current proprioception, on every within-episode row.
    let o = Command::new("python3")
        .env("PYTHONPATH", readers_env())
        .arg(root().join("harness/tests/datasets/chain_3dfa.py"))
        .arg(&data)
        .arg("1.0")
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "chain_3dfa.py failed:\n{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    let metrics = |policy: &str, against: &str| -> Value {
        let out = tmp.path().join(format!("{policy}-{against}.json"));
        harness(&[
            "offline-eval",
            "--dataset",
            data.to_str().unwrap(),
            "--policy",
            policy,
            "--against",
            against,
            "--out",
            out.to_str().unwrap(),
        ]);
        serde_json::from_str(&std::fs::read_to_string(out).unwrap()).unwrap()
    };
    // The scores measure the distance from the demo: a policy whose keyposes are the demo's commanded ones
    // moved by a known offset scores that offset, on every row and both hands (to 1e-6: the zarr holds
    // float32, as 3DFA's does).
    for (offset, acc) in [([0.003, 0.004, 0.0], 1.0), ([0.009, 0.012, 0.0], 0.0)] {
        let report = harness::offline::offline_eval(&data, &[], "shifted", Against::Commanded, &|| {
            Ok(Box::new(Shifted { offset }) as Box<dyn Policy>)
        })
        .unwrap();
        assert!(
            report.scored_against.contains("action_commanded"),
            "{}",
            report.scored_against
        );
        let m = &report.pooled;
        let norm = (offset[0] * offset[0] + offset[1] * offset[1]).sqrt();
        assert_eq!((m.rows, m.failed), (8, 0), "2 demos of 4 keyframe rows: {m:?}");
        assert!(
            (m.pos_l2 - norm).abs() < 1e-6,
            "pos_l2 {} for an offset of {norm} m",
            m.pos_l2
        );
        assert_eq!((m.pos_acc, m.rot_acc, m.gripper_acc), (acc, 1.0, 1.0), "{m:?}");
        assert!(m.rot_l1 < 1e-6, "{m:?}");
    }
    // Against what the arms reached (3DFA's action) the oracle is not perfect: the squeeze presses the pads
    // into the ball short of the commanded keypose, and the episode ends partway through the lift, at the
    // first tick the task succeeds.
    let reached = metrics("oracle", "action");
    assert!(
        reached["scored_against"].as_str().unwrap().contains("reached"),
        "{reached}"
    );
    let oracle = &reached["pooled"];
    assert!(
        oracle["pos_l2"].as_f64().unwrap() > 1e-4
            && oracle["pos_l2"].as_f64().unwrap() < 0.1
            && oracle["pos_acc"].as_f64().unwrap() > 0.5
            && oracle["gripper_acc"] == 1.0,
        "{oracle}"
    );
    let noop = &metrics("noop", "action")["pooled"];
    assert!(
        noop["pos_l2"].as_f64().unwrap() > 0.05
            && noop["pos_acc"].as_f64().unwrap() < 0.5
            && noop["gripper_acc"].as_f64().unwrap() < 1.0,
        "{noop}"
    );
    // The perception policy needs segmentation, which the dataset does not hold: refused, naming `run`.
    let out = tmp.path().join("perception.json");
    let o = Command::new(env!("CARGO_BIN_EXE_harness"))
        .args([
            "offline-eval",
            "--dataset",
            data.to_str().unwrap(),
            "--policy",
            "perception",
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success()
            && err.contains("segmentation")
            && err.contains("harness run --policy perception"),
        "{err}"
    );
    assert!(!out.exists(), "nothing written");
    // `--task` scores a subset: the dataset's one task gives the same rows; a task it lacks is refused,
    // naming the tasks it holds.
    let only = harness::offline::offline_eval(&data, &["lift_ball".into()], "noop", Against::Action, &|| {
        Ok(policy::make_builtin("noop").unwrap())
    })
    .unwrap();
    assert_eq!(only.pooled.rows, 8);
    assert_eq!(only.pooled.pos_l2, noop["pos_l2"].as_f64().unwrap());
    let err = harness::offline::offline_eval(&data, &["push_box".into()], "noop", Against::Action, &|| {
        Ok(policy::make_builtin("noop").unwrap())
    })
    .map(|_| ())
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("no demos of task push_box") && err.contains("its tasks: lift_ball"),
        "{err}"
    );
}

#[test]
fn lift_ball_lerobot_export_loads_in_pyarrow() {
    let tmp = tempfile::tempdir().unwrap();
    let (data, run) = collected("lerobot", tmp.path());
    check("check_lerobot.py", &data, &run);
}

#[test]
fn runs_record_stages_and_summaries_their_mean() {
    let tmp = tempfile::tempdir().unwrap();
    let (oracle, noop) = (tmp.path().join("oracle"), tmp.path().join("noop"));
    harness(&[
        "run",
        "--task",
        "lift_ball",
        "--episodes",
        "1",
        "--policy",
        "oracle",
        "--workers",
        "1",
        "--no-progress",
        "--out",
        oracle.to_str().unwrap(),
    ]);
    harness(&[
        "run",
        "--task",
        "lift_ball",
        "--episodes",
        "1",
        "--max-keyposes",
        "2",
        "--policy",
        "noop",
        "--workers",
        "1",
        "--no-progress",
        "--out",
        noop.to_str().unwrap(),
    ]);
    let summary = |d: &Path| -> Value {
        serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap()
    };
    let (so, sn) = (summary(&oracle), summary(&noop));
    assert_eq!(
        (so["mean_staged_score"].as_f64(), sn["mean_staged_score"].as_f64()),
        (Some(1.0), Some(0.0))
    );
    assert_eq!(
        so["stage_names"],
        serde_json::json!(["both grippers squeeze the ball", "the ball lifted"])
    );
    assert_eq!(so["per_variation"]["0"]["mean_staged_score"], 1.0);
    let rec: Value = serde_json::from_str(
        std::fs::read_to_string(oracle.join("episodes.jsonl"))
            .unwrap()
            .lines()
            .next()
            .unwrap(),
    )
    .unwrap();
    assert_eq!(
        (
            rec["stage"].as_u64(),
            rec["stages"].as_u64(),
            rec["stage_name"].as_str()
        ),
        (Some(2), Some(2), Some("the ball lifted"))
    );
    let table = String::from_utf8(
        harness(&[
            "table",
            "--staged",
            oracle.to_str().unwrap(),
            noop.to_str().unwrap(),
        ])
        .stdout,
    )
    .unwrap();
    assert!(
        table.contains("| oracle | 100.0 |")
            && table.contains("| noop | 0.0 |")
            && table.contains("LB: both grippers squeeze the ball (0.50) → the ball lifted (1.00)"),
        "{table}"
    );
}

/// The expert's keypose (offline-eval re-simulates each demo, so this is the demo's commanded action)
/// moved by `offset` on both hands.
struct Shifted {
    offset: [f64; 3],
}

impl Policy for Shifted {
    fn name(&self) -> String {
        "shifted".into()
    }
    fn needs(&self) -> ObservationNeeds {
        ObservationNeeds {
            cameras: false,
            expert: true,
            segmentation: false,
        }
    }
    fn reset(&mut self, _: &EpisodeInfo) -> Result<(), PolicyError> {
        Ok(())
    }
    fn act(&mut self, obs: &Observation) -> Result<Action, PolicyError> {
        let mut a = obs
            .expert
            .ok_or_else(|| PolicyError::Stop("plan complete".into()))?;
        for k in [&mut a.left, &mut a.right] {
            (0..3).for_each(|i| k.position[i] += self.offset[i]);
        }
        Ok(a)
    }
}
