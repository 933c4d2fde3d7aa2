//! `harness sweep` end to end with real processes and MuJoCo: a sweep killed with SIGKILL midway and started
//! again completes every cell with each episode exactly once, and its table counts them; plus the ladders and
//! the spec lists it accepts.

use harness::sweep::{cell_name, split_specs, Ladder};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::root;

const EXAMPLE: &str = "python:policy/examples/lift_ball_pointcloud.py:PointCloudLiftBall";

/// Episode indices of a run directory's episodes.jsonl, counted (a duplicate shows as a count of 2).
fn episode_counts(dir: &Path) -> BTreeMap<u64, usize> {
    let mut m = BTreeMap::new();
    if let Ok(text) = std::fs::read_to_string(dir.join("episodes.jsonl")) {
        for l in text.lines().filter(|l| l.ends_with('}')) {
            let r: Value = serde_json::from_str(l).unwrap();
            *m.entry(r["episode"].as_u64().unwrap()).or_insert(0) += 1;
        }
    }
    m
}

#[test]
fn ladders_and_spec_lists() {
    let l = Ladder::severity("holes").unwrap();
    assert_eq!(
        l.levels,
        [
            (0.0, "none".to_string()),
            (0.1, "holes:0.1".into()),
            (0.2, "holes:0.2".into()),
            (0.3, "holes:0.3".into())
        ]
    );
    let b = Ladder::severity("blocks").unwrap();
    assert_eq!(
        b.levels.iter().map(|l| l.1.as_str()).collect::<Vec<_>>(),
        [
            "none",
            "blocks:4x(28-60px)",
            "blocks:8x(28-60px)",
            "blocks:12x(28-60px)"
        ]
    );
    assert_eq!(
        Ladder::severity("paper:0,1,2").unwrap().levels[1].1,
        "holes:0.01,blocks:5x(28-60px)"
    );
    assert_eq!(
        Ladder::severity("holes:0,0.05").unwrap().levels[1].1,
        "holes:0.05"
    );
    assert!(Ladder::severity("holes:0,1.5")
        .unwrap_err()
        .to_string()
        .contains("out of range"));
    assert!(Ladder::severity("holes:0.2,0.1")
        .unwrap_err()
        .to_string()
        .contains("increase"));
    assert!(Ladder::severity("fog")
        .unwrap_err()
        .to_string()
        .contains("valid: holes, blocks, paper"));
    assert_eq!(
        split_specs(&["none,paper,{holes:0.1,blocks:4}".into(), "d435".into()]).unwrap(),
        ["none", "paper", "holes:0.1,blocks:4", "d435"]
    );
    assert!(split_specs(&["none,{holes:0.1".into()]).is_err());
    assert!(split_specs(&["none,,paper".into()]).is_err());
    assert_eq!(
        cell_name("holes:0.1,blocks:4x(28-60px)", "rgb"),
        "holes_0.1_blocks_4x_28-60px___rgb"
    );
}

#[test]
fn a_sweep_killed_midway_completes_each_cell_exactly_once() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("sweep");
    let episodes = 3u64;
    let args = [
        "sweep",
        "--task",
        "lift_ball",
        "--policy",
        EXAMPLE,
        "--severity",
        "holes:0,0.3",
        "--depth-repair",
        "none,nearest",
        "--episodes",
        "3",
        "--seed",
        "31",
        "--workers",
        "1",
        "--no-progress",
        "--out",
        out.to_str().unwrap(),
    ];
    let cells: Vec<PathBuf> = ["none", "holes:0.3"]
        .iter()
        .flat_map(|s| ["none", "nearest"].map(|r| out.join(cell_name(s, r)).join("lift_ball")))
        .collect();
    let written = || {
        cells
            .iter()
            .map(|c| episode_counts(c).values().sum::<usize>())
            .sum::<usize>()
    };
    // Kill the first sweep once a few episodes are on disk (the second cell is under way by then).
    let mut child = Command::new(env!("CARGO_BIN_EXE_harness"))
        .current_dir(root())
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while written() < 4 {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the sweep ended before it could be killed ({} episodes written)",
            written()
        );
        assert!(
            t0.elapsed() < Duration::from_secs(300),
            "no episodes written in 300 s"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let before = written();
    assert!(
        before < cells.len() * episodes as usize,
        "the sweep finished before the kill"
    );
    assert!(!out.join("robustness.json").exists());
    let o = Command::new(env!("CARGO_BIN_EXE_harness"))
        .current_dir(root())
        .args(args)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for c in &cells {
        let counts = episode_counts(c);
        assert_eq!(
            counts,
            (0..episodes).map(|e| (e, 1)).collect::<BTreeMap<_, _>>(),
            "{}",
            c.display()
        );
    }
    let rep: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("robustness.json")).unwrap()).unwrap();
    let rows = rep["cells"].as_array().unwrap();
    assert_eq!(rows.len(), 4);
    for r in rows {
        let dir = PathBuf::from(r["dir"].as_str().unwrap());
        let successes = std::fs::read_to_string(dir.join("episodes.jsonl"))
            .unwrap()
            .lines()
            .filter(|l| serde_json::from_str::<Value>(l).unwrap()["success"] == true)
            .count();
        assert_eq!(r["episodes"], episodes, "{r}");
        assert_eq!(r["successes"].as_u64().unwrap() as usize, successes, "{r}");
        assert!(
            r["views"].as_u64().unwrap() >= 3 * episodes,
            "every episode's views are scored: {r}"
        );
        let mae_miss = r["mae_miss_m"].as_f64();
        match (
            r["severity"].as_f64().unwrap(),
            r["depth_repair"].as_str().unwrap(),
        ) {
            (0.0, _) => assert_eq!(r["mae_obs_m"], 0.0, "{r}"),
            (_, "none") => assert!(
                mae_miss.unwrap() > 0.1 && r["missing_share"].as_f64().unwrap() > 0.2,
                "{r}"
            ),
            (_, _) => assert!(mae_miss.unwrap() < 0.05, "{r}"),
        }
    }
    assert_eq!(rep["depth_corruptions"][1], serde_json::json!([0.3, "holes:0.3"]));
    let md = std::fs::read_to_string(out.join("robustness.md")).unwrap();
    assert!(md.contains("| LB | `holes:0.3` | 0.3 | nearest |"), "{md}");
    assert_eq!(
        std::fs::read_to_string(out.join("robustness.csv"))
            .unwrap()
            .lines()
            .count(),
        5
    );
    assert!(std::fs::read(out.join("robustness.png"))
        .unwrap()
        .starts_with(b"\x89PNG\r\n\x1a\n"));
    let svg = std::fs::read_to_string(out.join("robustness.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.contains("nearest") && svg.contains("success %"));
    // A second run of a finished sweep runs nothing and writes the same table.
    let o = Command::new(env!("CARGO_BIN_EXE_harness"))
        .current_dir(root())
        .args(args)
        .output()
        .unwrap();
    assert!(o.status.success());
    assert_eq!(std::fs::read_to_string(out.join("robustness.md")).unwrap(), md);
    assert_eq!(cells.iter().map(|c| episode_counts(c).len()).sum::<usize>(), 12);
}
