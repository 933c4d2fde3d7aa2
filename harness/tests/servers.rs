//! Several policy servers behind one run (`--policy ws://A,ws://B`), with real processes on loopback: the
//! workers are spread over the servers, one is killed midway, its episodes are run again on the other, and
//! every episode is recorded exactly once with the outcome a single in-process policy gives. And one server
//! behind several workers: each connection has a policy instance of its own.

use serde_json::Value;
use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

mod common;
use common::{harness, root};

const POLICY: &str = "policy/examples/lift_ball_pointcloud.py:PointCloudLiftBall";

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
    /// On port 0 (the server prints the port it got), loopback only.
    fn start() -> Server {
        Server::serving(POLICY)
    }
    fn serving(policy: &str) -> Server {
        let mut child = Command::new("python3")
            .current_dir(root())
            .env("PYTHONPATH", server_env())
            .args([
                "policy/examples/serve_policy.py",
                "--policy",
                policy,
                "--host",
                "127.0.0.1",
                "--port",
                "0",
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        assert!(line.contains("serving"), "server did not start: {line}");
        Server {
            child,
            url: line.split_whitespace().last().unwrap().to_string(),
        }
    }
    fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        self.kill();
    }
}

fn outcome(r: &Value) -> (Value, Value, Value, Value, Value) {
    (
        r["seed"].clone(),
        r["success"].clone(),
        r["keyposes"].clone(),
        r["failure_reason"].clone(),
        r["keypose_log"].clone(),
    )
}

#[test]
fn workers_spread_over_two_servers_and_a_killed_servers_episodes_move_to_the_other() {
    let tmp = tempfile::tempdir().unwrap();
    let episodes = "10";
    // The reference: the same policy in-process, one worker.
    let reference = tmp.path().join("reference");
    let o = harness(&[
        "run",
        "--task",
        "lift_ball",
        "--episodes",
        episodes,
        "--workers",
        "1",
        "--policy",
        &format!("python:{POLICY}"),
        "--no-progress",
        "--out",
        reference.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let reference = records(&reference);

    let (a, mut b) = (Server::start(), Server::start());
    let spec = format!("{},{}", a.url, b.url);
    let dir = tmp.path().join("run");
    let run = Command::new(env!("CARGO_BIN_EXE_harness"))
        .current_dir(root())
        .args([
            "run",
            "--task",
            "lift_ball",
            "--episodes",
            episodes,
            "--workers",
            "2",
            "--policy",
            &spec,
            "--no-progress",
            "--out",
            dir.to_str().unwrap(),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while std::fs::read_to_string(dir.join("episodes.jsonl"))
        .map(|s| s.lines().count())
        .unwrap_or(0)
        < 3
    {
        assert!(t0.elapsed() < Duration::from_secs(120), "run stalled");
        std::thread::sleep(Duration::from_millis(20));
    }
    b.kill();
    let out = run.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "the run must complete: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r = records(&dir);
    assert_eq!(
        r.keys().copied().collect::<Vec<_>>(),
        (0..10).collect::<Vec<_>>(),
        "every episode exactly once"
    );
    for (ep, rec) in &r {
        assert_eq!(
            outcome(rec),
            outcome(&reference[ep]),
            "episode {ep} differs from the in-process run: {rec}"
        );
        assert!(
            rec["server"] == a.url.as_str() || rec["server"] == b.url.as_str(),
            "{rec}"
        );
    }
    let all: Vec<&str> = r.values().map(|x| x["server"].as_str().unwrap()).collect();
    assert!(
        all.contains(&a.url.as_str()) && all.contains(&b.url.as_str()),
        "both servers should have served: {all:?}"
    );
    // The killed server's episode in flight failed there and ran again on the other: recorded as such.
    let retried: Vec<&Value> = r.values().filter(|x| x.get("lost_attempts").is_some()).collect();
    assert!(
        !retried.is_empty(),
        "no episode was retried after the kill: {r:?}"
    );
    for x in &retried {
        let lost = x["lost_attempts"].as_array().unwrap();
        assert_eq!(lost.len(), 1, "{x}");
        assert_eq!(lost[0]["server"], b.url.as_str());
        let why = lost[0]["failure_reason"].as_str().unwrap();
        assert!(
            why.contains(&format!("policy server {}", b.url))
                && (why.contains("unreachable") || why.contains("connection lost")),
            "{why}"
        );
        assert_eq!(x["server"], a.url.as_str(), "{x}");
        assert_eq!(x["success"], true, "{x}");
    }
    let s: Value = serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["successes"], 10);
}

#[test]
fn server_lists_are_checked_before_running() {
    let tmp = tempfile::tempdir().unwrap();
    let a = Server::start();
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let dead = format!("ws://127.0.0.1:{port}");
    let cases = [
        (
            format!("{},{dead}", a.url),
            format!("cannot reach the policy server at {dead}"),
        ),
        (
            format!("{},oracle", a.url),
            "`oracle` is not a ws:// URL".to_string(),
        ),
        (
            format!("{},{}", a.url, a.url),
            format!("names the server {} twice", a.url),
        ),
        (format!("{},", a.url), "`` is not a ws:// URL".to_string()),
    ];
    for (spec, expect) in cases {
        let out = tmp.path().join("x");
        let o = harness(&[
            "run",
            "--task",
            "lift_ball",
            "--episodes",
            "1",
            "--policy",
            &spec,
            "--no-progress",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(!o.status.success(), "{spec}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(&expect), "{spec}: `{expect}` not in {err}");
        assert!(!out.exists(), "a refused run created its output directory");
    }
}

#[test]
fn each_connection_to_the_example_server_has_its_own_policy_instance() {
    // A policy that fails an episode whenever another episode's reset or action reached its instance; two
    // workers' episodes run side by side over two connections to one server.
    let server = Server::serving("harness/tests/policies/stateful.py:Stateful");
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    let o = harness(&[
        "run",
        "--task",
        "lift_ball",
        "--episodes",
        "8",
        "--workers",
        "2",
        "--max-keyposes",
        "6",
        "--seed",
        "8121",
        "--policy",
        &server.url,
        "--no-progress",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r = records(&dir);
    assert_eq!(r.len(), 8);
    for (ep, rec) in &r {
        assert!(
            !rec["failure_reason"]
                .as_str()
                .unwrap_or("")
                .contains("shared state"),
            "episode {ep}: {}",
            rec["failure_reason"]
        );
        assert_eq!(
            rec["keypose_log"].as_array().unwrap().len(),
            6,
            "episode {ep} took every keypose: {rec}"
        );
    }
}
