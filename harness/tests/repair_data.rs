//! `harness repair-data` end to end on a tiny case (lift_ball, 4 episodes split train/val/test/train, 64 px,
//! two cameras, shards of 8 views): the shards are the same bytes with one worker, with two, and when a run
//! of two is killed mid-way and resumed on one; Hugging Face's `safetensors` package (in an environment of
//! its own, `harness/tests/repair_data/setup_reader_env.sh`) loads every shard, and `check_shards.py` checks
//! shapes, dtypes, the masks against the depths and the splits against meta.json; bad input is refused
//! before anything is written; the committed learned repair's weights load with the same reader.

mod common;

use common::{harness, root, run_ok};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

const SEED: u64 = 31;

fn reader_env() -> PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let cache = std::env::var_os("HARNESS_CACHE_DIR")
            .map(PathBuf::from)
            .unwrap_or_else(|| PathBuf::from(std::env::var("HOME").unwrap()).join(".cache/bimanual-harness"));
        let dir = cache.join("repair-reader-safetensors0.8.0-numpy2.4.6");
        let st = Command::new("bash")
            .arg(root().join("harness/tests/repair_data/setup_reader_env.sh"))
            .arg(&dir)
            .status()
            .unwrap();
        assert!(st.success(), "could not install the reader's environment");
        dir
    })
    .clone()
}

fn args(out: &Path, workers: usize, shard_views: usize) -> Vec<String> {
    [
        "repair-data",
        "--task",
        "lift_ball",
        "--episodes",
        "4",
        "--val-every",
        "3",
        "--image-size",
        "64",
        "--cameras",
        "front,wrist_left",
        "--seed",
        &SEED.to_string(),
        "--shard-views",
        &shard_views.to_string(),
        "--no-progress",
        "--workers",
        &workers.to_string(),
        "--out",
        out.to_str().unwrap(),
    ]
    .map(String::from)
    .to_vec()
}

fn run(args: &[String]) -> String {
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    String::from_utf8(run_ok(&a).stdout).unwrap()
}

/// The shard files of a directory and their bytes.
fn shards(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "safetensors"))
        .map(|p| {
            (
                p.file_name().unwrap().to_string_lossy().to_string(),
                std::fs::read(&p).unwrap(),
            )
        })
        .collect()
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn recorded_shards(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join("progress.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<Value>(&t).ok())
        .and_then(|v| v["shards"].as_array().map(|a| a.len()))
        .unwrap_or(0)
}

/// Runs `args` on two workers, kills it (SIGKILL) once `shards` shards are recorded, checks that it had not
/// finished, and resumes it on one worker. Returns progress.json as the kill left it and the resume's output.
fn killed_and_resumed(dir: &Path, args: &dyn Fn(usize) -> Vec<String>, shards: usize) -> (Value, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_harness"))
        .current_dir(root())
        .args(args(2))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while recorded_shards(dir) < shards {
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "{shards} shards not written after 120 s"
        );
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before {shards} shards were seen"
        );
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(
        !dir.join("meta.json").exists(),
        "the run finished before it was killed: the resume would test nothing"
    );
    let left = json(&dir.join("progress.json"));
    (left, run(&args(1)))
}

