//! External policies end to end, with real processes on loopback only: the example Python policy
//! in-process and behind the example openpi-protocol server, a server killed mid-run, and policies that
//! raise, return NaN or the wrong shape, or sleep past the timeout.

use serde_json::Value;
use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

mod common;
use common::{harness, root, run_ok};

const EXAMPLE: &str = "python:policy/examples/lift_ball_pointcloud.py:PointCloudLiftBall";

/// Records by episode; panics on a duplicate.
fn records(dir: &Path) -> BTreeMap<u64, Value> {
    let mut m = BTreeMap::new();
    for l in std::fs::read_to_string(dir.join("episodes.jsonl"))
        .unwrap()
        .lines()
    {
        let r: Value = serde_json::from_str(l).unwrap();
        assert!(
            m.insert(r["episode"].as_u64().unwrap(), r).is_none(),
            "duplicate episode"
        );
    }
    m
}

/// The example server's own environment (openpi-client pins numpy < 2), installed once per machine.
fn server_env() -> PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let cache = std::env::var_os("HARNESS_CACHE_DIR")
            .map(PathBuf::from)
            .unwrap_or_else(|| PathBuf::from(std::env::var("HOME").unwrap()).join(".cache/bimanual-harness"));
        let dir = cache.join("openpi-server-env");
        let st = Command::new("bash")
            .arg(root().join("policy/examples/setup_server_env.sh"))
            .arg(&dir)
            .status()
            .unwrap();
        assert!(st.success(), "could not install the example server's environment");
        dir
    })
    .clone()
}

struct Server {
    child: Child,
    url: String,
}

