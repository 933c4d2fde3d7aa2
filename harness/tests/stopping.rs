//! Stopping a run or a sweep by signal, with the real harness binary, real worker processes and MuJoCo:
//! SIGINT or SIGTERM to the harness process alone (as `timeout -s INT`, a job manager or scancel send it),
//! or SIGINT to its whole process group (Ctrl-C), stops it after the episodes in flight; it exits 130 or 143,
//! prints one line naming the episodes kept and
//! the command that resumes, no error from any child, and leaves no worker process behind. The same command
//! then completes the run: every episode exactly once, each record as an uninterrupted run's.

use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

mod common;
use common::{root, run_ok};

const SEED: &str = "8111";
const EPISODES: u64 = 200;

fn lines(path: &Path) -> usize {
    std::fs::read_to_string(path)
        .map(|s| s.lines().count())
        .unwrap_or(0)
}

/// Records by episode, without what depends on the machine's speed; panics on a duplicate.
fn records(dir: &Path) -> BTreeMap<u64, Value> {
    let mut m = BTreeMap::new();
    for l in std::fs::read_to_string(dir.join("episodes.jsonl"))
        .unwrap()
        .lines()
    {
        let mut v: Value = serde_json::from_str(l).unwrap();
        let o = v.as_object_mut().unwrap();
        o.remove("wall_s");
        o.remove("timings");
        assert!(
            m.insert(o["episode"].as_u64().unwrap(), v).is_none(),
            "an episode recorded twice in {}",
            dir.display()
        );
    }
    m
}

/// The processes whose parent is `pid` (from /proc/*/stat: the field after the command's closing paren).
fn children(pid: u32) -> Vec<u32> {
    let mut out = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(p) = e.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Ok(stat) = std::fs::read_to_string(format!("/proc/{p}/stat")) else {
            continue;
        };
        let Some(after) = stat.rfind(')').map(|i| &stat[i + 1..]) else {
            continue;
        };
        let ppid: Option<u32> = after.split_whitespace().nth(1).and_then(|x| x.parse().ok());
        if ppid == Some(pid) {
            out.push(p);
        }
    }
    out
}