#[test]
fn shards_are_the_same_bytes_on_any_worker_count_and_after_a_kill_and_load_in_python() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = |name: &str| tmp.path().join(name);
    let (one, two) = (dir("one"), dir("two"));
    // Shards of 8 views: an episode's 26 views end inside a shard, so a kill always leaves an episode
    // partly written, and its resume skips the views of it already in shards.
    let said = run(&args(&one, 1, 8));
    assert!(said.contains("4 episodes run now, 0 resumed"), "{said}");
    run(&args(&two, 2, 8));
    let killed = dir("killed");
    let (left, said) = killed_and_resumed(&killed, &|w| args(&killed, w, 8), 2);
    let last = left["shards"].as_array().unwrap().last().unwrap().clone();
    let episode = &left["episodes"][last["end_unit"].as_u64().unwrap().to_string()];
    assert!(
        last["end_offset"].as_u64().unwrap() < episode["views"].as_u64().unwrap(),
        "the kill left no episode partly written: {left}"
    );
    eprintln!(
        "killed after {} shards; resumed: {said}",
        left["shards"].as_array().unwrap().len()
    );

    let (a, b, c) = (shards(&one), shards(&two), shards(&killed));
    assert!(a.len() >= 6, "{} shards", a.len());
    for (name, bytes) in &a {
        assert!(
            b.get(name) == Some(bytes),
            "{name} differs between one and two workers"
        );
        assert!(
            c.get(name) == Some(bytes),
            "{name} differs after the kill and resume"
        );
    }
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>());
    assert_eq!(a.keys().collect::<Vec<_>>(), c.keys().collect::<Vec<_>>());
    let progress = |d: &Path| json(&d.join("progress.json"));
    assert_eq!(progress(&one)["shards"], progress(&killed)["shards"]);
    assert_eq!(progress(&one)["episodes"], progress(&two)["episodes"]);
    assert_eq!(progress(&one)["episodes"], progress(&killed)["episodes"]);

    // Shards of 13 views: each episode fills two, so a kill after three leaves the first episode wholly
    // written, and the resume does not run it again.
    let (aligned, aligned_killed) = (dir("aligned"), dir("aligned-killed"));
    run(&args(&aligned, 1, 13));
    let (_, said) = killed_and_resumed(&aligned_killed, &|w| args(&aligned_killed, w, 13), 3);
    assert!(
        !said.contains(" 0 resumed"),
        "the first episode ran again: {said}"
    );
    eprintln!("aligned shards, resumed: {said}");
    assert_eq!(shards(&aligned), shards(&aligned_killed));

    // A finished directory: nothing to run, nothing rewritten.
    let meta_before = std::fs::read(one.join("meta.json")).unwrap();
    let said = run(&args(&one, 2, 8));
    assert!(said.contains("nothing to run"), "{said}");
    assert_eq!(shards(&one), a);
    assert_eq!(std::fs::read(one.join("meta.json")).unwrap(), meta_before);

    // The real reader.
    let o = Command::new("python3")
        .env("PYTHONPATH", reader_env())
        .arg(root().join("harness/tests/repair_data/check_shards.py"))
        .arg(&one)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "check_shards.py failed:\n{stdout}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let summary: Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    eprintln!("{summary}");
    // The splits: index 0 and 3 train, 1 val, 2 test (--val-every 3), each with the run's episode seed.
    for (split, want) in [("train", vec![0, 3]), ("val", vec![1]), ("test", vec![2])] {
        let eps = summary[split]["episodes"].as_array().unwrap();
        let got: Vec<u64> = eps.iter().map(|e| e["episode"].as_u64().unwrap()).collect();
        assert_eq!(got, want, "{split}");
        for e in eps {
            let i = e["episode"].as_u64().unwrap();
            assert_eq!(
                e["seed"].as_u64().unwrap(),
                harness::seed::episode_seed(SEED, "lift_ball", i),
                "{split} episode {i}"
            );
        }
    }
    // Holes and blocks remove more as the severity grows.
    let share = |s: &str| summary["removed_share"][s].as_f64().unwrap();
    assert!(share("paper:0.5") < share("paper:4"), "{summary}");

    let meta = json(&one.join("meta.json"));
    assert_eq!(meta["cameras"], serde_json::json!(["front", "wrist_left"]));
    assert_eq!(meta["image_size"], serde_json::json!([64, 64]));
    for cam in ["front", "wrist_left"] {
        let k = &meta["intrinsics"][cam];
        assert!(k[0][0].as_f64().unwrap() > 0.0 && k[2][2] == 1.0, "{cam}: {k}");
    }
    let pool: Vec<&str> = meta["corruptions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["spec"].as_str().unwrap())
        .collect();
    assert_eq!(
        pool,
        [
            "paper:0.5",
            "paper:1",
            "paper:2",
            "paper:4",
            "d405",
            "d435",
            "realsense"
        ]
    );
    assert!(meta["provenance"]["git_commit"].is_string());
    assert!(meta["command"][1] == "repair-data");
    let views: u64 = ["train", "val", "test"]
        .iter()
        .map(|s| summary[s]["views"].as_u64().unwrap())
        .sum();
    assert_eq!(meta["counts"]["views"].as_u64().unwrap(), views);
    let draws: u64 = meta["counts"]["corruption_draws"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| d.as_u64().unwrap())
        .sum();
    assert_eq!(draws, 2 * views, "two corruptions per view");
}

fn refused(args: &[&str]) -> String {
    let o = harness(args);
    assert!(!o.status.success(), "{args:?} was accepted");
    String::from_utf8_lossy(&o.stderr).to_string()
}