impl Server {
    fn start(policy: &str, args: &[&str], port: Option<u16>) -> Server {
        // Port 0: the server picks a free port itself and prints it, so parallel tests never collide.
        let port = port.unwrap_or(0);
        let mut cmd = Command::new("python3");
        cmd.current_dir(root())
            .env("PYTHONPATH", server_env())
            .arg("policy/examples/serve_policy.py")
            .args([
                "--policy",
                policy,
                "--host",
                "127.0.0.1",
                "--port",
                &port.to_string(),
            ]);
        for a in args {
            cmd.args(["--arg", a]);
        }
        let mut child = cmd
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap();
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        assert!(line.contains("serving"), "server did not start: {line}");
        let url = line.split_whitespace().last().unwrap().to_string();
        Server { child, url }
    }
    fn port(&self) -> u16 {
        self.url.rsplit(':').next().unwrap().parse().unwrap()
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn outcome(r: &Value) -> (Value, Value, Value, Value) {
    (
        r["success"].clone(),
        r["keyposes"].clone(),
        r["failure_reason"].clone(),
        r["keypose_log"].clone(),
    )
}

#[test]
fn example_policy_in_process_and_over_websocket_give_identical_outcomes() {
    let tmp = tempfile::tempdir().unwrap();
    let a = tmp.path().join("inproc");
    run_ok(&[
        "run",
        "--task",
        "lift_ball",
        "--episodes",
        "4",
        "--policy",
        EXAMPLE,
        "--no-progress",
        "--out",
        a.to_str().unwrap(),
    ]);
    let ra = records(&a);
    assert_eq!(ra.len(), 4);
    let reasons: Vec<_> = ra.values().map(|r| r["failure_reason"].clone()).collect();
    assert!(
        ra.values().all(|r| r["success"] == true),
        "the point-cloud policy should solve lift_ball: {reasons:?}"
    );

    let server = Server::start(
        "policy/examples/lift_ball_pointcloud.py:PointCloudLiftBall",
        &[],
        None,
    );
    let b = tmp.path().join("ws");
    run_ok(&[
        "run",
        "--task",
        "lift_ball",
        "--episodes",
        "4",
        "--policy",
        &server.url,
        "--no-progress",
        "--out",
        b.to_str().unwrap(),
    ]);
    let rb = records(&b);
    for (k, r) in &ra {
        assert_eq!(
            outcome(r),
            outcome(&rb[k]),
            "episode {k} differs between in-process and websocket"
        );
    }
    let s: Value = serde_json::from_str(&std::fs::read_to_string(b.join("summary.json")).unwrap()).unwrap();
    assert_eq!(
        s["policy_metadata"]["server_metadata"]["protocol"],
        "openpi-msgpack-numpy"
    );
}

#[test]
fn misbehaving_policies_fail_their_episode_and_the_run_goes_on() {
    let tmp = tempfile::tempdir().unwrap();
    let file = "harness/tests/policies/misbehaving.py:Misbehaving";
    let cases = [
        (
            "raise",
            "python policy raised ValueError: deliberate failure at misbehaving.py",
        ),
        (
            "nan",
            "invalid action: non-finite value NaN at [1, 1] (right arm)",
        ),
        ("shape", "expected an array of shape (2, 8) or (2, 9)"),
        ("sleep", "policy timeout"),
    ];
    for (mode, expect) in cases {
        let dir = tmp.path().join(mode);
        let spec = format!("python:{file}");
        let arg = format!("mode={mode}");
        run_ok(&[
            "run",
            "--task",
            "lift_ball",
            "--episodes",
            "4",
            "--policy",
            &spec,
            "--policy-arg",
            &arg,
            "--policy-arg",
            "sleep_s=1.5",
            "--policy-timeout",
            "1",
            "--no-progress",
            "--out",
            dir.to_str().unwrap(),
        ]);
        let r = records(&dir);
        assert_eq!(
            r.keys().copied().collect::<Vec<_>>(),
            vec![0, 1, 2, 3],
            "{mode}: every episode exactly once"
        );
        for (ep, rec) in &r {
            if ep % 2 == 1 {
                assert_eq!(rec["success"], false, "{mode}");
                let reason = rec["failure_reason"].as_str().unwrap();
                assert!(
                    reason.contains(expect),
                    "{mode}: reason `{reason}` lacks `{expect}`"
                );
            } else {
                assert_eq!(
                    rec["success"], true,
                    "{mode}: episode {ep} should be unaffected: {rec}"
                );
            }
        }
    }
}

#[test]
fn server_errors_and_timeouts_fail_episodes_not_the_run() {
    let tmp = tempfile::tempdir().unwrap();
    for (mode, expect) in [
        ("raise", "policy server error: ValueError: deliberate failure"),
        ("sleep", "policy timeout: no answer"),
    ] {
        let arg = format!("mode={mode}");
        let server = Server::start(
            "harness/tests/policies/misbehaving.py:Misbehaving",
            &[&arg, "sleep_s=2.5"],
            None,
        );
        let dir = tmp.path().join(mode);
        run_ok(&[
            "run",
            "--task",
            "lift_ball",
            "--episodes",
            "4",
            "--workers",
            "1",
            "--policy",
            &server.url,
            "--policy-timeout",
            "1",
            "--no-progress",
            "--out",
            dir.to_str().unwrap(),
        ]);
        let r = records(&dir);
        assert_eq!(r.len(), 4);
        for (ep, rec) in &r {
            let reason = rec["failure_reason"].as_str().unwrap_or("");
            if ep % 2 == 1 {
                assert!(reason.contains(expect), "{mode}: `{reason}`");
            } else {
                assert_eq!(rec["success"], true, "{mode}: episode {ep}: {reason}");
            }
        }
    }
}

#[test]
fn killed_server_is_reported_per_episode_and_a_restarted_one_is_picked_up() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    let mut server = Server::start(
        "policy/examples/lift_ball_pointcloud.py:PointCloudLiftBall",
        &[],
        None,
    );
    let port = server.port();
    let url = server.url.clone();
    let mut run = Command::new(env!("CARGO_BIN_EXE_harness"))
        .current_dir(root())
        .args([
            "run",
            "--task",
            "lift_ball",
            "--episodes",
            "8",
            "--workers",
            "1",
            "--policy",
            &url,
            "--no-progress",
            "--out",
            dir.to_str().unwrap(),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let wait_for = |n: usize| {
        let t0 = Instant::now();
        while std::fs::read_to_string(dir.join("episodes.jsonl"))
            .map(|s| s.lines().count())
            .unwrap_or(0)
            < n
        {
            assert!(t0.elapsed() < Duration::from_secs(120), "run stalled");
            std::thread::sleep(Duration::from_millis(20));
        }
    };
    wait_for(2);
    let _ = server.child.kill();
    let _ = server.child.wait();
    // With the server gone, episodes fail (each after the client's ~3 s of reconnect backoff) …
    wait_for(4);
    // … and once it is back, the client reconnects.
    let _restarted = Server::start(
        "policy/examples/lift_ball_pointcloud.py:PointCloudLiftBall",
        &[],
        Some(port),
    );
    assert!(run.wait().unwrap().success(), "the run must complete");
    let r = records(&dir);
    assert_eq!(
        r.keys().copied().collect::<Vec<_>>(),
        (0..8).collect::<Vec<_>>(),
        "every episode exactly once"
    );
    let reasons: Vec<String> = r
        .values()
        .filter_map(|x| x["failure_reason"].as_str().map(String::from))
        .collect();
    assert!(
        reasons.iter().any(|s| s.contains("unreachable")),
        "no episode reported the dead server: {reasons:?}"
    );
    assert_eq!(
        r[&7]["success"], true,
        "the restarted server was not picked up: {:?}",
        r[&7]
    );
}

#[test]
fn unreachable_server_and_bad_python_spec_are_refused_before_running() {
    let tmp = tempfile::tempdir().unwrap();
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let url = format!("ws://127.0.0.1:{port}");
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["--policy".into(), url], "cannot reach the policy server"),
        (
            vec!["--policy".into(), "python:nowhere.py:X".into()],
            "does not exist",
        ),
        (
            vec![
                "--policy".into(),
                "python:policy/examples/lift_ball_pointcloud.py:Nope".into(),
            ],
            "has no class Nope",
        ),
        (
            vec![
                "--policy".into(),
                "oracle".into(),
                "--policy-arg".into(),
                "a=1".into(),
            ],
            "only for python: policies",
        ),
    ];
    for (extra, expect) in cases {
        let out = tmp.path().join("x");
        let mut args: Vec<String> = vec![
            "run".into(),
            "--task".into(),
            "lift_ball".into(),
            "--episodes".into(),
            "1".into(),
            "--out".into(),
            out.to_str().unwrap().into(),
        ];
        args.extend(extra);
        let a: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
        let o = harness(&a);
        assert!(!o.status.success());
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(expect), "{a:?}: {err}");
        assert!(!out.exists(), "a refused run created its output directory");
    }
}

#[test]
fn depth_corruption_masks_reach_external_policies() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = "python:harness/tests/policies/misbehaving.py:RequireMasks";
    let dir = tmp.path().join("paper");
    run_ok(&[
        "run",
        "--task",
        "lift_ball",
        "--episodes",
        "2",
        "--policy",
        spec,
        "--depth-corruption",
        "paper",
        "--no-progress",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(
        records(&dir).values().all(|r| r["success"] == true),
        "{:?}",
        records(&dir)
    );
    // Without corruption there are no masks, and the policy says so.
    let clean = tmp.path().join("clean");
    run_ok(&[
        "run",
        "--task",
        "lift_ball",
        "--episodes",
        "1",
        "--policy",
        spec,
        "--no-progress",
        "--out",
        clean.to_str().unwrap(),
    ]);
    let r = records(&clean);
    assert!(
        r[&0]["failure_reason"]
            .as_str()
            .unwrap()
            .contains("mask_hole missing"),
        "{:?}",
        r[&0]
    );
}