/// The harness with `args`, from the repository's root, stderr captured, in a process group of its own
/// (which a terminal's Ctrl-C signals whole).
fn spawn(args: &[String]) -> Child {
    use std::os::unix::process::CommandExt;
    Command::new(env!("CARGO_BIN_EXE_harness"))
        .current_dir(root())
        .args(args)
        .process_group(0)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Whom a signal goes to.
#[derive(Clone, Copy, PartialEq)]
enum To {
    /// The harness process alone (`kill PID`, `timeout`, a job manager).
    Harness,
    /// Its whole process group, worker processes too (Ctrl-C in a terminal).
    Group,
}

/// Waits for `child` to exit, killing it and failing the test after a generous bound (a hung stop).
fn wait_bounded(mut child: Child, bound: Duration) -> std::process::Output {
    let t0 = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed() > bound {
            let _ = child.kill();
            let _ = child.wait();
            panic!("the harness did not stop within {bound:?} of the signal");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    child.wait_with_output().unwrap()
}

/// The records of the uninterrupted run (worker threads and processes give the same records:
/// tests/worker_processes.rs), made once.
fn reference() -> &'static BTreeMap<u64, Value> {
    static REF: OnceLock<BTreeMap<u64, Value>> = OnceLock::new();
    REF.get_or_init(|| {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("reference");
        let n = EPISODES.to_string();
        run_ok(&[
            "run",
            "--task",
            "lift_ball",
            "--episodes",
            &n,
            "--workers",
            "2",
            "--seed",
            SEED,
            "--no-progress",
            "--out",
            out.to_str().unwrap(),
        ]);
        records(&out)
    })
}

/// Starts the command, waits until `progress` (the records written so far) reaches `after`, sends `signal`
/// to the harness process alone or its group, and checks how it stopped. Returns the kept count.
fn interrupt(
    args: &[String],
    progress: &dyn Fn() -> usize,
    after: usize,
    (signal, to): (i32, To),
    dir: &Path,
    workers_as_processes: bool,
) -> usize {
    let child = spawn(args);
    let pid = child.id();
    let t0 = Instant::now();
    while progress() < after {
        assert!(
            t0.elapsed() < Duration::from_secs(600),
            "the run wrote no records"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let kids = children(pid);
    if workers_as_processes {
        assert_eq!(kids.len(), 2, "two worker processes should be running: {kids:?}");
    }
    let target = if to == To::Group {
        -(pid as i32)
    } else {
        pid as i32
    };
    assert_eq!(unsafe { libc::kill(target, signal) }, 0);
    let out = wait_bounded(child, Duration::from_secs(120));
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(
        out.status.code(),
        Some(128 + signal),
        "exit status; stderr:\n{err}"
    );
    let kept = progress();
    assert!(
        kept < EPISODES as usize,
        "the signal came too late to stop anything"
    );
    let name = if signal == libc::SIGINT {
        "SIGINT"
    } else {
        "SIGTERM"
    };
    let what = &args[0];
    // The notes a command prints as it starts (the sweep's: the oracle sees no cameras) are not the stop's.
    let lines: Vec<&str> = err
        .lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with("harness: note:"))
        .collect();
    let resume = format!("{} {}", env!("CARGO_BIN_EXE_harness"), args.join(" "));
    let expected =
        format!("harness: {what} stopped by {name} after the episodes in flight finished; {kept} episodes are kept in {}; resume with the same command: {resume}", dir.display());
    assert_eq!(
        lines,
        vec![expected.as_str()],
        "one line naming the kept episodes and the resume command"
    );
    for bad in ["error", "traceback", "broken pipe", "keyboardinterrupt"] {
        assert!(!err.to_lowercase().contains(bad), "`{bad}` in stderr:\n{err}");
    }
    for k in kids {
        assert!(
            !Path::new(&format!("/proc/{k}")).exists(),
            "worker process {k} outlived the harness"
        );
    }
    kept
}

fn stop_and_resume_a_run(mode: &str, signal: (i32, To)) {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    let args: Vec<String> = [
        "run",
        "--task",
        "lift_ball",
        "--episodes",
        &EPISODES.to_string(),
        "--workers",
        "2",
        "--worker-mode",
        mode,
        "--seed",
        SEED,
        "--no-progress",
        "--out",
    ]
    .iter()
    .map(|s| s.to_string())
    .chain([dir.to_str().unwrap().to_string()])
    .collect();
    let jsonl = dir.join("episodes.jsonl");
    let kept = interrupt(&args, &|| lines(&jsonl), 5, signal, &dir, mode == "processes");
    assert!(kept >= 5);
    // The same command resumes and completes the run.
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = run_ok(&refs);
    assert!(
        String::from_utf8_lossy(&o.stdout)
            .contains(&format!("{} run now, {kept} resumed", EPISODES as usize - kept)),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    let r = records(&dir);
    assert_eq!(
        r.keys().copied().collect::<Vec<_>>(),
        (0..EPISODES).collect::<Vec<_>>(),
        "every episode exactly once"
    );
    assert_eq!(
        &r,
        reference(),
        "the stopped and resumed run's records differ from an uninterrupted run's"
    );
}

#[test]
fn sigint_to_the_harness_alone_stops_a_run_on_worker_processes_and_the_same_command_resumes_it() {
    stop_and_resume_a_run("processes", (libc::SIGINT, To::Harness));
}

#[test]
fn ctrl_c_to_the_process_group_stops_a_run_on_worker_processes_without_a_childs_traceback() {
    stop_and_resume_a_run("processes", (libc::SIGINT, To::Group));
}

#[test]
fn sigterm_to_the_harness_stops_a_run_on_worker_processes_and_the_same_command_resumes_it() {
    stop_and_resume_a_run("processes", (libc::SIGTERM, To::Harness));
}

#[test]
fn sigint_to_the_harness_stops_a_run_on_worker_threads_and_the_same_command_resumes_it() {
    stop_and_resume_a_run("threads", (libc::SIGINT, To::Harness));
}

#[test]
fn sigterm_stops_a_sweep_in_its_cell_and_the_same_command_completes_every_cell() {
    let tmp = tempfile::tempdir().unwrap();
    let dir: PathBuf = tmp.path().join("sweep");
    let per_cell = 100;
    let args: Vec<String> = [
        "sweep",
        "--task",
        "lift_ball",
        "--policy",
        "oracle",
        "--depth-corruption",
        "none,holes:0.05",
        "--episodes",
        &per_cell.to_string(),
        "--workers",
        "2",
        "--worker-mode",
        "processes",
        "--seed",
        "8112",
        "--no-progress",
        "--out",
    ]
    .iter()
    .map(|s| s.to_string())
    .chain([dir.to_str().unwrap().to_string()])
    .collect();
    let cells = || -> Vec<PathBuf> {
        let Ok(rd) = std::fs::read_dir(&dir) else {
            return Vec::new();
        };
        rd.flatten()
            .map(|e| e.path().join("lift_ball"))
            .filter(|p| p.join("episodes.jsonl").is_file())
            .collect()
    };
    let total = || {
        cells()
            .iter()
            .map(|c| lines(&c.join("episodes.jsonl")))
            .sum::<usize>()
    };
    // Into the second cell.
    interrupt(
        &args,
        &total,
        per_cell + 5,
        (libc::SIGTERM, To::Harness),
        &dir,
        true,
    );
    assert!(
        !dir.join("robustness.md").exists(),
        "a stopped sweep wrote its report"
    );
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    run_ok(&refs);
    let cells = cells();
    assert_eq!(cells.len(), 2, "{cells:?}");
    for c in cells {
        assert_eq!(
            records(&c).keys().copied().collect::<Vec<_>>(),
            (0..per_cell as u64).collect::<Vec<_>>(),
            "{}",
            c.display()
        );
    }
    assert!(dir.join("robustness.md").is_file());
}

#[test]
fn worker_processes_of_a_killed_harness_end_quietly_and_the_same_command_resumes() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    let args: Vec<String> = [
        "run",
        "--task",
        "lift_ball",
        "--episodes",
        "100",
        "--workers",
        "2",
        "--worker-mode",
        "processes",
        "--seed",
        "8113",
        "--no-progress",
        "--out",
    ]
    .iter()
    .map(|s| s.to_string())
    .chain([dir.to_str().unwrap().to_string()])
    .collect();
    let jsonl = dir.join("episodes.jsonl");
    let mut child = spawn(&args);
    let pid = child.id();
    // The children share the harness's stderr pipe: it ends when the last of them exits.
    let mut pipe = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let mut text = String::new();
        let _ = std::io::Read::read_to_string(&mut pipe, &mut text);
        let _ = tx.send(text);
    });
    let t0 = Instant::now();
    while lines(&jsonl) < 5 {
        assert!(
            t0.elapsed() < Duration::from_secs(600),
            "the run wrote no records"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let kids = children(pid);
    assert_eq!(kids.len(), 2, "{kids:?}");
    // SIGKILL: no handler runs; the children find their stdin closed and their stdout pipe gone.
    assert_eq!(unsafe { libc::kill(pid as i32, libc::SIGKILL) }, 0);
    child.wait().unwrap();
    let err = rx
        .recv_timeout(Duration::from_secs(120))
        .expect("the worker processes did not exit within 120 s of the harness's death");
    for bad in ["error", "traceback", "broken pipe"] {
        assert!(!err.to_lowercase().contains(bad), "`{bad}` in stderr:\n{err}");
    }
    for k in kids {
        // Gone, or a zombie its new parent has not reaped yet: not running.
        let t0 = Instant::now();
        while std::fs::read_to_string(format!("/proc/{k}/stat"))
            .is_ok_and(|s| !s.rsplit(')').next().unwrap_or("").trim_start().starts_with('Z'))
        {
            assert!(
                t0.elapsed() < Duration::from_secs(120),
                "worker process {k} outlived the killed harness"
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    run_ok(&refs);
    assert_eq!(
        records(&dir).keys().copied().collect::<Vec<_>>(),
        (0..100).collect::<Vec<_>>(),
        "every episode exactly once"
    );
}