#[test]
fn bad_input_is_refused_before_anything_is_written() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let o = out.to_str().unwrap();
    let base = ["repair-data", "--episodes", "1", "--no-progress", "--out", o];
    let with = |extra: &[&str]| -> Vec<String> { base.iter().chain(extra).map(|s| s.to_string()).collect() };
    let cases: [(&[&str], &str); 8] = [
        (&["--task", "nope"], "unknown task `nope`"),
        (
            &["--task", "lift_ball", "--severities", "1,abc"],
            "bad --severities `abc`: not a number",
        ),
        (&["--task", "lift_ball", "--severities", "200"], "out of range"),
        (
            &["--task", "lift_ball", "--severities", "0"],
            "paper:0 is no corruption",
        ),
        (
            &["--task", "lift_ball", "--sensors", "d999"],
            "bad --sensors `d999`",
        ),
        (
            &["--task", "lift_ball", "--corruptions-per-view", "8"],
            "between 1 and the 7 corruptions",
        ),
        (
            &["--task", "lift_ball", "--val-every", "2"],
            "--val-every must be 0",
        ),
        (&["--task", "lift_ball", "--corruption", "holes:2"], "holes:2"),
    ];
    for (extra, want) in cases {
        let a = with(extra);
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        let e = refused(&a);
        assert!(e.contains(want), "{extra:?}: {e}");
        assert!(!out.exists(), "{extra:?} created {o}");
    }
    // Blocks of the paper preset (up to 60 px) do not fit a 32 px image.
    let e = refused(&[
        "repair-data",
        "--task",
        "lift_ball",
        "--image-size",
        "32",
        "--out",
        o,
    ]);
    assert!(e.contains("does not fit a 32×32 image"), "{e}");

    // A directory holding something else.
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let e = refused(&[
        "repair-data",
        "--task",
        "lift_ball",
        "--episodes",
        "1",
        "--out",
        o,
    ]);
    assert!(e.contains("holds other data (`notes.txt`)"), "{e}");
    assert_eq!(
        std::fs::read_dir(&out).unwrap().count(),
        1,
        "the refusal wrote into {o}"
    );

    // A directory of another configuration.
    let data = tmp.path().join("data");
    let d = data.to_str().unwrap();
    let small = |seed: &str| -> Vec<String> {
        [
            "repair-data",
            "--task",
            "lift_ball",
            "--episodes",
            "1",
            "--image-size",
            "32",
            "--cameras",
            "front",
            "--views-between",
            "0",
            "--severities",
            "none",
            "--sensors",
            "d435",
            "--corruptions-per-view",
            "1",
            "--seed",
            seed,
            "--no-progress",
            "--out",
            d,
        ]
        .map(String::from)
        .to_vec()
    };
    run(&small("1"));
    let before = shards(&data);
    let a = small("2");
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    let e = refused(&a);
    assert!(
        e.contains("another configuration") && e.contains("seed: 1 → 2"),
        "{e}"
    );
    assert_eq!(shards(&data), before);
}

/// The committed learned repair's weights, read by Hugging Face's `safetensors` (what a PyTorch user loads):
/// every parameter by name, F32, the architecture in the metadata.
#[test]
fn the_committed_repair_weights_load_in_python_by_name() {
    let arch = repair_net::Arch::default();
    let names: Vec<String> = arch.params().into_iter().map(|p| p.name).collect();
    let script =
        "import json, sys\nfrom safetensors.numpy import load_file\nfrom safetensors import safe_open\n\
         p = sys.argv[1]\nt = load_file(p)\nwith safe_open(p, 'np') as f: m = f.metadata()\n\
         print(json.dumps({'names': sorted(t), 'values': int(sum(v.size for v in t.values())), \
         'dtypes': sorted({str(v.dtype) for v in t.values()}), 'arch': json.loads(m['arch']), \
         'format': m['format']}))";
    let o = Command::new("python3")
        .env("PYTHONPATH", reader_env())
        .args(["-c", script])
        .arg(root().join("policy/repair-net/weights/default.safetensors"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let got: Value = serde_json::from_slice(&o.stdout).unwrap();
    let mut want = names.clone();
    want.sort();
    assert_eq!(got["names"], serde_json::json!(want));
    assert_eq!(got["values"], arch.n_params());
    assert_eq!(got["dtypes"], serde_json::json!(["float32"]));
    assert_eq!(got["arch"]["widths"], serde_json::json!([24, 48, 48, 96, 96]));
    assert_eq!(got["format"], repair_net::FORMAT);
}
